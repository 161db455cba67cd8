"""Inverse dynamics of the closed chain through Pinocchio: RNEA on the open tree projected onto
the cranks, and the sphere reactions.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.conditioning import singular_stack
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import leg_frames, wrap_angle
from rrs_pin.mechanisms.rrs.kinematics import JointMotion, cross3
from rrs_pin.mechanisms.rrs.model import RrsChainModel, shared_chain
from rrs_pin.mechanisms.rrs.urdf import Variant

__all__ = [
    "CSV_COLUMNS",
    "METHODS",
    "PinocchioState",
    "closed_chain_model",
    "pinocchio_state",
    "quaternion_xyzw",
]


FloatArray = NDArray[np.float64]
Method = Literal["pinocchio", "newton_euler"]
METHODS = ("pinocchio", "newton_euler")

CSV_COLUMNS = (
    "t",
    "alpha",
    "beta",
    "Z",
    "X",
    "Y",
    "gamma",
    "q1",
    "q2",
    "q3",
    "qd1",
    "qd2",
    "qd3",
    "qdd1",
    "qdd2",
    "qdd3",
    "Q1",
    "Q2",
    "Q3",
    "Qf1",
    "Qf2",
    "Qf3",
    "Qm1",
    "Qm2",
    "Qm3",
    "V1",
    "V2",
    "V3",
    "H1",
    "H2",
    "H3",
)
"""Columns of the dynamics CSV, in order (SI units, radians)."""

# relative residual of the reaction solves above which the configuration counts as singular
_SINGULAR_RESIDUAL = 1e-6


# ----------------------------------------------------------------------------- small helpers
def closed_chain_model(design: Design, variant: Variant = "paper") -> RrsChainModel:
    """The (immutable) closed-chain model of a design, built once per design and variant."""
    return shared_chain(design, variant)


def quaternion_xyzw(rotation: ArrayLike) -> FloatArray:
    """Unit quaternions ``(x, y, z, w)`` with ``w ≥ 0`` of rotation matrices, S + (4,).

    Batched Shepperd method: the largest of ``(w, x, y, z)`` is found from the trace and the
    diagonal, so the division is always well conditioned.
    """
    m = np.asarray(rotation, dtype=float)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    cand = np.stack(
        [
            1.0 + m00 + m11 + m22,
            1.0 + m00 - m11 - m22,
            1.0 - m00 + m11 - m22,
            1.0 - m00 - m11 + m22,
        ],
        axis=-1,
    )
    k = np.argmax(cand, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], axis=-1)[..., 0], 1e-300))
    d21 = m[..., 2, 1] - m[..., 1, 2]
    d02 = m[..., 0, 2] - m[..., 2, 0]
    d10 = m[..., 1, 0] - m[..., 0, 1]
    s21 = m[..., 2, 1] + m[..., 1, 2]
    s02 = m[..., 0, 2] + m[..., 2, 0]
    s10 = m[..., 1, 0] + m[..., 0, 1]
    # rows: (x, y, z, w) * 2 s for the pivot k = w, x, y, z
    opts = np.stack(
        [
            np.stack([d21, d02, d10, s * s], axis=-1),
            np.stack([s * s, s10, s02, d21], axis=-1),
            np.stack([s10, s * s, s21, d02], axis=-1),
            np.stack([s02, s21, s * s, d10], axis=-1),
        ],
        axis=-2,
    )
    quat = np.take_along_axis(opts, k[..., None, None], axis=-2)[..., 0, :] / (2.0 * s[..., None])
    quat = quat * np.where(quat[..., 3:4] < 0.0, -1.0, 1.0)
    return np.asarray(quat / np.linalg.norm(quat, axis=-1, keepdims=True))


class PinocchioState(NamedTuple):
    """Pinocchio configurations, velocities and accelerations of sampled motions.

    Attributes:
        q: (N, nq) configurations (crank angles, knee angles ``u − q``, platform position and
            quaternion xyzw).
        v: (N, nv) velocities (joint rates, platform twist in platform axes).
        a: (N, nv) accelerations, the time derivative of ``v`` (for the free-flyer
            ``Rᵀ p̈ − ω_l × v_l`` and ``Rᵀ ω̇``); they satisfy the acceleration-level closure.
    """

    q: FloatArray
    v: FloatArray
    a: FloatArray


def pinocchio_state(cc: RrsChainModel, motion: JointMotion) -> PinocchioState:
    """Batched map from the analytic kinematics to Pinocchio's ``(q, v, a)`` (leading (N,))."""
    n = motion.q.shape[0]
    model = cc.model
    q = np.empty((n, model.nq))
    v = np.empty((n, model.nv))
    a = np.empty((n, model.nv))
    q[:, cc.crank_q] = motion.q
    q[:, cc.knee_q] = wrap_angle(motion.u - motion.q)
    ps, pv = cc.platform_q.start, cc.platform_v.start
    q[:, ps : ps + 3] = motion.position
    q[:, ps + 3 : ps + 7] = quaternion_xyzw(motion.rotation)
    rt = np.swapaxes(motion.rotation, -1, -2)
    v_l = np.einsum("nij,nj->ni", rt, motion.velocity)
    w_l = np.einsum("nij,nj->ni", rt, motion.omega)
    v[:, cc.crank_v] = motion.qd
    v[:, cc.knee_v] = motion.ud - motion.qd
    v[:, pv : pv + 3] = v_l
    v[:, pv + 3 : pv + 6] = w_l
    a[:, cc.crank_v] = motion.qdd
    a[:, cc.knee_v] = motion.udd - motion.qdd
    a[:, pv : pv + 3] = np.einsum("nij,nj->ni", rt, motion.acceleration) - cross3(w_l, v_l)
    a[:, pv + 3 : pv + 6] = np.einsum("nij,nj->ni", rt, motion.omega_dot)
    return PinocchioState(q, v, a)


