"""Motions a user brings, and the paper's laws placed in any mechanism's workspace.

- :func:`read_motion`: a CSV of ``t`` plus the mechanism's main-coordinate names, or ``t``
  plus its actuated-joint names (then each sample's pose comes from the DGM, on the home
  assembly branch, warm-started along the path). The samples are interpolated by a cubic
  spline (scipy), whose exact derivatives give the rates and accelerations.
- :func:`placed_law`: the paper's law ``k`` where it can run on a mechanism: at the height
  and tilt amplitude the mechanism declares for the paper's laws (the 3-RRS: SPEC §7; the
  families: their largest real-joint section), else as SPEC §7 writes it when every sample
  closes there, else around the home pose with the tilt amplitude shrunk (halving, then
  bisection) until every sample closes.
- :func:`motion_csv`: the efforts of a :class:`~rrs_pin.mechanisms.interface.MotionDynamics`
  labelled by joint (``Q_<joint>``, ``Qf_<joint>``, ``Qm_<joint>``) and the closure forces by
  closure and component (``f_<closure>_x`` …, and ``m_<closure>_x`` … for a 6d closure), with
  the unit of every column in :func:`motion_units`.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rrs_pin.analysis.budget import require
from rrs_pin.analysis.trajectory import MainMotion, PaperLaw, sample
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.mechanisms.interface import Mechanism, MotionDynamics

__all__ = [
    "InvalidMotion",
    "MotionTrajectory",
    "UserMotion",
    "closure_labels",
    "motion_csv",
    "motion_units",
    "placed_law",
    "read_motion",
]

FloatArray = NDArray[np.float64]


class InvalidMotion(RrsPinError, ValueError):
    """A motion file that cannot be used (columns, values, times, reach)."""


class UserMotion(NamedTuple):
    """A sampled motion of the main coordinates (N samples).

    Attributes:
        t: times (N,) [s]; x, xd, xdd: main coordinates and derivatives (N, m).
        given: ``"coordinates"`` or ``"actuated"``: what the file held.
    """

    t: FloatArray
    x: FloatArray
    xd: FloatArray
    xdd: FloatArray
    given: str


class MotionTrajectory:
    """A user's motion as a trajectory of the main coordinates (``evaluate(t)``, ``duration``),
    times counted from the motion's first sample (``t0``): a cubic spline through the
    samples, as :func:`read_motion` differentiates them."""

    def __init__(self, motion: UserMotion) -> None:
        from scipy.interpolate import CubicSpline

        self.t0 = float(motion.t[0])
        self.duration = float(motion.t[-1] - motion.t[0])
        bc = "not-a-knot" if motion.t.size >= 4 else "natural"
        self._spline = CubicSpline(motion.t - self.t0, motion.x, axis=0, bc_type=bc)

    def evaluate(self, t: Any) -> MainMotion:
        """The main coordinates and their rates at times ``t`` from the start [s]."""
        tt = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        sp = self._spline
        return MainMotion(sp(tt), sp.derivative(1)(tt), sp.derivative(2)(tt))


def _read_table(path: str | Path) -> tuple[list[str], FloatArray]:
    p = Path(path)
    if not p.is_file():
        raise InvalidMotion(f"cannot read motion file {p}: not a regular file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidMotion(f"cannot read motion file {p}: {exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    require("dynamics", len(lines), f"the inverse dynamics of the {len(lines)} rows of {p}",
            "resample the motion coarser")  # fmt: skip
    if len(lines) < 3:
        raise InvalidMotion(f"{p}: a motion needs a header and at least 2 rows")
    header = [h.strip() for h in lines[0].split(",")]
    rows = []
    for k, ln in enumerate(lines[1:], start=2):
        cells = ln.split(",")
        if len(cells) != len(header):
            raise InvalidMotion(f"{p}: line {k} has {len(cells)} values, the header {len(header)}")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise InvalidMotion(f"{p}: line {k} holds a value that is not a number") from None
    data = np.array(rows, dtype=float)
    if not np.all(np.isfinite(data)):
        raise InvalidMotion(f"{p}: the motion holds values that are not finite")
    return header, data


def read_motion(path: str | Path, mech: Mechanism, deg: bool = False) -> UserMotion:
    """A motion CSV for ``mech``: ``t`` plus main-coordinate names, or plus actuated names.

    Args:
        path: the CSV file.
        mech: the mechanism.
        deg: angular columns in degrees (lengths stay in metres).

    Raises:
        InvalidMotion: missing or unknown columns, too few rows, times not increasing, a
            sample the DGM does not reach (actuated motion).
    """
    header, data = _read_table(path)
    if header[0] != "t":
        raise InvalidMotion(f"{path}: the first column must be t [s], got {header[0]!r}")
    names = header[1:]
    t = data[:, 0]
    if not np.all(np.diff(t) > 0.0):
        raise InvalidMotion(f"{path}: t must be strictly increasing")
    coords, act = list(mech.coordinates), list(mech.actuated)
    if sorted(names) == sorted(coords):
        vals = data[:, [1 + names.index(c) for c in coords]]
        if deg:
            vals = np.where(mech.angular_coordinates, np.radians(vals), vals)
        x, given = vals, "coordinates"
    elif sorted(names) == sorted(act):
        vals = data[:, [1 + names.index(a) for a in act]]
        if deg:
            vals = np.where(mech.prismatic_actuators, vals, np.radians(vals))
        sol = mech.dgm(vals)
        if not np.all(sol.converged):
            j = int(np.argmin(sol.converged))
            raise InvalidMotion(
                f"{path}: sample {j} (t = {t[j]:.6g} s) does not close on the home assembly "
                "branch (DGM)"
            )
        x, given = sol.x, "actuated"
    else:
        raise InvalidMotion(
            f"{path}: columns {names} are neither the main coordinates {coords} nor the "
            f"actuated joints {act} of {mech.name}"
        )
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(t, x, axis=0, bc_type="not-a-knot" if t.size >= 4 else "natural")
    return UserMotion(
        t.copy(), np.asarray(x, dtype=float), spline.derivative(1)(t), spline.derivative(2)(t),
        given,
    )  # fmt: skip


def _closes(mech: Mechanism, law: PaperLaw, n: int) -> bool:
    return bool(np.all(mech.igm(law_motion(mech, law, n).x).closed))


def placed_law(mech: Mechanism, k: int, probe: int = 41) -> PaperLaw:
    """The paper's law ``k`` placed in ``mech``'s workspace (see the module docstring).

    Raises:
        InvalidMotion: the mechanism has no ``alpha``, ``beta`` and ``Z`` coordinates, or no
            tilt amplitude closes around home.
    """
    if not all(c in mech.coordinates for c in ("alpha", "beta", "Z")):
        raise InvalidMotion(
            f"the paper's laws move (alpha, beta, Z); {mech.name} has main coordinates "
            f"{list(mech.coordinates)}: give a motion file (--motion)"
        )
    declared = mech.paper_law_placement
    if declared is not None:
        return PaperLaw(k, z=declared[0], amplitude=declared[1])
    paper = PaperLaw(k)
    if _closes(mech, paper, probe):  # the paper's law runs as it is (SPEC §7)
        return paper
    z = float(mech.home()[mech.coordinates.index("Z")])
    amp = math.pi / 6.0
    if _closes(mech, PaperLaw(k, z=z, amplitude=amp), probe):
        return PaperLaw(k, z=z, amplitude=amp)
    lo, hi = 0.0, amp
    while hi > 1e-3 and not _closes(mech, PaperLaw(k, z=z, amplitude=hi / 2), probe):
        hi /= 2
    if hi <= 1e-3:
        raise InvalidMotion(f"no tilt amplitude of law {k} closes around {mech.name}'s home")
    lo = hi / 2
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        if _closes(mech, PaperLaw(k, z=z, amplitude=mid), probe):
            lo = mid
        else:
            hi = mid
    return PaperLaw(k, z=z, amplitude=lo)


def law_motion(mech: Mechanism, law: PaperLaw, n: int) -> UserMotion:
    """``n`` samples of a law as the mechanism's main coordinates (others held at home).

    Raises:
        MemoryLimitExceeded: the dynamics of ``n`` samples would not fit.
    """
    require("dynamics", n, f"the inverse dynamics of {n} samples", "use fewer --samples")
    t, mm = sample(law, n)
    cols = [mech.coordinates.index(c) for c in ("alpha", "beta", "Z")]
    x = np.broadcast_to(mech.home(), (t.size, mech.n_coordinates)).copy()
    xd = np.zeros_like(x)
    xdd = np.zeros_like(x)
    x[:, cols], xd[:, cols], xdd[:, cols] = mm.x, mm.xd, mm.xdd
    return UserMotion(t, x, xd, xdd, "law")


def closure_labels(mech: Mechanism) -> list[str]:
    """One name per closure: its first frame, or both frames when that one is not unique."""
    closures = mech.chain.spec.closures
    firsts = [c.frame_a for c in closures]
    return [
        c.frame_a if firsts.count(c.frame_a) == 1 else f"{c.frame_a}-{c.frame_b}" for c in closures
    ]


def _columns(mech: Mechanism, res: MotionDynamics) -> tuple[list[str], list[str]]:
    cols, units = ["t"], ["s"]
    for name, ang in zip(mech.coordinates, mech.angular_coordinates, strict=True):
        cols.append(name)
        units.append("rad" if ang else "m")
    eff = mech.effort_units
    for stem in ("q", "qd", "qdd"):
        for name, pr in zip(mech.actuated, mech.prismatic_actuators, strict=True):
            cols.append(f"{stem}_{name}")
            base = "m" if pr else "rad"
            units.append({"q": base, "qd": f"{base}/s", "qdd": f"{base}/s^2"}[stem])
    for stem in ("Q", "Qf", "Qm"):
        for name, u in zip(mech.actuated, eff, strict=True):
            cols.append(f"{stem}_{name}")
            units.append(u)
    if res.closure_force is not None:
        for label, c in zip(closure_labels(mech), mech.chain.spec.closures, strict=True):
            for comp in c.components:  # a masked closure: its kept components only
                rot = comp.startswith("r")
                cols.append(f"{'m' if rot else 'f'}_{label}_{comp[-1]}")
                units.append("N·m" if rot else "N")
    cols += ["sphere_angle_max", "joint_limit_margin", "cond_A", "cond_B"]
    units += ["rad", "rad or m", "-", "-"]
    return cols, units


def motion_units(mech: Mechanism, res: MotionDynamics) -> dict[str, str]:
    """The unit of every column of :func:`motion_csv` (JSON sidecar)."""
    cols, units = _columns(mech, res)
    return dict(zip(cols, units, strict=True))


def motion_csv(mech: Mechanism, res: MotionDynamics) -> str:
    """CSV text of a motion's efforts (``%.17g``), columns labelled by joint and closure."""
    cols, _ = _columns(mech, res)
    parts: list[Any] = [res.t, res.x, res.q, res.qd, res.qdd, res.Q, res.Qf, res.Qm]
    if res.closure_force is not None:
        parts.append(res.closure_force)
    parts.append(res.flags.table())
    table = np.column_stack(parts)
    buf = io.StringIO()
    np.savetxt(buf, table, delimiter=",", fmt="%.17g", header=",".join(cols), comments="")
    return buf.getvalue()
