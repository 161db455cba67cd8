"""The batched generic IGM (core.batch_igm) against the scalar Newton, pose by pose: the same
configurations (to 1e-10), the same refusals (unreachable, joint limits, sphere cones) on a
path and on a grid, for the shipped URDFs loaded as generic chains."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rrs_pin.core.batch_igm import (
    _jacobian,
    _place,
    _residual,
    _steps,
    cone_angles_batch,
    newton_batch,
    plan_of,
)
from rrs_pin.core.batch_schedule import solve_grid
from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.closure import jacobian, lstsq, newton, residual, update
from rrs_pin.core.limits import cone_angles, inside_joint_limits, wrap_to_limits
from rrs_pin.core.task import task_error, task_jacobian
from rrs_pin.mechanisms.generic import ChainMechanism
from rrs_pin.mechanisms.interface import IgmSolution

URDF = Path(__file__).resolve().parents[1] / "models" / "urdf"
MODELS = ["rrs_paper", "rrs_cad", "prs_paper", "rsp_paper"]
#: half-width of the (α, β) test grid [rad]: some poses out of reach, in the cones or not
SPAN = {"rrs_paper": 0.5, "rrs_cad": 0.5, "prs_paper": 0.7, "rsp_paper": 0.3, "fourbar": 0.5}
TOL = 1e-10

_CHAINS: dict[str, ClosedChainModel] = {}


def _chain(name: str) -> ClosedChainModel:
    if name not in _CHAINS:
        _CHAINS[name] = ClosedChainModel.from_file(URDF / f"{name}.urdf")
    return _CHAINS[name]


def _path(x0: np.ndarray, span: float, n: int = 40) -> np.ndarray:
    """A closed loop around ``x0`` with an unreachable excursion and a NaN sample."""
    t = np.linspace(0.0, 1.0, n)
    xs = np.tile(x0, (n, 1))
    xs[:, 0] += 0.6 * span * np.sin(2 * np.pi * t)
    if x0.size > 1:
        xs[:, 1] += 0.4 * span * np.cos(2 * np.pi * t) - 0.4 * span
    xs[n // 2 : n // 2 + 3, -1] += 10.0  # out of reach
    xs[n // 3, 0] = np.nan
    return xs


def _grid(x0: np.ndarray, span: float, n: int = 7) -> np.ndarray:
    if x0.size == 1:
        return (x0 + np.linspace(-span, span, 2 * n))[:, None]
    a, b = np.meshgrid(np.linspace(-span, span, n), np.linspace(-span, span, n), indexing="ij")
    g = np.broadcast_to(x0, (n, n, x0.size)).copy()
    g[..., 0] += a
    g[..., 1] += b
    return g


def _scalar_path(chain: ClosedChainModel, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The per-pose path the batched one replaces: each sample from the last solution, retried
    from home; solutions wrapped into the limits (``igm(..., check_limits=False)``)."""
    data = chain.create_data()
    home = chain.home(data)
    qs = np.full((len(xs), chain.model.nq), np.nan)
    ok = np.zeros(len(xs), dtype=bool)
    prev = home
    for k, x in enumerate(xs):
        if not np.all(np.isfinite(x)):
            continue
        sol = chain.igm(data, x, prev, raise_on_failure=False, check_limits=False)
        if not sol.converged and prev is not home:
            sol = chain.igm(data, x, home, raise_on_failure=False, check_limits=False)
        if sol.converged:
            qs[k], ok[k], prev = sol.q, True, sol.q
    return qs, ok


def _scalar_igm(mech: ChainMechanism, x: np.ndarray) -> IgmSolution:
    """The mechanism's IGM computed pose by pose (the path of ``x`` flattened)."""
    chain = mech.chain
    flat = x.reshape(-1, mech.n_coordinates)
    qs, closed = _scalar_path(chain, flat)
    inside = np.zeros(len(flat), dtype=bool)
    for k in np.flatnonzero(closed):
        try:
            chain.check_joint_limits(qs[k])
            inside[k] = True
        except Exception:
            inside[k] = False
    data = chain.create_data()
    which = [i for i, c in enumerate(chain.cones) if c is not None]
    angles = np.full((len(flat), len(which)), np.nan)
    for k in np.flatnonzero(closed):
        angles[k] = chain.cone_angles(data, qs[k])[which]
    halves = np.array([chain.cones[i].half_angle for i in which])
    with np.errstate(invalid="ignore"):
        cones = np.all(angles <= halves + 1e-12, axis=-1)
    shape = x.shape[:-1]
    return IgmSolution(
        np.where(closed[:, None], qs[:, chain.actuated_q], np.nan).reshape(*shape, -1),
        qs.reshape(*shape, -1),
        closed.reshape(shape),
        (closed & inside & cones).reshape(shape),
        angles.reshape(*shape, -1),
        (closed & inside).reshape(shape),
    )


