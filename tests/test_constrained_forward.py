"""The constrained forward engine (core/constrained.py) against the reduced engine and physics."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rrs_pin import ClosedChainModel
from rrs_pin.analysis.chain_dynamics import chain_motion
from rrs_pin.analysis.chain_forward import chain_closed_loop
from rrs_pin.analysis.trajectory import paper_law, sample
from rrs_pin.core.constrained import ConstrainedEngine, configuration_rate
from rrs_pin.core.forward import ReducedEngine, simulate_chain
from rrs_pin.core.kinematics import drift

ROOT = Path(__file__).resolve().parents[1] / "models" / "urdf"
CAD = ClosedChainModel.from_urdf(ROOT / "rrs_cad.urdf")
PAPER = ClosedChainModel.from_urdf(ROOT / "rrs_paper.urdf")
CHAINS = pytest.mark.parametrize("chain", [CAD, PAPER], ids=["cad", "paper"])


def _states(chain, n=41):
    _, mm = sample(paper_law(2), n)
    return chain_motion(chain, chain.create_data(), mm.x, mm.xd, mm.xdd)


@functools.cache  # shared with tests/test_readme_figures.py
def relative_acceleration_gap(chain) -> float:
    """Largest ``|a_constrained − a_reduced| / max(1, |a|)`` over 41 states of law 2 with random
    efforts (the README quotes it: tests/test_readme_figures.py)."""
    qs, vs, _ = _states(chain)
    red = ReducedEngine(chain, qs[0])
    con = ConstrainedEngine(chain)
    assert con.massless == (chain is PAPER)  # the paper's rods: the dense KKT path
    rng = np.random.default_rng(3)
    nq = chain.model.nq
    worst = 0.0
    for j in range(len(qs)):
        tau = rng.normal(scale=10.0, size=3)
        qd_a = vs[j][chain.actuated_v]
        q, v, a, _ = red.accelerations(qs[j][chain.actuated_q], qd_a, tau)
        y = con.initial_state(q, qd_a)
        np.testing.assert_allclose(y[nq:], v, atol=1e-12)
        a_con = con.rhs(0.0, y, tau)[nq:]
        worst = max(worst, float(np.abs(a_con - a).max()) / max(1.0, float(np.abs(a).max())))
    return worst


@CHAINS
def test_accelerations_equal_the_reduced_engine(chain):
    """Two formulations (tree + constraints, actuated coordinates) give one motion."""
    assert relative_acceleration_gap(chain) <= 1e-10


@CHAINS
def test_accelerations_close_the_loops_and_invert_the_inverse_dynamics(chain):
    qs, vs, _ = _states(chain, 9)
    con = ConstrainedEngine(chain)
    data = chain.create_data()
    nq = chain.model.nq
    for j in range(len(qs)):
        tau = np.array([4.0, -2.0, 1.0]) * (j + 1)
        y = con.initial_state(qs[j], vs[j][chain.actuated_v])
        q, v = y[:nq], y[nq:]
        a = con.rhs(0.0, y, tau)[nq:]
        jac = chain.constraint_jacobian(data, q)
        jd, _ = drift(chain.chain_model, data, q, v, task=False)
        assert np.max(np.abs(jac @ a + jd)) < 1e-9
        back, _ = chain.inverse_dynamics(data, q, v, a)
        np.testing.assert_allclose(back, tau, atol=1e-9 * float(np.abs(tau).max()))


def test_projection_closes_the_loops_and_keeps_the_actuators():
    qs, vs, _ = _states(CAD, 5)
    con = ConstrainedEngine(CAD)
    data = CAD.create_data()
    nq = CAD.model.nq
    rng = np.random.default_rng(5)
    for q0, v0 in zip(qs, vs, strict=True):
        q = pin.integrate(CAD.model, q0, rng.normal(scale=1e-4, size=CAD.model.nv))
        y = np.concatenate([q, v0 + rng.normal(scale=1e-3, size=CAD.model.nv)])
        yp, before = con.project(y)
        assert before > 1e-7  # it was off the manifold
        assert np.max(np.abs(CAD.closure_residual(data, yp[:nq]))) <= 1e-13
        np.testing.assert_array_equal(yp[CAD.actuated_q], q[CAD.actuated_q])
        np.testing.assert_array_equal(yp[nq + CAD.actuated_v], y[nq + CAD.actuated_v])
        assert np.max(np.abs(CAD.constraint_jacobian(data, yp[:nq]) @ yp[nq:])) < 1e-12


def test_configuration_rate_is_the_derivative_of_integrate():
    rng = np.random.default_rng(7)
    model = CAD.model
    q = pin.integrate(model, CAD.home(), rng.normal(scale=0.3, size=model.nv))
    v = rng.normal(size=model.nv)
    h = 1e-6
    fd = (pin.integrate(model, q, h * v) - pin.integrate(model, q, -h * v)) / (2 * h)
    np.testing.assert_allclose(configuration_rate(model, q, v), fd, atol=1e-8)


def test_configuration_rate_refuses_a_joint_it_does_not_know():
    model = pin.Model()
    model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "slider")
    with pytest.raises(ValueError, match=r"'slider'.*no configuration rate"):
        configuration_rate(model, pin.neutral(model), np.zeros(model.nv))


def test_law2_closed_loop_keeps_closure_drift_below_1e12():
    """`simulate`'s closed-loop check with the constrained engine: tracking and closure."""
    res = chain_closed_loop(CAD, paper_law(2), n=41, method="constrained")
    s = res.summary()
    assert res.run.success
    assert s["max_orientation_error_rad"] < 2e-6 and s["max_Z_error_m"] < 2e-6
    assert s["max_closure_residual_m"] <= 1e-12
    # the projections did work: one step drifts, but by little
    assert 1e-14 < res.run.drift_before_projection < 1e-8
    assert res.run.steps > 10


