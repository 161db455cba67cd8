"""Exciting trajectories for identification: finite Fourier series in ``(α, β, Z)``.

Each main coordinate is ``x_k(t) = c_k + Σ_{l=1}^{H} (a_kl sin lωt + b_kl cos lωt)``,
``ω = 2π/T``. The first harmonic is eliminated by ``Σ l a_kl = 0`` and ``Σ l² b_kl = 0``, so
the motion starts and ends every period at rest (zero rate and acceleration): a user can repeat
it on the hardware from a static start. The free coefficients are optimised (scipy's Powell
method from several seeded starts) for the condition number of the identification regressor
(base inertial parameters and per-class friction, columns scaled to unit norm) sampled along one
period, under the real-joint workspace (joint limits with a margin, the sphere cone θ ≤ θ_0 −
margin, legs that close and stay away from type-1 singularities) and a crank-speed limit.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.analysis.ident_regressor import (
    base_parameters,
    chain_regressor,
    friction_regressor,
    joint_loads,
    reactions,
    standard_parameters,
)
from rrs_pin.analysis.projected_dynamics import closed_chain_model
from rrs_pin.analysis.trajectory import MainMotion, Trajectory
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import sphere_angles
from rrs_pin.mechanisms.rrs.kinematics import joint_motion

__all__ = [
    "ExcitationResult",
    "FourierTrajectory",
    "design_excitation",
    "excitation_condition",
]

FloatArray = NDArray[np.float64]
EXCITE_COLUMNS = (
    "t",
    "alpha",
    "beta",
    "Z",
    "q1",
    "q2",
    "q3",
    "qd1",
    "qd2",
    "qd3",
    "qdd1",
    "qdd2",
    "qdd3",
)


class FourierTrajectory(Trajectory):
    """Periodic finite Fourier series in ``(α, β, Z)`` that starts each period at rest.

    Args:
        period: ``T`` [s].
        centre: ``(c_α, c_β, c_Z)`` [rad, rad, m].
        free: coefficients of harmonics 2 … H, shape (3, H − 1, 2) (``a``, ``b`` per coordinate
            and harmonic) [rad or m]; the first harmonic follows from the rest conditions.
        periods: how many periods the trajectory lasts.
    """

    def __init__(self, period: float, centre: ArrayLike, free: ArrayLike, periods: int = 1) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"the period must be > 0, got {period!r}")
        if int(periods) != periods or periods < 1:
            raise ValueError(f"periods must be a positive integer, got {periods!r}")
        f = np.array(free, dtype=float)
        c = np.array(centre, dtype=float).reshape(-1)
        if f.ndim != 3 or f.shape[0] != c.size or f.shape[2] != 2:
            raise ValueError(
                f"free coefficients must have shape ({c.size}, H - 1, 2), got {f.shape}"
            )
        self.period = float(period)
        self.centre = c
        self.periods = int(periods)
        h = f.shape[1] + 1
        ls = np.arange(2, h + 1, dtype=float)
        a = np.zeros((c.size, h))
        b = np.zeros((c.size, h))
        a[:, 1:], b[:, 1:] = f[:, :, 0], f[:, :, 1]
        a[:, 0] = -(a[:, 1:] @ ls)
        b[:, 0] = -(b[:, 1:] @ ls**2)
        self.a, self.b = a, b
        # x(0) = c + Σ b; keep the centre as the rest pose
        self.offset = self.centre - b.sum(axis=1)

    @property
    def duration(self) -> float:
        return self.period * self.periods

    def evaluate(self, t: ArrayLike) -> MainMotion:
        tt = np.asarray(t, dtype=float)
        w = 2.0 * math.pi / self.period
        ls = np.arange(1, self.a.shape[1] + 1, dtype=float)
        ph = w * tt[..., None] * ls  # S + (H,)
        s, c = np.sin(ph), np.cos(ph)
        lw = ls * w
        x = self.offset + s @ self.a.T + c @ self.b.T
        xd = (c * lw) @ self.a.T - (s * lw) @ self.b.T
        xdd = -(s * lw**2) @ self.a.T - (c * lw**2) @ self.b.T
        return MainMotion(x, xd, xdd)

    def to_dict(self) -> dict[str, Any]:
        """The series' data (period, centre, all coefficients)."""
        return {"period_s": self.period, "periods": self.periods, "centre": self.centre.tolist(),
                "a": self.a.tolist(), "b": self.b.tolist()}  # fmt: skip


