"""The three guides work as written: every command parses, and each guide's commands run in
order, in short form (tests/cli_short.py), in one folder, and do what the guide says."""

from __future__ import annotations

import importlib.util
import json
import re
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest

from rrs_pin.cli import build_parser
from rrs_pin.core.loops import load_loops

from .cli_short import Session, bash_blocks, commands

ROOT = Path(__file__).resolve().parents[1]
GUIDES = ROOT / "docs" / "guides"
README = (ROOT / "README.md").read_text()
PAGES = sorted(GUIDES.glob("*.md"))


def test_there_are_three_guides():
    assert {p.stem for p in PAGES} == {"tracker-designer", "own-robot", "identification"}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.stem)
def test_guide_commands_parse(page):
    lines = commands(page.read_text())
    assert len(lines) >= 5
    for line in lines:
        build_parser().parse_args(shlex.split(line)[1:])


def test_tracker_designer_guide(tmp_path):
    text = (GUIDES / "tracker-designer.md").read_text()
    session = Session(tmp_path)
    ran = [line for block in bash_blocks(text) for line in session.script(block)]
    assert len(ran) == len(commands(text))
    for name in ("sun_day", "sun_year", "stow.png", "budget.png", "drives.png"):
        assert (tmp_path / name).exists(), name
    optimised = json.loads(session.outputs[next(c for c in ran if "--optimise" in c)])
    assert {"surface_azimuth", "surface_tilt"} <= set(optimised["mount_deg"])
    # the guide: with wind and the survival hold, the stated pair holds the ~132 N·m stow hold
    windy = json.loads(session.outputs[next(c for c in ran if "--survival" in c)])
    pair = re.search(r"the\s+([\w-]+) \+ ([\w-]+)\s+pair still holds it", text)
    chosen = windy["chosen"]
    assert pair is not None and (chosen["motor"], chosen["gear"]) == pair.groups()
    stated = float(re.search(r"needs\s+about\s+(\d+)\s+N·m", text).group(1))
    assert windy["survival_stow"]["peak_torque_Nm"] == pytest.approx(stated, rel=0.05)
    margin = float(re.search(r"tightest\s+margin\s+\(([+\d.]+)\)", text).group(1))
    assert min(leg["min_margin"] for leg in chosen["legs"]) == pytest.approx(margin, abs=0.005)
    stow = json.loads(session.outputs[next(c for c in ran if c.startswith("rrs-pin stow"))])
    assert stow["peak_torque_Nm"] < stow["max_peak_torque_wind_Nm"]


def test_own_robot_guide(tmp_path, capsys):
    text = (GUIDES / "own-robot.md").read_text()
    # the loop file of step 1 is a valid loop file (its robot is the reader's own)
    spec = load_loops(text.split("```yaml\n", 1)[1].split("```", 1)[0])
    assert len(spec.closures) == 3 and spec.actuated == ("B1", "B2", "B3")
    # the commands on a robot of one's own: the CAD export with its loop file beside it
    shutil.copy(ROOT / "models" / "urdf" / "rrs_cad.urdf", tmp_path / "robot.urdf")
    shutil.copy(ROOT / "models" / "urdf" / "rrs_cad.yaml", tmp_path / "robot.yaml")
    session = Session(tmp_path)
    ran = [line for block in bash_blocks(text) for line in session.script(block)]
    assert len(ran) == len(commands(text))
    dgm = session.outputs[ran[0]]
    assert "closure residual" in dgm
    residual = float(re.search(r"closure residual \[m\] = (\S+)", dgm).group(1))
    assert residual < 1e-10
    igm = json.loads(session.outputs[next(c for c in ran if " igm " in c)])
    assert set(igm["actuated"]) == {"B1", "B2", "B3"}
    assert "<html" in (tmp_path / "law2.html").read_text().lower()
    # the Python of step 4 runs as printed, in the robot's folder
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    namespace: dict = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path)
        exec(compile(code, "own-robot.md", "exec"), namespace)
    assert namespace["sol"].residual < 1e-10
    assert namespace["G"].shape[1] == 3  # three actuated joints: v = G q̇_a


