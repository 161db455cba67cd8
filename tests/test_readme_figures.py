"""The README's figures cannot go stale: each is read out of the README text and compared with a
fresh computation by the command (or the library call) that produces it.

A figure is a regular expression over README.md whose groups are the printed numbers, and a
function that recomputes them. The README must still contain the expression (editing a number
without the test, or the test without the number, fails), and every number must agree within
the tolerance of the figure: tight for deterministic results, an order of magnitude for the
timings of ``rrs-pin bench`` (a shared, loaded machine) and for differences at rounding level.
``test_sections_are_covered`` fails on any number of the README, outside the sections listed
in ``ELSEWHERE``, that no figure reads and that its section does not declare in ``CHECKED``: an
input (an option the figures are computed with, a label, a source's value), a figure another
test bounds, or one of the few one-off measurements that no command reproduces.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from rrs_pin.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _json(*argv: str) -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main([*argv, "--json"]) == 0, argv
    return json.loads(out.getvalue())


def _wrapped(pattern: str) -> str:
    """``pattern`` over a paragraph: each space matches any run of spaces and line breaks."""
    return pattern.replace(" ", r"\s+")


@dataclass(frozen=True)
class Figure:
    """``pattern``'s groups, in order, against ``compute()``, within ``rel`` or ``abs_`` (one
    value, or one per group; ``rel`` ≥ 1: to an order of magnitude). ``upper``: the printed
    numbers are bounds ("agree to 1e-12"), fresh ≤ printed."""

    name: str
    pattern: str
    compute: Callable[[], list[float]]
    rel: float | tuple[float, ...] = 0.0
    abs_: float | tuple[float, ...] = 0.0
    upper: bool = False


# ----------------------------------------------------------------------------- computations
def _paper():
    from rrs_pin import Design

    return Design.paper()


def _z_limits() -> list[float]:
    d = _paper()
    # the paper's formulas for the level platform: Z_max with crank and rod aligned outwards,
    # Z_min with the crank folded against the rod
    return [math.sqrt(d.L**2 - (d.R - d.r) ** 2), math.sqrt((d.L + d.l) ** 2 - (d.R - d.r) ** 2)]


def _level_reach() -> list[float]:
    from rrs_pin import igm_array

    z = np.arange(0.30, 0.60, 1e-5)
    ok = igm_array(_paper(), np.zeros_like(z), np.zeros_like(z), z).valid()
    return [float(z[np.argmax(ok)])]


def _section_area(z: float, step_deg: float = 1.0) -> float:
    from rrs_pin import igm_array

    g = np.radians(np.arange(-90.0, 90.0 + 1e-9, step_deg))
    return float(igm_array(_paper(), g[:, None], g[None, :], z).valid().sum() * step_deg**2)


def _largest_section() -> list[float]:
    zs = np.arange(0.830, 0.876, 0.001)
    areas = [_section_area(z) for z in zs]
    k = int(np.argmax(areas))
    return [float(zs[k]), areas[k]]


def _law(k: int) -> dict:
    return _json("dynamics", "--law", str(k))


def _peak_q() -> list[float]:
    return [max(_law(2)["peak_abs_Qm"]), max(_law(4)["peak_abs_Qm"])]


def _ellipse() -> list[float]:
    a, b = _law(2)["pseudo_ellipse_semi_axes_m"]
    return [a * 1e3, b * 1e3]


def _cone() -> list[float]:
    flags = _law(2)["flags"]
    return [
        flags["outside_sphere_cone"],
        flags["samples"],
        math.degrees(flags["max_sphere_angle_rad"]),
    ]


_STOW: dict = {}


def _stow() -> dict:
    if not _STOW:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            _STOW.update(_json("stow", "--all-directions", "--step", "2.5", "--plot",
                               f"{tmp}/stow.png"))  # fmt: skip
    return _STOW


def _stow_figures() -> list[float]:
    s = _stow()
    return [s["max_peak_torque_wind_Nm"], s["peak_torque_Nm"], s["alpha_deg"], s["beta_deg"]]


def _pointing_map() -> list[float]:
    from rrs_pin.analysis.stiffness import DriveStiffness, pointing_error_map
    from rrs_pin.apps.pointing import WALL
    from rrs_pin.apps.wind import WindCase, mount_gravity, pose_wind_wrench
    from rrs_pin.mechanisms.registry import from_design

    mech = from_design(_paper())
    fine = np.radians(np.arange(-60.0, 60.0 + 1e-9, 2.5))  # the budget --plot grid
    drives = DriveStiffness(1.5e4, math.radians(0.166), 2 * math.pi / 2**17)
    wind = pose_wind_wrench(mech, WindCase(20.0, math.pi))  # from the south, on the wall mount
    gravity = mount_gravity(mech, WALL)
    pm = pointing_error_map(mech, fine, fine, 0.85, drives, wind, gravity=gravity)
    err = np.degrees(pm.error[np.isfinite(pm.error)])
    return [float(np.median(err)), float(err.max()), 100.0 * float(np.mean(err <= 0.4))]


def _sizing() -> list[float]:
    res = _json("size", "--catalogue", "example", "--duty", "sun-year")
    assert (res["chosen"]["motor"], res["chosen"]["gear"]) == ("servo-200W", "planetary-100")
    assert {(leg["motor"], leg["gear"]) for leg in res["chosen"]["legs"]} == {
        ("servo-200W", "planetary-100")
    }  # "on every leg"
    worst = min(res["chosen"]["legs"], key=lambda leg: leg["min_margin"])
    assert worst["leg"] == 1 and min(worst["margins"], key=lambda k: worst["margins"][k] or 9) == (
        "gear_output_rms"
    )
    return [worst["min_margin"], worst["gear_output_peak_Nm"], worst["gear_output_rms_Nm"]]


def _simulate(*extra: str) -> dict:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        return _json("simulate", *extra, "--out", f"{tmp}/sim.csv")


def _forward_law2() -> list[float]:
    plain, friction = _simulate("--law", "2"), _simulate("--law", "2", "--friction")
    return [
        plain["max_orientation_error_rad"],
        friction["max_orientation_error_rad"],
        max(plain["max_closure_residual_m"], friction["max_closure_residual_m"]),
    ]


def _forward_law4() -> list[float]:
    plain = _simulate("--law", "4", "--segments", "4")
    friction = _simulate("--law", "4", "--segments", "4", "--friction")
    return [plain["max_orientation_error_rad"], friction["max_orientation_error_rad"]]


_LAW2: list[float] = []


def _constrained_law2() -> list[float]:
    """``rrs_cad.urdf`` along law 2 (201 samples) with the projected constrained engine."""
    if not _LAW2:
        from rrs_pin import ClosedChainModel
        from rrs_pin.analysis.chain_forward import chain_closed_loop
        from rrs_pin.analysis.trajectory import paper_law

        cad = ClosedChainModel.from_urdf(ROOT / "models" / "urdf" / "rrs_cad.urdf")
        s = chain_closed_loop(cad, paper_law(2), n=201, method="constrained").summary()
        _LAW2.extend(
            [s["max_orientation_error_rad"], s["max_Z_error_m"], s["max_closure_residual_m"]]
        )
    return _LAW2


_BENCH: dict = {}


def _bench_core(key: str) -> Callable[[], list[float]]:
    def compute() -> list[float]:
        if not _BENCH:
            _BENCH.update(_json("bench", "--quick", "--only", "core")["core"])
        return [_BENCH[key]]

    return compute


_COMPARE: dict = {}


def _compare(key: str) -> list[float]:
    """``key`` of each mechanism's row of ``rrs-pin compare --json`` (3-RRS, 3-PRS, 3-RSP)."""
    if not _COMPARE:
        _COMPARE.update(_json("compare"))
        for row in _COMPARE.values():  # "the only valid triplet of the 20"
            assert row["valid_main_coordinates"] == [["alpha", "beta", "Z"]]
    return [_COMPARE[name][key] for name in ("3rrs", "3prs", "3rsp")]