def _energy(chain, q, v):
    d = chain.model.createData()
    return pin.computeKineticEnergy(chain.model, d, q, v) + pin.computePotentialEnergy(
        chain.model, d, q
    )


@CHAINS
def test_energy_balance_of_a_frictionless_run(chain):
    """Under constant actuated efforts: ``E(t) − E(0) = τᵀ (q_a(t) − q_a(0))``."""
    q0 = chain.home()
    con = ConstrainedEngine(chain)
    y0 = con.initial_state(q0, [0.5, -0.3, 0.2])
    tau = np.array([1.5, -0.5, 2.0])
    t = np.linspace(0.0, 0.25, 11)
    run = simulate_chain(con, lambda *_: tau, t, y0, rtol=1e-11, atol=1e-11)
    assert run.success and np.max(run.closure_residual) <= 1e-12
    data = chain.create_data()
    e = np.array(
        [
            _energy(chain, q, chain.null_space_basis(data, q) @ qd)
            for q, qd in zip(run.configuration, run.qd, strict=True)
        ]
    )
    work = (run.q - run.q[0]) @ tau
    assert np.ptp(run.q, axis=0).max() > 0.01  # it really moved
    assert np.ptp(e) > 1e-3  # and the efforts did work
    np.testing.assert_allclose(e - e[0], work, atol=1e-9)  # 2-3e-11 J measured


LCABA_MUS = (1e-3, 1e-6, 1e-9, 1e-12)


@functools.cache  # shared with tests/test_readme_figures.py
def lcaba_study(n: int = 41) -> dict[float, dict[str, float]]:
    """``lcaba`` and ``constraintDynamics`` against the engine's accelerations on ``rrs_cad``
    at ``n`` states of law 2 (efforts (5, -3, 2) N·m), per proximal ``μ``: the smallest and
    largest ``lcaba`` gap, the largest ``constraintDynamics`` gap, and the iteration counts
    (the README quotes them: tests/test_readme_figures.py)."""
    qs, vs, _ = _states(CAD, n)
    con = ConstrainedEngine(CAD)
    model = CAD.model
    nq = model.nq
    tau = np.array([5.0, -3.0, 2.0])
    tau_full = np.zeros(model.nv)
    tau_full[CAD.actuated_v] = tau
    out = {}
    for mu in LCABA_MUS:
        gaps, its, cd_gaps, cd_its = [], [], [], []
        for q, v in zip(qs, vs, strict=True):
            y = con.initial_state(q, v[CAD.actuated_v])
            exact = con.rhs(0.0, y, tau)[nq:]
            data = model.createData()
            cds = pin.StdVec_RigidConstraintData()
            for cm in con.cms:
                cds.append(cm.createData())
            pin.computeJointMinimalOrdering(model, data, con.cms)
            prox = pin.ProximalSettings(1e-14, mu, 50)
            a = pin.lcaba(model, data, y[:nq], y[nq:], tau_full, con.cms, cds, prox)
            gaps.append(float(np.abs(a - exact).max()))
            its.append(prox.iter)
            data2 = model.createData()
            cds2 = pin.StdVec_RigidConstraintData()
            for cm in con.cms:
                cds2.append(cm.createData())
            pin.initConstraintDynamics(model, data2, con.cms, cds2)
            prox2 = pin.ProximalSettings(1e-14, mu, 50)
            a_cd = pin.constraintDynamics(
                model, data2, y[:nq], y[nq:], tau_full, con.cms, cds2, prox2
            )
            cd_gaps.append(float(np.abs(a_cd - exact).max()))
            cd_its.append(prox2.iter)
        out[mu] = {
            "lcaba_min": min(gaps),
            "lcaba_max": max(gaps),
            "lcaba_iterations_min": min(its),
            "lcaba_iterations_max": max(its),
            "cd_max": max(cd_gaps),
            "cd_iterations_min": min(cd_its),
            "cd_iterations_max": max(cd_its),
        }
    return out


