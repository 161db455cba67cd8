"""Kinematic model of the 3-RRS mechanism: ``[A] ẋ = [B] q̇`` (paper eq. 20-21, SPEC §5).

``ẋ = (α̇, β̇, Ż)`` are the rates of the main coordinates, ``q̇`` the crank rates. The
secondary rates ``(Ẋ, Ẏ, γ̇)`` follow from differentiating the constraints
``e_t,i · A_i = 0``; the derivatives of ``A_i`` in ``[A]`` are total (they include them).
Everything broadcasts over poses of any shape ``S``.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.conditioning import SINGULARITY_RCOND, reciprocal_condition
from rrs_pin.core.exceptions import SingularConfiguration
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import (
    Convention,
    Mode,
    crank_tips,
    igm_array,
    leg_frames,
    platform_points,
    platform_pose,
    rotation_matrix,
)

__all__ = [
    "CoordinateAnalysis",
    "Jacobians",
    "JointMotion",
    "MatricesAB",
    "coordinate_analysis",
    "coordinate_jacobians",
    "cross3",
    "euler_rate_matrix",
    "jacobians",
    "joint_motion",
    "joint_rates",
    "main_rates",
    "matrices_ab",
    "pose_rate_map",
]

FloatArray = NDArray[np.float64]
_UNIT = np.eye(3)
_AX = {"X": 0, "Y": 1, "Z": 2}


def cross3(a: ArrayLike, b: ArrayLike, axis: int = -1) -> FloatArray:
    """``numpy.cross(a, b, axisa=axis, axisb=axis, axisc=axis)`` of 3-vectors, with the same
    products and differences (so the same bits), without its per-call axis handling: the
    batched kinematics call it on small stacks many times."""
    aa, bb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    tail: tuple[slice, ...] = (slice(None),) * (-1 - axis)

    def part(v: FloatArray, k: int) -> FloatArray:
        return np.asarray(v[(Ellipsis, k) + tail])

    a0, a1, a2 = part(aa, 0), part(aa, 1), part(aa, 2)
    b0, b1, b2 = part(bb, 0), part(bb, 1), part(bb, 2)
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=axis)


def inv3(m: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Batched inverse and determinant of 3x3 matrices (adjugate; inf/nan when singular)."""
    m = np.asarray(m, dtype=float)
    c0 = cross3(m[..., 1, :], m[..., 2, :])
    c1 = cross3(m[..., 2, :], m[..., 0, :])
    c2 = cross3(m[..., 0, :], m[..., 1, :])
    det = np.sum(m[..., 0, :] * c0, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.stack([c0, c1, c2], axis=-1) / det[..., None, None]
    return inv, det


def euler_rate_matrix(
    alpha: ArrayLike, beta: ArrayLike, gamma: ArrayLike, convention: Convention = "XYZ"
) -> FloatArray:
    """``E`` with ``ω = E (α̇, β̇, γ̇)``, ω in the base frame; shape S + (3, 3).

    Columns: the first axis, the second axis turned by the first rotation, the third axis
    turned by the first two.
    """
    a, b, _ = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (alpha, beta, gamma)))
    zero = np.zeros_like(a)
    r1 = rotation_matrix(a, zero, zero, convention=convention)  # the first rotation alone
    r12 = rotation_matrix(a, b, zero, convention=convention)
    e1 = np.broadcast_to(_UNIT[_AX[convention[0]]], a.shape + (3,))
    e2 = r1[..., :, _AX[convention[1]]]
    e3 = r12[..., :, _AX[convention[2]]]
    return np.stack([e1, e2, e3], axis=-1)


class PoseRates(NamedTuple):
    """Linear maps from ``ẋ = (α̇, β̇, Ż)``; each of shape S + (3, 3)."""

    secondary: FloatArray  # (Ẋ, Ẏ, γ̇) = secondary @ ẋ
    position: FloatArray  # Ṗ = position @ ẋ   [m/s per unit rate]
    omega: FloatArray  # ω = omega @ ẋ (base frame)
    euler: FloatArray  # E, ω = E (α̇, β̇, γ̇)


