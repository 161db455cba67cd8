"""Identification on any loaded mechanism (issue 18): the generic regressor against the 3-RRS
closed forms, a perturbed CAD model recovered from a noisy record, a family end to end, and
the CLI's error for a record of the wrong width."""

from __future__ import annotations

import json
import re
import warnings

import numpy as np
import pytest
import yaml

from rrs_pin.analysis import chain_ident as ci
from rrs_pin.analysis import ident_regressor as ir
from rrs_pin.analysis.chain_excitation import design_chain_excitation
from rrs_pin.analysis.chain_identification import IdentifiedChainModel, predict_efforts
from rrs_pin.analysis.excitation import FourierTrajectory
from rrs_pin.analysis.ident_data import IdentificationWarning
from rrs_pin.analysis.identified_model import identified_dynamics
from rrs_pin.analysis.trajectory import paper_law, sample
from rrs_pin.cli import main
from rrs_pin.mechanisms import registry
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.kinematics import joint_motion
from rrs_pin.mechanisms.rrs.model import RrsChainModel

from .ident_synthetic import csv_text

URDF = "models/urdf"
SIGMA_Q, SIGMA_TAU = 1e-4, 0.2  # [rad], [N·m]


def _run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def _model_of(doc) -> IdentifiedChainModel:
    std = doc["standard_parameters"]
    base, fr = doc["base_parameters"], doc["friction"]["parameters"]
    return IdentifiedChainModel(
        mechanism=doc["design"],
        base_names=[b["name"] for b in base], base_meanings=[b["meaning"] for b in base],
        base_values=np.array([b["value"] for b in base]),
        base_std=np.array([b["std"] for b in base]),
        friction_names=[p["name"] for p in fr], friction_values=np.array([p["value"] for p in fr]),
        friction_std=np.array([p["std"] for p in fr]), per_joint=doc["friction"]["per_joint"],
        covariance=np.array(doc["covariance"]), standard=np.array(list(std.values())),
        standard_names=list(std),
    )  # fmt: skip


# ----------------------------------------------------------------------------- the 3-RRS, two ways
def test_generic_regressors_equal_the_closed_forms_on_the_paper_chain():
    """W = Gᵀ Y of the loaded chain equals the 3-RRS's; the friction columns too wherever
    SPEC's loads are the joint forces (massless rods: SPEC §6 neglects a rod's own weight)."""
    d = Design.paper()
    rng = np.random.default_rng(3)
    free = rng.normal(0, 1, (3, 3, 2)) * np.array([0.012, 0.012, 0.002])[:, None, None]
    mm = FourierTrajectory(5.0, (0.0, 0.0, d.z_home - 0.05), free).evaluate(np.linspace(0, 5, 40))
    cc = RrsChainModel(d, "full")
    reg = ir.chain_regressor(cc, joint_motion(d, mm.x, mm.xd, mm.xdd))
    mech = registry.load(f"{URDF}/rrs_paper.urdf", generic=True)
    fric = ci.chain_friction_model(mech)
    assert fric.names == ir.friction_names()
    g = ci.chain_regressor(mech, *ci.chain_states(mech, mm.x, mm.xd, mm.xdd), fric)
    np.testing.assert_allclose(g.W, reg.W, atol=1e-9 * np.abs(reg.W).max())
    np.testing.assert_allclose(g.Lam, reg.Lam, atol=1e-9 * np.abs(reg.Lam).max())
    pi = ir.standard_parameters(RrsChainModel(d, "paper").model)  # massless rods
    vv, hh, _ = ir.reactions(d, reg, pi)
    loads = ir.joint_loads(d, reg.u, vv, hh, pi.reshape(-1, 10)[[0, 2, 4], 0])
    phi = ir.friction_regressor(d, reg, loads)
    np.testing.assert_allclose(g.friction_regressor(fric, pi), phi, atol=1e-9 * np.abs(phi).max())
    base, gbase = ir.base_parameters(cc), ci.chain_base_parameters(mech)
    assert gbase.names == base.names
    np.testing.assert_allclose(gbase.K, base.K, atol=1e-7)


