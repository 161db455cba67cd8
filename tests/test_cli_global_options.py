"""A global option is never silently ignored: a command either uses it or refuses it."""

from __future__ import annotations

import json

import pytest

from rrs_pin.cli import main

CAD = "models/urdf/rrs_cad.urdf"
PAPER = "models/urdf/rrs_paper.urdf"


@pytest.fixture(autouse=True)
def _repo_root(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


@pytest.mark.parametrize(
    "argv",
    [
        # statics, wind, budget, size, sun, satellite, excite and identify run on any mechanism
        # (tests/test_sizing_any_mechanism.py, tests/test_tracking_any_mechanism.py,
        # tests/test_identify_any.py)
        ["calibrate", "--data", "x.csv", "--out", "x.json"],
        ["urdf", "--out", "x.urdf"],
    ],
)
@pytest.mark.parametrize("option", [["--robot", CAD], ["--mechanism", "3prs"]])
def test_closed_form_commands_refuse_a_robot_that_is_not_a_symmetric_3rrs(
    argv, option, capsys, tmp_path
):
    argv = [a if a not in ("x.csv", "x.json", "x.urdf") else str(tmp_path / a) for a in argv]
    assert main([*option, *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    assert "3-RRS closed forms" in err, err
    assert not any(tmp_path.iterdir())  # nothing written


def test_a_robot_that_is_the_symmetric_3rrs_feeds_the_closed_forms(capsys):
    assert main(["statics", "0.1", "0", "0.85", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(["--robot", PAPER, "statics", "0.1", "0", "0.85", "--json"]) == 0
    robot = json.loads(capsys.readouterr().out)
    assert plain == robot


@pytest.mark.parametrize(
    "argv",
    [
        ["statics", "0.1", "0", "0.85"],
        ["budget", "--target", "0.4"],
        ["igm", "0", "0", "0.85"],
    ],
)
def test_identified_is_refused_where_it_is_not_used(argv, capsys, tmp_path):
    bogus = tmp_path / "ident.json"
    bogus.write_text("{}")
    assert main(["--identified", str(bogus), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {argv[0]} does not take --identified"), err


@pytest.mark.parametrize(
    ("option", "argv"),
    [
        (["--robot", CAD], ["bench", "--only", "startup"]),
        (["--mechanism", "3rsp"], ["compare", "--quick"]),
        (["--design", "x.toml"], ["synthesize", "--lat", "46", "--lon", "23", "--out", "d"]),
    ],
)
def test_commands_without_a_mechanism_refuse_the_mechanism_options(option, argv, capsys):
    assert main([*option, *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {argv[0]} does not take --"), err
