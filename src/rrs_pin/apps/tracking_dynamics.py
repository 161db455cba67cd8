"""A sun-timed trajectory of the platform (with the night return) and its drive torques and
energy.

The friction of the tracking applications smooths its Coulomb term with
:data:`~rrs_pin.mechanisms.rrs.design.TRACKING_EPSILON` unless the design sets
``friction.eps`` (SPEC §6: at ~7e-5 rad/s the paper laws' 1e-4 rad/s would cut the Coulomb
torque by ~40 %); :func:`tracking_friction_epsilon` is the value used.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rrs_pin.apps.pointing import (
    WALL,
    Mount,
    base_gravity,
)
from rrs_pin.apps.reachability import (
    BoolArray,
    FloatArray,
    _valid,
    pointing_mechanism,
    pointing_poses,
)
from rrs_pin.apps.tracking import TrackingResult
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.mechanisms.interface import Mechanism, SampleFlags
from rrs_pin.mechanisms.registry import MechanismLike
from rrs_pin.mechanisms.rrs.design import TRACKING_EPSILON

__all__ = [
    "TRACKING_EPSILON",
    "DailyTrajectory",
    "TrackingDynamics",
    "commanded_trajectory",
    "daily_trajectory",
    "dynamics_available",
    "spline_derivatives",
    "tracking_design",
    "tracking_dynamics",
    "tracking_friction_epsilon",
]


def tracking_design(design: Any) -> Any:
    """``design`` (a 3-RRS :class:`~rrs_pin.mechanisms.rrs.design.Design`) with the friction
    smoothing of the tracking applications: its own ``friction.eps`` when set, else
    :data:`TRACKING_EPSILON` (SPEC §6)."""
    from rrs_pin.mechanisms.rrs.friction import with_default_epsilon

    return with_default_epsilon(design, TRACKING_EPSILON)


def tracking_friction_epsilon(mech: Any) -> float | None:
    """The Coulomb smoothing ``ε`` the tracking applications use for a mechanism or a design
    [rad/s]: its friction's own ``eps`` when set, else :data:`TRACKING_EPSILON` (SPEC §6);
    ``None`` without friction data."""
    friction = getattr(mech, "friction", None)
    if friction is None:
        return None
    epsilon = getattr(friction, "epsilon", None)
    if callable(epsilon):
        return float(epsilon(TRACKING_EPSILON))
    eps = getattr(friction, "eps", None)
    return None if eps is None else float(eps)


# ----------------------------------------------------------------------------- trajectory
def _smoothstep(s: NDArray[Any]) -> FloatArray:
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


class DailyTrajectory(NamedTuple):
    """Commanded daily motion, timed by the sun (arrays (N,) and (N, 3)).

    Attributes:
        t: time from the first sample [s].
        x, xd, xdd: the main coordinates (``(α, β, Z)`` for the 3-RRS) and their first two
            time derivatives (analytic, from the cubic spline of ``α, β``; the other
            coordinates are constant) [rad or m] per s⁰, s⁻¹, s⁻².
        tracking: True on daylight samples (the sun is followed), False on the night return.
        valid: the real-joint (or ideal, as analysed) IGM validity of each sample.
        periodic: the spline is periodic (a repeatable day).
    """

    t: FloatArray
    x: FloatArray
    xd: FloatArray
    xdd: FloatArray
    tracking: BoolArray
    valid: BoolArray
    periodic: bool


def _runs(mask: BoolArray) -> list[tuple[int, int]]:
    """Maximal runs [i0, i1] of True in a 1-D mask (non-cyclic)."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


def daily_trajectory(
    mech: MechanismLike,
    result: TrackingResult,
    return_time: float = 3600.0,
    oversample: int = 1,
) -> DailyTrajectory:
    """The commanded orientation over the analysed span, with a smooth return at night.

    Daylight samples follow ``(result.alpha, result.beta)`` (the sun, or the best reachable
    orientation); each night goes back to the home orientation ``(0, 0)`` with a quintic
    (C², rest-to-rest) blend within ``return_time`` after sunset, parks, and returns to the
    sunrise orientation within ``return_time`` before sunrise (straight from sunset to
    sunrise orientation if home is not reachable at ``Z``). When the span starts and ends at
    night the night wraps around (a repeatable day) and the spline is periodic. ``Z`` is
    constant. The knots are reachable by construction; between knots, where the command
    follows the workspace boundary, the spline may cross it slightly (a few hundredths of a
    degree of sphere-joint angle in the tests), which :attr:`DailyTrajectory.valid` reports
    when ``oversample > 1``.

    Args:
        mech: the mechanism or a family design (for the validity check).
        result: a :func:`track_sun` result on evenly spaced samples.
        return_time: duration of each night move [s].
        oversample: evaluate the spline ``oversample`` times more densely than the samples.

    Raises:
        RrsPinError: if the result has fewer than 4 samples or no time step.
    """
    m = pointing_mechanism(mech)
    traj = commanded_trajectory(m, result, return_time, oversample)
    return traj._replace(valid=m.reachable(traj.x, result.ideal))


