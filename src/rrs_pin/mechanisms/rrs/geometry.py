"""Geometric models of the 3-RRS mechanism: secondary coordinates, IGM and the paper's DGM.

Conventions are those of SPEC §1-4. Every function is vectorized: pose arguments broadcast
against each other and may have any shape ``S``; per-leg results have shape ``S + (3,)``.
The scalar functions :func:`igm` and :func:`dgm` are thin wrappers that raise instead of
returning masks.
"""

from __future__ import annotations

import functools
import math
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.exceptions import ClosureNotConverged, ConstraintViolated, OutOfWorkspace
from rrs_pin.mechanisms.rrs.design import Design

__all__ = [
    "DGMResult",
    "IGMResult",
    "IGMSolution",
    "PlatformPose",
    "check_assembly",
    "closure_error",
    "crank_tips",
    "dgm",
    "dgm_array",
    "dgm_solutions",
    "euler_from_matrix",
    "guiding_points",
    "igm",
    "igm_array",
    "igm_valid",
    "leg_frames",
    "leg_modes",
    "platform_points",
    "rotation_matrix",
    "secondary_coordinates",
    "sphere_angles",
    "within_joint_limits",
    "wrap_angle",
]

Convention = Literal["XYZ", "XYX"]
Mode = Literal["default", "other"]
FloatArray = NDArray[np.float64]

_AXES = {"X": 0, "Y": 1, "Z": 2}


# ----------------------------------------------------------------------------- basics
def wrap_angle(x: ArrayLike) -> FloatArray:
    """Wrap angles to ``(−π, π]`` [rad]."""
    x = np.asarray(x, dtype=float)
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


def within_joint_limits(q: ArrayLike, q_min: float, q_max: float) -> NDArray[np.bool_]:
    """Whether crank angles lie in ``[q_min, q_max]`` modulo 2π.

    The IGM reports angles in ``(−π, π]`` while the limits may extend past π (SPEC §4 makes
    them configurable), so the test is on the angle measured from ``q_min``.
    """
    q = np.asarray(q, dtype=float)
    return np.mod(q - q_min, 2.0 * np.pi) <= (q_max - q_min)


def leg_frames(design: Design) -> tuple[FloatArray, FloatArray]:
    """Unit vectors ``e_r,i`` and ``e_t,i`` of the three leg planes, each of shape (3, 3)."""
    d = np.asarray(design.delta)
    e_r = np.stack([np.cos(d), np.sin(d), np.zeros(3)], axis=-1)
    e_t = np.stack([-np.sin(d), np.cos(d), np.zeros(3)], axis=-1)
    return e_r, e_t


def platform_points(design: Design) -> FloatArray:
    """Guiding points ``a_i = r (cos δ'_i, sin δ'_i, 0)`` in platform axes, shape (3, 3) [m]."""
    d = np.asarray(design.delta_p)
    return design.r * np.stack([np.cos(d), np.sin(d), np.zeros(3)], axis=-1)


def _elementary(axis: str, c: FloatArray, s: FloatArray) -> FloatArray:
    k = _AXES[axis]
    i, j = (k + 1) % 3, (k + 2) % 3
    out = np.zeros(c.shape + (3, 3))
    out[..., k, k] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def rotation_matrix(
    alpha: ArrayLike, beta: ArrayLike, gamma: ArrayLike, convention: Convention = "XYZ"
) -> FloatArray:
    """``[R] = R_a1(α) R_a2(β) R_a3(γ)`` for the axis string ``convention``; shape S + (3, 3)."""
    _check_convention(convention)
    a, b, g = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (alpha, beta, gamma)))
    r1 = _elementary(convention[0], np.cos(a), np.sin(a))
    r2 = _elementary(convention[1], np.cos(b), np.sin(b))
    r3 = _elementary(convention[2], np.cos(g), np.sin(g))
    return r1 @ r2 @ r3


