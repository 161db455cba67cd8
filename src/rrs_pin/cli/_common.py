"""Shared helpers of the CLI: one-line errors, number parsing, design loading, output."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, NoReturn

from rrs_pin.atomic import resolve_output
from rrs_pin.core.exceptions import UnsafeOutput

if TYPE_CHECKING:
    from rrs_pin.core.chain import ClosedChainModel
    from rrs_pin.mechanisms.interface import Mechanism as EngineMechanism
    from rrs_pin.mechanisms.rrs.design import Design
    from rrs_pin.mechanisms.rrs.urdf import Variant


# The model variants of rrs_pin.mechanisms.rrs.urdf.MODEL_VARIANTS, without importing it (the
# URDF writer pulls in XML and YAML modules) when a parser is built (test_cli_startup).
MODEL_VARIANTS = ("paper", "full")


class CliError(Exception):
    """A user error detected by the CLI; printed as ``error: <message>``, exit status 2."""


# argparse reads "-1e-3" as an option (its own pattern knows no exponent): this one does.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


class ErrorParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line ``error: ...`` and exit status 2.

    Negative numbers in exponent form (``-1e-3``) are read as values, not options.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        raise CliError(message)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the layout of descriptions and epilogs (examples) and shows the defaults."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if (
            "%(default)" not in text
            and "default" not in text
            and action.default not in (None, False, argparse.SUPPRESS)
            and action.option_strings
            and text != argparse.SUPPRESS
        ):
            text += " (default: %(default)s)"
        return text


def finite_float(text: str) -> float:
    """argparse type: a finite real number."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return x


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {text!r}")
    return n


def law_number(text: str) -> int:
    """argparse type: one of the paper's motion laws k = 1 ... 8."""
    from rrs_pin.analysis.trajectory import PAPER_LAWS

    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if k not in PAPER_LAWS:
        raise argparse.ArgumentTypeError(f"the motion laws are 1 ... 8, got {k}")
    return k


