"""Geometric and kinematic models of a closed chain: IGM (batched), DGM (continuation),
velocities and accelerations of closed motions.

- :func:`igm`: Newton (least squares) on the closure and task equations over every
  coordinate, from a guess (default the model's home, whose branch it keeps near home).
- :func:`dgm`: continuation from home along a straight path of the actuated coordinates.
- :func:`actuated_motion`, :func:`task_motion`: the full ``(v, a)`` of a closed configuration
  from the actuated rates or the main-coordinate rates (``J v = 0``, ``J a + J̇ v = 0``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.batch_igm import newton_batch
from rrs_pin.core.batch_schedule import solve_grid
from rrs_pin.core.closure import (
    close_loops,
    continuation,
    jacobian,
    lstsq,
    masked_drift,
    newton,
    update,
)
from rrs_pin.core.conditioning import reciprocal_condition, singular
from rrs_pin.core.data import ClosedChainData, ClosureResult
from rrs_pin.core.exceptions import JointLimitViolated
from rrs_pin.core.limits import checked, wrap_to_limits
from rrs_pin.core.matrices import basis
from rrs_pin.core.model import ChainModel, FloatArray
from rrs_pin.core.rotations import euler_rate_matrix_xyz, euler_xyz_from_matrix
from rrs_pin.core.task import end_effector, task_jacobian

__all__ = [
    "BatchIgmResult",
    "actuated_motion",
    "dgm",
    "drift",
    "igm",
    "igm_batch",
    "task_jacobian_at",
    "task_motion",
]


class BatchIgmResult(NamedTuple):
    """IGM of many poses."""

    q: FloatArray  # (N, nq)
    residual: FloatArray  # (N,) max |closure and task residual|
    converged: NDArray[np.bool_]  # (N,)


def igm(
    model: ChainModel,
    data: ClosedChainData,
    x: ArrayLike,
    q_guess: ArrayLike | None = None,
    tol: float = 1e-12,
    max_iter: int = 60,
    raise_on_failure: bool = True,
    check_limits: bool = True,
) -> ClosureResult:
    """Inverse geometric model: the closed configuration whose main coordinates are ``x``.

    Args:
        check_limits: refuse a solution outside the joint limits of the robot file
            (``False``: return it, revolute joints wrapped into their limits where possible).

    Raises:
        ClosureNotConverged: if the residual stays above ``tol``.
        JointLimitViolated: (``check_limits``) a joint is outside its limits.
    """
    target = np.asarray(x, dtype=float).reshape(model.n_coordinates)
    q0 = model.home() if q_guess is None else np.array(q_guess, dtype=float)
    res = newton(model, data, q0, None, tol, max_iter, raise_on_failure, target=target)
    if not res.converged:
        return res
    if check_limits:
        return checked(model, data, res, tol)
    return ClosureResult(wrap_to_limits(model, res.q), res.residual, res.iterations, True)


def igm_batch(
    model: ChainModel,
    data: ClosedChainData,
    xs: ArrayLike,
    q_guess: ArrayLike | None = None,
    warm_start: bool = False,
    tol: float = 1e-12,
) -> BatchIgmResult:
    """:func:`igm` of many poses ``xs`` (N × n_c); never raises for one pose.

    The poses are solved together (:mod:`rrs_pin.core.batch_igm`: the scalar Newton in
    lockstep, one batched linear solve per step), each to the solution the scalar Newton
    reaches from the same start, polished by one more step (to rounding).

    Args:
        xs: poses (N, n_c); with ``warm_start``, a grid of poses (S₁, …, S_d, n_c) is
            solved as a grid (results flat, row-major).
        warm_start: start each pose from an already solved neighbour: along a path (N, n_c)
            the previous samples, over a grid the neighbouring points (a pose that fails
            from its neighbour is retried from ``q_guess``); otherwise every pose starts
            from ``q_guess`` (default home).
    """
    arr = np.asarray(xs, dtype=float)
    q_ref = model.home() if q_guess is None else np.array(q_guess, dtype=float)
    if warm_start:
        grid = arr.reshape(-1, model.n_coordinates) if arr.ndim <= 2 else arr
        seed = (0,) if grid.ndim == 2 else None
        sol = solve_grid(model, data, grid, q_ref, seed=seed, tol=tol)
    else:
        flat = arr.reshape(-1, model.n_coordinates)
        sol = newton_batch(model, data, np.broadcast_to(q_ref, (len(flat), model.nq)), flat, tol)
    return BatchIgmResult(sol.q, sol.residual, sol.converged)


def dgm(
    model: ChainModel,
    data: ClosedChainData,
    q_act: ArrayLike,
    q_guess: ArrayLike | None = None,
    steps: int = 4,
    tol: float = 1e-13,
) -> ClosureResult:
    """Direct geometric model: the closed configuration of given actuated coordinates.

    Args:
        q_act: actuated joint coordinates (n_a,) [rad or m].
        q_guess: configuration to start from (its branch is kept); default: continuation
            from home along a straight path of the actuated coordinates, in ``steps`` stages.

    Raises:
        ValueError: ``q_act`` has the wrong shape or is not finite.
        ClosureNotConverged: if the continuation fails.
        JointLimitViolated: the closed configuration has a joint outside the limits of the
            robot file (revolute joints are first shifted by 2π into them when one is).
    """
    return checked(model, data, _dgm(model, data, q_act, q_guess, steps, tol), tol)


def _dgm(
    model: ChainModel,
    data: ClosedChainData,
    q_act: ArrayLike,
    q_guess: ArrayLike | None,
    steps: int,
    tol: float,
) -> ClosureResult:
    qa = np.asarray(q_act, dtype=float)
    if qa.shape != (len(model.actuated_q),) or not np.all(np.isfinite(qa)):
        raise ValueError(
            f"q must be {len(model.actuated_q)} finite actuated coordinates, got {q_act!r}"
        )
    from rrs_pin.core.closure import neutral

    probe = neutral(model)
    probe[model.actuated_q] = qa
    act = set(model.actuated_q.tolist())
    wrapped = wrap_to_limits(model, probe)
    for name, iq, lo, hi, _ in model.limits:
        if iq in act and not lo <= wrapped[iq] <= hi:
            raise JointLimitViolated(name, float(probe[iq]), lo, hi)
    qa = wrapped[model.actuated_q]
    if q_guess is not None:
        q = np.array(q_guess, dtype=float)
        q[model.actuated_q] = qa
        return close_loops(model, data, q, tol=tol)
    return continuation(model, data, model.home(), qa, steps, tol)


def drift(
    model: ChainModel, data: ClosedChainData, q: FloatArray, v: FloatArray, task: bool = True
) -> tuple[FloatArray, FloatArray]:
    """``J̇ v`` of the closures and ``Ṫ v`` of the task (one zero-acceleration pass)."""
    pm, d = model.pinocchio, data.data
    pin.forwardKinematics(pm, d, q, v, np.zeros(pm.nv))
    pin.updateFramePlacements(pm, d)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jd = np.empty(model.n_rows)
    blocks = zip(model.spec.closures, model.closure_frames, model.rows, strict=True)
    for c, (fa, fb), rows in blocks:
        if c.mask is not None:  # rows in frame_a's axes: rrs_pin.core.closure
            jd[rows] = masked_drift(model, data, c, fa, fb)
            continue
        aa = pin.getFrameClassicalAcceleration(pm, d, fa, lwa)
        ab = pin.getFrameClassicalAcceleration(pm, d, fb, lwa)
        jd[rows.start : rows.start + 3] = aa.linear - ab.linear
        if c.kind == "6d":
            jd[rows.start + 3 : rows.stop] = aa.angular - ab.angular
    td = np.zeros(model.n_coordinates)
    if task and model.needs_frame:
        acc = pin.getFrameClassicalAcceleration(pm, d, model.end_effector_frame, lwa)
        vel = pin.getFrameVelocity(pm, d, model.end_effector_frame, lwa)
        a_, b_, _ = euler_xyz_from_matrix(end_effector(model, data).rotation)
        e = euler_rate_matrix_xyz(a_, b_)
        eta_d = np.linalg.solve(e, vel.angular)
        ca, sa, cb, sb = math.cos(a_), math.sin(a_), math.cos(b_), math.sin(b_)
        ad, bd, gd = eta_d
        c2d = ad * np.array([0.0, -sa, ca])
        c3d = np.array([cb * bd, -ca * cb * ad + sa * sb * bd, -sa * cb * ad - ca * sb * bd])
        e_dot_eta = bd * c2d + gd * c3d
        eta_dd = np.linalg.solve(e, acc.angular - e_dot_eta)
        for k, (kind, idx) in enumerate(model.coordinates):
            if kind == "joint":
                continue
            td[k] = acc.linear[idx - 3] if idx >= 3 else eta_dd[idx]
    return jd, td


def actuated_motion(
    model: ChainModel, data: ClosedChainData, q: ArrayLike, qd_a: ArrayLike, qdd_a: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Full ``(v, a)`` of a closed configuration from the actuated rates and accelerations
    (``J v = 0``, ``J a + J̇ v = 0``)."""
    qq = np.asarray(q, dtype=float)
    update(model, data, qq)
    jac = jacobian(model, data)
    g = basis(model, jac)
    v = g @ np.asarray(qd_a, dtype=float)
    jd, _ = drift(model, data, qq, v)
    a = g @ np.asarray(qdd_a, dtype=float)
    corr, _ = lstsq(jac[:, model.passive_v], -jd)
    a[model.passive_v] += corr
    return v, a


