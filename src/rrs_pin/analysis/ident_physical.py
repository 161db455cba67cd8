"""Physically consistent identified parameters: the completion and the projection.

The least-squares estimate of :func:`rrs_pin.analysis.identification.identify` is unconstrained:
with noise, an uncalibrated geometry or a record that excites some directions weakly, a friction
coefficient can come out negative, and the standard parameters completing the base ones
(closest to nominal, :func:`~rrs_pin.analysis.ident_regressor.consistent_map`) can give a body
an inertia that is not positive. Neither is a rigid body with dissipative friction, and the
forward dynamics of such a model is meaningless. Two semidefinite programs (CVXPY, solved by
Clarabel) make the written model physical:

1. **Completion.** Among the standard parameters ``π`` that reproduce the base parameters
   (``K π = π_b``), the ones closest to nominal in the scaled norm of
   :func:`~rrs_pin.analysis.ident_regressor.parameter_scale` with every body's pseudo-inertia
   ``J(π_b) ⪰ 0`` (Wensing, Kim and Slotine, "Linear matrix inequalities for physically
   consistent inertial parameter identification", IEEE RA-L 2018: ``J ⪰ 0`` is exactly "a mass
   distribution exists", the triangle inequalities included). The base parameters are kept.
2. **Projection**, when no completion exists or a friction coefficient is negative: the
   physically consistent parameters nearest the estimate in its own covariance (Mahalanobis
   distance ``χ²``), with friction coefficients ``≥ 0`` and the parameters the record did not
   excite kept at their nominal values. ``χ²`` says how far the data had to be overruled: a few
   units is noise, tens mean the model does not fit the record (an uncalibrated geometry, a
   torque constant or gear ratio off).

The covariance reported stays the unconstrained one.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rrs_pin.analysis.ident_checks import pseudo_inertia
from rrs_pin.core.exceptions import RrsPinError

__all__ = ["PhysicalFit", "PhysicalSolverError", "distance", "physical_parameters"]

FloatArray = NDArray[np.float64]

MARGIN = 1e-6
"""Smallest eigenvalue asked of each body's pseudo-inertia, relative to its nominal one's size,
so that the solver's tolerance cannot leave a written model a rounding error from the edge."""

CLOSENESS_WEIGHT = 1e-6
"""Weight of the closeness to nominal (scaled units) beside the χ² of the projection: it picks
the standard parameters the base ones do not determine, and moves the others negligibly."""

_BASIS = np.array([pseudo_inertia(np.eye(10)[k]) for k in range(10)])  # J = Σ p_k E_k


class PhysicalSolverError(RrsPinError, RuntimeError):
    """The semidefinite program could not be solved or CVXPY is missing (the message says)."""


def _cvxpy() -> Any:
    """CVXPY, or :class:`PhysicalSolverError` saying how to install it."""
    try:
        import cvxpy
    except ImportError as exc:
        raise PhysicalSolverError(
            "the estimate is not physical and making it so needs CVXPY: "
            "pip install 'rrs-pin[ident]'"
        ) from exc
    return cvxpy


@dataclass(frozen=True)
class PhysicalFit:
    """The physically consistent parameters written into an identified model.

    Attributes:
        base, friction, standard: the parameters (equal to the estimate's base and friction
            values unless :attr:`projected`).
        completed: the standard parameters came from the semidefinite completion of the
            estimate's base parameters (the closest-to-nominal linear one was not physical).
        projected: the estimate itself was not physical and was projected (base, friction
            and standard parameters all replaced).
        chi2: Mahalanobis distance of the projection (0 when not projected).
        moved: ``(name, σ moved)`` of the parameters the projection moved by more than 1 σ.
    """

    base: FloatArray
    friction: FloatArray
    standard: FloatArray
    completed: bool = False
    projected: bool = False
    chi2: float = 0.0
    moved: list[tuple[str, float]] = field(default_factory=list)