def _assert_same(sol: IgmSolution, ref: IgmSolution) -> None:
    np.testing.assert_array_equal(sol.closed, ref.closed)
    np.testing.assert_array_equal(sol.valid, ref.valid)
    np.testing.assert_array_equal(sol.valid_ideal, ref.valid_ideal)
    np.testing.assert_allclose(sol.q, ref.q, atol=TOL, rtol=0.0)
    np.testing.assert_allclose(sol.configuration, ref.configuration, atol=TOL, rtol=0.0)
    # acos is ill-conditioned at 0 (a CAD cone is centred at home): compare the cosines
    np.testing.assert_allclose(np.cos(sol.sphere_angle), np.cos(ref.sphere_angle), atol=TOL)
    np.testing.assert_allclose(sol.sphere_angle, ref.sphere_angle, atol=1e-7, rtol=0.0)


@pytest.mark.parametrize("name", [*MODELS, "fourbar"])
def test_batched_residual_and_jacobian_are_the_scalar_ones(name: str) -> None:
    chain = _chain(name)
    model, data = chain.chain_model, chain.create_data()
    home = chain.home(data)
    rng = np.random.default_rng(3)
    qs = np.array(
        [
            pin.integrate(model.pinocchio, home, 0.2 * rng.standard_normal(model.nv))
            for _ in range(6)
        ]
    )
    x0 = chain.pose(data, home)
    targets = x0 + 0.01 * rng.standard_normal((6, x0.size))
    plan = plan_of(model, data)
    frames = _place(model, data, plan, qs)
    r, m = _residual(model, plan, frames, qs, targets), _jacobian(model, plan, frames)
    for k in range(len(qs)):
        update(model, data, qs[k])
        r_ref = np.concatenate([residual(model, data), task_error(model, data, qs[k], targets[k])])
        m_ref = np.vstack([jacobian(model, data), task_jacobian(model, data, qs[k])])
        np.testing.assert_allclose(r[k], r_ref, atol=1e-14, rtol=0.0)
        np.testing.assert_allclose(m[k], m_ref, atol=1e-13, rtol=0.0)
    np.testing.assert_allclose(
        cone_angles_batch(model, data, qs),
        np.array([cone_angles(model, data, q) for q in qs]),
        atol=1e-12,
    )


@pytest.mark.parametrize("name", [*MODELS, "fourbar"])
def test_lockstep_newton_is_the_scalar_newton_pose_by_pose(name: str) -> None:
    chain = _chain(name)
    model, data = chain.chain_model, chain.create_data()
    home = chain.home(data)
    xs = _grid(chain.pose(data, home), SPAN[name], 5).reshape(-1, model.n_coordinates)
    xs = np.vstack([xs, xs[:1] + 10.0])  # and one out of reach
    sol = newton_batch(model, data, np.broadcast_to(home, (len(xs), model.nq)), xs)
    for k, x in enumerate(xs):
        ref = newton(model, data, home.copy(), None, 1e-12, 60, False, target=x)
        assert sol.converged[k] == ref.converged
        assert sol.iterations[k] == ref.iterations
        if ref.converged:
            np.testing.assert_allclose(sol.q[k], ref.q, atol=TOL, rtol=0.0)
    assert sol.converged.any() and not sol.converged.all()


@pytest.mark.parametrize("name", [*MODELS, "fourbar"])
def test_batched_path_is_the_scalar_path(name: str) -> None:
    chain = _chain(name)
    data = chain.create_data()
    home = chain.home(data)
    xs = _path(chain.pose(data, home), SPAN[name])
    q_ref, ok_ref = _scalar_path(chain, xs)
    sol = solve_grid(chain.chain_model, data, xs, home, wrap=True, skip_nonfinite=True, seed=(0,))
    np.testing.assert_array_equal(sol.converged, ok_ref)
    np.testing.assert_allclose(sol.q[ok_ref], q_ref[ok_ref], atol=TOL, rtol=0.0)
    assert len(xs) // 2 < ok_ref.sum() < len(xs)
    # the chain's igm_batch (no wrapping): the same solutions up to 2π on revolute joints
    res = chain.igm_batch(data, np.where(np.isfinite(xs), xs, 9.0), warm_start=True)
    np.testing.assert_array_equal(res.converged, ok_ref)
    wrapped = wrap_to_limits(chain.chain_model, res.q[ok_ref])
    np.testing.assert_allclose(wrapped, q_ref[ok_ref], atol=TOL, rtol=0.0)