def task_motion(
    model: ChainModel, data: ClosedChainData, q: ArrayLike, xd: ArrayLike, xdd: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Full ``(v, a)`` of a closed configuration from the main-coordinate rates ``ẋ`` and
    accelerations ``ẍ``.

    Raises:
        SingularConfiguration: the closure and task rows do not determine ``v``.
    """
    qq = np.asarray(q, dtype=float)
    update(model, data, qq)
    m = np.vstack([jacobian(model, data), task_jacobian(model, data, qq)])
    rhs = np.concatenate([np.zeros(model.n_rows), np.asarray(xd, dtype=float)])
    v, r = lstsq(m, rhs)
    if r < model.nv - model.idle_dof:  # idle freedoms: the minimum-norm v does not move them
        raise singular("type2", float(reciprocal_condition(m)), "the closure + task rows")
    jd, td = drift(model, data, qq, v)
    a, _ = lstsq(m, np.concatenate([-jd, np.asarray(xdd, dtype=float) - td]))
    return v, a


def task_jacobian_at(model: ChainModel, data: ClosedChainData, q: ArrayLike) -> FloatArray:
    """``T`` (n_c × nv) with ``ẋ = T v`` at ``q``."""
    qq = np.asarray(q, dtype=float)
    update(model, data, qq)
    return task_jacobian(model, data, qq)
