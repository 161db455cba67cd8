"""Exciting trajectories for the identification of any mechanism.

The same finite Fourier series as the 3-RRS's (:class:`~rrs_pin.analysis.excitation.
FourierTrajectory`, at rest at the start of every period) in the mechanism's main coordinates
(its actuated joints when it has no task frame), centred on home. Random seeded coefficients
(harmonic ``l`` weighted ``1/l``, angles and lengths in the chain's own scale) are scaled
down (by 0.75) until the whole period is in the real-joint workspace
(:meth:`Mechanism.reachable`: the loops close within the joint limits and the sphere cones,
with a margin) and the
actuated rates stay under ``qd_max``; among the starts, the one whose regressor (base
inertial parameters and per-class friction, columns scaled to unit norm, along one period) is
best conditioned is kept. No optimiser runs: on a generic chain each evaluation solves the
geometry pose by pose.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rrs_pin.analysis.chain_ident import (
    chain_base_parameters,
    chain_friction_model,
    chain_regressor,
    chain_states,
    nominal_parameters,
)
from rrs_pin.analysis.excitation import FourierTrajectory
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.mechanisms.interface import Mechanism

__all__ = ["ChainExcitation", "design_chain_excitation"]

FloatArray = NDArray[np.float64]
SAMPLES = 80
"""Samples of one period for the workspace, rate and conditioning checks."""


@dataclass(frozen=True, eq=False)
class ChainExcitation:
    """An exciting trajectory of a mechanism.

    Attributes:
        mechanism: what it was designed for.
        trajectory: the Fourier series in the main coordinates.
        condition: condition number of the scaled regressor along one period.
        condition_initial: the worst feasible start's.
        max_qd: largest actuated rate [rad/s or m/s]; q_range: (min, max) actuated value.
        evaluations: trajectories evaluated.
    """

    mechanism: Mechanism
    trajectory: FourierTrajectory
    condition: float
    condition_initial: float
    max_qd: float
    q_range: tuple[float, float]
    evaluations: int

    def columns(self) -> list[str]:
        """CSV header: t, the main coordinates, then q, qd, qdd per actuator (numbered)."""
        n = self.mechanism.n_actuated
        out = ["t", *self.mechanism.coordinates]
        for stem in ("q", "qd", "qdd"):
            out += [f"{stem}{i + 1}" for i in range(n)]
        return out

    def to_csv(self, rate: float) -> str:
        """CSV of the whole trajectory at ``rate`` [Hz] (SI units)."""
        traj = self.trajectory
        n = round(traj.duration * rate) + 1
        t = np.arange(n) / rate
        mm = traj.evaluate(t)
        q, qd, qdd = self.mechanism.actuated_motion(mm.x, mm.xd, mm.xdd)
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack([t, mm.x, q, qd, qdd]), delimiter=",", fmt="%.12g",
                   header=",".join(self.columns()), comments="")  # fmt: skip
        return buf.getvalue()

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures (the 3-RRS's keys, without the sphere angle)."""
        return {
            "condition_number": self.condition,
            "condition_number_start": self.condition_initial,
            "max_abs_qd_rad_s": self.max_qd,
            "q_range_rad": list(self.q_range),
            "duration_s": self.trajectory.duration,
            "evaluations": self.evaluations,
            "mechanism": self.mechanism.name,
            "coordinates": list(self.mechanism.coordinates),
            **self.trajectory.to_dict(),
        }


class ExcitationError(RrsPinError, ValueError):
    """No exciting trajectory was found inside the workspace (the message says why)."""