def _simulated_hardware():
    spec = importlib.util.spec_from_file_location(
        "simulated_hardware", ROOT / "examples" / "simulated_hardware.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_identification_guide(tmp_path, ident_experiment):
    """The "try it without hardware" block first (it makes the records), then every other
    command of the page; the fits recover the simulated mechanism. The trajectory is one that
    ``excite``'s optimiser designed (10 periods of 5 s: the session's, shared with
    tests/test_identification.py, instead of a second optimisation);
    tests/test_docs.py runs the ``excite`` command itself (short form).

    Then ``--design calib.json`` is checked to run on the calibrated lengths, and a JSON that
    is not a calibration result, or a ``--design`` beside ``--identified`` that is not the
    model's own, to be one error."""
    text = (GUIDES / "identification.md").read_text()
    blocks = bash_blocks(text)
    assert "rrs-pin excite --out traj.csv" in blocks[-1]
    (tmp_path / "traj.csv").write_text(ident_experiment["excitation"].to_csv(200.0))
    session = Session(tmp_path)
    for block in [blocks[-1], *blocks[:-1]]:
        lines = [line for line in block.splitlines() if not line.startswith("rrs-pin excite")]
        session.script("\n".join(lines))
    hardware = _simulated_hardware()
    truth, offsets = hardware.true_design(), hardware.OFFSETS
    calib = json.loads((tmp_path / "calib.json").read_text())
    params = {p["name"]: p for p in calib["parameters"]}
    z = [
        (params[n]["value"] - v) / params[n]["std"]
        for n, v in [("L", truth.L), ("l", truth.l), ("r", truth.r)]
        + [(f"dq{i + 1}", offsets[i]) for i in range(3)]
    ]
    assert np.max(np.abs(z)) < 4.0  # 6 z-scores: false-failure rate 6 × 6e-5
    ident = json.loads((tmp_path / "ident.json").read_text())
    assert ident["design"]["L"] == params["L"]["value"]  # identified on the calibrated design
    fit = ident["fit"]
    assert 0.7 * hardware.SIGMA_TAU < fit["rms_residual_total_Nm"] < 1.5 * hardware.SIGMA_TAU
    assert fit["rms_nominal_error_total_Nm"] > 10 * hardware.SIGMA_TAU  # the fit did something
    # the README's figure: on the calibrated geometry the physical projection moves nothing by
    # more than 1 σ, at a distance of
    claim = re.search(r"Identified on the calibrated geometry, the projection moves nothing by "
                      r"more than 1σ \(χ² = ([\d.]+)\)", " ".join(README.split()))  # fmt: skip
    assert claim, "README: the calibrated identification's projection"
    assert fit["physical"]["moved_sigma"] == {}
    assert fit["physical"]["chi2"] == pytest.approx(float(claim[1]), abs=0.05)
    assert (tmp_path / "k4.csv").exists() and (tmp_path / "sim_id.csv").exists()
    # --design calib.json: the calibrated lengths, every other field the paper's
    status, out, _ = session.run("rrs-pin --design calib.json igm 0 0 0.85 --json")
    assert status == 0
    from rrs_pin import Design, igm

    calibrated = Design.paper().replace(
        L=params["L"]["value"], l=params["l"]["value"], r=params["r"]["value"]
    )
    assert np.allclose(json.loads(out)["q"], igm(calibrated, 0.0, 0.0, 0.85).q, atol=1e-12)
    assert not np.allclose(json.loads(out)["q"], igm(Design.paper(), 0.0, 0.0, 0.85).q)
    (tmp_path / "other.json").write_text('{"a": 1}')
    status, _, err = session.run("rrs-pin --design other.json igm 0 0 0.85")
    assert status == 2 and "not a calibration result of rrs-pin calibrate" in err
    (tmp_path / "bad.json").write_text("{")
    status, _, err = session.run("rrs-pin --design bad.json igm 0 0 0.85")
    assert status == 2 and "not valid JSON" in err
    (tmp_path / "true.toml").write_text("L = 0.41\n")
    status, _, err = session.run(
        "rrs-pin --design true.toml --identified ident.json dynamics --law 2 --json"
    )
    assert status == 2 and "is not the design ident.json was identified on" in err