def euler_from_matrix(rot: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Angles ``(α, β, γ)`` of ``[R] = Rx(α) Ry(β) Rz(γ)`` (XYZ convention), β in [−π/2, π/2]."""
    m = np.asarray(rot, dtype=float)
    alpha = np.arctan2(-m[..., 1, 2], m[..., 2, 2])
    beta = np.arctan2(m[..., 0, 2], np.hypot(m[..., 1, 2], m[..., 2, 2]))
    gamma = np.arctan2(-m[..., 0, 1], m[..., 0, 0])
    return alpha, beta, gamma


def _check_convention(convention: str) -> None:
    if convention not in ("XYZ", "XYX"):
        raise ValueError(f"unknown angle convention {convention!r}: use 'XYZ' or 'XYX'")


# ----------------------------------------------------------------------------- secondary
def secondary_coordinates(
    design: Design, alpha: ArrayLike, beta: ArrayLike, convention: Convention = "XYZ"
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Secondary coordinates ``(X, Y, γ)`` fixed by the three constraints ``e_t,i · A_i = 0``.

    For the 120° layout, summing the three constraints gives ``R[1,0] = R[0,1]`` (which fixes
    γ), the first gives ``Y = −r R[1,0]`` and the other two ``X = r (R[0,0] − R[1,1]) / 2``.
    For XYZ angles ``tan γ = −sin α sin β / (cos α + cos β)``; for the paper's XYX angles
    ``γ = α`` and the expressions reduce to eq. (19).

    Args:
        design: the mechanism.
        alpha: first angle α [rad], about the base x axis (the paper's φ).
        beta: second angle β [rad], about the rotated y axis (the paper's θ).
        convention: ``"XYZ"`` (default, SPEC §3) or ``"XYX"`` (paper eq. 19).

    Returns:
        ``(X, Y, gamma)`` [m, m, rad], broadcast to the shape of ``alpha`` and ``beta``.
    """
    _check_convention(convention)
    a, b = np.broadcast_arrays(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    r = design.r
    if convention == "XYZ":
        # Branch through γ = 0 at the home orientation (cos α + cos β > 0 there).
        f, g = -sa * sb, ca + cb
        n = np.hypot(f, g)
        cg, sg = g / n, f / n
        gamma = np.arctan2(f, g)
        x = 0.5 * r * ((cb - ca) * cg + sa * sb * sg)
        y = -r * (sa * sb * cg + ca * sg)
    else:
        # R[1,0] = sin α sin β and R[0,1] = sin β sin γ: the symmetry condition gives γ = α
        gamma = a.copy()
        rot = rotation_matrix(a, b, gamma, "XYX")
        x = 0.5 * r * (rot[..., 0, 0] - rot[..., 1, 1])
        y = -r * rot[..., 1, 0]
    return x, y, gamma


class PlatformPose(NamedTuple):
    """Full platform pose from the main coordinates."""

    position: FloatArray  # S + (3,)  [m]
    rotation: FloatArray  # S + (3, 3)
    gamma: FloatArray  # S  [rad]


def platform_pose(
    design: Design, alpha: ArrayLike, beta: ArrayLike, z: ArrayLike, convention: Convention = "XYZ"
) -> PlatformPose:
    """Position ``P`` and rotation ``[R]`` of the platform for main coordinates ``(α, β, Z)``."""
    a, b, zz = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (alpha, beta, z)))
    x, y, g = secondary_coordinates(design, a, b, convention)
    pos = np.stack([x, y, zz], axis=-1)
    return PlatformPose(pos, rotation_matrix(a, b, g, convention), g)


def guiding_points(
    design: Design, alpha: ArrayLike, beta: ArrayLike, z: ArrayLike, convention: Convention = "XYZ"
) -> FloatArray:
    """Sphere centres ``A_i = P + [R] a_i`` in the base frame, shape S + (3, 3) (leg, xyz) [m]."""
    pose = platform_pose(design, alpha, beta, z, convention)
    return pose.position[..., None, :] + np.einsum(
        "...jk,ik->...ij", pose.rotation, platform_points(design)
    )


def crank_tips(design: Design, q: ArrayLike) -> FloatArray:
    """Knee centres ``C_i = B_i + L(−cos q_i e_r,i + sin q_i e_z)``, shape S + (3, 3) [m]."""
    q = np.asarray(q, dtype=float)
    e_r, _ = leg_frames(design)
    rho = design.R - design.L * np.cos(q)
    out = rho[..., None] * e_r
    out[..., 2] = design.L * np.sin(q)
    return out


def sphere_angles(design: Design, u: ArrayLike, rotation: ArrayLike) -> FloatArray:
    """Spherical-joint angles ``θ_i``: ``cos θ_i = ê_i(u_i) · [R] ê_i(u_0)`` (SPEC §4) [rad]."""
    u = np.asarray(u, dtype=float)
    rot = np.asarray(rotation, dtype=float)
    d = np.asarray(design.delta)
    cu, su = np.cos(u), np.sin(u)
    e_u = np.stack([np.cos(d) * cu, np.sin(d) * cu, -su], axis=-1)
    c0, s0 = math.cos(design.u0), math.sin(design.u0)
    e_0 = np.stack([np.cos(d) * c0, np.sin(d) * c0, -s0 * np.ones(3)], axis=-1)  # (3 legs, 3)
    re0 = np.einsum("...jk,ik->...ij", rot, e_0)
    return np.arccos(np.clip(np.sum(e_u * re0, axis=-1), -1.0, 1.0))