def _constraint_rows(
    design: Design, rot: FloatArray, euler: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """M, N of the secondary-rate equations ``M (Ẋ, Ẏ, γ̇) + N (α̇, β̇, Ż) = 0``; and ρa × e_t."""
    _, e_t = leg_frames(design)
    ra = np.einsum("...jk,ik->...ij", rot, platform_points(design))  # S + (leg, xyz)
    w = cross3(ra, e_t)  # e_t · (ω × ρa) = ω · (ρa × e_t)
    shape = rot.shape[:-2] + (3, 3)
    m = np.empty(shape)
    m[..., 0] = e_t[:, 0]
    m[..., 1] = e_t[:, 1]
    m[..., 2] = np.einsum("...ik,...k->...i", w, euler[..., 2])
    n = np.empty(shape)
    n[..., 0] = np.einsum("...ik,...k->...i", w, euler[..., 0])
    n[..., 1] = np.einsum("...ik,...k->...i", w, euler[..., 1])
    n[..., 2] = e_t[:, 2]
    return m, n, w


def pose_rate_map(
    design: Design, alpha: ArrayLike, beta: ArrayLike, z: ArrayLike, convention: Convention = "XYZ"
) -> PoseRates:
    """Maps from the main rates to the secondary rates and the platform twist."""
    a, b, zz = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (alpha, beta, z)))
    pose = platform_pose(design, a, b, zz, convention)
    euler = euler_rate_matrix(a, b, pose.gamma, convention)
    m, n, _ = _constraint_rows(design, pose.rotation, euler)
    m_inv, _ = inv3(m)
    sec = -m_inv @ n
    pos = np.zeros(a.shape + (3, 3))
    pos[..., 0, :] = sec[..., 0, :]
    pos[..., 1, :] = sec[..., 1, :]
    pos[..., 2, 2] = 1.0
    omega = (
        euler[..., :, 0:1] * _UNIT[0]
        + euler[..., :, 1:2] * _UNIT[1]
        + euler[..., :, 2:3] * sec[..., 2, None, :]
    )
    return PoseRates(sec, pos, omega, euler)


class Jacobians(NamedTuple):
    """Kinematic matrices at a pose (SPEC §5); all of shape S + (3, 3).

    Attributes:
        A: rows ``(A_i − C_i) · ∂A_i/∂(α, β, Z)`` (total derivatives) [m², m², m].
        B: ``L l diag(sin(u_i − q_i))`` [m²].
        K: ``A⁻¹ B``, ``ẋ = K q̇``.
        J_u: ``u̇ = J_u q̇``.
        J_omega: ``ω = J_omega q̇`` (base frame).
        J_position: ``Ṗ = J_position q̇``.
        det_A, det_B: determinants, shape S.
        q, u: the joint angles used [rad], S + (3,).
    """

    A: FloatArray
    B: FloatArray
    K: FloatArray
    J_u: FloatArray
    J_omega: FloatArray
    J_position: FloatArray
    det_A: FloatArray
    det_B: FloatArray
    q: FloatArray
    u: FloatArray


def jacobians(
    design: Design,
    alpha: ArrayLike,
    beta: ArrayLike,
    z: ArrayLike,
    mode: Mode | tuple[Mode, Mode, Mode] = "default",
    convention: Convention = "XYZ",
) -> Jacobians:
    """``A``, ``B`` of eq. (21) and the derived Jacobians, by the paper's formulas.

    No exception is raised at singular poses: ``K`` and the maps through it are then inf/NaN
    and ``det_A`` tells why (see :func:`joint_rates` and :func:`main_rates` for raising forms).
    """
    parts = matrices_ab(design, alpha, beta, z, mode, convention)
    big_a, big_b, q, u, d_a, rates = parts.A, parts.B, parts.q, parts.u, parts.d_a, parts.rates
    a_inv, det_a = inv3(big_a)
    k = a_inv @ big_b
    e_r, _ = leg_frames(design)
    cu, su = np.cos(u), np.sin(u)
    n_u = su[..., None] * e_r
    n_u[..., 2] = cu  # in-plane normal of the rod, (sin u e_r + cos u e_z)
    j_u = (
        np.einsum("...ik,...ikj->...ij", n_u, d_a @ k[..., None, :, :])
        - design.L * np.cos(u - q)[..., None] * _UNIT
    ) / design.l
    return Jacobians(
        big_a,
        big_b,
        k,
        j_u,
        rates.omega @ k,
        rates.position @ k,
        det_a,
        np.prod(np.diagonal(big_b, axis1=-2, axis2=-1), axis=-1),
        q,
        u,
    )


class MatricesAB(NamedTuple):
    """``A`` and ``B`` of eq. (21) with what they are computed from (:func:`matrices_ab`).

    Attributes:
        A, B: S + (3, 3) (as :class:`Jacobians`).
        q, u: crank and rod angles [rad], S + (3,).
        rotation: the platform rotation, S + (3, 3).
        d_a: ``∂A_i/∂(α, β, Z)``, S + (3, 3, 3).
        rates: the :class:`PoseRates`.
    """

    A: FloatArray
    B: FloatArray
    q: FloatArray
    u: FloatArray
    rotation: FloatArray
    d_a: FloatArray
    rates: PoseRates


