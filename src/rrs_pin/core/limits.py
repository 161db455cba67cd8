"""Limits of a closed configuration: the joint limits of the robot file and the sphere
cones of the loop file (SPEC §4's "real joints", for any loaded robot).

A cone of a spherical closure is an axis given in each of its two frames and a half-angle
``θ0``: the closure's cone angle at ``q`` is the angle between ``R_a axis_a`` and
``R_b axis_b`` (both in base axes), and the joint is real while it is at most ``θ0``. On the
generated 3-RRS the axes are the rod direction ``A_i → C_i`` in the rod-tip frame and its home
value ``ê_i(u_0)`` in the platform, so the cone angle is the paper's ``sphere_angle``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.data import ClosedChainData, ClosureResult
from rrs_pin.core.exceptions import ClosureNotConverged, JointLimitViolated
from rrs_pin.core.loops import Cone
from rrs_pin.core.model import ChainModel, FloatArray

__all__ = [
    "aligned_cones",
    "check_joint_limits",
    "checked",
    "cone_angles",
    "cone_margin",
    "inside_joint_limits",
    "joint_limit_margin",
    "joint_limits",
    "wrap_to_limits",
]

CONE_TOL = 1e-12
"""[rad] slack of the cone check (as the closed forms' ``θ ≤ θ0 + 1e-12``)."""


def joint_limits(model: ChainModel) -> tuple[tuple[str, float, float], ...]:
    """``(joint, lower, upper)`` of every limited 1-dof joint [rad or m]."""
    return tuple((lim.name, lim.lower, lim.upper) for lim in model.limits)


def wrap_to_limits(model: ChainModel, q: ArrayLike) -> FloatArray:
    """``q`` (…, nq) with each limited revolute joint shifted by a multiple of 2π into its
    limits when one is (the same geometric configuration); other values unchanged (a copy)."""
    out = np.array(q, dtype=float)
    for _, iq, lo, hi, revolute in model.limits:
        if not revolute:
            continue
        v = out[..., iq]
        k = np.ceil((lo - v) / (2.0 * math.pi))
        shifted = v + 2.0 * math.pi * k
        out[..., iq] = np.where(~((lo <= v) & (v <= hi)) & (shifted <= hi), shifted, v)
    return out


def inside_joint_limits(model: ChainModel, q: ArrayLike) -> NDArray[np.bool_]:
    """Every limited joint of ``q`` (…, nq) within its limits after :func:`wrap_to_limits`
    (…,): the answer of :func:`check_joint_limits` without the exception."""
    out = wrap_to_limits(model, q)
    ok = np.ones(out.shape[:-1], dtype=bool)
    for _, iq, lo, hi, _ in model.limits:
        ok &= (lo <= out[..., iq]) & (out[..., iq] <= hi)
    return ok


def joint_limit_margin(model: ChainModel, q: ArrayLike) -> tuple[float, str]:
    """Smallest distance of a limited joint to its limits [rad or m] (negative outside)
    and that joint's name (``(inf, "")`` when no joint is limited)."""
    qq = np.asarray(q, dtype=float)
    best, name = math.inf, ""
    for jname, iq, lo, hi, _ in model.limits:
        m = min(float(qq[iq]) - lo, hi - float(qq[iq]))
        if m < best:
            best, name = m, jname
    return best, name


def check_joint_limits(model: ChainModel, q: ArrayLike) -> FloatArray:
    """:func:`wrap_to_limits`, then refuse a joint outside its limits.

    Raises:
        JointLimitViolated: naming the first joint outside and the limit it violates.
    """
    out = wrap_to_limits(model, q)
    for name, iq, lo, hi, _ in model.limits:
        if not lo <= out[iq] <= hi:
            raise JointLimitViolated(name, float(out[iq]), lo, hi)
    return out


def checked(
    model: ChainModel, data: ClosedChainData, res: ClosureResult, tol: float
) -> ClosureResult:
    """A converged result with its joints wrapped into the limits, re-checked.

    Raises:
        JointLimitViolated: a joint outside its limits.
        ClosureNotConverged: the wrapped configuration does not close to ``10 tol``.
    """
    from rrs_pin.core.closure import closure_residual

    q = check_joint_limits(model, res.q)
    r = closure_residual(model, data, q)
    resid = float(np.max(np.abs(r))) if r.size else 0.0
    if not resid <= max(tol, res.residual) * 10.0:
        raise ClosureNotConverged(resid, res.iterations, "closure check of the result")
    return ClosureResult(q, res.residual, res.iterations, res.converged)


def cone_angles(model: ChainModel, data: ClosedChainData, q: ArrayLike | None = None) -> FloatArray:
    """Cone angle of every closure (n_closures,) [rad]; NaN for a closure without a cone.

    Args:
        q: configuration; ``None``: the frame placements already in ``data``.
    """
    import pinocchio as pin

    if q is not None:
        pin.framesForwardKinematics(model.pinocchio, data.data, np.asarray(q, dtype=float))
    out = np.full(len(model.closure_frames), np.nan)
    omf = data.data.oMf
    for k, ((fa, fb), cone) in enumerate(zip(model.closure_frames, model.cones, strict=False)):
        if cone is None:
            continue
        a = omf[fa].rotation @ np.asarray(cone.axis_a)
        b = omf[fb].rotation @ np.asarray(cone.axis_b)
        c = float(a @ b) / (float(np.linalg.norm(a)) * float(np.linalg.norm(b)))
        out[k] = math.acos(min(1.0, max(-1.0, c)))
    return out


def cone_margin(
    model: ChainModel, data: ClosedChainData, q: ArrayLike | None = None
) -> tuple[float, int]:
    """Smallest ``θ0 − cone angle`` over the closures with a cone [rad] (negative: outside a
    cone, beyond :data:`CONE_TOL`) and that closure's index (``(inf, -1)`` without cones)."""
    ang = cone_angles(model, data, q)
    best, which = math.inf, -1
    for k, cone in enumerate(model.cones):
        if cone is None:
            continue
        m = cone.half_angle - float(ang[k])
        if m < best:
            best, which = m, k
    return best, which


def aligned_cones(
    model: ChainModel,
    data: ClosedChainData,
    q: ArrayLike,
    axes_a: tuple[tuple[float, float, float] | None, ...],
    half_angle: float,
) -> tuple[Cone | None, ...]:
    """Cones centred at ``q``: for each closure with an axis in its ``frame_a`` (``None``:
    no cone), the same axis expressed in ``frame_b`` at ``q``, so that the cone angle is 0
    there (e.g. a CAD model's home); half-angle ``half_angle`` [rad]."""
    import pinocchio as pin

    pin.framesForwardKinematics(model.pinocchio, data.data, np.asarray(q, dtype=float))
    out: list[Cone | None] = []
    for (fa, fb), axis in zip(model.closure_frames, axes_a, strict=True):
        if axis is None:
            out.append(None)
            continue
        a = data.data.oMf[fa].rotation @ np.asarray(axis, dtype=float)
        b = data.data.oMf[fb].rotation.T @ a
        out.append(Cone(axis, (float(b[0]), float(b[1]), float(b[2])), half_angle))
    return tuple(out)