@dataclass(frozen=True, eq=False)
class ExcitationResult:
    """An optimised exciting trajectory.

    Attributes:
        design: the mechanism it was designed for.
        trajectory: the Fourier series.
        condition: condition number of the scaled regressor along one period.
        condition_initial: the same for the best feasible start.
        max_qd: largest crank rate [rad/s]; max_sphere_angle [rad]; q_range: (min, max) crank
            angle [rad].
        evaluations: objective evaluations.
    """

    design: Design
    trajectory: FourierTrajectory
    condition: float
    condition_initial: float
    max_qd: float
    max_sphere_angle: float
    q_range: tuple[float, float]
    evaluations: int

    def to_csv(self, rate: float) -> str:
        """CSV of the whole trajectory at ``rate`` [Hz]: t, (α, β, Z), q, q̇, q̈ (SI units)."""
        traj = self.trajectory
        n = round(traj.duration * rate) + 1
        t = np.arange(n) / rate
        mm = traj.evaluate(t)
        mo = joint_motion(self.design, mm.x, mm.xd, mm.xdd)
        table = np.column_stack([t, mm.x, mo.q, mo.qd, mo.qdd])
        buf = io.StringIO()
        np.savetxt(
            buf, table, delimiter=",", fmt="%.12g", header=",".join(EXCITE_COLUMNS), comments=""
        )
        return buf.getvalue()

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {
            "condition_number": self.condition,
            "condition_number_start": self.condition_initial,
            "max_abs_qd_rad_s": self.max_qd,
            "max_sphere_angle_rad": self.max_sphere_angle,
            "q_range_rad": list(self.q_range),
            "duration_s": self.trajectory.duration,
            "evaluations": self.evaluations,
            **self.trajectory.to_dict(),
        }


class _Evaluator:
    def __init__(self, design: Design, n: int, qd_max: float, margin: float) -> None:
        self.design = design
        self.cc = closed_chain_model(design, "full")
        self.base = base_parameters(self.cc)
        self.pi = standard_parameters(self.cc.model)
        self.n = n
        self.qd_max = qd_max
        self.margin = margin
        self.count = 0

    def violation(self, traj: FourierTrajectory) -> tuple[float, Any]:
        d = self.design
        t = np.arange(self.n) * (traj.period / self.n)
        mm = traj.evaluate(t)
        mo = joint_motion(d, mm.x, mm.xd, mm.xdd)
        if not (np.all(np.isfinite(mo.q)) and np.all(np.isfinite(mo.qdd))):
            return math.inf, None
        th = sphere_angles(d, mo.u, mo.rotation)
        v = 0.0
        v += float(np.sum(np.maximum(0.0, d.q_min + self.margin - mo.q) ** 2))
        v += float(np.sum(np.maximum(0.0, mo.q - d.q_max + self.margin) ** 2))
        v += float(np.sum(np.maximum(0.0, th - d.theta0 + self.margin) ** 2))
        v += float(np.sum(np.maximum(0.0, np.abs(mo.qd) - self.qd_max) ** 2))
        v += float(np.sum(np.maximum(0.0, 0.2 - np.abs(np.sin(mo.u - mo.q))) ** 2))
        return v, (mo, th)

    def condition(self, mo: Any) -> float:
        reg = chain_regressor(self.cc, mo)
        vv, hh, _ = reactions(self.design, reg, self.pi)
        loads = joint_loads(self.design, reg.u, vv, hh, [self.design.crank_mass] * 3)
        a = np.concatenate(
            [reg.W[..., self.base.independent], friction_regressor(self.design, reg, loads)],
            axis=-1,
        ).reshape(-1, len(self.base.independent) + 6)
        scale = np.linalg.norm(a, axis=0)
        if np.any(scale <= 0.0):
            return math.inf
        return float(np.linalg.cond(a / scale))

    def objective(self, traj: FourierTrajectory) -> float:
        self.count += 1
        v, out = self.violation(traj)
        if out is None or not math.isfinite(v):
            return 1e6
        if v > 0.0:
            return 1e3 + 1e4 * v
        try:
            return math.log(self.condition(out[0]))
        except (RrsPinError, np.linalg.LinAlgError):
            return 1e6


