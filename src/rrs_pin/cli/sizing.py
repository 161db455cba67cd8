"""Subcommands ``statics``, ``wind``, ``stow``, ``budget`` and ``size``: loads, wind, stiffness,
the pointing budget and the drive selection."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from rrs_pin.cli._common import (
    CliError,
    check_writable,
    finite_float,
    law_number,
    load_engine,
    load_identified,
    print_json,
)
from rrs_pin.progress import show_progress, stages


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "statics",
        epilog="examples:\n  rrs-pin statics 10 -5 0.85 --deg --wrench 0 0 -50 0 0 0 --json",
        help="holding torques and joint forces under gravity and a wrench",
    )
    p.add_argument(
        "coords",
        type=finite_float,
        nargs="+",
        metavar="C",
        help="the pose: alpha beta Z for the 3-RRS [rad or deg with --deg, m]; with --robot, "
        "the C1 ... Cm of its loop file's main_coordinates",
    )
    p.add_argument("--deg", action="store_true", help="angles in degrees")
    p.add_argument(
        "--wrench",
        type=finite_float,
        nargs=6,
        metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
        help="external force [N] and moment [N·m] at the platform centre o, base axes",
    )
    p.add_argument(
        "--model", "--variant", choices=("paper", "full"), default="paper", help="model variant"
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units, radians)")
    p.set_defaults(func=_statics)

    p = sub.add_parser(
        "wind",
        epilog="examples:\n  rrs-pin wind 0 30 0.85 --deg --speed 20 --direction 180",
        help="drive torques and joint loads in a steady wind",
    )
    _pose_args(p)
    _wind_args(p, required=True)
    p.add_argument("--json", action="store_true", help="print JSON (SI units, radians)")
    p.set_defaults(func=_wind)

    p = sub.add_parser(
        "stow",
        epilog="examples:\n  rrs-pin stow --all-directions --plot stow.png --json",
        help="stow orientation minimising the peak drive torque in wind",
    )
    _wind_args(p, required=False, all_tables=True)
    p.add_argument(
        "--all-directions",
        action="store_true",
        help="hold whatever the wind direction (envelope of 16 directions)",
    )
    p.add_argument(
        "--z",
        type=finite_float,
        default=None,
        help="platform height [m] (default 0.85, or the home height of a mechanism that does "
        "not reach 0.85 m at alpha = beta = 0)",
    )
    p.add_argument(
        "--step", type=finite_float, default=5.0, help="search grid spacing [deg] (default 5)"
    )
    p.add_argument(
        "--plot", metavar="PNG", help="maps of the peak drive torque: gravity alone vs the wind"
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units, radians)")
    p.set_defaults(func=_stow)

    p = sub.add_parser(
        "wind-day",
        epilog="examples:\n  rrs-pin wind-day --date 2026-06-21 --gusts 12 --json",
        help="drive torques along a sun-tracking day in a wind series",
    )
    p.add_argument("--date", required=True, metavar="YYYY-MM-DD", help="local day")
    series = p.add_mutually_exclusive_group(required=True)
    series.add_argument("--speed", type=finite_float, help="steady wind speed [m/s]")
    series.add_argument("--gusts", type=finite_float, metavar="MEAN", help="Kaimal gusts [m/s]")
    series.add_argument("--series", metavar="CSV", help="wind series CSV: t,speed,direction_deg")
    p.add_argument("--direction", type=finite_float, default=180.0, help="wind from [deg]")
    p.add_argument(
        "--dt", type=finite_float, default=60.0, help="series spacing [s] (steady/gusts)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the gusts")
    p.add_argument("--lat", type=finite_float, default=46.77, help="site latitude [deg]")
    p.add_argument("--lon", type=finite_float, default=23.6, help="site longitude [deg]")
    p.add_argument("--tz", default="Europe/Bucharest", help="IANA time zone of the site")
    p.add_argument(
        "--z",
        type=finite_float,
        default=None,
        help="platform height [m] (default 0.85, or the home height of a mechanism that does "
        "not reach 0.85 m at alpha = beta = 0)",
    )
    _payload_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_wind_day)

    p = sub.add_parser(
        "budget",
        epilog="examples:\n  rrs-pin budget --target 0.4 --speed 20 --json",
        help="boresight pointing-error budget against a target",
    )
    p.add_argument("--target", type=finite_float, required=True, help="accuracy target [deg]")
    p.add_argument(
        "--z",
        type=finite_float,
        default=None,
        help="platform height [m] (default 0.85, or the home height of a mechanism that does "
        "not reach 0.85 m at alpha = beta = 0)",
    )
    p.add_argument("--step", type=finite_float, default=10.0, help="pose grid spacing [deg]")
    _drive_args(p)
    p.add_argument("--speed", type=finite_float, help="add a steady wind of this speed [m/s]")
    p.add_argument("--direction", type=finite_float, default=180.0, help="wind from [deg]")
    _payload_args(p, all_tables=True)
    p.add_argument("--plot", metavar="PNG", help="map of the compliance pointing error")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_budget)

    p = sub.add_parser("size", help="feasible motor + gear pairs per leg for a duty")
    p.add_argument(
        "--catalogue", required=True, metavar="FILE", help="catalogue TOML (or 'example')"
    )
    p.add_argument(
        "--duty",
        nargs="+",
        required=True,
        metavar="DUTY",
        help="sun-year (a year of sun tracking) or law K (the paper's law K)",
    )
    p.add_argument(
        "--wind",
        type=finite_float,
        nargs="+",
        metavar=("SPEED", "DIR"),
        help="operational wind added to the duty: speed [m/s] and direction it blows from "
        "[deg from north] (default 180)",
    )
    p.add_argument(
        "--survival",
        type=finite_float,
        metavar="SPEED",
        help="also hold the stow pose in a survival wind of this speed [m/s], any direction",
    )
    p.add_argument(
        "--law-amplitude",
        type=finite_float,
        default=30.0,
        metavar="DEG",
        help="law K: amplitude a of alpha and beta [deg] (the paper's: 30), e.g. smaller for a "
        "mechanism whose workspace is smaller",
    )
    p.add_argument("--lat", type=finite_float, default=46.77, help="site latitude [deg]")
    p.add_argument("--lon", type=finite_float, default=23.6, help="site longitude [deg]")
    p.add_argument("--tz", default="Europe/Bucharest", help="IANA time zone of the site")
    p.add_argument("--year", type=int, default=2026, help="year of the sun-year duty")
    p.add_argument("--day-step", type=int, default=7, help="sun-year: every N-th day")
    p.add_argument(
        "--z",
        type=finite_float,
        default=None,
        help="platform height [m] (default 0.85, or the home height of a mechanism that does "
        "not reach 0.85 m at alpha = beta = 0)",
    )
    p.add_argument(
        "--gusts",
        action="store_true",
        help="--wind as the mean of Kaimal gusts (IEC 61400-1, seed 0) instead of steady",
    )
    _payload_args(p, all_tables=True)
    p.add_argument("--plot", metavar="PNG", help="required/rated of the chosen pair per leg")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_size)


# ----------------------------------------------------------------------------- arguments
def _pose_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "alpha",
        type=finite_float,
        help="alpha, the platform's rotation about the base x axis [rad, or deg with --deg]",
    )
    p.add_argument(
        "beta",
        type=finite_float,
        help="beta, the rotation about the rotated y axis [rad, or deg with --deg]",
    )
    p.add_argument("z", type=finite_float, metavar="Z", help="height of the platform centre [m]")
    p.add_argument("--deg", action="store_true", help="angles in degrees")


def _payload_args(p: argparse.ArgumentParser, mount: bool = True, all_tables: bool = False) -> None:
    p.add_argument(
        "--payload",
        choices=("dish", "panel"),
        default=None,
        help="payload kind (default: the kind of the --coefficients table, else dish)",
    )
    p.add_argument(
        "--diameter", type=finite_float, default=0.6, help="dish diameter / panel side [m]"
    )
    p.add_argument(
        "--offset",
        type=finite_float,
        default=0.136,
        help="height of the aerodynamic reference point above o [m]",
    )
    extra = " or 'all' (every shipped table, with the spread of the result)" if all_tables else ""
    p.add_argument(
        "--coefficients",
        metavar="NAME|FILE",
        help="wind coefficient table: a shipped name (andrew-solid, andrew-grid, andrew-radome, "
        "andrew-shielded, en1991-signboard, en1991-canopy; docs/wind.md) or a CSV file" + extra,
    )
    if mount:
        p.add_argument("--mount", default="wall", help="base mount: wall, roof or AZ,TILT[,ROLL]")


def _wind_args(p: argparse.ArgumentParser, required: bool, all_tables: bool = False) -> None:
    p.add_argument(
        "--speed",
        type=finite_float,
        required=required,
        default=None,
        help="wind speed [m/s] (stow default: 44.1, the survival case)",
    )
    p.add_argument(
        "--direction", type=finite_float, default=180.0, help="azimuth the wind blows from [deg]"
    )
    p.add_argument("--density", type=finite_float, default=1.225, help="air density [kg/m^3]")
    _payload_args(p, all_tables=all_tables)


def _drive_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--gear-stiffness", type=finite_float, default=2.0e4, help="gear stiffness [N·m/rad]"
    )
    p.add_argument("--backlash", type=finite_float, default=0.05, help="gear backlash [deg]")
    p.add_argument(
        "--encoder-bits", type=int, default=17, help="encoder resolution at the crank [bits]"
    )
    p.add_argument("--crank-ei", type=finite_float, help="crank bending stiffness E I [N·m²]")


def _angles(args: argparse.Namespace) -> tuple[float, float]:
    conv = math.radians if args.deg else float
    return conv(args.alpha), conv(args.beta)


def _tables(args: argparse.Namespace, allow_all: bool = False) -> list[Any]:
    """The coefficient tables of ``--coefficients``: [None] (the payload's default), one
    table, or with ``all`` every shipped table (of the ``--payload`` kind when given)."""
    spec = getattr(args, "coefficients", None)
    if spec is None:
        return [None]
    if spec == "all":
        if not allow_all:
            raise CliError(f"--coefficients all is for stow, size and budget, not {args.command}")
        from rrs_pin.apps.wind_coefficients import shipped_tables

        kind = getattr(args, "payload", None)
        return [t for t in shipped_tables().values() if kind in (None, t.payload)]
    from rrs_pin.apps.wind_coefficients import resolve_table

    return [resolve_table(spec)]


def _payload(args: argparse.Namespace, table: Any = False) -> Any:
    """The payload of the arguments, with ``table`` (default: the one of ``--coefficients``)."""
    from rrs_pin.apps.wind import Payload

    if table is False:
        table = _tables(args)[0]
    kind: Any = args.payload or (table.payload if table is not None and table.payload else "dish")
    return Payload(kind, args.diameter, args.offset, table)


def _table_name(payload: Any) -> str:
    return str(payload.coefficients.name)


def _per_table(args: argparse.Namespace, run: Any, key: str, unit: str) -> dict[str, Any] | None:
    """With ``--coefficients all``: ``run(payload)`` (a JSON-ready dict) for every shipped
    table, and the spread of ``key`` between them; None for a single table."""
    if getattr(args, "coefficients", None) != "all":
        return None
    from rrs_pin.apps.wind_coefficients import spread

    results = {}
    for table in _tables(args, allow_all=True):
        pl = _payload(args, table)
        results[table.name] = {"payload": pl.kind, "source": table.source, **run(pl)}
    values = {k: v[key] for k, v in results.items() if v.get(key) is not None}
    return {
        "coefficients": results,
        f"spread_{key}": spread(values) if values else None,
        "spread_unit": unit,
    }


def _print_per_table(out: dict[str, Any], key: str) -> None:
    for name, r in out["coefficients"].items():
        v = r.get(key)
        print(f"  {name:18s} ({r['payload']}): {key} = {'-' if v is None else f'{v:.4g}'}")
    s = out[f"spread_{key}"]
    if s is not None:
        ratio = "" if s["max_over_min"] is None else f", max/min {s['max_over_min']:.3g}"
        print(
            f"  spread: {s['min']:.4g} ({s['min_table']}) ... {s['max']:.4g} ({s['max_table']})"
            f", range {s['range']:.4g} {out['spread_unit']}{ratio}"
        )


def _mount(args: argparse.Namespace) -> Any:
    from rrs_pin.apps.pointing import Mount

    return Mount.from_spec(args.mount)


# ----------------------------------------------------------------------------- mechanism
def _engine(args: argparse.Namespace) -> Any:
    """The mechanism of the global options (any loaded robot or shipped family)."""
    return load_engine(args)


PAPER_Z = 0.85
"""Default height [m] of the orientation sections and duties: the paper's laws' height."""


def _height(mech: Any, z: float | None) -> float:
    """``--z``, or by default the paper's 0.85 m, or the home height of a mechanism that does
    not reach 0.85 m at α = β = 0."""
    import numpy as np

    if z is not None:
        return float(z)
    if "Z" not in mech.coordinates:
        raise CliError(f"{mech.name} has no main coordinate Z (its coordinates are "
                       f"{', '.join(mech.coordinates)})")  # fmt: skip
    if bool(np.all(mech.igm(mech.pose_from(alpha=0.0, beta=0.0, Z=PAPER_Z)).valid)):
        return PAPER_Z
    return float(mech.home()[mech.coordinates.index("Z")])


def _pose(mech: Any, args: argparse.Namespace) -> Any:
    a, b = _angles(args)
    try:
        return mech.pose_from(alpha=a, beta=b, Z=args.z)
    except ValueError as exc:
        raise CliError(f"{exc}: this command takes alpha, beta and Z") from None


def _flag_warning(flags: Any, what: str, tail: str) -> None:
    """One ``warning:`` line on standard error when a pose is flagged."""
    text = flags.warning(what, where=None)
    if text is not None:
        print(f"{text}: {tail}", file=sys.stderr)


def _workspace_keys(sol: Any) -> dict[str, Any]:
    """JSON keys of a single pose's workspace check (added to the loads)."""
    import numpy as np

    return {"in_workspace": bool(np.all(sol.valid)), "flags": sol.flags.summary()}


def _single_pose(mech: Any, x: Any, sol: Any) -> None:
    """Refuse a pose whose loops do not close; warn once when it is outside the workspace."""
    import numpy as np

    from rrs_pin.analysis.statics import require_closed

    if not bool(np.all(sol.closed)):
        require_closed(mech, x)
    _flag_warning(sol.flags, "poses", "the loads are computed all the same")


# ----------------------------------------------------------------------------- commands
def _statics_json(res: Any, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    out = res.detail.summary(0)
    out.update(_workspace_keys(res))
    if extra:
        out.update(extra)
    return out


_LOAD_COLUMNS = (
    ("V_N", "V [N]", 10, 3),
    ("H_N", "H [N]", 10, 3),
    ("sphere_load_N", "|A| [N]", 9, 3),
    ("crank_bearing_load_N", "|B| [N]", 9, 3),
    ("knee_load_N", "|C| [N]", 9, 3),
)


def _print_statics(res: Any, title: str) -> None:
    s = res.detail.summary(0)
    cols = [c for c in _LOAD_COLUMNS if c[0] in s]
    units = s.get("effort_units", ["N·m"] * len(s["tau_Nm"]))
    unit = units[0] if len(set(units)) == 1 else "N·m|N"
    print(title)
    if len(cols) == len(_LOAD_COLUMNS) and unit == "N·m":
        print("  leg   tau [N·m]    V [N]      H [N]   |A| [N]   |B| [N]   |C| [N]")
    else:
        print(f"  leg   tau [{unit}]" + "".join(f" {h:>{w}s}" for _, h, w, _ in cols))
    for i in range(len(s["tau_Nm"])):
        row = f"  {i + 1}  {s['tau_Nm'][i]:10.4f}"
        row += "".join(f" {s[k][i]:{w}.{d}f}" for k, _, w, d in cols)
        print(row)
    if "V_N" in s:
        print(
            "  V: force of the rod on the platform along A->C (> 0: tension); H: normal to the "
            "leg plane (the joint axis e_t); A, B, C: sphere, crank-bearing and knee loads"
        )


def _statics(args: argparse.Namespace) -> int:
    from rrs_pin.mechanisms.generic import ChainMechanism

    mech = _engine(args)
    if type(mech) is ChainMechanism:  # a generic loaded chain (a family keeps its report)
        return _robot_statics(args, mech)
    if len(args.coords) != 3:
        raise CliError(
            f"{mech.name} has 3 main coordinates (alpha, beta, Z): statics takes 3 values, "
            f"got {len(args.coords)}"
        )
    args.alpha, args.beta, args.z = args.coords
    a, b = _angles(args)
    x = _pose(mech, args)
    res = mech.statics(x, args.wrench, joint_loads=True)
    _single_pose(mech, x, res)
    if args.json:
        print_json(_statics_json(res))
    else:
        _print_statics(res, f"statics at alpha={a:.6g} rad, beta={b:.6g} rad, Z={args.z:.6g} m")
    return 0


def _robot_statics(args: argparse.Namespace, mech: Any) -> int:
    """``--robot R statics C1 ... Cm``: the holding efforts of any loaded chain."""
    import numpy as np

    from rrs_pin.cli.geometry import _robot_print, _robot_report

    vals = np.asarray(args.coords, dtype=float)
    if vals.size != mech.n_coordinates:
        raise CliError(
            f"{mech.name} has {mech.n_coordinates} main coordinates {list(mech.coordinates)}: "
            f"statics takes {mech.n_coordinates} values, got {vals.size}"
        )
    if args.deg:
        vals = np.where(mech.angular_coordinates, np.radians(vals), vals)
    res = mech.statics(vals, args.wrench, joint_loads=True)
    _single_pose(mech, vals, res)
    chain = mech.chain
    sol = chain.igm(chain.create_data(), vals)  # the configuration the efforts hold
    out = _robot_report(mech, sol.q, "working mode")
    out["tau"] = dict(zip(mech.actuated, np.asarray(res.tau, dtype=float).tolist(), strict=True))
    out["effort_units"] = dict(zip(mech.actuated, mech.effort_units, strict=True))
    out["wrench"] = [0.0] * 6 if args.wrench is None else [float(w) for w in args.wrench]
    legacy = _statics_json(res)  # the keys every mechanism's statics has (q: issue 19's)
    for key in ("model", "tau_Nm", "in_workspace"):
        out[key] = legacy[key]
    _robot_print(args, mech, out, "statics", sample_warning=False)  # said by _single_pose
    if args.json:
        return 0
    for name, tau in out["tau"].items():
        print(f"  tau {name:>8} = {tau:.6f} [{out['effort_units'][name]}]")
    return 0


def _wind_case(args: argparse.Namespace, speed: float) -> Any:
    from rrs_pin.apps.wind import WindCase

    return WindCase(speed, math.radians(args.direction), args.density)


def _wind(args: argparse.Namespace) -> int:
    from rrs_pin.apps.wind import wind_statics

    mech = _engine(args)
    x = _pose(mech, args)
    wind = _wind_case(args, args.speed)
    res = wind_statics(mech, x, wind, _payload(args), _mount(args))
    _single_pose(mech, x, res)
    grav = wind_statics(
        mech, x, _wind_case(args, 0.0), _payload(args), _mount(args), joint_loads=False
    )
    extra = {
        "wind_speed_m_s": args.speed,
        "wind_from_deg": args.direction,
        "tau_gravity_only_Nm": grav.tau[0],
        "coefficients": _table_name(_payload(args)),
    }
    if args.json:
        print_json(_statics_json(res, extra))
    else:
        _print_statics(res, f"gravity + {args.speed:g} m/s wind from {args.direction:g} deg")
        unit = "N·m" if len(set(mech.effort_units)) != 1 else mech.effort_units[0]
        print("  gravity alone: tau = " + ", ".join(f"{v:.4f}" for v in grav.tau[0]) + f" {unit}")
    return 0


def _stow(args: argparse.Namespace) -> int:
    from rrs_pin.apps.wind import SURVIVAL, stow_orientation

    mech = _engine(args)
    speed = SURVIVAL.speed if args.speed is None else args.speed
    if not 0.5 <= args.step <= 30.0:
        raise CliError(f"--step must be in [0.5, 30] deg, got {args.step}")
    plot = check_writable(args.plot) if args.plot else None
    if plot is not None and args.coefficients == "all":
        raise CliError("--plot draws one coefficient table: give --coefficients NAME|FILE")
    z = _height(mech, args.z)

    def stow(payload: Any) -> Any:
        return stow_orientation(
            mech,
            _wind_case(args, speed),
            payload,
            _mount(args),
            z=z,
            all_directions=args.all_directions,
            step=math.radians(args.step),
        )

    multi = _per_table(args, lambda pl: stow(pl).summary(), "peak_torque_Nm", "N·m")
    if multi is not None:
        multi["wind_speed_m_s"] = speed
        if args.json:
            print_json(multi)
        else:
            print(f"stow at Z = {z:g} m in {speed:g} m/s, every shipped coefficient table:")
            _print_per_table(multi, "peak_torque_Nm")
        return 0
    res = stow(_payload(args))
    out = res.summary()
    out["coefficients"] = _table_name(_payload(args))
    out["wind_speed_m_s"] = speed
    flags = mech.flags(mech.pose_from(alpha=res.alpha, beta=res.beta, Z=z)[None])
    out["in_workspace"] = not bool(flags.flagged[0])
    out["flags"] = flags.summary()
    _flag_warning(flags, "poses", "the stow pose is near a singularity")
    if plot is not None:
        out.update(_stow_plot(mech, args, speed, res, plot))
    if args.json:
        print_json(out)
    else:
        print(
            f"stow at Z = {res.z:g} m: alpha = {out['alpha_deg']:.3f} deg, "
            f"beta = {out['beta_deg']:.3f} deg, peak drive torque {res.peak_torque:.3f} N·m "
            f"in {speed:g} m/s"
        )
    return 0


def _stow_plot(mech: Any, args: argparse.Namespace, speed: float, res: Any, plot: Any) -> Any:
    import numpy as np

    from rrs_pin.apps.wind import peak_torque_in_wind
    from rrs_pin.viz.sizing_figures import plot_peak_torque_maps

    ax = np.radians(np.arange(-60.0, 60.0 + 1e-9, args.step))
    wind = _wind_case(args, speed)
    calm = _wind_case(args, 0.0)
    pl, mount = _payload(args), _mount(args)
    g_map, _ = peak_torque_in_wind(mech, ax, ax, res.z, calm, pl, mount)
    w_map, _ = peak_torque_in_wind(mech, ax, ax, res.z, wind, pl, mount, res.directions)
    label = f"{speed:g} m/s " + (
        "(16 directions)" if res.directions.size > 1 else f"from {args.direction:g} deg"
    )
    plot_peak_torque_maps(ax, ax, g_map, w_map, plot, label, (res.alpha, res.beta))
    print(f"wrote {plot}", file=sys.stderr)
    return {
        "max_peak_torque_gravity_Nm": float(np.nanmax(g_map)),
        "max_peak_torque_wind_Nm": float(np.nanmax(w_map)),
    }


def _wind_day(args: argparse.Namespace) -> int:
    import numpy as np

    from rrs_pin.apps import sun
    from rrs_pin.apps.wind_series import (
        constant_series,
        day_in_wind,
        kaimal_series,
        load_wind_csv,
    )

    try:
        sun.require_pvlib()
    except ImportError as exc:
        raise CliError(str(exc)) from None
    mech = _engine(args)
    if not 1.0 <= args.dt <= 3600.0:
        raise CliError(f"--dt must be in [1, 3600] s, got {args.dt}")
    site = sun.Site.from_degrees(args.lat, args.lon, 0.0, args.tz)
    d = math.radians(args.direction)
    t = np.arange(0.0, 86400.0 + 1e-9, args.dt)
    if args.series is not None:
        ser = load_wind_csv(args.series)
    elif args.gusts is not None:
        ser = kaimal_series(86400.0 + args.dt, args.dt, args.gusts, d, seed=args.seed)
    else:
        ser = constant_series(t, args.speed, d)
    z = _height(mech, args.z)
    res = day_in_wind(mech, site, args.date, ser, _payload(args), _mount(args), z)
    out = {
        "date": args.date,
        "series": ser.kind,
        "samples": int(res.t.size),
        "peak_torque_Nm": res.peak,
        "rms_torque_Nm": res.rms,
        "peak_torque_without_wind_Nm": np.max(np.abs(res.Q_motion), axis=0),
        "peak_wind_share_Nm": np.max(np.abs(res.Q_wind), axis=0),
        "max_wind_speed_m_s": float(np.max(res.speed)),
        "friction_epsilon_rad_s": res.friction_epsilon,
        "coefficients": _table_name(_payload(args)),
    }
    if args.json:
        print_json(out)
    else:
        print(f"{args.date}, {ser.kind} wind, {res.t.size} samples")
        if res.friction_epsilon is not None:
            print(f"friction smoothing eps = {res.friction_epsilon:g} rad/s")
        for i in range(res.Q.shape[1]):
            print(
                f"  leg {i + 1}: peak {res.peak[i]:8.3f} N·m (no wind "
                f"{out['peak_torque_without_wind_Nm'][i]:8.3f}), RMS {res.rms[i]:8.3f} N·m"
            )
    return 0


def _drives(args: argparse.Namespace) -> Any:
    from rrs_pin.analysis.stiffness import DriveStiffness

    if not 1 <= args.encoder_bits <= 40:
        raise CliError(f"--encoder-bits must be in 1 ... 40, got {args.encoder_bits}")
    return DriveStiffness(
        args.gear_stiffness,
        math.radians(args.backlash),
        2.0 * math.pi / 2**args.encoder_bits,
        args.crank_ei,
    )


def _budget(args: argparse.Namespace) -> int:
    import numpy as np

    from rrs_pin.analysis.statics import section_poses
    from rrs_pin.analysis.stiffness import pointing_budget
    from rrs_pin.apps.wind import mount_gravity

    mech = _engine(args)
    if not 1.0 <= args.step <= 45.0:
        raise CliError(f"--step must be in [1, 45] deg, got {args.step}")
    z = _height(mech, args.z)
    ax = np.radians(np.arange(-60.0, 60.0 + 1e-9, args.step))
    aa, bb = np.meshgrid(ax, ax, indexing="ij")
    grid = section_poses(mech, aa, bb, z)
    ok = np.asarray(mech.igm(grid).valid)
    if not np.any(ok):
        raise CliError(f"no reachable orientation at Z = {z} m")
    poses = grid[ok]
    if args.coefficients is not None and args.speed is None:
        raise CliError("--coefficients needs --speed (the wind the table describes)")
    plot = check_writable(args.plot) if args.plot else None
    if plot is not None and args.coefficients == "all":
        raise CliError("--plot draws one coefficient table: give --coefficients NAME|FILE")
    from rrs_pin.apps.wind import WindCase, pose_wind_wrench

    mount = _mount(args)
    gravity = mount_gravity(mech, mount)
    drives = _drives(args)
    case = None if args.speed is None else WindCase(args.speed, math.radians(args.direction))

    def run(payload: Any) -> dict[str, Any]:
        wr = None if case is None else pose_wind_wrench(mech, case, payload, mount)
        target = math.radians(args.target)
        return pointing_budget(mech, poses, target, drives, None, wr, gravity).summary()

    multi = _per_table(args, run, "total_worst_case_deg", "deg")
    if multi is not None:
        if args.json:
            print_json(multi)
        else:
            print(f"pointing budget in {args.speed:g} m/s, every shipped coefficient table:")
            _print_per_table(multi, "total_worst_case_deg")
        return 0
    pl = _payload(args)
    wrench_of_pose = None if case is None else pose_wind_wrench(mech, case, pl, mount)
    budget = pointing_budget(
        mech, poses, math.radians(args.target), drives, None, wrench_of_pose, gravity
    )
    flags = mech.flags(poses)
    _flag_warning(flags, "analysed poses", "their sag and errors enter the budget all the same")
    if plot is not None:
        from rrs_pin.analysis.stiffness import pointing_error_map
        from rrs_pin.viz.sizing_figures import plot_pointing_map

        fine = np.radians(np.arange(-60.0, 60.0 + 1e-9, min(args.step, 2.5)))
        pm = pointing_error_map(mech, fine, fine, z, drives, wrench_of_pose, gravity=gravity)
        wind_txt = "" if args.speed is None else f" + {args.speed:g} m/s wind"
        plot_pointing_map(
            fine,
            fine,
            pm.error,
            plot,
            f"sag of {args.gear_stiffness:g} N·m/rad drives, gravity{wind_txt}, Z = {z:g} m",
        )
    if args.json:
        out = budget.summary()
        out["grid_poses_outside_workspace"] = int(np.count_nonzero(~ok))
        out["flags"] = flags.summary()
        out["Z"] = z
        out["mount"] = args.mount
        if case is not None:
            out["coefficients"] = _table_name(pl)
        print_json(out)
    else:
        print(budget.table())
    return 0


def _size(args: argparse.Namespace) -> int:
    import numpy as np

    from rrs_pin.apps.sizing import (
        Catalogue,
        hold_torques,
        law_duty,
        select,
        sun_year_duty,
        with_hold,
    )

    ident = load_identified(args)
    if ident is not None:
        if getattr(args, "robot", None) is not None or getattr(args, "mechanism", None):
            raise CliError(
                "--identified carries the 3-RRS design it was identified on: it does not take "
                "--robot or --mechanism"
            )
        from rrs_pin.mechanisms.registry import from_design

        mech = from_design(ident.design)  # the model carries the design it was identified on
    else:
        mech = _engine(args)
    cat = Catalogue.example() if args.catalogue == "example" else Catalogue.load(args.catalogue)
    duty_args = list(args.duty)
    z = _height(mech, args.z)
    if args.wind is not None and len(args.wind) > 2:
        raise CliError("--wind takes SPEED [DIR]")
    if args.coefficients is not None and args.wind is None and args.survival is None:
        raise CliError("--coefficients needs --wind or --survival (the wind the table describes)")
    plot = check_writable(args.plot) if args.plot else None
    if plot is not None and args.coefficients == "all":
        raise CliError("--plot draws one coefficient table: give --coefficients NAME|FILE")
    if duty_args == ["sun-year"]:
        from rrs_pin.apps import sun

        try:
            sun.require_pvlib()
        except ImportError as exc:
            raise CliError(str(exc)) from None
        if not 1 <= args.year <= 9999:
            raise CliError(f"year out of range: {args.year}")
        site = sun.Site.from_degrees(args.lat, args.lon, 0.0, args.tz)
    elif len(duty_args) == 2 and duty_args[0] == "law":
        try:
            k = law_number(duty_args[1])
        except argparse.ArgumentTypeError as exc:
            raise CliError(str(exc)) from None
        if not 0.0 < args.law_amplitude <= 90.0:
            raise CliError(f"--law-amplitude must be in (0, 90] deg, got {args.law_amplitude}")
    else:
        raise CliError(f"--duty must be 'sun-year' or 'law K', got {' '.join(duty_args)!r}")

    def duty_of(pl: Any) -> tuple[Any, Any]:
        """The duty (with the operational wind on ``pl``) and the survival stow."""
        wind_torque = None
        if args.wind is not None:
            from rrs_pin.apps.wind import WindCase
            from rrs_pin.apps.wind_series import constant_series, kaimal_series, series_torques

            d_deg = args.wind[1] if len(args.wind) == 2 else 180.0
            case = WindCase(args.wind[0], math.radians(d_deg))
            mount = _mount(args)

            def wind_torque(x: Any, t: Any) -> Any:
                if args.gusts:
                    # one gust record at 1 s over the longest segment, read at the duty's times
                    ser = kaimal_series(float(np.max(t)) + 2.0, 1.0, case.speed, case.direction)
                else:
                    ser = constant_series(t, case.speed, case.direction)
                return series_torques(mech, x, t, ser, pl, mount)

        if duty_args == ["sun-year"]:
            duty = sun_year_duty(
                mech, site, args.year, _mount(args), z, args.day_step,
                wind_torque=wind_torque, identified=ident,
            )  # fmt: skip
        else:
            duty = law_duty(
                mech,
                k,
                wind_torque=wind_torque,
                identified=ident,
                z=z,
                amplitude=math.radians(args.law_amplitude),
            )
        stow = None
        if args.survival is not None:
            from rrs_pin.apps.wind import WindCase, stow_orientation

            case = WindCase(args.survival, 0.0, name="survival")
            stow = stow_orientation(mech, case, pl, _mount(args), z=z, all_directions=True)
            holds = hold_torques(
                mech,
                mech.pose_from(alpha=stow.alpha, beta=stow.beta, Z=z),
                [WindCase(args.survival, float(d)) for d in stow.directions],
                pl,
                _mount(args),
                identified=ident,
            )
            duty = with_hold(duty, holds)
        return duty, stow

    def run(pl: Any) -> dict[str, Any]:
        duty, stow = duty_of(pl)
        sel = select(cat, duty)
        return {
            "chosen": None if sel.chosen is None else " + ".join(sel.chosen),
            "required_peak_crank_torque_Nm": float(np.max(np.abs(duty.Q))),
            "required_holding_torque_Nm": float(np.max(np.abs(duty.hold)))
            if duty.hold.size
            else None,
            "survival_stow": None if stow is None else stow.summary(),
        }

    multi = _per_table(args, run, "required_peak_crank_torque_Nm", "N·m")
    if multi is not None:
        holds = {
            k: v["required_holding_torque_Nm"]
            for k, v in multi["coefficients"].items()
            if v["required_holding_torque_Nm"] is not None
        }
        if holds:
            from rrs_pin.apps.wind_coefficients import spread

            multi["spread_required_holding_torque_Nm"] = spread(holds)
        if args.json:
            print_json(multi)
        else:
            print("drive sizing, every shipped coefficient table:")
            _print_per_table(multi, "required_peak_crank_torque_Nm")
            for name, r in multi["coefficients"].items():
                print(f"  {name:18s} chosen: {r['chosen'] or 'none'}")
        return 0
    payload = _payload(args)
    with stages("size", 2, show_progress(args.json)) as stage:
        stage(f"duty: {' '.join(duty_args)}" + (" and survival stow" if args.survival else ""))
        duty, stow = duty_of(payload)
        if duty.flags is not None:
            _flag_warning(
                duty.flags, "duty samples", "their efforts are in the sizing all the same"
            )
        stage("motor and gear selection")
        sel = select(cat, duty)
    out = sel.summary()
    if args.wind is not None or args.survival is not None:
        out["coefficients"] = _table_name(payload)
    if duty.flags is not None:
        out["duty_flags"] = duty.flags.summary()
    if plot is not None:
        from rrs_pin.viz.sizing_figures import plot_margins

        plot_margins(sel, plot)
    why = sel.explain()
    if why is not None:
        print(f"warning: {why}", file=sys.stderr)
    if stow is not None:
        out["survival_stow"] = stow.summary()
    if args.json:
        print_json(out)
    else:
        print(f"duty: {sel.duty}")
        if duty.friction_epsilon is not None:
            print(f"friction smoothing eps = {duty.friction_epsilon:g} rad/s")
        for leg in range(1, duty.n_actuated + 1):
            ok = sel.feasible(leg)
            print(f"leg {leg}: {len(ok)} feasible pair(s)")
            for c in ok:
                print(f"  {c.motor:>16s} + {c.gear:<16s} min margin {c.min_margin:+.2f}")
        print("chosen:", "none" if sel.chosen is None else " + ".join(sel.chosen))
    return 0
