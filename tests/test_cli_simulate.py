"""``rrs-pin simulate``: CSV schema, JSON summary, one-line errors with exit status 2."""

from __future__ import annotations

import importlib
import json

import numpy as np
import pytest

from rrs_pin import Design
from rrs_pin.analysis.dynamics import inverse_dynamics
from rrs_pin.cli import main

HEADER = "t,alpha_cmd,beta_cmd,Z_cmd,alpha,beta,Z,q1,q2,q3,tau1,tau2,tau3,closure_residual"


def test_inverse_torques_csv_and_json(tmp_path, capsys) -> None:
    out = tmp_path / "sim.csv"
    png = tmp_path / "sim.png"
    assert main(["simulate", "--law", "2", "--samples", "21", "--out", str(out),
                 "--plot", str(png), "--json"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    assert summary["max_orientation_error_rad"] < 1e-6
    assert summary["max_closure_residual_m"] < 1e-12
    assert {"max_alpha_error_rad", "max_beta_error_rad", "max_Z_error_m"} <= set(summary)
    # the keys before α, β were the vocabulary, kept with the same values
    assert summary["max_phi_error_rad"] == summary["max_alpha_error_rad"]
    assert summary["max_theta_error_rad"] == summary["max_beta_error_rad"]
    lines = out.read_text().splitlines()
    assert lines[0].startswith(HEADER)
    assert len(lines) == 22
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_torque_file_static_hold(tmp_path, capsys) -> None:
    """A torque file (t, tau1..3; extra columns ignored): the static torques of the law's
    initial pose hold the platform there (the law's command moves away, the simulation not)."""
    x = np.array([[0.0, np.pi / 6, 0.85]])
    z = np.zeros((1, 3))
    tau = inverse_dynamics(Design.paper(), [0.0], x, z, z, friction=False).Q[0]
    src = tmp_path / "tq.csv"
    rows = "".join(
        f"{t},{float(tau[0])!r},{float(tau[1])!r},{float(tau[2])!r},7\n" for t in (0.0, 1.0, 2.5)
    )
    src.write_text("t,tau1,tau2,tau3,extra\n" + rows)
    out = tmp_path / "b.csv"
    assert main(["simulate", "--law", "2", "--torques", str(src), "--out", str(out),
                 "--samples", "11", "--json"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    assert summary["max_orientation_error_rad"] > 0.1  # the command moves
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 10:13], np.broadcast_to(tau, (11, 3)), rtol=1e-12)
    np.testing.assert_allclose(data[:, 5], np.pi / 6, atol=1e-6)  # theta stays put
    np.testing.assert_allclose(data[:, 6], 0.85, atol=1e-6)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("t,tau1,tau2\n0,1,2\n1,1,2\n", "missing column(s) tau3"),
        ("t,tau1,tau2,tau3\n0,1,2,3\n2,1,2,3\n1,1,2,3\n", "not strictly increasing"),
        ("t,tau1,tau2,tau3\n0,1,2,3\n5,inf,2,3\n", "non-finite"),
        ("t,tau1,tau2,tau3\n0,1,2,3\n1,1,2,3\n", "covers [0, 1] s"),
        ("t,tau1,tau2,tau3\n0,1,2,3\n5,1,x,3\n", "not a number"),
    ],
)
def test_bad_torque_files(tmp_path, capsys, content: str, message: str) -> None:
    src = tmp_path / "tq.csv"
    src.write_text(content)
    out = tmp_path / "out.csv"
    assert main(["simulate", "--law", "2", "--torques", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert message in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--method", "mujoco", "--friction"], "friction"),
        (["--method", "constrained", "--model", "paper"], "--model full"),
        (["--method", "euler"], "invalid choice"),
        (["--samples", "1"], "at least 2"),
        (["--rtol", "-1"], "must be > 0"),
    ],
)
def test_bad_options(tmp_path, capsys, args: list[str], message: str) -> None:
    out = tmp_path / "out.csv"
    assert main(["simulate", "--law", "2", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert message in err
    assert not out.exists()


def test_bad_law_and_missing_folder(tmp_path, capsys) -> None:
    assert main(["simulate", "--law", "9", "--out", str(tmp_path / "o.csv")]) == 2
    assert "1 ... 8" in capsys.readouterr().err
    assert main(["simulate", "--law", "2", "--out", str(tmp_path / "no" / "o.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_segments_and_mujoco_comparison(tmp_path, capsys) -> None:
    """Law 4 needs shooting segments (open-loop unstable); MuJoCo reports its difference to
    the reduced forward dynamics on the same model."""
    out = tmp_path / "k4.csv"
    assert main(["simulate", "--law", "4", "--segments", "4", "--samples", "21",
                 "--out", str(out), "--json"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    assert summary["segments"] == 4 and summary["max_orientation_error_rad"] < 1e-6
    assert len(out.read_text().splitlines()) == 22
    importlib.import_module("mujoco")
    out = tmp_path / "mj.csv"
    assert main(["simulate", "--law", "2", "--method", "mujoco", "--samples", "11",
                 "--out", str(out), "--json"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    assert summary["model"] == "full"
    assert summary["max_orientation_difference_to_reduced_rad"] < 1e-3  # measured 2.6e-4
    assert summary["mujoco"]["integrator"] == "RK4"
