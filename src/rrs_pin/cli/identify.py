"""Subcommands ``identify``, ``excite`` and ``calibrate``: a model twin of the user's hardware."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

from rrs_pin.atomic import write_text_atomic
from rrs_pin.cli._common import (
    CliError,
    check_outputs,
    check_writable,
    finite_float,
    load_design,
    load_engine,
    load_mechanism,
    positive_int,
    print_json,
)
from rrs_pin.progress import show_progress, stages


def _positive(text: str) -> float:
    x = finite_float(text)
    if x <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0: {text!r}")
    return x


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "identify",
        epilog="examples:\n  rrs-pin identify --data meas.csv --out ident.json --json\n"
        "  rrs-pin identify --data A.csv B.csv --out ident.json",
        help="identify inertial and friction parameters from records",
    )
    p.add_argument(
        "--data",
        nargs="+",
        required=True,
        metavar="FILE.csv",
        help="records with columns t,q1,q2,q3,tau1,tau2,tau3 [s, rad, N·m]; "
        "each file has its own clock",
    )
    p.add_argument(
        "--columns",
        metavar="MAP",
        default=None,
        help="other column names, e.g. t=time,q1=enc1,tau1=m1",
    )
    p.add_argument(
        "--cutoff",
        type=_positive,
        default=2.0,
        metavar="HZ",
        help="zero-phase low-pass cutoff for the angles (default 2 Hz)",
    )
    p.add_argument(
        "--filter-torques",
        action="store_true",
        help="low-pass the torques too and decimate (motor currents with ripple)",
    )
    p.add_argument(
        "--per-joint",
        action="store_true",
        help="friction coefficients per joint (18) instead of per class (6)",
    )
    p.add_argument("--out", required=True, metavar="FILE.json", help="identified model")
    p.add_argument("--plot", metavar="FILE.png", help="residual plot (default: next to --out)")
    p.add_argument("--json", action="store_true", help="print the identified model as JSON")
    p.set_defaults(func=_identify)

    e = sub.add_parser(
        "excite",
        epilog="examples:\n  rrs-pin excite --out traj.csv --json",
        help="design an exciting trajectory for identification",
    )
    e.add_argument(
        "--out",
        required=True,
        metavar="FILE.csv",
        help="trajectory CSV: t, alpha, beta, Z, q, qd, qdd (SI)",
    )
    e.add_argument(
        "--period", type=_positive, default=5.0, metavar="S", help="period (default 5 s)"
    )
    e.add_argument(
        "--periods",
        type=positive_int,
        default=10,
        metavar="N",
        help="repetitions in the CSV (default 10)",
    )
    e.add_argument(
        "--harmonics",
        type=positive_int,
        default=4,
        metavar="H",
        help="Fourier harmonics (default 4)",
    )
    e.add_argument(
        "--qd-max",
        type=_positive,
        default=2.0,
        metavar="RAD_S",
        help="crank speed limit (default 2 rad/s)",
    )
    e.add_argument(
        "--rate",
        type=_positive,
        default=200.0,
        metavar="HZ",
        help="CSV sample rate (default 200 Hz)",
    )
    e.add_argument(
        "--evaluations",
        type=positive_int,
        default=600,
        metavar="N",
        help="optimiser evaluations per start (default 600; the 3-RRS's optimiser: on another "
        "mechanism excite takes the best of 6 seeded starts and does not use it)",
    )
    e.add_argument("--seed", type=int, default=0, help="random starts seed (default 0)")
    e.add_argument("--json", action="store_true", help="print the figures as JSON")
    e.set_defaults(func=_excite)

    c = sub.add_parser(
        "calibrate",
        epilog="examples:\n  rrs-pin calibrate --data pointing.csv --out calib.json --json",
        help="geometric calibration from pointing measurements",
    )
    c.add_argument(
        "--data",
        required=True,
        metavar="FILE.csv",
        help="pointing CSV: q1,q2,q3 [rad], bx,by,bz (measured boresight, base frame)",
    )
    c.add_argument(
        "--fix",
        nargs="*",
        default=["R"],
        metavar="NAME",
        help="parameters held nominal (default R; choose among dq1 dq2 dq3 R L l r tilt_x tilt_y)",
    )
    c.add_argument("--out", required=True, metavar="FILE.json", help="calibration result")
    c.add_argument("--json", action="store_true", help="print the result as JSON")
    c.set_defaults(func=_calibrate)


def _warned(caught: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in caught]


def _closed_form(args: argparse.Namespace) -> bool:
    """The options select the symmetric 3-RRS of the closed forms (the default ``--design``,
    or a robot that is numerically one): the 3-RRS identification; else any mechanism's."""
    return load_mechanism(args).chain is None