# ----------------------------------------------------------------------------- IGM
class IGMResult(NamedTuple):
    """Vectorized IGM output; per-leg arrays have shape S + (3,), NaN where unreachable.

    Attributes:
        q: crank angles [rad] in (−π, π].
        u: rod angles [rad] in (−π, π].
        x, y, gamma: secondary coordinates [m, m, rad], shape S.
        sphere_angle: spherical-joint angles [rad].
        delta: discriminants ``Δ_i = a_i² + b_i² − c_i²`` [m⁴].
        reachable: ``Δ_i ≥ 0``.
        within_limits: ``q_min ≤ q_i ≤ q_max``.
        in_cone: ``θ_i ≤ θ_0``.
    """

    q: FloatArray
    u: FloatArray
    x: FloatArray
    y: FloatArray
    gamma: FloatArray
    sphere_angle: FloatArray
    delta: FloatArray
    reachable: NDArray[np.bool_]
    within_limits: NDArray[np.bool_]
    in_cone: NDArray[np.bool_]

    def valid(self, ideal: bool = False) -> NDArray[np.bool_]:
        """Pose validity, shape S: every leg reachable, in its limits and (real joints) cone."""
        ok = self.reachable & self.within_limits
        if not ideal:
            ok = ok & self.in_cone
        return np.all(ok, axis=-1)


def _mode_signs(mode: Mode | tuple[Mode, Mode, Mode]) -> FloatArray:
    modes = (mode,) * 3 if isinstance(mode, str) else tuple(mode)
    if len(modes) != 3 or any(m not in ("default", "other") for m in modes):
        raise ValueError(f"mode must be 'default', 'other' or three of them, got {mode!r}")
    return np.array([1.0 if m == "default" else -1.0 for m in modes])


def igm_array(
    design: Design,
    alpha: ArrayLike,
    beta: ArrayLike,
    z: ArrayLike,
    mode: Mode | tuple[Mode, Mode, Mode] = "default",
    convention: Convention = "XYZ",
) -> IGMResult:
    """Inverse geometric model on arrays of poses (SPEC §4).

    Each leg closes ``a_i cos q_i + b_i sin q_i = c_i`` with ``a_i = 2L(ρ_i − R)``,
    ``b_i = −2L z_i``, ``c_i = l² − L² − (ρ_i − R)² − z_i²``; the working mode ``"default"``
    is ``q_i = atan2(b_i, a_i) − acos(c_i/√(a_i² + b_i²))``, the one of the home pose.

    Args:
        design: the mechanism.
        alpha, beta, z: main coordinates [rad, rad, m]; broadcast together to shape S.
        mode: working mode of all legs, or one per leg.
        convention: angle convention of ``(α, β, γ)``.

    Returns:
        An :class:`IGMResult`; no exception is raised for unreachable poses.
    """
    sign = _mode_signs(mode)
    x, y, gamma = secondary_coordinates(design, alpha, beta, convention)
    a_b, b_b, g_b = np.broadcast_arrays(alpha, beta, gamma)
    rot = rotation_matrix(a_b, b_b, g_b, convention=convention)
    # A_i = P + [R] a_i (as guiding_points), with the pose computed once for the IGM and θ_i
    pos = np.stack(np.broadcast_arrays(x, y, np.asarray(z, dtype=float)), axis=-1)
    a_pts = pos[..., None, :] + np.einsum("...jk,ik->...ij", rot, platform_points(design))
    e_r, _ = leg_frames(design)
    rho = np.einsum("...ik,ik->...i", a_pts, e_r)
    zi = a_pts[..., 2]
    big_l, small_l = design.L, design.l
    dr = rho - design.R
    ca = 2.0 * big_l * dr
    cb = -2.0 * big_l * zi
    cc = small_l**2 - big_l**2 - dr**2 - zi**2
    n2 = ca**2 + cb**2
    disc = n2 - cc**2
    reachable = disc >= 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        psi = np.arccos(np.where(reachable, np.clip(cc / np.sqrt(n2), -1.0, 1.0), np.nan))
    q = wrap_angle(np.arctan2(cb, ca) - sign * psi)
    cq, sq = np.cos(q), np.sin(q)
    u = np.arctan2(zi - big_l * sq, design.R - big_l * cq - rho)
    with np.errstate(invalid="ignore"):
        sphere_angle = sphere_angles(design, u, rot)
        within = within_joint_limits(q, design.q_min, design.q_max)
        in_cone = sphere_angle <= design.theta0
    return IGMResult(q, u, x, y, gamma, sphere_angle, disc, reachable, within, in_cone)


