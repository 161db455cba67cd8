"""The generic implementation of the mechanism interface, for any loaded closed chain.

Every method runs on the closed-chain engine (:class:`rrs_pin.core.chain.ClosedChainModel`):
Newton on the closure and task equations for the IGM, continuation from home for the DGM,
the partitioned closure Jacobian for ``A`` and ``B``, projected RNEA for the dynamics and the
statics. It is right wherever it answers; the closed forms of the shipped families are
faster accelerators of the same methods (:mod:`rrs_pin.mechanisms.registry`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.closed_chain import ClosedChainData
from rrs_pin.core.dynamics import check_idle_balance
from rrs_pin.core.exceptions import ClosureNotConverged, JointLimitViolated, RrsPinError
from rrs_pin.core.rotations import euler_xyz_from_matrix
from rrs_pin.mechanisms.interface import (
    BoolArray,
    DgmSolution,
    FloatArray,
    IgmSolution,
    Matrices,
    Mechanism,
    MotionDynamics,
    SampleFlags,
    StaticsSolution,
    check_load_magnitude,
    checked_flags,
)

__all__ = ["ChainMechanism", "ChainStatics", "with_epsilon"]


class ChainMechanism(Mechanism):
    """A loaded closed chain behind the mechanism interface (the generic algorithms).

    Args:
        chain: the loaded chain (URDF or MJCF plus loop file).
        name: a label (default: the chain's source name).
        friction: joint friction data: a loop file's (:class:`~rrs_pin.core.loops.
            FrictionSpec`) or SPEC §6's form (an object with ``c_R, c_r, c_s,
            mu_R, mu_r, mu_s, d_R, d_r, d_s, eps``), or None for none declared.
    """

    def __init__(
        self, chain: ClosedChainModel, name: str | None = None, friction: Any = None
    ) -> None:
        self.chain = chain
        self.name = name or str(getattr(chain, "source", "robot"))
        self._friction = friction

    @property
    def friction(self) -> Any:
        """The declared friction data (None when none)."""
        return self._friction

    def home(self) -> FloatArray:
        """Main coordinates of the assembled home configuration (m,)."""
        data = self.chain.create_data()
        return np.asarray(self.chain.pose(data, self.chain.home(data)), dtype=float)

    @property
    def sphere_cone(self) -> float:
        """The smallest half-angle of the loop file's sphere cones [rad] (inf: none)."""
        halves = [c.half_angle for c in self.chain.cones if c is not None]
        return float(min(halves)) if halves else math.inf

    def _cone_angles(self, data: ClosedChainData, qs: FloatArray, closed: BoolArray) -> FloatArray:
        """Angles (N, k) of the k closures that declare a cone [rad]; NaN where open."""
        from rrs_pin.core.batch_igm import cone_angles_batch

        which = [i for i, c in enumerate(self.chain.cones) if c is not None]
        out = np.full((qs.shape[0], len(which)), np.nan)
        if which and closed.any():
            out[closed] = cone_angles_batch(self.chain.chain_model, data, qs[closed])[:, which]
        return out

    def _inside_cones(self, angles: FloatArray) -> BoolArray:
        """Every declared cone holds (within :data:`rrs_pin.core.limits.CONE_TOL`) (N,)."""
        from rrs_pin.core.limits import CONE_TOL

        halves = np.array([c.half_angle for c in self.chain.cones if c is not None])
        with np.errstate(invalid="ignore"):
            return np.asarray(np.all(angles <= halves + CONE_TOL, axis=-1))

    # ------------------------------------------------------------------ geometry
    def _solve_path(
        self,
        data: ClosedChainData,
        xs: FloatArray,
        check: bool,
        shape: tuple[int, ...] | None = None,
    ) -> tuple[FloatArray, BoolArray, BoolArray]:
        """Configurations of poses (N, m) by the batched Newton (:mod:`rrs_pin.core.batch_igm`),
        warm-started from solved neighbours (retried from home), refused by the limits.

        Args:
            shape: the poses' grid shape (``N`` points in all); poses of two or more
                dimensions are solved as a grid, others as a path from the first sample.
        """
        from rrs_pin.core.batch_schedule import solve_grid
        from rrs_pin.core.limits import inside_joint_limits

        chain = self.chain
        home = chain.home(data)
        grid = len(shape) >= 2 if shape is not None else False
        sol = solve_grid(
            chain.chain_model,
            data,
            xs.reshape(*shape, xs.shape[-1]) if grid and shape is not None else xs,
            home,
            wrap=True,
            skip_nonfinite=True,
            seed=None if grid else (0,),
        )
        closed = np.asarray(sol.converged, dtype=bool)
        qs = np.where(closed[:, None], sol.q, np.nan)
        inside = np.zeros(xs.shape[0], dtype=bool)
        if check:
            inside[closed] = inside_joint_limits(chain.chain_model, qs[closed])
        return qs, closed, inside

    def igm(self, x: ArrayLike) -> IgmSolution:
        """IGM of poses ``x`` (S, m) by Newton, each pose warm-started from the previous."""
        xx = self.coordinates_array(x)
        shape = xx.shape[:-1]
        flat = xx.reshape(-1, self.n_coordinates)
        data = self.chain.create_data()
        qs, closed, inside = self._solve_path(data, flat, check=True, shape=shape)
        q_a = np.where(closed[:, None], qs[:, self.chain.actuated_q], np.nan)
        angles = self._cone_angles(data, qs, closed)
        ideal = closed & inside
        return IgmSolution(
            q_a.reshape(*shape, self.n_actuated),
            qs.reshape(*shape, self.chain.model.nq),
            closed.reshape(shape),
            (ideal & self._inside_cones(angles)).reshape(shape),
            angles.reshape(*shape, angles.shape[-1]),
            ideal.reshape(shape),
        )

    def dgm(self, q: ArrayLike) -> DgmSolution:
        """DGM by continuation from home for each actuated tuple ``q`` (S, n)."""
        qq = self.actuated_array(q)
        shape = qq.shape[:-1]
        flat = qq.reshape(-1, self.n_actuated)
        data = self.chain.create_data()
        xs = np.full((flat.shape[0], self.n_coordinates), np.nan)
        cfg = np.full((flat.shape[0], self.chain.model.nq), np.nan)
        ok = np.zeros(flat.shape[0], dtype=bool)
        for k, qa in enumerate(flat):
            try:
                res = self.chain.dgm(data, qa)
            except (ClosureNotConverged, JointLimitViolated, ValueError):
                continue
            cfg[k] = res.q
            xs[k] = self.chain.pose(data, res.q)
            ok[k] = True
        return DgmSolution(
            xs.reshape(*shape, self.n_coordinates),
            cfg.reshape(*shape, self.chain.model.nq),
            ok.reshape(shape),
        )

    def dgm_near(self, x: ArrayLike, q: ArrayLike) -> DgmSolution:
        """DGM of ``q`` (S, n) by Newton on the passive joints from the configuration of the
        nearby pose ``x`` (S, m): the branch of ``x``, not necessarily the home one."""
        xx = self.coordinates_array(x).reshape(-1, self.n_coordinates)
        qq = self.actuated_array(q).reshape(-1, self.n_actuated)
        shape = np.asarray(q).shape[:-1]
        data = self.chain.create_data()
        start, closed, _ = self._solve_path(data, xx, check=False)
        xs = np.full((qq.shape[0], self.n_coordinates), np.nan)
        cfg = np.full((qq.shape[0], self.chain.model.nq), np.nan)
        ok = np.zeros(qq.shape[0], dtype=bool)
        for k in np.flatnonzero(closed):
            try:
                res = self.chain.dgm(data, qq[k], q_guess=start[k])
            except (ClosureNotConverged, JointLimitViolated, ValueError):
                continue
            cfg[k] = res.q
            xs[k] = self.chain.pose(data, res.q)
            ok[k] = True
        return DgmSolution(
            xs.reshape(*shape, self.n_coordinates),
            cfg.reshape(*shape, self.chain.model.nq),
            ok.reshape(shape),
        )

    def matrices(self, x: ArrayLike) -> Matrices:
        """``A`` and ``B`` from the partitioned closure Jacobian at poses ``x`` (S, m)."""
        xx = self.coordinates_array(x)
        shape = xx.shape[:-1]
        flat = xx.reshape(-1, self.n_coordinates)
        data = self.chain.create_data()
        qs, closed, _ = self._solve_path(data, flat, check=False, shape=shape)
        a_list: list[FloatArray | None] = []
        b_list: list[FloatArray | None] = []
        rows = None
        for k in range(flat.shape[0]):
            if closed[k]:
                km = self.chain.kinematic_matrices(data, qs[k])
                rows = km.A.shape[0]
                a_list.append(km.A)
                b_list.append(km.B)
            else:
                a_list.append(None)
                b_list.append(None)
        r = rows if rows is not None else self.n_actuated
        a_out = np.full((flat.shape[0], r, self.n_coordinates), np.nan)
        b_out = np.full((flat.shape[0], r, self.n_actuated), np.nan)
        for k, (a, b) in enumerate(zip(a_list, b_list, strict=True)):
            if a is not None and a.shape[0] == r:
                a_out[k], b_out[k] = a, b
        return Matrices(
            a_out.reshape(*shape, r, self.n_coordinates), b_out.reshape(*shape, r, self.n_actuated)
        )

    def _flags_of(self, data: ClosedChainData, qs: FloatArray, closed: BoolArray) -> SampleFlags:
        n = qs.shape[0]
        angles = self._cone_angles(data, qs, closed)
        sphere = np.where(closed, 0.0, np.nan)
        if angles.shape[1]:
            sphere = np.where(closed, np.max(np.nan_to_num(angles, nan=0.0), axis=1), np.nan)
        margin = np.full(n, np.nan)
        cond_a = np.full(n, np.inf)
        cond_b = np.full(n, np.inf)
        for k in range(n):
            if not closed[k]:
                continue
            fl = self.chain.flags(data, qs[k])
            margin[k] = fl.joint_limit_margin
            with np.errstate(divide="ignore"):
                # the passive block's conditioning counts as type 2 (the assembly is not
                # locally unique where it loses rank)
                cond_a[k] = 1.0 / min(fl.rcond_A, fl.rcond_passive)
                cond_b[k] = 1.0 / fl.rcond_B
        return SampleFlags(sphere, margin, cond_a, cond_b, self.sphere_cone)

    def flags(self, x: ArrayLike) -> SampleFlags:
        """Joint-limit margins and conditioning of poses ``x`` (N, m) (the chain's flags)."""
        flat = self.coordinates_array(x).reshape(-1, self.n_coordinates)
        data = self.chain.create_data()
        qs, closed, _ = self._solve_path(data, flat, check=False)
        return self._flags_of(data, qs, closed)

    def task_pose(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Task-frame origin (S, 3) and rotation (S, 3, 3) at poses ``x`` (NaN if open)."""
        if not self.has_task_frame:
            raise RrsPinError(
                f"{self.name} has no task frame: add the loop-file key end_effector: <frame>"
            )
        xx = self.coordinates_array(x)
        shape = xx.shape[:-1]
        flat = xx.reshape(-1, self.n_coordinates)
        data = self.chain.create_data()
        qs, closed, _ = self._solve_path(data, flat, check=False, shape=shape)
        pos = np.full((flat.shape[0], 3), np.nan)
        rot = np.full((flat.shape[0], 3, 3), np.nan)
        for k in range(flat.shape[0]):
            if closed[k]:
                pin.framesForwardKinematics(self.chain.model, data.data, qs[k])
                m = data.data.oMf[self.chain.end_effector_frame]
                pos[k], rot[k] = m.translation, m.rotation
        return pos.reshape(*shape, 3), rot.reshape(*shape, 3, 3)

    def actuated_motion(
        self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(q, q̇, q̈)`` of the actuated joints: Newton along the path, then the closure and
        task rows for the velocities and accelerations (N, m) → (N, n)."""
        chain = self.chain
        xx = self.coordinates_array(x).reshape(-1, self.n_coordinates)
        vd = np.broadcast_to(np.asarray(xd, dtype=float), xx.shape)
        ad = np.broadcast_to(np.asarray(xdd, dtype=float), xx.shape)
        data = chain.create_data()
        qs, closed, _ = self._solve_path(data, xx, check=False)
        n = xx.shape[0]
        q = np.full((n, self.n_actuated), np.nan)
        qd = np.full((n, self.n_actuated), np.nan)
        qdd = np.full((n, self.n_actuated), np.nan)
        act = chain.actuated_v
        for k in np.flatnonzero(closed):
            v, a = chain.task_motion(data, qs[k], vd[k], ad[k])
            q[k] = qs[k][chain.actuated_q]
            qd[k], qdd[k] = v[act], a[act]
        return q, qd, qdd

    # ------------------------------------------------------------------ dynamics
    def with_gravity(self, gravity: ArrayLike) -> ChainMechanism:
        """The same chain under another base-frame gravity [m/s²] (a new model: this one is
        not written to)."""
        g = _gravity_vector(gravity)
        spec = dataclasses.replace(self.chain.spec, gravity=g)
        chain = ClosedChainModel(
            pin.Model(self.chain.model), spec, self.chain.source, self.chain.urdf_text
        )
        return ChainMechanism(chain, self.name, self._friction)

    def inverse_dynamics(
        self,
        t: ArrayLike,
        x: ArrayLike,
        xd: ArrayLike,
        xdd: ArrayLike,
        friction: bool = True,
        epsilon: float | None = None,
        flags: SampleFlags | None = None,
    ) -> MotionDynamics:
        """Projected RNEA with the declared friction along a motion (N, m)."""
        from rrs_pin.analysis.chain_dynamics import chain_inverse_dynamics

        fric = self._friction if friction else None
        if fric is not None and epsilon is not None:
            fric = with_epsilon(fric, epsilon)
        res = chain_inverse_dynamics(self.chain, t, x, xd, xdd, friction=fric, flags=False)
        if flags is None:
            data = self.chain.create_data()
            closed = np.ones(res.t.size, dtype=bool)
            flags = self._flags_of(data, res.configuration, closed)
        else:
            flags = checked_flags(flags, res.t.size)
        return MotionDynamics(
            res.t,
            res.x,
            res.xd,
            res.xdd,
            res.q,
            res.qd,
            res.qdd,
            res.Q,
            res.Qf,
            res.Qm,
            flags,
            fric is not None,
            _epsilon(fric) if fric is not None else None,
            res.closure_force,
            res,
        )

    def statics(
        self,
        x: ArrayLike,
        wrench: ArrayLike | None = None,
        gravity: ArrayLike | None = None,
        joint_loads: bool = False,
    ) -> StaticsSolution:
        """Holding efforts ``τ_a = Gᵀ (g(q) − J_eeᵀ w)`` at poses ``x`` (S, m).

        ``G`` is the closure null-space basis (``v = G q̇_a``), ``g(q)`` the tree's gravity
        torques and ``J_ee`` the task frame's Jacobian at its origin in base axes: the virtual
        work of the efforts balances that of gravity and of the wrench. The twist map is
        ``T = J_ee G``. ``joint_loads`` is accepted for the interface: a loaded chain reports
        its efforts only (:class:`ChainStatics`).
        """
        chain = self.chain
        xx = self.coordinates_array(x)
        shape = xx.shape[:-1]
        flat = xx.reshape(-1, self.n_coordinates)
        n = flat.shape[0]
        w = (
            np.zeros((n, 6))
            if wrench is None
            else np.broadcast_to(np.asarray(wrench, dtype=float), (*shape, 6)).reshape(n, 6)
        )
        if wrench is not None and np.any(w != 0.0) and not self.has_task_frame:
            raise RrsPinError(
                f"{self.name} has no task frame for the wrench: add the loop-file key "
                "end_effector: <frame>"
            )
        check_load_magnitude(w, w)
        model = chain.model
        if gravity is not None:  # a copy: the chain's model is never written to
            model = pin.Model(model)
            model.gravity.linear = np.asarray(gravity, dtype=float).reshape(3)
        data = chain.create_data()
        work = model.createData()
        qs, closed, inside = self._solve_path(data, flat, check=True, shape=shape)
        tau = np.full((n, self.n_actuated), np.nan)
        task = self.has_task_frame
        twist = np.full((n, 6, self.n_actuated), np.nan) if task else None
        zeros = np.zeros(model.nv)
        for k in range(n):
            if not closed[k]:
                continue
            q = qs[k]
            tree = pin.rnea(model, work, q, zeros, zeros)
            g = chain.null_space_basis(data, q)
            if task:
                pin.computeJointJacobians(model, work, q)
                pin.updateFramePlacements(model, work)
                jee = pin.getFrameJacobian(
                    model, work, chain.end_effector_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
                )
                assert twist is not None
                twist[k] = jee @ g
                if np.any(w[k] != 0.0):
                    tree = tree - jee.T @ w[k]
            if chain.chain_model.idle_dof:  # an idle freedom cannot hold a load
                check_idle_balance(chain.chain_model, chain.constraint_jacobian(data, q), tree)
            tau[k] = g.T @ tree
        check_load_magnitude(np.where(np.isnan(tau), 0.0, tau), w)
        flags = self._flags_of(data, qs, closed)
        valid = closed & inside & ~flags.flagged
        detail = None
        if closed.any():
            detail = ChainStatics(
                self.coordinates,
                flat[closed],
                w[closed],
                qs[closed][:, chain.actuated_q],
                tau[closed],
                self.effort_units,
            )
        return StaticsSolution(
            tau.reshape(*shape, self.n_actuated),
            valid.reshape(shape),
            flags,
            None if twist is None else twist.reshape(*shape, 6, self.n_actuated),
            detail,
        )


@dataclass(frozen=True, eq=False)
class ChainStatics:
    """Static equilibrium of a loaded chain at K closed poses (its efforts).

    Attributes:
        coordinates: names of the main coordinates; x: their values (K, m).
        wrench: the wrench at the task-frame origin, base axes (K, 6) [N, N·m].
        q: actuated values (K, n); tau: actuated efforts (K, n) [N·m or N].
        effort_units: unit of each effort.
    """

    coordinates: tuple[str, ...]
    x: FloatArray
    wrench: FloatArray
    q: FloatArray
    tau: FloatArray
    effort_units: tuple[str, ...]

    def summary(self, k: int = 0) -> dict[str, Any]:
        """JSON-ready figures of pose ``k`` (SI units; no joint loads: not computed)."""
        names = zip(self.coordinates, self.x[k], strict=True)
        out: dict[str, Any] = {c: float(v) for c, v in names}
        out.update(
            {
                "model": "loaded chain",
                "wrench": self.wrench[k],
                "q": self.q[k],
                "tau_Nm": self.tau[k],
                "effort_units": list(self.effort_units),
            }
        )
        return out


def _gravity_vector(gravity: ArrayLike) -> tuple[float, float, float]:
    g = np.asarray(gravity, dtype=float).reshape(-1)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gravity must be 3 finite numbers [m/s^2], got {gravity!r}")
    return (float(g[0]), float(g[1]), float(g[2]))


def _epsilon(friction: Any) -> float:
    """The Coulomb smoothing of a design's friction (``epsilon()``) or a loop file's
    (``eps``) [rad/s]."""
    eps = getattr(friction, "epsilon", None)
    return float(eps() if callable(eps) else friction.eps)


def with_epsilon(friction: Any, epsilon: float) -> Any:
    """``friction`` (a design's or a loop file's) with the Coulomb smoothing ``epsilon``
    [rad/s], refused unless finite and > 0."""
    if not (math.isfinite(epsilon) and epsilon > 0.0):
        raise ValueError(f"the friction smoothing epsilon must be > 0 [rad/s], got {epsilon!r}")
    return dataclasses.replace(friction, eps=float(epsilon))


def euler_of(rotation: FloatArray) -> FloatArray:
    """``(α, β, γ)`` of rotations (S, 3, 3) in SPEC's XYZ convention [rad]."""
    r = np.asarray(rotation, dtype=float)
    flat = r.reshape(-1, 3, 3)
    out = np.array([euler_xyz_from_matrix(m) for m in flat]).reshape(*r.shape[:-2], 3)
    return out
