"""Dynamic identification of the closed chain from crank angles and motor torques.

Model (see :mod:`rrs_pin.analysis.ident_regressor`): the motor torques are

``τ_m = W_b(q, q̇, q̈) π_b + Φ(q, q̇; F(π)) θ + e``,

with ``π_b`` the base inertial parameters (rods with mass, the ``full`` structure), ``θ`` the
viscous and Coulomb coefficients of SPEC §6 (per joint class or per joint) and ``F`` the joint
loads, which depend on the reactions and so on the full standard parameters ``π``. The
reactions are not a function of ``π_b`` alone; the loads use the standard parameters closest
to the nominal ones (Euclidean norm) that reproduce ``π_b``: ``π = π_nom + K⁺ (π_b − K π_nom)``.

Estimation: iterate "loads ← parameters, parameters ← weighted least squares" until the
parameters settle. Each motor's rows are weighted by the inverse of its residual standard
deviation (re-estimated at each iteration). The covariance is the Newey-West
(heteroscedasticity and autocorrelation consistent) sandwich of the final weighted problem, with
a lag window of one low-pass cutoff period: the regressor is computed from filtered angles, so
the residual is not white and the plain ``(Aᵀ Σ⁻¹ A)⁻¹`` would understate the uncertainty. The
dependence of the loads on ``π`` is neglected in the covariance. Parameters the data
do not excite (pivoted QR of the scaled regressor: ``|R_kk| < rtol |R_00|``) are kept at their
nominal values and named in a warning.

Physical consistency (:mod:`rrs_pin.analysis.ident_physical`): the model written has friction
coefficients ``≥ 0`` and standard parameters that are a rigid body each (pseudo-inertia
``⪰ 0``). When the closest-to-nominal completion is not physical, a semidefinite completion of
the same base parameters replaces it; when the estimate itself is not physical, it is projected
on the physical set in its own covariance, and a warning gives the distance when the data had
to be overruled by more than :data:`~rrs_pin.analysis.ident_checks.SIGNIFICANCE` σ. The fit
statistics are those of the model written.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from rrs_pin.analysis.ident_checks import (
    SIGNIFICANCE,
    dead_channels,
    friction_issues,
    hac_covariance,
    mass_scale_issues,
    offset_fit,
    standard_issues,
    torque_offsets,
)
from rrs_pin.analysis.ident_data import IdentificationDataError, IdentificationWarning, PreparedData
from rrs_pin.analysis.ident_physical import physical_parameters
from rrs_pin.analysis.ident_regressor import (
    FrictionCoefficients,
    base_parameters,
    chain_regressor,
    coefficients_to_vector,
    consistent_map,
    friction_names,
    friction_regressor,
    joint_loads,
    parameter_scale,
    reactions,
    standard_names,
    standard_parameters,
)
from rrs_pin.analysis.identified_model import (
    IdentifiedModel,
    identified_dynamics,
    identified_trajectory_dynamics,
)
from rrs_pin.analysis.trajectory import check_reachable
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.kinematics import joint_motion
from rrs_pin.mechanisms.rrs.model import RrsChainModel

__all__ = [
    "IdentificationResult",
    "IdentifiedModel",
    "identified_dynamics",
    "identified_trajectory_dynamics",
    "identify",
]

FloatArray = NDArray[np.float64]
STATIC_RATE = 0.02  # [rad/s]: a record whose cranks never move faster is static


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """The identified model and the data it was fitted on (for residual plots).

    Attributes:
        model: the identified model.
        t, segment: sample times and segment indices of the fitted samples.
        tau: measured (filtered) torques (N, 3) [N·m]; tau_fit: the model's, (N, 3).
        tau_nominal: the nominal design's prediction (N, 3) [N·m].
    """

    model: IdentifiedModel
    t: FloatArray
    segment: NDArray[np.int64]
    tau: FloatArray
    tau_fit: FloatArray
    tau_nominal: FloatArray


# ----------------------------------------------------------------------------- estimation
def _unexcited(a: FloatArray, rtol: float) -> NDArray[np.int64]:
    """Columns of ``a`` (scaled to unit norm) that the pivoted QR ranks as dependent."""
    scale = np.linalg.norm(a, axis=0)
    if not np.any(scale > 0.0):
        return np.arange(a.shape[1])
    zero = scale <= 1e-12 * scale.max()
    a_n = a / np.where(zero, 1.0, scale)
    a_n[:, zero] = 0.0
    _, r_mat, perm = scipy.linalg.qr(a_n, mode="economic", pivoting=True)
    d = np.abs(np.diag(r_mat))
    rank = int(np.sum(d > rtol * d[0]))
    return np.sort(perm[rank:])


def _hac_lag(data: PreparedData) -> int:
    """Lag window of the serial-correlation correction: one cutoff period of samples."""
    if not data.rates:
        return 0
    fs = min(r / d for r, d in zip(data.rates, data.decimation, strict=True))
    return math.ceil(fs / data.cutoff)


PHYSICAL_ITERATIONS = 8
"""Load iterations of the constrained least squares, when the estimate is not physical."""

OFFSET_ITERATIONS = 4
"""Load iterations of the offset test's augmented fit."""