def commanded_trajectory(
    mech: Mechanism,
    result: TrackingResult,
    return_time: float = 3600.0,
    oversample: int = 1,
    home_ok: bool | None = None,
) -> DailyTrajectory:
    """:func:`daily_trajectory` without its validity check (``valid`` all True), for a
    caller that checks the samples of several days at once; ``home_ok``, whether the home
    orientation is reachable at ``result.z`` when the caller knows it (None: tested here).

    Raises:
        RrsPinError: if the result has fewer than 4 samples or no time step.
    """
    day = result.daylight & np.isfinite(result.alpha)
    n = len(day)
    if n < 4 or result.step <= 0:
        raise RrsPinError("a daily trajectory needs at least 4 evenly spaced timed samples")
    m = mech
    t = result.step * np.arange(n, dtype=float)
    if home_ok is None:
        home_ok = bool(_valid(m, np.zeros(1), np.zeros(1), result.z, result.ideal)[0])
    ang = np.zeros((n, 2))
    ang[day, 0], ang[day, 1] = result.alpha[day], result.beta[day]
    periodic = bool(day.any() and not day[0] and not day[-1])
    if not day.any():
        ang[:] = 0.0 if home_ok else np.nan
    else:
        cyc = n - 1 if periodic else n  # the last sample repeats the first one when periodic
        night = ~day[:cyc]
        runs = _runs(night)
        if periodic and len(runs) > 1 and runs[0][0] == 0 and runs[-1][1] == cyc - 1:
            runs = [(runs[-1][0], runs[0][1] + cyc)] + runs[1:-1]  # the night across the end
        for i0, i1 in runs:
            idx = np.arange(i0, i1 + 1) % cyc
            p, q = i0 - 1, i1 + 1
            if not periodic and (p < 0 or q >= cyc):
                ang[idx] = ang[q % cyc] if p < 0 else ang[p]  # hold at the ends of the span
                continue
            tp, tq = p * result.step, q * result.step
            s = np.arange(i0, i1 + 1) * result.step - tp
            big_t = tq - tp
            pa, qa = ang[p % cyc], ang[q % cyc]
            if home_ok:
                r = min(return_time, 0.5 * big_t)
                out = _smoothstep(s / r)[:, None]
                back = _smoothstep((s - (big_t - r)) / r)[:, None]
                ang[idx] = pa * (1.0 - out) + qa * back
            else:
                ang[idx] = pa + (qa - pa) * _smoothstep(s / big_t)[:, None]
        if periodic:
            ang[-1] = ang[0]
    ang = np.unwrap(ang, axis=0)
    tt = np.linspace(t[0], t[-1], (n - 1) * max(1, int(oversample)) + 1)
    s0, s1, s2 = spline_derivatives(t, ang, periodic, tt)
    xs = pointing_poses(m, s0[:, 0], s0[:, 1], result.z)
    xds = np.zeros_like(xs)
    xdds = np.zeros_like(xs)
    cols = [m.coordinates.index("alpha"), m.coordinates.index("beta")]
    xds[:, cols], xdds[:, cols] = s1, s2
    track = np.interp(tt, t, day.astype(float)) > 0.5
    return DailyTrajectory(tt, xs, xds, xdds, track, np.ones(len(tt), dtype=bool), periodic)