def design_chain_excitation(
    mech: Mechanism,
    period: float = 5.0,
    harmonics: int = 4,
    periods: int = 10,
    qd_max: float = 2.0,
    starts: int = 6,
    seed: int = 0,
    margin: float = 0.1,
) -> ChainExcitation:
    """A Fourier trajectory of a mechanism's main coordinates inside its workspace.

    Args:
        mech: the mechanism.
        period, harmonics, periods: of the series (``harmonics`` ≥ 2).
        qd_max: actuated-rate limit [rad/s or m/s].
        starts: random coefficient sets tried.
        seed: of the coefficients.
        margin: each pose of the trajectory and the poses ``margin`` × the amplitude beyond
            it must be reachable (a margin inside the workspace boundary).

    Raises:
        ValueError: ``harmonics`` < 2.
        ExcitationError: no start stays in the workspace.
    """
    if harmonics < 2:
        raise ValueError("harmonics must be >= 2 (the first is fixed by the rest conditions)")
    rng = np.random.default_rng(seed)
    home = mech.home()
    ang = np.asarray(mech.angular_coordinates)
    lo, hi = mech.coordinate_bounds()
    ell = float(mech.chain.length_scale)
    scale = np.where(ang, 0.6, 0.2 * ell)  # first guess: 0.6 rad, a fifth of the size
    t = np.linspace(0.0, period, SAMPLES, endpoint=False)
    fric = chain_friction_model(mech)
    base = chain_base_parameters(mech)
    pi_nom = nominal_parameters(mech)
    best: tuple[float, FloatArray, float, tuple[float, float]] | None = None
    worst = 0.0
    evaluations = 0
    for _ in range(starts):
        ls = np.arange(2, harmonics + 1, dtype=float)
        free = rng.normal(0.0, 1.0, (home.size, harmonics - 1, 2)) / ls[None, :, None]
        amp = 1.0
        for _ in range(16):  # shrink the amplitude until the period is feasible
            evaluations += 1
            f = free * (amp * scale / np.maximum(_peak(free), 1e-12))[:, None, None]
            traj = FourierTrajectory(period, home, f, periods=1)
            mm = traj.evaluate(t)
            dev = mm.x - home
            poses = np.concatenate([mm.x, home + (1.0 + margin) * dev])
            inside = np.all((poses >= lo) & (poses <= hi))
            if inside and bool(np.all(mech.reachable(poses))):
                q, qd, _ = mech.actuated_motion(mm.x, mm.xd, mm.xdd)
                peak_qd = float(np.max(np.abs(qd)))
                if np.all(np.isfinite(qd)) and peak_qd <= qd_max:
                    cond = _condition(mech, mm, fric, base, pi_nom)
                    worst = max(worst, cond)
                    if best is None or cond < best[0]:
                        best = (cond, f, peak_qd, (float(np.min(q)), float(np.max(q))))
                    break
            amp *= 0.75
    if best is None:
        raise ExcitationError(
            f"no exciting trajectory of {mech.name} stays in its workspace within "
            f"{qd_max:g} rad/s: raise --qd-max or --period"
        )
    cond, coefficients, peak_qd, q_range = best
    return ChainExcitation(
        mech, FourierTrajectory(period, home, coefficients, periods=periods), cond, worst, peak_qd,
        q_range, evaluations,
    )  # fmt: skip


def _peak(free: FloatArray) -> FloatArray:
    """Per coordinate, the sum of the coefficients' magnitudes with the first harmonic's
    (a bound of the deviation from the centre)."""
    h = free.shape[1] + 1
    ls = np.arange(2, h + 1, dtype=float)
    a1 = np.abs(free[:, :, 0] @ ls)
    b1 = np.abs(free[:, :, 1] @ ls**2)
    return np.asarray(np.sum(np.abs(free), axis=(1, 2)) + a1 + b1)


def _condition(mech: Mechanism, mm: Any, fric: Any, base: Any, pi_nom: FloatArray) -> float:
    q, v, a = chain_states(mech, mm.x, mm.xd, mm.xdd)
    reg = chain_regressor(mech, q, v, a, fric)
    cols = np.concatenate(
        [reg.W[..., base.independent], reg.friction_regressor(fric, pi_nom)], axis=-1
    )
    mat = cols.reshape(-1, cols.shape[-1])
    norm = np.linalg.norm(mat, axis=0)
    mat = mat[:, norm > 0.0] / norm[norm > 0.0]
    c = float(np.linalg.cond(mat))
    return c if math.isfinite(c) else math.inf
