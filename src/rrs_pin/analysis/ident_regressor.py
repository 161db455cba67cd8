"""Regressors of the closed chain for identification: inertial (projected) and friction.

Inertial part. Pinocchio's joint-torque regressor of the open tree, ``τ = Y(q, v, a) π``
(``π``: the 10 standard parameters ``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz,
I_zz)`` of every body, inertia about the joint frame origin, in joint axes), is projected on
the cranks through the null-space basis ``G`` of the sphere constraints (``v = G q̇``):

``Q = Gᵀ Y π = W π``,

and the sphere reactions follow from the passive rows, ``J_pᵀ λ = Y_p π``, so they are linear
in ``π`` too: ``λ = Λ π`` (``Λ = J_p⁻ᵀ Y_p``, world-frame rows; the force of rod ``i`` on the
platform is ``−λ_i``).

Base parameters. The columns of ``W`` are linearly dependent: a rank-revealing QR with column
pivoting (``scipy.linalg.qr(pivoting=True)``) of ``W`` stacked over random states picks ``r``
independent standard parameters; each base parameter is one of them plus a fixed linear
combination of the dependent ones, ``π_b = π_1 + β π_2 = K π``, and ``W π = W_1 π_b``.

Friction part (SPEC §6). Each joint's torque ``M_f = −(c w + μ (d/2) F w/√(|w|² + ε²))`` is
linear in ``c`` and ``μ`` for given loads ``F``; projected by virtual power on the cranks,
``Q_f = Φ(q̇, F) θ`` with ``θ`` the viscous and Coulomb coefficients per joint class
(``R``: actuated ``B_i``, ``r``: passive ``C_i``, ``s``: spheres ``A_i``) or per joint.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from rrs_pin.analysis.projected_dynamics import _sphere_jacobian, _split_reactions, pinocchio_state
from rrs_pin.core.conditioning import SINGULAR_RCOND, reciprocal_condition, singular_stack
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.friction import FrictionLoads, FrictionResult
from rrs_pin.mechanisms.rrs.geometry import leg_frames
from rrs_pin.mechanisms.rrs.kinematics import JointMotion, joint_motion
from rrs_pin.mechanisms.rrs.model import RrsChainModel

__all__ = [
    "FRICTION_CLASSES",
    "INERTIAL_NAMES",
    "BaseParameters",
    "ChainRegressor",
    "FrictionCoefficients",
    "base_parameters",
    "base_parameters_of",
    "chain_regressor",
    "closest_map",
    "consistent_map",
    "friction_drive",
    "friction_names",
    "friction_regressor",
    "friction_torques",
    "joint_loads",
    "parameter_scale",
    "reactions",
    "set_standard_parameters",
    "standard_names",
    "standard_parameters",
]

FloatArray = NDArray[np.float64]

INERTIAL_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Pinocchio's order of the 10 standard parameters of a body (inertia at the joint origin)."""

FRICTION_CLASSES = ("R", "r", "s")
"""Joint classes of SPEC §6: ``R`` actuated B_i, ``r`` passive revolute C_i, ``s`` sphere A_i."""

_JOINT_OF_CLASS = {"R": "B", "r": "C", "s": "A"}


# ----------------------------------------------------------------------------- standard parameters
def _bodies(model: pin.Model) -> list[str]:
    body = {"B": "crank", "C": "rod", "platform_joint": "platform"}
    out = []
    for j in range(1, model.njoints):
        name = model.names[j]
        out.append(body["platform_joint"] if name == "platform_joint" else body[name[0]] + name[1:])
    return out


def standard_names(model: pin.Model) -> list[str]:
    """Names ``body.param`` of the standard parameters, e.g. ``crank1.mx``, ``platform.Izz``."""
    return [f"{b}.{p}" for b in _bodies(model) for p in INERTIAL_NAMES]


def standard_parameters(model: pin.Model) -> FloatArray:
    """The standard parameters of every moving body of the tree, (10 n_bodies,)."""
    return np.concatenate(
        [np.asarray(model.inertias[j].toDynamicParameters()) for j in range(1, model.njoints)]
    )


