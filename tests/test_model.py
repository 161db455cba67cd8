"""Closed-chain Pinocchio model: constraint Jacobian, null space, DGM through Pinocchio."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rrs_pin import ClosureNotConverged, Design, RrsChainModel, dgm, igm, igm_array
from rrs_pin.core.closed_chain import null_space_basis, projected_inverse_dynamics

from .conftest import random_reachable_poses
from .jacobians import assert_jacobian, lie

D = Design.paper()
CC = RrsChainModel(D)


def _random_configurations(n, seed):
    pin.seed(seed)
    rng = np.random.default_rng(seed)
    lo, hi = -np.ones(CC.model.nq), np.ones(CC.model.nq)
    out = []
    for _ in range(n):
        q = pin.randomConfiguration(CC.model, lo, hi)
        q[CC.platform_q][3:] = pin.Quaternion(pin.exp3(rng.normal(size=3))).coeffs()
        out.append(q)
    return out


def test_dimensions():
    assert (CC.model.nq, CC.model.nv) == (13, 12)
    assert len(CC.constraint_models) == 3
    assert sum(cm.residualSize() for cm in CC.constraint_models) == 9
    assert sorted(np.concatenate([CC.actuated_v, CC.passive_v]).tolist()) == list(range(12))


@pytest.mark.parametrize("q", _random_configurations(4, 0))
def test_constraint_jacobian_against_finite_differences(q):
    data = CC.create_data()
    jac = CC.constraint_jacobian(data, q, world=True)
    assert_jacobian(jac, lambda qq: CC.closure_residual(data, qq), q, 1e-8, h=1e-7, **lie(CC.model))


def test_jacobian_is_fresh_after_a_configuration_change():
    """Guard against the cm.calc trap: a Jacobian must depend only on the q it is given."""
    q1, q2 = _random_configurations(2, 1)
    data = CC.create_data()
    CC.constraint_jacobian(data, q1)
    j_reused = CC.constraint_jacobian(data, q2)
    j_fresh = CC.constraint_jacobian(CC.create_data(), q2)
    np.testing.assert_array_equal(j_reused, j_fresh)


@pytest.mark.parametrize("pose", random_reachable_poses(D, 4, seed=20))
def test_null_space_basis_against_finite_differences(pose):
    data = CC.create_data()
    q = CC.configuration_from_pose(*pose)
    g = CC.null_space_basis(data, q)
    np.testing.assert_allclose(g[CC.actuated_v], np.eye(3), atol=0)
    np.testing.assert_allclose(CC.constraint_jacobian(data, q) @ g, 0.0, atol=1e-12)
    h = 1e-6
    for k in range(3):
        qp, qm = q.copy(), q.copy()
        qp[CC.crank_q[k]] += h
        qm[CC.crank_q[k]] -= h
        rp = CC.close_loops(data, qp).q
        rm = CC.close_loops(data, qm).q
        np.testing.assert_allclose(pin.difference(CC.model, rm, rp) / (2 * h), g[:, k], atol=1e-7)


def test_configuration_from_pose_is_closed():
    data = CC.create_data()
    for pose in random_reachable_poses(D, 20, seed=21):
        q = CC.configuration_from_pose(*pose)
        assert np.max(np.abs(CC.closure_residual(data, q))) < 1e-12
        a, b, z, *_ = CC.platform_pose(q)
        np.testing.assert_allclose([a, b, z], pose, atol=1e-12)
    np.testing.assert_allclose(CC.crank_angles(CC.home()), np.pi / 2)


DATA = CC.create_data()


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(0.65, 0.93))
def test_igm_then_pinocchio_dgm_returns_the_pose(alpha, beta, z):
    sol = igm_array(D, alpha, beta, z)
    assume(bool(sol.valid(ideal=False)))
    res = CC.dgm(DATA, sol.q)
    assert res.converged and res.residual < 1e-12
    a, b, zz, x, y, g = CC.platform_pose(res.q)
    np.testing.assert_allclose([a, b, zz], [alpha, beta, z], atol=1e-10)
    np.testing.assert_allclose(CC.rod_angles(res.q), sol.u, atol=1e-10)
    # both DGM methods agree to 1e-10
    paper = dgm(D, sol.q)
    np.testing.assert_allclose(
        [a, b, zz, x, y, g],
        [paper.alpha, paper.beta, paper.z, paper.x, paper.y, paper.gamma],
        atol=1e-10,
    )
    back = igm(D, a, b, zz)
    np.testing.assert_allclose(back.q, sol.q, atol=1e-10)


def test_pinocchio_dgm_from_a_guess_and_failure():
    data = CC.create_data()
    q_guess = CC.configuration_from_pose(0.1, 0.1, 0.85)
    target = igm(D, 0.12, 0.08, 0.84).q
    res = CC.dgm(data, target, q_guess=q_guess)
    assert res.residual < 1e-12
    assert CC.platform_pose(res.q)[:3] == pytest.approx((0.12, 0.08, 0.84), abs=1e-10)
    with pytest.raises(ClosureNotConverged) as e:
        CC.dgm(data, np.array([np.pi] * 3))  # no assembly exists (see test_geometry)
    assert e.value.residual > 1e-6
    res = CC.close_loops(
        data,
        CC.configuration(np.array([np.pi] * 3), [0.5] * 3, [0, 0, 0.5], np.eye(3)),
        raise_on_failure=False,
    )
    assert not res.converged
    with pytest.raises(ValueError):
        CC.dgm(data, [1.0, float("nan"), 1.0])


def test_full_model_closes_like_the_paper_model():
    full = RrsChainModel(D, "full")
    data = full.create_data()
    q = full.configuration_from_pose(0.2, -0.1, 0.8)
    assert np.max(np.abs(full.closure_residual(data, q))) < 1e-12
    total = sum(full.model.inertias[j].mass for j in range(1, full.model.njoints))
    assert total == pytest.approx(8.8 + 3 * 0.5 + 3 * D.rod_mass)


def _double_pendulum() -> pin.Model:
    # example-robot-data 6 is data only (no Python module): find its files via its metadata
    dist = importlib.metadata.distribution("example-robot-data")
    robots = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    urdf = robots / "double_pendulum_description" / "urdf" / "double_pendulum.urdf"
    assert urdf.is_file(), f"example-robot-data's double pendulum not found at {urdf}"
    return pin.buildModelFromUrdf(str(urdf))


def test_projection_reduces_to_rnea_on_a_serial_robot():
    """example-robot-data's double pendulum: no constraints, all joints actuated: G = I and
    the projected inverse dynamics is plain RNEA."""
    model = _double_pendulum()
    data = model.createData()
    assert model.nv == 2
    rng = np.random.default_rng(3)
    empty = np.zeros((0, model.nv))
    act = np.arange(model.nv)
    np.testing.assert_array_equal(null_space_basis(empty, act, model.nv), np.eye(2))
    for _ in range(5):
        q = pin.randomConfiguration(model)
        v, a = rng.normal(size=2), rng.normal(size=2)
        tau, lam = projected_inverse_dynamics(model, data, q, v, a, empty, act)
        np.testing.assert_allclose(tau, pin.rnea(model, model.createData(), q, v, a), atol=1e-12)
        assert lam.shape == (0,)


def test_projection_of_the_double_pendulum_with_a_locked_joint():
    """Lock joint 2 by a constraint row v_2 = 0: the actuated torque of joint 1 must equal
    the RNEA torque of the pendulum moving with joint 2 frozen, and λ the torque that
    holds joint 2."""
    model = _double_pendulum()
    data = model.createData()
    jac = np.array([[0.0, 1.0]])
    g = null_space_basis(jac, [0], model.nv)
    np.testing.assert_allclose(g, [[1.0], [0.0]])
    q = pin.randomConfiguration(model)
    v, a = np.array([0.7, 0.0]), np.array([-0.4, 0.0])
    tau, lam = projected_inverse_dynamics(model, data, q, v, a, jac, [0])
    full = pin.rnea(model, model.createData(), q, v, a)
    assert tau[0] == pytest.approx(full[0], abs=1e-12)
    assert lam[0] == pytest.approx(full[1], abs=1e-12)


@pytest.mark.parametrize("variant", ["paper", "full"])
def test_shared_chain_under_other_loads_is_the_chain_built_for_them(variant):
    """A design that differs from a shared one only in gravity and friction reuses its tree:
    the chain is the one built from scratch (same tree, loop file, home, dynamics)."""
    from rrs_pin.mechanisms.rrs.friction import with_default_epsilon
    from rrs_pin.mechanisms.rrs.model import shared_chain

    base = D.replace(L=0.41, r=0.16)
    loaded = with_default_epsilon(base.replace(gravity=(1.5, -4.0, -8.5)), 3e-4)
    got = shared_chain(loaded, variant)
    ref = RrsChainModel(loaded, variant)
    assert got is not shared_chain(base, variant) and got.design == loaded
    assert shared_chain(base, variant).design == base  # the tree it came from is unchanged
    np.testing.assert_array_equal(shared_chain(base, variant).model.gravity.linear, D.gravity)
    np.testing.assert_array_equal(got.model.gravity.linear, loaded.gravity)
    assert got.spec == ref.spec and got.urdf == ref.urdf
    np.testing.assert_array_equal(got.home(), ref.home())
    np.testing.assert_array_equal(got.chain_model.q_home, ref.chain_model.q_home)
    np.testing.assert_array_equal(got.chain_model.gravity, ref.chain_model.gravity)
    assert got.chain_model.friction == ref.chain_model.friction
    rng = np.random.default_rng(3)
    d_got, d_ref = got.model.createData(), ref.model.createData()
    for q in _random_configurations(3, 11):
        v, a = rng.normal(size=12), rng.normal(size=12)
        np.testing.assert_array_equal(
            pin.rnea(got.model, d_got, q, v, a), pin.rnea(ref.model, d_ref, q, v, a)
        )
