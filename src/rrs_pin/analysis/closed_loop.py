"""Closed-loop check: the forward dynamics driven by the inverse model follows the commanded law."""

from __future__ import annotations

import itertools
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rrs_pin.analysis.forward import (
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    FloatArray,
    ForwardMethod,
    ForwardResult,
    initial_state,
    orientation_error,
    simulate,
)
from rrs_pin.analysis.torque_inputs import InverseDynamicsTorques
from rrs_pin.analysis.trajectory import Trajectory, sample_times
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import platform_pose
from rrs_pin.mechanisms.rrs.urdf import Variant

__all__ = [
    "ClosedLoopReport",
    "closed_loop_check",
    "tracking_report",
    "trajectory_commands",
]


# ----------------------------------------------------------------------------- closed loop
class Commands(NamedTuple):
    """Commanded ``(α, β, Z)`` (N, 3) and platform rotations (N, 3, 3) at sample times."""

    x: FloatArray
    rotation: FloatArray


def trajectory_commands(design: Design, traj: Trajectory, t: ArrayLike) -> Commands:
    """The commanded pose of a trajectory at times ``t``."""
    mm = traj.evaluate(np.asarray(t, dtype=float))
    pose = platform_pose(design, mm.x[:, 0], mm.x[:, 1], mm.x[:, 2])
    return Commands(np.array(mm.x), np.array(pose.rotation))


class ClosedLoopReport(NamedTuple):
    """Tracking of a commanded trajectory by a forward simulation.

    Attributes:
        max_orientation_error: max geodesic angle between commanded and simulated platform
            rotations [rad].
        max_phi_error, max_theta_error: max |Δα|, |Δβ| [rad]; max_z_error: max |ΔZ| [m].
        max_closure_residual: max closure residual along the run [m].
        segments: the forward runs (one per shooting segment); commands: the commanded poses
            at their samples (one array per segment).
    """

    max_orientation_error: float
    max_phi_error: float
    max_theta_error: float
    max_z_error: float
    max_closure_residual: float
    segments: tuple[ForwardResult, ...]
    commands: tuple[Commands, ...]

    @property
    def result(self) -> ForwardResult:
        """The first (with single shooting: the only) forward run."""
        return self.segments[0]

    def summary(self) -> dict[str, Any]:
        """Plain figures (JSON-friendly)."""
        r = self.result
        return {
            "max_orientation_error_rad": self.max_orientation_error,
            "max_alpha_error_rad": self.max_phi_error,
            "max_beta_error_rad": self.max_theta_error,
            # the names before α, β were the vocabulary (kept for the readers of the JSON)
            "max_phi_error_rad": self.max_phi_error,
            "max_theta_error_rad": self.max_theta_error,
            "max_Z_error_m": self.max_z_error,
            "max_closure_residual_m": self.max_closure_residual,
            "method": r.method,
            "model": r.model,
            "friction": r.friction,
            "integrator": r.integrator,
            "rtol": r.rtol,
            "atol": r.atol,
            "segments": len(self.segments),
            "nfev": sum(s.nfev for s in self.segments),
            "runtime_s": sum(s.runtime for s in self.segments),
            "samples": sum(int(s.t.size) for s in self.segments),
        }


def tracking_report(
    design: Design, traj: Trajectory, results: ForwardResult | tuple[ForwardResult, ...]
) -> ClosedLoopReport:
    """Compare forward runs with the trajectory they should follow."""
    runs = (results,) if isinstance(results, ForwardResult) else tuple(results)
    cmds = tuple(trajectory_commands(design, traj, r.t) for r in runs)
    err = np.concatenate(
        [orientation_error(c.rotation, r.rotation) for c, r in zip(cmds, runs, strict=True)]
    )
    dx = np.concatenate([np.abs(r.x - c.x) for c, r in zip(cmds, runs, strict=True)])
    resid = np.concatenate([r.closure_residual for r in runs])
    return ClosedLoopReport(
        float(np.max(err)),
        float(np.max(dx[:, 0])),
        float(np.max(dx[:, 1])),
        float(np.max(dx[:, 2])),
        float(np.max(resid)),
        runs,
        cmds,
    )


def closed_loop_check(
    design: Design,
    traj: Trajectory,
    friction: bool = False,
    model: Variant = "paper",
    method: ForwardMethod = "reduced",
    n: int = 101,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    integrator: str | None = None,
    segments: int = 1,
) -> ClosedLoopReport:
    """Feed the inverse-dynamics torques of ``traj`` back into the forward dynamics.

    The run starts from the trajectory's initial state; with ``friction`` the torques are
    ``Q_m = Q + Q_f`` and the forward model has the same friction. The platform must follow
    the commanded ``(φ, θ, Z)`` to the integrator's accuracy *times the growth of errors*:
    the mechanism under open-loop torques is unstable (the linearised reduced dynamics has
    real eigenvalues up to ≈ +10 1/s along the paper's laws), so an integration error ``e``
    grows like ``e·exp(∫λ dt)``. ``segments > 1`` splits the run into that many equal
    shooting segments, each restarted from the trajectory's state at its start (multiple
    shooting); it bounds the growth while still testing the two models against each other
    over every segment.

    Args:
        n: output samples over the whole run (SPEC sample times; segments split them).
        segments: number of shooting segments (1: a single run from the initial state).
    """
    if isinstance(segments, bool) or int(segments) != segments or segments < 1:
        raise ValueError(f"segments must be a positive integer, got {segments!r}")
    torque = InverseDynamicsTorques(design, traj, friction=friction, model=model)
    t = sample_times(traj.start, traj.duration, n)
    cuts = np.unique(np.round(np.linspace(0, n - 1, int(segments) + 1)).astype(int))
    runs = []
    for i0, i1 in itertools.pairwise(cuts):
        start = initial_state(design, traj, model, float(t[i0]))
        runs.append(
            simulate(
                design,
                torque,
                t[i0 : i1 + 1],
                start,
                friction=friction,
                model=model,
                method=method,
                rtol=rtol,
                atol=atol,
                integrator=integrator,
            )
        )
    return tracking_report(design, traj, tuple(runs))