def sample_count(text: str) -> int:
    """argparse type: a number of trajectory samples, at least 2."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 2:
        raise argparse.ArgumentTypeError(f"a trajectory needs at least 2 samples, got {n}")
    return n


def _design_file(args: argparse.Namespace) -> Design:
    """The design of the global ``--design`` option (the paper's without it): a TOML design
    file, or the ``calib.json`` of ``rrs-pin calibrate`` (its calibrated design)."""
    from rrs_pin.mechanisms.rrs.design import Design

    path = getattr(args, "design", None)
    if path is None:
        return Design.paper()
    if str(path).lower().endswith(".json"):
        from rrs_pin.analysis.calibration import load_calibrated_design

        return load_calibrated_design(path)
    return Design.load(path)


def load_design(args: argparse.Namespace) -> Design:
    """The symmetric 3-RRS design of a command that runs on the paper's closed forms.

    Without ``--robot`` / ``--mechanism`` this is the ``--design`` (or the paper's). With a
    robot that is numerically a symmetric 3-RRS, it is the design read off that robot. Any
    other robot (a CAD variant, ``--mechanism 3prs|3rsp``, ``--generic``) is refused with one
    line: the command would otherwise silently analyse the paper's mechanism instead.
    """
    command = getattr(args, "command", None) or "this command"
    if getattr(args, "mechanism", None) in ("3prs", "3rsp"):
        raise CliError(
            f"{command} runs on the 3-RRS closed forms: it does not take --mechanism "
            f"{args.mechanism}"
        )
    if getattr(args, "generic", False):
        raise CliError(f"{command} runs on the 3-RRS closed forms: it does not take --generic")
    if getattr(args, "robot", None) is None and getattr(args, "mechanism", None) is None:
        if getattr(args, "loops", None) is not None:
            raise CliError("--loops needs --robot")
        return _design_file(args)
    mech = load_mechanism(args)
    if mech.chain is not None:
        raise CliError(
            f"{command} runs on the 3-RRS closed forms, and {mech.name} is not a symmetric "
            "3-RRS (the other analyses take --robot: rrs-pin --help)"
        )
    return mech.design


class Mechanism(NamedTuple):
    """What the global ``--design`` / ``--robot`` / ``--loops`` / ``--generic`` options select.

    Attributes:
        design: the design of the closed forms (the ``--design``, or the one read off a
            ``--robot`` that is numerically a symmetric 3-RRS).
        variant: the model variant of that robot (``None`` without ``--robot``: the
            command's ``--model`` applies).
        chain: the loaded generic chain when the closed forms do not apply (or ``--generic``);
            ``None`` on the fast path.
        name: a short name of the mechanism for titles.
    """

    design: Design
    variant: Variant | None
    chain: ClosedChainModel | None
    name: str


def load_mechanism(args: argparse.Namespace) -> Mechanism:
    """The mechanism of the global options (see :class:`Mechanism`)."""
    design = _design_file(args)
    robot = getattr(args, "robot", None)
    loops = getattr(args, "loops", None)
    shipped = getattr(args, "mechanism", None)
    if shipped is not None:
        from rrs_pin.mechanisms import registry

        if robot is not None or loops is not None:
            raise CliError("--mechanism is a shorthand for --robot: give one of them, not both")
        if shipped != "3rrs" and getattr(args, "design", None) is not None:
            raise CliError(
                f"--design is a 3-RRS design file: it does not apply to --mechanism {shipped}"
            )
        if shipped == "3rrs" and not getattr(args, "generic", False):
            return Mechanism(design, None, None, "3-RRS")
        fam = registry.shipped(shipped, design if shipped == "3rrs" else None)
        return Mechanism(design, None, fam.chain, shipped)
    if robot is None:
        if loops is not None:
            raise CliError("--loops needs --robot")
        if getattr(args, "generic", False):
            from rrs_pin.mechanisms.rrs.model import RrsChainModel

            rrs = RrsChainModel(design, getattr(args, "model", "paper"))
            return Mechanism(design, None, rrs, "3-RRS")
        return Mechanism(design, None, None, "3-RRS")
    from rrs_pin.core.chain import ClosedChainModel
    from rrs_pin.mechanisms.rrs.detect import match_symmetric_rrs

    try:
        chain = ClosedChainModel.from_file(robot, loops)
    except ImportError as exc:  # an MJCF robot without the optional mujoco
        raise CliError(str(exc)) from None
    name = Path(robot).stem
    match = None if getattr(args, "generic", False) else match_symmetric_rrs(chain, design)
    if match is None:
        return Mechanism(design, None, chain, name)
    return Mechanism(match.design, match.variant, None, name)


def load_engine(args: argparse.Namespace) -> EngineMechanism:
    """The mechanism of the global options behind the one interface
    (:class:`rrs_pin.mechanisms.interface.Mechanism`), for every command.

    - no ``--robot`` / ``--mechanism``: the ``--design`` 3-RRS (closed forms; ``--generic``:
      the generic algorithms on its generated chain; the command's ``--model`` variant);
    - ``--mechanism NAME``: that family's mechanism (``--design`` for the 3-RRS only);
    - ``--robot FILE [--loops FILE]``: the loaded chain, accelerated when it is numerically a
      family's generated chain (unless ``--generic``).

    Raises:
        CliError: conflicting options or a robot that does not load.
    """
    from rrs_pin.mechanisms import registry
    from rrs_pin.mechanisms.generic import ChainMechanism
    from rrs_pin.mechanisms.rrs.mechanism import RrsMechanism

    design = _design_file(args)
    robot = getattr(args, "robot", None)
    loops = getattr(args, "loops", None)
    shipped = getattr(args, "mechanism", None)
    generic = bool(getattr(args, "generic", False))
    variant: Variant = "full" if getattr(args, "model", None) == "full" else "paper"
    if shipped is not None:
        if robot is not None or loops is not None:
            raise CliError("--mechanism is a shorthand for --robot: give one of them, not both")
        if shipped != "3rrs" and getattr(args, "design", None) is not None:
            raise CliError(
                f"--design is a 3-RRS design file: it does not apply to --mechanism {shipped}"
            )
        mech = registry.shipped(shipped, design if shipped == "3rrs" else None)
        if generic:
            return ChainMechanism(mech.chain, mech.name, mech.friction)
        return mech
    if robot is None:
        if loops is not None:
            raise CliError("--loops needs --robot")
        rrs = RrsMechanism(design, variant)
        if generic:
            return ChainMechanism(rrs.chain, "3-RRS", design.friction)
        return rrs
    try:
        return registry.load(robot, loops, generic=generic, rrs_base=design)
    except ImportError as exc:  # an MJCF robot without the optional mujoco
        raise CliError(str(exc)) from None


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays (recursively) to plain JSON types."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def format_value(v: Any) -> str:
    """A value for text output: numbers with 6 digits, lists and tables in words (no dicts)."""
    import numpy as np

    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return f"{x:.6g}" if math.isfinite(x) else "not finite"
    if isinstance(v, dict):
        return ", ".join(f"{k} {format_value(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple, np.ndarray)):
        return ", ".join(format_value(x) for x in v)
    return str(v)


def print_json(obj: Any) -> None:
    """Print ``obj`` as indented JSON on stdout."""
    print(json.dumps(to_jsonable(obj), indent=2))


FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


def check_writable(path: str | Path) -> Path:
    """Fail early (CliError) unless ``path`` can be written safely.

    A folder, a device, a FIFO or a missing folder is refused; a symbolic link is accepted
    and will be written through (see :mod:`rrs_pin.atomic`).
    """
    p = Path(path)
    if p.exists() and p.is_dir():
        raise CliError(f"output path is a directory: {p}")
    if not p.parent.exists():
        raise CliError(f"cannot write {p}: folder {p.parent} does not exist")
    if not p.parent.is_dir():
        raise CliError(f"cannot write {p}: {p.parent} is not a folder")
    try:
        resolve_output(p)
    except UnsafeOutput as exc:
        raise CliError(str(exc)) from None
    return p


def check_outputs(out: str | Path, plot: str | Path | None) -> tuple[Path, Path | None]:
    """Check a data file and an optional figure path: both writable, and not the same file."""
    out_p = check_writable(out)
    plot_p = check_plot(plot)
    if plot_p is not None:
        target = resolve_output(out_p).resolve()
        if resolve_output(plot_p).resolve() == target:
            raise CliError("--out and --plot must be different files")
        twin = plot_p.with_suffix(".svg")
        if plot_p.suffix.lower() == ".png" and resolve_output(twin).resolve() == target:
            raise CliError(f"--out {out_p} would be overwritten by the SVG twin of --plot")
    return out_p, plot_p


def check_plot(plot: str | Path | None) -> Path | None:
    """Check an optional ``--plot`` path: writable, with a figure suffix."""
    plot_p = check_writable(plot) if plot else None
    if plot_p is not None and plot_p.suffix.lower() not in FIGURE_SUFFIXES:
        raise CliError(
            f"--plot: the figure must be one of {', '.join(FIGURE_SUFFIXES)}, got {plot_p.name!r}"
        )
    return plot_p


def check_figure(path: str | Path | None, option: str = "--plot") -> Path | None:
    """Check an optional figure path: writable and a .png or .svg file."""
    if path is None:
        return None
    p = check_writable(path)
    if p.suffix.lower() not in (".png", ".svg"):
        raise CliError(f"{option}: the figure must be a .png or .svg file, got {p.name!r}")
    return p


def load_identified(args: argparse.Namespace) -> Any:
    """The identified model of the global ``--identified`` option (``None`` without it).

    The model carries the design it was identified on; a ``--design`` that differs from it is
    an error rather than silently ignored.

    Raises:
        CliError: ``--design`` differs from the identified model's design.
        IdentificationDataError: the file is not an identified model.
    """
    path = getattr(args, "identified", None)
    if not path:
        return None
    import sys
    import warnings

    from rrs_pin.analysis.identified_model import IdentifiedModel

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ident = IdentifiedModel.load(path)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if getattr(args, "design", None) is not None and load_design(args) != ident.design:
        raise CliError(
            f"--design {args.design} is not the design {path} was identified on (drop --design: "
            "the identified model carries its design)"
        )
    return ident


def pose_flag_values(flags: Any) -> dict[str, Any]:
    """The one pose's conditioning for JSON (``rcond_*`` = 1/cond; 0 at a singularity)."""
    from rrs_pin.core.conditioning import SINGULARITY_RCOND

    ca, cb = float(flags.cond_A[0]), float(flags.cond_B[0])
    return {
        "rcond_A": 1.0 / ca if math.isfinite(ca) else 0.0,
        "rcond_B": 1.0 / cb if math.isfinite(cb) else 0.0,
        "near_singularity": bool(flags.near_singularity[0]),
        "singularity": flags.singularity(0),
        "singularity_rcond": SINGULARITY_RCOND,
    }


def pose_singularity_warning(flags: Any) -> None:
    """One ``warning:`` line on standard error when the pose is near a singularity."""
    note = flags.singularity(0)
    if note is not None:
        print(
            f"warning: the pose is {note}: the solution and the rates and efforts through it "
            "are ill-conditioned there",
            file=sys.stderr,
        )


def pose_flag_line(flags: Any) -> str:
    """The conditioning line of the text output."""
    v = pose_flag_values(flags)
    tail = f"   NEAR A SINGULARITY: {v['singularity']}" if v["near_singularity"] else ""
    return f"1/cond A, B = {v['rcond_A']:.3g}, {v['rcond_B']:.3g}{tail}"
