"""The promises hold on the new surface (issue 22): validated models, no hang, no loss, no
silent failure. One test (or a few) per class, each with its input written here."""

from __future__ import annotations

import json
import os
import sys
import threading
from pathlib import Path

import pytest

from rrs_pin.cli import main
from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.exceptions import (
    ExportRefused,
    NonPhysicalModel,
    RrsPinError,
    UnreadableInput,
)
from rrs_pin.core.inputs import read_input_text

# A planar four-bar: crank (actuated), coupler, rocker; one 3-D closure at the tips.
FOURBAR = """<?xml version="1.0"?>
<robot name="fourbar">
  <link name="ground"/>
  <link name="crank"><inertial><origin xyz="0.05 0 0" rpy="0 0 0"/><mass value="0.2"/>
    <inertia ixx="6.4e-06" ixy="0" ixz="0" iyy="1.7e-4" iyz="0" izz="1.7e-4"/></inertial></link>
  <link name="coupler"><inertial><origin xyz="0.125 0 0" rpy="0 0 0"/><mass value="0.3"/>
    <inertia ixx="9.6e-06" ixy="0" ixz="0" iyy="1.6e-3" iyz="0" izz="1.6e-3"/></inertial></link>
  <link name="rocker"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="0.25"/>
    <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8.3e-4" iyz="0" izz="8.3e-4"/></inertial></link>
  <link name="coupler_tip"/>
  <link name="rocker_tip"/>
  <joint name="crank_joint" type="revolute"><parent link="ground"/><child link="crank"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-20" upper="20" effort="100" velocity="100"/></joint>
  <joint name="coupler_joint" type="revolute"><parent link="crank"/><child link="coupler"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-20" upper="20" effort="100" velocity="100"/></joint>
  <joint name="coupler_tip_joint" type="fixed"><parent link="coupler"/>
    <child link="coupler_tip"/><origin xyz="0.25 0 0" rpy="0 0 0"/></joint>
  <joint name="rocker_joint" type="revolute"><parent link="ground"/><child link="rocker"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-20" upper="20" effort="100" velocity="100"/></joint>
  <joint name="rocker_tip_joint" type="fixed"><parent link="rocker"/>
    <child link="rocker_tip"/><origin xyz="0.2 0 0" rpy="0 0 0"/></joint>
</robot>
"""
FOURBAR_LOOPS = """closed_loop: [['coupler_tip', 'rocker_tip']]
type: ['3d']
name_mot: ['crank_joint']
end_effector: 'coupler_tip'
main_coordinates: ['rocker_joint']
gravity: [0.0, -9.81, 0.0]
home: {'coupler_joint': 0.895664793857865, 'rocker_joint': 1.7913295877157298}
"""

COUPLER_MASS = '<mass value="0.3"/>'
COUPLER_INERTIA = 'ixx="9.6e-06" ixy="0" ixz="0" iyy="1.6e-3" iyz="0" izz="1.6e-3"'
CRANK_AXIS = '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
CRANK_LIMIT = '<limit lower="-20" upper="20" effort="100" velocity="100"/></joint>\n  <joint name="coupler_joint"'  # noqa: E501


def _one_error(capfd: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    """Run the CLI: exit status 2, one line ``error: ...`` on the process's stderr (fd 2)."""
    assert main(argv) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert "Traceback" not in err[0]
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]


def _robot(tmp_path: Path, text: str, name: str = "robot") -> Path:
    p = tmp_path / f"{name}.urdf"
    p.write_text(text)
    (tmp_path / f"{name}.yaml").write_text(FOURBAR_LOOPS)
    return p


# ------------------------------------------------------------ class 1: non-physical models
def test_the_reference_fourbar_loads() -> None:
    chain = ClosedChainModel.from_urdf(FOURBAR, FOURBAR_LOOPS)
    assert chain.model.nq == 3