def _offsets(
    design: Design,
    data: PreparedData,
    reg: Any,
    w_b: FloatArray,
    x_nom: FloatArray,
    fixed: NDArray[np.intp],
    free: NDArray[np.intp],
    sigma: FloatArray,
    lag: int,
    pi: FloatArray,
    k_pinv: FloatArray,
    pb_nom: FloatArray,
    pi_nom: FloatArray,
    per_joint: bool,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Torque offsets fitted with the parameters, the friction loads iterated with them.

    An offset corrupts the fitted masses; friction columns built from those loads would then
    absorb part of it, so the augmented fit carries its own load iteration (a few steps from
    the nominal loads). Returns ``(b, σ_b, τ)`` for
    :func:`~rrs_pin.analysis.ident_checks.torque_offsets`.
    """
    nb = len(pb_nom)
    pi_o = pi_nom.copy()
    b = sb = np.zeros(3)
    for _ in range(OFFSET_ITERATIONS):
        vv, hh, _ = reactions(design, reg, pi_o)
        m_cr = pi_o.reshape(-1, 10)[[0, 2, 4], 0]
        loads = joint_loads(design, reg.u, vv, hh, np.maximum(m_cr, 0.0))
        a_full = np.concatenate([w_b, friction_regressor(design, reg, loads, per_joint)], -1)
        rhs = data.tau - a_full[..., fixed] @ x_nom[fixed]
        x_free, b, sb = offset_fit(a_full[..., free], rhs, sigma, data.segment, lag)
        x = x_nom.copy()
        x[free] = x_free
        pi_o = pi_nom + k_pinv @ (x[:nb] - pb_nom)
    return b, sb, data.tau


def identify(
    design: Design,
    data: PreparedData,
    per_joint: bool = False,
    max_iter: int = 30,
    tol: float = 1e-9,
    rtol: float = 1e-3,
) -> IdentificationResult:
    """Identify base inertial and friction parameters jointly from prepared records.

    Args:
        design: the nominal mechanism (geometry; nominal values for unexcited parameters).
        data: output of :func:`rrs_pin.analysis.ident_data.prepare_records`.
        per_joint: friction coefficients per joint (18) instead of per class (6).
        max_iter: load ↔ parameter iterations; tol: relative change that ends them.
        rtol: pivot ratio below which a parameter counts as not excited.

    Raises:
        IdentificationDataError: a static record or fewer equations than parameters.
    """
    peak_rate = float(np.max(np.abs(data.xd[:, :2]))) if data.n_samples else 0.0
    mo = joint_motion(design, data.x, data.xd, data.xdd)
    check_reachable(data.x, mo)
    if float(np.max(np.abs(mo.qd))) < STATIC_RATE:
        raise IdentificationDataError(
            f"the record is static (crank rates below {STATIC_RATE} rad/s, platform rates "
            f"{peak_rate:.3g} rad/s): it cannot excite the inertial and friction parameters; "
            "record an exciting trajectory (rrs-pin excite)"
        )
    dead_channels(data.tau, mo.qd, STATIC_RATE)
    cc = RrsChainModel(design, "full")
    base = base_parameters(cc)
    pi_nom = standard_parameters(cc.model)
    k_pinv = consistent_map(design, base.K, pi_nom)
    reg = chain_regressor(cc, mo)
    w_b = reg.W[..., base.independent]
    nb = w_b.shape[-1]
    f_names = friction_names(per_joint)
    th_nom = coefficients_to_vector(FrictionCoefficients.from_design(design), per_joint)
    names = base.names + f_names
    pb_nom = base.K @ pi_nom
    x_nom = np.concatenate([pb_nom, th_nom])
    n, tau = data.n_samples, data.tau

    def loads_of(pi: FloatArray) -> Any:
        vv, hh, _ = reactions(design, reg, pi)
        m_cr = pi.reshape(-1, 10)[[0, 2, 4], 0]  # crank bodies: joints B1, B2, B3
        return joint_loads(design, reg.u, vv, hh, np.maximum(m_cr, 0.0))

    phi_nom = friction_regressor(design, reg, loads_of(pi_nom), per_joint)
    tau_nominal = w_b @ pb_nom + phi_nom @ th_nom
    fixed = _unexcited(np.concatenate([w_b, phi_nom], axis=-1).reshape(3 * n, -1), rtol)
    free = np.setdiff1d(np.arange(len(names)), fixed)
    if 3 * n <= free.size:
        raise IdentificationDataError(
            f"too few samples: {n} samples give {3 * n} equations for {free.size} parameters"
        )
    if fixed.size:
        warnings.warn(
            "the data do not excite these parameters (kept at their nominal values): "
            + ", ".join(names[k] for k in fixed),
            IdentificationWarning,
            stacklevel=2,
        )
    est = x_nom.copy()
    pi = pi_nom.copy()
    sigma = np.ones(3)
    converged = False
    it = 0
    change = math.inf
    a = np.empty(0)
    for it in range(1, max_iter + 1):
        phi = friction_regressor(design, reg, loads_of(pi), per_joint)
        a_full = np.concatenate([w_b, phi], axis=-1)  # (N, 3, P)
        rhs = tau - a_full[..., fixed] @ x_nom[fixed]
        a = a_full[..., free] / sigma[None, :, None]
        sol = np.linalg.lstsq(a.reshape(3 * n, -1), (rhs / sigma).reshape(-1), rcond=None)[0]
        new = x_nom.copy()
        new[free] = sol
        resid = tau - a_full @ new
        dof = max(1.0, 3 * n - free.size) / (3 * n)
        sigma = np.sqrt(np.mean(resid**2, axis=0) / dof)
        sigma = np.maximum(sigma, 1e-12)
        change = float(np.max(np.abs(new - est) / (np.abs(new) + 1e-6)))
        est = new
        pi = pi_nom + k_pinv @ (est[:nb] - pb_nom)
        if change < tol and it > 1:
            converged = True
            break
    phi = friction_regressor(design, reg, loads_of(pi), per_joint)
    a_full = np.concatenate([w_b, phi], axis=-1)
    tau_fit = a_full @ est
    a_w3 = a_full[..., free] / sigma[None, :, None]
    a_w = a_w3.reshape(3 * n, -1)
    cov_free = np.linalg.inv(a_w.T @ a_w)
    resid = tau - a_full @ est
    lag = _hac_lag(data)
    if lag > 0:
        cov_free = hac_covariance(a_w3, resid / sigma, data.segment, lag, cov_free)
    cov = np.zeros((len(names), len(names)))
    cov[np.ix_(free, free)] = cov_free
    std = np.sqrt(np.diag(cov))
    resid = tau - tau_fit
    flags = [] if converged else [
        f"the identification did not converge: relative parameter change {change:.3g} after "
        f"{it} load iterations (tolerance {tol:g}); the parameters are not a solution"
    ]  # fmt: skip
    flags += torque_offsets(*_offsets(design, data, reg, w_b, x_nom, fixed, free, sigma, lag,
                                      pi, k_pinv, pb_nom, pi_nom, per_joint))  # fmt: skip
    cov_std = k_pinv @ cov[:nb, :nb] @ k_pinv.T
    flags += mass_scale_issues(base.names, est[:nb], std[:nb], pb_nom)
    issues = friction_issues(f_names, est[nb:], std[nb:])
    issues += standard_issues(standard_names(cc.model), pi, cov_std)
    rms_unconstrained = float(np.sqrt(np.mean(resid**2)))
    scale = parameter_scale(design, pi_nom)
    phys = physical_parameters(base.K, pi_nom, scale, pi, est, cov, free, names, metric=a_w.T @ a_w)
    for _ in range(PHYSICAL_ITERATIONS if phys.projected else 0):
        # constrained least squares at the loads of the projected parameters, until they settle
        phi = friction_regressor(design, reg, loads_of(phys.standard), per_joint)
        a_full = np.concatenate([w_b, phi], axis=-1)
        rhs = tau - a_full[..., fixed] @ x_nom[fixed]
        a_w = (a_full[..., free] / sigma[None, :, None]).reshape(3 * n, -1)
        ls = x_nom.copy()
        ls[free] = np.linalg.lstsq(a_w, (rhs / sigma).reshape(-1), rcond=None)[0]
        pi_ls = pi_nom + k_pinv @ (ls[:nb] - pb_nom)
        before = np.concatenate([phys.base, phys.friction])
        phys = physical_parameters(
            base.K, pi_nom, scale, pi_ls, ls, cov, free, names, metric=a_w.T @ a_w
        )
        after = np.concatenate([phys.base, phys.friction])
        if np.max(np.abs(after - before) / (np.abs(after) + 1e-6)) < 1e-6:
            break
    if phys.completed:
        est = np.concatenate([phys.base, phys.friction])
        pi = phys.standard
        phi = friction_regressor(design, reg, loads_of(pi), per_joint)
        a_full = np.concatenate([w_b, phi], axis=-1)
        tau_fit = a_full @ est
        resid = tau - tau_fit
    if phys.projected and phys.moved and abs(phys.moved[0][1]) > SIGNIFICANCE:
        moved = ", ".join(f"{name} {s:+.1f}σ" for name, s in phys.moved[:4])
        flags.append(
            "the unconstrained fit is not physical ("
            + ("; ".join(issues) or "beyond its uncertainty")
            + "): the model "
            f"written is the nearest physically consistent one (χ² = {phys.chi2:.3g} over "
            f"{free.size} parameters; moved: {moved}; RMS residual {rms_unconstrained:.4g} → "
            f"{float(np.sqrt(np.mean(resid**2))):.4g} N·m). A large χ² means the model does "
            "not fit the record: calibrate the geometry first (rrs-pin calibrate), check the "
            "torque constants and gear ratios"
        )
    for text in flags:
        warnings.warn(text, IdentificationWarning, stacklevel=2)
    a_s = a_full[..., free].reshape(3 * n, -1)
    scale = np.linalg.norm(a_s, axis=0)
    fit = {
        "samples": n,
        "equations": 3 * n,
        "parameters_identified": int(free.size),
        "iterations": it,
        "converged": converged,
        "rms_residual_Nm": np.sqrt(np.mean(resid**2, axis=0)).tolist(),
        "rms_residual_total_Nm": float(np.sqrt(np.mean(resid**2))),
        "rms_nominal_error_Nm": np.sqrt(np.mean((tau - tau_nominal) ** 2, axis=0)).tolist(),
        "rms_nominal_error_total_Nm": float(np.sqrt(np.mean((tau - tau_nominal) ** 2))),
        "relative_residual": float(np.linalg.norm(resid) / max(np.linalg.norm(tau), 1e-300)),
        "sigma_Nm": sigma.tolist(),
        "condition_number": float(np.linalg.cond(a_s)),
        "condition_number_scaled": float(np.linalg.cond(a_s / scale)),
        "cutoff_Hz": data.cutoff,
        "sample_rates_Hz": list(data.rates),
        "decimation": list(data.decimation),
        "notes": list(data.notes),
        "last_relative_change": change,
        "physical": phys.summary() | {"rms_residual_unconstrained_Nm": rms_unconstrained},
        "flags": flags,
    }
    model = IdentifiedModel(
        design=design,
        base_names=list(base.names),
        base_meanings=list(base.meanings),
        base_values=est[:nb].copy(),
        base_std=std[:nb].copy(),
        friction_names=f_names,
        friction_values=est[nb:].copy(),
        friction_std=std[nb:].copy(),
        per_joint=per_joint,
        covariance=cov,
        standard=pi,
        fixed=[names[k] for k in fixed],
        fit=fit,
    )
    return IdentificationResult(model, data.t, data.segment, tau, tau_fit, tau_nominal)