@pytest.mark.parametrize("name", MODELS)
def test_mechanism_igm_on_a_path_and_a_grid_is_the_scalar_igm(name: str) -> None:
    mech = ChainMechanism(_chain(name))
    x0 = mech.home()
    for x in (_path(x0, SPAN[name]), _grid(x0, SPAN[name])):
        sol = mech.igm(x)
        ref = _scalar_igm(mech, x)
        _assert_same(sol, ref)
        assert np.any(ref.valid) and not np.all(ref.valid)  # some poses refused
    if name == "prs_paper":  # this span reaches the cones and the joint limits
        assert np.any(ref.closed & ~ref.valid)


@pytest.mark.parametrize("name", MODELS)
def test_grid_through_igm_batch_equals_the_scalar_igm_from_home(name: str) -> None:
    chain = _chain(name)
    data = chain.create_data()
    home = chain.home(data)
    g = _grid(chain.pose(data, home), 0.5 * SPAN[name], 6)
    res = chain.igm_batch(data, g, warm_start=True)
    flat = g.reshape(-1, g.shape[-1])
    for k, x in enumerate(flat):
        ref = chain.igm(data, x, raise_on_failure=False, check_limits=False)
        assert res.converged[k] == ref.converged
        if ref.converged:
            got = wrap_to_limits(chain.chain_model, res.q[k])
            np.testing.assert_allclose(got, ref.q, atol=TOL, rtol=0.0)


def test_singular_or_non_square_steps_take_the_rank_revealing_least_squares() -> None:
    plan = plan_of(_chain("rrs_paper").chain_model, _chain("rrs_paper").create_data())
    rng = np.random.default_rng(0)
    m = rng.standard_normal((4, 12, 12))
    m[1, :, 3] = 0.0  # exactly singular
    m[2, 5] = 1e-12 * m[2, 4] + m[2, 4]  # numerically singular
    r = rng.standard_normal((4, 12))
    dv, _ = _steps(plan, m, r)  # one exactly singular matrix: every pose by lstsq
    for k in range(4):
        np.testing.assert_allclose(dv[k], lstsq(m[k], -r[k])[0], atol=1e-9, rtol=1e-9)
    m, r = m[[0, 2, 3]], r[[0, 2, 3]]
    dv, s_low = _steps(plan, m, r)
    for k in range(3):
        np.testing.assert_allclose(dv[k], lstsq(m[k], -r[k])[0], atol=1e-9, rtol=1e-9)
    s_true = np.linalg.svd(m, compute_uv=False)[:, -1]
    assert np.all(s_low <= s_true) and s_low[1] == 0.0 and s_low[0] > 0.0 and s_low[2] > 0.0
    # the next step of the same poses: certified from the previous matrices (Weyl)
    m_next = m + 1e-6 * rng.standard_normal(m.shape)
    dv, s_next = _steps(plan, m_next, r, m, s_low)
    for k in range(3):
        np.testing.assert_allclose(dv[k], lstsq(m_next[k], -r[k])[0], atol=1e-9, rtol=1e-9)
    assert np.all(s_next <= np.linalg.svd(m_next, compute_uv=False)[:, -1])
    assert 0.0 < s_next[0] < s_low[0]  # Weyl's bound, not a new inverse


def test_limits_broadcast_over_configurations() -> None:
    chain = _chain("rrs_paper")
    model = chain.chain_model
    home = chain.home(chain.create_data())
    qs = np.tile(home, (5, 1))
    iq = model.limits[0].idx_q
    qs[1, iq] += 2 * math.pi  # wraps back
    qs[2, iq] += 3.0  # outside
    qs[3, iq] = np.nan
    wrapped = wrap_to_limits(model, qs)
    for k in range(5):
        np.testing.assert_array_equal(wrapped[k], wrap_to_limits(model, qs[k]))
    assert inside_joint_limits(model, qs).tolist() == [True, True, False, False, True]