@pytest.mark.parametrize(
    ("old", "new", "needles"),
    [
        (COUPLER_MASS, '<mass value="-9.1"/>', ("'coupler'", "negative mass", "-9.1")),
        (COUPLER_MASS, '<mass value="nan"/>', ("'coupler'", "not finite", "nan")),
        (COUPLER_MASS, '<mass value="inf"/>', ("'coupler'", "not finite", "inf")),
        (COUPLER_MASS, '<mass value="1e30"/>', ("'coupler'", "mass above", "1e+30")),
        (COUPLER_MASS, '<mass value="heavy"/>', ("'coupler'", "not a number", "heavy")),
        (
            COUPLER_INERTIA,
            'ixx="-9.6e-06" ixy="0" ixz="0" iyy="1.6e-3" iyz="0" izz="1.6e-3"',
            ("'coupler'", "not positive semi-definite", "-9.6e-06"),
        ),
        (
            COUPLER_INERTIA,
            'ixx="9.6e-06" ixy="0" ixz="0" iyy="1.6e-3" iyz="0" izz="1.6e-1"',
            ("'coupler'", "triangle inequality", "0.16"),
        ),
        (
            COUPLER_INERTIA,
            'ixx="9.6e-06" ixy="0" ixz="0" iyy="1.6e-3" iyz="0" izz="nan"',
            ("'coupler'", "izz", "nan"),
        ),
        (
            CRANK_AXIS,
            '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 0"/>',
            ("'crank_joint'", "zero joint axis"),
        ),
        (
            CRANK_AXIS,
            '<origin xyz="nan 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>',
            ("'crank_joint'", "origin xyz", "nan"),
        ),
        (
            CRANK_LIMIT,
            CRANK_LIMIT.replace('lower="-20" upper="20"', 'lower="2" upper="1"'),
            ("'crank_joint'", "lower limit above the upper", "lower 2 > upper 1"),
        ),
        (
            CRANK_AXIS,
            CRANK_AXIS + '<mimic joint="rocker_joint" multiplier="1"/>',
            ("'crank_joint'", "mimic joints are not supported"),
        ),
    ],
)
def test_a_non_physical_urdf_is_refused_with_the_body_and_the_value(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], old: str, new: str, needles: tuple[str]
) -> None:
    assert old in FOURBAR
    text = FOURBAR.replace(old, new, 1)
    with pytest.raises(NonPhysicalModel) as info:
        ClosedChainModel.from_urdf(text, FOURBAR_LOOPS)
    for needle in needles:
        assert needle in str(info.value)
    robot = _robot(tmp_path, text)
    _one_error(capfd, ["--robot", str(robot), "igm", "0", "0", "0"], str(robot), *needles)


