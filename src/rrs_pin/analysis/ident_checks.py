"""Checks that an identification says when it fails: dead channels, offsets, non-physical and
inconsistent parameters.

A least-squares fit always returns numbers. These checks read them against physics and
against the data:

- a torque channel that stays constant while its crank moves is dead (an unplugged sensor):
  the fit would explain it with a massless platform and a zero residual, so it is refused;
- a constant torque offset has no term in the model: the fit absorbs it into the gravity
  parameters (a +1000 N·m offset made a 687 kg platform); it is estimated with one extra
  column per motor (the joint loads of the friction iterated with it) and flagged when
  significant;
- friction coefficients must be >= 0, and each body's standard parameters physically
  consistent: its pseudo-inertia ``J = [[½ tr(I) E − I, h], [hᵀ, m]]`` positive
  semi-definite (``m >= 0`` and the inertia a real body can have, triangle inequality
  included; Wensing et al. 2017). A value is flagged when it is outside by more than
  :data:`SIGNIFICANCE` standard deviations of its own uncertainty (a file without
  uncertainty: by any amount), so noise around a physical value is not flagged;

The checks of a model file against its own design (it needs the 3-RRS model) are
:func:`rrs_pin.analysis.identified_model.check_identified_model`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rrs_pin.analysis.ident_data import IdentificationDataError

__all__ = [
    "MASS_FACTOR",
    "OFFSET_FRACTION",
    "OFFSET_RTOL",
    "OFFSET_SIGNIFICANCE",
    "SIGNIFICANCE",
    "dead_channels",
    "friction_issues",
    "hac_covariance",
    "mass_scale_issues",
    "offset_fit",
    "pseudo_inertia",
    "standard_issues",
    "torque_offsets",
]

FloatArray = NDArray[np.float64]

SIGNIFICANCE = 3.0
"""Standard deviations beyond which a non-physical value is flagged."""

OFFSET_SIGNIFICANCE = 5.0
"""Standard deviations beyond which a torque offset is flagged (the Newey-West covariance is
somewhat optimistic; a sensor offset worth flagging is far beyond it)."""

MASS_FACTOR = 5.0
"""A mass parameter more than this factor away from the nominal design's is flagged (a torque
unit mistake scales every parameter alike, which physics alone cannot see)."""

OFFSET_RTOL = 1e-3
"""Singular-value ratio (column-scaled) below which the offset fit's direction is not
determined by the data (the pivot ratio of the identification's own excitation test)."""

OFFSET_FRACTION = 0.02
"""A significant torque offset is flagged when it also exceeds this fraction of the motor's
RMS torque (a small model error should not be read as a sensor offset)."""


def dead_channels(tau: FloatArray, qd: FloatArray, moving: float) -> None:
    """Refuse records where a motor's torque stays constant while its crank moves.

    Args:
        tau: motor torques (N, 3) [N·m]; qd: crank rates (N, 3) [rad/s].
        moving: crank rate above which a crank counts as moving [rad/s].

    Raises:
        IdentificationDataError: naming the channel, its constant value and the crank rate.
    """
    spread = np.std(tau, axis=0)
    scale = max(1.0, float(np.max(spread)))
    for i in range(tau.shape[1]):
        rate = float(np.max(np.abs(qd[:, i])))
        if spread[i] <= 1e-9 * scale and rate >= moving:
            raise IdentificationDataError(
                f"torque channel tau{i + 1} is constant ({float(tau[0, i]):.6g} N·m) while crank "
                f"{i + 1} moves at up to {rate:.3g} rad/s: a dead channel (sensor unplugged or "
                "mapped to the wrong column?); the fit would explain it with a massless "
                "mechanism"
            )


def hac_covariance(
    a_w: FloatArray, r_w: FloatArray, segment: NDArray[np.int64], lag: int, b_inv: FloatArray
) -> FloatArray:
    """Newey-West covariance ``B⁻¹ S B⁻¹`` of the weighted least squares.

    The regressor is built from low-passed angles, so its errors (and the residual they cause)
    are correlated over about one cutoff period: ``S = Σ_l w_l Σ_t g_t g_{t−l}ᵀ`` with
    ``g_t = A_tᵀ r_t``, Bartlett weights ``w_l = 1 − l/(lag + 1)``, lags within a segment.
    With white residuals ``S ≈ B = AᵀA`` and the plain covariance is recovered.
    """
    g = np.einsum("nip,ni->np", a_w, r_w)
    s_mat = g.T @ g
    for lg in range(1, lag + 1):
        same = segment[lg:] == segment[:-lg]
        if not np.any(same):
            break
        prod = g[lg:][same].T @ g[:-lg][same]
        s_mat += (1.0 - lg / (lag + 1.0)) * (prod + prod.T)
    return np.asarray(b_inv @ s_mat @ b_inv)


def offset_fit(
    a: FloatArray,
    tau: FloatArray,
    sigma: FloatArray,
    segment: NDArray[np.int64] | None = None,
    lag: int = 0,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The weighted fit ``τ ≈ A x + b_i`` with one constant column per motor.

    Args:
        a: regressor of the free parameters (N, 3, P); tau: torques (N, 3) [N·m] (less the
            part of the parameters held fixed); sigma: residual std per motor [N·m].
        segment: segment of each sample (N,); lag: lag window of the Newey-West correction of
            serially correlated residuals (0: none).

    Returns:
        ``(x, b, σ_b)``: the parameters, the offsets [N·m] and their std [N·m].
    """
    n, m, p = a.shape
    ind = np.zeros((n, m, m))
    ind[:, np.arange(m), np.arange(m)] = 1.0
    aug = np.concatenate([a, ind], axis=-1) / sigma[None, :, None]
    rhs = (tau / sigma).reshape(-1)
    mat = aug.reshape(n * m, p + m)
    # SVD of the column-scaled regressor itself (not of its normal matrix); directions below
    # OFFSET_RTOL of the largest are not determined by the data: an offset in them (collinear
    # with a gravity column when a crank hardly moves) cannot be told apart, so it is not tested
    scale = np.linalg.norm(mat, axis=0)
    scale[scale == 0.0] = 1.0
    u, sv, vt = np.linalg.svd(mat / scale, full_matrices=False)
    keep = sv > OFFSET_RTOL * sv[0]
    vk = vt[keep]
    sol = (vk.T @ ((u[:, keep].T @ rhs) / sv[keep])) / scale
    resid = rhs - mat @ sol
    s2 = float(resid @ resid) / max(1, n * m - p - m)
    cov = ((vk.T / sv[keep] ** 2) @ vk) / np.outer(scale, scale)
    hidden = np.sum(vt[~keep][:, p:] ** 2, axis=0) > 0.01
    if lag > 0 and segment is not None:
        cov = hac_covariance(aug, resid.reshape(n, m), segment, lag, cov)
    else:
        cov = cov * s2
    # each offset column is 1/σ_i against τ/σ_i: its coefficient is already in N·m
    sb = np.where(hidden, np.inf, np.sqrt(np.maximum(np.diag(cov)[p:], 0.0)))
    return np.asarray(sol[:p], float), np.asarray(sol[p:], float), np.asarray(sb, float)


def torque_offsets(b: FloatArray, sb: FloatArray, tau: FloatArray) -> list[str]:
    """Warnings for motor torques that carry a constant offset the model has no term for.

    An offset (from :func:`offset_fit`) is flagged when it is significant
    (``|b_i| > OFFSET_SIGNIFICANCE σ_b``) and larger than :data:`OFFSET_FRACTION` of the
    motor's RMS torque.

    Args:
        b: offsets per motor [N·m]; sb: their std [N·m]; tau: the torques (N, 3) [N·m].
    """
    out = []
    rms = np.sqrt(np.mean(tau**2, axis=0))
    for i in range(len(b)):
        bi, si = float(b[i]), float(sb[i])
        if abs(bi) > OFFSET_SIGNIFICANCE * si and abs(bi) > OFFSET_FRACTION * float(rms[i]):
            out.append(
                f"motor {i + 1}: the torques carry an offset of {bi:.4g} N·m (± {si:.2g}) that "
                "the model has no term for (sensor zero?): the parameters absorb it; remove it "
                "from the record"
            )
    return out


def friction_issues(names: list[str], values: FloatArray, std: FloatArray) -> list[str]:
    """Friction coefficients below 0 by more than :data:`SIGNIFICANCE` std (any, std 0)."""
    out = []
    for name, v, s in zip(names, values, std, strict=True):
        if v < 0.0 and (v < -SIGNIFICANCE * s or s == 0.0):
            out.append(
                f"friction {name} = {v:.4g} ± {s:.2g} is negative (not physical: friction "
                "dissipates)"
            )
    return out


def pseudo_inertia(p: FloatArray) -> FloatArray:
    """``J`` of Pinocchio's 10 parameters ``m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz`` (at the joint
    origin)."""
    m, h = p[0], p[1:4]
    i_m = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    j = np.zeros((4, 4))
    j[:3, :3] = 0.5 * np.trace(i_m) * np.eye(3) - i_m
    j[:3, 3] = j[3, :3] = h
    j[3, 3] = m
    return j


def _body_reason(p: FloatArray) -> str:
    m, h = float(p[0]), p[1:4]
    if m < 0.0:
        return f"negative mass {m:.4g} kg"
    i_o = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    if m > 0.0:
        i_c = i_o - (float(h @ h) * np.eye(3) - np.outer(h, h)) / m
    else:
        i_c = i_o
    eig = np.linalg.eigvalsh(i_c)
    moments = ", ".join(f"{e:.4g}" for e in eig)
    if eig[0] < 0.0:
        return f"inertia about the centre of mass not positive (principal moments {moments})"
    if eig[0] + eig[1] < eig[2]:
        return f"inertia breaks the triangle inequality (principal moments {moments})"
    return "first moment without the mass to carry it"


def standard_issues(names: list[str], pi: FloatArray, cov: FloatArray | None = None) -> list[str]:
    """Bodies whose standard parameters are not physically consistent (see the module).

    Args:
        names: the standard parameter names ``body.param`` (10 per body).
        pi: the standard parameters.
        cov: their covariance (``None``: no uncertainty, any violation counts).
    """
    out = []
    for b in range(len(pi) // 10):
        p = np.asarray(pi[10 * b : 10 * b + 10], dtype=float)
        j = pseudo_inertia(p)
        scale = max(float(np.max(np.abs(j))), 1e-300)
        w, v = np.linalg.eigh(j)
        lam, vec = float(w[0]), v[:, 0]
        if lam >= -1e-9 * scale:
            continue
        s_lam = 0.0
        if cov is not None:
            grad = np.array([vec @ pseudo_inertia(np.eye(10)[k]) @ vec for k in range(10)])
            c = cov[10 * b : 10 * b + 10, 10 * b : 10 * b + 10]
            s_lam = math.sqrt(max(float(grad @ c @ grad), 0.0))
        if s_lam > 0.0 and lam >= -SIGNIFICANCE * s_lam:
            continue
        body = names[10 * b].split(".")[0]
        out.append(f"body {body}: standard parameters not physical: {_body_reason(p)}")
    return out


def mass_scale_issues(
    names: list[str], values: FloatArray, std: FloatArray, nominal: FloatArray
) -> list[str]:
    """Mass parameters (``*.m`` / ``*.m_b``) more than :data:`MASS_FACTOR` away from the
    nominal design's, beyond :data:`SIGNIFICANCE` std (torques in other units, a wrong
    design or a wrong gear ratio)."""
    out = []
    for name, v, s, v0 in zip(names, values, std, nominal, strict=True):
        if not (name.endswith(".m") or name.endswith(".m_b")) or not v0 > 0.0:
            continue
        ratio = float(v) / float(v0)
        far = ratio > MASS_FACTOR or ratio < 1.0 / MASS_FACTOR
        if far and abs(float(v) - float(v0)) > SIGNIFICANCE * float(s):
            out.append(
                f"{name} = {v:.4g} is {ratio:.3g} times the nominal design's {v0:.4g}: torques "
                "in other units (N·m expected), a wrong gear ratio or the wrong design?"
            )
    return out