def spline_derivatives(
    t: FloatArray, y: FloatArray, periodic: bool, at: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Values, first and second derivatives at ``at`` of the cubic spline through ``y(t)``
    (``y`` (n, k), ``n ≥ 4``) that ``scipy.interpolate.CubicSpline(t, y, axis=0,
    bc_type="periodic" if periodic else "not-a-knot")`` builds: its linear systems for the
    knot slopes (its formulas, the same LAPACK ``gtsv``), then the cubic of each interval,
    with none of its per-call checks (a daily trajectory builds one per day; a test
    compares the two).

    Raises:
        ValueError: ``periodic`` and ``y`` does not end where it starts.
        numpy.linalg.LinAlgError: a singular system (coincident knots).
    """
    from scipy.linalg.lapack import dgtsv

    tk = np.asarray(t, dtype=float)
    yk = np.asarray(y, dtype=float)
    n = len(tk)
    if periodic and not np.allclose(yk[0], yk[-1], rtol=1e-15, atol=1e-15):
        raise ValueError("a periodic spline needs its first and last values equal")
    dx = np.diff(tk)
    dxr = dx[:, None]
    slope = np.diff(yk, axis=0) / dxr
    band = np.zeros((3, n))  # rows: upper diagonal, diagonal, lower diagonal
    rhs = np.empty(yk.shape)
    band[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
    band[0, 2:] = dx[:-1]
    band[-1, :-2] = dx[1:]
    rhs[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])

    def solve(ab: FloatArray, b: FloatArray) -> FloatArray:
        *_, x, info = dgtsv(ab[2, :-1], ab[1, :], ab[0, 1:], b)
        if info > 0:
            raise np.linalg.LinAlgError("singular matrix")
        return np.asarray(x)

    if periodic:  # the condensed (n - 2) system of the (n - 1) periodic unknowns
        band = band[:, :-1]
        band[1, 0] = 2 * (dx[-1] + dx[0])
        band[0, 1] = dx[-1]
        rhs = rhs[:-1]
        rhs[0] = 3 * (dxr[0] * slope[-1] + dxr[-1] * slope[0])
        rhs[-1] = 3 * (dxr[-1] * slope[-2] + dxr[-2] * slope[-1])
        b2 = np.zeros_like(rhs[:-1])
        b2[0], b2[-1] = -dx[0], -dx[-3]
        s1 = solve(band[:, :-1], rhs[:-1].copy())
        s2 = solve(band[:, :-1], b2)
        s_m1 = (rhs[-1] - dx[-2] * s1[0] - dx[-1] * s1[-1]) / (
            2 * (dx[-1] + dx[-2]) + dx[-2] * s2[0] + dx[-1] * s2[-1]
        )
        dydx = np.empty(yk.shape)
        dydx[:-2] = s1 + s_m1 * s2
        dydx[-2] = s_m1
        dydx[-1] = dydx[0]
    else:  # not-a-knot ends
        band[1, 0] = dx[1]
        band[0, 1] = d = tk[2] - tk[0]
        rhs[0] = ((dxr[0] + 2 * d) * dxr[1] * slope[0] + dxr[0] ** 2 * slope[1]) / d
        band[1, -1] = dx[-2]
        band[-1, -2] = d = tk[-1] - tk[-3]
        rhs[-1] = (dxr[-1] ** 2 * slope[-2] + (2 * d + dxr[-1]) * dxr[-2] * slope[-1]) / d
        dydx = solve(band, rhs)
    # the cubic of each interval (scipy's CubicHermiteSpline coefficients)
    tc = (dydx[:-1] + dydx[1:] - 2 * slope) / dxr
    c0, c1, c2, c3 = tc / dxr, (slope - dydx[:-1]) / dxr - tc, dydx[:-1], yk[:-1]
    xs = np.asarray(at, dtype=float)
    if periodic:  # as PPoly's periodic extrapolation
        xs = tk[0] + (xs - tk[0]) % (tk[-1] - tk[0])
    k = np.clip(np.searchsorted(tk, xs, side="right") - 1, 0, n - 2)
    h = (xs - tk[k])[:, None]
    c0, c1, c2, c3 = c0[k], c1[k], c2[k], c3[k]
    return (
        ((c0 * h + c1) * h + c2) * h + c3,
        (3.0 * c0 * h + 2.0 * c1) * h + c2,
        6.0 * c0 * h + 2.0 * c1,
    )


class TrackingDynamics(NamedTuple):
    """Motor torques and energy along a daily trajectory.

    Attributes:
        t: times [s], shape (N,).
        q, qd: actuated values and rates (the cranks of the 3-RRS) [rad, rad/s or m, m/s],
            (N, n).
        Qm: actuated efforts with friction ``Q + Q_f`` [N·m or N], (N, n).
        power: ``Q_mi q̇_i`` [W], (N, n).
        motor_energy: positive mechanical work ``∫ Σ max(Q_mi q̇_i, 0) dt`` [J].
        absolute_work: ``∫ Σ |Q_mi q̇_i| dt`` [J].
        net_work: ``∫ Σ Q_mi q̇_i dt`` [J].
        peak_torque: ``max_t |Q_mi|`` per motor [N·m or N], (n,).
        rms_torque: RMS of ``Q_mi`` per motor [N·m or N], (n,).
        friction_epsilon: the Coulomb smoothing ``ε`` of the friction [rad/s] (``None``
            without friction).
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    Qm: FloatArray
    power: FloatArray
    motor_energy: float
    absolute_work: float
    net_work: float
    peak_torque: FloatArray
    rms_torque: FloatArray
    friction_epsilon: float | None = None


def _trapezoid(y: FloatArray, x: FloatArray) -> float:
    """Trapezoidal rule (numpy's own is named differently across versions)."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def dynamics_available() -> bool:
    """Whether :mod:`rrs_pin.analysis.dynamics` (inverse dynamics) can be imported."""
    try:
        from rrs_pin.analysis.dynamics import inverse_dynamics  # noqa: F401
    except ImportError:
        return False
    return True


def tracking_dynamics(
    mech: MechanismLike,
    trajectory: DailyTrajectory,
    mount: Mount = WALL,
    friction: bool = True,
    identified: Any = None,
    flags: SampleFlags | None = None,
) -> TrackingDynamics:
    """Inverse dynamics with friction along ``trajectory`` and the daily motor energy.

    Gravity is rotated into the base frame of ``mount`` (``Mᵀ (0, 0, −|g|)`` with ``|g|`` =
    the norm of the mechanism's gravity, :meth:`~rrs_pin.mechanisms.interface.Mechanism.
    with_gravity`), so the wall mount keeps the SPEC's ``(−9.81, 0, 0)``; the friction
    smoothing is :data:`TRACKING_EPSILON`.

    With ``identified`` (an :class:`~rrs_pin.analysis.identified_model.IdentifiedModel`) the
    torques are the identified model's (its inertias and friction, under the mount's gravity),
    else the mechanism's own (:meth:`~rrs_pin.mechanisms.interface.Mechanism.
    inverse_dynamics`).

    ``flags``, the mechanism's flags of ``trajectory.x`` when the caller has them, spare
    the inverse dynamics computing them again.

    The dynamics run wherever the legs close; samples outside the analysed workspace (e.g.
    a spline chord just past the sphere cone between two boundary orientations) are not
    rejected here but counted in :attr:`DailyTrajectory.valid`.

    Raises:
        RrsPinError: if the dynamics are not available.
        OutOfWorkspace, ClosureNotConverged: from the inverse dynamics, where a leg cannot
            close.
    """
    m = pointing_mechanism(mech)
    g = float(np.linalg.norm(m.gravity))
    if identified is not None:
        from rrs_pin.analysis.identified_model import identified_dynamics

        im = identified.with_gravity(base_gravity(mount, g))
        im = dataclasses.replace(im, design=tracking_design(im.design))
        ident = identified_dynamics(
            im, trajectory.t, trajectory.x, trajectory.xd, trajectory.xdd, friction=friction
        )
        return _tracking_result(trajectory, ident)
    try:
        res = m.with_gravity(base_gravity(mount, g)).inverse_dynamics(
            trajectory.t,
            trajectory.x,
            trajectory.xd,
            trajectory.xdd,
            friction=friction,
            epsilon=tracking_friction_epsilon(m),
            flags=flags,
        )
    except ImportError as exc:
        raise RrsPinError(f"inverse dynamics is not available: {exc}") from exc
    return _tracking_result(trajectory, res)


def _tracking_result(trajectory: DailyTrajectory, res: Any) -> TrackingDynamics:
    """Energy and torque figures of an inverse-dynamics result along ``trajectory``."""
    qm = np.asarray(res.Qm, dtype=float)
    qd = np.asarray(res.qd, dtype=float)
    p = qm * qd
    return TrackingDynamics(
        trajectory.t,
        np.asarray(res.q, dtype=float),
        qd,
        qm,
        p,
        float(_trapezoid(np.sum(np.maximum(p, 0.0), axis=1), trajectory.t)),
        float(_trapezoid(np.sum(np.abs(p), axis=1), trajectory.t)),
        float(_trapezoid(np.sum(p, axis=1), trajectory.t)),
        np.max(np.abs(qm), axis=0),
        np.sqrt(np.mean(qm**2, axis=0)),
        res.friction_epsilon,
    )
