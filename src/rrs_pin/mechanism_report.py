"""`rrs-pin reproduce` for any mechanism: the paper's methods on what the mechanism offers.

The symmetric 3-RRS gets the paper's full reproduction (:mod:`rrs_pin.report`). Any other
mechanism of the interface (a loaded URDF/MJCF chain, the 3-PRS, the 3-RSP) gets this
report, with the same checks where they apply and a sentence where they do not:

- the model: actuated joints, main coordinates, closures, mass, gravity, and whether the loop
  file declares sphere cones and joint friction;
- geometry: IGM → DGM round trips on poses drawn around home, the closure residual of the
  IGM configurations;
- kinematics: ``K = A⁻¹B`` (``ẋ = K q̇``) against central differences of the DGM;
- workspace: IGM sections around the home height (real joints: its limits and declared
  cones) with a figure, when the main coordinates include ``alpha``, ``beta`` and ``Z``;
- dynamics: the paper's laws 2 and 4 placed in the mechanism's workspace
  (:func:`rrs_pin.analysis.motion.placed_law`), efforts with the declared friction, the
  frictionless power balance against Pinocchio's energies, and a figure.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from rrs_pin.atomic import direct_writes, write_text_atomic

__all__ = ["reproduce_mechanism"]


def _closure_kind(c: Any) -> str:
    """``3d``, ``6d``, ``planar``, or the kind with its mask (``3d mask x y``)."""
    if c.mask is None or c.type_name == "planar":
        return str(c.type_name)
    return f"{c.kind} mask {' '.join(c.mask)}"


def _model_section(mech: Any) -> tuple[str, dict[str, Any]]:
    chain = mech.chain
    model = chain.model
    mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    cones = math.isfinite(mech.sphere_cone)
    nums = {
        "actuated": list(mech.actuated),
        "effort_units": list(mech.effort_units),
        "main_coordinates": list(mech.coordinates),
        "closures": [[c.frame_a, c.frame_b, _closure_kind(c)] for c in chain.spec.closures],
        "total_mass_kg": mass,
        "gravity_m_s2": mech.gravity.tolist(),
        "sphere_cones_declared": cones,
        "friction_declared": bool(mech.has_friction),
        "dof_tree": int(model.nv),
    }
    rows = [
        "| item | value |",
        "|---|---|",
        f"| actuated joints (n = {mech.n_actuated}) | {', '.join(mech.actuated)} |",
        f"| main coordinates (m = {mech.n_coordinates}) | {', '.join(mech.coordinates)} |",
        f"| closures | {len(chain.spec.closures)}: "
        + ", ".join(f"{c.frame_a}–{c.frame_b} ({_closure_kind(c)})" for c in chain.spec.closures)
        + " |",
        f"| tree velocities | {model.nv} |",
        f"| total mass | {mass:.4g} kg |",
        f"| gravity | {np.array2string(mech.gravity, precision=4)} m/s² |",
        f"| sphere cones | {'declared' if cones else 'none declared (real joints = limits)'} |",
        f"| joint friction | {'declared' if mech.has_friction else 'none declared (Q_f = 0)'} |",
    ]
    return "\n".join(rows) + "\n", nums


def _poses_around_home(mech: Any, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    home = mech.home()
    scale = np.where(mech.angular_coordinates, 0.15, 0.02 * max(1e-3, float(np.abs(home).max())))
    x = home + rng.uniform(-1.0, 1.0, (n, home.size)) * scale
    sol = mech.igm(x)
    return np.asarray(x[sol.valid])


def _geometry_section(mech: Any, quick: bool, seed: int) -> tuple[str, dict[str, Any]]:
    n = 20 if quick else 200
    x = _poses_around_home(mech, n, seed)
    if x.shape[0] == 0:
        return "No pose drawn around home is in the workspace.\n", {"round_trip_poses": 0}
    sol = mech.igm(x)
    back = mech.dgm(sol.q)
    ok = back.converged
    err = float(np.max(np.abs(back.x[ok] - x[ok]))) if ok.any() else math.nan
    data = mech.chain.create_data()
    resid = max(
        float(np.max(np.abs(mech.chain.closure_residual(data, c)), initial=0.0))
        for c in sol.configuration
    )
    nums = {
        "round_trip_poses": int(x.shape[0]),
        "round_trip_converged": int(np.count_nonzero(ok)),
        "round_trip_max_error": err,
        "igm_closure_residual_m": resid,
    }
    text = (
        f"IGM then DGM on {x.shape[0]} valid poses drawn around home: {int(ok.sum())} came "
        f"back on the home branch, largest coordinate error {err:.2e}; the IGM "
        f"configurations close every loop to {resid:.2e} m.\n"
    )
    return text, nums


def _kinematics_section(mech: Any, quick: bool, seed: int) -> tuple[str, dict[str, Any]]:
    x = _poses_around_home(mech, 4 if quick else 12, seed + 1)
    if x.shape[0] == 0:
        return "No pose to check.\n", {}
    worst = 0.0
    h = 1e-6
    for xi in x:
        q = mech.igm(xi).q
        m = mech.matrices(xi)
        k = np.linalg.lstsq(m.A, m.B, rcond=None)[0]
        fd = np.empty_like(k)
        for j in range(mech.n_actuated):
            e = np.zeros(mech.n_actuated)
            e[j] = h
            xp, xm = mech.dgm(q + e).x, mech.dgm(q - e).x
            fd[:, j] = (xp - xm) / (2 * h)
        worst = max(worst, float(np.max(np.abs(k - fd)) / max(1.0, float(np.abs(fd).max()))))
    text = (
        f"`ẋ = K q̇` with `K = A⁻¹B` from the closure Jacobians, against central differences "
        f"of the DGM at {x.shape[0]} poses: largest relative difference {worst:.2e}.\n"
    )
    return text, {"k_vs_dgm_fd_poses": int(x.shape[0]), "k_vs_dgm_fd_rel": worst}


def _workspace_section(mech: Any, stage: Path, quick: bool) -> tuple[str, dict[str, Any], list]:
    from rrs_pin.analysis.workspace import Grid, mechanism_scan
    from rrs_pin.viz.workspace_figures import plot_sections

    if not all(c in mech.coordinates for c in ("alpha", "beta", "Z")):
        return (
            "Not applicable: the paper's sections are in (α, β) at a height Z, and this "
            f"mechanism's main coordinates are {list(mech.coordinates)}.\n",
            {"applicable": False},
            [],
        )
    z0 = float(mech.home()[mech.coordinates.index("Z")])
    step = 6.0 if quick else 2.0
    zs = [z0 * f for f in (0.92, 0.96, 1.0)]
    grid = Grid.from_degrees(zs, (-60.0, 60.0, step), (-60.0, 60.0, step))
    scans = [mechanism_scan(mech, grid, ideal=False), mechanism_scan(mech, grid, ideal=True)]
    files = plot_sections(scans, stage / "sections.png", both=True)
    real, ideal = scans[0].area_deg2.tolist(), scans[1].area_deg2.tolist()
    rows = ["| Z [m] | real joints [deg²] | ideal joints [deg²] |", "|---|---|---|"]
    rows += [f"| {z:.4f} | {a:.0f} | {b:.0f} |" for z, a, b in zip(zs, real, ideal, strict=True)]
    cones = (
        ""
        if math.isfinite(mech.sphere_cone)
        else (
            " The loop file declares no sphere cone: the real-joint sections check the joint "
            "limits only."
        )
    )
    text = (
        f"IGM sections on a {step:g}° grid of ±60° (the mechanism's own IGM).{cones}\n\n"
        + "\n".join(rows)
        + "\n\n![sections](sections.png)\n"
    )
    return text, {"z_m": zs, "real_area_deg2": real, "ideal_area_deg2": ideal}, files


def _dynamics_section(mech: Any, stage: Path, quick: bool) -> tuple[str, dict[str, Any], list]:
    import pinocchio as pin
    from scipy.integrate import cumulative_simpson

    from rrs_pin.analysis.motion import InvalidMotion, law_motion, placed_law

    n = 61 if quick else 201
    nums: dict[str, Any] = {}
    lines = []
    files: list[str] = []
    curves = []
    for k in (2, 4):
        try:
            law = placed_law(mech, k)
        except InvalidMotion as exc:
            return f"Not applicable: {exc}.\n", {"applicable": False}, []
        mm = law_motion(mech, law, n)
        res = mech.inverse_dynamics(mm.t, mm.x, mm.xd, mm.xdd, friction=True)
        frictionless = mech.inverse_dynamics(mm.t, mm.x, mm.xd, mm.xdd, friction=False)
        configs = mech.igm(mm.x).configuration
        chain = mech.chain
        d = chain.model.createData()
        data = chain.create_data()
        ke = np.empty(n)
        pe = np.empty(n)
        for j in range(n):
            v, _ = chain.task_motion(data, configs[j], mm.xd[j], mm.xdd[j])
            ke[j] = pin.computeKineticEnergy(chain.model, d, configs[j], v)
            pe[j] = pin.computePotentialEnergy(chain.model, d, configs[j])
        work = cumulative_simpson(
            np.sum(frictionless.Q * frictionless.qd, axis=1), x=mm.t, initial=0.0
        )
        balance = float(np.max(np.abs(work - (ke + pe - ke[0] - pe[0]))))
        peaks = np.max(np.abs(res.Qm), axis=0)
        fl = res.flags.summary()
        nums[f"law{k}"] = {
            "z_m": law.z,
            "amplitude_rad": law.amplitude,
            "peak_abs_Qm": peaks.tolist(),
            "energy_balance_residual_J": balance,
            "energy_scale_J": float(np.ptp(ke + pe)),
            "friction_epsilon_rad_s": res.friction_epsilon,
            "flagged": fl["flagged"],
        }
        units = ", ".join(
            f"{j} {p:.4g} {u}"
            for j, p, u in zip(mech.actuated, peaks, mech.effort_units, strict=True)
        )
        lines.append(
            f"- law {k} at Z = {law.z:.4f} m, tilt amplitude {math.degrees(law.amplitude):.1f}°: "
            f"peak |Q_m| {units}; frictionless power balance residual {balance:.2e} J "
            f"(energy swing {np.ptp(ke + pe):.3g} J); {fl['flagged']} of {fl['samples']} "
            "samples flagged"
        )
        curves.append((k, mm.t, res.Qm))
    from rrs_pin.viz.figures import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(1, len(curves), figsize=(5.0 * len(curves), 3.6))
    for ax, (k, t, qm) in zip(np.atleast_1d(axes), curves, strict=True):
        for i, name in enumerate(mech.actuated):
            ax.plot(t, qm[:, i], label=name)
        ax.set_title(f"{mech.name}: law {k}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"Q_m [{mech.effort_units[0]}]")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend()
    files.append(str(save_figure(fig, stage / "efforts.png")))
    friction = "" if mech.has_friction else " The mechanism declares no friction: Q_f = 0."
    text = (
        "The paper's laws placed in the mechanism's workspace (projected RNEA, declared "
        f"friction).{friction}\n\n" + "\n".join(lines) + "\n\n![efforts](efforts.png)\n"
    )
    return text, nums, files


def reproduce_mechanism(
    out_dir: str | Path, mech: Any, quick: bool = False, seed: int = 0
) -> dict[str, Any]:
    """Write ``report.md``, ``report.html``, ``summary.json`` and figures for ``mech``.

    All files are made in a staging folder and moved in only when every section succeeded.
    """
    from rrs_pin.report import html_page

    out = Path(out_dir)
    created = [p for p in (out, *out.parents) if not p.exists()]
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".reproduce-", dir=out))
    writes = direct_writes()
    writes.__enter__()
    done = False
    try:
        model_md, model_n = _model_section(mech)
        geo_md, geo_n = _geometry_section(mech, quick, seed)
        kin_md, kin_n = _kinematics_section(mech, quick, seed)
        ws_md, ws_n, _ = _workspace_section(mech, stage, quick)
        dyn_md, dyn_n, _ = _dynamics_section(mech, stage, quick)
        summary = {
            "mechanism": mech.name,
            "quick": quick,
            "model": model_n,
            "geometry": geo_n,
            "kinematics": kin_n,
            "workspace": ws_n,
            "dynamics": dyn_n,
        }
        title = f"rrs-pin: {mech.name}: analysis with the paper's methods"
        text = (
            f"# {title}\n\nGenerated by `rrs-pin reproduce`"
            + (" --quick" if quick else "")
            + "; every number is in `summary.json`.\n\n## The model\n\n"
            + model_md
            + "\n## Geometric models\n\n"
            + geo_md
            + "\n## Kinematic model\n\n"
            + kin_md
            + "\n## Workspace\n\n"
            + ws_md
            + "\n## Dynamics\n\n"
            + dyn_md
            + "\n## What this report leaves out\n\n"
            "The paper's own figures (Fig. 6-9, the pseudo-ellipse, eq. 19) and the family "
            "comparison are results of the symmetric 3-RRS closed forms: `rrs-pin reproduce` "
            "without `--robot` writes them.\n"
        )
        write_text_atomic(
            stage / "summary.json", json.dumps(summary, indent=2, default=float) + "\n"
        )
        write_text_atomic(stage / "report.md", text)
        write_text_atomic(stage / "report.html", html_page(text, title))
        for f in sorted(stage.iterdir()):
            if f.is_file():
                os.replace(f, out / f.name)
        done = True
        return summary
    finally:
        writes.__exit__(None, None, None)
        shutil.rmtree(stage, ignore_errors=True)
        if not done:
            for p in created:
                try:
                    p.rmdir()
                except OSError:
                    break