def matrices_ab(
    design: Design,
    alpha: ArrayLike,
    beta: ArrayLike,
    z: ArrayLike,
    mode: Mode | tuple[Mode, Mode, Mode] = "default",
    convention: Convention = "XYZ",
) -> MatricesAB:
    """The part of :func:`jacobians` that ``A`` and ``B`` need (no ``K`` and no map through
    it): for the per-pose flags, which also read the platform rotation."""
    a, b, zz = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (alpha, beta, z)))
    sol = igm_array(design, a, b, zz, mode, convention)
    q, u = sol.q, sol.u
    pose = platform_pose(design, a, b, zz, convention)
    rates = pose_rate_map(design, a, b, zz, convention)
    ra = np.einsum("...jk,ik->...ij", pose.rotation, platform_points(design))
    a_pts = pose.position[..., None, :] + ra
    c_pts = crank_tips(design, q)
    # dA_i/dx = dP/dx + ω × ρa_i = dP/dx − [ρa_i]× dω/dx
    d_a = rates.position[..., None, :, :] - cross3(
        ra[..., :, :, None], rates.omega[..., None, :, :], axis=-2
    )
    big_a = np.einsum("...ik,...ikj->...ij", a_pts - c_pts, d_a)
    big_b = design.L * design.l * np.sin(u - q)[..., None] * _UNIT
    return MatricesAB(big_a, big_b, q, u, pose.rotation, d_a, rates)


def main_rates(
    design: Design, pose: ArrayLike, qd: ArrayLike, tol: float = SINGULARITY_RCOND
) -> FloatArray:
    """``ẋ = A⁻¹ B q̇`` at one pose ``(α, β, Z)``.

    Raises:
        SingularConfiguration: if the reciprocal condition number of ``A diag(1, 1, r)`` is
            at most ``tol`` (type-2 singularity; the relative rule of
            :mod:`rrs_pin.core.conditioning`).
    """
    j = jacobians(design, *np.asarray(pose, dtype=float))
    scaled = np.asarray(j.A) * np.array([1.0, 1.0, design.r])
    if not float(reciprocal_condition(scaled)) > tol:
        raise SingularConfiguration("type2", float(j.det_A))
    return np.asarray(j.K @ np.asarray(qd, dtype=float))


def joint_rates(
    design: Design, pose: ArrayLike, xd: ArrayLike, tol: float = SINGULARITY_RCOND
) -> FloatArray:
    """``q̇ = B⁻¹ A ẋ`` at one pose ``(α, β, Z)``.

    Raises:
        SingularConfiguration: if ``min_i |sin(u_i − q_i)|`` (the reciprocal condition of
            ``B/(L l)``) is at most ``tol`` (type-1 singularity).
    """
    j = jacobians(design, *np.asarray(pose, dtype=float))
    if not float(np.min(np.abs(np.sin(np.asarray(j.u) - np.asarray(j.q))))) > tol:
        raise SingularConfiguration("type1", float(j.det_B))
    return np.asarray(np.linalg.solve(j.B, j.A @ np.asarray(xd, dtype=float)))


class JointMotion(NamedTuple):
    """Joint and platform motion for a motion of the main coordinates (arrays over S).

    Attributes:
        q, qd, qdd: crank angles, rates, accelerations, S + (3,) [rad, rad/s, rad/s²].
        u, ud, udd: rod angles, rates, accelerations, S + (3,).
        x, y, gamma: secondary coordinates, S; xd, yd, gammad and xdd, ydd, gammadd their
            first and second time derivatives.
        position, velocity, acceleration: of the platform centre o, S + (3,) (base frame).
        rotation: S + (3, 3); omega, omega_dot: angular velocity and acceleration, S + (3,).
        points, points_vel, points_acc: the guiding points A_i, S + (3, 3).
    """

    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    u: FloatArray
    ud: FloatArray
    udd: FloatArray
    x: FloatArray
    y: FloatArray
    gamma: FloatArray
    xd: FloatArray
    yd: FloatArray
    gammad: FloatArray
    xdd: FloatArray
    ydd: FloatArray
    gammadd: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    rotation: FloatArray
    omega: FloatArray
    omega_dot: FloatArray
    points: FloatArray
    points_vel: FloatArray
    points_acc: FloatArray