def test_generic_identification_predicts_as_the_closed_form(ident_experiment, tmp_path, capsys):
    """The same record identified by the closed forms (default) and by the generic chain of
    rrs_full.urdf (the closed form's nominal model: rods with mass). The base parameters are
    the same combinations; the estimates differ only through the friction loads: SPEC §6's
    loads leave out the rods' own weight, the generic joint forces carry it (0.7 % of the
    Coulomb columns), so the comparison is on the predicted torques of a law never seen."""
    res = ident_experiment["result"].model
    out = tmp_path / "g.json"
    code, text, _ = _run(capsys, ["--robot", f"{URDF}/rrs_full.urdf", "--generic", "identify",
                                  "--data", str(ident_experiment["csv"]), "--out", str(out),
                                  "--json"])  # fmt: skip
    assert code == 0
    doc = json.loads(text)
    assert doc["format"] == "rrs-pin identified chain model 1"
    assert set(res.to_dict()) <= set(doc)  # the same JSON keys
    gen = _model_of(doc)
    assert gen.base_names == res.base_names and gen.friction_names == res.friction_names
    z = (gen.base_values - res.base_values) / np.maximum(res.base_std, 1e-12)
    assert np.max(np.abs(z)) < 1.0, z  # within one standard deviation of each other
    t, mm = sample(paper_law(4), 201)
    closed = identified_dynamics(res, t, mm.x, mm.xd, mm.xdd).Qm
    mech = registry.load(f"{URDF}/rrs_full.urdf", generic=True)
    generic = predict_efforts(mech, gen, mm.x, mm.xd, mm.xdd)
    diff = float(np.sqrt(np.mean((generic - closed) ** 2)))
    assert diff < 0.5 * SIGMA_TAU, diff  # 0.069 N·m measured; peak torque ~100 N·m


# ----------------------------------------------------------------------------- a CAD model
FACTORS = (1.25, 0.8, 1.35, 0.7, 1.15, 0.85, 1.3)


def _perturbed_cad(folder):
    """rrs_cad with its masses and inertias 15-35 % off (each body its own factor) and its
    friction 20-40 % off, written as URDF + loop file."""
    text = open(f"{URDF}/rrs_cad.urdf").read()
    k = iter(range(10_000))

    def mass(m):
        return f'<mass value="{float(m.group(1)) * FACTORS[next(k) % 7]:.12g}"'

    text = re.sub(r'<mass value="([^"]+)"', mass, text)
    j = iter(range(10_000))

    def inertia(m):
        f = FACTORS[(next(j) + 2) % 7]
        attrs = re.sub(r'="([^"]+)"', lambda a: f'="{float(a.group(1)) * f:.12g}"', m.group(1))
        return f"<inertia{attrs}/>"

    text = re.sub(r"<inertia( ixx[^/]*)/>", inertia, text)
    doc = yaml.safe_load(open(f"{URDF}/rrs_cad.yaml"))
    for name, jf in doc["friction"]["joints"].items():
        jf["c"] *= 0.75 if name.startswith("B") else 1.35
        jf["mu"] *= 1.3
    for jf in doc["friction"]["closures"]:
        jf["c"] *= 1.2
        jf["mu"] *= 1.3
    (folder / "cad_true.urdf").write_text(text)
    (folder / "cad_true.yaml").write_text(yaml.safe_dump(doc))
    return registry.load(folder / "cad_true.urdf")


def _excitation(doc):
    a, b = np.array(doc["a"]), np.array(doc["b"])
    free = np.stack([a[:, 1:], b[:, 1:]], axis=-1)
    return FourierTrajectory(doc["period_s"], doc["centre"], free, periods=doc["periods"])


def _record(mech, traj, rate, seed, names):
    t = np.arange(round(traj.duration * rate) + 1) / rate
    mm = traj.evaluate(t)
    dyn = mech.inverse_dynamics(t, mm.x, mm.xd, mm.xdd, friction=True)
    rng = np.random.default_rng(seed)
    q = dyn.q + rng.normal(0.0, SIGMA_Q, dyn.q.shape)
    tau = dyn.Qm + rng.normal(0.0, SIGMA_TAU, dyn.Qm.shape)
    return csv_text(t, q, tau, names=names)