@pytest.mark.parametrize("which", ["6d", "3d", "rod", "iso6d"])
def test_six_d_closures_and_idle_freedoms_gepetto_like(tmp_path, which: str) -> None:
    from .test_gepetto_like import _files

    chain = ClosedChainModel.from_urdf(*_files(tmp_path, which))
    model, data = chain.chain_model, chain.create_data()
    home = chain.home(data)
    x0 = chain.pose(data, home)
    qs = np.array(
        [
            pin.integrate(model.pinocchio, home, 0.05 * np.sin(np.arange(model.nv) + k))
            for k in range(4)
        ]
    )
    plan = plan_of(model, data)
    frames = _place(model, data, plan, qs)
    r, m = _residual(model, plan, frames, qs, np.tile(x0, (4, 1))), _jacobian(model, plan, frames)
    for k in range(4):
        update(model, data, qs[k])
        r_ref = np.concatenate([residual(model, data), task_error(model, data, qs[k], x0)])
        m_ref = np.vstack([jacobian(model, data), task_jacobian(model, data, qs[k])])
        np.testing.assert_allclose(r[k], r_ref, atol=1e-14, rtol=0.0)
        np.testing.assert_allclose(m[k], m_ref, atol=1e-13, rtol=0.0)
    t = np.linspace(0.0, 1.0, 25)[:, None]
    xs = x0 + 0.03 * np.hstack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t) - 1.0])
    q_ref, ok_ref = _scalar_path(chain, xs)
    sol = solve_grid(model, data, xs, home, wrap=True, skip_nonfinite=True, seed=(0,))
    np.testing.assert_array_equal(sol.converged, ok_ref)
    assert ok_ref.sum() >= 5
    np.testing.assert_allclose(sol.q[ok_ref], q_ref[ok_ref], atol=TOL, rtol=0.0)


@pytest.mark.parametrize("name", MODELS)
def test_flags_of_the_batched_solutions_are_those_of_the_scalar_ones(name: str) -> None:
    """Working mode, assembly mode, near-singularity, limit and cone margins."""
    mech = ChainMechanism(_chain(name))
    chain, data = mech.chain, mech.chain.create_data()
    x = _grid(mech.home(), SPAN[name])
    flat = x.reshape(-1, mech.n_coordinates)
    qs = mech.igm(x).configuration.reshape(-1, chain.model.nq)
    ref = _scalar_igm(mech, x).configuration.reshape(-1, chain.model.nq)
    closed = np.all(np.isfinite(ref), axis=1)
    np.testing.assert_array_equal(np.all(np.isfinite(qs), axis=1), closed)
    for k in np.flatnonzero(closed):
        got, want = chain.flags(data, qs[k]), chain.flags(data, ref[k])
        for field in ("sign_det_A", "sign_det_B", "home_assembly", "home_working_mode"):
            assert getattr(got, field) == getattr(want, field), (k, field)
        assert got.near_singularity == want.near_singularity
        # (the limiting joint's name is not compared: symmetric legs tie to rounding)
        for field in ("rcond_passive", "rcond_A", "rcond_B", "joint_limit_margin", "cone_margin"):
            assert getattr(got, field) == pytest.approx(getattr(want, field), rel=1e-7, abs=1e-9)
    sample = mech.flags(flat)
    want = mech._flags_of(data, ref, closed)
    np.testing.assert_array_equal(sample.flagged, want.flagged)
    np.testing.assert_allclose(sample.cond_A, want.cond_A, rtol=1e-7)
    np.testing.assert_allclose(sample.joint_limit_margin, want.joint_limit_margin, atol=TOL)


def test_a_fast_path_is_continued_in_short_enough_coarse_steps() -> None:
    """The coarse points of a path are continued one from the other: their stride shrinks until
    no two are more than PATH_COARSE_STEP apart (a slow path keeps the full stride), and a
    fast path still gives the sample-by-sample continuation's solutions."""
    from rrs_pin.core.batch_schedule import PATH_COARSE_STEP, _path_stride

    slow = np.linspace(0.0, 0.1, 400)[:, None]
    assert _path_stride(slow, 64) == 64
    fast = np.linspace(0.0, 4.0, 400)[:, None]  # 0.01 per sample
    s = _path_stride(fast, 64)
    assert s == 16 and 0.01 * s <= PATH_COARSE_STEP < 0.01 * 2 * s
    chain = _chain("rrs_paper")
    data = chain.create_data()
    home = chain.home(data)
    x0 = chain.pose(data, home)
    t = np.linspace(0.0, 1.0, 300)
    xs = np.tile(x0, (t.size, 1))
    xs[:, 0] += 0.25 * np.sin(6 * np.pi * t)  # up to 0.016 rad per sample: stride 8-16
    xs[:, 1] += 0.15 * np.sin(4 * np.pi * t)
    q_ref, ok_ref = _scalar_path(chain, xs)
    # (twice these amplitudes leave the workspace in long stretches: the sample after a stretch
    # is restarted from its solved neighbour or home by the batched path, from the last
    # solution before the stretch by the scalar one, and the two may then be different
    # solutions of the same pose; within reachable stretches they agree)
    sol = solve_grid(chain.chain_model, data, xs, home, wrap=True, seed=(0,))
    np.testing.assert_array_equal(sol.converged, ok_ref)
    np.testing.assert_allclose(sol.q[ok_ref], q_ref[ok_ref], atol=TOL, rtol=0.0)