def test_lcaba_loses_accuracy_at_small_mu():
    """``lcaba``'s gap to ``constraintDynamics`` grows as the proximal ``μ`` shrinks,
    ``constraintDynamics`` stays exact."""
    study = lcaba_study()
    assert all(s["cd_max"] < 1e-11 for s in study.values())
    assert study[1e-3]["lcaba_max"] < 1e-9 < study[1e-6]["lcaba_min"]
    assert study[1e-6]["lcaba_max"] < 1e-6 < 1e-4 < study[1e-12]["lcaba_min"]


def test_regularised_path_equals_the_dense_kkt_solve():
    """Massless rods: the armature refinement of ``constraintDynamics`` = the dense KKT."""
    qs, vs, _ = _states(PAPER, 9)
    reg = ConstrainedEngine(PAPER)
    kkt = ConstrainedEngine(PAPER, solver="kkt")
    assert (reg.solver, kkt.solver) == ("regularised", "kkt")
    nq = PAPER.model.nq
    for j in range(len(qs)):
        tau = np.array([3.0, 1.0, -2.0])
        y = reg.initial_state(qs[j], vs[j][PAPER.actuated_v])
        a_reg, a_kkt = reg.rhs(0.0, y, tau)[nq:], kkt.rhs(0.0, y, tau)[nq:]
        np.testing.assert_allclose(a_reg, a_kkt, atol=1e-11 * float(np.abs(a_kkt).max()))


def test_unknown_solver_is_refused():
    with pytest.raises(ValueError, match="unknown solver 'lu'"):
        ConstrainedEngine(CAD, solver="lu")


def test_projection_needs_an_explicit_runge_kutta_method():
    con = ConstrainedEngine(CAD)
    y0 = con.initial_state(CAD.home(), np.zeros(3))
    t = np.linspace(0.0, 0.01, 3)
    with pytest.raises(ValueError, match="'BDF' cannot be projected"):
        simulate_chain(con, lambda *_: np.zeros(3), t, y0, method="BDF")
    run = simulate_chain(con, lambda *_: np.zeros(3), t, y0, method="BDF", project=False)
    assert run.success and run.steps == 0 and run.drift_before_projection == 0.0


def test_projection_is_what_keeps_the_closures():
    """The same run without the projection drifts by orders of magnitude more."""
    con = ConstrainedEngine(CAD)
    y0 = con.initial_state(CAD.home(), [0.5, -0.3, 0.2])
    t = np.linspace(0.0, 0.25, 6)
    tau = np.array([1.5, -0.5, 2.0])
    kept = simulate_chain(con, lambda *_: tau, t, y0, rtol=1e-8, atol=1e-8)
    free = simulate_chain(con, lambda *_: tau, t, y0, rtol=1e-8, atol=1e-8, project=False)
    assert np.max(kept.closure_residual) <= 1e-12
    assert np.max(free.closure_residual) > 100 * np.max(kept.closure_residual)
    np.testing.assert_allclose(kept.q, free.q, atol=1e-5)  # the same motion


def test_cli_simulate_constrained_on_a_loaded_robot(tmp_path, capsys):
    """``rrs-pin --robot rrs_cad.urdf simulate --method constrained``: the closed-loop check
    through the constrained engine, every sample on the closures."""
    import json

    from rrs_pin.cli import main

    out = tmp_path / "s.csv"
    argv = ["--robot", str(ROOT / "rrs_cad.urdf"), "simulate", "--law", "2"]
    argv += ["--samples", "6", "--method", "constrained", "--out", str(out), "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["robot"] == "rrs_cad" and summary["max_orientation_error_rad"] < 1e-6
    assert summary["max_closure_residual_m"] <= 1e-12
    assert 0.0 < summary["max_drift_before_projection_m"] < 1e-8
    header = out.read_text().splitlines()[0].split(",")
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    residuals = table[:, header.index("closure_residual")]  # the flag columns follow it
    assert np.all(residuals <= 1e-12) and len(residuals) == 6


EXPECTED_SOLVER = {
    "fourbar": "constraintDynamics",
    "prs_paper": "regularised",
    "rrs_cad": "constraintDynamics",
    "rrs_full": "constraintDynamics",
    "rrs_paper": "regularised",
    "rsp_paper": "kkt",  # the refinement loses digits there: the dense solve is kept
}


@pytest.mark.parametrize("name", sorted(EXPECTED_SOLVER))
def test_every_shipped_chain_moves_as_the_reduced_engine_says(name):
    chain = ClosedChainModel.from_urdf(ROOT / f"{name}.urdf")
    con = ConstrainedEngine(chain)
    assert con.solver == EXPECTED_SOLVER[name]
    red = ReducedEngine(chain, chain.home())
    nq = chain.model.nq
    for seed in range(3):
        rng = np.random.default_rng(seed)
        qd = rng.normal(scale=0.3, size=chain.n_actuated)
        tau = rng.normal(size=chain.n_actuated)
        q, _, a, _ = red.accelerations(chain.home()[chain.actuated_q], qd, tau)
        a_con = con.rhs(0.0, con.initial_state(q, qd), tau)[nq:]
        np.testing.assert_allclose(a_con, a, atol=1e-10 * max(1.0, float(np.abs(a).max())))
