"""Energy days of a year analysis, batched: commanded daily trajectories, drive torques with
friction, daily motor energy, and the kinematic margins of every pose the mechanism takes.

:func:`energy_days` is what :func:`rrs_pin.apps.tracking_summary.analyse_year` reports for its
energy days and what the design synthesis (:mod:`rrs_pin.apps.synthesis_problem`) optimises,
so that ``rrs-pin sun --year`` re-evaluates a synthesised design exactly. Each day is analysed
as :func:`rrs_pin.apps.tracking_summary.analyse_day` does (commanded orientation = the target,
or the best reachable one; quintic night return; cubic spline; inverse dynamics with friction),
but all days go through one IGM, one best-reachable search and one inverse-dynamics call. The
reachable grid is only needed (and only built, when given as a callable) if a daylight target
is out of reach.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from rrs_pin.apps.pointing import (
    Mount,
    direction_from_az_el,
    orientation_from_normal,
)
from rrs_pin.apps.reachability import (
    BoolArray,
    FloatArray,
    ReachableGrid,
    best_reachable,
    pointing_mechanism,
    pointing_poses,
)
from rrs_pin.apps.tracking import TrackingResult
from rrs_pin.apps.tracking_dynamics import (
    DailyTrajectory,
    commanded_trajectory,
    tracking_dynamics,
    tracking_friction_epsilon,
)
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.mechanisms.interface import Matrices, Mechanism, SampleFlags
from rrs_pin.mechanisms.registry import MechanismLike

__all__ = [
    "DaySamples",
    "EnergyDays",
    "PoseMargins",
    "day_samples",
    "energy_days",
    "margins_of",
    "pose_margins",
]

REFINE_LEVELS = 4
"""Refinements of the best reachable orientation on the energy days (as in ``analyse_day``)."""


class DaySamples(NamedTuple):
    """Target directions of one analysed day, evenly spaced in time (arrays (N,)).

    Attributes:
        azimuth, elevation: target direction in the site horizon frame [rad].
        daylight: samples to track.
        dni: direct normal irradiance [W/m²] (weights of the captured energy).
        times: sample instants (``pandas.DatetimeIndex``) or ``None``.
        step: sample spacing [s].
        label: the day (ISO date) for messages.
    """

    azimuth: FloatArray
    elevation: FloatArray
    daylight: BoolArray
    dni: FloatArray
    times: Any
    step: float
    label: str


def day_samples(site: Any, dates: Sequence[Any], step: float) -> list[DaySamples]:
    """The sun path of each local day in ``dates`` (as ``analyse_day`` samples it)."""
    from rrs_pin.apps.sun import day_times, sun_path

    out = []
    for date in dates:
        sun = sun_path(site, day_times(site, date, step))
        out.append(
            DaySamples(
                sun.azimuth, sun.elevation, sun.daylight, sun.dni, sun.times, step, str(date)
            )
        )
    return out


class PoseMargins(NamedTuple):
    """Kinematic margins over a set of poses (the minimum over the poses and legs).

    Attributes:
        inverse_condition: ``min(1/κ(A_h), 1/κ(B))`` [-], the singularity margin.
        type1: ``1/cond_B`` of the mechanism's flags [-] (the 3-RRS:
            ``min |sin(u_i − q_i)|``, distance from crank-rod collinearity, det B = 0).
        type2: ``1/cond_A`` of the flags [-] (the 3-RRS: ``1/κ(A_h)``, with
            ``A_h = A diag(1, 1, r)``, the Z column scaled by the platform radius so that
            every column is in m²); 0 at det A = 0.
        joint_limits: ``min(q_i − q_min, q_max − q_i, θ_0 − θ_i)`` [rad] (−1 where a leg does
            not close; the cone term only with real joints).
        samples: number of poses.
    """

    inverse_condition: float
    type1: float
    type2: float
    joint_limits: float
    samples: int

    def summary(self) -> dict[str, Any]:
        """JSON-ready scalars."""
        return {
            "min_inverse_condition": self.inverse_condition,
            "min_type1_margin": self.type1,
            "min_type2_inverse_condition": self.type2,
            "min_joint_limit_margin_rad": self.joint_limits,
            "margin_pose_samples": self.samples,
        }


def pose_margins(
    mech: MechanismLike, alpha: FloatArray, beta: FloatArray, z: float, ideal: bool = False
) -> PoseMargins:
    """Singularity and joint-limit margins over the poses ``(α_k, β_k, z)`` (see
    :class:`PoseMargins`), from the mechanism's flags and matrices."""
    m = pointing_mechanism(mech)
    a = np.asarray(alpha, dtype=float).reshape(-1)
    b = np.asarray(beta, dtype=float).reshape(-1)
    if a.size == 0:
        return PoseMargins(math.nan, math.nan, math.nan, math.nan, 0)
    fl, mats = m.flags_and_matrices(pointing_poses(m, a, b, z))
    return margins_of(fl, mats, ideal)