def set_standard_parameters(model: pin.Model, pi: ArrayLike) -> None:
    """Write standard parameters into a model's body inertias (in place).

    A massless body (``m = 0``, e.g. the paper model's rods) must have a zero first moment;
    its inertia is then the rotational part alone (``FromDynamicParameters`` divides by ``m``).

    Raises:
        ValueError: a massless body with a non-zero first moment (not a rigid body).
    """
    p = np.asarray(pi, dtype=float).reshape(model.njoints - 1, 10)
    for j in range(1, model.njoints):
        pj = p[j - 1]
        if pj[0] != 0.0:
            model.inertias[j] = pin.Inertia.FromDynamicParameters(pj)
            continue
        if np.any(pj[1:4] != 0.0):
            raise ValueError(f"body {j}: zero mass with a non-zero first moment {pj[1:4]}")
        ixx, ixy, iyy, ixz, iyz, izz = pj[4:]
        rot = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        model.inertias[j] = pin.Inertia(0.0, np.zeros(3), rot)


# ----------------------------------------------------------------------------- inertial regressor
class ChainRegressor(NamedTuple):
    """Regressors and kinematics of sampled motions (leading axis N).

    Attributes:
        W: crank-torque regressor ``Q = W π``, (N, 3, P).
        Lam: constraint-force regressor ``λ = Λ π``, (N, 9, P) (world rows, leg-major).
        u: rod angles (N, 3) [rad]; qd, ud: crank and rod rates (N, 3) [rad/s].
        omega: platform angular velocity (N, 3) (base frame) [rad/s].
        J_u, J_omega: ``u̇ = J_u q̇``, ``ω = J_ω q̇`` (N, 3, 3), from ``G``.
    """

    W: FloatArray
    Lam: FloatArray
    u: FloatArray
    qd: FloatArray
    ud: FloatArray
    omega: FloatArray
    J_u: FloatArray
    J_omega: FloatArray


def chain_regressor(cc: RrsChainModel, motion: JointMotion) -> ChainRegressor:
    """``W = Gᵀ Y`` and ``Λ = J_p⁻ᵀ Y_p`` at every sample of a joint motion.

    Raises:
        SingularConfiguration: where the passive block of the constraint Jacobian is singular.
    """
    st = pinocchio_state(cc, motion)
    model = cc.model
    n = st.q.shape[0]
    pdata = model.createData()
    n_par = 10 * (model.njoints - 1)
    y = np.empty((n, model.nv, n_par))
    joint_jac = np.empty((n, 6, model.nv))
    for j in range(n):
        y[j] = pin.computeJointTorqueRegressor(model, pdata, st.q[j], st.v[j], st.a[j])
        pin.computeJointJacobians(model, pdata, st.q[j])  # the regressor leaves oMi stale
        joint_jac[j] = pdata.J
    jac = _sphere_jacobian(cc, joint_jac, motion.points)  # (N, 9, nv), world rows
    act, pas = cc.actuated_v, cc.passive_v
    j_p = jac[:, :, pas]
    rcond = reciprocal_condition(j_p)
    if not np.all(rcond > SINGULAR_RCOND):  # the rule of core/conditioning.py
        k = int(np.argmin(rcond))
        raise singular_stack("constraint", j_p[k], f"the passive sphere Jacobian (sample {k})")
    j_p_inv = np.linalg.inv(j_p)
    g_all = np.zeros((n, model.nv, 3))
    g_all[:, act, np.arange(3)] = 1.0
    g_all[:, pas, :] = -j_p_inv @ jac[:, :, act]
    w = np.swapaxes(g_all, -1, -2) @ y
    lam = np.swapaxes(j_p_inv, -1, -2) @ y[:, pas, :]
    pv = cc.platform_v.start
    j_u = g_all[:, cc.knee_v, :] + np.eye(3)
    j_w = motion.rotation @ g_all[:, pv + 3 : pv + 6, :]
    return ChainRegressor(w, lam, motion.u, motion.qd, motion.ud, motion.omega, j_u, j_w)


