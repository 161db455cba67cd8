"""Reachable orientations of a mount: cached (alpha, beta) grids and the best reachable
orientation for a target, for any mechanism that can point (its main coordinates include
``alpha`` and ``beta``: the task frame's z axis ``R[:, 2]`` with ``R = Rx(α) Ry(β) Rz(γ)``).

A pose of the pointing applications is :func:`pointing_poses`: ``α`` and ``β`` set, the
height ``Z`` (when the mechanism has that coordinate) set, every other main coordinate at
its :meth:`~rrs_pin.mechanisms.interface.Mechanism.working_pose` value. A mechanism with
vectorised closed forms scans a whole ``(α, β)`` grid at once; the generic engine (pose by
pose) grows the section from the home orientation, each wave of neighbouring cells
warm-started from the previous one, so that it stays on the assembly branch of home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rrs_pin.apps.pointing import (
    angle_between,
    normal_from_orientation,
    orientation_from_normal,
    pointing_mechanism,
    pointing_poses,
    spin_angle,
)
from rrs_pin.mechanisms.interface import Mechanism
from rrs_pin.mechanisms.registry import MechanismLike

__all__ = [
    "DEFAULT_Z",
    "ReachableGrid",
    "best_reachable",
    "determinants",
    "pointing_mechanism",
    "pointing_poses",
    "reachable_grid",
    "spin_angle",
]


FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

DEFAULT_Z = 0.85
"""Default platform height [m]: the paper's trajectory height (SPEC §7), near the largest
real-joint ``(α, β)`` section of the paper's design."""