def _singular_values(m: FloatArray) -> FloatArray:
    """Singular values of a stack of matrices (M, r, c), in decreasing order: the sorted
    ``|diagonal|`` when every matrix is diagonal (the 3-RRS's ``B``: what LAPACK's SVD returns
    for a diagonal matrix, bit for bit, without one SVD per matrix), else ``numpy``'s SVD."""
    r, c = m.shape[-2:]
    if r == c and not np.any(m[:, ~np.eye(r, dtype=bool)]):
        return -np.sort(-np.abs(np.diagonal(m, axis1=-2, axis2=-1)), axis=-1)
    return np.asarray(np.linalg.svd(m, compute_uv=False))


def margins_of(fl: SampleFlags, mats: Matrices, ideal: bool = False) -> PoseMargins:
    """:class:`PoseMargins` of poses from their flags and matrices (:func:`pose_margins`)."""
    n = fl.n_samples
    if n == 0:
        return PoseMargins(math.nan, math.nan, math.nan, math.nan, 0)
    closes = np.isfinite(fl.sphere_angle_max)
    big_b = np.asarray(mats.B)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv_a = np.where(closes, np.nan_to_num(1.0 / fl.cond_A, nan=0.0), 0.0)
        sv = np.full((n, 1), np.nan)
        ok_b = closes & np.all(np.isfinite(big_b), axis=(-2, -1))
        if ok_b.any():
            sv_b = _singular_values(big_b[ok_b])
            sv = np.full((n, sv_b.shape[-1]), np.nan)
            sv[ok_b] = sv_b
        inv_b = np.where(closes, np.nan_to_num(sv[:, -1] / sv[:, 0], nan=0.0), 0.0)
        type1 = np.where(closes, np.nan_to_num(1.0 / fl.cond_B, nan=0.0), 0.0)
    lim = np.asarray(fl.joint_limit_margin, dtype=float)
    if not ideal:
        lim = np.minimum(lim, fl.theta0 - fl.sphere_angle_max)
    lim_min = np.where(closes, np.nan_to_num(lim, nan=-1.0), -1.0)
    return PoseMargins(
        float(np.min(np.minimum(inv_a, inv_b))),
        float(np.min(type1)),
        float(np.min(inv_a)),
        float(np.min(lim_min)),
        int(n),
    )


class EnergyDays(NamedTuple):
    """Torques, energy and margins of the energy days (see :func:`energy_days`).

    Attributes:
        daily_energy: positive mechanical work of each day [J], NaN where it failed, (E,).
        peak_torque: ``max |Q_mi|`` over every day and sample, per motor [N·m or N], (n,).
        rms_torque: RMS of ``Q_mi`` over all samples of the days, per motor [N·m or N], (n,).
        margins: :class:`PoseMargins` over every trajectory sample of the days.
        outside: trajectory samples outside the analysed workspace.
        failed: ``"day: reason"`` for each day whose dynamics failed.
        samples: trajectory samples of the days whose dynamics succeeded.
        flags: per-sample :class:`~rrs_pin.mechanisms.interface.SampleFlags` of every
            trajectory sample of the days (outside the sphere cone or the crank limits, near
            a singularity).
        friction_epsilon: the Coulomb smoothing ``ε`` of the torques [rad/s]
            (:func:`~rrs_pin.apps.tracking_dynamics.tracking_friction_epsilon`; ``None`` when
            no day's dynamics ran).
    """

    daily_energy: FloatArray
    peak_torque: FloatArray
    rms_torque: FloatArray
    margins: PoseMargins
    outside: int
    failed: list[str]
    samples: int
    flags: SampleFlags | None = None
    friction_epsilon: float | None = None