def _bodies_physical(pi: FloatArray, floor: FloatArray) -> bool:
    for b in range(pi.size // 10):
        lam = float(np.linalg.eigvalsh(pseudo_inertia(pi[10 * b : 10 * b + 10]))[0])
        if lam < 0.5 * floor[b]:
            return False
    return True


def _floors(pi_nom: FloatArray) -> FloatArray:
    """Eigenvalue floor per body: :data:`MARGIN` of its nominal pseudo-inertia's size, at most
    half its nominal smallest eigenvalue (a thin plate's is far below its size), 0 for a body
    that is massless (or flat) in the nominal model."""
    out = np.zeros(pi_nom.size // 10)
    for b in range(out.size):
        j = pseudo_inertia(pi_nom[10 * b : 10 * b + 10])
        lam = float(np.linalg.eigvalsh(j)[0])
        if lam > 0.0:
            out[b] = min(MARGIN * float(np.max(np.abs(j))), 0.5 * lam)
    return out


def _repaired(pi: FloatArray, what: str) -> FloatArray:
    """``pi`` with each body's pseudo-inertia made positive semidefinite where the solver left
    it a tolerance outside (``J + δ I``: ``m + δ`` and ``2δ`` on the diagonal inertias).

    Raises:
        PhysicalSolverError: a body outside by more than 1e-7 of the largest body's size (not
            a tolerance: the solver failed).
    """
    out = pi.copy()
    sizes = [float(np.max(np.abs(pseudo_inertia(pi[10 * b : 10 * b + 10]))))
             for b in range(pi.size // 10)]  # fmt: skip
    largest = max(sizes, default=0.0)
    for b, size in enumerate(sizes):
        lam = float(np.linalg.eigvalsh(pseudo_inertia(out[10 * b : 10 * b + 10]))[0])
        if lam >= 0.0:
            continue
        if lam < -1e-7 * largest:
            raise PhysicalSolverError(f"{what} left body {b + 1} outside by {lam:.3g}")
        delta = -lam + 4.0 * np.finfo(float).eps * max(size, 1e-300)
        out[10 * b] += delta
        out[10 * b + np.array([4, 6, 9])] += 2.0 * delta
    return out


def distance(
    estimate: FloatArray,
    new: FloatArray,
    covariance: FloatArray,
    free: NDArray[np.intp],
    names: list[str],
) -> tuple[float, list[tuple[str, float]]]:
    """χ² of ``new − estimate`` in the covariance of the free parameters, and the parameters
    moved by more than 1 σ (name, σ moved), the largest first."""
    std = np.sqrt(np.diag(covariance))
    moved = [
        (names[k], float((new[k] - estimate[k]) / std[k]))
        for k in np.argsort(-np.abs((new - estimate) / np.where(std > 0.0, std, np.inf)))
        if std[k] > 0.0 and abs(new[k] - estimate[k]) > std[k]
    ]
    d = (new - estimate)[free]
    return float(d @ np.linalg.solve(covariance[np.ix_(free, free)], d)), moved


def _solve(problem: Any) -> None:
    cp = _cvxpy()

    try:
        with warnings.catch_warnings():  # "may be inaccurate": the status says it, and the
            warnings.simplefilter("ignore", UserWarning)  # result is checked after
            problem.solve(solver=cp.CLARABEL, tol_feas=1e-10, tol_gap_abs=1e-10, tol_gap_rel=1e-10)
    except cp.error.SolverError as exc:
        raise PhysicalSolverError(f"the semidefinite program failed: {exc}") from exc


def _lmis(cp: Any, pi: Any, floor: FloatArray, pi_nom: FloatArray) -> list[Any]:
    """``J_b(π) ⪰ floor_b I`` per body, each divided by its nominal pseudo-inertia's size."""
    out = []
    for b in range(floor.size):
        size = float(np.max(np.abs(pseudo_inertia(pi_nom[10 * b : 10 * b + 10])))) or 1.0
        j = cp.sum([pi[10 * b + k] * (_BASIS[k] / size) for k in range(10)])
        out.append(0.5 * (j + j.T) >> (floor[b] / size) * np.eye(4))
    return out


def physical_parameters(
    k_map: FloatArray,
    pi_nom: FloatArray,
    scale: FloatArray,
    pi: FloatArray,
    estimate: FloatArray,
    covariance: FloatArray,
    free: NDArray[np.intp],
    names: list[str],
    metric: FloatArray | None = None,
) -> PhysicalFit:
    """The physically consistent parameters of an estimate (see the module).

    Args:
        k_map: ``K`` of the base parameters, (n_base, n_standard).
        pi_nom, scale: nominal standard parameters and their scales.
        pi: the linear completion of the estimate's base parameters.
        estimate: base then friction parameters; covariance: theirs.
        free: indices of the estimated (excited) parameters; the others stay as they are.
        names: parameter names, for :attr:`PhysicalFit.moved`.
        metric: the quadratic form of the projection over the free parameters (the weighted
            normal matrix ``AᵀA`` of the least squares: the projection is then the
            constrained least-squares solution at these loads); ``None``: the inverse of the
            covariance. :attr:`PhysicalFit.chi2` is in the covariance either way.

    Raises:
        PhysicalSolverError: the solver failed.
    """
    nb = k_map.shape[0]
    base, friction = estimate[:nb], estimate[nb:]
    floor = _floors(pi_nom)
    friction_ok = bool(np.all(friction >= 0.0))
    if friction_ok and _bodies_physical(pi, floor):
        return PhysicalFit(base.copy(), friction.copy(), pi.copy())
    cp = _cvxpy()
    # Scaled unknowns (the parameters span 1e-4 to 10 in SI units): π = π_nom + s u, θ = t v.
    u = cp.Variable(pi.size)
    var = pi_nom + cp.multiply(scale, u)
    closeness = cp.sum_squares(u)
    lmis = _lmis(cp, var, floor, pi_nom)
    ks = k_map * scale
    row = np.maximum(np.linalg.norm(ks, axis=1), 1e-300)
    if friction_ok:
        same_base = (ks / row[:, None]) @ u == (base - k_map @ pi_nom) / row
        completion = cp.Problem(cp.Minimize(closeness), [same_base, *lmis])
        _solve(completion)
        if completion.status == cp.OPTIMAL and u.value is not None:
            pi_c = _repaired(pi_nom + scale * np.asarray(u.value), "the completion")
            return PhysicalFit(base.copy(), friction.copy(), pi_c, completed=True)
    t_scale = np.maximum(np.abs(friction), 1e-3)
    v = cp.Variable(friction.size)
    dx = np.concatenate([np.abs(k_map) @ scale, t_scale])
    x_s = cp.hstack([(k_map @ var) / dx[:nb], v])  # the parameters over their scales
    fixed = np.setdiff1d(np.arange(estimate.size), free)
    c_free = covariance[np.ix_(free, free)]
    form = np.linalg.inv(c_free) if metric is None else metric
    form = dx[free, None] * (0.5 * (form + form.T)) * dx[None, free]
    lam, vec = np.linalg.eigh(form)
    w = vec * np.sqrt(np.maximum(lam, 0.0))
    chi2 = cp.sum_squares(w.T @ (x_s[free] - estimate[free] / dx[free]))
    cons = [*lmis, v >= 0.0]
    if fixed.size:
        cons.append(x_s[fixed] == estimate[fixed] / dx[fixed])
    # among the nearest, the standard parameters closest to nominal (K does not see them all):
    # a small weight on the closeness, a bias of about 1e-3 σ on the weakest parameter
    projection = cp.Problem(cp.Minimize(chi2 + CLOSENESS_WEIGHT * closeness), cons)
    _solve(projection)
    if projection.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or u.value is None:
        raise PhysicalSolverError(f"the projection onto physical parameters: {projection.status}")
    pi_new = _repaired(pi_nom + scale * np.asarray(u.value), "the projection")
    th_new = np.maximum(t_scale * np.asarray(v.value), 0.0)
    new = np.concatenate([k_map @ pi_new, th_new])
    chi2_value, moved = distance(estimate, new, covariance, free, names)
    return PhysicalFit(new[:nb], th_new, pi_new, projected=True, chi2=chi2_value, moved=moved)