def joint_motion(
    design: Design,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    mode: Mode | tuple[Mode, Mode, Mode] = "default",
    convention: Convention = "XYZ",
) -> JointMotion:
    """Velocity- and acceleration-level kinematics from ``(α, β, Z)`` and its derivatives.

    The secondary rates and accelerations come from the first and second time derivatives of
    the constraints ``e_t,i · A_i = 0``; the leg rates and accelerations from the planar 2R
    chain of each leg, ``A_i = B_i + L e(q_i) + l e(u_i)`` (independent of ``[A]``, ``[B]``).

    Args:
        design: the mechanism.
        x, xd, xdd: ``(α, β, Z)``, its first and second time derivatives, each S + (3,).
        mode: working mode(s).
        convention: angle convention.
    """
    x, xd, xdd = (np.asarray(v, dtype=float) for v in (x, xd, xdd))
    x, xd, xdd = np.broadcast_arrays(x, xd, xdd)
    al, be, zz = x[..., 0], x[..., 1], x[..., 2]
    sol = igm_array(design, al, be, zz, mode, convention)
    pose = platform_pose(design, al, be, zz, convention)
    euler = euler_rate_matrix(al, be, pose.gamma, convention)
    m, n, w = _constraint_rows(design, pose.rotation, euler)
    m_inv, _ = inv3(m)
    sec_d = -np.einsum("...ij,...j->...i", m_inv @ n, xd)
    thd = np.stack([xd[..., 0], xd[..., 1], sec_d[..., 2]], axis=-1)
    omega = np.einsum("...ij,...j->...i", euler, thd)
    vel = np.stack([sec_d[..., 0], sec_d[..., 1], xd[..., 2]], axis=-1)
    e1, e2, e3 = euler[..., 0], euler[..., 1], euler[..., 2]
    bias_w = thd[..., 1:2] * thd[..., 0:1] * cross3(e1, e2) + thd[..., 2:3] * cross3(
        thd[..., 0:1] * e1 + thd[..., 1:2] * e2, e3
    )
    ra = np.einsum("...jk,ik->...ij", pose.rotation, platform_points(design))
    om = omega[..., None, :]
    centripetal = cross3(om, cross3(om, ra))
    _, e_t = leg_frames(design)
    rhs = (
        -np.einsum("...ij,...j->...i", n, xdd)
        - np.einsum("...ik,...k->...i", w, bias_w)
        - np.einsum("...ik,ik->...i", centripetal, e_t)
    )
    sec_dd = np.einsum("...ij,...j->...i", m_inv, rhs)
    thdd = np.stack([xdd[..., 0], xdd[..., 1], sec_dd[..., 2]], axis=-1)
    omega_dot = np.einsum("...ij,...j->...i", euler, thdd) + bias_w
    acc = np.stack([sec_dd[..., 0], sec_dd[..., 1], xdd[..., 2]], axis=-1)
    pts = pose.position[..., None, :] + ra
    pts_v = vel[..., None, :] + cross3(om, ra)
    pts_a = acc[..., None, :] + cross3(omega_dot[..., None, :], ra) + centripetal
    # planar 2R legs: in-plane (e_r, e_z) components
    e_r, _ = leg_frames(design)
    q, u = sol.q, sol.u
    cq, sq, cu, su = np.cos(q), np.sin(q), np.cos(u), np.sin(u)
    big_l, small_l = design.L, design.l
    det = big_l * small_l * (sq * cu - cq * su)

    def solve2(r_rho: FloatArray, r_z: FloatArray) -> tuple[FloatArray, FloatArray]:
        # [[L sq, l su], [L cq, l cu]] (a, b) = (r_rho, r_z)
        with np.errstate(divide="ignore", invalid="ignore"):
            return (
                (small_l * cu * r_rho - small_l * su * r_z) / det,
                (big_l * sq * r_z - big_l * cq * r_rho) / det,
            )

    v_rho = np.einsum("...ik,ik->...i", pts_v, e_r)
    qd, ud = solve2(v_rho, pts_v[..., 2])
    a_rho = np.einsum("...ik,ik->...i", pts_a, e_r)
    # Ä = L e' q̈ + l e' ü − L e q̇² − l e u̇², e(q) = (−cos q, sin q)
    qdd, udd = solve2(
        a_rho - big_l * cq * qd**2 - small_l * cu * ud**2,
        pts_a[..., 2] + big_l * sq * qd**2 + small_l * su * ud**2,
    )
    return JointMotion(
        q,
        qd,
        qdd,
        u,
        ud,
        udd,
        sol.x,
        sol.y,
        sol.gamma,
        sec_d[..., 0],
        sec_d[..., 1],
        sec_d[..., 2],
        sec_dd[..., 0],
        sec_dd[..., 1],
        sec_dd[..., 2],
        pose.position,
        vel,
        acc,
        pose.rotation,
        omega,
        omega_dot,
        pts,
        pts_v,
        pts_a,
    )