def _rod_directions(design: Design, u: FloatArray) -> FloatArray:
    """``ê_{A→C,i} = (cos δ_i cos u_i, sin δ_i cos u_i, −sin u_i)``, S + (3, 3)."""
    e_r, _ = leg_frames(design)
    out = np.cos(u)[..., None] * e_r
    out[..., 2] = -np.sin(u)
    return out


def _split_reactions(
    design: Design, u: FloatArray, force: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``V_i``, ``H_i`` and the remaining in-plane normal part of the rod forces on the platform."""
    e_ac = _rod_directions(design, u)
    _, e_t = leg_frames(design)
    e_n = cross3(e_t, e_ac)  # in the leg plane, ⊥ the rod
    return (
        np.sum(force * e_ac, axis=-1),
        np.einsum("...ik,ik->...i", force, e_t),
        np.sum(force * e_n, axis=-1),
    )


def _unsolved(mat: FloatArray, sol: FloatArray, rhs: FloatArray) -> int | None:
    """First sample where ``mat @ sol = rhs`` fails (non-finite or a large residual), or None."""
    resid = np.max(np.abs(np.einsum("nij,nj->ni", mat, sol) - rhs), axis=-1)
    scale = 1.0 + np.max(np.abs(rhs), axis=-1)
    bad = ~np.all(np.isfinite(sol), axis=-1) | ~(resid <= _SINGULAR_RESIDUAL * scale)
    return int(np.argmax(bad)) if np.any(bad) else None


class _Core(NamedTuple):
    Q: FloatArray
    force: FloatArray  # (N, 3 legs, xyz): force of rod i on the platform at A_i
    J_u: FloatArray
    J_omega: FloatArray


# ----------------------------------------------------------------------------- Pinocchio
def _sphere_jacobian(cc: RrsChainModel, joint_jac: FloatArray, points: FloatArray) -> FloatArray:
    """World-frame constraint Jacobian (N, 9, nv) from ``data.J`` stacks and the sphere centres.

    The column of a joint, a spatial motion at the world origin ``(v, ω)``, moves a point
    ``p`` of its subtree at ``v + ω × p``; row block ``i`` is the rod tip's velocity minus
    the platform point's, both at ``A_i``.
    """
    lin = joint_jac[:, None, :3, :]
    ang = joint_jac[:, None, 3:, :]
    vel = lin + cross3(ang, points[..., :, None], axis=-2)
    return (vel * _sign_mask(cc)).reshape(joint_jac.shape[0], 9, cc.model.nv)


def _sign_mask(cc: RrsChainModel) -> FloatArray:
    mask = np.zeros((3, 1, cc.model.nv))
    for i in range(3):
        mask[i, 0, cc.crank_v[i]] = 1.0
        mask[i, 0, cc.knee_v[i]] = 1.0
        mask[i, 0, cc.platform_v] = -1.0
    return mask


def _pinocchio_core(cc: RrsChainModel, motion: JointMotion) -> _Core:
    n = motion.q.shape[0]
    model = cc.model
    data = cc.create_data().data
    st = pinocchio_state(cc, motion)
    tau = np.empty((n, model.nv))
    joint_jac = np.empty((n, 6, model.nv))
    rnea = pin.rnea
    jjac = pin.computeJointJacobians
    qs, vs, as_ = st.q, st.v, st.a
    for j in range(n):
        q_j = qs[j]
        tau[j] = rnea(model, data, q_j, vs[j], as_[j])
        # pin 4.1's rnea leaves data.oMi untouched (it works in local frames), so the
        # Jacobians need their own forward pass at q_j
        joint_jac[j] = jjac(model, data, q_j)  # data.J
    jac = _sphere_jacobian(cc, joint_jac, motion.points)
    act, pas = cc.actuated_v, cc.passive_v
    j_p = jac[:, :, pas]
    j_a = jac[:, :, act]
    tau_p = tau[:, pas]
    try:
        j_p_inv = np.linalg.inv(j_p)
    except np.linalg.LinAlgError:
        raise singular_stack("constraint", j_p, "the passive sphere Jacobian") from None
    lam = np.einsum("nji,nj->ni", j_p_inv, tau_p)  # J_pᵀ λ = τ_p
    g_p = -j_p_inv @ j_a  # passive rows of G
    q_act = tau[:, act] + np.einsum("nji,nj->ni", g_p, tau_p)  # Q = Gᵀ τ
    bad = _unsolved(np.swapaxes(j_p, -1, -2), lam, tau_p)
    if bad is not None:
        raise singular_stack("constraint", j_p[bad], f"the passive sphere Jacobian (sample {bad})")
    # Pinocchio: M a + b = τ + Jᵀ λ, J = J_tip − J_platform, so λ acts on the rod tip and −λ on
    # the platform.
    force = -lam.reshape(n, 3, 3)
    pos = {int(k): r for r, k in enumerate(pas)}
    knee_rows = [pos[int(k)] for k in cc.knee_v]
    pv = cc.platform_v.start
    ang_rows = [pos[k] for k in range(pv + 3, pv + 6)]
    j_u = g_p[:, knee_rows, :] + np.eye(3)
    j_w = motion.rotation @ g_p[:, ang_rows, :]
    return _Core(q_act, force, j_u, j_w)