def _identify(args: argparse.Namespace) -> int:
    from rrs_pin.analysis.ident_data import parse_column_map, prepare_records, read_record
    from rrs_pin.analysis.identification import identify

    if not _closed_form(args):
        return _identify_mechanism(args)
    design = load_design(args)
    out = check_writable(args.out)
    plot_arg = args.plot if args.plot else str(Path(args.out).with_suffix("")) + "_residuals.png"
    out, plot_p = check_outputs(out, plot_arg)
    plot = plot_p if plot_p is not None else Path(plot_arg)
    cmap = parse_column_map(args.columns)
    with stages("identify", len(args.data) + 3, show_progress(args.json)) as stage:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            records = []
            for path in args.data:
                stage(f"read {Path(path).name}")
                records.append(read_record(path, cmap))
            stage("filter and differentiate")
            data = prepare_records(
                design, records, cutoff=args.cutoff, filter_torques=args.filter_torques
            )
            stage("least squares and friction loads")
            res = identify(design, data, per_joint=args.per_joint)
        model = res.model
        stage("write")
        try:
            model.save(out)
            from rrs_pin.viz.identification_figures import plot_residuals

            plot_residuals(res, plot)
        except OSError as exc:
            raise CliError(f"cannot write output: {exc.strerror or exc}") from None
    messages = _warned(caught)
    for m in messages:
        print(f"warning: {m}", file=sys.stderr)
    if args.json:
        print_json({**model.to_dict(), "out": str(out), "plot": str(plot), "warnings": messages})
        return 0
    fit = model.fit
    print(f"wrote {out} and {plot}")
    state = "converged" if fit["converged"] else "NOT converged"
    print(
        f"{fit['samples']} samples, {fit['parameters_identified']} parameters, "
        f"{fit['iterations']} load iterations ({state})"
    )
    print(
        f"RMS residual [N·m] = {fit['rms_residual_total_Nm']:.4g} (nominal model: "
        f"{fit['rms_nominal_error_total_Nm']:.4g}); condition number (scaled) = "
        f"{fit['condition_number_scaled']:.4g}"
    )
    print("base parameters (value ± std = meaning):")
    for n, mn, v, s in zip(
        model.base_names, model.base_meanings, model.base_values, model.base_std, strict=True
    ):
        print(f"  {n:16s} {v:12.6g} ± {s:.3g}   = {mn}")
    print("friction (c [N·m·s/rad], mu [-]):")
    for n, v, s in zip(
        model.friction_names, model.friction_values, model.friction_std, strict=True
    ):
        print(f"  {n:16s} {v:12.6g} ± {s:.3g}")
    return 0


def _identify_mechanism(args: argparse.Namespace) -> int:
    """``identify`` on any mechanism (:mod:`rrs_pin.analysis.chain_identification`)."""
    from rrs_pin.analysis.chain_identification import (
        identify_mechanism,
        prepare_mechanism_records,
    )
    from rrs_pin.analysis.ident_data import parse_column_map, read_record, record_columns

    mech = load_engine(args)
    out = check_writable(args.out)
    plot_arg = args.plot if args.plot else str(Path(args.out).with_suffix("")) + "_residuals.png"
    out, plot_p = check_outputs(out, plot_arg)
    plot = plot_p if plot_p is not None else Path(plot_arg)
    cmap = parse_column_map(args.columns, record_columns(mech.n_actuated))
    with stages("identify", len(args.data) + 3, show_progress(args.json)) as stage:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            records = []
            for path in args.data:
                stage(f"read {Path(path).name}")
                records.append(read_record(path, cmap, actuated=mech.actuated))
            stage("filter and differentiate")
            data = prepare_mechanism_records(
                mech, records, cutoff=args.cutoff, filter_torques=args.filter_torques
            )
            stage("least squares and friction loads")
            res = identify_mechanism(mech, data, per_joint=args.per_joint)
        model = res.model
        stage("write")
        try:
            model.save(out)
            from rrs_pin.viz.identification_figures import plot_residuals

            plot_residuals(res, plot)
        except OSError as exc:
            raise CliError(f"cannot write output: {exc.strerror or exc}") from None
    messages = _warned(caught)
    for m in messages:
        print(f"warning: {m}", file=sys.stderr)
    if args.json:
        print_json({**model.to_dict(), "out": str(out), "plot": str(plot), "warnings": messages})
        return 0
    _print_fit(model, out, plot)
    return 0


