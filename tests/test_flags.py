"""Samples outside the real-joint workspace or near a singularity are flagged, never silent
(issue 11, class 2): law 2 against an independent computation of the sphere angles."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import fsolve

from rrs_pin import Design
from rrs_pin.analysis.sample_flags import SINGULARITY_RCOND, sample_flags
from rrs_pin.analysis.trajectory import paper_law, sample
from rrs_pin.cli import main
from rrs_pin.mechanisms.rrs.assembly import solve_dgm

D = Design.paper()
DELTAS = (0.0, 2 * math.pi / 3, 4 * math.pi / 3)


def _rot(a, b, g):
    ca, sa, cb, sb, cg, sg = (f(x) for x in (a, b, g) for f in (math.cos, math.sin))
    return (
        np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        @ np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
        @ np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]])
    )


def independent_legs(design, a, b, z):
    """(q, u, theta) per leg from SPEC §3-4, with the secondary coordinates solved
    numerically (each guiding point in its leg plane)."""
    e_r = [np.array([math.cos(d), math.sin(d), 0.0]) for d in DELTAS]
    e_t = [np.array([-math.sin(d), math.cos(d), 0.0]) for d in DELTAS]

    def plane(v):
        rot = _rot(a, b, v[2])
        return [e_t[i] @ (np.array([v[0], v[1], z]) + rot @ (design.r * e_r[i])) for i in range(3)]

    x, y, g = fsolve(plane, np.zeros(3), xtol=1e-12)
    assert max(abs(v) for v in plane([x, y, g])) < 1e-12
    rot = _rot(a, b, g)
    u0 = math.acos((design.R - design.r) / design.l)
    q, u, th = [], [], []
    for i in range(3):
        pa = np.array([x, y, z]) + rot @ (design.r * e_r[i])
        rho, zi = pa @ e_r[i], pa[2]
        ca, cb = 2 * design.L * (rho - design.R), -2 * design.L * zi
        cc = design.l**2 - design.L**2 - (rho - design.R) ** 2 - zi**2
        qi = math.atan2(cb, ca) - math.acos(cc / math.hypot(ca, cb))
        qi = (qi + math.pi) % (2 * math.pi) - math.pi
        ui = math.atan2(zi - design.L * math.sin(qi), design.R - design.L * math.cos(qi) - rho)
        e_u = np.array([e_r[i][0] * math.cos(ui), e_r[i][1] * math.cos(ui), -math.sin(ui)])
        e_0 = np.array([e_r[i][0] * math.cos(u0), e_r[i][1] * math.cos(u0), -math.sin(u0)])
        th.append(math.acos(min(1.0, max(-1.0, float(e_u @ rot @ e_0)))))
        q.append(qi)
        u.append(ui)
    return np.array(q), np.array(u), np.array(th)


def test_law_2_samples_outside_the_cone_are_flagged(tmp_path, capsys):
    n = 41
    _, mm = sample(paper_law(2), n)
    theta_ref = np.array([max(independent_legs(D, *x)[2]) for x in mm.x])
    outside = int(np.count_nonzero(theta_ref > D.theta0))
    assert 5 < outside < n  # the paper's law leaves the 45 degree cone on a large share
    assert math.degrees(theta_ref.max()) == pytest.approx(48.9, abs=0.1)  # SPEC §8: ≈ 49°

    csv = tmp_path / "k2.csv"
    argv = ["dynamics", "--law", "2", "--samples", str(n), "--out", str(csv), "--json"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    assert summary["flags"]["outside_sphere_cone"] == outside
    warning = cap.err.strip()
    assert warning.startswith(f"warning: {outside} of {n} samples of law 2") and "\n" not in warning
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    tab = np.loadtxt(lines[1:], delimiter=",")
    np.testing.assert_allclose(tab[:, header.index("sphere_angle_max")], theta_ref, atol=1e-9)


def test_conditioning_columns_against_a_finite_difference_dgm():
    """cond_B from the crank/rod angles and cond_A from A = B K⁻¹ with K = ∂x/∂q of the DGM."""
    poses = [(0.2, -0.1, 0.85), (0.0, 0.4, 0.8), (-0.3, 0.25, 0.7)]
    fl = sample_flags(D, poses)
    for k, (a, b, z) in enumerate(poses):
        q, u, _ = independent_legs(D, a, b, z)
        big_b = D.L * D.l * np.diag(np.sin(u - q))
        assert fl.cond_B[k] == pytest.approx(1.0 / np.min(np.abs(np.sin(u - q))), rel=1e-8)
        h = 1e-6
        cols = []
        for e in np.eye(3):
            rp, rm = solve_dgm(D, q + h * e, ideal=True), solve_dgm(D, q - h * e, ideal=True)
            cols.append(np.array([rp.alpha - rm.alpha, rp.beta - rm.beta, rp.z - rm.z]) / (2 * h))
        big_a = big_b @ np.linalg.inv(np.column_stack(cols))
        sv = np.linalg.svd(big_a @ np.diag([1.0, 1.0, D.r]), compute_uv=False)
        assert fl.cond_A[k] == pytest.approx(sv[0] / sv[-1], rel=1e-5)


def test_near_a_singularity_is_flagged_not_silent():
    # legs almost stretched: crank and rod nearly collinear (type 1)
    z = D.z_max_paper * (1 - 1e-9)
    fl = sample_flags(D, [(0.0, 0.0, z), (0.0, 0.0, 0.85)])
    assert list(fl.near_singularity) == [True, False]
    assert fl.cond_B[0] > 1.0 / SINGULARITY_RCOND
    assert "near a singularity" in fl.warning()
    # a pose no leg reaches: flagged, infinite conditioning, NaN angle
    out = sample_flags(D, [(0.0, 0.0, 1.2)])
    assert out.outside_cone[0] and np.isinf(out.cond_A[0]) and np.isnan(out.sphere_angle_max[0])


def test_report_counts_law_samples_outside_the_cone(tmp_path):
    from rrs_pin.report import _law_flags

    flags = _law_flags(D, 0.85, 41)
    _, mm = sample(paper_law(2), 41)
    ref = sum(max(independent_legs(D, *x)[2]) > D.theta0 for x in mm.x)
    assert flags["2"]["outside_sphere_cone"] == ref


def test_custom_design_report_is_titled_for_it(tmp_path, monkeypatch):
    import rrs_pin.report as report_mod
    from rrs_pin.report import reproduce

    small = Design(R=0.3, L=0.25, l=0.4, r=0.12)
    # the families section compares the shipped mechanisms, whatever the design (its run is
    # tests/test_report.py's); the sections that depend on the design all run here
    sections = [s for s in report_mod.SECTIONS if s is not report_mod.families_section]
    monkeypatch.setattr(report_mod, "SECTIONS", sections)
    reproduce(tmp_path / "r", small, quick=True, progress=False)
    md = (tmp_path / "r" / "report.md").read_text()
    assert md.startswith("# rrs-pin: a custom 3-RRS design: analysis with the paper")
    assert "| R | base radius [m] | 0.3 | 0.45 |" in md
    assert "0.264575" not in md  # the paper's Z_min belongs to the paper's design
    assert "9.97e-03 |" not in md  # no pseudo-ellipse comparison for another design
    assert "out of this design's reach" in md  # the laws moved to a reachable height


@pytest.mark.parametrize("command", ["igm", "statics"])
def test_a_flagged_robot_pose_is_said_once_and_where_its_flags_are(command, capfd):
    """A CAD pose beyond its loop file's 45° sphere cone: one warning line, which points at the
    JSON flags (a single pose writes no CSV), not two."""
    cad = str(Path(__file__).resolve().parents[1] / "models" / "urdf" / "rrs_cad.urdf")
    argv = ["--robot", cad, command, "0.5", "0.4", "0.85", "--json"]
    assert main(argv) == 0
    out, err = capfd.readouterr()
    lines = [x for x in err.splitlines() if "outside the real-joint workspace" in x]
    assert len(lines) == 1, err
    assert "CSV" not in lines[0] and "45 deg sphere cone" in lines[0], lines[0]
    assert json.loads(out)["flags"]
