"""Physically consistent identified parameters (analysis.ident_physical): the semidefinite
completion keeps the base parameters and is optimal, the projection is the nearest physical
point in the covariance, and the result is physical."""

from __future__ import annotations

import numpy as np
import pytest

from rrs_pin.analysis.ident_checks import pseudo_inertia, standard_issues
from rrs_pin.analysis.ident_physical import physical_parameters
from rrs_pin.analysis.ident_regressor import (
    base_parameters,
    consistent_map,
    parameter_scale,
    standard_names,
    standard_parameters,
)
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.model import RrsChainModel

pytest.importorskip("cvxpy")


@pytest.fixture(scope="module")
def chain():
    design = Design.paper()
    cc = RrsChainModel(design, "full")
    base = base_parameters(cc)
    pi_nom = standard_parameters(cc.model)
    true = RrsChainModel(design.replace(platform_mass=11.0, crank_mass=0.7, rod_mass=0.24), "full")
    return design, base, pi_nom, standard_parameters(true.model), standard_names(cc.model)


def _min_eigs(pi):
    return [float(np.linalg.eigvalsh(pseudo_inertia(pi[10 * b : 10 * b + 10]))[0])
            for b in range(pi.size // 10)]  # fmt: skip


def _closeness(pi, pi_nom, scale):
    return float(np.sum(((pi - pi_nom) / scale) ** 2))


def test_completion_keeps_the_base_parameters_and_is_the_closest_physical(chain):
    design, base, pi_nom, pi_true, names = chain
    k_map, scale = base.K, parameter_scale(design, pi_nom)
    beta = k_map @ pi_true
    # a completion of the same base parameters that is no rigid body: crank1's inertia about
    # an axis across its own (a direction K does not see) made very negative
    unseen = [k for k, n in enumerate(names) if n.startswith("crank1.I") and not k_map[:, k].any()]
    assert unseen
    bad = consistent_map(design, k_map, pi_nom) @ (beta - k_map @ pi_nom) + pi_nom
    bad[unseen[0]] -= 5.0
    assert standard_issues(names, bad) != []
    theta = np.array([0.04, 0.02, 0.02, 0.2, 0.2, 0.2])
    est = np.concatenate([beta, theta])
    cov = np.diag(np.full(est.size, 1e-4))
    fit = physical_parameters(k_map, pi_nom, scale, bad, est, cov, np.arange(est.size),
                              list(base.names) + [f"f{k}" for k in range(6)])  # fmt: skip
    assert fit.completed and not fit.projected and fit.chi2 == 0.0
    np.testing.assert_array_equal(fit.base, beta)  # the base parameters are kept exactly
    np.testing.assert_array_equal(fit.friction, theta)
    np.testing.assert_allclose(k_map @ fit.standard, beta, rtol=0, atol=1e-8)
    assert min(_min_eigs(fit.standard)) >= 0.0 and standard_issues(names, fit.standard) == []
    # optimal: the true standard parameters are physical and complete beta too, so the
    # solution is at least as close to nominal
    assert _closeness(fit.standard, pi_nom, scale) <= _closeness(pi_true, pi_nom, scale) + 1e-6


def test_a_physical_estimate_is_returned_unchanged(chain):
    design, base, pi_nom, pi_true, _names = chain
    beta = base.K @ pi_true
    est = np.concatenate([beta, np.full(6, 0.1)])
    fit = physical_parameters(base.K, pi_nom, parameter_scale(design, pi_nom), pi_true, est,
                              np.eye(est.size), np.arange(est.size), [""] * est.size)  # fmt: skip
    assert not fit.completed and not fit.projected
    np.testing.assert_array_equal(fit.standard, pi_true)


def test_projection_is_the_nearest_physical_point_in_the_covariance(chain):
    design, base, pi_nom, pi_true, names = chain
    k_map, scale = base.K, parameter_scale(design, pi_nom)
    nb = k_map.shape[0]
    beta = k_map @ pi_true
    theta = np.array([-0.3, 0.02, 0.02, 0.2, 0.2, 0.2])  # c_R negative
    est = np.concatenate([beta, theta])
    rng = np.random.default_rng(3)
    a = rng.normal(size=(est.size, est.size))
    cov = 1e-3 * (a @ a.T / est.size + np.eye(est.size))  # correlated
    pnames = list(base.names) + [f"f{k}" for k in range(6)]
    free = np.arange(est.size)
    fit = physical_parameters(k_map, pi_nom, scale, pi_true, est, cov, free, pnames)
    assert fit.projected
    assert np.all(fit.friction >= 0.0) and standard_issues(names, fit.standard) == []
    new = np.concatenate([fit.base, fit.friction])
    np.testing.assert_allclose(fit.base, k_map @ fit.standard, atol=1e-9)
    d = new - est
    assert fit.chi2 == pytest.approx(float(d @ np.linalg.solve(cov, d)), rel=1e-9)
    # nearest: no better than the obvious physical candidate (friction clipped at 0) ...
    d0 = np.concatenate([np.zeros(nb), np.maximum(theta, 0.0) - theta])
    assert fit.chi2 <= float(d0 @ np.linalg.solve(cov, d0)) + 1e-9
    # ... and with an independent covariance the projection is exactly that clip
    fit_d = physical_parameters(k_map, pi_nom, scale, pi_true, est, np.diag(np.diag(cov)), free,
                                pnames)  # fmt: skip
    sd = np.sqrt(np.diag(cov))  # to the second stage's slack: √(1e-6 χ²) σ = 0.01 σ
    assert np.max(np.abs(fit_d.friction - np.maximum(theta, 0.0)) / sd[nb:]) < 0.02
    assert np.max(np.abs(fit_d.base - beta) / sd[:nb]) < 0.02
    # unexcited parameters (zero covariance) stay where they are
    fixed = np.array([0, 5, nb + 1])
    keep = np.setdiff1d(free, fixed)
    cov_f = cov.copy()
    cov_f[fixed, :] = cov_f[:, fixed] = 0.0
    fit_f = physical_parameters(k_map, pi_nom, scale, pi_true, est, cov_f, keep, pnames)
    new_f = np.concatenate([fit_f.base, fit_f.friction])
    np.testing.assert_allclose(new_f[fixed], est[fixed], rtol=1e-7, atol=1e-9)
    assert np.all(fit_f.friction >= 0.0) and standard_issues(names, fit_f.standard) == []


def _plate(m=0.5, a=0.2, t=0.002, c=0.1):
    """Standard parameters of a thin plate a × a × t with its centre c from the joint along x."""
    ixx, iyy, izz = m * (a * a + t * t) / 12, m * (a * a + t * t) / 12, m * (2 * a * a) / 12
    h = np.array([m * c, 0.0, 0.0])
    i_o = np.diag([ixx, iyy + m * c * c, izz + m * c * c])  # parallel axis
    return np.array([m, *h, i_o[0, 0], 0.0, i_o[1, 1], 0.0, 0.0, i_o[2, 2]])


def test_a_thin_plate_at_its_nominal_values_is_physical_as_it_is():
    """A body whose nominal pseudo-inertia has a smallest eigenvalue far below its size (a
    2 mm plate) is not pushed by the eigenvalue floor: at its nominal values the estimate is
    returned unchanged, no semidefinite program solved."""
    plate = _plate()
    lam = float(np.linalg.eigvalsh(pseudo_inertia(plate))[0])
    size = float(np.max(np.abs(pseudo_inertia(plate))))
    assert 0.0 < lam < 0.5e-6 * size  # below half the margin of a typical body (1e-6 size)
    k_map = np.eye(10)
    est = np.concatenate([plate, [0.1]])
    fit = physical_parameters(k_map, plate, np.abs(plate) + 1e-3, plate, est, np.eye(11),
                              np.arange(11), [f"p{k}" for k in range(11)])  # fmt: skip
    assert not fit.completed and not fit.projected
    np.testing.assert_array_equal(fit.standard, plate)


def test_a_solver_tolerance_outside_is_repaired_and_a_failure_refused():
    from rrs_pin.analysis.ident_physical import PhysicalSolverError, _repaired

    plate = _plate()
    lam = float(np.linalg.eigvalsh(pseudo_inertia(plate))[0])
    # shift the plate's pseudo-inertia by -(lam + 1e-12) I: J - δI is m - δ and I - 2δ
    bad = plate.copy()
    delta = lam + 1e-12
    bad[0] -= delta
    bad[[4, 6, 9]] -= 2 * delta
    assert float(np.linalg.eigvalsh(pseudo_inertia(bad))[0]) < 0.0
    fixed = _repaired(bad, "test")
    assert float(np.linalg.eigvalsh(pseudo_inertia(fixed))[0]) >= 0.0
    assert np.max(np.abs(fixed - bad)) < 1e-10
    worse = plate.copy()
    worse[0] = -1.0
    with pytest.raises(PhysicalSolverError, match="outside"):
        _repaired(worse, "test")
