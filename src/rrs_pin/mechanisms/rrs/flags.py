"""Per-pose flags of the 3-RRS from its closed forms (sphere cones, crank limits, 1/cond).

The rule of :mod:`rrs_pin.core.conditioning` (flag at ``1/cond <= 1e-3``):

- type 2: ``1/cond_A``, with ``cond_A`` the 2-norm condition number ``σ_max/σ_min`` of
  ``A diag(1, 1, r)`` (the Z column in platform radii so that all columns carry one unit);
- type 1: ``1/cond_B = min_i |sin(u_i − q_i)|``, i.e. ``cond_B = L l / min_i |B_ii|`` (B is
  diagonal; it is measured against a crank perpendicular to its rod, so that three legs
  equally close to alignment are flagged too).
"""

from __future__ import annotations

import numpy as np

from rrs_pin.mechanisms.interface import FloatArray, SampleFlags
from rrs_pin.mechanisms.rrs.assembly import joint_limit_margin
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import (
    Mode,
    sphere_angles,
)
from rrs_pin.mechanisms.rrs.kinematics import matrices_ab

__all__ = ["pose_flags", "pose_flags_and_matrices"]

_CHUNK = 20000


def pose_flags(design: Design, x: FloatArray, mode: Mode = "default") -> SampleFlags:
    """Flags of the poses ``x = (α, β, Z)`` (N, 3) [rad, rad, m] in working ``mode``."""
    return pose_flags_and_matrices(design, x, mode)[0]


def pose_flags_and_matrices(
    design: Design, x: FloatArray, mode: Mode = "default"
) -> tuple[SampleFlags, FloatArray, FloatArray]:
    """:func:`pose_flags` and the ``A``, ``B`` of eq. (21) (N, 3, 3) they are computed from
    (:func:`~rrs_pin.mechanisms.rrs.kinematics.matrices_ab`), in one pass."""
    xx = np.asarray(x, dtype=float).reshape(-1, 3)
    n = xx.shape[0]
    sphere = np.full(n, np.nan)
    margin = np.full(n, np.nan)
    cond_a = np.full(n, np.inf)
    cond_b = np.full(n, np.inf)
    big_a = np.empty((n, 3, 3))
    big_b = np.empty((n, 3, 3))
    scale = np.array([1.0, 1.0, design.r])
    for c0 in range(0, n, _CHUNK):
        s = slice(c0, min(n, c0 + _CHUNK))
        j = matrices_ab(design, xx[s, 0], xx[s, 1], xx[s, 2], mode=mode)
        big_a[s], big_b[s] = j.A, j.B
        closed = np.all(np.isfinite(j.q), axis=-1)
        with np.errstate(invalid="ignore"):
            th = np.max(sphere_angles(design, j.u, j.rotation), axis=-1)
        sphere[s] = np.where(closed, th, np.nan)
        margin[s] = np.where(closed, np.min(joint_limit_margin(design, j.q), axis=-1), np.nan)
        a_s = j.A * scale
        ok = closed & np.all(np.isfinite(a_s), axis=(-2, -1))
        ca = np.full(a_s.shape[0], np.inf)
        if ok.any():
            sv = np.linalg.svd(a_s[ok], compute_uv=False)
            with np.errstate(divide="ignore"):
                ca[ok] = sv[:, 0] / sv[:, -1]
        cond_a[s] = ca
        with np.errstate(divide="ignore", invalid="ignore"):
            sb = np.min(np.abs(np.sin(j.u - j.q)), axis=-1)
            cond_b[s] = np.where(closed, 1.0 / sb, np.inf)
    return SampleFlags(sphere, margin, cond_a, cond_b, float(design.theta0)), big_a, big_b
