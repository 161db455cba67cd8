"""Inverse dynamics of a closed chain along a sampled motion of its main coordinates.

Along ``x(t)``: the IGM (Newton on closure + task, warm started from the previous sample, so
the branch is followed), the velocities and accelerations from ``(ẋ, ẍ)``
(:func:`~rrs_pin.core.kinematics.task_motion`), then projected RNEA
(:func:`~rrs_pin.core.dynamics.inverse_dynamics`): actuated efforts and the force of every
closure; friction (:func:`~rrs_pin.core.dynamics.friction_efforts`) when given, e.g. the loop
file's (``model.friction``; a robot whose file declares none is frictionless, and the result's
``with_friction`` says so); per-sample flags and cone angles.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.conditioning import SINGULARITY_RCOND
from rrs_pin.core.data import ClosedChainData, create_data
from rrs_pin.core.dynamics import friction_efforts, inverse_dynamics
from rrs_pin.core.exceptions import ClosureNotConverged
from rrs_pin.core.kinematics import igm, task_motion
from rrs_pin.core.limits import CONE_TOL, cone_angles
from rrs_pin.core.loops import FrictionSpec
from rrs_pin.core.matrices import flags as chain_flags
from rrs_pin.core.model import FloatArray, as_model
from rrs_pin.core.task import end_effector_pose

__all__ = [
    "CHAIN_FLAG_COLUMNS",
    "ChainDynamicsResult",
    "chain_inverse_dynamics",
    "chain_motion",
]


CHAIN_FLAG_COLUMNS = ("joint_limit_margin", "cond_Jp", "cond_A", "cond_B")
"""Per-sample flag columns of the generic dynamics CSV [rad or m, -, -, -]: the smallest
distance of a limited joint to its robot-file limits (negative outside) and the condition
numbers ``1/rcond`` of the passive closure Jacobian, ``A`` and ``B``
(:func:`~rrs_pin.core.matrices.flags`; inf at a singularity)."""


@dataclass(frozen=True, eq=False)
class ChainDynamicsResult:
    """Inverse dynamics of a loaded chain along a sampled motion (arrays over N samples).

    Attributes:
        t: times (N,) [s]; x, xd, xdd: main coordinates and derivatives (N, n_c).
        configuration, v, a: Pinocchio ``q`` (N, nq), ``v`` and ``a`` (N, nv).
        q, qd, qdd: actuated coordinates and derivatives (N, n_a).
        Q: frictionless actuated efforts (N, n_a) [N·m or N]; Qf friction part; Qm = Q + Qf.
        closure_force: force (and moment) of every closure on its ``frame_a``, base axes
            (a masked closure: its kept components, ``frame_a`` axes) (N, n_rows) [N, N·m].
        pose: ``(α, β, γ, X, Y, Z)`` of the end effector (N, 6), NaN without one.
        coordinate_names, actuated_names: labels.
        with_friction: whether friction was included.
        flags: per-sample :data:`CHAIN_FLAG_COLUMNS` (N, 4), or None when not computed.
        cone_angle: per-sample cone angle of every closure (N, n_closures) [rad], NaN for a
            closure without a cone; None when the loop file declares no cone or the flags
            were not computed.
        cone_half_angle: the half-angle of every closure's cone (n_closures,) [rad] (NaN
            without one), or None.
        friction_epsilon: the Coulomb smoothing ``ε`` of the friction [rad/s] (SPEC §6;
            ``None`` without friction).
    """

    t: FloatArray
    x: FloatArray
    xd: FloatArray
    xdd: FloatArray
    configuration: FloatArray
    v: FloatArray
    a: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    Q: FloatArray
    Qf: FloatArray
    Qm: FloatArray
    closure_force: FloatArray
    pose: FloatArray
    coordinate_names: tuple[str, ...]
    actuated_names: tuple[str, ...]
    with_friction: bool
    flags: FloatArray | None = None
    cone_angle: FloatArray | None = None
    cone_half_angle: FloatArray | None = None
    friction_epsilon: float | None = None

    @property
    def outside_limits(self) -> NDArray[np.bool_]:
        """Samples with a joint outside its robot-file limits."""
        if self.flags is None:
            return np.zeros(self.t.size, dtype=bool)
        with np.errstate(invalid="ignore"):
            return ~(self.flags[:, 0] >= 0.0)

    @property
    def near_singularity(self) -> NDArray[np.bool_]:
        """Samples near a singularity (a condition number at least ``1/SINGULARITY_RCOND``)."""
        if self.flags is None:
            return np.zeros(self.t.size, dtype=bool)
        with np.errstate(invalid="ignore"):
            return ~np.all(self.flags[:, 1:] < 1.0 / SINGULARITY_RCOND, axis=1)

    @property
    def outside_sphere_cone(self) -> NDArray[np.bool_]:
        """Samples with a spherical closure outside its loop-file cone (a "real joint"
        limit, SPEC §4; not counted in :attr:`flagged`)."""
        if self.cone_angle is None or self.cone_half_angle is None:
            return np.zeros(self.t.size, dtype=bool)
        with np.errstate(invalid="ignore"):
            out = self.cone_angle > self.cone_half_angle + CONE_TOL
        return np.asarray(np.any(out, axis=1))

    @property
    def flagged(self) -> NDArray[np.bool_]:
        """Samples with any flag."""
        return self.outside_limits | self.near_singularity

    def flag_summary(self) -> dict[str, Any]:
        """Counts of the flagged samples (JSON-ready)."""
        fl = self.flags
        return {
            "samples": int(self.t.size),
            "flagged": int(np.count_nonzero(self.flagged)),
            "outside_joint_limits": int(np.count_nonzero(self.outside_limits)),
            "near_singularity": int(np.count_nonzero(self.near_singularity)),
            "outside_sphere_cone": int(np.count_nonzero(self.outside_sphere_cone)),
            "min_joint_limit_margin": None
            if fl is None or not self.t.size
            else float(np.min(fl[:, 0])),
            "max_cond": None if fl is None or not self.t.size else float(np.max(fl[:, 1:])),
            "singularity_rcond": SINGULARITY_RCOND,
        }

    def warning(self, what: str = "samples") -> str | None:
        """One line for standard error, or None when no sample is flagged."""
        n = int(np.count_nonzero(self.flagged))
        if n == 0:
            return None
        parts = []
        k = int(np.count_nonzero(self.outside_limits))
        if k:
            parts.append(f"{k} outside the joint limits of the robot file")
        k = int(np.count_nonzero(self.near_singularity))
        if k:
            parts.append(
                f"{k} near a singularity (cond J_p, A or B >= {1 / SINGULARITY_RCOND:.0e})"
            )
        return (
            f"warning: {n} of {self.t.size} {what} are flagged: {'; '.join(parts)} "
            "(flag columns in the CSV)"
        )

    def columns(self) -> list[str]:
        """CSV header: t, the main coordinates, X, Y, gamma, q/qd/qdd/Q/Qf/Qm per actuator
        (numbered 1...), then the closure forces ``f<k>_<x|y|z|mx|my|mz>``."""
        cols = ["t", *self.coordinate_names, "X", "Y", "gamma"]
        n_a = self.q.shape[1]
        for stem in ("q", "qd", "qdd", "Q", "Qf", "Qm"):
            cols += [f"{stem}{i + 1}" for i in range(n_a)]
        k, comps = 0, ("x", "y", "z", "mx", "my", "mz")
        ncols = self.closure_force.shape[1]
        while len(cols) < 1 + len(self.coordinate_names) + 3 + 6 * n_a + ncols:
            k += 1
            for c in comps[:3]:
                cols.append(f"f{k}_{c}")
        cols = cols[: 1 + len(self.coordinate_names) + 3 + 6 * n_a + ncols]
        if self.flags is not None:
            cols += list(CHAIN_FLAG_COLUMNS)
        return cols

    def table(self) -> FloatArray:
        """The samples in the order of :meth:`columns`."""
        return np.column_stack(
            [
                self.t,
                self.x,
                self.pose[:, 3],
                self.pose[:, 4],
                self.pose[:, 2],
                self.q,
                self.qd,
                self.qdd,
                self.Q,
                self.Qf,
                self.Qm,
                self.closure_force,
                *([] if self.flags is None else [self.flags]),
            ]
        )

    def to_csv(self) -> str:
        """CSV text (``%.17g``)."""
        buf = io.StringIO()
        np.savetxt(
            buf,
            self.table(),
            delimiter=",",
            fmt="%.17g",
            header=",".join(self.columns()),
            comments="",
        )
        return buf.getvalue()

    def summary(self) -> dict[str, Any]:
        """Peaks of the efforts and the closure forces."""
        return {
            "samples": int(self.t.size),
            "duration_s": float(self.t[-1] - self.t[0]) if self.t.size else 0.0,
            "friction": self.with_friction,
            "friction_epsilon_rad_s": self.friction_epsilon,
            "actuated": list(self.actuated_names),
            "peak_abs_Q": np.max(np.abs(self.Q), axis=0),
            "peak_abs_Qm": np.max(np.abs(self.Qm), axis=0),
            "peak_abs_Qf": np.max(np.abs(self.Qf), axis=0),
            "peak_abs_qd": np.max(np.abs(self.qd), axis=0),
            "peak_closure_force_N": float(np.max(np.abs(self.closure_force))),
        }


def chain_motion(
    chain: Any,
    data: ClosedChainData,
    x: FloatArray,
    xd: FloatArray,
    xdd: FloatArray,
    q_guess: ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Configurations, velocities and accelerations (N, nq/nv) of a main-coordinate motion.

    Raises:
        ClosureNotConverged: a sample where the IGM fails (out of reach of the branch).
    """
    model = as_model(chain)
    n = x.shape[0]
    qs = np.empty((n, model.nq))
    vs = np.empty((n, model.nv))
    acc = np.empty((n, model.nv))
    prev = model.home() if q_guess is None else np.array(q_guess, dtype=float)
    for j in range(n):
        # outside the joint limits: returned (wrapped) and flagged, as along the 3-RRS laws
        sol = igm(model, data, x[j], prev, raise_on_failure=False, check_limits=False)
        if not sol.converged:
            raise ClosureNotConverged(sol.residual, sol.iterations, f"IGM at sample {j}")
        prev = sol.q
        qs[j] = sol.q
        vs[j], acc[j] = task_motion(model, data, sol.q, xd[j], xdd[j])
    return qs, vs, acc