def determinants(mech: Mechanism, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``det A`` and ``det B`` of ``A ẋ = B q̇`` at poses ``x`` (S, m); NaN where the loops
    do not close or the matrices are not square."""
    flat = np.asarray(x, dtype=float).reshape(-1, mech.n_coordinates)
    det_a = np.full(flat.shape[0], np.nan)
    det_b = np.full(flat.shape[0], np.nan)
    if flat.shape[0]:
        mats = mech.matrices(flat)
        a, b = np.asarray(mats.A), np.asarray(mats.B)
        with np.errstate(invalid="ignore"):  # NaN matrices where the loops do not close
            if a.shape[-1] == a.shape[-2]:
                det_a = np.linalg.det(a)
            if b.shape[-1] == b.shape[-2]:
                det_b = np.linalg.det(b)
    shape = np.asarray(x).shape[:-1]
    return det_a.reshape(shape), det_b.reshape(shape)


_CHUNK = 2000  # targets per refinement block: 2000 x 121 poses keep the IGM temporaries small
_REFINE = 5  # local grids of (2·5 + 1)² points
_STARTS = 6  # grid refinement starts from the 6 nearest reachable grid normals


# ----------------------------------------------------------------------------- reachable grid
@dataclass(frozen=True, eq=False)
class ReachableGrid:
    """Reachable orientations on a regular ``(α, β)`` grid at one height.

    Attributes:
        z: platform height [m].
        step: grid step [rad].
        alpha, beta: grid axes [rad], shape (n,) each (the same range).
        valid: IGM validity, shape (n, n) (index [i, j] = (alpha[i], beta[j])).
        ideal: ideal joints (no sphere-cone test) when True.
        normals: unit normals of the valid cells, shape (K, 3), base axes.
        cells: (i, j) indices of the valid cells, shape (K, 2).
        singular_normals: normals halfway between neighbouring cells where ``det A`` or
            ``det B`` changes sign (IGM closable cells), shape (S, 3); ``None`` if not computed.
        boundary_psi, boundary_r: the section boundary in polar form about the home
            orientation, ``(α, β) = r (cos ψ, sin ψ)``, on a dense ψ grid (radial bisection);
            ``None`` when the section is not star-shaped about home (checked on the grid).
        boundary_iters: bisection steps of every radial boundary search on this grid (the
            polar boundary and the final search of :func:`best_reachable`).
    """

    z: float
    step: float
    alpha: FloatArray
    beta: FloatArray
    valid: BoolArray
    ideal: bool
    normals: FloatArray
    cells: NDArray[np.int64]
    singular_normals: FloatArray | None = None
    boundary_psi: FloatArray | None = None
    boundary_r: FloatArray | None = None
    boundary_iters: int = 40
    _trees: dict[str, Any] = field(default_factory=dict, repr=False)

    def tree(self, which: str = "valid") -> Any:
        """k-d tree of the valid (``"valid"``) or singular (``"singular"``) normals."""
        if which not in self._trees:
            from scipy.spatial import cKDTree

            pts = {
                "valid": self.normals,
                "singular": self.singular_normals,
                "boundary": self.boundary_normals,
            }[which]
            self._trees[which] = None if pts is None or len(pts) == 0 else cKDTree(pts)
        return self._trees[which]

    @property
    def boundary_normals(self) -> FloatArray | None:
        """Unit normals of the boundary samples, shape (M, 3), or ``None``."""
        if self.boundary_psi is None or self.boundary_r is None:
            return None
        r, p = self.boundary_r, self.boundary_psi
        return normal_from_orientation(r * np.cos(p), r * np.sin(p))

    def lookup(self, alpha: FloatArray, beta: FloatArray) -> BoolArray:
        """Validity of the nearest grid cell (False outside the grid)."""
        i = np.rint((np.asarray(alpha) - self.alpha[0]) / self.step)
        j = np.rint((np.asarray(beta) - self.beta[0]) / self.step)
        n = len(self.alpha)
        inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
        ii = np.where(inside, i, 0).astype(np.int64)
        jj = np.where(inside, j, 0).astype(np.int64)
        return inside & self.valid[ii, jj]


def reachable_grid(
    mech: MechanismLike,
    z: float,
    step: float = math.radians(1.0),
    ideal: bool = False,
    limit: float = math.radians(90.0),
    singularities: bool = False,
    boundary_rays: int = 3600,
    boundary_iters: int = 40,
) -> ReachableGrid:
    """Scan the ``(α, β)`` section at height ``z`` on a grid ``[−limit, limit]²``.

    Args:
        mech: the mechanism (or a family design).
        z: platform height [m] (ignored by a mechanism without a ``Z`` coordinate).
        step: grid step [rad].
        ideal: ideal joints (skip the sphere-cone test).
        limit: half-range of both angles [rad].
        singularities: also locate the sign changes of ``det A`` and ``det B``.
        boundary_rays: rays of the polar boundary (0: do not compute it).
        boundary_iters: bisection steps of the radial boundary searches (40 resolve
            ``limit/2^40``).

    A mechanism with closed forms is scanned on the whole grid; the generic engine grows the
    section from the home orientation (the connected part of the section that contains it:
    the same grid wherever the section is connected).
    """
    m = pointing_mechanism(mech)
    if not step > 0.0 or not limit > 0.0:
        raise ValueError(f"grid step and limit must be > 0, got {step}, {limit}")
    n_half = math.floor(limit / step + 1e-9)
    ax = step * np.arange(-n_half, n_half + 1, dtype=float)
    a, b = np.meshgrid(ax, ax, indexing="ij")
    x = pointing_poses(m, a, b, z)
    if m.closed_form:
        valid = m.reachable(x, ideal)
        cells = np.argwhere(valid)
    else:
        valid, cells = _grown_section(m, x, ideal, n_half)
    normals = normal_from_orientation(ax[cells[:, 0]], ax[cells[:, 1]])
    sing = None
    if singularities:
        # closable cells: the loops close within the joint limits (ideal joints)
        closable = m.reachable(x, True) if m.closed_form else valid
        pick = np.argwhere(closable) if m.closed_form else cells
        det_a = np.full(valid.shape, np.nan)
        det_b = np.full(valid.shape, np.nan)
        if len(pick):
            da, db = determinants(m, x[pick[:, 0], pick[:, 1]])
            det_a[pick[:, 0], pick[:, 1]] = da
            det_b[pick[:, 0], pick[:, 1]] = db
        pts = []
        for det in (det_a, det_b):
            sgn = np.sign(det)
            for axis in (0, 1):
                s0 = np.take(sgn, np.arange(len(ax) - 1), axis=axis)
                s1 = np.take(sgn, np.arange(1, len(ax)), axis=axis)
                hit = np.argwhere((s0 * s1) < 0)
                if len(hit):
                    ai = ax[hit[:, 0]] + (0.5 * step if axis == 0 else 0.0)
                    bj = ax[hit[:, 1]] + (0.5 * step if axis == 1 else 0.0)
                    pts.append(normal_from_orientation(ai, bj))
        sing = np.concatenate(pts) if pts else np.zeros((0, 3))
    psi = rad = None
    if boundary_rays > 0 and _valid(m, np.zeros(1), np.zeros(1), z, ideal)[0]:
        psi = np.linspace(-math.pi, math.pi, int(boundary_rays), endpoint=False)
        rad = _radial_boundary(m, z, psi, float(ax[-1]), ideal, int(boundary_iters))
        # Star-shaped check: no valid cell beyond, and no invalid cell inside, the boundary.
        rho = np.hypot(a, b)
        r_at = np.interp(np.arctan2(b, a), psi, rad, period=2.0 * math.pi)
        slack = 1.5 * step
        if np.any(valid & (rho > r_at + slack) & (rho <= ax[-1])) or np.any(
            ~valid & (rho < r_at - slack)
        ):
            psi = rad = None
    return ReachableGrid(
        float(z),
        float(step),
        ax,
        ax.copy(),
        valid,
        bool(ideal),
        normals,
        cells,
        sing,
        psi,
        rad,
        int(boundary_iters),
    )


_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def _grown_section(
    mech: Mechanism, x: FloatArray, ideal: bool, centre: int
) -> tuple[BoolArray, NDArray[np.int64]]:
    """Valid cells of the grid of poses ``x`` (n, n, m) connected (8-neighbours) to the home
    orientation, cell ``(centre, centre)``, by waves: each wave, the unvisited neighbours of
    the last valid cells in order of their angle about home, is one batched IGM, so that the
    generic engine warm-starts each cell from a neighbour. Returns the validity and the valid
    cells in the order they were found."""
    n = x.shape[0]
    valid = np.zeros((n, n), dtype=bool)
    seen = np.zeros((n, n), dtype=bool)
    found: list[NDArray[np.int64]] = []
    front = np.array([[centre, centre]], dtype=np.int64)
    while len(front):
        ang = np.arctan2(front[:, 1] - centre, front[:, 0] - centre)
        front = front[np.argsort(ang, kind="stable")]
        ok = mech.reachable(x[front[:, 0], front[:, 1]], ideal)
        seen[front[:, 0], front[:, 1]] = True
        new = front[ok]
        valid[new[:, 0], new[:, 1]] = True
        found.append(new)
        grow = np.zeros((n, n), dtype=bool)
        for di, dj in _NEIGHBOURS:
            i, j = new[:, 0] + di, new[:, 1] + dj
            inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
            grow[i[inside], j[inside]] = True
        front = np.argwhere(grow & ~seen).astype(np.int64)
    cells = np.concatenate(found) if found else np.zeros((0, 2), dtype=np.int64)
    return valid, cells


def _radial_boundary(
    mech: Mechanism, z: float, psi: FloatArray, r_max: float, ideal: bool, iters: int = 40
) -> FloatArray:
    """Largest ``r ≤ r_max`` with ``r (cos ψ, sin ψ)`` valid, by bisection from home (valid).

    A mechanism with closed forms (whose validity is pose by pose) tests the midpoints of
    :data:`_BISECT_LEVELS` bisection steps in one call: the midpoints of every branch the
    steps can take, each computed as the one-step bisection computes it, then the branch
    taken is read off; the result is the one-step bisection's. The generic engine, whose
    batches warm-start Newton from sample to sample, bisects one step per call.
    """
    c, s = np.cos(psi), np.sin(psi)
    lo = np.zeros_like(psi)
    hi = np.full_like(psi, r_max)
    if not mech.closed_form or iters < 1:
        top = _valid(mech, hi * c, hi * s, z, ideal)
        for _ in range(iters):
            lo, hi, _ = _bisect_levels(mech, z, c, s, lo, hi, ideal, 1)
        return np.where(top, r_max, lo)
    # the ray ends r_max are tested with the first midpoints
    levels = min(_BISECT_LEVELS, iters)
    lo, hi, ends = _bisect_levels(mech, z, c, s, lo, hi, ideal, levels, hi)
    top = np.asarray(ends, dtype=bool)
    done = levels
    while done < iters:
        levels = min(_BISECT_LEVELS, iters - done)
        lo, hi, _ = _bisect_levels(mech, z, c, s, lo, hi, ideal, levels)
        done += levels
    return np.where(top, r_max, lo)


_BISECT_LEVELS = 2
"""Bisection steps per validity call of a closed-form mechanism (3 midpoints per ray: with
the IGM's fixed cost per call, 2 steps per call cost least)."""


def _bisect_levels(
    mech: Mechanism,
    z: float,
    c: FloatArray,
    s: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    ideal: bool,
    levels: int,
    extra: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, BoolArray | None]:
    """``levels`` bisection steps of the rays ``(c, s)`` on ``[lo, hi]`` with one validity
    call: the midpoints of the 2^levels − 1 nodes of the bisection tree (heap order: node k's
    interval splits at its midpoint into node 2k + 1, the lower half, and 2k + 2). Returns
    the new ``(lo, hi)`` and the validity at the radii ``extra`` (tested in the same call)."""
    n_nodes = 2**levels - 1
    node_lo = np.empty((n_nodes, lo.size))
    node_hi = np.empty((n_nodes, lo.size))
    mid = np.empty((n_nodes + (extra is not None), lo.size))
    node_lo[0], node_hi[0] = lo, hi
    for k in range(n_nodes):
        mid[k] = 0.5 * (node_lo[k] + node_hi[k])
        if 2 * k + 2 < n_nodes:
            node_lo[2 * k + 1], node_hi[2 * k + 1] = node_lo[k], mid[k]
            node_lo[2 * k + 2], node_hi[2 * k + 2] = mid[k], node_hi[k]
    if extra is not None:
        mid[-1] = extra
    valid = _valid(mech, mid * c, mid * s, z, ideal)
    cols = np.arange(lo.size)
    node = np.zeros(lo.size, dtype=np.int64)
    lo, hi = lo.copy(), hi.copy()
    for _ in range(levels):
        v = valid[node, cols]
        m = mid[node, cols]
        lo = np.where(v, m, lo)
        hi = np.where(v, hi, m)
        node = 2 * node + np.where(v, 2, 1)
    return lo, hi, (valid[-1] if extra is not None else None)


def _valid(mech: Mechanism, alpha: Any, beta: Any, z: Any, ideal: bool) -> BoolArray:
    return mech.reachable(pointing_poses(mech, alpha, beta, z), ideal)


def best_reachable(
    mech: MechanismLike,
    normals: FloatArray,
    z: float,
    grid: ReachableGrid,
    levels: int = 2,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reachable orientation closest in angle to each target normal (base axes).

    Targets that are reachable map to themselves (error 0). The others start from the nearest
    valid grid normal and are refined ``levels`` times on local 11 × 11 grids.

    Args:
        mech: the mechanism (or a family design).
        normals: target unit normals, shape (N, 3), base axes.
        z: platform height [m].
        grid: the reachable grid at this height (its ``ideal`` flag selects the joints).
        levels: refinement levels.

    Returns:
        ``(alpha, beta, error)`` [rad], shape (N,) each; NaN when nothing is reachable at ``z``.
    """
    m = pointing_mechanism(mech)
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    alpha, beta = orientation_from_normal(n)
    alpha, beta = np.array(alpha, dtype=float), np.array(beta, dtype=float)
    ok = _valid(m, alpha, beta, z, grid.ideal)
    err = np.zeros(len(n))
    miss = np.flatnonzero(~ok)
    if len(miss) == 0:
        return alpha, beta, err
    if grid.boundary_psi is not None and grid.boundary_r is not None:
        a, b = _boundary_best(m, n[miss], z, grid)
        alpha[miss], beta[miss] = a, b
        err[miss] = angle_between(normal_from_orientation(a, b), n[miss])
        return alpha, beta, err
    tree = grid.tree("valid")
    if tree is None:
        alpha[miss] = beta[miss] = err[miss] = np.nan
        return alpha, beta, err
    starts = min(_STARTS, len(grid.normals))
    _, k = tree.query(n[miss], k=starts)
    k = np.asarray(k).reshape(len(miss), starts)
    a0 = grid.alpha[grid.cells[k, 0]].ravel()  # (miss × starts) multi-start
    b0 = grid.beta[grid.cells[k, 1]].ravel()
    tgt = np.repeat(n[miss], starts, axis=0)
    offs = np.linspace(-1.0, 1.0, 2 * _REFINE + 1)
    for start in range(0, len(a0), _CHUNK):
        sl = slice(start, start + _CHUNK)
        a, b, t = a0[sl].copy(), b0[sl].copy(), tgt[sl]
        h = grid.step
        for _ in range(levels):
            ca = a[:, None, None] + h * offs[None, :, None]
            cb = b[:, None, None] + h * offs[None, None, :]
            ca, cb = np.broadcast_arrays(ca, cb)
            v = _valid(m, ca, cb, z, grid.ideal)
            e = angle_between(normal_from_orientation(ca, cb), t[:, None, None, :])
            e = np.where(v, e, np.inf).reshape(len(a), -1)
            best = np.argmin(e, axis=1)
            a = ca.reshape(len(a), -1)[np.arange(len(a)), best]
            b = cb.reshape(len(b), -1)[np.arange(len(b)), best]
            h /= _REFINE
        a0[sl], b0[sl] = a, b
    e0 = angle_between(normal_from_orientation(a0, b0), tgt).reshape(len(miss), starts)
    pick = np.argmin(e0, axis=1)
    rows = np.arange(len(miss))
    alpha[miss] = a0.reshape(len(miss), starts)[rows, pick]
    beta[miss] = b0.reshape(len(miss), starts)[rows, pick]
    err[miss] = e0[rows, pick]
    return alpha, beta, err


def _boundary_best(
    mech: Mechanism, n: FloatArray, z: float, grid: ReachableGrid
) -> tuple[FloatArray, FloatArray]:
    """Closest boundary orientation: nearest boundary sample, parabolic refinement of the ray
    angle ψ, then an exact radial bisection on the refined ray."""
    psi, rad, bn = grid.boundary_psi, grid.boundary_r, grid.boundary_normals
    if psi is None or rad is None or bn is None:  # pragma: no cover - checked by the caller
        raise RuntimeError("the grid has no polar boundary")
    m = len(psi)
    dpsi = 2.0 * math.pi / m
    _, k = grid.tree("boundary").query(n)
    e = np.stack([angle_between(bn[(k + j) % m], n) for j in (-1, 0, 1)], axis=-1)
    curv = e[:, 0] - 2.0 * e[:, 1] + e[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curv > 0.0, 0.5 * (e[:, 0] - e[:, 2]) / curv, 0.0)
    p = psi[k] + dpsi * np.clip(np.nan_to_num(shift), -1.0, 1.0)
    r = _radial_boundary(mech, z, p, float(grid.alpha[-1]), grid.ideal, grid.boundary_iters)
    return r * np.cos(p), r * np.sin(p)
