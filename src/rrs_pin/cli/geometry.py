"""Subcommands ``urdf``, ``igm``, ``dgm``."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING, Any

from rrs_pin.cli._common import (
    MODEL_VARIANTS,
    CliError,
    Mechanism,
    check_writable,
    finite_float,
    load_design,
    load_mechanism,
    pose_flag_line,
    pose_flag_values,
    pose_singularity_warning,
    print_json,
)

if TYPE_CHECKING:
    import numpy as np


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "urdf", help="write the URDF of the mechanism (and its loop file beside it with --out)"
    )
    p.add_argument(
        "--model",
        "--variant",
        choices=MODEL_VARIANTS,
        default="paper",
        help="paper: massless rods (default); full: rods with mass",
    )
    p.add_argument("--out", metavar="PATH", help="output file (default: standard output)")
    p.set_defaults(func=_urdf)

    p = sub.add_parser(
        "mjcf",
        epilog="examples:\n  rrs-pin mjcf --out rrs.xml\n"
        "  rrs-pin --robot models/urdf/rrs_cad.urdf mjcf --out cad.xml",
        help="write the MJCF of the mechanism (or of --robot), from its Pinocchio model",
    )
    p.add_argument(
        "--model",
        "--variant",
        choices=MODEL_VARIANTS,
        default="paper",
        help="without --robot: paper (massless rods, 1e-9 kg in MuJoCo) or full",
    )
    p.add_argument("--out", required=True, metavar="FILE.xml", help="output file")
    p.set_defaults(func=_mjcf)

    p = sub.add_parser(
        "igm",
        help="inverse geometric model of a pose (alpha, beta, Z; a robot's main coordinates)",
        epilog="examples:\n  rrs-pin igm 10 -5 0.85 --deg\n"
        "  rrs-pin --robot models/urdf/fourbar.urdf igm 30 --deg --json   (m coordinates)",
    )
    p.add_argument(
        "coords",
        type=finite_float,
        nargs="+",
        metavar="C",
        help="the main coordinates: alpha beta Z for the 3-RRS [rad or deg with --deg, m]; "
        "with --robot, the C1 ... Cm of its loop file's main_coordinates",
    )
    p.add_argument("--deg", action="store_true", help="angles in degrees (input and output)")
    p.add_argument(
        "--mode",
        choices=("default", "other"),
        default="default",
        help="working mode of the legs (default: the home pose's)",
    )
    p.add_argument("--ideal", action="store_true", help="ideal spherical joints (no cone test)")
    p.add_argument("--json", action="store_true", help="print JSON (always radians and metres)")
    p.set_defaults(func=_igm)

    p = sub.add_parser(
        "dgm", help="direct geometric model of a crank triplet (a robot's actuated values)"
    )
    p.add_argument(
        "q",
        type=finite_float,
        nargs="*",
        metavar="Q",
        help="the actuated values: the three crank angles Q1 Q2 Q3 [rad, or deg with --deg] "
        "for the 3-RRS and the 3-RSP; slider lengths [m] along the vertical guides for "
        "--mechanism 3prs (--deg does not apply to them); with --robot, V1 ... Vn of its "
        "actuated joints (angles [rad or deg], lengths [m])",
    )
    p.add_argument("--deg", action="store_true", help="angles in degrees (input and output)")
    p.add_argument(
        "--method",
        choices=("paper", "pinocchio"),
        default="paper",
        help="paper: eq. (8)-(9) Newton solve; pinocchio: constraint Jacobian Newton; both "
        "follow the home pose's assembly branch and give the same pose",
    )
    p.add_argument("--ideal", action="store_true", help="ideal spherical joints (no cone test)")
    p.add_argument("--json", action="store_true", help="print JSON (always radians and metres)")
    p.set_defaults(func=_dgm)


def _urdf(args: argparse.Namespace) -> int:
    from rrs_pin.mechanisms.rrs.urdf import urdf_string, write_loops, write_urdf

    design = load_design(args)
    if args.out is None:
        sys.stdout.write(urdf_string(design, args.model))
        return 0
    out = check_writable(args.out)
    loops = out.with_suffix(".yaml")
    if loops.resolve() == out.resolve():
        raise CliError(
            f"the loop file would overwrite the URDF: give --out a .urdf name, not {out}"
        )
    path = write_urdf(out, design, args.model)
    write_loops(loops, design)
    print(f"wrote {path} and {loops}")
    return 0


def _mjcf(args: argparse.Namespace) -> int:
    from rrs_pin.analysis.chain_mjcf import write_chain_mjcf
    from rrs_pin.core.chain import ClosedChainModel
    from rrs_pin.mechanisms.rrs.model import RrsChainModel

    out = check_writable(args.out)
    robot = getattr(args, "robot", None)
    chain = (
        RrsChainModel(load_design(args), args.model)
        if robot is None
        else ClosedChainModel.from_file(robot, getattr(args, "loops", None))
    )
    print(f"wrote {write_chain_mjcf(out, chain)}")
    return 0


def _generic_pose(mech: Mechanism, x: np.ndarray) -> None:
    assert mech.chain is not None
    names = mech.chain.spec.main_coordinates
    if len(names) != len(x):
        raise CliError(
            f"{mech.name} has {len(names)} main coordinates {list(names)}; this command "
            f"takes {len(x)}"
        )


def _chain_igm(args: argparse.Namespace, mech: Mechanism) -> int:
    import numpy as np

    chain = mech.chain
    assert chain is not None
    conv = math.radians if args.deg else float
    x = np.array([conv(args.alpha), conv(args.beta), args.z])
    _generic_pose(mech, x)
    data = chain.create_data()
    sol = chain.igm(data, x)
    flags = chain.flags(data, sol.q)
    out = {
        "q": sol.q[chain.actuated_q],
        "configuration": sol.q,
        "residual": sol.residual,
        "iterations": sol.iterations,
        "flags": flags.as_dict(),
    }
    _chain_warning(flags)
    if args.json:
        print_json(out)
        return 0
    ang = np.degrees if args.deg else np.asarray
    unit = "deg" if args.deg else "rad"
    print(f"q      [{unit}] = {_fmt(ang(out['q']))}   ({', '.join(chain.spec.actuated)})")
    print(f"closure and task residual = {sol.residual:.3e} ({sol.iterations} Newton steps)")
    print(_chain_flag_line(flags, "working mode", flags.home_working_mode))
    return 0


def _chain_warning(flags: Any) -> None:
    warning = flags.warning()
    if warning:
        print(warning, file=sys.stderr)


def _chain_flag_line(flags: Any, branch: str, home: bool) -> str:
    where = "the home configuration's" if home else "NOT the home configuration's"
    margin = (
        f"{flags.joint_limit_margin:.6g} ({flags.limiting_joint})"
        if flags.limiting_joint
        else "no limited joint"
    )
    return (
        f"{branch}: {where} (sign det A {flags.sign_det_A:+d}, sign det B "
        f"{flags.sign_det_B:+d})   1/cond J_p, A, B = {flags.rcond_passive:.3g}, "
        f"{flags.rcond_A:.3g}, {flags.rcond_B:.3g}   joint-limit margin = {margin}"
    )


def _igm(args: argparse.Namespace) -> int:
    import numpy as np

    from rrs_pin.mechanisms.rrs.flags import pose_flags
    from rrs_pin.mechanisms.rrs.geometry import igm

    if getattr(args, "robot", None) is not None:
        return _robot_igm(args)
    if len(args.coords) != 3:
        raise CliError(
            f"igm takes the 3 main coordinates alpha beta Z, got {len(args.coords)} values"
        )
    args.alpha, args.beta, args.z = args.coords
    if getattr(args, "mechanism", None) in ("3prs", "3rsp"):
        from rrs_pin.cli.families import family_igm

        load_mechanism(args)  # validates the global options
        return family_igm(args)
    mech = load_mechanism(args)
    if mech.chain is not None:
        return _chain_igm(args, mech)
    design = mech.design
    conv = math.radians if args.deg else float
    sol = igm(design, conv(args.alpha), conv(args.beta), args.z, mode=args.mode, ideal=args.ideal)
    x = np.array([[conv(args.alpha), conv(args.beta), args.z]])
    flags = pose_flags(design, x, mode=args.mode)
    pose_singularity_warning(flags)
    if args.json:
        print_json(
            {
                "q": sol.q,
                "u": sol.u,
                "X": sol.x,
                "Y": sol.y,
                "gamma": sol.gamma,
                "sphere_angle": sol.sphere_angle,
                "delta": sol.delta,
                "flags": pose_flag_values(flags),
            }
        )
        return 0
    ang = np.degrees if args.deg else np.asarray
    unit = "deg" if args.deg else "rad"
    print(f"q      [{unit}] = {_fmt(ang(sol.q))}")
    print(f"u      [{unit}] = {_fmt(ang(sol.u))}")
    print(f"sphere_angle [{unit}] = {_fmt(ang(sol.sphere_angle))}")
    print(
        f"Delta  [m^4] = {_fmt(sol.delta)}   (closure discriminant per leg; < 0: leg cannot close)"
    )
    print(f"X, Y [m] = {sol.x:.9f}, {sol.y:.9f}   gamma [{unit}] = {float(ang(sol.gamma)):.9f}")
    print(pose_flag_line(flags))
    return 0


def _dgm(args: argparse.Namespace) -> int:
    import numpy as np

    from rrs_pin.mechanisms.rrs.assembly import solve_dgm
    from rrs_pin.mechanisms.rrs.flags import pose_flags

    if getattr(args, "robot", None) is not None:
        return _robot_dgm(args)
    if len(args.q) != 3:
        raise CliError(f"dgm takes exactly 3 crank angles Q1 Q2 Q3, got {len(args.q)}")
    if getattr(args, "mechanism", None) in ("3prs", "3rsp"):
        from rrs_pin.cli.families import family_dgm

        load_mechanism(args)
        return family_dgm(args)
    mech = load_mechanism(args)
    design = mech.design
    q = np.radians(args.q) if args.deg else np.asarray(args.q, dtype=float)
    out: dict[str, Any]
    r = None
    chain_flags: Any = None
    if mech.chain is not None:
        chain = mech.chain
        data = chain.create_data()
        res = chain.dgm(data, q)
        chain_flags = chain.flags(data, res.q)
        _chain_warning(chain_flags)
        pin_pose = chain.end_effector_pose(data, res.q)
        out = {
            "alpha": pin_pose[0],
            "beta": pin_pose[1],
            "Z": pin_pose[5],
            "X": pin_pose[3],
            "Y": pin_pose[4],
            "gamma": pin_pose[2],
            "configuration": res.q,
            "residual": res.residual,
            "flags": chain_flags.as_dict(),
        }
    else:
        r = solve_dgm(design, q, method=args.method, ideal=args.ideal)
        out = {
            "alpha": r.alpha,
            "beta": r.beta,
            "Z": r.z,
            "X": r.x,
            "Y": r.y,
            "gamma": r.gamma,
            "u": r.u,
            "residual": r.closure_residual,
            "sphere_angle": r.sphere_angle,
            "leg_modes": list(r.leg_modes),
            "joint_limit_margin": r.joint_limit_margin,
            "method": r.method,
            "ideal": bool(args.ideal),
        }
        pose_fl = pose_flags(design, np.array([[r.alpha, r.beta, r.z]]))
        pose_singularity_warning(pose_fl)
        out["flags"] = pose_flag_values(pose_fl)
    if args.json:
        print_json(out)
        return 0
    ang = math.degrees if args.deg else float
    unit = "deg" if args.deg else "rad"
    print(f"alpha, beta [{unit}] = {ang(out['alpha']):.9f}, {ang(out['beta']):.9f}")
    print(f"Z [m] = {out['Z']:.9f}   X, Y [m] = {out['X']:.9f}, {out['Y']:.9f}")
    if r is None:
        print(f"gamma [{unit}] = {ang(out['gamma']):.9f}")
        print(_chain_flag_line(chain_flags, "assembly mode", chain_flags.home_assembly))
    else:
        print(
            f"gamma [{unit}] = {ang(out['gamma']):.9f}   "
            f"u [{unit}] = {_fmt(np.degrees(out['u']) if args.deg else out['u'])}"
        )
        sph = np.degrees(r.sphere_angle) if args.deg else r.sphere_angle
        print(f"sphere_angle [{unit}] = {_fmt(sph)}")
        print(
            f"assembly mode: legs {r.assembly_mode} (the home pose's branch, reached by "
            f"continuation)   joint-limit margin [{unit}] = {ang(r.joint_limit_margin):.6g}"
        )
        print(pose_flag_line(pose_fl))
    print(f"closure residual [m] = {out['residual']:.3e}")
    return 0


def _robot_only_options(args: argparse.Namespace, command: str) -> None:
    """``--mode`` and ``--ideal`` are 3-RRS closed-form options: refused for a robot."""
    if getattr(args, "mode", "default") != "default":
        raise CliError(f"--mode {args.mode} is a 3-RRS option: it does not apply to --robot")
    if getattr(args, "ideal", False):
        raise CliError(
            "--ideal is a 3-RRS option: a robot's joint limits are its file's, and its sphere "
            "cones its loop file's (they are flagged, not refused)"
        )
    if command == "dgm" and getattr(args, "method", "paper") != "paper":
        raise CliError(f"--method {args.method} is a 3-RRS option: it does not apply to --robot")


def _robot_report(mech: Any, cfg: np.ndarray, branch: str) -> dict[str, Any]:
    """The JSON of a closed configuration of a robot (issue 19's keys)."""
    import numpy as np

    from rrs_pin.core.exceptions import RrsPinError

    chain = mech.chain
    model = chain.model
    data = chain.create_data()
    joints: dict[str, Any] = {}
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if jm.nq == 0:
            continue
        vals = cfg[jm.idx_q : jm.idx_q + jm.nq]
        joints[str(model.names[jid])] = float(vals[0]) if jm.nq == 1 else vals.tolist()
    actuated = {
        name: float(cfg[model.joints[model.getJointId(name)].idx_q]) for name in mech.actuated
    }
    x = chain.pose(data, cfg)
    resid = chain.closure_residual(data, cfg)
    cflags = chain.flags(data, cfg)
    try:
        sflags = mech.flags(x[None, :])
    except RrsPinError:
        sflags = None
    flags = cflags.as_dict()
    if sflags is not None:
        flags["outside_sphere_cone"] = bool(sflags.outside_cone[0])
        flags["outside_joint_limits"] = bool(sflags.outside_limits[0])
        flags["sphere_angle_max"] = sflags.sphere_angle_max[0]
        flags["flagged"] = bool(sflags.flagged[0]) or bool(cflags.near_singularity)
    cm = chain.chain_model
    home = {
        "published_residual": cm.home_residual,
        "moved_actuated": {n: [a, b] for n, a, b in cm.home_moved},
        "idle_freedoms": cm.idle_dof,
        "not_modelled": list(cm.dropped),
        "outside_limits": cm.home_outside_limits or None,
    }
    return {
        "robot": mech.name,
        "home": home,
        "actuated": actuated,
        "q": joints,
        "coordinates": dict(zip(mech.coordinates, x.tolist(), strict=True)),
        "closure_residual": float(np.max(np.abs(resid))) if resid.size else 0.0,
        "flags": flags,
        "branch": branch,
        "_flags": cflags,
        "_sample": sflags,
    }


def _robot_print(
    args: argparse.Namespace,
    mech: Any,
    out: dict[str, Any],
    what: str,
    sample_warning: bool = True,
) -> int:
    import numpy as np

    cflags, sflags = out.pop("_flags"), out.pop("_sample")
    for name, (a, b) in out["home"]["moved_actuated"].items():
        print(
            f"warning: the home assembly moved actuated joint {name} from {a:.6g} to {b:.6g} "
            "(give it in the loop file's home to keep it)",
            file=sys.stderr,
        )
    if out["home"]["outside_limits"]:
        print(f"warning: the home configuration: {out['home']['outside_limits']}", file=sys.stderr)
    if out["home"]["not_modelled"]:
        print("warning: not modelled: " + "; ".join(out["home"]["not_modelled"]), file=sys.stderr)
    if out["branch"] == "working mode" and not cflags.home_working_mode:
        print(
            "warning: the IGM solution is in another working mode than the home configuration "
            f"(sign det B {cflags.sign_det_B:+d})",
            file=sys.stderr,
        )
    _chain_warning(cflags)
    # the sample flags add the limits and cones; their singularity count repeats cflags'
    if (
        sample_warning
        and sflags is not None
        and (
            not cflags.near_singularity or bool(np.any(sflags.outside_limits | sflags.outside_cone))
        )
    ):
        w = sflags.warning("poses", where="flags in the --json output")
        if w:
            print(w, file=sys.stderr)
    if args.json:
        print_json(out)
        return 0
    deg = bool(args.deg)
    ang = mech.angular_coordinates
    print(f"{mech.name}: {what}")
    for (name, v), is_angle in zip(out["coordinates"].items(), ang, strict=True):
        unit = ("deg" if deg else "rad") if is_angle else "m"
        print(f"  {name:>8} = {math.degrees(v) if deg and is_angle else v:.9f} [{unit}]")
    for (name, v), prismatic in zip(out["actuated"].items(), mech.prismatic_actuators, strict=True):
        unit = "m" if prismatic else ("deg" if deg else "rad")
        shown = v if prismatic or not deg else math.degrees(v)
        print(f"  {name:>8} = {shown:.9f} [{unit}] (actuated)")
    print(f"closure residual [m] = {out['closure_residual']:.3e}")
    print(
        _chain_flag_line(
            cflags,
            out["branch"],
            getattr(
                cflags,
                "home_" + ("working_mode" if out["branch"] == "working mode" else "assembly"),
            ),
        )
    )
    return 0


def _robot_igm(args: argparse.Namespace) -> int:
    """``--robot R igm C1 ... Cm``: the IGM of any loaded chain (m main coordinates)."""
    import numpy as np

    from rrs_pin.cli._common import load_engine

    _robot_only_options(args, "igm")
    mech = load_engine(args)
    vals = np.asarray(args.coords, dtype=float)
    if vals.size != mech.n_coordinates:
        raise CliError(
            f"{mech.name} has {mech.n_coordinates} main coordinates {list(mech.coordinates)}: "
            f"igm takes {mech.n_coordinates} values, got {vals.size}"
        )
    if args.deg:
        vals = np.where(mech.angular_coordinates, np.radians(vals), vals)
    chain = mech.chain
    data = chain.create_data()
    sol = chain.igm(data, vals)  # raises ClosureNotConverged / JointLimitViolated
    out = _robot_report(mech, sol.q, "working mode")
    return _robot_print(args, mech, out, "IGM")


def _robot_dgm(args: argparse.Namespace) -> int:
    """``--robot R dgm V1 ... Vn``: the DGM of any loaded chain (n actuated joints)."""
    import numpy as np

    from rrs_pin.cli._common import load_engine

    _robot_only_options(args, "dgm")
    mech = load_engine(args)
    vals = np.asarray(args.q, dtype=float)
    if vals.size != mech.n_actuated:
        raise CliError(
            f"{mech.name} has {mech.n_actuated} actuated joints {list(mech.actuated)}: dgm "
            f"takes {mech.n_actuated} values, got {vals.size}"
        )
    if args.deg:
        vals = np.where(mech.prismatic_actuators, vals, np.radians(vals))
    chain = mech.chain
    data = chain.create_data()
    res = chain.dgm(data, vals)
    out = _robot_report(mech, res.q, "assembly mode")
    return _robot_print(args, mech, out, "DGM")


def _fmt(v: np.ndarray) -> str:
    import numpy as np

    return "  ".join(f"{float(x): .9f}" for x in np.asarray(v))
