"""Design synthesis, the straightforward evaluation: one design scored through the public
per-day APIs, day by day, with nothing shared between the days or the stages.

:func:`rrs_pin.apps.synthesis_problem.evaluate_design` is the fast path the optimiser runs
(all energy days in one batch, the flags and matrices of the trajectory samples computed once
and shared by the margins and the inverse dynamics). This module scores the same design the
slow way, so that a test can check the fast path against it:

* coverage: the mechanism's full IGM (:meth:`~rrs_pin.mechanisms.interface.Mechanism.igm`,
  configurations included) on the target samples;
* each energy day: :func:`rrs_pin.apps.tracking_summary.analyse_day` (its own sun path from
  pvlib, tracking, daily trajectory and inverse dynamics with friction through
  :meth:`~rrs_pin.mechanisms.interface.Mechanism.inverse_dynamics`);
* margins: :meth:`~rrs_pin.mechanisms.interface.Mechanism.flags` and
  :meth:`~rrs_pin.mechanisms.interface.Mechanism.matrices` of the days' trajectory samples,
  each computed on its own.

It is about twice as slow as the fast path, and only for the ``"sun-year"`` target.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rrs_pin.apps.pointing import (
    direction_from_az_el,
    orientation_from_normal,
    pointing_mechanism,
    pointing_poses,
)
from rrs_pin.apps.synthesis_bounds import Bounds
from rrs_pin.apps.synthesis_problem import (
    CONSTRAINTS,
    OBJECTIVES,
    Evaluation,
    Target,
    decode,
    home_margin,
)
from rrs_pin.apps.tracking_energy import margins_of
from rrs_pin.apps.tracking_summary import analyse_day, energy_dates, year_reachable_grid
from rrs_pin.core.exceptions import RrsPinError, SynthesisError

__all__ = ["evaluate_reference"]


def evaluate_reference(x: Any, bounds: Bounds, target: Target, site: Any) -> Evaluation:
    """The objectives and margins of :func:`~rrs_pin.apps.synthesis_problem.evaluate` at the
    free-variable vector ``x``, computed day by day through the public APIs (see the module
    docstring).

    Args:
        x: the free variables of ``bounds``.
        bounds: the search space (its sampling and limits).
        target: a ``"sun-year"`` target of ``site``.
        site: the :class:`rrs_pin.apps.sun.Site` the target was sampled for (the energy days'
            sun paths are computed again from it).

    Raises:
        SynthesisError: the target is not a sun year.
        InvalidDesign: the variables do not make a valid design.
    """
    if target.kind != "sun-year":
        raise SynthesisError("the straightforward evaluation covers the sun-year target only")
    design, mount, z = decode(bounds, np.asarray(x, dtype=float))
    mech = pointing_mechanism(design)
    objectives = {o.name: math.nan for o in OBJECTIVES}
    margins = dict.fromkeys(CONSTRAINTS, -1.0)
    objectives["footprint"] = design.R
    normals = direction_from_az_el(target.azimuth, target.elevation) @ mount.rotation
    a, b = orientation_from_normal(normals)
    ok = mech.igm(pointing_poses(mech, a, b, z)).valid
    objectives["coverage"] = float(np.count_nonzero(ok)) / len(ok) if len(ok) else 0.0
    margins["coverage"] = objectives["coverage"] - bounds.min_coverage
    margins["home"] = home_margin(design, z)
    if margins["home"] < 0.0:
        return Evaluation(objectives, margins, False, "the home orientation does not assemble")
    s = target.sampling
    grid = year_reachable_grid(
        mech, z, False, math.radians(s.grid_step_deg), s.boundary_rays, False
    )
    energy, torques, poses = [], [], []
    for date in energy_dates(s.year, s.energy_day_step):
        try:
            day = analyse_day(mech, site, date, mount, z, s.energy_step, False, True, grid)
        except (RrsPinError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            return Evaluation(objectives, margins, False, f"energy days failed: {exc}")
        if day.trajectory is None:  # no daylight: no motion, no energy
            energy.append(0.0)
            continue
        if day.dynamics is None:
            return Evaluation(objectives, margins, False, f"dynamics failed: {day.note}")
        energy.append(day.dynamics.motor_energy)
        torques.append(day.dynamics.Qm)
        poses.append(day.trajectory.x)
    if not torques:
        return Evaluation(objectives, margins, False, "dynamics failed: no energy day")
    q_all = np.concatenate(torques)
    objectives["peak_torque"] = float(np.max(np.abs(q_all)))
    objectives["rms_torque"] = float(np.max(np.sqrt(np.mean(q_all**2, axis=0))))
    objectives["annual_energy"] = float(np.mean(energy)) * target.days_in_year
    x_all = np.concatenate(poses)
    pm = margins_of(mech.flags(x_all), mech.matrices(x_all), False)
    objectives["singularity_margin"] = pm.inverse_condition
    margins["joint_limits"] = pm.joint_limits + bounds.joint_tolerance
    margins["type1"] = pm.type1 - bounds.min_type1
    margins["type2"] = pm.type2 - bounds.min_type2
    feasible = all(m >= 0.0 for m in margins.values()) and all(
        math.isfinite(v) for v in objectives.values()
    )
    return Evaluation(objectives, margins, feasible, "" if feasible else "a constraint is violated")
