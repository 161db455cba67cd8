"""Closure of the loops: residual and Jacobian of the closures, Newton on the Lie group,
assembly and continuation.

Every closure is written in the base frame: for a ``"3d"`` closure between frames ``a`` and
``b`` the residual is ``p_a − p_b`` and its Jacobian ``J_a − J_b`` (linear rows of the
LOCAL_WORLD_ALIGNED frame Jacobians); a ``"6d"`` closure adds ``log3(R_a R_bᵀ)`` with the
angular rows. Redundant closures (a planar linkage closed by a 3-D point constraint has a row
that is identically zero) are handled by rank-revealing least squares (:func:`lstsq`).

A **masked** closure (a loop file's ``mask``, a ``planar`` closure) keeps some of its rows,
written in the axes of its ``frame_a`` (Pinocchio's LOCAL convention for the first frame; a
mask is meant in the mechanism's own axes): the residual is ``e = R_aᵀ (p_a − p_b)`` and
``θ = log3(R_bᵀ R_a)``, and its Jacobian is the exact derivative, ``R_aᵀ (J_a − J_b + [p_a −
p_b]× J_ω,a)`` for ``e`` and ``Jlog3(R_bᵀ R_a) R_aᵀ (J_ω,a − J_ω,b)`` for ``θ`` (the extra
terms vanish where the whole closure is closed, but not where a mask leaves components free).
:func:`masked_drift` is the matching ``J̇ v``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.conditioning import SINGULAR_RCOND
from rrs_pin.core.data import ClosedChainData, ClosureResult
from rrs_pin.core.exceptions import ClosureNotConverged
from rrs_pin.core.loops import Closure
from rrs_pin.core.model import ChainModel, FloatArray
from rrs_pin.core.task import frame_jacobian, task_error, task_jacobian

__all__ = [
    "STEP_LIMIT",
    "assemble",
    "close_loops",
    "closure_residual",
    "constraint_jacobian",
    "continuation",
    "jacobian",
    "lstsq",
    "masked_drift",
    "neutral",
    "newton",
    "rank_tolerance",
    "residual",
    "update",
]

_RANK_RTOL = SINGULAR_RCOND  # one rule (core/conditioning.py): rank tolerance = singular limit

STEP_LIMIT = 0.3
"""Largest Newton step per velocity coordinate [rad or m] (the step is scaled down to it)."""


def rank_tolerance(s: FloatArray) -> float:
    """Singular values below this are treated as zero (relative to the largest)."""
    return _RANK_RTOL * max(1.0, float(s[0]) if s.size else 1.0)


def lstsq(m: FloatArray, b: FloatArray) -> tuple[FloatArray, int]:
    """Minimum-norm least-squares solution of ``m x = b`` and the numerical rank of ``m``."""
    if m.size == 0:
        return np.zeros((m.shape[1],) + b.shape[1:]), 0
    u, s, vt = np.linalg.svd(m, full_matrices=False)
    r = int(np.sum(s > rank_tolerance(s)))
    x = vt[:r].T @ ((u[:, :r].T @ b) / (s[:r] if b.ndim == 1 else s[:r, None]))
    return x, r


def update(model: ChainModel, data: ClosedChainData, q: FloatArray) -> None:
    """Placements and joint Jacobians of ``q`` in ``data`` (the frames too)."""
    pin.computeJointJacobians(model.pinocchio, data.data, q)  # also the forward kinematics
    pin.updateFramePlacements(model.pinocchio, data.data)


def residual(model: ChainModel, data: ClosedChainData) -> FloatArray:
    """Stacked closure residuals (n_rows,) [m, rad] from the frame placements in ``data``."""
    omf = data.data.oMf
    if model.all_3d:
        pa = np.array([omf[f].translation for f, _ in model.closure_frames])
        pb = np.array([omf[f].translation for _, f in model.closure_frames])
        return (pa - pb).reshape(-1)
    out = np.empty(model.n_rows)
    blocks = zip(model.spec.closures, model.closure_frames, model.rows, strict=True)
    for c, (fa, fb), rows in blocks:
        ma, mb = omf[fa], omf[fb]
        if c.mask is not None:
            ra = ma.rotation
            full = np.zeros(6)
            full[:3] = ra.T @ (ma.translation - mb.translation)
            if c.kind == "6d":
                full[3:] = pin.log3(mb.rotation.T @ ra)
            out[rows] = full[list(c.kept)]
            continue
        out[rows.start : rows.start + 3] = ma.translation - mb.translation
        if c.kind == "6d":
            out[rows.start + 3 : rows.stop] = pin.log3(ma.rotation @ mb.rotation.T)
    return out


def _skew(w: FloatArray) -> FloatArray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` of two 3-vectors (``np.cross`` costs ten times more on the hot path)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _masked_jacobian(
    model: ChainModel, data: ClosedChainData, c: Closure, fa: int, fb: int
) -> FloatArray:
    """The kept rows (len(c.kept) × nv) of a masked closure (see the module)."""
    ma, mb = data.data.oMf[fa], data.data.oMf[fb]
    ja, jb = frame_jacobian(model, data, fa), frame_jacobian(model, data, fb)
    rt = ma.rotation.T
    full = np.zeros((6, model.nv))
    e = ma.translation - mb.translation
    full[:3] = rt @ (ja[:3] - jb[:3] + _skew(e) @ ja[3:])
    if c.kind == "6d":
        full[3:] = pin.Jlog3(mb.rotation.T @ ma.rotation) @ rt @ (ja[3:] - jb[3:])
    return full[list(c.kept)]


def _jlog3_rate(theta: FloatArray, theta_d: FloatArray) -> FloatArray:
    """``d/dt Jlog3`` (3 × 3) at ``log3(R) = theta`` moving at ``theta_d``, with
    ``Jlog3 = I + ½[θ]× + α(|θ|)[θ]×²``, ``α = 1/θ² − (1 + cos θ)/(2θ sin θ)``."""
    n = float(np.linalg.norm(theta))
    w, wd = _skew(theta), _skew(theta_d)
    if n < 1e-3:  # the series: α = 1/12 + θ²/720, α' = θ/360
        alpha, d_alpha = 1.0 / 12.0 + n * n / 720.0, n / 360.0
    else:
        sn, cs = math.sin(n), math.cos(n)
        alpha = 1.0 / (n * n) - (1.0 + cs) / (2.0 * n * sn)
        d_alpha = -2.0 / n**3 + (n * sn * sn + (1.0 + cs) * (sn + n * cs)) / (2.0 * n * n * sn * sn)
    n_d = float(theta @ theta_d) / n if n > 0.0 else 0.0
    return np.asarray(0.5 * wd + d_alpha * n_d * (w @ w) + alpha * (wd @ w + w @ wd))


def masked_drift(
    model: ChainModel, data: ClosedChainData, c: Closure, fa: int, fb: int
) -> FloatArray:
    """``J̇ v`` of the kept rows of a masked closure, from the velocities and the
    zero-acceleration pass in ``data`` (``forwardKinematics(q, v, 0)`` then
    ``updateFramePlacements``): the second derivative of its residual along ``v``."""
    pm, d = model.pinocchio, data.data
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    ma, mb = d.oMf[fa], d.oMf[fb]
    va, vb = pin.getFrameVelocity(pm, d, fa, lwa), pin.getFrameVelocity(pm, d, fb, lwa)
    aa = pin.getFrameClassicalAcceleration(pm, d, fa, lwa)
    ab = pin.getFrameClassicalAcceleration(pm, d, fb, lwa)
    rt = ma.rotation.T
    w_a = va.angular
    e = ma.translation - mb.translation
    e_d = va.linear - vb.linear
    full = np.zeros(6)
    # d²/dt² R_aᵀ e = R_aᵀ (ë − ω̇_a × e − 2 ω_a × ė + ω_a × (ω_a × e))
    e_dd = aa.linear - ab.linear
    full[:3] = rt @ (
        e_dd - _cross(aa.angular, e) - 2.0 * _cross(w_a, e_d) + _cross(w_a, _cross(w_a, e))
    )
    if c.kind == "6d":
        rel = mb.rotation.T @ ma.rotation
        theta = pin.log3(rel)
        jl = pin.Jlog3(rel)
        dw = va.angular - vb.angular
        w_loc = rt @ dw  # Ṙ = R [w_loc]×
        w_loc_d = rt @ (aa.angular - ab.angular - _cross(w_a, dw))
        full[3:] = jl @ w_loc_d + _jlog3_rate(theta, jl @ w_loc) @ w_loc
    return full[list(c.kept)]


def jacobian(model: ChainModel, data: ClosedChainData) -> FloatArray:
    """Closure Jacobian (n_rows × nv, base axes) from the Jacobians in ``data``."""
    if model.all_3d:
        m, d, lwa = model.pinocchio, data.data, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        gfj = pin.getFrameJacobian
        return np.concatenate(
            [gfj(m, d, fa, lwa)[:3] - gfj(m, d, fb, lwa)[:3] for fa, fb in model.closure_frames]
        )
    jac = np.empty((model.n_rows, model.nv))
    blocks = zip(model.spec.closures, model.closure_frames, model.rows, strict=True)
    for c, (fa, fb), rows in blocks:
        if c.mask is not None:
            jac[rows] = _masked_jacobian(model, data, c, fa, fb)
            continue
        d = frame_jacobian(model, data, fa) - frame_jacobian(model, data, fb)
        jac[rows] = d[:3] if c.kind == "3d" else d
    return jac


def closure_residual(model: ChainModel, data: ClosedChainData, q: ArrayLike) -> FloatArray:
    """Stacked closure residuals in the base frame (a masked closure: its kept components,
    ``frame_a`` axes), (n_rows,) [m, rad]."""
    update(model, data, np.asarray(q, dtype=float))
    return residual(model, data)


def constraint_jacobian(
    model: ChainModel, data: ClosedChainData, q: ArrayLike, world: bool = True
) -> FloatArray:
    """The closure Jacobian (n_rows × nv): the derivative of :func:`closure_residual` along
    ``pin.integrate(q, v)``; ``world=False`` rotates each block into the axes of its
    ``frame_a`` (Pinocchio's LOCAL convention for the first frame; a masked closure's rows
    are in those axes either way)."""
    qq = np.asarray(q, dtype=float)
    update(model, data, qq)
    jac = jacobian(model, data)
    if not world:
        blocks = zip(model.spec.closures, model.closure_frames, model.rows, strict=True)
        for c, (fa, _), rows in blocks:
            if c.mask is not None:
                continue
            rt = data.data.oMf[fa].rotation.T
            for s in range(rows.start, rows.stop, 3):
                jac[s : s + 3] = rt @ jac[s : s + 3]
    return jac


def neutral(model: ChainModel) -> FloatArray:
    """Pinocchio's neutral configuration with the loop file's ``home`` values applied."""
    q = pin.neutral(model.pinocchio)
    for iq, vals in model.home_values:
        q[iq : iq + len(vals)] = vals
    return q


def newton(
    model: ChainModel,
    data: ClosedChainData,
    q: FloatArray,
    cols: NDArray[np.intp] | None,
    tol: float,
    max_iter: int,
    raise_on_failure: bool,
    target: FloatArray | None = None,
) -> ClosureResult:
    """Newton (least-squares, rank-revealing) steps on the Lie group (``pin.integrate``),
    limited to 0.3 per coordinate, on the closures (plus the task ``x(q) = target`` when
    given), moving the velocity columns ``cols`` (``None``: all).

    Raises:
        ClosureNotConverged: the residual stays above ``tol`` (and ``raise_on_failure``).
    """
    res = math.inf
    it = 0
    nv = model.nv
    for it in range(max_iter + 1):
        update(model, data, q)
        r = residual(model, data)
        if target is not None:
            r = np.concatenate([r, task_error(model, data, q, target)])
        res = float(np.max(np.abs(r))) if r.size else 0.0
        if res <= tol:
            return ClosureResult(q, res, it, True)
        if it == max_iter or not math.isfinite(res):
            break
        jac = jacobian(model, data)
        if target is not None:
            jac = np.vstack([jac, task_jacobian(model, data, q)])
        dv = np.zeros(nv)
        if cols is None:
            dv[:], _ = lstsq(jac, -r)
        else:
            dv[cols], _ = lstsq(jac[:, cols], -r)
        step = float(np.max(np.abs(dv))) if dv.size else 0.0
        if not math.isfinite(step):
            break
        if step > STEP_LIMIT:
            dv *= STEP_LIMIT / step
        q = pin.integrate(model.pinocchio, q, dv)
    if raise_on_failure:
        raise ClosureNotConverged(res, it, f"closed chain {model.source}")
    return ClosureResult(q, res, it, False)


def assemble(
    model: ChainModel,
    data: ClosedChainData,
    q0: ArrayLike,
    tol: float = 1e-13,
    max_iter: int = 100,
) -> ClosureResult:
    """Close the loops moving every joint (minimum-norm Newton steps).

    Raises:
        ClosureNotConverged: if the residual stays above ``tol``.
    """
    return newton(model, data, np.array(q0, dtype=float), None, tol, max_iter, True)


def close_loops(
    model: ChainModel,
    data: ClosedChainData,
    q0: ArrayLike,
    tol: float = 1e-13,
    max_iter: int = 50,
    raise_on_failure: bool = True,
) -> ClosureResult:
    """Close the loops by Newton steps on the passive coordinates, actuated ones fixed.

    Raises:
        ClosureNotConverged: if the residual stays above ``tol`` (and ``raise_on_failure``).
    """
    return newton(
        model, data, np.array(q0, dtype=float), model.passive_v, tol, max_iter, raise_on_failure
    )


def continuation(
    model: ChainModel,
    data: ClosedChainData,
    q_start: FloatArray,
    qa: FloatArray,
    steps: int,
    tol: float,
) -> ClosureResult:
    """Close the loops at the actuated coordinates ``qa`` by continuation from the closed
    ``q_start`` along a straight path of the actuated coordinates, in ``steps`` stages
    (halved on failure, doubled back after a success), which keeps ``q_start``'s branch.

    Raises:
        ClosureNotConverged: a stage cannot be closed even at 1e-4 of the path.
    """
    act_q = model.actuated_q
    start = q_start[act_q].copy()
    s, ds = 0.0, 1.0 / max(steps, 1)
    last = ClosureResult(q_start, 0.0, 0, True)
    while s < 1.0:
        s_next = min(1.0, s + ds)
        trial = last.q.copy()
        trial[act_q] = start + (qa - start) * s_next
        res = close_loops(
            model, data, trial, tol=tol if s_next >= 1.0 else 1e-8, raise_on_failure=False
        )
        if res.converged:
            last, s = res, s_next
            ds = min(ds * 2.0, 1.0 / max(steps, 1))
        else:
            ds *= 0.5
            if ds < 1e-4:
                raise ClosureNotConverged(res.residual, res.iterations, "DGM continuation")
    return last
