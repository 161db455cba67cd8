"""Design synthesis, the problem: decision variables and their bounds, the site's target path,
and one evaluation of a candidate design (objectives and constraint margins).

Every objective is a quantity that ``rrs-pin --design FRONT_k.toml sun --year ...`` reports
for the same sampling (docs/synthesis.md gives the formulas and the command):

* ``coverage`` (max): fraction of the target samples reachable with real joints; for the sun,
  the ``tracked_fraction`` of the year grid (daylight samples).
* ``peak_torque`` (min): ``max_i max_t |Q_mi|`` along the energy days [N·m].
* ``rms_torque`` (min): ``max_i RMS_t Q_mi`` along the energy days [N·m].
* ``annual_energy`` (min): mean daily positive motor work × days of the year [J].
* ``singularity_margin`` (max): ``min_t min(1/κ(A_h), 1/κ(B))`` over the trajectory poses.
* ``footprint`` (min): the base radius ``R`` [m].

The torques and energy carry the joint friction of the tracking applications (SPEC §6,
:func:`friction_epsilon`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from rrs_pin.apps.pointing import Mount, direction_from_az_el, orientation_from_normal
from rrs_pin.apps.reachability import FloatArray, ReachableGrid
from rrs_pin.apps.synthesis_bounds import OPTIONAL_VARIABLES, VARIABLES, Bounds, Sampling
from rrs_pin.apps.tracking_energy import DaySamples, energy_days
from rrs_pin.apps.tracking_summary import (
    energy_dates,
    year_energy_summary,
    year_reachable_grid,
)
from rrs_pin.core.exceptions import RrsPinError, SynthesisError
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import guiding_points, igm_array, igm_valid, leg_frames

__all__ = [
    "CONSTRAINTS",
    "OBJECTIVES",
    "VARIABLES",
    "Bounds",
    "Evaluation",
    "Objective",
    "Sampling",
    "Target",
    "aimed_mount",
    "build_target",
    "decode",
    "evaluate",
    "evaluate_design",
    "friction_epsilon",
    "home_margin",
    "initial_population",
    "mount_spec",
    "paper_reference",
]


class Objective(NamedTuple):
    """One objective: name, sense (``"min"`` or ``"max"``), unit and what it is."""

    name: str
    sense: str
    unit: str
    description: str


OBJECTIVES: tuple[Objective, ...] = (
    Objective("coverage", "max", "-", "fraction of the target samples reachable (real joints)"),
    Objective("peak_torque", "min", "N·m", "max over motors and samples of |Q_m|"),
    Objective("rms_torque", "min", "N·m", "max over motors of the RMS of Q_m"),
    Objective("annual_energy", "min", "J", "mean daily positive motor work × days of the year"),
    Objective("singularity_margin", "max", "-", "min over poses of min(1/cond(A_h), 1/cond(B))"),
    Objective("footprint", "min", "m", "base radius R"),
)
CONSTRAINTS = ("home", "joint_limits", "type1", "type2", "coverage")
"""Constraint margins (feasible when every margin is >= 0)."""


def friction_epsilon() -> float:
    """The Coulomb smoothing ``ε`` of the candidates' friction [rad/s]: every candidate keeps
    the paper design's friction data, with the tracking applications' smoothing (SPEC §6)."""
    from rrs_pin.apps.tracking_dynamics import tracking_friction_epsilon

    eps = tracking_friction_epsilon(Design.paper())
    assert eps is not None  # the paper design has friction data
    return eps


# ----------------------------------------------------------------------------- target
@dataclass(frozen=True)
class Target:
    """The sampled target path of a site, computed once per run and shared by the workers.

    Attributes:
        kind: ``"sun-year"`` or ``"satellite"``.
        azimuth, elevation: the coverage samples (daylight or box directions) [rad], (N,).
        days: the energy days (:class:`DaySamples`).
        days_in_year: days of the sampled year (annual energy = mean daily × this).
        sampling: the :class:`Sampling` used.
        description: JSON-ready description of the site and target.
    """

    kind: str
    azimuth: FloatArray
    elevation: FloatArray
    days: tuple[DaySamples, ...]
    days_in_year: int
    sampling: Sampling
    description: dict[str, Any]


def build_target(site: Any, kind: str, sampling: Sampling, sat_lon: float | None = None) -> Target:
    """Sample the target of ``site``: the year's daylight sun directions (pvlib) and the
    energy days, or a geostationary satellite's station-keeping box.

    Args:
        site: a :class:`rrs_pin.apps.sun.Site`.
        kind: ``"sun-year"`` or ``"satellite"``.
        sampling: the sampling settings.
        sat_lon: sub-satellite longitude [rad] (satellite target).

    Raises:
        SynthesisError: the target has no sample above the horizon (no design can cover it).
    """
    import datetime as dt

    year = sampling.year
    n_year = (dt.date(year + 1, 1, 1) - dt.date(year, 1, 1)).days
    desc: dict[str, Any] = {
        "kind": kind,
        "latitude_deg": site.latitude_deg,
        "longitude_deg": site.longitude_deg,
        "altitude_m": site.altitude,
        "tz": site.tz,
        "year": year,
    }
    if kind == "sun-year":
        from rrs_pin.apps.sun import sun_path, year_grid
        from rrs_pin.apps.tracking_energy import day_samples

        sun = sun_path(site, year_grid(site, year, sampling.step, sampling.day_step).times)
        day = np.asarray(sun.daylight, bool)
        if not day.any():
            raise SynthesisError("the sun never rises above the horizon on the sampled days")
        dates = energy_dates(year, sampling.energy_day_step)
        days = tuple(day_samples(site, dates, sampling.energy_step))
        return Target(kind, sun.azimuth[day], sun.elevation[day], days, n_year, sampling, desc)
    if kind != "satellite":
        raise SynthesisError(f"unknown target {kind!r}: use sun-year or satellite")
    if sat_lon is None or not math.isfinite(sat_lon) or abs(sat_lon) > math.pi:
        raise SynthesisError("the satellite target needs --sat-lon within ±180 deg")
    from rrs_pin.apps.satellite import geostationary_look_angles

    box = math.radians(sampling.station_box_deg)
    g = np.linspace(-box, box, 5)
    slat, slon = np.meshgrid(g, sat_lon + g, indexing="ij")
    look = geostationary_look_angles(
        site.latitude, site.longitude, slon.ravel(), site.altitude, sat_latitude=slat.ravel()
    )
    if not np.all(look.visible):
        raise SynthesisError(
            f"the satellite at {math.degrees(sat_lon):.6g} deg is not above the horizon of "
            f"the site everywhere in its station-keeping box: no design can cover it"
        )
    # One day of station keeping: a daily loop round the box (inclination and eccentricity).
    t = np.arange(0.0, 86400.0 + 1e-9, sampling.energy_step)
    ph = 2.0 * math.pi * t / 86400.0
    loop = geostationary_look_angles(
        site.latitude,
        site.longitude,
        sat_lon + box * np.cos(ph),
        site.altitude,
        sat_latitude=box * np.sin(ph),
    )
    n = len(t)
    days = (
        DaySamples(
            loop.azimuth, loop.elevation, np.ones(n, bool), np.ones(n), None,
            sampling.energy_step, "station-keeping day",
        ),
    )  # fmt: skip
    desc["sat_lon_deg"] = math.degrees(sat_lon)
    desc["station_box_deg"] = sampling.station_box_deg
    return Target(kind, look.azimuth, look.elevation, days, n_year, sampling, desc)


# ----------------------------------------------------------------------------- evaluation
def mount_spec(azimuth: float, tilt: float) -> str:
    """The ``--mount AZ,TILT`` text (degrees, full precision) of a mount."""
    return f"{math.degrees(azimuth)!r},{math.degrees(tilt)!r}"


_PAPER = Design.paper()


def decode(bounds: Bounds, x: FloatArray) -> tuple[Design, Mount, float]:
    """Design, mount and working height of the free-variable vector ``x``.

    The mount goes through its ``--mount`` text, so the sun command rebuilds the same floats.

    Raises:
        InvalidDesign: the variables do not make a valid design.
    """

    def get(name: str) -> float | None:
        return bounds.value(name, x)

    fields: dict[str, Any] = {n: get(n) for n in ("R", "L", "l", "r", "theta0")}
    for n in OPTIONAL_VARIABLES:
        v = get(n)
        if v is not None:
            fields[n] = v
    design = _PAPER.replace(**fields)
    mount = Mount.from_spec(mount_spec(get("mount_azimuth") or 0.0, get("mount_tilt") or 0.0))
    return design, mount, float(get("z") or 0.0)


class Evaluation(NamedTuple):
    """One evaluated design.

    Attributes:
        objectives: ``{name: value}`` in the units of :data:`OBJECTIVES` (NaN if not computed).
        margins: ``{constraint: margin}`` (feasible when all >= 0).
        feasible: every margin >= 0 and the objectives computed.
        note: why the design is infeasible or failed, or "".
    """

    objectives: dict[str, float]
    margins: dict[str, float]
    feasible: bool
    note: str

    def vectors(self) -> tuple[FloatArray, FloatArray]:
        """``(F, G)`` for a minimiser: max objectives negated; ``G = −margin`` (<= 0 ok);
        objectives not computed get 1e9."""
        f = []
        for o in OBJECTIVES:
            v = self.objectives.get(o.name, math.nan)
            v = -v if o.sense == "max" else v
            f.append(v if math.isfinite(v) else 1e9)
        g = [-self.margins.get(c, -1.0) for c in CONSTRAINTS]
        return np.array(f), np.array([v if math.isfinite(v) else 1.0 for v in g])


def home_margin(design: Design, z: float) -> float:
    """Margin of the home orientation ``(0, 0, z)``: ``min_i`` of the normalised discriminant
    ``Δ_i/(a_i² + b_i²) = sin² ψ_i`` (< 0: leg i cannot close), of the crank-limit margins and
    of the cone margin ``θ_0 − θ_i`` [rad]."""
    sol = igm_array(design, 0.0, 0.0, z)
    e_r, _ = leg_frames(design)
    pts = guiding_points(design, 0.0, 0.0, z)
    rho = np.einsum("ik,ik->i", pts, e_r)
    n2 = 4.0 * design.L**2 * ((rho - design.R) ** 2 + pts[:, 2] ** 2)
    disc = float(np.min(sol.delta / n2))
    if disc < 0.0:
        return disc
    q = sol.q
    lim = np.minimum(q - design.q_min, design.q_max - q)
    cone = design.theta0 - sol.sphere_angle
    return float(min(disc, np.min(lim), np.min(cone)))


def evaluate(x: FloatArray, bounds: Bounds, target: Target) -> Evaluation:
    """Objectives and constraint margins of the design at ``x`` (see the module docstring)."""
    try:
        design, mount, z = decode(bounds, np.asarray(x, dtype=float))
    except (RrsPinError, ValueError) as exc:
        objectives = {o.name: math.nan for o in OBJECTIVES}
        margins = dict.fromkeys(CONSTRAINTS, -1.0)
        return Evaluation(objectives, margins, False, f"invalid design: {exc}")
    return evaluate_design(design, mount, z, bounds, target)


def evaluate_design(
    design: Design, mount: Mount, z: float, bounds: Bounds, target: Target
) -> Evaluation:
    """Objectives and constraint margins of a design, mount and working height ``z`` [m]."""
    objectives = {o.name: math.nan for o in OBJECTIVES}
    margins = dict.fromkeys(CONSTRAINTS, -1.0)
    objectives["footprint"] = design.R
    normals = direction_from_az_el(target.azimuth, target.elevation) @ mount.rotation
    a, b = orientation_from_normal(normals)
    ok = igm_valid(design, a, b, z, ideal=False)
    objectives["coverage"] = float(np.count_nonzero(ok)) / len(ok) if len(ok) else 0.0
    margins["coverage"] = objectives["coverage"] - bounds.min_coverage
    margins["home"] = home_margin(design, z)
    if margins["home"] < 0.0:
        return Evaluation(objectives, margins, False, "the home orientation does not assemble")
    s = target.sampling
    cache: list[ReachableGrid] = []

    def grid() -> ReachableGrid:
        if not cache:
            cache.append(
                year_reachable_grid(
                    design, z, False, math.radians(s.grid_step_deg), s.boundary_rays, False
                )
            )
        return cache[0]

    try:
        ed = energy_days(design, target.days, mount, z, False, grid, flags=False)
    except (RrsPinError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return Evaluation(objectives, margins, False, f"energy days failed: {exc}")
    summ = year_energy_summary(ed, target.days_in_year)
    if ed.failed or summ["annual_motor_energy_J"] is None:
        note = "; ".join(ed.failed) or "no energy day"
        return Evaluation(objectives, margins, False, f"dynamics failed: {note}")
    objectives["peak_torque"] = float(np.max(summ["peak_motor_torque_Nm"]))
    objectives["rms_torque"] = float(np.max(summ["rms_motor_torque_Nm"]))
    objectives["annual_energy"] = float(summ["annual_motor_energy_J"])
    objectives["singularity_margin"] = ed.margins.inverse_condition
    margins["joint_limits"] = ed.margins.joint_limits + bounds.joint_tolerance
    margins["type1"] = ed.margins.type1 - bounds.min_type1
    margins["type2"] = ed.margins.type2 - bounds.min_type2
    feasible = all(m >= 0.0 for m in margins.values()) and all(
        math.isfinite(v) for v in objectives.values()
    )
    return Evaluation(objectives, margins, feasible, "" if feasible else "a constraint is violated")


def paper_reference(bounds: Bounds, target: Target) -> tuple[dict[str, float], Evaluation]:
    """The paper's design on its wall mount at the default height (SPEC §1, §6-7), in the
    variables of the synthesis, and its evaluation for ``target``."""
    from rrs_pin.apps.pointing import WALL
    from rrs_pin.apps.reachability import DEFAULT_Z

    design = Design.paper()
    variables = {n: float(getattr(design, n)) for n in ("R", "L", "l", "r", "theta0")}
    variables.update(mount_azimuth=WALL.surface_azimuth, mount_tilt=WALL.surface_tilt, z=DEFAULT_Z)
    for n in OPTIONAL_VARIABLES:
        variables[n] = float(getattr(design, n))
    mount = Mount.from_spec(mount_spec(WALL.surface_azimuth, WALL.surface_tilt))
    return variables, evaluate_design(design, mount, DEFAULT_Z, bounds, target)


def aimed_mount(target: Target) -> tuple[float, float]:
    """``(surface_azimuth, surface_tilt)`` [rad] of the mount whose base normal points at the
    mean direction of the target samples (the home orientation then faces the target)."""
    d = np.mean(direction_from_az_el(target.azimuth, target.elevation), axis=0)
    d = d / np.linalg.norm(d)
    return float(math.atan2(d[0], d[1]) % (2.0 * math.pi)), float(math.acos(d[2]))


def initial_population(bounds: Bounds, target: Target, size: int, seed: int) -> FloatArray:
    """The first generation: uniform random designs within the bounds (seeded), half of them
    on the :func:`aimed_mount` (clipped to the mount bounds) so that the search starts with
    designs that see the target."""
    rng = np.random.default_rng(seed)
    lo = np.array([v[1] for v in bounds.free])
    hi = np.array([v[2] for v in bounds.free])
    x = lo + (hi - lo) * rng.random((size, len(lo)))
    aim = dict(zip(("mount_azimuth", "mount_tilt"), aimed_mount(target), strict=True))
    for k, name in enumerate(bounds.names):
        if name in aim:
            x[::2, k] = np.clip(aim[name], lo[k], hi[k])
    return x