def _compare_modes() -> list[float]:
    found, kept = _compare("assembly_modes_found"), _compare("assembly_modes_in_working_mode")
    return [v for pair in zip(found, kept, strict=True) for v in pair]


def _compare_sections() -> list[float]:
    area, z = _compare("largest_section_area_deg2"), _compare("largest_section_z_m")
    z_lo, z_hi = _COMPARE["3prs"]["largest_section_z_range_m"]  # the 3-PRS plateau
    for name in ("3rrs", "3rsp"):  # a single height: no plateau
        assert np.ptp(_COMPARE[name]["largest_section_z_range_m"]) == 0.0, name
    return [area[0], z[0], area[1], z_lo, z_hi, area[2], z[2]]


def _compare_margins() -> list[float]:
    tilt, kind = _compare("margin_tilt_deg"), _compare("margin_tilt_type")
    return [v for pair in zip(tilt, kind, strict=True) for v in pair]


def _compare_laws() -> list[float]:
    _compare("peak_effort")
    laws = [_COMPARE[name]["law"] for name in ("3rrs", "3prs", "3rsp")]
    assert all(law["k"] == 2 for law in laws)
    return [v for law in laws for v in (law["z_m"], math.degrees(law["amplitude_rad"]))]


_FAMILY_BENCH: dict = {}


def _family_units(kind: str) -> list[float]:
    if not _FAMILY_BENCH:
        _FAMILY_BENCH.update(_json("bench", "--quick", "--only", "families")["families"])
    return [_FAMILY_BENCH[f"{name}_{kind}_units"] for name in ("3rrs", "3prs", "3rsp")]


def _family_designs() -> list[float]:
    from rrs_pin.mechanisms.registry import family

    prs, rsp, rrs = (family(name) for name in ("3prs", "3rsp", "3rrs"))
    assert prs.z_home == pytest.approx(rrs.z_home, abs=1e-12)  # "level at the 3-RRS home height"
    assert rsp.design.L == rrs.design.L  # "the 3-RRS cranks"
    d, e = prs.design, rsp.design
    return [d.R, d.q_min, d.q_max, d.l, d.r, d.q_home, e.L, e.u_min, e.u_max, math.pi / e.q_home,
            rsp.z_home]  # fmt: skip


def _rsp_level_singularity() -> list[float]:
    from rrs_pin.mechanisms.registry import family

    rsp = family("3rsp")
    _compare("margin_z_up_m")
    up = _COMPARE["3rsp"]["margin_z_up_m"]
    assert _COMPARE["3rsp"]["margin_z_up_type"] == 1
    assert rsp.z_home + up == pytest.approx(rsp.design.L, abs=1e-9)  # "at Z = L"
    return [up]


