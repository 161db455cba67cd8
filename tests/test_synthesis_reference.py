"""The fast design evaluation of the synthesis against the straightforward one (public per-day
APIs, nothing shared) and against values of the evaluation before it was made fast; each
shortcut of the fast path against the computation it replaces."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pvlib  # noqa: F401  (a required extra of the test install: fail, never skip)
import pytest
from scipy.interpolate import CubicSpline

from rrs_pin import Design, Site
from rrs_pin.apps import reachability
from rrs_pin.apps.synthesis_bounds import Bounds
from rrs_pin.apps.synthesis_problem import build_target, evaluate
from rrs_pin.apps.synthesis_reference import evaluate_reference
from rrs_pin.apps.tracking_dynamics import spline_derivatives
from rrs_pin.core.exceptions import SynthesisError
from rrs_pin.mechanisms.rrs.geometry import igm_array, igm_valid
from rrs_pin.mechanisms.rrs.kinematics import cross3
from rrs_pin.mechanisms.rrs.mechanism import RrsMechanism

SITE = Site.from_degrees(46.77, 23.6, 0.0, "Europe/Bucharest")  # the synthesis benchmark's

# Three designs of the benchmark's batch (default bounds, initial population seed 1), all
# with commanded orientations on the workspace boundary (the best-reachable search), and
# their objectives and margins computed by the evaluation of commit 404964a (before the fast
# path: every chain built from its URDF, the full IGM for every validity test, one bisection
# step per IGM call, scipy's CubicSpline, the flags computed three times).
DESIGNS = [
    (
        [0.45354648741007697, 0.5351391088977806, 0.4576638450878535, 0.24229741707058658,
         0.7247325808041942, 3.143516899166705, 0.7245295117363936, 0.7455194818214967],
        {"coverage": 0.018461538461538463, "peak_torque": 53.88517047378815,
         "rms_torque": 35.584601572333554, "annual_energy": 2301.248317428657,
         "singularity_margin": 0.29467721390345686, "footprint": 0.45354648741007697},
        {"home": 0.18784754729398023, "joint_limits": 0.005000254822232537,
         "type1": 0.8966594319120921, "type2": 0.27467721390345684,
         "coverage": 0.018461538461538463},
    ),
    (
        [0.49239845074181243, 0.505789851544197, 0.6371764072417136, 0.1390146171605835,
         0.9359526084125636, 3.201257036844459, 0.8025023831203724, 0.9518181246213068],
        {"coverage": 0.4046153846153846, "peak_torque": 210085.50492201195,
         "rms_torque": 15401.433027527823, "annual_energy": 174844.8236183644,
         "singularity_margin": 0.0009894033370203437, "footprint": 0.49239845074181243},
        {"home": 0.2647528760485711, "joint_limits": 0.005002934119812559,
         "type1": 0.20911344706302737, "type2": -0.019010596662979655,
         "coverage": 0.4046153846153846},
    ),
    (
        [0.498106614156157, 0.3236656801729533, 0.7074067995585018, 0.13175121139112658,
         0.9325099338657845, 3.143516899166705, 0.7245295117363936, 0.5987043598844608],
        {"coverage": 0.25076923076923074, "peak_torque": 29127.235369761092,
         "rms_torque": 2086.7840732489967, "annual_energy": 50090.196810183574,
         "singularity_margin": 0.0021067109770679, "footprint": 0.498106614156157},
        {"home": 0.4643548589652208, "joint_limits": 0.005001635535906375,
         "type1": 0.9162270854918809, "type2": -0.0178932890229321,
         "coverage": 0.25076923076923074},
    ),
]  # fmt: skip


@pytest.fixture(scope="module")
def bounds() -> Bounds:
    return Bounds.default()


@pytest.fixture(scope="module")
def target(bounds):
    return build_target(SITE, "sun-year", bounds.sampling)


def _assert_same(got: dict, want: dict) -> None:
    assert set(got) == set(want)
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k


@pytest.mark.parametrize("k", range(len(DESIGNS)))
def test_fast_evaluation_is_the_straightforward_one(bounds, target, k) -> None:
    x, _, _ = DESIGNS[k]
    fast = evaluate(np.array(x), bounds, target)
    slow = evaluate_reference(np.array(x), bounds, target, SITE)
    _assert_same(fast.objectives, slow.objectives)
    _assert_same(fast.margins, slow.margins)
    assert fast.feasible == slow.feasible
    assert all(math.isfinite(v) for v in fast.objectives.values())


@pytest.mark.parametrize("k", range(len(DESIGNS)))
def test_fast_evaluation_keeps_the_values_of_the_old_evaluation(bounds, target, k) -> None:
    x, objectives, margins = DESIGNS[k]
    ev = evaluate(np.array(x), bounds, target)
    _assert_same(ev.objectives, objectives)
    _assert_same(ev.margins, margins)


def test_straightforward_evaluation_needs_a_sun_target(bounds, target) -> None:
    sat = dataclasses.replace(target, kind="satellite")
    with pytest.raises(SynthesisError, match="sun-year"):
        evaluate_reference(np.array(DESIGNS[0][0]), bounds, sat, SITE)


@pytest.mark.parametrize(
    "design", [Design.paper(), Design.paper().replace(L=0.45, r=0.2, theta0=0.5)]
)
@pytest.mark.parametrize("ideal", [False, True])
def test_igm_valid_is_the_igm_validity(design, ideal) -> None:
    rng = np.random.default_rng(7)
    a, b = rng.uniform(-1.2, 1.2, (2, 50000))
    z = rng.uniform(0.3, 1.2, 50000)
    want = igm_array(design, a, b, z).valid(ideal=ideal)
    assert 0.0 < np.mean(want) < 1.0
    np.testing.assert_array_equal(igm_valid(design, a, b, z, ideal), want)
    # broadcasting and scalars, as igm_array
    np.testing.assert_array_equal(
        igm_valid(design, a[:7, None], b[None, :5], 0.85, ideal),
        igm_array(design, a[:7, None], b[None, :5], 0.85).valid(ideal=ideal),
    )
    assert igm_valid(design, 0.0, 0.0, design.z_home, ideal).shape == ()


@pytest.mark.parametrize("n", [4, 5, 49])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("oversample", [1, 3])
def test_spline_derivatives_are_scipys_cubic_spline(n, periodic, oversample) -> None:
    rng = np.random.default_rng(n)
    t = 1800.0 * np.arange(n)
    y = 0.3 * rng.normal(size=(n, 2))
    if periodic:
        y[-1] = y[0]
    at = np.linspace(t[0], t[-1], (n - 1) * oversample + 1)
    spline = CubicSpline(t, y, axis=0, bc_type="periodic" if periodic else "not-a-knot")
    for nu, got in enumerate(spline_derivatives(t, y, periodic, at)):
        want = spline(at, nu)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * np.max(np.abs(want)))


def test_spline_derivatives_refuse_an_open_periodic_day() -> None:
    t = np.arange(5.0)
    with pytest.raises(ValueError, match="first and last"):
        spline_derivatives(t, np.arange(10.0).reshape(5, 2), True, t)


@pytest.mark.parametrize("iters", [1, 14, 40])
def test_batched_radial_bisection_is_the_one_step_bisection(iters) -> None:
    mech = RrsMechanism(Design.paper())
    psi = np.linspace(-math.pi, math.pi, 60, endpoint=False)
    z, r_max = 0.85, math.radians(90.0)
    c, s = np.cos(psi), np.sin(psi)
    lo, hi = np.zeros_like(psi), np.full_like(psi, r_max)
    top = reachability._valid(mech, hi * c, hi * s, z, False)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        v = reachability._valid(mech, mid * c, mid * s, z, False)
        lo, hi = np.where(v, mid, lo), np.where(v, hi, mid)
    want = np.where(top, r_max, lo)
    got = reachability._radial_boundary(mech, z, psi, r_max, False, iters)
    np.testing.assert_array_equal(got, want)
    assert np.all(want < r_max) and (iters < 14 or np.all(want > 0.0))  # rays cross it


def test_cross3_is_numpys_cross() -> None:
    rng = np.random.default_rng(3)
    for sa, sb, axis in [
        ((5, 3), (5, 3), -1),
        ((4, 3, 3), (3, 3), -1),
        ((3,), (2, 3), -1),
        ((7, 3, 3, 1), (7, 1, 3, 12), -2),
    ]:
        a, b = rng.normal(size=sa), rng.normal(size=sb)
        want = np.cross(a, b, axisa=axis, axisb=axis, axisc=axis)
        np.testing.assert_array_equal(cross3(a, b, axis=axis), want)


def _poses(n: int = 200) -> np.ndarray:
    rng = np.random.default_rng(5)
    return np.column_stack([rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n), np.full(n, 0.85)])


def test_flags_and_matrices_in_one_pass_are_the_flags_and_the_matrices() -> None:
    mech = RrsMechanism(Design.paper())
    x = _poses()
    flags, mats = mech.flags_and_matrices(x)
    want_f, want_m = mech.flags(x), mech.matrices(x)
    for name in ("sphere_angle_max", "joint_limit_margin", "cond_A", "cond_B"):
        np.testing.assert_array_equal(getattr(flags, name), getattr(want_f, name))
    np.testing.assert_array_equal(mats.A, want_m.A)
    np.testing.assert_array_equal(mats.B, want_m.B)


def test_inverse_dynamics_returns_the_flags_it_is_given() -> None:
    mech = RrsMechanism(Design.paper())
    x = _poses(50)
    t = np.arange(50.0)
    xd = np.zeros_like(x)
    xd[:, 0] = 0.01
    xdd = np.zeros_like(x)
    own = mech.inverse_dynamics(t, x, xd, xdd)
    flags = mech.flags(x)
    given = mech.inverse_dynamics(t, x, xd, xdd, flags=flags)
    assert given.flags is flags
    np.testing.assert_array_equal(given.Qm, own.Qm)
    np.testing.assert_array_equal(given.flags.cond_A, own.flags.cond_A)
    with pytest.raises(ValueError, match="flags of 49 samples"):
        mech.inverse_dynamics(t, x, xd, xdd, flags=mech.flags(x[:49]))


def test_singular_values_of_diagonal_stacks_are_lapacks() -> None:
    from rrs_pin.apps.tracking_energy import _singular_values

    rng = np.random.default_rng(11)
    d = rng.normal(size=(5000, 3)) * rng.uniform(1e-6, 10.0, size=(5000, 3))
    d[::7, 1] = 0.0
    diag = np.zeros((5000, 3, 3))
    diag[:, [0, 1, 2], [0, 1, 2]] = d
    full = diag + 1e-3 * rng.normal(size=diag.shape)
    for m in (diag, full):
        np.testing.assert_array_equal(_singular_values(m), np.linalg.svd(m, compute_uv=False))
