"""Closure of the loops: residual and Jacobian of the closures, Newton on the Lie group,
assembly and continuation.

Every closure is written in the base frame: for a ``"3d"`` closure between frames ``a`` and
``b`` the residual is ``p_a − p_b`` and its Jacobian ``J_a − J_b`` (linear rows of the
LOCAL_WORLD_ALIGNED frame Jacobians); a ``"6d"`` closure adds ``log3(R_a R_bᵀ)`` with the
angular rows. Redundant closures (a planar linkage closed by a 3-D point constraint has a row
that is identically zero) are handled by rank-revealing least squares (:func:`lstsq`).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.conditioning import SINGULAR_RCOND
from rrs_pin.core.data import ClosedChainData, ClosureResult
from rrs_pin.core.exceptions import ClosureNotConverged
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
        out[rows.start : rows.start + 3] = ma.translation - mb.translation
        if c.kind == "6d":
            out[rows.start + 3 : rows.stop] = pin.log3(ma.rotation @ mb.rotation.T)
    return out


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
        d = frame_jacobian(model, data, fa) - frame_jacobian(model, data, fb)
        jac[rows] = d[:3] if c.kind == "3d" else d
    return jac


def closure_residual(model: ChainModel, data: ClosedChainData, q: ArrayLike) -> FloatArray:
    """Stacked closure residuals in the base frame, (n_rows,) [m, rad]."""
    update(model, data, np.asarray(q, dtype=float))
    return residual(model, data)


def constraint_jacobian(
    model: ChainModel, data: ClosedChainData, q: ArrayLike, world: bool = True
) -> FloatArray:
    """The closure Jacobian (n_rows × nv): the derivative of :func:`closure_residual` along
    ``pin.integrate(q, v)``; ``world=False`` rotates each block into the axes of its
    ``frame_a`` (Pinocchio's LOCAL convention for the first frame)."""
    qq = np.asarray(q, dtype=float)
    update(model, data, qq)
    jac = jacobian(model, data)
    if not world:
        for (fa, _), rows in zip(model.closure_frames, model.rows, strict=True):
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