def _commanded(
    mech: Mechanism,
    normals: FloatArray,
    reachable: BoolArray,
    z: float,
    grid: ReachableGrid | Callable[[], ReachableGrid],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Target orientation where reachable, else the best reachable one (as track_directions,
    whose best-reachable search treats every target on its own)."""
    a, b = orientation_from_normal(normals)
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    err = np.zeros(len(a))
    miss = np.flatnonzero(~reachable)
    if len(miss):
        g = grid() if callable(grid) else grid
        a[miss], b[miss], err[miss] = best_reachable(mech, normals[miss], z, g, REFINE_LEVELS)
    return a, b, err


def energy_days(
    mech: MechanismLike,
    days: Sequence[DaySamples],
    mount: Mount,
    z: float,
    ideal: bool,
    grid: ReachableGrid | Callable[[], ReachableGrid],
    return_time: float = 3600.0,
    flags: bool = True,
) -> EnergyDays:
    """Daily trajectories, torques with friction, energy and pose margins of ``days``.

    Args:
        mech: the mechanism (or a family design).
        days: the sampled days (:func:`day_samples`).
        mount: base mount (gravity is rotated into its base frame).
        z: platform height [m].
        ideal: ideal joints.
        grid: the reachable grid at ``z`` (or a callable building it on first need).
        return_time: duration of each night move [s].
        flags: compute the per-sample flags (``EnergyDays.flags``; ``None`` without them).
            The synthesis leaves them out: it scores the poses by ``margins`` already.
    """
    m = pointing_mechanism(mech)
    sizes = [len(d.azimuth) for d in days]
    az = np.concatenate([d.azimuth for d in days]) if days else np.zeros(0)
    el = np.concatenate([d.elevation for d in days]) if days else np.zeros(0)
    day = np.concatenate([d.daylight for d in days]) if days else np.zeros(0, bool)
    normals = direction_from_az_el(az, el) @ mount.rotation
    ta, tb = orientation_from_normal(normals)
    ta, tb = np.array(ta, dtype=float), np.array(tb, dtype=float)
    alpha = np.full(len(az), np.nan)
    beta = np.full(len(az), np.nan)
    err = np.full(len(az), np.nan)
    reach = np.zeros(len(az), dtype=bool)
    reach_ideal = np.zeros(len(az), dtype=bool)
    idx = np.flatnonzero(day)
    if len(idx):  # night samples are not tracked (nor solved)
        poses = pointing_poses(m, ta[idx], tb[idx], z)
        reach[idx] = m.reachable(poses, ideal)
        reach_ideal[idx] = reach[idx] if ideal else m.reachable(poses, True)
        alpha[idx], beta[idx], err[idx] = _commanded(m, normals[idx], reach[idx], z, grid)
    trajs: list[tuple[int, DailyTrajectory]] = []
    energy = np.full(len(days), np.nan)
    failed: list[str] = []
    home_ok: bool | None = None
    start = 0
    for k, (d, n) in enumerate(zip(days, sizes, strict=True)):
        sl = slice(start, start + n)
        start += n
        if not d.daylight.any():
            energy[k] = 0.0  # analyse_day: no daylight, no motion
            continue
        nan = np.full(n, np.nan)
        res = TrackingResult(
            times=d.times,
            azimuth=d.azimuth,
            elevation=d.elevation,
            daylight=d.daylight,
            dni=d.dni,
            target_alpha=ta[sl],
            target_beta=tb[sl],
            reachable=reach[sl],
            reachable_ideal=reach_ideal[sl],
            alpha=alpha[sl],
            beta=beta[sl],
            pointing_error=err[sl],
            det_a_ratio=nan,  # not needed for the trajectory
            det_b_ratio=nan,
            singularity_distance=nan,
            z=float(z),
            mount=mount,
            ideal=bool(ideal),
            step=float(d.step),
            n_days=1.0,
        )
        if home_ok is None:  # the same for every day: tested once
            home_ok = bool(m.reachable(pointing_poses(m, 0.0, 0.0, z), ideal))
        try:
            trajs.append((k, commanded_trajectory(m, res, return_time, home_ok=home_ok)))
        except RrsPinError as exc:
            failed.append(f"{d.label}: {exc}")
    if trajs and m.closed_form:  # daily_trajectory's validity check, every day at once
        valid = m.reachable(np.concatenate([t.x for _, t in trajs]), ideal)
        cuts = np.cumsum([len(t.t) for _, t in trajs])[:-1]
        trajs = [
            (k, t._replace(valid=v)) for (k, t), v in zip(trajs, np.split(valid, cuts), strict=True)
        ]
    else:  # the generic engine warm-starts Newton along a batch: day by day, as daily_trajectory
        trajs = [(k, t._replace(valid=m.reachable(t.x, ideal))) for k, t in trajs]
    outside = sum(int(np.count_nonzero(~t.valid)) for _, t in trajs)
    ia, ib = m.coordinates.index("alpha"), m.coordinates.index("beta")
    x_all = np.concatenate([t.x for _, t in trajs]) if trajs else np.zeros((0, m.n_coordinates))
    # the flags and matrices of every trajectory sample, once: the margins, the sample flags
    # and the inverse dynamics (which would compute the flags again) share them
    x_m = pointing_poses(m, x_all[:, ia], x_all[:, ib], z)
    fl, mats = m.flags_and_matrices(x_m) if len(x_m) else (None, None)
    if fl is None or mats is None:
        margins = PoseMargins(math.nan, math.nan, math.nan, math.nan, 0)
    else:
        margins = margins_of(fl, mats, ideal)
    shared = fl if fl is not None and _same(x_m, x_all) else None  # the flags of x_all
    sample = (shared if shared is not None else m.flags(x_all)) if flags else None
    results = _dynamics(m, trajs, mount, days, failed, shared)
    qms = []
    for k, (t_k, qm, p) in results.items():
        energy[k] = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t_k)))
        qms.append(qm)
    if qms:
        q_all = np.concatenate(qms)
        peak = np.max(np.abs(q_all), axis=0)
        rms = np.sqrt(np.mean(q_all**2, axis=0))
    else:
        peak = rms = np.full(m.n_actuated, np.nan)
    n_ok = sum(len(v[0]) for v in results.values())
    eps = tracking_friction_epsilon(m) if results else None
    return EnergyDays(energy, peak, rms, margins, outside, failed, n_ok, sample, eps)


def _same(a: FloatArray, b: FloatArray) -> bool:
    """The two pose arrays hold the same values (the margins' poses are the trajectories')."""
    return a.shape == b.shape and bool(np.array_equal(a, b))


def _dynamics(
    mech: Mechanism,
    trajs: list[tuple[int, DailyTrajectory]],
    mount: Mount,
    days: Sequence[DaySamples],
    failed: list[str],
    flags: SampleFlags | None = None,
) -> dict[int, tuple[FloatArray, FloatArray, FloatArray]]:
    """``{day index: (t, Q_m, positive power)}``: one inverse-dynamics call for all days
    (given ``flags``, the flags of all their samples), and day by day when it fails (to name
    the failing days)."""
    if not trajs:
        return {}
    out: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}

    def unpack(t: DailyTrajectory, qm: FloatArray, qd: FloatArray) -> tuple[Any, Any, Any]:
        return t.t, qm, np.sum(np.maximum(qm * qd, 0.0), axis=1)

    offset = 0.0
    pieces = []
    for _, t in trajs:  # one increasing time axis (the dynamics are sample-wise)
        pieces.append(t.t + offset)
        offset += float(t.t[-1]) + 1.0
    joined = DailyTrajectory(
        np.concatenate(pieces),
        np.concatenate([t.x for _, t in trajs]),
        np.concatenate([t.xd for _, t in trajs]),
        np.concatenate([t.xdd for _, t in trajs]),
        np.concatenate([t.tracking for _, t in trajs]),
        np.concatenate([t.valid for _, t in trajs]),
        False,
    )
    try:
        dyn = tracking_dynamics(mech, joined, mount, flags=flags)
    except RrsPinError:
        for k, t in trajs:
            try:
                dk = tracking_dynamics(mech, t, mount)
            except RrsPinError as exc:
                failed.append(f"{days[k].label}: {exc}")
                continue
            out[k] = unpack(t, dk.Qm, dk.qd)
        return out
    start = 0
    for k, t in trajs:
        sl = slice(start, start + len(t.t))
        start += len(t.t)
        out[k] = unpack(t, dyn.Qm[sl], dyn.qd[sl])
    return out