def _constant(where: str) -> Callable[[], list[float]]:
    """``"module:NAME.attr"``: a value the package defines (a setting the README states)."""

    def compute() -> list[float]:
        import importlib

        module, path = where.split(":")
        value = importlib.import_module(module)
        for name in path.split("."):
            value = getattr(value, name)
        return [float(value)]

    return compute


def _paper_law(k: int):
    from rrs_pin.analysis.trajectory import paper_law

    return paper_law(k)


def _newton_euler_vs_rnea() -> list[float]:
    from rrs_pin.analysis.dynamics import inverse_dynamics
    from rrs_pin.analysis.trajectory import paper_law, sample

    worst = 0.0
    for k in (1, 2, 3, 4):
        t, mm = sample(paper_law(k), 201)
        a, b = (inverse_dynamics(_paper(), t, mm.x, mm.xd, mm.xdd, method=m)
                for m in ("pinocchio", "newton_euler"))  # fmt: skip
        worst = max(worst, float(np.max(np.abs(a.Q - b.Q))), float(np.max(np.abs(a.Qm - b.Qm))))
    return [worst]


def _python_floor() -> list[float]:
    import tomllib

    spec = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"]
    assert spec.startswith(">="), spec
    return [float(spec[2:])]


def _memory_share() -> list[float]:
    import os
    from unittest import mock

    from rrs_pin.core import memory

    env = {k: v for k, v in os.environ.items() if k != "RRS_PIN_MEMORY_LIMIT"}
    with mock.patch.dict(os.environ, env, clear=True), mock.patch.object(
        memory, "_available", return_value=10**9
    ):  # fmt: skip
        return [100.0 * memory.memory_limit() / 10**9]


_CHAINS: dict = {}


def _closed_loop(name: str, method: str) -> dict:
    """``chain_closed_loop`` of ``models/urdf/<name>.urdf`` along law 2 (201 samples)."""
    if (name, method) not in _CHAINS:
        from rrs_pin import ClosedChainModel
        from rrs_pin.analysis.chain_forward import chain_closed_loop
        from rrs_pin.analysis.trajectory import paper_law

        chain = ClosedChainModel.from_urdf(ROOT / "models" / "urdf" / f"{name}.urdf")
        res = chain_closed_loop(chain, paper_law(2), n=201, method=method)
        _CHAINS[name, method] = res.summary()
    return _CHAINS[name, method]


def _constrained_paper_urdf() -> list[float]:
    s = _closed_loop("rrs_paper", "constrained")
    return [s["max_orientation_error_rad"], s["max_Z_error_m"]]


def _drifts() -> list[float]:
    return [_closed_loop(n, "constrained")["max_drift_before_projection_m"]
            for n in ("rrs_cad", "rrs_paper")]  # fmt: skip


def _reduced_engine() -> list[float]:
    out = []
    for name in ("rrs_cad", "rrs_paper"):
        s = _closed_loop(name, "reduced")
        out += [s["max_closure_residual_m"], s["max_orientation_error_rad"]]
    return out


def _engine_accelerations() -> list[float]:
    from .test_constrained_forward import CAD, PAPER, relative_acceleration_gap

    return [relative_acceleration_gap(CAD), relative_acceleration_gap(PAPER)]


def _lcaba() -> list[float]:
    from .test_constrained_forward import lcaba_study

    st = lcaba_study()
    small = [st[mu] for mu in (1e-6, 1e-9, 1e-12)]
    return (
        [st[1e-3]["lcaba_min"], st[1e-3]["lcaba_max"]]
        + [st[1e-3]["lcaba_iterations_min"], st[1e-3]["lcaba_iterations_max"]]
        + [v for mu in (1e-6, 1e-9, 1e-12) for v in (st[mu]["lcaba_min"], st[mu]["lcaba_max"])]
        + [
            max(s["cd_max"] for s in small),
            min(s["cd_iterations_min"] for s in small),
            max(s["cd_iterations_max"] for s in small),
        ]
    )


def _mujoco_settings() -> list[float]:
    from rrs_pin.analysis.mjcf import MujocoSettings

    ms = MujocoSettings()
    assert ms.integrator == "RK4"
    return [ms.timestep, *ms.solref, *ms.solimp, _paper().rod_mass]


def _control_demo() -> list[float]:
    import inspect

    from rrs_pin.analysis.control import computed_torque_tracking

    p = inspect.signature(computed_torque_tracking).parameters
    return [100.0 * (p["payload_scale"].default - 1.0), p["tau_max"].default]


def _sun_year(*sampling: str) -> dict:
    return _json("sun", "--lat", "46.77", "--lon", "23.6", "--tz", "Europe/Bucharest",
                 "--year", "2026", *sampling)  # fmt: skip


def _synthesis_sampling() -> list[float]:
    """The paper's design at Cluj: the synthesis's sampling against `sun --year`'s default."""
    from rrs_pin.apps.synthesis_bounds import Sampling

    s = Sampling()
    coarse = _sun_year("--step", repr(s.step), "--day-step", str(s.day_step),
                       "--energy-day-step", str(s.energy_day_step), "--energy-step",
                       repr(s.energy_step), "--grid-step", repr(s.grid_step_deg),
                       "--boundary-rays", str(s.boundary_rays))  # fmt: skip
    fine = _sun_year()
    out = [s.grid_step_deg, coarse["energy_days"]]
    for key, scale in (("tracked_fraction", 1.0), ("peak_motor_torque_Nm", 1.0),
                       ("annual_motor_energy_J", 1.0)):  # fmt: skip
        a, b = coarse[key], fine[key]
        a, b = (max(a), max(b)) if isinstance(a, list) else (a, b)
        out += [a * scale, b * scale, 100.0 * (a / b - 1.0)]
    return out


