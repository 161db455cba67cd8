"""Schedules of the batched IGM (:mod:`rrs_pin.core.batch_igm`): which solved neighbour
each pose of a path or a grid starts from, and which poses form one batch.

The schedule (:func:`solve_grid`; a path is a grid of one axis) solves a coarse subgrid first
(every 64th sample of a path in sequence, each from the previous one, a shorter stride while
coarse samples are more than :data:`PATH_COARSE_STEP` apart; the coarse points of a
grid by waves from the point nearest the start pose), then halves the stride down to 1, one
axis after the other: every new point lies between two solved neighbours and all the points
of a level are one batch. A pose that fails from its neighbours is retried from the fallback
configuration (home), as the scalar path does.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from rrs_pin.core.batch_igm import BatchPlan, BatchSolve, newton_batch, plan_of
from rrs_pin.core.data import ClosedChainData
from rrs_pin.core.limits import wrap_to_limits
from rrs_pin.core.model import ChainModel, FloatArray

__all__ = ["MIDPOINT_SPREAD", "midpoints", "solve_grid"]

IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]

MIDPOINT_SPREAD = 0.5
"""Largest coordinate difference [rad, m, -] between two solved neighbours whose midpoint
starts the point between them (farther apart: the point starts from the one before it)."""


def midpoints(model: ChainModel, plan: BatchPlan, qa: FloatArray, qb: FloatArray) -> FloatArray:
    """Configurations halfway between ``qa`` and ``qb`` (N, nq): the average, its unit
    blocks normalised (``pin.interpolate`` at 0.5 for joints of other types)."""
    if not plan.averageable:
        pm = model.pinocchio
        return np.array([pin.interpolate(pm, a, b, 0.5) for a, b in zip(qa, qb, strict=True)])
    mid = 0.5 * (qa + qb)
    for start, length in plan.unit_blocks:
        block = mid[:, start : start + length]
        block /= np.linalg.norm(block, axis=1, keepdims=True)
    return mid


def _finish(model: ChainModel, sol: BatchSolve, wrap: bool) -> BatchSolve:
    if not wrap or not sol.converged.any():
        return sol
    q = sol.q.copy()
    q[sol.converged] = wrap_to_limits(model, q[sol.converged])
    return BatchSolve(q, sol.residual, sol.iterations, sol.converged)


class _Grid:
    """The running state of a schedule: flat results and what has been solved."""

    def __init__(
        self,
        model: ChainModel,
        data: ClosedChainData,
        flat: FloatArray,
        start: FloatArray,
        fallback: FloatArray,
        tol: float,
        max_iter: int,
        wrap: bool,
    ) -> None:
        n = flat.shape[0]
        self.model, self.data, self.flat = model, data, flat
        self.start, self.fallback = start, fallback
        self.start_is_fallback = bool(np.array_equal(start, fallback))
        self.tol, self.max_iter, self.wrap = tol, max_iter, wrap
        self.out = BatchSolve(
            np.full((n, model.nq), np.nan),
            np.full(n, math.inf),
            np.zeros(n, dtype=int),
            np.zeros(n, dtype=bool),
        )

    def solve(self, idx: IntArray, src: IntArray, other: IntArray | None = None) -> None:
        """Solve the points ``idx``, each from the solution of ``src`` (−1: the start
        configuration), or from the midpoint of the solutions of ``src`` and ``other`` where
        ``other`` ≥ 0 and the two are within :data:`MIDPOINT_SPREAD`; a point that fails from
        anything but the fallback is retried from the fallback."""
        if not idx.size:
            return
        model, out = self.model, self.out
        own = src >= 0
        starts = np.empty((idx.size, model.nq))
        starts[own] = out.q[src[own]]
        starts[~own] = self.start
        if other is not None and np.any(other >= 0):
            pair = np.flatnonzero(other >= 0)
            qa, qb = out.q[src[pair]], out.q[other[pair]]
            near = np.max(np.abs(qa - qb), axis=1) <= MIDPOINT_SPREAD
            plan = plan_of(model, self.data)
            starts[pair[near]] = midpoints(model, plan, qa[near], qb[near])
        sol = newton_batch(model, self.data, starts, self.flat[idx], self.tol, self.max_iter)
        retry = np.flatnonzero(~sol.converged & (own | (not self.start_is_fallback)))
        if retry.size:
            again = newton_batch(
                model,
                self.data,
                np.broadcast_to(self.fallback, (retry.size, model.nq)),
                self.flat[idx[retry]],
                self.tol,
                self.max_iter,
            )
            for f in BatchSolve._fields:
                getattr(sol, f)[retry] = getattr(again, f)
        sol = _finish(model, sol, self.wrap)
        for f in BatchSolve._fields:
            getattr(out, f)[idx] = getattr(sol, f)


PATH_COARSE_STEP = 0.25
"""Largest change of a main coordinate [rad or m] between two coarse points of a path: the
coarse points are continued one from the other, and a longer jump could land the Newton
iterations on another assembly branch where the sample-by-sample continuation would not."""


def _path_stride(flat: FloatArray, big: int) -> int:
    """``big`` halved until no two coarse points of the path are more than
    :data:`PATH_COARSE_STEP` apart in any coordinate."""
    finite = np.where(np.isfinite(flat), flat, 0.0)
    while big > 1:
        jumps = np.abs(finite[big:] - finite[:-big]) if flat.shape[0] > big else np.zeros(1)
        if float(np.max(jumps, initial=0.0)) <= PATH_COARSE_STEP:
            break
        big //= 2
    return big


def _stride(shape: tuple[int, ...], cap: int) -> int:
    """The coarsest stride of the refinement: a power of two, at most ``cap`` and at most
    half of the shortest axis (axes of one point do not count)."""
    sizes = [n for n in shape if n > 1]
    if not sizes:
        return 1
    s = 1
    while 2 * s <= min(cap, (min(sizes) - 1) // 2):
        s *= 2
    return s


def solve_grid(
    model: ChainModel,
    data: ClosedChainData,
    xs: FloatArray,
    q_start: FloatArray,
    fallback: FloatArray | None = None,
    tol: float = 1e-12,
    max_iter: int = 60,
    wrap: bool = False,
    skip_nonfinite: bool = False,
    seed: tuple[int, ...] | None = None,
    stride: int | None = None,
) -> BatchSolve:
    """The IGM over a grid of poses ``xs`` (S₁, …, S_d, n_c), each point warm-started from
    an already solved neighbour (flat results, (S₁⋯S_d, …)).

    The points of the coarse grid (every ``stride``-th index on each axis) are solved
    first, by waves of index distance from ``seed`` (default: the coarse point nearest the
    pose of ``q_start``), each from its converged neighbour one step nearer (``q_start`` at
    the seed; in one dimension from the last converged point before it, as a path). Then the
    stride is halved down to 1, one axis after the other: each new point lies halfway
    between two solved ones along that axis and starts from the one before it (the one after
    it if that one failed; the fallback if both did), all of them in one batch. A point that
    fails from a neighbour is retried from ``fallback`` (default ``q_start``).

    Args:
        wrap: wrap converged solutions into the joint limits (the scalar IGM's
            ``check_limits=False`` result); neighbours start from the wrapped ones.
        skip_nonfinite: leave non-finite poses unsolved (not converged, NaN).
        stride: coarsest stride (a power of two; default up to 64, at most half the
            shortest axis, and on a path at most what keeps consecutive coarse points
            :data:`PATH_COARSE_STEP` apart); 1: every point by waves.
    """
    xx = np.asarray(xs, dtype=float)
    shape = tuple(int(n) for n in xx.shape[:-1])
    flat = xx.reshape(-1, model.n_coordinates)
    n = flat.shape[0]
    q_ref = np.array(q_start, dtype=float)
    fb = q_ref if fallback is None else np.array(fallback, dtype=float)
    grid = _Grid(model, data, flat, q_ref, fb, tol, max_iter, wrap)
    if not n:
        return grid.out
    finite = np.all(np.isfinite(flat), axis=1) if skip_nonfinite else np.ones(n, dtype=bool)
    big = _stride(shape, 64) if stride is None else max(1, int(stride))
    if stride is None and len([m for m in shape if m > 1]) == 1:  # a path: bounded jumps
        big = _path_stride(flat, big)
    index = np.indices(shape).reshape(len(shape), -1)
    strides = np.array([int(np.prod(shape[a + 1 :], dtype=int)) for a in range(len(shape))])
    coarse = np.flatnonzero(np.all(index % big == 0, axis=0))
    _solve_coarse(grid, index, strides, coarse, big, finite, q_ref, seed)
    s = big // 2
    while s >= 1:
        for a in range(len(shape)):
            new = np.ones(n, dtype=bool)
            for b in range(len(shape)):
                m = index[b] % (2 * s)
                new &= (m == s) if b == a else ((index[b] % s == 0) if b < a else (m == 0))
            idx = np.flatnonzero(new & finite)
            before, after = idx - s * strides[a], idx + s * strides[a]
            ok_after = index[a, idx] + s < shape[a]
            src = np.where(grid.out.converged[before], before, -1)
            use_after = (src < 0) & ok_after
            use_after[use_after] = grid.out.converged[after[use_after]]
            src[use_after] = after[use_after]
            both = (src == before) & ok_after
            both[both] = grid.out.converged[after[both]]
            grid.solve(idx, src, np.where(both, after, -1))
        s //= 2
    return grid.out


def _solve_coarse(
    grid: _Grid,
    index: NDArray[np.int_],
    strides: NDArray[np.int_],
    coarse: IntArray,
    big: int,
    finite: BoolArray,
    q_ref: FloatArray,
    seed: tuple[int, ...] | None,
) -> None:
    """Waves over the coarse points (see :func:`solve_grid`)."""
    from rrs_pin.core.task import pose

    out = grid.out
    live = coarse[finite[coarse]]
    if not live.size:
        return
    cidx = index[:, live] // big
    if seed is None:
        x0 = pose(grid.model, grid.data, q_ref)
        pts = grid.flat[live]
        span = np.ptp(pts, axis=0)
        span = np.where(span > 0.0, span, 1.0)
        at = cidx[:, int(np.argmin(np.sum(np.abs((pts - x0) / span), axis=1)))]
    else:
        at = np.array(seed, dtype=int) // big
    offset = cidx - at[:, None]
    wave = np.sum(np.abs(offset), axis=0)
    if index.shape[0] == 1 and not np.any(offset < 0):  # a path from its first point
        prev = -1
        for k in live:
            grid.solve(np.array([k]), np.array([prev]))
            if out.converged[k]:
                prev = int(k)
        return
    flat_of = {int(k): i for i, k in enumerate(live)}
    preds = []
    for a in range(index.shape[0]):
        step = -np.sign(offset[a]) * big * strides[a]
        cand = np.where(offset[a] != 0, live + step, -1)
        preds.append(np.array([c if c in flat_of else -1 for c in cand.tolist()]))
    for w in range(int(wave.max()) + 1):
        members = np.flatnonzero(wave == w)
        src = np.full(members.size, -1)
        for pr in preds:
            cand = pr[members]
            take = (src < 0) & (cand >= 0)
            take[take] = out.converged[cand[take]]
            src[take] = cand[take]
        grid.solve(live[members], src)
