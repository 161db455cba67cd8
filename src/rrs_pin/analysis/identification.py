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
the same base parameters replaces it. When the estimate itself is not physical, the constrained
least squares replaces it, with the loads iterated (:data:`PHYSICAL_ITERATIONS`); a warning
gives its distance χ² to the least squares at the same loads, in the covariance, when a
parameter moved by more than :data:`~rrs_pin.analysis.ident_checks.SIGNIFICANCE` σ. The
residuals reported are those of the model written (σ, the covariance and the condition
numbers: the unconstrained fit's).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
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
    BaseParameters,
    FrictionCoefficients,
    base_parameters,
    chain_regressor,
    closest_map,
    coefficients_to_vector,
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
    "FitOutcome",
    "FitProblem",
    "IdentificationResult",
    "IdentifiedModel",
    "check_moving",
    "fit_parameters",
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

PHYSICAL_TOL = 1e-2
"""Change of every parameter, in its standard deviations, that ends those iterations."""

OFFSET_ITERATIONS = 4
"""Load iterations of the offset test's augmented fit."""


@dataclass(frozen=True, eq=False)
class FitProblem:
    """What the estimation needs of a mechanism, whatever its structure.

    Attributes:
        w_b: base-parameter regressor (N, n, nb) along the record.
        phi_of: standard parameters π → friction regressor (N, n, F) at the loads of π.
        base: the base parameters (``K``, names, meanings).
        pi_nom: nominal standard parameters (P,); scale: their scales (P,)
            (:func:`~rrs_pin.analysis.ident_regressor.parameter_scale`).
        theta_nom: nominal friction parameters (F,); friction_names: their names.
        standard_names: names of the standard parameters.
        qd: actuated rates (N, n) (the static and dead-channel tests).
    """

    w_b: FloatArray
    phi_of: Callable[[FloatArray], FloatArray]
    base: BaseParameters
    pi_nom: FloatArray
    scale: FloatArray
    theta_nom: FloatArray
    friction_names: list[str]
    standard_names: list[str]
    qd: FloatArray


@dataclass(frozen=True, eq=False)
class FitOutcome:
    """The estimate of :func:`fit_parameters` (base then friction parameters).

    Attributes:
        values, std: estimates and standard deviations; covariance: of both.
        standard: standard parameters consistent with the base ones (physical).
        fixed: names of the parameters kept nominal; fit: the statistics of the JSON's ``fit``.
        tau_fit, tau_nominal: the model's and the nominal prediction of the record (N, n).
    """

    values: FloatArray
    std: FloatArray
    covariance: FloatArray
    standard: FloatArray
    fixed: list[str]
    fit: dict[str, Any]
    tau_fit: FloatArray
    tau_nominal: FloatArray


def _offsets(
    prob: FitProblem,
    data: PreparedData,
    fixed: NDArray[np.intp],
    free: NDArray[np.intp],
    x_nom: FloatArray,
    sigma: FloatArray,
    lag: int,
    k_pinv: FloatArray,
    pb_nom: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Torque offsets fitted with the parameters, the friction loads iterated with them.

    An offset corrupts the fitted masses; friction columns built from those loads would then
    absorb part of it, so the augmented fit carries its own load iteration (a few steps from
    the nominal loads). Returns ``(b, σ_b, τ)`` for
    :func:`~rrs_pin.analysis.ident_checks.torque_offsets`.
    """
    nb = len(pb_nom)
    pi_o = prob.pi_nom.copy()
    b = sb = np.zeros(data.tau.shape[1])
    for _ in range(OFFSET_ITERATIONS):
        a_full = np.concatenate([prob.w_b, prob.phi_of(pi_o)], -1)
        rhs = data.tau - a_full[..., fixed] @ x_nom[fixed]
        x_free, b, sb = offset_fit(a_full[..., free], rhs, sigma, data.segment, lag)
        x = x_nom.copy()
        x[free] = x_free
        pi_o = prob.pi_nom + k_pinv @ (x[:nb] - pb_nom)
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
    mo = joint_motion(design, data.x, data.xd, data.xdd)
    check_reachable(data.x, mo)
    check_moving(data, mo.qd)
    cc = RrsChainModel(design, "full")
    base = base_parameters(cc)
    pi_nom = standard_parameters(cc.model)
    reg = chain_regressor(cc, mo)

    def phi_of(pi: FloatArray) -> FloatArray:
        vv, hh, _ = reactions(design, reg, pi)
        m_cr = pi.reshape(-1, 10)[[0, 2, 4], 0]  # crank bodies: joints B1, B2, B3
        loads = joint_loads(design, reg.u, vv, hh, np.maximum(m_cr, 0.0))
        return friction_regressor(design, reg, loads, per_joint)

    prob = FitProblem(
        w_b=reg.W[..., base.independent],
        phi_of=phi_of,
        base=base,
        pi_nom=pi_nom,
        scale=parameter_scale(design, pi_nom),
        theta_nom=coefficients_to_vector(FrictionCoefficients.from_design(design), per_joint),
        friction_names=friction_names(per_joint),
        standard_names=standard_names(cc.model),
        qd=mo.qd,
    )
    out = fit_parameters(prob, data, max_iter, tol, rtol)
    nb = len(base.names)
    model = IdentifiedModel(
        design=design,
        base_names=list(base.names),
        base_meanings=list(base.meanings),
        base_values=out.values[:nb].copy(),
        base_std=out.std[:nb].copy(),
        friction_names=prob.friction_names,
        friction_values=out.values[nb:].copy(),
        friction_std=out.std[nb:].copy(),
        per_joint=per_joint,
        covariance=out.covariance,
        standard=out.standard,
        fixed=out.fixed,
        fit=out.fit,
    )
    return IdentificationResult(model, data.t, data.segment, data.tau, out.tau_fit,
                                out.tau_nominal)  # fmt: skip


def check_moving(data: PreparedData, qd: FloatArray) -> None:
    """Refuse a static record and a dead torque channel (actuated rates ``qd`` (N, n)).

    Raises:
        IdentificationDataError: the actuators never move faster than :data:`STATIC_RATE`,
            or a torque channel is constant while its actuator moves.
    """
    peak_rate = float(np.max(np.abs(data.xd[:, :2]))) if data.n_samples else 0.0
    if float(np.max(np.abs(qd))) < STATIC_RATE:
        raise IdentificationDataError(
            f"the record is static (crank rates below {STATIC_RATE} rad/s, platform rates "
            f"{peak_rate:.3g} rad/s): it cannot excite the inertial and friction parameters; "
            "record an exciting trajectory (rrs-pin excite)"
        )
    dead_channels(data.tau, qd, STATIC_RATE)


def fit_parameters(
    prob: FitProblem,
    data: PreparedData,
    max_iter: int = 30,
    tol: float = 1e-9,
    rtol: float = 1e-3,
) -> FitOutcome:
    """The estimation of the module docstring on any mechanism's regressors.

    Raises:
        IdentificationDataError: fewer equations than parameters.
    """
    base, pi_nom, w_b = prob.base, prob.pi_nom, prob.w_b
    k_pinv = closest_map(base.K, prob.scale)
    nb = w_b.shape[-1]
    f_names = prob.friction_names
    th_nom = prob.theta_nom
    names = base.names + f_names
    pb_nom = base.K @ pi_nom
    x_nom = np.concatenate([pb_nom, th_nom])
    n, tau = data.n_samples, data.tau
    n_a = tau.shape[1]

    phi_nom = prob.phi_of(pi_nom)
    tau_nominal = w_b @ pb_nom + phi_nom @ th_nom
    fixed = _unexcited(np.concatenate([w_b, phi_nom], axis=-1).reshape(n_a * n, -1), rtol)
    free = np.setdiff1d(np.arange(len(names)), fixed)
    if n_a * n <= free.size:
        raise IdentificationDataError(
            f"too few samples: {n} samples give {n_a * n} equations for {free.size} parameters"
        )
    if fixed.size:
        warnings.warn(
            "the data do not excite these parameters (kept at their nominal values): "
            + ", ".join(names[k] for k in fixed),
            IdentificationWarning,
            stacklevel=3,
        )
    est = x_nom.copy()
    pi = pi_nom.copy()
    sigma = np.ones(n_a)
    converged = False
    it = 0
    change = math.inf
    a = np.empty(0)
    for it in range(1, max_iter + 1):
        phi = prob.phi_of(pi)
        a_full = np.concatenate([w_b, phi], axis=-1)  # (N, n, P)
        rhs = tau - a_full[..., fixed] @ x_nom[fixed]
        a = a_full[..., free] / sigma[None, :, None]
        sol = np.linalg.lstsq(a.reshape(n_a * n, -1), (rhs / sigma).reshape(-1), rcond=None)[0]
        new = x_nom.copy()
        new[free] = sol
        resid = tau - a_full @ new
        dof = max(1.0, n_a * n - free.size) / (n_a * n)
        sigma = np.sqrt(np.mean(resid**2, axis=0) / dof)
        sigma = np.maximum(sigma, 1e-12)
        change = float(np.max(np.abs(new - est) / (np.abs(new) + 1e-6)))
        est = new
        pi = pi_nom + k_pinv @ (est[:nb] - pb_nom)
        if change < tol and it > 1:
            converged = True
            break
    phi = prob.phi_of(pi)
    a_full = np.concatenate([w_b, phi], axis=-1)
    tau_fit = a_full @ est
    a_w3 = a_full[..., free] / sigma[None, :, None]
    a_w = a_w3.reshape(n_a * n, -1)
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
    flags += torque_offsets(*_offsets(prob, data, fixed, free, x_nom, sigma, lag, k_pinv,
                                      pb_nom))  # fmt: skip
    cov_std = k_pinv @ cov[:nb, :nb] @ k_pinv.T
    flags += mass_scale_issues(base.names, est[:nb], std[:nb], pb_nom)
    issues = friction_issues(f_names, est[nb:], std[nb:])
    issues += standard_issues(prob.standard_names, pi, cov_std)
    rms_unconstrained = float(np.sqrt(np.mean(resid**2)))
    scale = prob.scale
    phys = physical_parameters(base.K, pi_nom, scale, pi, est, cov, free, names, metric=a_w.T @ a_w)
    replaced, projected, settled = phys.completed or phys.projected, phys.projected, True
    if phys.projected:
        settled = False
        for _ in range(PHYSICAL_ITERATIONS):
            # constrained least squares at the loads of the physical parameters, until they
            # settle (the last pass may find the least squares physical: then it is written)
            phi = prob.phi_of(phys.standard)
            a_full = np.concatenate([w_b, phi], axis=-1)
            rhs = tau - a_full[..., fixed] @ x_nom[fixed]
            a_w = (a_full[..., free] / sigma[None, :, None]).reshape(n_a * n, -1)
            ls = x_nom.copy()
            ls[free] = np.linalg.lstsq(a_w, (rhs / sigma).reshape(-1), rcond=None)[0]
            pi_ls = pi_nom + k_pinv @ (ls[:nb] - pb_nom)
            before = np.concatenate([phys.base, phys.friction])
            phys = physical_parameters(
                base.K, pi_nom, scale, pi_ls, ls, cov, free, names, metric=a_w.T @ a_w
            )
            projected |= phys.projected
            after = np.concatenate([phys.base, phys.friction])
            # settled in the parameters' own uncertainty (a coefficient held at 0 by its bound
            # moves at the solver's precision, which no relative test would call settled)
            change_p = float(np.max(np.abs(after - before)[free] / std[free]))
            if change_p < PHYSICAL_TOL:
                settled = True
                break
        if not settled:
            flags.append(
                "the physically consistent fit did not settle: parameter change "
                f"{change_p:.3g} σ after {PHYSICAL_ITERATIONS} load iterations (tolerance "
                f"{PHYSICAL_TOL:g} σ)"
            )
    if replaced:
        est = np.concatenate([phys.base, phys.friction])
        pi = phys.standard
        phi = prob.phi_of(pi)
        a_full = np.concatenate([w_b, phi], axis=-1)
        tau_fit = a_full @ est
        resid = tau - tau_fit
    # the cost of the constraints: the written parameters against the least squares at the
    # same loads (the last pass); the loads' own change is not the data being overruled
    chi2, moved_by = (phys.chi2, phys.moved) if phys.projected else (0.0, [])
    if projected and moved_by and abs(moved_by[0][1]) > SIGNIFICANCE:
        moved = ", ".join(f"{name} {s:+.1f}σ" for name, s in moved_by[:4])
        flags.append(
            "the unconstrained fit is not physical ("
            + ("; ".join(issues) or "beyond its uncertainty")
            + "): the model "
            f"written is the nearest physically consistent one (χ² = {chi2:.3g} from the least "
            f"squares at the same loads, over "
            f"{free.size} parameters; moved: {moved}; RMS residual {rms_unconstrained:.4g} → "
            f"{float(np.sqrt(np.mean(resid**2))):.4g} N·m). A large χ² means the model does "
            "not fit the record: calibrate the geometry first (rrs-pin calibrate), check the "
            "torque constants and gear ratios"
        )
    for text in flags:
        warnings.warn(text, IdentificationWarning, stacklevel=3)
    a_s = a_full[..., free].reshape(n_a * n, -1)
    scale = np.linalg.norm(a_s, axis=0)
    fit = {
        "samples": n,
        "equations": n_a * n,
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
        "physical": {
            "standard_completed_by_sdp": bool(phys.completed),
            "projected": bool(projected),
            "settled": settled,
            "chi2": chi2,  # from the least squares at the same loads, in its covariance
            "moved_sigma": dict(moved_by),
            "rms_residual_unconstrained_Nm": rms_unconstrained,
        },
        "flags": flags,
    }
    return FitOutcome(est, std, cov, pi, [names[k] for k in fixed], fit, tau_fit, tau_nominal)