def _print_fit(model: Any, out: Path, plot: Path) -> None:
    fit = model.fit
    print(f"wrote {out} and {plot}")
    state = "converged" if fit["converged"] else "NOT converged"
    print(
        f"{fit['samples']} samples, {fit['parameters_identified']} parameters, "
        f"{fit['iterations']} load iterations ({state})"
    )
    print(
        f"RMS residual [N·m] = {fit['rms_residual_total_Nm']:.4g} (nominal model: "
        f"{fit['rms_nominal_error_total_Nm']:.4g}); condition number (scaled) = "
        f"{fit['condition_number_scaled']:.4g}"
    )
    print("base parameters (value ± std = meaning):")
    for n, mn, v, s in zip(
        model.base_names, model.base_meanings, model.base_values, model.base_std, strict=True
    ):
        print(f"  {n:16s} {v:12.6g} ± {s:.3g}   = {mn}")
    print("friction (c [N·m·s/rad], mu [-]):")
    for n, v, s in zip(
        model.friction_names, model.friction_values, model.friction_std, strict=True
    ):
        print(f"  {n:16s} {v:12.6g} ± {s:.3g}")


def _excite_mechanism(args: argparse.Namespace) -> int:
    """``excite`` on any mechanism (:mod:`rrs_pin.analysis.chain_excitation`)."""
    from rrs_pin.analysis.chain_excitation import design_chain_excitation

    mech = load_engine(args)
    out = check_writable(args.out)
    if args.harmonics < 2:
        raise CliError(
            "--harmonics must be >= 2 (the first harmonic is fixed by the rest conditions)"
        )
    res = design_chain_excitation(
        mech,
        period=args.period,
        harmonics=args.harmonics,
        periods=args.periods,
        qd_max=args.qd_max,
        seed=args.seed,
    )
    try:
        write_text_atomic(out, res.to_csv(args.rate))
    except OSError as exc:
        raise CliError(f"cannot write {out}: {exc.strerror or exc}") from None
    summary: dict[str, Any] = {**res.summary(), "csv": str(out)}
    if args.json:
        print_json(summary)
        return 0
    print(f"wrote {out} ({res.trajectory.duration:.6g} s at {args.rate:.6g} Hz)")
    print(
        f"condition number = {res.condition:.4g} (worst start {res.condition_initial:.4g}); "
        f"max |qd| = {res.max_qd:.3g}"
    )
    return 0


def _excite(args: argparse.Namespace) -> int:
    from rrs_pin.analysis.excitation import design_excitation

    if not _closed_form(args):
        return _excite_mechanism(args)
    design = load_design(args)
    out = check_writable(args.out)
    if args.harmonics < 2:
        raise CliError(
            "--harmonics must be >= 2 (the first harmonic is fixed by the rest conditions)"
        )
    res = design_excitation(
        design,
        period=args.period,
        harmonics=args.harmonics,
        periods=args.periods,
        qd_max=args.qd_max,
        max_evaluations=args.evaluations,
        seed=args.seed,
    )
    try:
        write_text_atomic(out, res.to_csv(args.rate))
    except OSError as exc:
        raise CliError(f"cannot write {out}: {exc.strerror or exc}") from None
    summary: dict[str, Any] = {**res.summary(), "csv": str(out)}
    if args.json:
        print_json(summary)
        return 0
    print(f"wrote {out} ({res.trajectory.duration:.6g} s at {args.rate:.6g} Hz)")
    print(
        f"condition number = {res.condition:.4g} (best start {res.condition_initial:.4g}); "
        f"max |qd| = {res.max_qd:.3g} rad/s; max sphere angle = {res.max_sphere_angle:.4g} rad"
    )
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from rrs_pin.analysis.calibration import CALIBRATION_PARAMETERS, calibrate, read_pointing

    design = load_design(args)
    out = check_writable(args.out)
    for f in args.fix:
        if f not in CALIBRATION_PARAMETERS:
            raise CliError(
                f"--fix: unknown parameter {f!r} (use {' '.join(CALIBRATION_PARAMETERS)})"
            )
    res = calibrate(design, read_pointing(args.data), fixed=tuple(args.fix))
    try:
        res.save(out)
    except OSError as exc:
        raise CliError(f"cannot write {out}: {exc.strerror or exc}") from None
    if not res.converged:
        print(
            f"warning: the calibration did not converge ({res.iterations} Gauss-Newton "
            "iterations): the values are not a solution",
            file=sys.stderr,
        )
    for combo in res.unidentifiable:
        text = " + ".join(f"{v:.4g} {k}" for k, v in combo.items())
        print(f"warning: unidentifiable combination (kept nominal): {text}", file=sys.stderr)
    if args.json:
        print_json({**res.to_dict(), "out": str(out)})
        return 0
    print(f"wrote {out}")
    print(
        f"pointing error RMS [rad]: before {res.rms_before:.4g}, after {res.rms_after:.4g} "
        f"({res.measurements} measurements)"
    )
    for n, a, v, s in zip(res.names, res.nominal, res.values, res.std, strict=True):
        tag = " (fixed)" if n in res.fixed else ""
        print(f"  {n:7s} {a:10.6g} -> {v:10.6g} ± {s:.3g}{tag}")
    return 0
