"""The README stays true: the quick start is what CI runs, documented commands parse."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from rrs_pin.cli import build_parser

from .cli_short import Session
from .test_leo import ISS_TLE

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _quick_start() -> list[str]:
    block = README.split("## Quick start", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    return [line for line in block.strip().splitlines() if line.strip()]


def test_quick_start_is_two_commands_that_ci_runs():
    lines = _quick_start()
    assert len(lines) == 2
    install, tests = lines
    assert "rrs-pin reproduce" in install and "pytest" in tests
    ci = (ROOT / ".ci" / "run").read_text()
    install_part = install.split(" && .venv/bin/rrs-pin reproduce")[0]
    assert install_part in ci, "the README's install differs from .ci/run"
    assert tests in ci, "the README's test command differs from .ci/run"


COMMANDS = re.findall(r"`(rrs-pin [^`]+)`", README)


@pytest.mark.parametrize("command", COMMANDS)
def test_documented_commands_parse(command):
    build_parser().parse_args(shlex.split(command)[1:])


def test_there_are_documented_commands():
    assert len(COMMANDS) >= 12


def test_python_api_example_runs(monkeypatch, capsys):
    code = README.split("## Python API", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    peaks = [float(x) for x in capsys.readouterr().out.split("]")[0].strip("[ ").split()]
    assert len(peaks) == 3 and min(peaks) > 0  # peak |Q_im| is printed, not a signed maximum
    assert namespace["closed"].residual < 1e-10


TABLE = README.split("## Command line", 1)[1].split("\n## ", 1)[0]
TABLE_COMMANDS = [
    command
    for row in TABLE.splitlines()
    if row.startswith("| `rrs-pin")
    for command in re.findall(r"`(rrs-pin [^`]+)`", row.split(" | ")[0])
]
#: table commands another test runs (in the same short form), and the call it makes
RUN_ELSEWHERE = {
    "rrs-pin reproduce --out results": ("tests/test_report.py", '"reproduce", "--quick"'),
    "rrs-pin synthesize --lat 46.77 --lon 23.6 --tz Europe/Bucharest --out synth --pop 24 "
    "--gens 10 --json": ("tests/test_cli_synthesize.py", '"synthesize", *SITE'),
    "rrs-pin explore": ("tests/test_readme.py", "rrs-pin explore --html explore.html"),  # a server
    # in full: the README's comparison table is its output
    "rrs-pin compare --json": ("tests/test_readme_figures.py", '_json("compare")'),
}


def test_command_table_runs_in_short_form(tmp_path, ident_experiment):
    """Every command of the README's table, in the table's order, in one folder, in short form
    (tests/cli_short.py). The records identify and calibrate read are written first, by
    examples/simulated_hardware.py along the session's exciting trajectory."""
    assert len(TABLE_COMMANDS) >= 40
    for command, (test_file, call) in RUN_ELSEWHERE.items():
        assert command in TABLE_COMMANDS, command
        assert call in (ROOT / test_file).read_text(), (test_file, call)
    (tmp_path / "traj.csv").write_text(ident_experiment["excitation"].to_csv(200.0))
    (tmp_path / "iss.tle").write_text(ISS_TLE)  # the README's leo row reads it
    session = Session(tmp_path)
    session.script("python examples/simulated_hardware.py --trajectory traj.csv --out .")
    failed = []
    errs = {}
    for command in TABLE_COMMANDS:
        if command in RUN_ELSEWHERE:
            continue
        status, _, err = session.run(command)
        errs[command] = err
        if status != 0:
            failed.append((command, err.strip().splitlines()[-1:]))
    assert failed == []
    # The README's figures of this identification on the nominal (uncalibrated) geometry:
    # the unconstrained c_R and the distance of the physical projection the warning gives
    err = next(e for c, e in errs.items() if c.startswith("rrs-pin identify --data meas.csv"))
    said = re.search(r"c_R = (-?[\d.]+) ± ([\d.]+) is negative.*χ² = ([\d.]+)", err)
    assert said, err
    flat = " ".join(README.split())
    claim = re.search(r"c_R comes out at −([\d.]+) ± ([\d.]+) N·m·s/rad and the projection "
                      r"moves it by ([\d.]+)σ \(χ² = ([\d.]+)\)", flat)  # fmt: skip
    assert claim, "README: the uncalibrated identification figures"
    assert float(said[1]) == pytest.approx(-float(claim[1]), rel=0.01)
    assert float(said[2]) == pytest.approx(float(claim[2]), rel=0.02)
    assert float(said[3]) == pytest.approx(float(claim[4]), abs=0.5)
    moved = json.loads((tmp_path / "ident.json").read_text())["fit"]["physical"]["moved_sigma"]
    assert moved["c_R"] == pytest.approx(float(claim[3]), abs=0.05)
    for name in ("k2.csv", "sim.csv", "law2.html", "explore.html", "ident.json", "calib.json",
                 "cad.csv", "cad.html", "rrs.xml", "prs.html", "law4.gif", "day.csv"):  # fmt: skip
        assert (tmp_path / name).stat().st_size > 0, name