def reactions(
    design: Design, reg: ChainRegressor, pi: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(V, H, force)`` of SPEC §6 for standard parameters ``π``: (N, 3), (N, 3), (N, 3, 3) [N]."""
    lam = reg.Lam @ np.asarray(pi, dtype=float)
    force = -lam.reshape(-1, 3, 3)
    v, h, _ = _split_reactions(design, reg.u, force)
    return v, h, force


def joint_loads(
    design: Design, u: FloatArray, v: FloatArray, h: FloatArray, crank_mass: ArrayLike
) -> FrictionLoads:
    """Loads of SPEC §6 with one crank mass per leg [kg] (the crank weight enters ``B_i``)."""
    e_r, _ = leg_frames(design)
    g = np.asarray(design.gravity, dtype=float)
    m = np.asarray(crank_mass, dtype=float)
    f_r = -v * np.cos(u) + m * (e_r @ g)
    f_z = v * np.sin(u) + m * g[2]
    return FrictionLoads(np.hypot(f_r, f_z), np.abs(v), np.hypot(h, v))


# ----------------------------------------------------------------------------- base parameters
class BaseParameters(NamedTuple):
    """Base parameters of the projected regressor.

    Attributes:
        independent: indices of the standard parameters kept (r,), in pivoting order.
        dependent: indices of the others.
        beta: (r, n_dep): ``π_b = π[independent] + beta @ π[dependent]``.
        K: (r, P) the map ``π_b = K π``.
        names: name of each base parameter (its leading standard parameter).
        meanings: each base parameter written as a combination of standard parameters.
        singular_values: of the column-scaled random-state regressor (diagnostic).
    """

    independent: NDArray[np.int64]
    dependent: NDArray[np.int64]
    beta: FloatArray
    K: FloatArray
    names: list[str]
    meanings: list[str]
    singular_values: FloatArray


def _random_motion(design: Design, n: int, seed: int) -> JointMotion:
    """Random states inside the real-joint workspace (poses near home, random rates)."""
    rng = np.random.default_rng(seed)
    x = np.column_stack(
        [
            rng.uniform(-0.35, 0.35, n),
            rng.uniform(-0.35, 0.35, n),
            rng.uniform(design.z_home - 0.12, design.z_home - 0.03, n),
        ]
    )
    xd = rng.normal(0.0, 1.0, (n, 3)) * np.array([1.0, 1.0, 0.1])
    xdd = rng.normal(0.0, 3.0, (n, 3)) * np.array([1.0, 1.0, 0.1])
    return joint_motion(design, x, xd, xdd)


def _priority(model: pin.Model) -> list[int]:
    """Standard-parameter indices, platform first, then cranks, then rods."""
    bodies = _bodies(model)
    rank = {"platform": 0, "crank": 1, "rod": 2}
    order = sorted(range(len(bodies)), key=lambda b: (rank[bodies[b].rstrip("123")], b))
    return [10 * b + k for b in order for k in range(10)]


def base_parameters(
    cc: RrsChainModel, n_states: int = 120, seed: int = 0, rtol: float = 1e-8
) -> BaseParameters:
    """Base parameters by QR with column pivoting of ``W`` over random states.

    Args:
        cc: the closed-chain model (its structure; the inertias do not matter).
        n_states: random states stacked (each gives 3 rows).
        seed: of the random states.
        rtol: a pivot ``|R_kk| ≤ rtol |R_00|`` ends the rank.
    """
    n_par = 10 * (cc.model.njoints - 1)
    w = chain_regressor(cc, _random_motion(cc.design, n_states, seed)).W.reshape(-1, n_par)
    return base_parameters_of(w, _priority(cc.model), standard_names(cc.model), rtol)


def base_parameters_of(
    w: FloatArray, order: list[int], names_std: list[str], rtol: float = 1e-8
) -> BaseParameters:
    """Base parameters of a stacked regressor ``w`` (rows, P) of any chain.

    Args:
        w: the projected regressor ``Gᵀ Y`` of random states, stacked.
        order: the standard-parameter indices in order of priority (the independent columns
            are chosen greedily in this order, so that each base parameter leads with the
            most physical standard parameter).
        names_std: names of the standard parameters.
        rtol: a pivot ``|R_kk| ≤ rtol |R_00|`` ends the rank.
    """
    n_par = w.shape[1]
    scale = np.linalg.norm(w, axis=0)
    used = scale > rtol * scale.max()
    w_n = np.where(used, w / np.where(used, scale, 1.0), 0.0)
    # the rank from the pivoted QR; the choice of the independent columns greedy in the
    # priority order, so that each base parameter leads with the most physical standard one
    _, r_piv, _ = scipy.linalg.qr(w_n, mode="economic", pivoting=True)
    d_piv = np.abs(np.diag(r_piv))
    rank = int(np.sum(d_piv > rtol * d_piv[0]))
    _, r_ord = scipy.linalg.qr(w_n[:, order], mode="economic")
    d_ord = np.abs(np.diag(r_ord))
    keep = d_ord > np.sqrt(rtol) * d_piv[0]
    if int(np.sum(keep)) != rank:  # fall back to the pivoted choice
        _, _, perm = scipy.linalg.qr(w_n, mode="economic", pivoting=True)
        ind = np.sort(perm[:rank])
    else:
        ind = np.asarray(order)[keep]
    dep = np.setdiff1d(np.arange(n_par), ind)
    # π_b = π_ind + β π_dep with W_dep = W_ind β (exact up to round-off)
    beta = np.linalg.lstsq(w[:, ind], w[:, dep], rcond=None)[0]
    beta[np.abs(beta) < 1e-9 * max(1.0, float(np.abs(beta).max(initial=0.0)))] = 0.0
    k_map = np.zeros((rank, w.shape[1]))
    k_map[np.arange(rank), ind] = 1.0
    k_map[:, dep] = beta
    names, meanings = [], []
    for k in range(rank):
        terms = [names_std[ind[k]]]
        for c, jdx in zip(beta[k], dep, strict=True):
            if c != 0.0:
                terms.append(f"{'+' if c > 0 else '-'} {abs(c):.6g} {names_std[jdx]}")
        names.append(names_std[ind[k]] + ("_b" if len(terms) > 1 else ""))
        meanings.append(" ".join(terms))
    sv = np.linalg.svd(w_n[:, ind], compute_uv=False)
    return BaseParameters(ind, dep, np.asarray(beta, dtype=float), k_map, names, meanings, sv)


# ----------------------------------------------------------------------------- friction
class FrictionCoefficients(NamedTuple):
    """Friction coefficients per joint: rows = class (R, r, s), columns = leg (1, 2, 3).

    Attributes:
        c: viscous coefficients (3, 3) [N·m·s/rad].
        mu: equivalent Coulomb coefficients ``μ_j`` (3, 3) [-].
    """

    c: FloatArray
    mu: FloatArray

    @classmethod
    def from_design(cls, design: Design) -> FrictionCoefficients:
        """The design's per-class coefficients (SPEC §6) on every leg."""
        f = design.friction
        c = np.repeat(np.array([[f.c_R], [f.c_r], [f.c_s]]), 3, axis=1)
        mu = np.repeat(np.array([[f.mu_R], [f.mu_r], [f.mu_s]]), 3, axis=1)
        return cls(c, mu)


def friction_names(per_joint: bool = False) -> list[str]:
    """Names of the friction parameters: ``c_R, c_r, c_s, mu_R, mu_r, mu_s`` (or per joint)."""
    if not per_joint:
        return [f"{k}_{j}" for k in ("c", "mu") for j in FRICTION_CLASSES]
    return [
        f"{k}_{_JOINT_OF_CLASS[j]}{leg}"
        for k in ("c", "mu")
        for j in FRICTION_CLASSES
        for leg in (1, 2, 3)
    ]


def friction_torques(
    design: Design, reg: ChainRegressor, loads: FrictionLoads, coeffs: FrictionCoefficients
) -> FrictionResult:
    """Joint friction torques and the drive torques ``Q_f`` (SPEC §6), per-joint coefficients.

    The same virtual-power projection as :func:`rrs_pin.mechanisms.rrs.friction.joint_friction`
    (which it reproduces for per-class coefficients), with the loads given.
    """
    return friction_drive(design, reg.qd, reg.ud, reg.omega, reg.J_u, reg.J_omega, loads, coeffs)


def friction_drive(
    design: Design,
    qd: FloatArray,
    ud: FloatArray,
    omega: FloatArray,
    J_u: FloatArray,
    J_omega: FloatArray,
    loads: FrictionLoads,
    coeffs: FrictionCoefficients,
) -> FrictionResult:
    """:func:`friction_torques` from the rates and Jacobians themselves, S + (3,) / S + (3, 3).

    Args:
        qd, ud: crank and rod rates [rad/s]; omega: platform angular velocity (base frame).
        J_u, J_omega: ``u̇ = J_u q̇``, ``ω = J_ω q̇``.
        loads: joint loads [N]; coeffs: per-joint coefficients.
    """
    fr = design.friction
    eps2 = fr.epsilon() ** 2
    _, n = leg_frames(design)
    c, mu = np.asarray(coeffs.c, dtype=float), np.asarray(coeffs.mu, dtype=float)
    qd, ud, omega = (np.asarray(a, dtype=float) for a in (qd, ud, omega))
    j_u, j_w = np.asarray(J_u, dtype=float), np.asarray(J_omega, dtype=float)
    w_b = qd
    w_c = ud - qd
    w_a = omega[..., None, :] - ud[..., :, None] * n
    k_b = c[0] + mu[0] * 0.5 * fr.d_R * loads.B / np.sqrt(w_b * w_b + eps2)
    k_c = c[1] + mu[1] * 0.5 * fr.d_r * loads.C / np.sqrt(w_c * w_c + eps2)
    s_a = np.sum(w_a * w_a, axis=-1)
    k_a = c[2] + mu[2] * 0.5 * fr.d_s * loads.A / np.sqrt(s_a + eps2)
    m_b, m_c, m_a = -k_b * w_b, -k_c * w_c, -k_a[..., None] * w_a
    qf = -m_b + m_c
    qf = qf - np.einsum("...ij,...i->...j", j_u, m_c)
    qf = qf - np.einsum("...kj,...ik->...j", j_w, m_a)
    qf = qf + np.einsum("...ij,...i->...j", j_u, np.einsum("...ik,ik->...i", m_a, n))
    return FrictionResult(
        qf, w_b.copy(), w_c, w_a, m_b, m_c, m_a, k_b * w_b**2, k_c * w_c**2, k_a * s_a, loads
    )


def friction_regressor(
    design: Design, reg: ChainRegressor, loads: FrictionLoads, per_joint: bool = False
) -> FloatArray:
    """``Φ`` with ``Q_f = Φ θ``, (N, 3, 6) per class or (N, 3, 18) per joint.

    Columns in the order of :func:`friction_names`; built from :func:`friction_torques`, which
    is linear in the coefficients.
    """
    cols = []
    for kind in ("c", "mu"):
        for cls_idx in range(3):
            legs = [(0, 1, 2)] if not per_joint else [(0,), (1,), (2,)]
            for sel in legs:
                unit = np.zeros((3, 3))
                unit[cls_idx, list(sel)] = 1.0
                zero = np.zeros((3, 3))
                coeffs = (
                    FrictionCoefficients(unit, zero)
                    if kind == "c"
                    else FrictionCoefficients(zero, unit)
                )
                cols.append(friction_torques(design, reg, loads, coeffs).Qf)
    return np.stack(cols, axis=-1)


def coefficients_from_vector(theta: ArrayLike, per_joint: bool) -> FrictionCoefficients:
    """Per-joint coefficient arrays from a parameter vector in :func:`friction_names` order."""
    th = np.asarray(theta, dtype=float)
    if per_joint:
        return FrictionCoefficients(th[:9].reshape(3, 3).copy(), th[9:].reshape(3, 3).copy())
    return FrictionCoefficients(
        np.repeat(th[:3, None], 3, axis=1), np.repeat(th[3:, None], 3, axis=1)
    )


def coefficients_to_vector(coeffs: FrictionCoefficients, per_joint: bool) -> FloatArray:
    """The parameter vector (:func:`friction_names` order); per class: the mean over the legs."""
    if per_joint:
        return np.concatenate([coeffs.c.reshape(-1), coeffs.mu.reshape(-1)])
    return np.concatenate([coeffs.c.mean(axis=1), coeffs.mu.mean(axis=1)])


# ----------------------------------------------------------------------------- benchmark
def benchmark(quick: bool = False) -> dict[str, float]:
    """Cost of the identification regressor (``W``, ``Λ`` and ``G``) per sample.

    Along the paper's law k = 4 (full model), against one bare ``pinocchio.rnea`` of the same
    model in the same run (best of several interleaved repeats).

    Returns:
        ``samples_per_s``, ``units_per_sample`` (regressor cost / RNEA call), ``rnea_call_us``.
    """
    import time

    from rrs_pin.analysis.projected_dynamics import closed_chain_model
    from rrs_pin.analysis.trajectory import paper_law

    design = Design.paper()
    cc = closed_chain_model(design, "full")
    n = 100 if quick else 1000
    mm = paper_law(4).evaluate(np.linspace(0.0, paper_law(4).duration, n))
    motion = joint_motion(design, mm.x, mm.xd, mm.xdd)
    st = pinocchio_state(cc, motion)
    data = cc.model.createData()
    q0, v0, a0 = st.q[n // 3], st.v[n // 3], st.a[n // 3]
    calls = 5000 if quick else 50000
    best_reg = best_rnea = float("inf")
    for _ in range(3 if quick else 5):
        t0 = time.perf_counter()
        chain_regressor(cc, motion)
        best_reg = min(best_reg, time.perf_counter() - t0)
        t0 = time.perf_counter()
        for _ in range(calls):
            pin.rnea(cc.model, data, q0, v0, a0)
        best_rnea = min(best_rnea, time.perf_counter() - t0)
    per_rnea = best_rnea / calls
    return {
        "samples_per_s": n / best_reg,
        "units_per_sample": best_reg / n / per_rnea,
        "rnea_call_us": per_rnea * 1e6,
    }


def parameter_scale(design: Design, pi_nom: FloatArray) -> FloatArray:
    """Scale ``s_k`` of each standard parameter: its nominal value or, when smaller, a tenth
    of the body's typical value (mass ``m``, first moment ``m ℓ``, inertia ``m ℓ²``, with
    ``ℓ`` = L, l or the platform's size)."""
    body_len = [design.L, design.l] * 3 + [max(design.r, design.com_height)]
    s = np.empty_like(pi_nom)
    for b, ell in enumerate(body_len):
        p = pi_nom[10 * b : 10 * b + 10]
        m = max(abs(p[0]), 1e-3)
        typ = np.array([m] + [m * ell] * 3 + [m * ell**2] * 6)
        s[10 * b : 10 * b + 10] = np.maximum(np.abs(p), 0.1 * typ)
    return s


def consistent_map(design: Design, k_map: FloatArray, pi_nom: FloatArray) -> FloatArray:
    """``P`` with ``π = π_nom + P (π_b − K π_nom)`` the standard parameters closest to nominal.

    Closest in the scaled norm ``Σ ((π_k − π_nom,k)/s_k)²`` (:func:`parameter_scale`): a base
    parameter that combines the platform mass and the rods' inertias moves each in proportion
    to its own size, not the one with the largest coefficient.
    """
    return closest_map(k_map, parameter_scale(design, pi_nom))


def closest_map(k_map: FloatArray, scale: FloatArray) -> FloatArray:
    """:func:`consistent_map` of any chain, with its parameter scales ``s_k``."""
    s2 = scale**2
    ks = k_map * s2
    return np.asarray(ks.T @ np.linalg.inv(ks @ k_map.T))