@functools.lru_cache(maxsize=64)
def _leg_constants(design: Design) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``cos δ_i``, ``sin δ_i`` and the (4, 6) weights of ``(P, R[:, 0], R[:, 1], R[:, 2])``:
    columns ``A_i = P + r R (cos δ_i, sin δ_i, 0)`` then ``R e_i(u0)`` (legs 1-3); read-only,
    computed once per design (:func:`igm_valid` is called many times on few poses)."""
    d = np.asarray(design.delta, dtype=float)
    cd, sd = np.cos(d), np.sin(d)
    c0, s0 = math.cos(design.u0), math.sin(design.u0)
    w = np.zeros((4, 6))
    w[0, :3] = 1.0
    w[1, :3], w[2, :3] = design.r * cd, design.r * sd
    w[1, 3:], w[2, 3:], w[3, 3:] = c0 * cd, c0 * sd, -s0
    for v in (cd, sd, w):
        v.setflags(write=False)
    return cd, sd, w


def igm_valid(
    design: Design, alpha: ArrayLike, beta: ArrayLike, z: ArrayLike, ideal: bool = False
) -> NDArray[np.bool_]:
    """``igm_array(design, alpha, beta, z).valid(ideal)`` (default mode, XYZ angles) with only
    what the validity needs, written out per matrix element: the same formulas in fewer numpy
    calls, for the searches that test a few poses many times (radial bisections, spline
    checks). The two agree except on poses within rounding of a boundary (a test compares
    them).

    Args:
        design: the mechanism.
        alpha, beta, z: main coordinates [rad, rad, m]; broadcast together to shape S.
        ideal: skip the spherical-joint cone test.

    Returns:
        Pose validity, shape S.
    """
    a, b, zz = (np.asarray(v, dtype=float) for v in (alpha, beta, z))
    if not a.shape == b.shape == zz.shape:
        a, b, zz = np.broadcast_arrays(a, b, zz)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    r, big_l = design.r, design.L
    # secondary coordinates (as secondary_coordinates, XYZ) and R = Rx(α) Ry(β) Rz(γ)
    sasb = sa * sb
    g = ca + cb
    n = np.hypot(sasb, g)
    cg, sg = g / n, -sasb / n
    cols = np.empty((*a.shape, 3, 4))  # rows x, y, z: (P, R[:, 0], R[:, 1], R[:, 2])
    cols[..., 0, 1] = cb * cg
    cols[..., 0, 2] = -cb * sg
    cols[..., 0, 3] = sb
    cols[..., 1, 1] = sasb * cg + ca * sg
    cols[..., 1, 2] = ca * cg - sasb * sg
    cols[..., 1, 3] = -sa * cb
    cols[..., 2, 1] = sa * sg - ca * sb * cg
    cols[..., 2, 2] = ca * sb * sg + sa * cg
    cols[..., 2, 3] = ca * cb
    cols[..., 0, 0] = 0.5 * r * ((cb - ca) * cg + sasb * sg)
    cols[..., 1, 0] = -r * cols[..., 1, 1]
    cols[..., 2, 0] = zz
    # A_i = P + r R (cos δ_i, sin δ_i, 0) and R e_i(u0), e_i(u) = (cos δ cos u, sin δ cos u,
    # −sin u), for the three legs at once (delta_p = delta)
    cd, sd, weights = _leg_constants(design)
    pts = (cols.reshape(-1, 4) @ weights).reshape(*a.shape, 3, 6)  # A_i, R e_i
    ax, ay, zi = pts[..., 0, :3], pts[..., 1, :3], pts[..., 2, :3]
    rho = ax * cd + ay * sd
    dr = rho - design.R
    qa = (2.0 * big_l) * dr
    qb = (-2.0 * big_l) * zi
    qc = (design.l**2 - big_l**2) - dr * dr - zi * zi
    n2 = qa * qa + qb * qb
    disc = n2 - qc * qc
    ok = disc >= 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        psi = np.arccos(np.where(ok, np.clip(qc / np.sqrt(n2), -1.0, 1.0), np.nan))
        q = wrap_angle(np.arctan2(qb, qa) - psi)
        ok &= within_joint_limits(q, design.q_min, design.q_max)
        if not ideal:
            # cos q, sin q of q = atan2(b, a) − acos(c/√(a² + b²)) (sin ψ = √Δ/√(a² + b²)),
            # then the rod direction (cos u, sin u) and cos θ_i, without the angles
            root = np.sqrt(disc)
            cq = (qa * qc + qb * root) / n2
            sq = (qb * qc - qa * root) / n2
            rx = (design.R - rho) - big_l * cq  # (cos u, sin u) ∝ (rx, rz)
            rz = zi - big_l * sq
            re0 = pts[..., 3:]
            cos_t = rx * (cd * re0[..., 0, :] + sd * re0[..., 1, :]) - rz * re0[..., 2, :]
            ok &= cos_t / np.hypot(rx, rz) >= math.cos(design.theta0)
    return np.asarray(np.all(ok, axis=-1))


class IGMSolution(NamedTuple):
    """Scalar IGM solution (SPEC §4)."""

    q: FloatArray  # (3,) [rad]
    u: FloatArray  # (3,) [rad]
    x: float  # [m]
    y: float  # [m]
    gamma: float  # [rad]
    sphere_angle: FloatArray  # (3,) [rad]
    delta: FloatArray  # (3,) [m^4]


def igm(
    design: Design,
    alpha: float,
    beta: float,
    z: float,
    mode: Mode | tuple[Mode, Mode, Mode] = "default",
    ideal: bool = False,
    check_limits: bool = True,
    convention: Convention = "XYZ",
) -> IGMSolution:
    """Inverse geometric model of one pose.

    Args:
        design: the mechanism.
        alpha, beta, z: main coordinates [rad, rad, m].
        mode: working mode (all legs, or one per leg).
        ideal: skip the spherical-joint cone test ("ideal joints").
        check_limits: apply the crank joint limits.
        convention: angle convention.

    Raises:
        OutOfWorkspace: naming the first failing leg and the reason.
    """
    pose = (alpha, beta, z)
    if not all(math.isfinite(float(v)) for v in pose):
        raise ValueError(f"pose must be finite, got {pose}")
    res = igm_array(design, alpha, beta, z, mode, convention)
    for leg in range(3):
        if not res.reachable[leg]:
            raise OutOfWorkspace(pose, leg + 1, "delta", f"Delta = {res.delta[leg]:.3e}")
    if check_limits:
        for leg in range(3):
            if not res.within_limits[leg]:
                raise OutOfWorkspace(
                    pose,
                    leg + 1,
                    "joint_limit",
                    f"q = {res.q[leg]:.6f} rad not in [{design.q_min:.6f}, {design.q_max:.6f}]",
                )
    if not ideal:
        for leg in range(3):
            if not res.in_cone[leg]:
                raise OutOfWorkspace(
                    pose,
                    leg + 1,
                    "sphere_cone",
                    f"sphere angle {res.sphere_angle[leg]:.6f} rad > theta0 = {design.theta0:.6f}",
                )
    return IGMSolution(
        res.q.copy(),
        res.u.copy(),
        float(res.x),
        float(res.y),
        float(res.gamma),
        res.sphere_angle.copy(),
        res.delta.copy(),
    )


# ----------------------------------------------------------------------------- DGM
class DGMResult(NamedTuple):
    """Direct geometric model output (arrays of shape S, S + (3,) per leg).

    Attributes:
        alpha, beta, z: main coordinates [rad, rad, m] (NaN where not converged).
        x, y, gamma: secondary coordinates [m, m, rad].
        u: rod angles [rad].
        residual: max |distance error| of eq. (8) [m].
        iterations: Newton iterations of the last continuation step.
        converged: per pose.
    """

    alpha: FloatArray
    beta: FloatArray
    z: FloatArray
    x: FloatArray
    y: FloatArray
    gamma: FloatArray
    u: FloatArray
    residual: FloatArray
    iterations: int
    converged: NDArray[np.bool_]


def _rod_tips(design: Design, c_pts: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A_i(u_i) and dA_i/du_i for given knee centres; shapes S + (3, 3)."""
    e_r, _ = leg_frames(design)
    cu, su = np.cos(u), np.sin(u)
    a_pts = c_pts - design.l * cu[..., None] * e_r
    a_pts[..., 2] += design.l * su
    da = design.l * su[..., None] * e_r
    da[..., 2] = design.l * cu
    return a_pts, da