def test_urdfdom_messages_stay_off_stderr_and_an_undecodable_file_is_named(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    orphan = _robot(tmp_path, FOURBAR.replace('<parent link="crank"/>', '<parent link="x"/>'))
    # urdfdom prints "Error: Failed to build tree ..." on fd 2: only our line is seen
    _one_error(capfd, ["--robot", str(orphan), "mjcf", "--out", str(tmp_path / "o.xml")],
               "parent link [x]")  # fmt: skip
    bad = tmp_path / "latin1.urdf"
    bad.write_bytes(FOURBAR.replace("fourbar", "f\xf6urbar").encode("latin-1"))
    (tmp_path / "latin1.yaml").write_text(FOURBAR_LOOPS)
    _one_error(capfd, ["--robot", str(bad), "igm", "0", "0", "0"], str(bad), "not UTF-8")
    assert not (tmp_path / "o.xml").exists()


def test_a_non_physical_mjcf_and_an_mjcf_that_mujoco_refuses(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("mujoco")
    body = (
        '<body name="b"><joint name="j" type="hinge" axis="0 0 1"/>'
        '<inertial pos="0 0 0" mass="{mass}" diaginertia="0.1 0.1 0.1"/></body>'
    )
    mjcf = (
        '<mujoco><compiler boundmass="1e-9" boundinertia="1e-12"/>'
        '<option gravity="{g}"/><worldbody>' + body + "</worldbody></mujoco>"
    )
    neg = tmp_path / "neg.xml"
    neg.write_text(mjcf.format(mass="-9.1", g="0 0 -9.81"))  # boundmass would make it 1e-9
    _one_error(capfd, ["--robot", str(neg), "igm", "0", "0", "0"], "'b'", "negative mass")
    nan_g = tmp_path / "nan_g.xml"
    nan_g.write_text(mjcf.format(mass="1", g="nan 0 -9.81"))
    _one_error(capfd, ["--robot", str(nan_g), "igm", "0", "0", "0"], "gravity", "not finite")
    # a locked joint (lower = upper) is fine for Pinocchio but MuJoCo refuses its range
    locked = _robot(tmp_path, FOURBAR.replace('lower="-20" upper="20"', 'lower="1" upper="1"', 1))
    with pytest.raises(ExportRefused, match="MuJoCo refuses"):
        from rrs_pin.analysis.chain_mjcf import write_chain_mjcf

        write_chain_mjcf(tmp_path / "x.xml", ClosedChainModel.from_urdf(locked))
    out = tmp_path / "locked.xml"
    _one_error(capfd, ["--robot", str(locked), "mjcf", "--out", str(out)], "MuJoCo refuses")
    assert not out.exists()


# ------------------------------------------------------------ class 2: no input blocks
def _fifo(tmp_path: Path, name: str) -> Path:
    p = tmp_path / name
    os.mkfifo(p)
    return p


@pytest.mark.skipif(sys.platform == "win32", reason="FIFOs are POSIX")
def test_no_input_file_blocks(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """Every input option on a FIFO: one error line, at once (a watchdog fails the test)."""
    robot = tmp_path / "robot.urdf"
    robot.write_text(FOURBAR)
    fifo_urdf = _fifo(tmp_path, "fifo.urdf")
    fifo_yaml = _fifo(tmp_path, "fifo.yaml")
    fifo_toml = _fifo(tmp_path, "fifo.toml")
    fifo_csv = _fifo(tmp_path, "fifo.csv")
    fifo_json = _fifo(tmp_path, "fifo.json")
    fifo_xml = _fifo(tmp_path, "fifo.xml")
    cases = [
        ["--robot", str(fifo_urdf), "igm", "0", "0", "0"],
        ["--robot", str(fifo_xml), "igm", "0", "0", "0"],
        ["--robot", str(robot), "--loops", str(fifo_yaml), "igm", "0", "0", "0"],
        ["--design", str(fifo_toml), "igm", "0", "0", "0.85"],
        ["size", "--catalogue", str(fifo_toml), "--duty", "sun"],
        ["wind", "0", "0", "0.85", "--speed", "10", "--coefficients", str(fifo_csv)],
        ["wind-day", "--date", "2026-06-21", "--series", str(fifo_csv)],
        ["identify", "--data", str(fifo_csv), "--out", str(tmp_path / "m.json")],
        ["calibrate", "--data", str(fifo_csv), "--out", str(tmp_path / "c.json")],
        ["simulate", "--law", "2", "--torques", str(fifo_csv), "--out", str(tmp_path / "s.csv")],
        ["--identified", str(fifo_json), "dynamics", "--law", "2", "--json"],
    ]
    done = threading.Event()

    def unblock() -> None:  # a reader blocked on a FIFO is released by a writer
        if not done.wait(30):
            for f in (fifo_urdf, fifo_yaml, fifo_toml, fifo_csv, fifo_json, fifo_xml):
                with open(f, "w"):
                    pass

    watchdog = threading.Thread(target=unblock, daemon=True)
    watchdog.start()
    try:
        for argv in cases:
            line = _one_error(capfd, argv)
            assert "FIFO" in line or "regular file" in line, (argv, line)
            assert not done.is_set()
    finally:
        done.set()
    with pytest.raises(UnreadableInput, match="not a regular file"):
        read_input_text(fifo_csv)
    with pytest.raises(UnreadableInput, match="folder"):
        read_input_text(tmp_path)


# ------------------------------------------------------------ class 3: no loss, no code runs
def test_a_checkpoint_is_json_and_never_unpickled(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    from rrs_pin.apps.synthesis_run import CHECKPOINT_NAME

    pytest.importorskip("pymoo")
    out = tmp_path / "out"
    out.mkdir()
    marker = tmp_path / "pwned"
    # a pickle that would create `marker` when unpickled
    payload = (
        b"cos\nsystem\n(V" + f"touch {marker}".encode() + b"\ntR."
    )  # protocol 0: os.system("touch ...")
    (out / CHECKPOINT_NAME).write_bytes(payload)
    args = ["synthesize", "--out", str(out), "--lat", "45", "--lon", "5", "--resume"]
    _one_error(capfd, args, "checkpoint", "not JSON")
    assert not marker.exists()
    (out / CHECKPOINT_NAME).write_text(json.dumps({"version": 2, "fingerprint": "x"}))
    _one_error(capfd, args, "other bounds")


def test_synthesis_outputs_refuse_a_folder_or_fifo_and_drop_stale_members(tmp_path: Path) -> None:
    from rrs_pin.synthesis_report import check_output_folder

    out = tmp_path / "out"
    out.mkdir()
    (out / "front.csv").write_text("old")
    check_output_folder(out)  # regular files are replaced
    (out / "summary.json").mkdir()
    with pytest.raises(RrsPinError, match=r"summary\.json"):
        check_output_folder(out)
    (out / "summary.json").rmdir()
    os.mkfifo(out / "FRONT_7.toml")
    with pytest.raises(RrsPinError, match=r"FRONT_7\.toml"):
        check_output_folder(out)
    assert (out / "front.csv").read_text() == "old"


def test_a_new_front_replaces_the_old_one_whole(tmp_path: Path) -> None:
    """A second run with a smaller front leaves no FRONT_k.toml of the first beside it."""
    import numpy as np

    from rrs_pin.apps.synthesis_bounds import Bounds
    from rrs_pin.apps.synthesis_problem import CONSTRAINTS, OBJECTIVES, Evaluation
    from rrs_pin.apps.synthesis_run import SynthesisResult
    from rrs_pin.synthesis_report import write_outputs

    bounds = Bounds.default()
    lo = np.array([v[1] for v in bounds.free])
    hi = np.array([v[2] for v in bounds.free])
    xs = np.array([lo + f * (hi - lo) for f in (0.3, 0.5, 0.7)])

    def result(n: int) -> SynthesisResult:
        evs = [
            Evaluation(
                {o.name: float(k + 1) for o in OBJECTIVES},
                dict.fromkeys(CONSTRAINTS, 1.0),
                True,
                "",
            )
            for k in range(n)
        ]
        target = {"kind": "satellite", "latitude_deg": 45.0, "longitude_deg": 5.0, "tz": "UTC",
                  "year": 2026}  # fmt: skip
        return SynthesisResult(bounds, target, xs[:n], evs, list(range(n)), 1, 4, 0, [n],
                               "test", 1, 0.0, False)  # fmt: skip

    out = tmp_path / "out"
    out.mkdir()
    write_outputs(result(3), out)
    assert (out / "FRONT_3.toml").is_file()
    write_outputs(result(1), out)
    assert sorted(p.name for p in out.glob("FRONT_*.toml")) == ["FRONT_1.toml"]
    (out / "FRONT_2.toml").mkdir()  # a folder where a member goes: nothing is replaced
    before = (out / "front.csv").read_text()
    with pytest.raises(RrsPinError, match=r"FRONT_2\.toml"):
        write_outputs(result(3), out)
    assert (out / "front.csv").read_text() == before
    assert not [p for p in out.iterdir() if p.name.startswith(".synthesis-stage")]


# ------------------------------------------ class 6: identification and calibration say so
# An exciting Fourier trajectory (harmonics 2-4 of alpha, beta, Z; optimised once with
# `rrs-pin excite --period 5`, its coefficients written here) and the hidden "true" mechanism
# of tests/ident_synthetic.py measured along it at 100 Hz.
EXCITING_FREE = [
    [[-0.1157, -0.0051], [0.0865, -0.0049], [0.0011, 0.0036]],
    [[0.058, 0.0335], [-0.0139, -0.0289], [-0.053, 0.0003]],
    [[-0.0247, -0.0023], [-0.0072, 0.0007], [-0.0021, -0.001]],
]


@pytest.fixture(scope="module")
def ident_record() -> tuple[object, object, object]:
    from rrs_pin.analysis.excitation import FourierTrajectory

    from .ident_synthetic import measure, true_design

    traj = FourierTrajectory(5.0, (0.0, 0.0, 0.8496), EXCITING_FREE, periods=3)
    t, q, tau, _ = measure(true_design(), traj, seed=1, rate=100.0)
    return t, q, tau


def _identify_api(path: Path, **kw: object) -> tuple[object, list[str]]:
    import warnings

    from rrs_pin.analysis.ident_data import prepare_records, read_record
    from rrs_pin.analysis.identification import identify
    from rrs_pin.mechanisms.rrs.design import Design

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = prepare_records(Design.paper(), [read_record(path)])
        res = identify(Design.paper(), data, **kw)  # type: ignore[arg-type]
    return res, [str(w.message) for w in caught]


def test_identification_says_when_it_fails(
    ident_record: tuple[object, object, object],
    tmp_path: Path,
    capfd: pytest.CaptureFixture[str],
) -> None:
    import numpy as np

    from rrs_pin.analysis.ident_data import IdentificationDataError
    from rrs_pin.analysis.identified_model import IdentifiedModel

    from .ident_synthetic import csv_text

    t, q, tau = (np.asarray(a) for a in ident_record)
    clean = tmp_path / "clean.csv"
    clean.write_text(csv_text(t, q, tau))
    # negative control: a good record fits with no flag
    res, _ = _identify_api(clean)
    assert res.model.fit["converged"] and res.model.fit["flags"] == []  # type: ignore[attr-defined]
    # stopped after one load iteration: said so
    res1, warned = _identify_api(clean, max_iter=1)
    assert not res1.model.fit["converged"]  # type: ignore[attr-defined]
    assert any("did not converge" in w for w in warned), warned

    # torques in mN·m: every parameter scaled alike (physical), but 1000 times the design's
    scaled = tmp_path / "mNm.csv"
    scaled.write_text(csv_text(t, q, 1000.0 * tau))
    _, warned = _identify_api(scaled)
    assert any("platform.m_b" in w and "times the nominal" in w for w in warned), warned

    # a +1000 N·m sensor offset on motor 1: flagged with its size, and the masses it corrupts
    offset = tmp_path / "offset.csv"
    offset.write_text(csv_text(t, q, tau + np.array([1000.0, 0.0, 0.0])))
    model_json = tmp_path / "m.json"
    argv = ["identify", "--data", str(offset), "--out", str(model_json)]
    assert main(argv) == 0
    err = capfd.readouterr().err
    line = next(x for x in err.splitlines() if "carry an offset" in x)
    assert line.startswith("warning: motor 1: ")
    size = float(line.split("offset of ")[1].split(" N")[0])
    assert 950.0 < size < 1050.0, line
    # its model is physical all the same (the semidefinite completion of its base parameters)
    from rrs_pin.analysis.identified_model import physical_issues

    assert physical_issues(IdentifiedModel.load(model_json)) == []

    # torques of the wrong sign (all three drives wired backwards): negative masses and
    # friction, overruled by a distance that is said; the model written is physical, and every
    # use of it runs without a word on physics
    flipped = tmp_path / "flipped.csv"
    flipped.write_text(csv_text(t, q, -tau))
    assert main(["identify", "--data", str(flipped), "--out", str(model_json)]) == 0
    err = capfd.readouterr().err
    line = next((x for x in err.splitlines() if "not physical" in x), err)
    assert "nearest physically consistent" in line and "χ² = " in line, line
    chi2 = float(line.split("χ² = ")[1].split(" ")[0])
    assert chi2 > 9.0, line  # beyond 3 σ: the data are overruled, not noise
    assert physical_issues(IdentifiedModel.load(model_json)) == []
    assert main(["--identified", str(model_json), "dynamics", "--law", "2", "--json"]) == 0
    assert "not physical" not in capfd.readouterr().err

    # a file inconsistent with its own design: a base parameter that is not K pi
    res.model.save(model_json)  # type: ignore[attr-defined]
    IdentifiedModel.load(model_json)  # the clean model loads
    doc = json.loads(model_json.read_text())
    doc["base_parameters"][0]["value"] *= 1.5
    model_json.write_text(json.dumps(doc))
    _one_error(capfd, ["--identified", str(model_json), "dynamics", "--law", "2", "--json"],
               "inconsistent", doc["base_parameters"][0]["name"])  # fmt: skip
    doc["base_parameters"][0]["value"] /= 1.5
    # a negative friction coefficient, whatever its std: refused, the coefficient named
    bad = json.loads(json.dumps(doc))
    bad["friction"]["parameters"][0]["value"] = -1e-3
    model_json.write_text(json.dumps(bad))
    name = bad["friction"]["parameters"][0]["name"]
    _one_error(capfd, ["--identified", str(model_json), "dynamics", "--law", "2", "--json"],
               "not physical", f"friction {name}", "negative")  # fmt: skip
    with pytest.raises(IdentificationDataError, match="not physical"):
        IdentifiedModel.load(model_json)
    # a body that is no rigid body, its base parameters unchanged (a standard parameter K
    # does not see: crank1's inertia about an axis across the crank): refused, body named
    from rrs_pin.analysis.ident_regressor import base_parameters
    from rrs_pin.mechanisms.rrs.model import RrsChainModel

    k_map = base_parameters(RrsChainModel(res.model.design, "full")).K  # type: ignore[attr-defined]
    names = list(doc["standard_parameters"])
    unseen = [n for k, n in enumerate(names) if n.startswith("crank1.I") and not k_map[:, k].any()]
    assert unseen, names
    bad = json.loads(json.dumps(doc))
    bad["standard_parameters"][unseen[0]] = -1.0
    model_json.write_text(json.dumps(bad))
    _one_error(capfd, ["--identified", str(model_json), "dynamics", "--law", "2", "--json"],
               "not physical", "body crank1")  # fmt: skip

    # a dead torque channel (all zero while its crank moves): refused, nothing written
    dead = tmp_path / "dead.csv"
    dead.write_text(csv_text(t, q, tau * np.array([1.0, 0.0, 1.0])))
    out = tmp_path / "dead.json"
    _one_error(capfd, ["identify", "--data", str(dead), "--out", str(out)], "tau2", "dead")
    assert not out.exists()


def test_calibration_says_when_it_fails(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    from rrs_pin.analysis.calibration import CALIBRATION_PARAMETERS

    # three poses of the paper's design (cranks near home), boresight straight up
    p = tmp_path / "pointing.csv"
    p.write_text(
        "q1,q2,q3,bx,by,bz\n"
        + "1.57,1.57,1.57,0,0,1\n1.5,1.6,1.55,0.05,0.02,0.998\n1.62,1.52,1.58,-0.03,0.04,0.998\n"
        * 3
    )
    out = tmp_path / "calib.json"
    argv = ["calibrate", "--data", str(p), "--out", str(out), "--fix", *CALIBRATION_PARAMETERS]
    _one_error(capfd, argv, "every calibration parameter is fixed")
    assert not out.exists()


# --------------------------------------------------- class 5: families flagged like the 3-RRS
def _run(capfd: pytest.CaptureFixture[str], argv: list[str]) -> tuple[str, str]:
    assert main(argv) == 0, capfd.readouterr().err
    cap = capfd.readouterr()
    return cap.out, cap.err


def test_the_families_are_flagged_like_the_3rrs(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    import math

    import numpy as np

    # 3-RSP type-1 singularity: Z = L = 0.40 m, every crank at q = pi/2 (tip along its guide)
    out, err = _run(capfd, ["--mechanism", "3rsp", "igm", "0", "0", "0.4", "--json"])
    doc = json.loads(out)
    assert doc["flags"]["near_singularity"] and doc["flags"]["rcond_B"] < 1e-3
    assert err.count("\n") == 1 and err.startswith("warning: ") and "type-1" in err, err
    # 3-PRS type-2 singularity (ideal joints: the pose is outside the 45 deg cone)
    out, err = _run(capfd, ["--mechanism", "3prs", "igm", "--ideal", "--", "-0.86", "0.8", "0.6"])
    assert "type-2" in err and "NEAR A SINGULARITY" in out, (out, err)
    # negative controls: home of each family and a regular 3-RRS pose are not flagged
    for argv in (["--mechanism", "3rsp", "igm", "0", "0", "0.3"], ["igm", "0", "0", "0.85"]):
        out, err = _run(capfd, argv)
        assert err == "" and "1/cond A, B" in out, (argv, out, err)
    # the 3-RRS at its Z_max boundary (crank and rod nearly aligned) is flagged too
    _, err = _run(capfd, ["igm", "0", "0", "0.9539392"])
    assert "type-1" in err, err

    # dynamics and simulate of a family: flag columns, a count, the law in its workspace
    for cmd in ("dynamics", "simulate"):
        csv = tmp_path / f"{cmd}.csv"
        out, err = _run(capfd, ["--mechanism", "3prs", cmd, "--law", "2", "--samples", "41",
                                "--out", str(csv)])  # fmt: skip
        assert "flagged samples = 0 of 41" in out, out
        header = csv.read_text().splitlines()[0].split(",")
        assert header[-4:] == ["sphere_angle_max", "joint_limit_margin", "cond_A", "cond_B"]
        rows = np.loadtxt(csv, delimiter=",", skiprows=1)
        z_col = header.index("Z_cmd" if cmd == "simulate" else "Z")
        # law 2 runs at the 3-PRS's own height, not the 3-RRS's 0.85 m, inside its 45 deg cones
        assert abs(rows[0, z_col] - 0.85) > 0.05, rows[0, z_col]
        assert np.all(rows[:, header.index("sphere_angle_max")] <= math.pi / 4)

    # a loaded 3-PRS: slider positions stay in metres with --deg (Z - sqrt(l^2 - (R - r)^2))
    urdf = Path(__file__).resolve().parents[1] / "models" / "urdf" / "prs_paper.urdf"
    out, _ = _run(capfd, ["--robot", str(urdf), "igm", "0", "0", "0.9", "--deg"])
    slider = 0.9 - math.sqrt(0.6**2 - (0.45 - 0.15) ** 2)
    assert f"B1 = {slider:.9f} [m]" in out, out


# ----------------------------------------------------------------- class 7: memory guard
def test_wind_series_and_identification_honour_the_memory_limit(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RRS_PIN_MEMORY_LIMIT", "1G")
    # a day of wind at 0.5 s: 172 800 rows (about 1 GB through wind-day)
    series = tmp_path / "wind.csv"
    series.write_text(
        "t,speed,direction_deg\n" + "".join(f"{0.5 * k:g},8,180\n" for k in range(172_800))
    )
    _one_error(capfd, ["wind-day", "--date", "2026-06-21", "--series", str(series)],
               "memory limit", "wind.csv")  # fmt: skip
    # a 40 000-sample record at 200 Hz (0.8 GB through the identification): refused before
    # it is prepared, so before its (static) content is looked at
    rec = tmp_path / "rec.csv"
    body = "".join(f"{0.005 * k:.3f},1.57,1.57,1.57,1,2,3\n" for k in range(40_000))
    rec.write_text("t,q1,q2,q3,tau1,tau2,tau3\n" + body)
    out = tmp_path / "m.json"
    _one_error(capfd, ["identify", "--data", str(rec), "--out", str(out)],
               "memory limit", "40000 samples")  # fmt: skip
    assert not out.exists()
    # negative control: under the same limit a short record gets to the data checks
    rec.write_text("\n".join(rec.read_text().splitlines()[:2001]) + "\n")
    _one_error(capfd, ["identify", "--data", str(rec), "--out", str(out)], "static")


# ------------------------------------------- class 8: magnitudes outside a model's validity
@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["wind", "0", "0.3", "0.85", "--speed", "1e6"], ("wind speed", "1e+06 m/s", "100")),
        (["wind-day", "--date", "2026-06-21", "--gusts", "1e6"], ("gusts' mean speed",)),
        (["stow", "--speed", "250"], ("wind speed", "250 m/s")),
        (["budget", "--target", "0.4", "--speed", "150"], ("150 m/s",)),
        (
            ["statics", "0", "0.3", "0.85", "--wrench", "1e300", "0", "0", "0", "0", "0"],
            ("external load", "1e+300", "overflow"),
        ),
        (
            ["statics", "0", "0.3", "0.85", "--wrench", "0", "0", "0", "0", "0", "1e200"],
            ("external load", "1e+200"),
        ),
        (["budget", "--target", "0.4", "--gear-stiffness", "1e-9"], ("K_j + K_g", "too soft")),
        (["budget", "--target", "0.4", "--gear-stiffness", "1000"], ("crank sag", "0.02 rad")),
    ],
)
def test_magnitudes_outside_a_models_validity_are_refused(
    capfd: pytest.CaptureFixture[str], argv: list[str], needles: tuple[str, ...]
) -> None:
    _one_error(capfd, argv, "outside the model's validity", *needles)


def test_magnitudes_inside_the_validity_still_run(capfd: pytest.CaptureFixture[str]) -> None:
    """Negative controls: a 60 m/s wind, a 1e6 N force and the default drives run."""
    out, _ = _run(capfd, ["wind", "0", "0.3", "0.85", "--speed", "60", "--json"])
    assert all(abs(v) < 1e5 for v in json.loads(out)["tau_Nm"])
    out, _ = _run(capfd, ["statics", "0", "0.3", "0.85", "--wrench", "1e6", "0", "0", "0", "0",
                          "0", "--json"])  # fmt: skip
    doc = json.loads(out)
    assert all(v is not None and abs(v) < 1e8 for v in doc["tau_Nm"]), doc["tau_Nm"]
    out, _ = _run(capfd, ["budget", "--target", "0.4", "--json"])
    row = json.loads(out)["rows"][0]
    assert row["contributor"].startswith("compliance") and 0.0 < row["worst_case_deg"] < 5.0


# ------------------------------------------------- class 9: no internal errors or tracebacks
MOTOR = 'name = "m"\nrated_torque = 1\npeak_torque = 2\nrotor_inertia = 1e-5\nmax_speed = 300\n'
GEAR = (
    'name = "g"\nratio = 50\nefficiency = 0.8\nbackdrive_efficiency = 0.5\nrated_torque = 50\n'
    "peak_torque = 100\ninertia = 1e-6\nmax_input_speed = 300\n"
)


@pytest.mark.parametrize(
    ("catalogue", "needle"),
    [
        ("motor = [1, 2]\n", "motor entry 1 must be a [[motor]] table, got int 1"),
        ("[motor]\n" + MOTOR + "[[gear]]\n" + GEAR, "[motor] is a single table"),
        ("motor = 5\n", "motor must be [[motor]] tables, got int 5"),
        ("gear = ['g']\n[[motor]]\n" + MOTOR, "gear entry 1 must be a [[gear]] table"),
        ("[[motor]]\n" + MOTOR + "[[motor]]\n" + MOTOR + "[[gear]]\n" + GEAR, "given twice"),
    ],
)
def test_a_bad_catalogue_is_one_error(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], catalogue: str, needle: str
) -> None:
    p = tmp_path / "cat.toml"
    p.write_text(catalogue)
    _one_error(capfd, ["size", "--catalogue", str(p), "--duty", "law", "2"], "cat.toml", needle)


def test_the_good_catalogue_of_these_tests_loads() -> None:
    from rrs_pin.apps.drive_catalogue import Catalogue

    cat = Catalogue.from_toml("[[motor]]\n" + MOTOR + "[[gear]]\n" + GEAR)
    assert [m.name for m in cat.motors] == ["m"] and [g.name for g in cat.gears] == ["g"]


@pytest.mark.parametrize(
    ("address", "needle"),
    [
        ("banana", "missing port"),
        ("tcp://127.0.0.1:0", "port 0"),
        ("tcp://127.0.0.1:99999", "port 99999"),
        ("inproc://x", "protocol 'inproc'"),
    ],
)
def test_a_bad_scheduler_address_is_one_error(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], address: str, needle: str
) -> None:
    pytest.importorskip("distributed")
    argv = ["synthesize", "--out", str(tmp_path), "--lat", "45", "--lon", "5",
            "--scheduler", address]  # fmt: skip
    _one_error(capfd, argv, "not a scheduler address", needle)


def test_a_peer_that_is_not_a_dask_scheduler_is_one_error(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A port that answers with HTTP: Dask read a frame length of 3 EiB from it."""
    import socket

    pytest.importorskip("distributed")
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    srv.settimeout(30)
    port = srv.getsockname()[1]

    def serve() -> None:
        for _ in range(4):
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            conn.sendall(b"HTTP/1.0 200 OK\r\nContent-Type: text/html\r\n\r\nhello world" * 10)
            conn.close()

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    try:
        argv = ["synthesize", "--out", str(tmp_path), "--lat", "45", "--lon", "5",
                "--scheduler", f"tcp://127.0.0.1:{port}"]  # fmt: skip
        _one_error(capfd, argv, f"127.0.0.1:{port}")
    finally:
        srv.close()
    assert "Traceback" not in capfd.readouterr().err


@pytest.mark.parametrize(
    ("name", "content", "argv", "needle"),
    [
        ("w.csv", "t,speed,direction_deg\n0,10,180\n100,12\n",
         ["wind-day", "--date", "2026-06-21", "--series"], "data row 2 has 2 value(s)"),
        ("w.csv", "t,speed,direction_deg\n0,10,180\n100,1x,180\n",
         ["wind-day", "--date", "2026-06-21", "--series"], "column 2: not a number: '1x'"),
        ("c.csv", "theta_deg,C_A,C_S,C_M\n0,1.4,0,0\n90,0,0\n180,1.4,0,0\n",
         ["wind", "0", "0.3", "0.85", "--speed", "10", "--coefficients"], "data row 2 has 3"),
        ("p.csv", "q1,q2,q3,bx,by,bz\n1.57,1.57,1.57,0,0,1\n1.5,1.6\n",
         ["calibrate", "--out", "OUT", "--data"], "row 3 has 2 value(s), the header 6"),
    ],
)  # fmt: skip
def test_a_ragged_csv_row_is_named(
    tmp_path: Path,
    capfd: pytest.CaptureFixture[str],
    name: str,
    content: str,
    argv: list[str],
    needle: str,
) -> None:
    p = tmp_path / name
    p.write_text(content)
    argv = [str(tmp_path / "out.json") if a == "OUT" else a for a in argv]
    _one_error(capfd, [*argv, str(p)], name, needle)


@pytest.mark.parametrize("z", ["5", "0.3"])
def test_a_height_without_any_orientation_is_one_error(
    capfd: pytest.CaptureFixture[str], z: str
) -> None:
    _one_error(capfd, ["wind-day", "--date", "2026-06-21", "--speed", "10", "--z", z],
               f"Z = {z} m", "no orientation")  # fmt: skip


@pytest.mark.parametrize(
    "argv",
    [
        ["--mechanism", "3prs", "dynamics", "--law", "2", "--samples", "100000000"],
        ["--mechanism", "3rsp", "simulate", "--law", "2", "--samples", "100000000"],
        ["--robot", "ROBOT", "dynamics", "--law", "2", "--samples", "100000000"],
    ],
)
def test_family_and_robot_runs_honour_the_memory_limit(
    tmp_path: Path,
    capfd: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argv: list[str],
) -> None:
    monkeypatch.setenv("RRS_PIN_MEMORY_LIMIT", "1G")
    cad = Path(__file__).resolve().parents[1] / "models" / "urdf" / "rrs_cad.urdf"
    out = tmp_path / "out.csv"
    argv = [str(cad) if a == "ROBOT" else a for a in argv] + ["--out", str(out)]
    _one_error(capfd, argv, "memory limit", "100000000")
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["size", "--catalogue", "example", "--duty", "sun-year", "--day-step", "0"],
         ("day step", "got 0")),
        (["wind", "0", "0.3", "0.85", "--speed", "10", "--density", "1e9"],
         ("air density", "outside the model's validity")),
    ],
)  # fmt: skip
def test_more_bad_inputs_are_one_error(
    capfd: pytest.CaptureFixture[str], argv: list[str], needles: tuple[str, ...]
) -> None:
    _one_error(capfd, argv, *needles)