@pytest.fixture(scope="module")
def cad_experiment(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cad")
    cad = f"{URDF}/rrs_cad.urdf"
    return {"folder": folder, "cad": cad, "truth": _perturbed_cad(folder)}


def test_cad_model_identified_from_a_perturbed_copy(cad_experiment, capsys):
    """A record of the perturbed CAD model (its own inverse dynamics with its loop file's
    friction, noise 1e-4 rad and 0.2 N·m) identified on the nominal CAD model: the identified
    model predicts an unseen motion's torques at the noise level, the nominal one does not."""
    folder, cad, truth = cad_experiment["folder"], cad_experiment["cad"], cad_experiment["truth"]
    code, text, _ = _run(capsys, ["--robot", cad, "excite", "--out", str(folder / "t.csv"),
                                  "--periods", "4", "--json"])  # fmt: skip
    assert code == 0
    traj = _excitation(json.loads(text))
    names = ("t", "B1", "B2", "B3", "tau_B1", "tau_B2", "tau_B3")  # the joint names
    (folder / "meas.csv").write_text(_record(truth, traj, 100.0, 0, names))
    code, text, _ = _run(capsys, ["--robot", cad, "identify", "--data", str(folder / "meas.csv"),
                                  "--out", str(folder / "ident.json"), "--json"])  # fmt: skip
    assert code == 0
    doc = json.loads(text)
    assert doc["design"]["actuated"] == ["B1", "B2", "B3"]
    fit = doc["fit"]
    assert fit["rms_residual_total_Nm"] < 1.3 * SIGMA_TAU, fit["rms_residual_total_Nm"]
    # an unseen motion: another excitation (seed 7, one period)
    nominal = registry.load(cad)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        unseen = design_chain_excitation(nominal, period=4.0, periods=1, seed=7).trajectory
    t = np.linspace(0.0, unseen.duration, 121)
    mm = unseen.evaluate(t)
    true_q = truth.inverse_dynamics(t, mm.x, mm.xd, mm.xdd).Qm
    nominal_q = nominal.inverse_dynamics(t, mm.x, mm.xd, mm.xdd).Qm
    ident_q = predict_efforts(nominal, _model_of(doc), mm.x, mm.xd, mm.xdd)
    rms_nominal = float(np.sqrt(np.mean((nominal_q - true_q) ** 2)))
    rms_ident = float(np.sqrt(np.mean((ident_q - true_q) ** 2)))
    print(f"CAD unseen motion: RMS nominal {rms_nominal:.4g} N·m, identified {rms_ident:.4g}")
    assert rms_ident < 0.08 * rms_nominal and rms_ident < SIGMA_TAU, (rms_ident, rms_nominal)


# ----------------------------------------------------------------------------- a family
def test_3prs_identifies_end_to_end(tmp_path, capsys):
    traj_csv, meas, out = tmp_path / "traj.csv", tmp_path / "m.csv", tmp_path / "i.json"
    code, text, _ = _run(capsys, ["--mechanism", "3prs", "excite", "--out", str(traj_csv),
                                  "--periods", "3", "--rate", "50", "--json"])  # fmt: skip
    assert code == 0
    traj = _excitation(json.loads(text))
    mech = registry.shipped("3prs")
    meas.write_text(_record(mech, traj, 50.0, 1, ("t", "q1", "q2", "q3", "tau1", "tau2", "tau3")))
    code, text, err = _run(capsys, ["--mechanism", "3prs", "identify", "--data", str(meas),
                                    "--out", str(out), "--json"])  # fmt: skip
    assert code == 0, err
    doc = json.loads(text)
    assert out.exists() and doc["design"]["mechanism"] == "3-PRS"
    assert doc["friction"]["parameters"][0]["name"] == "c_P"  # the sliders' class
    assert doc["fit"]["rms_residual_total_Nm"] <= doc["fit"]["rms_nominal_error_total_Nm"]


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize("extra", [True, False])
def test_a_record_of_the_wrong_width_is_one_error_line(tmp_path, capsys, extra):
    n = 200
    t = np.arange(n) / 100.0
    cols = ["t", "q1", "q2", "q3", "tau1", "tau2", "tau3"]
    data = np.column_stack([t] + [np.full(n, 1.5)] * 3 + [np.zeros(n)] * 3)
    if extra:
        cols, data = cols + ["q4", "tau4"], np.column_stack([data, np.ones(n), np.ones(n)])
    else:
        cols, data = cols[:-1], data[:, :-1]
    path = tmp_path / "bad.csv"
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="")
    code, _, err = _run(capsys, ["--robot", f"{URDF}/rrs_cad.urdf", "identify", "--data",
                                 str(path), "--out", str(tmp_path / "x.json")])  # fmt: skip
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert ("beyond the 3 actuated joints" if extra else "missing column(s) tau3") in lines[0]
    assert not (tmp_path / "x.json").exists()


def test_identified_consumers_refuse_a_chain_model(tmp_path, capsys):
    path = tmp_path / "chain.json"
    path.write_text(json.dumps({"format": "rrs-pin identified chain model 1",
                                "design": {"mechanism": "rrs_cad"}}))  # fmt: skip
    code, _, err = _run(capsys, ["--identified", str(path), "dynamics", "--law", "2",
                                 "--out", str(tmp_path / "d.csv")])  # fmt: skip
    assert code == 2
    assert err.strip().startswith("error:") and "identified on rrs_cad" in err
    assert len(err.strip().splitlines()) == 1
