"""Forward simulation of the paper's motion laws (behind ``rrs-pin simulate``), by every method."""

from __future__ import annotations

import itertools
import time
from typing import Any, NamedTuple

import numpy as np

from rrs_pin.analysis.closed_loop import trajectory_commands
from rrs_pin.analysis.forward import (
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    FloatArray,
    FrictionModel,
    TorqueFunction,
    initial_state,
    orientation_error,
    simulate,
)
from rrs_pin.analysis.torque_inputs import InverseDynamicsTorques, TorqueHistory
from rrs_pin.analysis.trajectory import sample_times
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.model import RrsChainModel
from rrs_pin.mechanisms.rrs.urdf import Variant

__all__ = [
    "LawSimulation",
    "simulate_law",
]

# ----------------------------------------------------------------------------- law runs (CLI)
SIMULATION_COLUMNS = (
    "t", "alpha_cmd", "beta_cmd", "Z_cmd", "alpha", "beta", "Z", "q1", "q2", "q3",
    "tau1", "tau2", "tau3", "closure_residual", "qd1", "qd2", "qd3", "orientation_error",
)  # fmt: skip
"""Columns of the simulation CSV: commanded, then simulated (SI units, radians)."""

RUN_METHODS = ("reduced", "constrained", "mujoco")


class LawSimulation(NamedTuple):
    """A simulated motion law against its command (what ``rrs-pin simulate`` writes).

    Attributes:
        t: times (N,); x_cmd: commanded ``(α, β, Z)`` (N, 3); x: simulated (N, 3).
        q, qd, tau: crank angles, rates and applied torques (N, 3).
        closure_residual: (N,) [m]; orientation_error: geodesic angle to the command (N,).
        info: method, model, friction, tolerances, run time.
    """

    t: FloatArray
    x_cmd: FloatArray
    x: FloatArray
    q: FloatArray
    qd: FloatArray
    tau: FloatArray
    closure_residual: FloatArray
    orientation_error: FloatArray
    info: dict[str, Any]

    def table(self) -> FloatArray:
        """(N, 18) array in the order of :data:`SIMULATION_COLUMNS`."""
        return np.column_stack(
            [
                self.t, self.x_cmd, self.x, self.q, self.tau, self.closure_residual,
                self.qd, self.orientation_error,
            ]
        )  # fmt: skip

    def to_csv(self) -> str:
        """CSV text with a header row (``%.17g``)."""
        import io

        buf = io.StringIO()
        np.savetxt(
            buf,
            self.table(),
            delimiter=",",
            fmt="%.17g",
            header=",".join(SIMULATION_COLUMNS),
            comments="",
        )
        return buf.getvalue()

    def summary(self) -> dict[str, Any]:
        """Maximum tracking errors and closure residual, plus the run's settings."""
        dx = np.abs(self.x - self.x_cmd)
        return {
            "max_orientation_error_rad": float(np.max(self.orientation_error)),
            "max_alpha_error_rad": float(np.max(dx[:, 0])),
            "max_beta_error_rad": float(np.max(dx[:, 1])),
            # the names before α, β were the vocabulary (kept for the readers of the JSON)
            "max_phi_error_rad": float(np.max(dx[:, 0])),
            "max_theta_error_rad": float(np.max(dx[:, 1])),
            "max_Z_error_m": float(np.max(dx[:, 2])),
            "max_closure_residual_m": float(np.max(self.closure_residual)),
            **self.info,
        }