def chain_inverse_dynamics(
    chain: Any,
    t: ArrayLike,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    friction: FrictionSpec | None = None,
    flags: bool = True,
) -> ChainDynamicsResult:
    """Actuated efforts, closure forces and friction along a motion of the main coordinates.

    Args:
        chain: the model (a :class:`~rrs_pin.core.model.ChainModel` or its facade).
        t: sample times (N,) [s].
        x, xd, xdd: main coordinates and derivatives, (N, n_c).
        friction: joint friction (``model.friction`` for the loop file's; ``None``:
            frictionless).
        flags: compute the per-sample :data:`CHAIN_FLAG_COLUMNS` (joint-limit margin and
            conditioning, :func:`~rrs_pin.core.matrices.flags`) and the cone angles.

    Raises:
        ValueError: bad shapes.
        ClosureNotConverged: a sample the IGM does not reach.
    """
    model = as_model(chain)
    tt = np.asarray(t, dtype=float).reshape(-1)
    arrs = []
    for name, val in (("x", x), ("xd", xd), ("xdd", xdd)):
        arr = np.asarray(val, dtype=float)
        if arr.shape != (tt.size, model.n_coordinates) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite with shape ({tt.size}, {model.n_coordinates})")
        arrs.append(arr)
    xx, xxd, xxdd = arrs
    data = create_data(model)
    qs, vs, acc = chain_motion(model, data, xx, xxd, xxdd)
    n, n_a = tt.size, model.n_actuated
    tau = np.empty((n, n_a))
    qf = np.zeros((n, n_a))
    lam = np.empty((n, model.n_rows))
    pose = np.full((n, 6), np.nan)
    flag_tab = np.empty((n, len(CHAIN_FLAG_COLUMNS))) if flags else None
    with_cones = flags and any(c is not None for c in model.cones)
    cone_tab = np.full((n, len(model.closure_frames)), np.nan) if with_cones else None
    for j in range(n):
        if cone_tab is not None:
            cone_tab[j] = cone_angles(model, data, qs[j])
        if flag_tab is not None:
            fl = chain_flags(model, data, qs[j])
            with np.errstate(divide="ignore"):
                flag_tab[j] = [
                    fl.joint_limit_margin,
                    1.0 / fl.rcond_passive,
                    1.0 / fl.rcond_A,
                    1.0 / fl.rcond_B,
                ]
        tau[j], lam[j] = inverse_dynamics(model, data, qs[j], vs[j], acc[j])
        if friction is not None:
            qf[j], _ = friction_efforts(model, data, qs[j], vs[j], lam[j], friction)
        if model.end_effector_frame >= 0:
            pose[j] = end_effector_pose(model, data, qs[j])
    return ChainDynamicsResult(
        t=tt,
        x=xx,
        xd=xxd,
        xdd=xxdd,
        configuration=qs,
        v=vs,
        a=acc,
        q=qs[:, model.actuated_q],
        qd=vs[:, model.actuated_v],
        qdd=acc[:, model.actuated_v],
        Q=tau,
        Qf=qf,
        Qm=tau + qf,
        closure_force=lam,
        pose=pose,
        coordinate_names=tuple(model.spec.main_coordinates),
        actuated_names=tuple(model.spec.actuated),
        with_friction=friction is not None,
        flags=flag_tab,
        cone_angle=cone_tab,
        cone_half_angle=None
        if cone_tab is None
        else np.array([np.nan if c is None else c.half_angle for c in model.cones]),
        friction_epsilon=None if friction is None else float(friction.eps),
    )