_NEXT = np.array([1, 2, 0])
_DGM_BLOCK = 4096  # triplets per Newton block: the working set stays in cache


def _newton_u(
    design: Design, rho_c: FloatArray, z_c: FloatArray, u: FloatArray, tol: float, max_iter: int
) -> tuple[FloatArray, FloatArray, int]:
    """Newton iterations on eq. (8), ``|A_i − A_j|² = |a_i − a_j|²`` for the pairs (1,2), (2,3),
    (3,1), in leg-plane coordinates, on arrays of shape (3, n) (leg first).

    With ``A_i = ρ_i e_r,i + z_i e_z`` (``ρ_i = ρC_i − l cos u_i``, ``z_i = zC_i + l sin u_i``)
    and the 120° layout, ``|A_i − A_j|² = ρ_i² + ρ_j² + ρ_i ρ_j + (z_i − z_j)²`` and the target is
    ``3 r²``. Pair k involves legs k and k + 1 only, so the Jacobian is cyclic bidiagonal and
    the Newton step has a closed form. Entries leave the active set once converged.

    Returns:
        ``(u, residual, iterations)``; the residual ≈ the distance error [m].
    """
    small_l = design.l
    target = 3.0 * design.r**2
    scale = 1.0 / (2.0 * math.sqrt(target))
    u = u.copy()
    n = u.shape[1]
    res = np.full(n, np.inf)
    act = np.arange(n)
    rc, zc, ua = rho_c, z_c, u
    it = 0
    for it in range(1, max_iter + 2):
        lcu = small_l * np.cos(ua)
        lsu = small_l * np.sin(ua)
        rho = rc - lcu
        zz = zc + lsu
        rj = rho[_NEXT]
        dz = zz - zz[_NEXT]
        f = rho * rho + rj * rj + rho * rj + dz * dz - target
        r_act = np.max(np.abs(f), axis=0) * scale
        res[act] = r_act
        if it > max_iter:
            break
        done = ~(r_act > tol)
        if done.all():
            break
        if done.any():
            keep = ~done
            act, rc, zc, ua = act[keep], rc[:, keep], zc[:, keep], ua[:, keep]
            lcu, lsu, rho, rj, dz, f = (v[:, keep] for v in (lcu, lsu, rho, rj, dz, f))
        dz2 = dz + dz
        a = (rho + rho + rj) * lsu + dz2 * lcu
        b = (rj + rj + rho) * lsu[_NEXT] - dz2 * lcu[_NEXT]
        a1, a2 = a[_NEXT], a[[2, 0, 1]]
        b1, f1 = b[_NEXT], f[_NEXT]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            det = a[0] * a[1] * a[2] + b[0] * b[1] * b[2]
            step = (f * a1 * a2 - b * a2 * f1 + b * b1 * f1[_NEXT]) / det
        step = np.where(np.isfinite(step), step, 0.0)
        ua = ua - np.clip(step, -0.5, 0.5)
        u[:, act] = ua
    return u, res, min(it, max_iter)