def simulate_law(
    design: Design,
    k: int,
    torques: TorqueFunction | None = None,
    friction: bool = False,
    method: str = "reduced",
    model: Variant | None = None,
    n: int = 201,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    segments: int = 1,
    compare: bool = True,
    chain: RrsChainModel | None = None,
    friction_model: FrictionModel | None = None,
) -> LawSimulation:
    """Simulate the paper's law ``k`` from its initial state under ``torques``.

    Args:
        torques: the motor torques (default: the law's inverse-dynamics torques, with friction
            when ``friction``).
        friction: joint friction in the forward model (and in the default torques).
        method: ``"reduced"``, ``"constrained"`` or ``"mujoco"`` (no friction).
        model: ``"paper"`` or ``"full"`` (default: ``paper`` for ``reduced``, ``full``
            otherwise).
        n: output samples (SPEC sample times over the law's duration).
        segments: shooting segments, each restarted from the law's state at its start (see
            :func:`closed_loop_check`; the open-loop mechanism is unstable).
        compare: with MuJoCo, also run the reduced forward dynamics (same model, same
            torques) and report the largest orientation difference.
        chain, friction_model: the closed-chain model and joint friction to simulate instead
            of the design's (see :func:`rrs_pin.analysis.forward.simulate`; not with MuJoCo).

    Raises:
        ValueError: an unknown method, friction with MuJoCo, the constrained method with the
            paper model, a torque history that does not cover the law's duration.
        MemoryLimitExceeded: ``n`` samples would not fit in memory.
    """
    from rrs_pin.analysis.budget import require
    from rrs_pin.analysis.trajectory import paper_law

    require("simulation", n, f"the simulation with {n} output samples", "use fewer --samples")
    if method not in RUN_METHODS:
        raise ValueError(f"unknown method {method!r}: use one of {', '.join(RUN_METHODS)}")
    mdl: Variant = model if model is not None else ("paper" if method == "reduced" else "full")
    if method == "mujoco" and friction:
        raise ValueError("the MuJoCo cross-check does not model the joint friction")
    if method == "mujoco" and (chain is not None or friction_model is not None):
        raise ValueError("the MuJoCo cross-check builds its model from the design's URDF")
    law = paper_law(k)
    t = sample_times(law.start, law.duration, n)
    if torques is None:
        torques = InverseDynamicsTorques(design, law, friction=friction, model=mdl)
    elif isinstance(torques, TorqueHistory):
        a, b = torques.span
        tol = 1e-9 * max(1.0, law.duration)
        if a > t[0] + tol or b < t[-1] - tol:
            raise ValueError(
                f"the torque history covers [{a:.6g}, {b:.6g}] s, law {k} needs "
                f"[{t[0]:.6g}, {t[-1]:.6g}] s"
            )
    if isinstance(segments, bool) or int(segments) != segments or not 1 <= segments < n:
        raise ValueError(f"segments must be an integer in [1, {n - 1}], got {segments!r}")
    cmd = trajectory_commands(design, law, t)
    t0 = time.perf_counter()
    cuts = np.unique(np.round(np.linspace(0, n - 1, int(segments) + 1)).astype(int))
    parts: list[tuple[FloatArray, ...]] = []
    info: dict[str, Any] = {}
    for i0, i1 in itertools.pairwise(cuts):
        start = initial_state(design, law, mdl, float(t[i0]))
        ts = t[i0 : i1 + 1]
        if method == "mujoco":
            from rrs_pin.analysis.mjcf import MujocoSettings, simulate_mujoco

            settings = MujocoSettings()
            run = simulate_mujoco(design, torques, ts, start, model=mdl, settings=settings)
            part = (run.x, run.q, run.qd, run.tau, run.rotation, run.closure_residual)
            info = {"mujoco": settings.describe()}
            if compare:
                ref = simulate(design, torques, ts, start, model=mdl, rtol=rtol, atol=atol)
                diff = float(np.max(orientation_error(ref.rotation, run.rotation)))
                info["max_orientation_difference_to_reduced_rad"] = max(
                    diff, float(info.get("max_orientation_difference_to_reduced_rad", 0.0))
                )
        else:
            res = simulate(
                design, torques, ts, start, friction=friction, model=mdl, method=method,  # type: ignore[arg-type]
                rtol=rtol, atol=atol, chain=chain, friction_model=friction_model,
            )  # fmt: skip
            part = (res.x, res.q, res.qd, res.tau, res.rotation, res.closure_residual)
            info["nfev"] = int(info.get("nfev", 0)) + res.nfev
            info.update(rtol=rtol, atol=atol, integrator=res.integrator)
        # a segment's first sample is the restart (exact); keep the previous segment's end
        parts.append(tuple(a if not parts else a[1:] for a in part))
    x, q, qd, tau, rot, resid = (np.concatenate([p[j] for p in parts]) for j in range(6))
    info["segments"] = len(parts)
    info = {
        "law": int(k),
        "method": method,
        "model": mdl,
        "friction": bool(friction),
        "samples": int(n),
        "runtime_s": time.perf_counter() - t0,
        **info,
    }
    err = orientation_error(cmd.rotation, rot)
    return LawSimulation(t, cmd.x, x, q, qd, tau, resid, err, info)