# ----------------------------------------------------------------------------- main/secondary
COORDINATES = ("X", "Y", "Z", "alpha", "beta", "gamma")


def coordinate_jacobians(
    design: Design, pose6: ArrayLike, convention: Convention = "XYZ"
) -> dict[tuple[str, str, str], FloatArray]:
    """The 20 determinants ``D(H_1, H_2, H_3)/D(triplet)`` of the implicit functions (eq. 11).

    ``H_i = e_t,i · A_i(X, Y, Z, α, β, γ)`` (each guiding point on its leg plane). Angle
    columns are divided by ``r`` so that every determinant is dimensionless.

    Args:
        design: the mechanism.
        pose6: ``(X, Y, Z, α, β, γ)``, shape S + (6,).
    """
    p = np.asarray(pose6, dtype=float)
    rot = rotation_matrix(p[..., 3], p[..., 4], p[..., 5], convention)
    euler = euler_rate_matrix(p[..., 3], p[..., 4], p[..., 5], convention)
    _, e_t = leg_frames(design)
    ra = np.einsum("...jk,ik->...ij", rot, platform_points(design))
    w = cross3(ra, e_t)
    grad = np.empty(p.shape[:-1] + (3, 6))
    grad[..., 0:3] = e_t
    grad[..., 3:6] = np.einsum("...ik,...kj->...ij", w, euler) / design.r
    out: dict[tuple[str, str, str], FloatArray] = {}
    for idx in itertools.combinations(range(6), 3):
        out[tuple(COORDINATES[i] for i in idx)] = np.linalg.det(grad[..., list(idx)])  # type: ignore[index]
    return out


class CoordinateAnalysis(NamedTuple):
    """Outcome of the main/secondary coordinate analysis over sampled poses.

    Attributes:
        min_abs_det: per triplet, the smallest |det| over the samples.
        max_abs_det: per triplet, the largest |det| over the samples.
        solvable: triplets whose determinant never vanishes on the samples (secondary
            candidates), best conditioned first.
        secondary: the chosen secondary triplet; main: its complement.
        n_samples: poses used.
    """

    min_abs_det: dict[tuple[str, str, str], float]
    max_abs_det: dict[tuple[str, str, str], float]
    solvable: list[tuple[str, str, str]]
    secondary: tuple[str, str, str]
    main: tuple[str, str, str]
    n_samples: int


def coordinate_analysis(
    design: Design, n_samples: int = 2000, seed: int = 0, tol: float = 1e-9
) -> CoordinateAnalysis:
    """Find which triplet of ``(X, Y, Z, α, β, γ)`` the constraints can be solved for.

    Samples reachable poses (IGM valid, ideal joints), the home pose first, evaluates the 20
    determinants, and keeps the triplets whose determinant stays above ``tol`` on every
    sample; the best conditioned of them is the secondary triplet and its complement the main
    coordinates (the paper: ``(α, β, Z)`` main, ``(X, Y, γ)`` secondary).
    """
    rng = np.random.default_rng(seed)
    zs = rng.uniform(design.z_home - 0.3 * design.L, design.z_home, 4 * n_samples)
    ab = rng.uniform(-math.radians(40), math.radians(40), (4 * n_samples, 2))
    sol = igm_array(design, ab[:, 0], ab[:, 1], zs)
    keep = np.flatnonzero(sol.valid(ideal=True))[: n_samples - 1]
    al = np.concatenate([[0.0], ab[keep, 0]])
    be = np.concatenate([[0.0], ab[keep, 1]])
    zz = np.concatenate([[design.z_home], zs[keep]])
    x, y, g = (np.concatenate([[0.0], v[keep]]) for v in (sol.x, sol.y, sol.gamma))
    dets = coordinate_jacobians(design, np.stack([x, y, zz, al, be, g], axis=-1))
    mins = {k: float(np.min(np.abs(v))) for k, v in dets.items()}
    maxs = {k: float(np.max(np.abs(v))) for k, v in dets.items()}
    solvable = sorted((k for k in dets if mins[k] > tol), key=lambda k: -mins[k])
    if not solvable:
        raise SingularConfiguration("coordinates", 0.0)
    sec = solvable[0]
    main = tuple(c for c in ("alpha", "beta", "gamma", "X", "Y", "Z") if c not in sec)
    return CoordinateAnalysis(mins, maxs, solvable, sec, main, len(al))  # type: ignore[arg-type]