def _epsilons() -> list[float]:
    from rrs_pin import PAPER_EPSILON, TRACKING_EPSILON

    sun_rate = 2.0 * math.pi / 86400.0  # a tracker's joints turn at the sun's rate [rad/s]
    cut = 1.0 - sun_rate / math.hypot(sun_rate, PAPER_EPSILON)  # Coulomb's w/√(w² + ε²)
    return [PAPER_EPSILON, TRACKING_EPSILON, sun_rate, PAPER_EPSILON, 100.0 * cut]


FIGURES = [
    Figure("Z limits", r"\| `Z_min`, `Z_max` \| ([\d.]+) m, ([\d.]+) m \|", _z_limits, abs_=1e-6),
    Figure(
        "level platform", r"reachable from ([\d.]+) m with real joints", _level_reach, abs_=1e-4
    ),
    Figure("largest section", r"\| Z ≈ ([\d.]+) m, ≈ (\d+) deg²", _largest_section, rel=0.02),
    Figure(
        "Fig. 6 sections",
        r"\| (\d+) / (\d+) deg² \(1° grid\) \|",
        lambda: [_section_area(0.7471), _section_area(0.8161)],
        rel=0.002,
    ),
    Figure("pseudo-ellipse", r"\| ([\d.]+)e-3 / ([\d.]+)e-3 m;", _ellipse, abs_=0.005),
    Figure("peak torques", r"\| ([\d.]+) / ([\d.]+) N·m \(largest leg\) \|", _peak_q, abs_=0.05),
    Figure(
        "law 2 cone",
        r"leaves the 45° cone on (\d+) of its (\d+) samples \(up to ([\d.]+)°\)",
        _cone,
        abs_=0.05,
    ),
    Figure(
        "gravity peak",
        r"gravity alone \| (\d+) N·m \(worst pose",
        lambda: [_stow()["max_peak_torque_gravity_Nm"]],
        abs_=0.5,
    ),
    Figure(
        "survival wind",
        r"\| (\d+) N·m; ([\d.]+) N·m at the best stow \(α = (\d+)°, β = ([\d.]+)°\) \|",
        _stow_figures,
        abs_=0.05,
        rel=0.002,
    ),
    Figure(
        "stow hold",
        r"the stow hold needs ([\d.]+) N·m\)",
        lambda: [_stow()["peak_torque_Nm"]],
        abs_=0.06,
    ),
    Figure(
        "pointing map",
        r"median ([\d.]+)°, max ([\d.]+)°; (\d+) % of the section",
        _pointing_map,
        abs_=0.006,
        rel=0.01,
    ),
    Figure(
        "sun-year drives",
        r"servo-200W \+ planetary-100 on every leg; smallest margin \+([\d.]+) \(gear output RMS, "
        r"leg 1; gear output peak ([\d.]+) N·m, RMS ([\d.]+) N·m\)",
        _sizing,
        abs_=0.006,  # the margin (2 decimals)
        rel=0.002,  # the torques (1 decimal)
    ),
    # forward dynamics under the inverse-model torques: integration errors, to their two digits
    Figure(
        "forward law 2",
        r"max orientation error ([\d.e-]+) rad without friction, ([\d.e-]+) rad with it "
        r"\(target 1e-6\); closure residual ([\d.e-]+) m",
        _forward_law2,
        rel=0.1,
    ),
    Figure(
        "forward law 4",
        r"\| law 4, paper model \| ([\d.e-]+) rad \(no friction\), ([\d.e-]+) rad \(friction\)",
        _forward_law4,
        rel=0.1,
    ),
    # the introduction, the quick start, the command line, the safeguards
    Figure(
        "Newton-Euler vs RNEA",
        r"RNEA, which agree\n  to ([\d.e-]+)\)",
        _newton_euler_vs_rnea,
        upper=True,
    ),
    Figure("Python version", r"Python ≥ ([\d.]+), from", _python_floor, abs_=1e-9),
    Figure(
        "LEO pointing criterion",
        r"pointing error vs ([\d.]+) × beamwidth",
        _constant("rrs_pin.apps.leo:POINTING_FRACTION"),
        abs_=1e-12,
    ),
    Figure(
        "survival speed",
        r"in the survival wind \(([\d.]+) m/s\)",
        _constant("rrs_pin.apps.wind:SURVIVAL.speed"),
        abs_=1e-12,
    ),
    Figure(
        "memory limit",
        r"\(default: (\d+) % of the available memory\)",
        _memory_share,
        abs_=1e-9,
    ),
    # forward dynamics: settings, the loaded chains' engines along law 2
    Figure(
        "engines' accelerations",
        r"random efforts\) \| ([\d.e-]+) relative \| ([\d.e-]+) relative \|",
        _engine_accelerations,
        rel=9.0,  # differences at rounding level: their order of magnitude
    ),
    Figure(
        "constrained law 2, paper URDF",
        r" ([\d.e-]+) rad / ([\d.e-]+) m \|(?=\n\| closure residual of the samples)",
        _constrained_paper_urdf,
        rel=0.1,
    ),
    Figure(
        "constrained closure, paper URDF",
        r" ([\d.e-]+) m \|(?=\n\| largest residual found before a projection)",
        lambda: [_closed_loop("rrs_paper", "constrained")["max_closure_residual_m"]],
        rel=9.0,
    ),
    Figure(
        "drift before a projection",
        r"\(one step's drift\) \| ([\d.e-]+) m \| ([\d.e-]+) m \|",
        _drifts,
        rel=9.0,
    ),
    Figure(
        "reduced engine",
        r"reduced engine: closure residual, orientation error \| ([\d.e-]+) m, ([\d.e-]+) rad \| "
        r"([\d.e-]+) m, ([\d.e-]+) rad \|",
        _reduced_engine,
        rel=(9.0, 0.1, 9.0, 0.1),  # closure residuals to their order of magnitude
    ),
    Figure(
        "lcaba study",
        _wrapped(
            r"its gap to the engine's accelerations is ([\d.e-]+) to ([\d.e-]+) at `μ = 1e-3` "
            r"\((\d+)-(\d+) iterations\), ([\d.e-]+) to ([\d.e-]+) at 1e-6, "
            r"([\d.e-]+) to ([\d.e-]+) at 1e-9 and ([\d.e-]+) to ([\d.e-]+) at 1e-12; "
            r"`constraintDynamics` stays within "
            r"([\d.e-]+) at any `μ ≤ 1e-6`, in (\d+) to (\d+) iterations"
        ),
        _lcaba,
        # rounding-level gaps to their order of magnitude; at μ ≤ 1e-6 lcaba's gap is rounding
        # amplified by 1/μ, also to its order of magnitude (the full suite gave 3.1e-9 where a
        # run of this file alone gives 1.9e-9 at 1e-6); its iteration
        # count at 1e-3 sits at a threshold: they move with the last bits of the computation
        # (run after tests/test_certified.py in the same process: 1.6e-6 instead of 3.2e-6 at
        # 1e-9, 7-8 iterations instead of 7; the cause is not traced), so those to their
        # order of magnitude and ±1 iteration
        rel=(9.0, 9.0, 0.0, 0.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 0.0, 0.0),
        abs_=(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    ),
    Figure(
        "armature",
        r"with a ([\d.e-]+) armature",
        _constant("rrs_pin.core.constrained:_ARMATURE"),
        abs_=1e-24,
    ),
    Figure(
        "law 4 duration",
        r"A single\n([\d.]+) s run",
        lambda: [_paper_law(4).duration],
        abs_=0.05,  # 3π/2 s, to the printed decimal
    ),
    Figure(
        "MuJoCo settings",
        r"RK4, timestep ([\d.e-]+) s, solref \(([\d.e-]+), (\d+)\), solimp\n\(([\d.]+), ([\d.]+), "
        r"([\d.]+), ([\d.]+), (\d+)\), contacts off, and the `full` model with ([\d.]+) kg rods",
        _mujoco_settings,
        abs_=1e-12,
    ),
    Figure(
        "computed-torque demo",
        r"tracking with a (\d+) % heavier dish and ±(\d+) N·m saturation",
        _control_demo,
        abs_=1e-9,
    ),
    # the C export's flag threshold (its accuracy: test_c_export_figures)
    Figure(
        "C flag threshold",
        r"\(flagged at ([\d.e-]+), as everywhere in rrs-pin\)",
        _constant("rrs_pin.core.conditioning:SINGULARITY_RCOND"),
        abs_=1e-15,
    ),
    # design synthesis: its sampling against `sun --year`'s default, the paper's design at Cluj
    Figure(
        "synthesis sampling",
        _wrapped(
            r"\(`--grid-step (\d+)`, (\d+) energy days a year\), so the check is that the same "
            r"numbers come back through the ordinary CLI\. Against `sun --year` at its default "
            r"sampling the objectives differ: for the paper's design at Cluj, coverage ([\d.]+) "
            r"vs ([\d.]+) \(([+−][\d.]+) %\), peak torque ([\d.]+) vs ([\d.]+) N·m \(([+−][\d.]+) "
            r"%\), annual energy (\d+) vs (\d+) J \(([+−][\d.]+) %\)"
        ),
        _synthesis_sampling,
        abs_=(0, 0, 5e-5, 5e-5, 0.05, 0.05, 0.05, 0.05, 0.5, 0.5, 0.05),
    ),
    # your own design: the Coulomb smoothing per application
    Figure(
        "friction smoothing",
        _wrapped(
            r"([\d.e-]+) rad/s along the paper's laws \([^)]*\), ([\d.e-]+) rad/s for tracking "
            r"\([^)]*\), whose joints turn at about ([\d.e-]+) rad/s: ([\d.e-]+) rad/s would cut "
            r"their Coulomb torque by about (\d+) %"
        ),
        _epsilons,
        abs_=(0, 0, 0.5e-5, 0, 5),  # "about": the sun's rate to 1 digit, the cut to 5 %
    ),
    # the two types compared: `rrs-pin compare --json`, its costs from `rrs-pin bench`
    Figure(
        "family designs",
        r"sliders at R = ([\d.]+) m \(stroke \[(\d+), (\d+)\] m\), rods\n  l = ([\d.]+) m, "
        r"platform r = ([\d.]+) m\. Home: sliders at ([\d.]+) m,[^|]*?cranks \(L = ([\d.]+) m\) "
        r"carry the spheres\.[^|]*?u ∈ \[([\d.]+), ([\d.]+)\] m\)\. Home: q = π/(\d), "
        r"Z = ([\d.]+) m\.",
        _family_designs,
        abs_=5e-5,
    ),
    Figure(
        "assembly modes",
        r"in the home working mode \| (\d+) / (\d+) \| (\d+) / (\d+) \| (\d+) / (\d+) \|",
        _compare_modes,
    ),
    Figure(
        "largest family sections",
        r"\| (\d+) deg², ([\d.]+) m \| (\d+) deg², ([\d.]+)-([\d.]+) m \(cone-limited\) \| "
        r"(\d+) deg², ([\d.]+) m \|",
        _compare_sections,
        abs_=0.0006,
    ),
    Figure(
        "singularity-free tilt",
        r"around home \| ([\d.]+)° \(type (\d)\) \| ([\d.]+)° \(type (\d)\) \| "
        r"([\d.]+)° \(type (\d)\) \|",
        _compare_margins,
        abs_=0.06,
    ),
    Figure(
        "comparable laws",
        r"Z, amplitude \| ([\d.]+) m, ([\d.]+)° \| ([\d.]+) m, ([\d.]+)° \| ([\d.]+) m, "
        r"([\d.]+)° \|",
        _compare_laws,
        abs_=0.06,  # the degrees (1 decimal); the heights to the printed mm
    ),
    Figure(
        "family peak efforts",
        r"\(friction included\) \| ([\d.]+) N·m \| ([\d.]+) N \| ([\d.]+) N·m \|",
        lambda: _compare("peak_effort"),
        abs_=0.06,
    ),
    Figure(
        "3-RSP level singularity",
        r"\(q = π/2\), ([\d.]+) m above home",
        _rsp_level_singularity,
        abs_=5e-5,
    ),
    # one run of the costs (RNEA units, a shared machine): an order of magnitude
    Figure(
        "family DGM units",
        r"eq\. 8 \+ pose from the points, ([\d.]+) RNEA units \| the same, ([\d.]+) units \| "
        r"eq\. 8 \+ eq\. 9 explicit, ([\d.]+) units \|",
        lambda: _family_units("dgm"),
        rel=9.0,
    ),
    Figure(
        "family IGM units",
        r"\| IGM cost \| ([\d.]+) units \| ([\d.]+) units \| (\d+) units \(Newton",
        lambda: _family_units("igm"),
        rel=9.0,
    ),
    # timings: an order of magnitude (the quick benchmark on a shared machine)
    Figure(
        "generic ID units",
        r"\| (\d+) units/sample \(quiet machine",
        _bench_core("id_generic_units_per_sample"),
        rel=9.0,
    ),
    Figure(
        "forward rhs units",
        r"for the `ReducedEngine` of a loaded chain\) \| (\d+) units and (\d+) in the same run",
        lambda: _bench_core("forward_rhs_units")() + _bench_core("forward_rhs_units_generic")(),
        rel=9.0,
    ),
    Figure(
        "generic IGM rates",
        r"\| ([\d.]+)e4, ([\d.]+)e4 and ([\d.]+)e4 poses/s in one run",
        lambda: [
            _bench_core(key)()[0] / 1e4
            for key in (
                "igm_generic_poses_per_s",
                "igm_generic_path_poses_per_s",
                "igm_generic_grid_poses_per_s",
            )
        ],
        rel=9.0,
    ),
    Figure(
        "constrained rhs units",
        r"on the design's full URDF, rods with mass\) \| ([\d.]+) units",
        _bench_core("forward_rhs_units_constrained"),
        rel=9.0,
    ),
    # the constrained engine's closed loop on the CAD robot: integration errors to two digits,
    # the projected closure residual to its order of magnitude
    Figure(
        "constrained law 2",
        r"max orientation / Z error \| ([\d.e-]+) rad / ([\d.e-]+) m \|",
        lambda: _constrained_law2()[:2],
        rel=0.1,
    ),
    Figure(
        "constrained law 2 closure",
        r"closure residual of the samples, with projection \| ([\d.e-]+) m \|",
        lambda: _constrained_law2()[2:3],
        rel=9.0,
    ),
]


def _within(printed: float, fresh: float, fig: Figure, k: int) -> bool:
    rel = fig.rel[k] if isinstance(fig.rel, tuple) else fig.rel
    abs_ = fig.abs_[k] if isinstance(fig.abs_, tuple) else fig.abs_
    if fig.upper:
        return fresh <= printed
    if rel >= 1.0:  # an order of magnitude (timings, residuals at rounding level)
        return fresh / (1 + rel) <= printed <= fresh * (1 + rel)
    return abs(printed - fresh) <= max(abs_, rel * abs(fresh))


@pytest.mark.parametrize("fig", FIGURES, ids=lambda f: f.name)
def test_readme_figure(fig):
    match = re.search(fig.pattern, README)
    assert match, f"{fig.name}: the README no longer says {fig.pattern!r}"
    printed = [float(g.replace("−", "-")) for g in match.groups()]
    fresh = fig.compute()
    assert len(fresh) == len(printed)
    bad = [
        (p, f)
        for k, (p, f) in enumerate(zip(printed, fresh, strict=True))
        if not _within(p, f, fig, k)
    ]
    assert bad == [], f"{fig.name}: README (printed, fresh) = {bad}"


def test_identification_figures(ident_experiment):
    """The synthetic experiment's fit (the session's run, shared with test_identification)."""
    res = ident_experiment["result"]
    rms = float(np.sqrt(np.mean((res.tau - res.tau_fit) ** 2)))
    rms_nominal = float(np.sqrt(np.mean((res.tau - res.tau_nominal) ** 2)))
    residual = re.search(r"RMS torque residual on the record \| ([\d.]+) N·m", README)
    nominal = re.search(
        r"nominal model's RMS torque error on the same record is ([\d.]+) N·m", README
    )
    assert residual and nominal
    assert float(residual.group(1)) == pytest.approx(rms, abs=0.0006)
    assert float(nominal.group(1)) == pytest.approx(rms_nominal, abs=0.006)
    cond = re.search(r"\| (\d+) at the best random start, (\d+) after optimisation \|", README)
    assert cond
    ex = ident_experiment["excitation"]
    assert float(cond.group(1)) == pytest.approx(ex.condition_initial, abs=0.6)
    assert float(cond.group(2)) == pytest.approx(ex.condition, abs=0.6)


C_EXPORT = _wrapped(
    r"Largest differences over the three: IGM ([\d.e-]+) rad, DGM ([\d.e-]+), A and B ([\d.e-]+), "
    r"flags ([\d.e-]+); efforts ([\d.e-]+) N·m of (\d+) N·m \(3-RRS\), ([\d.e-]+) N of (\d+) N "
    r"\(3-PRS\) and ([\d.e-]+) N·m of (\d+) N·m \(3-RSP\)"
)


def test_c_export_figures(c_exports):
    """C - Python on the poses of tests/test_export_c.py (the session's compiled exports):
    differences at machine precision to their order of magnitude (they depend on the compiler
    and the CPU), the largest efforts to their printed digits."""
    from .test_export_c import (
        FAMILIES,
        dgm_difference,
        effort_difference,
        igm_difference,
        matrix_and_flag_differences,
    )

    match = re.search(C_EXPORT, README)
    assert match, f"the README no longer says {C_EXPORT!r}"
    printed = [float(g) for g in match.groups()]
    exports = [c_exports(name) for name in FAMILIES]
    matrices = [matrix_and_flag_differences(ex) for ex in exports]
    fresh_diffs = [
        max(igm_difference(ex) for ex in exports),
        max(dgm_difference(ex) for ex in exports),
        max(max(m["A"], m["B"]) for m in matrices),
        max(v for m in matrices for k, v in m.items() if k not in ("A", "B")),
    ]
    efforts = [effort_difference(ex) for ex in exports]
    for p, f in zip(printed[:4], fresh_diffs, strict=True):
        assert f / 10 <= p <= f * 10, (printed[:4], fresh_diffs)
    for k, (worst, scale) in enumerate(efforts):
        assert worst / 10 <= printed[4 + 2 * k] <= worst * 10, (FAMILIES[k], worst)
        assert printed[5 + 2 * k] == pytest.approx(scale, abs=0.5), (FAMILIES[k], scale)


# ----------------------------------------------------------------------------- coverage
NUMBER = re.compile(r"(?<![\w.])[-−+]?\d+(?:\.\d+)?(?:e[-−+]?\d+)?")
#: names, not figures: mechanisms, the paper's equations, figures and sections, laws, types
LABEL = re.compile(
    r"\b3-(?:RRS|PRS|RSP|DOF)\b|\b(?:eqs?|Figs?)\. \(?\d+\)?(?:-\d+)?|§\d+(?:\.\d+)*"
    r"|\b(?:law|k =) \d\b|\btype[- ]\d(?:/\d)?\b|\d-core|det [AB] = 0"
)

#: sections other tests own (their figures are checked there, or not yet)
ELSEWHERE = {
    "Benchmarks": "one run's timings, edited with tests/test_bench_core.py",
    "Identification and calibration (a model twin of your hardware)": (
        "the synthetic experiment, test_identification_figures and tests/test_identification.py"
    ),
}

#: per README section ("" is the introduction): the numbers that are not figures ("inputs":
#: options the figures are computed with, labels, other sources' values), figures another test
#: bounds ("not_checked_here"), and the few one-off measurements no command reproduces
#: ("unchecked", each with its reason)
CHECKED = {
    "Results compared with the paper": {
        # labels and the paper's own values (its column), not rrs-pin figures
        "inputs": "74 82 74.71 81.61 9.97e-3 9.78e-3 1 9 19 1000 0 45 6 7 8 2 4".split(),
        # rrs-pin figures of this section that this file does not recompute
        "not_checked_here": ["2e-14", "1e-9"],  # eq. (19) vs closure: tests/test_geometry.py
    },
    "Drive sizing: loads, wind, stiffness, motors (beyond the paper)": {
        # the inputs of the figures (site, wind, drives, grids) and the sources' numbers
        "inputs": "1991 1 4 7.4 100 1e-8 4 0.85 0.6 44.1 16 1.5e4 20 0.4 46.77 23.6".split()
        + "1993 01 7.6".split(),  # Andrew PR-20-01 (1993), EN 1991-1-4 Table 7.6
        # accuracies of tests/test_statics.py and tests/test_stiffness.py (bounds checked there)
        "not_checked_here": ["3.6e-10", "238", "1e-10", "0.03", "0.37", "8", "34"]
        # the windy sizing's margin: tests/test_guides.py::test_tracker_designer_guide runs it
        + ["+0.058"],
        # the CAD robot's sun-year sizing: one run of 5 min (too long for the suite; the CAD
        # sizing itself is tested on short duties in tests/test_sizing_any_mechanism.py), its
        # time and the closed forms' beside it (200: the catalogue entry servo-200W)
        "unchecked": "45 +0.726 2 4024 15317 5 20 3 15 11.7 +0.623 200".split(),
    },
    "Quick start": {
        "unchecked": ["54", "44", "5"],  # the reproduction's time in one run: a timing
    },
    "Command line": {
        "not_checked_here": ["2"],  # the exit status of bad input: tests/test_cli_errors.py
    },
    "Never silently wrong, never destructive": {
        # one measurement of a scan's peak memory; tests/test_memory.py checks that the peak
        # does not grow with the grid
        "unchecked": ["6.9e7", "0.4"],
    },
    "Forward dynamics (beyond the paper)": {
        # tolerances, gains, durations, sample and state counts, segments; the μ of the study
        "inputs": "1e-10 400 40 1 0.3 0.5 201 41 4 1e-3 1e-6 1e-9 1e-12".split(),
        "not_checked_here": [
            "2.7e-10",  # tests/test_forward.py::test_reduced_and_constrained_agree_on_full_model
            "7e-10",  # (the same, with friction; bound 1e-8)
            "4.2e-10",  # tests/test_forward.py::test_energy_conserved_free_motion (bound 1e-8)
            "1.7e-8",  # tests/test_mjcf.py::test_cross_check_law_2_first_half_second (1e-6)
            "2.6e-4",  # tests/test_cli_simulate.py, the whole law against MuJoCo (bound 1e-3)
            # the engine's rule: test_regularised_path_equals_the_dense_kkt_solve
            "1e-11",
        ],
        "unchecked": [
            "2e-7",  # the refinement's gap on rsp_paper.urdf, measured once (core/constrained.py)
            # the runs without projection: four more law-2 runs (about 8 s) through a private
            # torque helper; test_projection_is_what_keeps_the_closures shows what they show
            "6.0e-11",
            "1.5e-12",
            "4.5e-11",
            "2.0e-12",
            "+10",  # law 4's linearised eigenvalues: a one-off analysis (as in test_forward.py)
        ],
    },
    "Any closed chain from files": {
        # crank 1, law 2, 1000 poses, the 3d/6d constraint types, the delta's 3 idle spins
        "inputs": "1 0.42 2 1000 3 6".split(),
        # tolerances of the tests they name: tests/test_chain.py (rrs_paper), test_fourbar.py,
        # test_cad_robot.py (MuJoCo: bound 1e-6; the round trip), tests/test_gepetto_*.py
        "not_checked_here": "1e-9 2.5e-8 1e-12 1e-7 1e-4".split(),
    },
    "C export for a controller": {
        "inputs": ["0"],  # the value of RRSPIN_OK
        # tests/test_export_c.py::test_efforts_satisfy_the_power_balance (relative 1e-13)
        "not_checked_here": ["1e-13"],
        # one run of `bench --only export_c`: timings of a loaded machine (load average 9 on 2)
        "unchecked": "9 2 415 120 6.8 2.2 5.2".split(),
    },
    "The two types compared (paper eq. 1-18)": {
        # the 20 triplets of 6 coordinates, the 9 unknowns of the 3-RSP's Newton, the 2° grid
        "inputs": ["20", "9", "2"],
        # tests/test_families_geometry.py (1000 poses, 1e-9), tests/test_families_dynamics.py
        "not_checked_here": ["1000", "1e-9", "1e-8"],
    },
    "Your own design": {
        "inputs": ["120"],  # the symmetric layout the design requires
    },
}


def _sections(text: str) -> dict[str, str]:
    """README sections by title ("" for the introduction), code and inline code removed."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    chunks = text.split("\n## ")
    out = {"": chunks[0]}
    for chunk in chunks[1:]:
        title, _, body = chunk.partition("\n")
        out[title] = body
    return {t: LABEL.sub(" ", re.sub(r"`[^`]*`", "", body)) for t, body in out.items()}


def test_sections_are_covered():
    """Every number outside the sections of ELSEWHERE is a figure read above, or one that a
    section's entry in CHECKED declares (an input, a bound of another test, a one-off)."""
    text = README
    for pattern in [fig.pattern for fig in FIGURES] + [C_EXPORT]:  # blank what is read
        match = re.search(pattern, text)
        if match:
            text = text[: match.start()] + " " * (match.end() - match.start()) + text[match.end() :]
    sections = _sections(text)
    assert set(ELSEWHERE) <= set(sections) and set(CHECKED) <= set(sections)
    for title, section in sections.items():
        if title in ELSEWHERE:
            continue
        spec = CHECKED.get(title, {})
        declared = set(spec.get("inputs", ())) | set(spec.get("not_checked_here", ()))
        declared |= set(spec.get("unchecked", ()))
        loose = set(NUMBER.findall(section)) - declared
        assert loose == set(), (
            f"{title or 'introduction'}: numbers no figure checks: {sorted(loose)}"
        )