def excitation_condition(design: Design, traj: FourierTrajectory, n: int = 120) -> float:
    """Condition number of the scaled identification regressor along one period of ``traj``."""
    ev = _Evaluator(design, n, math.inf, 0.0)
    _, out = ev.violation(traj)
    if out is None:
        raise RrsPinError("the trajectory leaves the workspace")
    return ev.condition(out[0])


def design_excitation(
    design: Design,
    period: float = 10.0,
    harmonics: int = 4,
    periods: int = 3,
    z_centre: float | None = None,
    qd_max: float = 1.5,
    margin: float = 0.05,
    starts: int = 4,
    max_evaluations: int = 1500,
    samples: int = 80,
    seed: int = 0,
) -> ExcitationResult:
    """Optimise a Fourier exciting trajectory inside the real-joint workspace.

    Args:
        design: the mechanism (its joint limits ``q_min``, ``q_max`` and cone ``θ_0``).
        period: ``T`` [s]; harmonics: ``H`` ≥ 2; periods: repetitions in the output.
        z_centre: rest height [m] (default ``Z_home − 0.07``).
        qd_max: crank-speed limit [rad/s]; margin: on joint limits and cone [rad].
        starts: seeded random starts; max_evaluations: per start; samples: per period.

    Raises:
        RrsPinError: when no start satisfies the limits.
    """
    from scipy.optimize import minimize

    if harmonics < 2:
        raise ValueError(f"harmonics must be >= 2, got {harmonics!r}")
    zc = design.z_home - 0.07 if z_centre is None else float(z_centre)
    centre = np.array([0.0, 0.0, zc])
    ev = _Evaluator(design, samples, qd_max, margin)
    rng = np.random.default_rng(seed)
    shape = (3, harmonics - 1, 2)
    scale = (
        np.array([0.1, 0.1, 0.03])[:, None, None]
        / np.arange(2, harmonics + 1)[None, :, None] ** 1.5
    )

    def make(p: FloatArray) -> FourierTrajectory:
        return FourierTrajectory(period, centre, p.reshape(shape) * scale, periods)

    best_p, best_f, start_f = None, math.inf, math.inf
    for _ in range(starts):
        p0 = rng.normal(0.0, 1.0, int(np.prod(shape)))
        f0 = ev.objective(make(p0))
        tries = 0
        while f0 >= 1e3 and tries < 20:  # shrink to a feasible start
            p0 *= 0.7
            f0 = ev.objective(make(p0))
            tries += 1
        if f0 >= 1e3:
            continue
        start_f = min(start_f, f0)
        sol = minimize(lambda p: ev.objective(make(p)), p0, method="Powell",
                       options={"maxfev": max_evaluations, "xtol": 1e-3, "ftol": 1e-4})  # fmt: skip
        if sol.fun < best_f:
            best_f, best_p = float(sol.fun), np.asarray(sol.x)
    if best_p is None or best_f >= 1e3:
        raise RrsPinError(
            "no exciting trajectory satisfies the joint, cone and speed limits: lower the "
            "speed demand (longer --period) or check the design's limits"
        )
    traj = make(best_p)
    _, out = ev.violation(traj)
    mo, th = out
    return ExcitationResult(
        design, traj, math.exp(best_f), math.exp(start_f), float(np.max(np.abs(mo.qd))),
        float(np.max(th)), (float(np.min(mo.q)), float(np.max(mo.q))), ev.count,
    )  # fmt: skip
