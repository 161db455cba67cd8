"""The README's figures cannot go stale: each is read out of the README text and compared with a
fresh computation by the command (or the library call) that produces it.

A figure is a regular expression over README.md whose groups are the printed numbers, and a
function that recomputes them. The README must still contain the expression (editing a number
without the test, or the test without the number, fails), and every number must agree within
the tolerance of the figure: tight for deterministic results, an order of magnitude for the
timings of ``rrs-pin bench`` (a shared, loaded machine). ``test_sections_are_covered`` fails
on any number in a checked section that no figure reads and that is not one of the section's
declared inputs (the options the figures are computed with).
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


@dataclass(frozen=True)
class Figure:
    """``pattern``'s groups, in order, against ``compute()``, within ``rel`` or ``abs_``."""

    name: str
    pattern: str
    compute: Callable[[], list[float]]
    rel: float = 0.0
    abs_: float = 0.0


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


def _within(printed: float, fresh: float, fig: Figure) -> bool:
    if fig.rel >= 1.0:  # an order of magnitude (timings)
        return fresh / (1 + fig.rel) <= printed <= fresh * (1 + fig.rel)
    return abs(printed - fresh) <= max(fig.abs_, fig.rel * abs(fresh))


@pytest.mark.parametrize("fig", FIGURES, ids=lambda f: f.name)
def test_readme_figure(fig):
    match = re.search(fig.pattern, README)
    assert match, f"{fig.name}: the README no longer says {fig.pattern!r}"
    printed = [float(g) for g in match.groups()]
    fresh = fig.compute()
    assert len(fresh) == len(printed)
    bad = [(p, f) for p, f in zip(printed, fresh, strict=True) if not _within(p, f, fig)]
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


# ----------------------------------------------------------------------------- coverage
NUMBER = re.compile(r"(?<![\w.])[-−+]?\d+(?:\.\d+)?(?:e[-−+]?\d+)?")

#: README sections whose every number is a checked figure or a declared input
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
    },
}


def test_sections_are_covered():
    text = README
    for fig in FIGURES:  # blank out what the figures read
        match = re.search(fig.pattern, text)
        if match:
            text = text[: match.start()] + " " * (match.end() - match.start()) + text[match.end() :]
    for title, spec in CHECKED.items():
        section = re.sub(r"`[^`]*`", "", text.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0])
        loose = set(NUMBER.findall(section)) - set(spec["inputs"]) - set(spec["not_checked_here"])
        assert loose == set(), f"{title}: numbers no figure checks: {sorted(loose)}"