def pose_from_points(design: Design, a_pts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Platform centre and rotation from the three guiding points (paper eq. 9).

    The centre is the centroid (the a_i sum to zero), the z axis the triangle normal and the x
    axis points at A_1 (δ'_1 = 0).
    """
    centre = a_pts.mean(axis=-2)
    n = np.cross(a_pts[..., 1, :] - a_pts[..., 0, :], a_pts[..., 2, :] - a_pts[..., 0, :])
    z_ax = n / np.linalg.norm(n, axis=-1, keepdims=True)
    x_ax = a_pts[..., 0, :] - centre
    x_ax = x_ax - np.sum(x_ax * z_ax, axis=-1, keepdims=True) * z_ax
    x_ax = x_ax / np.linalg.norm(x_ax, axis=-1, keepdims=True)
    y_ax = np.cross(z_ax, x_ax)
    return centre, np.stack([x_ax, y_ax, z_ax], axis=-1)


def dgm_array(
    design: Design,
    q: ArrayLike,
    u_guess: ArrayLike | None = None,
    steps: int = 4,
    tol: float = 1e-13,
    max_iter: int = 30,
) -> DGMResult:
    """Direct geometric model by the paper's method, vectorized over crank triplets.

    Solves eq. (8) for the rod angles ``u`` by Newton's method, then the pose from the three
    guiding points (eq. 9). Without ``u_guess`` the solution is continued from the home pose
    (``q = π/2``, ``u = u_0``) along a straight path in ``q`` in ``steps`` stages, which selects
    the assembly mode connected to the home pose.

    Args:
        design: the mechanism.
        q: crank angles [rad], shape S + (3,).
        u_guess: initial rod angles [rad], broadcastable to S + (3,); disables continuation.
        steps: continuation stages (ignored with ``u_guess``).
        tol: convergence threshold on the distance error of eq. (8) [m].
        max_iter: Newton iterations per stage.

    Returns:
        A :class:`DGMResult`; entries that did not converge are NaN with ``converged`` False.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (3,):
        raise ValueError(f"q must have a last axis of length 3, got shape {q.shape}")
    shape = q.shape[:-1]
    qs = np.ascontiguousarray(q.reshape(-1, 3).T)  # (3, n): leg first
    n = qs.shape[1]
    if u_guess is not None:
        u_all = np.array(  # a writable copy (broadcast_to returns a read-only view)
            np.broadcast_to(np.asarray(u_guess, dtype=float), q.shape).reshape(-1, 3).T,
            order="C",
        )
    else:
        u_all = np.full((3, n), design.u0)
    res = np.zeros(n)
    it = 0
    for c0 in range(0, n, _DGM_BLOCK):
        cols = slice(c0, min(n, c0 + _DGM_BLOCK))
        q_b = qs[:, cols]
        u_b = u_all[:, cols]
        if u_guess is not None:
            stages = [q_b]
        else:
            stages = [
                0.5 * math.pi + (q_b - 0.5 * math.pi) * (k / steps) for k in range(1, steps + 1)
            ]
        for k, q_k in enumerate(stages):
            last = k == len(stages) - 1
            u_b, res_b, it_b = _newton_u(
                design,
                design.R - design.L * np.cos(q_k),
                design.L * np.sin(q_k),
                u_b,
                tol if last else 1e-6,
                max_iter if last else 8,
            )
        u_all[:, cols] = u_b
        res[cols] = res_b
        it = max(it, it_b)
    u = u_all.T.reshape(q.shape)
    res_pose: FloatArray = np.reshape(res, shape)
    c_pts = crank_tips(design, q)
    a_pts, _ = _rod_tips(design, c_pts, u)
    centre, rot = pose_from_points(design, a_pts)
    alpha, beta, gamma = euler_from_matrix(rot)
    converged = np.isfinite(res_pose) & (res_pose <= tol) & np.all(np.isfinite(u), axis=-1)
    nan = ~converged

    def _mask(v: FloatArray) -> FloatArray:
        v = np.array(v, dtype=float)
        v[nan] = np.nan
        return v

    return DGMResult(
        _mask(alpha),
        _mask(beta),
        _mask(centre[..., 2]),
        _mask(centre[..., 0]),
        _mask(centre[..., 1]),
        _mask(gamma),
        _mask(wrap_angle(u)),
        res_pose,
        it,
        converged,
    )


def closure_error(
    design: Design, q: ArrayLike, u: ArrayLike, position: ArrayLike, rotation: ArrayLike
) -> FloatArray:
    """Loop-closure error of a configuration, computed from the joints only [m].

    For each leg the rod tip ``C_i + l(−cos u_i e_r,i + sin u_i e_z)`` (from the crank and
    rod angles) is compared with the platform point ``P + [R] a_i`` (from the pose); the
    result is the largest distance between the two, shape S. It does not use eq. (8), so it
    checks a DGM solution independently of how it was found.
    """
    _e_r, _ = leg_frames(design)
    u = np.asarray(u, dtype=float)
    c_pts = crank_tips(design, q)
    tips, _ = _rod_tips(design, c_pts, u)
    pos = np.asarray(position, dtype=float)
    plat = pos[..., None, :] + np.einsum(
        "...jk,ik->...ij", np.asarray(rotation, dtype=float), platform_points(design)
    )
    return np.max(np.linalg.norm(tips - plat, axis=-1), axis=-1)


def leg_modes(design: Design, q: ArrayLike, u: ArrayLike) -> tuple[Mode, Mode, Mode]:
    """Working mode of each leg: ``"default"`` (the home pose's) or ``"other"``.

    The two IGM solutions of a leg lie on either side of the line ``B_iA_i``; the home mode
    is the one where the rod turns from the crank in the positive sense, ``sin(u_i − q_i) >
    0`` (the sign of the diagonal of ``[B]``, SPEC §5).
    """
    s = np.sin(np.asarray(u, dtype=float) - np.asarray(q, dtype=float))
    home_sign = math.copysign(1.0, math.sin(design.u0 - 0.5 * math.pi))
    return tuple("default" if v * home_sign > 0 else "other" for v in s)  # type: ignore[return-value]


def check_assembly(
    design: Design,
    q: ArrayLike,
    u: ArrayLike,
    position: ArrayLike,
    rotation: ArrayLike,
    ideal: bool = False,
    tol: float = 1e-9,
) -> FloatArray:
    """Verify that a configuration closes every loop and respects the limits and cones.

    Returns:
        The spherical-joint angles θ_i [rad].

    Raises:
        ClosureNotConverged: a loop is open by more than ``tol`` [m].
        OutOfWorkspace: a crank is out of its joint limits (``"joint_limit"``) or, with real
            joints, a spherical joint out of its cone (``"sphere_cone"``).
    """
    q = np.asarray(q, dtype=float)
    rot = np.asarray(rotation, dtype=float)
    alpha, beta, _ = euler_from_matrix(rot)
    pose = (float(alpha), float(beta), float(np.asarray(position)[2]))
    err = float(closure_error(design, q, u, position, rot))
    if not err <= tol:
        raise ClosureNotConverged(err, 0, "the solution does not close the loops")
    within = within_joint_limits(q, design.q_min, design.q_max)
    for leg in range(3):
        if not within[leg]:
            raise OutOfWorkspace(
                pose,
                leg + 1,
                "joint_limit",
                f"q = {q[leg]:.6f} rad not in [{design.q_min:.6f}, {design.q_max:.6f}]",
            )
    sphere_angle = sphere_angles(design, u, rot)
    if not ideal:
        for leg in range(3):
            if not sphere_angle[leg] <= design.theta0:
                raise OutOfWorkspace(
                    pose,
                    leg + 1,
                    "sphere_cone",
                    f"sphere_angle = {sphere_angle[leg]:.6f} rad > theta0 = {design.theta0:.6f}",
                )
    return np.asarray(sphere_angle)


def _check_crank_limits(design: Design, q: FloatArray) -> None:
    """Raise :class:`ConstraintViolated` for the first crank angle outside its limits."""
    within = within_joint_limits(q, design.q_min, design.q_max)
    for leg in range(3):
        if not within[leg]:
            raise ConstraintViolated(
                leg + 1,
                "joint_limit",
                f"q = {q[leg]:.6g} rad not in [{design.q_min:.6g}, {design.q_max:.6g}] rad",
            )


def _follow_from_home(
    design: Design, q: FloatArray, tol: float, max_iter: int
) -> tuple[FloatArray, float, int]:
    """Rod angles at ``q`` by continuation from the home pose along the straight crank path.

    The step along the path is halved whenever Newton's method fails or a rod angle jumps by
    more than 0.2 rad, so the solution stays on the assembly branch of the home pose (a
    fixed number of stages can jump to another branch). Fails, with the path parameter
    reached, where the branch ends (a singularity or the boundary of the workspace).
    """
    q_home = np.full(3, 0.5 * math.pi)
    u = np.full(3, design.u0)
    s, h, steps = 0.0, 0.25, 0
    res = math.inf
    while s < 1.0:
        s_try = min(1.0, s + h)
        q_s = q_home + (q - q_home) * s_try
        r = dgm_array(design, q_s, u_guess=u, tol=tol, max_iter=max_iter)
        ok = bool(r.converged) and float(np.max(np.abs(wrap_angle(r.u - u)))) <= 0.2
        if ok:
            s, u, res, steps = s_try, np.asarray(r.u, dtype=float), float(r.residual), steps + 1
            h = min(2.0 * h, 0.25)
        else:
            res = float(r.residual) if np.isfinite(r.residual) else math.inf
            h *= 0.5
            if h < 1e-3:
                raise ClosureNotConverged(
                    res,
                    steps,
                    f"paper DGM at q = {q.tolist()}: the assembly branch of the home pose ends "
                    f"at {100 * s:.1f} % of the straight crank path from home (a type-2 "
                    "singularity or the workspace boundary)",
                )
    return u, res, steps


def dgm(
    design: Design,
    q: ArrayLike,
    u_guess: ArrayLike | None = None,
    tol: float = 1e-13,
    max_iter: int = 30,
    ideal: bool = False,
    check: bool = True,
) -> DGMResult:
    """Direct geometric model of one crank triplet (paper's method, eq. 8-9).

    Without ``u_guess`` the solution is continued from the home pose with step control (see
    :func:`_follow_from_home`), so it is the assembly mode of the home pose; with it, Newton's
    method starts from ``u_guess``. The result is then verified independently of eq. (8)
    (:func:`check_assembly`): only a pose that closes every loop and respects the joint
    limits and (real joints) the sphere cones is returned.

    Args:
        design: the mechanism.
        q: crank angles [rad], (3,).
        u_guess: initial rod angles [rad].
        tol: Newton tolerance on eq. (8) [m].
        max_iter: Newton iterations.
        ideal: ideal spherical joints (no cone test).
        check: verify limits and cones (``False`` returns any closed assembly).

    Raises:
        ClosureNotConverged: no closed assembly was found (with the residual).
        OutOfWorkspace: the assembly violates a joint limit or a sphere cone (names the leg).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (3,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be 3 finite angles, got {q!r}")
    if check:
        _check_crank_limits(design, q)
    if u_guess is None:
        u_sol, _, _ = _follow_from_home(design, q, max(tol, 1e-13), max_iter)
        res = dgm_array(design, q, u_guess=u_sol, tol=tol, max_iter=max_iter)
    else:
        res = dgm_array(design, q, u_guess=u_guess, tol=tol, max_iter=max_iter)
    if not bool(res.converged):
        raise ClosureNotConverged(
            float(res.residual), res.iterations, f"paper DGM at q = {q.tolist()}"
        )
    if check:
        rot = rotation_matrix(res.alpha, res.beta, res.gamma)
        check_assembly(design, q, res.u, [res.x, res.y, res.z], rot, ideal=ideal)
    return res


def dgm_solutions(
    design: Design, q: ArrayLike, n_seeds: int = 7, tol: float = 1e-13
) -> list[DGMResult]:
    """All distinct assembly modes found from an ``n_seeds³`` grid of rod-angle seeds.

    Returns:
        Converged, distinct solutions (rod angles differ by more than 1e-6 rad), the one
        closest to the home rod angles first.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (3,):
        raise ValueError(f"q must be 3 angles, got shape {q.shape}")
    g = np.linspace(-math.pi, math.pi, n_seeds, endpoint=False) + 0.1
    seeds = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    batch = dgm_array(design, np.broadcast_to(q, seeds.shape), u_guess=seeds, tol=tol, max_iter=60)
    found: list[FloatArray] = []
    for k in np.flatnonzero(batch.converged):
        u = batch.u[k]
        if all(np.max(np.abs(wrap_angle(u - v))) > 1e-6 for v in found):
            found.append(u)
    found.sort(key=lambda v: float(np.max(np.abs(wrap_angle(v - design.u0)))))
    return [dgm(design, q, u_guess=v, tol=tol, check=False) for v in found]
