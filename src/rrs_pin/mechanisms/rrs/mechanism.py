"""The symmetric 3-RRS behind the mechanism interface: its closed forms as accelerators.

:class:`RrsMechanism` is a :class:`~rrs_pin.mechanisms.generic.ChainMechanism` on the chain
its :class:`Design` generates, whose methods are answered by the paper's closed forms: the
IGM of SPEC §4 (``igm_array``), the DGM of eq. (8-9), ``A`` and ``B`` of eq. (21), the
per-sample flags, the projected-RNEA / Newton-Euler inverse dynamics with SPEC §6 friction and
the batched statics. The registry gives one only for a chain that matches the design exactly
(:func:`rrs_pin.mechanisms.rrs.detect.match_symmetric_rrs`); a test checks every method
against the generic algorithm on the same chain.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.mechanisms.generic import ChainMechanism, with_epsilon
from rrs_pin.mechanisms.guided.family import FamilyMethods, Modes, Poses, type_a_implicit_rows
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
    checked_flags,
)
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.flags import pose_flags, pose_flags_and_matrices
from rrs_pin.mechanisms.rrs.geometry import (
    dgm_array,
    dgm_solutions,
    igm_array,
    igm_valid,
    platform_pose,
    rotation_matrix,
)
from rrs_pin.mechanisms.rrs.kinematics import jacobians, joint_motion
from rrs_pin.mechanisms.rrs.model import shared_chain
from rrs_pin.mechanisms.rrs.urdf import Variant

__all__ = ["TRACKING_HEIGHT", "RrsMechanism"]

TRACKING_HEIGHT = 0.85
"""The paper's trajectory height [m] (SPEC §7): the default height of the pointing
applications."""


class RrsMechanism(ChainMechanism, FamilyMethods):
    """A symmetric 3-RRS (paper's design or another): closed forms of the interface.

    Args:
        design: the design (default: the paper's).
        variant: ``"paper"`` (massless rods) or ``"full"`` (rods with mass).
        name: a label.
    """

    def __init__(
        self, design: Design | None = None, variant: Variant = "paper", name: str = "3-RRS"
    ) -> None:
        self.design = design if design is not None else Design.paper()
        self.variant: Variant = variant
        self.key = "3rrs"
        self.paper_type = "a"
        self.dgm_method = "eq. 8 (Newton, 3 rod angles u_i) then the pose from the three points"
        self.singularity_meaning = {
            "type1": "det B = 0: crank and rod collinear (u_i = q_i)",
            "type2": "det A = 0: the rods' lines of action no longer hold the platform",
            "type3": "both at once (architecture singularity)",
        }
        self.rrs_chain = shared_chain(self.design, variant)
        super().__init__(self.rrs_chain, name, self.design.friction)

    @property
    def sphere_cone(self) -> float:
        """Half-angle of the sphere cones θ0 [rad] (SPEC §4)."""
        return float(self.design.theta0)

    @property
    def paper_law_placement(self) -> tuple[float, float]:
        """The paper's laws: ``Z = 0.85 m``, tilt amplitude π/6 (SPEC §7)."""
        return 0.85, math.pi / 6.0

    @property
    def closed_form(self) -> bool:
        """The IGM, matrices and flags are vectorised closed forms."""
        return True

    def home(self) -> FloatArray:
        """``(α, β, Z) = (0, 0, Z_home)``."""
        return np.array([0.0, 0.0, float(self.design.z_home)])

    def working_pose(self) -> FloatArray:
        """``(0, 0, 0.85 m)``: the paper's trajectory height (SPEC §7), near the largest
        real-joint ``(α, β)`` section of the paper's design."""
        return np.array([0.0, 0.0, TRACKING_HEIGHT])

    def coordinate_bounds(self) -> tuple[FloatArray, FloatArray]:
        """``α, β ∈ [−π/2, π/2]``, ``Z`` within the paper's ``[Z_min, Z_max]`` (0 when
        ``Z_min`` is undefined)."""
        d = self.design
        z_lo = d.z_min_paper if math.isfinite(d.z_min_paper) else 0.0
        half = 0.5 * math.pi
        return np.array([-half, -half, z_lo]), np.array([half, half, d.z_max_paper])

    def with_gravity(self, gravity: ArrayLike) -> RrsMechanism:
        """The design under another base-frame gravity (another mount)."""
        g = np.asarray(gravity, dtype=float).reshape(3)
        d = self.design.replace(gravity=(float(g[0]), float(g[1]), float(g[2])))
        return RrsMechanism(d, self.variant, self.name)

    def _split(self, x: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        xx = self.coordinates_array(x)
        return xx, xx[..., 0], xx[..., 1], xx[..., 2]

    # ------------------------------------------------------------------ geometry
    def igm(self, x: ArrayLike) -> IgmSolution:
        """SPEC §4 closed form (default working mode), real joints checked."""
        xx, a, b, z = self._split(x)
        s = igm_array(self.design, a, b, z)
        closed = np.asarray(np.all(s.reachable, axis=-1))
        ideal = np.asarray(s.valid(ideal=True))
        valid = np.asarray(s.valid(ideal=False))
        q = np.where(closed[..., None], s.q, np.nan)
        pose = platform_pose(self.design, a, b, z)
        chain = self.chain
        cfg = np.full((*xx.shape[:-1], chain.model.nq), np.nan)
        flat_ok = closed.reshape(-1)
        if flat_ok.any():
            qf = s.q.reshape(-1, 3)
            uf = s.u.reshape(-1, 3)
            pf = pose.position.reshape(-1, 3)
            rf = pose.rotation.reshape(-1, 3, 3)
            out = cfg.reshape(-1, chain.model.nq)
            for k in np.flatnonzero(flat_ok):
                out[k] = self.rrs_chain.configuration(qf[k], uf[k], pf[k], rf[k])
        return IgmSolution(q, cfg, closed, valid, np.asarray(s.sphere_angle), ideal)

    def reachable(self, x: ArrayLike, ideal: bool = False) -> BoolArray:
        """SPEC §4 validity: every leg closes within the crank limits (and the cone unless
        ``ideal``)."""
        _, a, b, z = self._split(x)
        return igm_valid(self.design, a, b, z, ideal)

    def dgm(self, q: ArrayLike) -> DgmSolution:
        """Eq. (8-9), the home assembly mode by continuation."""
        qq = self.actuated_array(q)
        r = dgm_array(self.design, qq)
        ok = np.asarray(r.converged)
        x = np.stack([r.alpha, r.beta, r.z], axis=-1)
        x = np.where(ok[..., None], x, np.nan)
        cfg = np.full((*qq.shape[:-1], self.chain.model.nq), np.nan)
        flat = ok.reshape(-1)
        if flat.any():
            out = cfg.reshape(-1, self.chain.model.nq)
            pos = np.stack([r.x, r.y, r.z], axis=-1).reshape(-1, 3)
            pose = platform_pose(self.design, r.alpha, r.beta, r.z)
            rot = pose.rotation.reshape(-1, 3, 3)
            qf, uf = qq.reshape(-1, 3), np.asarray(r.u).reshape(-1, 3)
            for k in np.flatnonzero(flat):
                out[k] = self.rrs_chain.configuration(qf[k], uf[k], pos[k], rot[k])
        return DgmSolution(x, cfg, ok)

    def dgm_near(self, x: ArrayLike, q: ArrayLike) -> DgmSolution:
        """The closed-form DGM (its home assembly mode is the one of the IGM's poses)."""
        return self.dgm(q)

    def matrices(self, x: ArrayLike) -> Matrices:
        """``A`` and ``B`` of eq. (21) (rows: the legs)."""
        _, a, b, z = self._split(x)
        j = jacobians(self.design, a, b, z)
        return Matrices(np.asarray(j.A), np.asarray(j.B))

    def flags(self, x: ArrayLike) -> SampleFlags:
        """Sphere angles, crank-limit margins and 1/cond of A and B (closed forms)."""
        xx = self.coordinates_array(x).reshape(-1, 3)
        return pose_flags(self.design, xx)

    def flags_and_matrices(self, x: ArrayLike) -> tuple[SampleFlags, Matrices]:
        """The flags and ``A``, ``B`` of poses ``x`` (N, 3) from one pass of the closed forms."""
        xx = self.coordinates_array(x).reshape(-1, 3)
        flags, big_a, big_b = pose_flags_and_matrices(self.design, xx)
        return flags, Matrices(big_a, big_b)

    def task_pose(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Platform centre ``o`` and rotation from the secondary coordinates (SPEC §3)."""
        _, a, b, z = self._split(x)
        pose = platform_pose(self.design, a, b, z)
        return np.asarray(pose.position), np.asarray(pose.rotation)

    # ------------------------------------------------------------------ family methods
    @property
    def q_home(self) -> FloatArray:
        """Crank angles at home (π/2)."""
        return np.full(3, math.pi / 2)

    @property
    def angle_scale(self) -> float:
        """The platform radius r [m] (angle columns of the 20 Jacobians)."""
        return float(self.design.r)

    def poses(self, alpha: ArrayLike, beta: ArrayLike, z: ArrayLike) -> Poses:
        """SPEC §4 closed-form IGM in the families' common layout."""
        a, b, zz = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (alpha, beta, z)))
        s = igm_array(self.design, a, b, zz)
        rot = rotation_matrix(a, b, s.gamma)
        pose = np.stack([s.x, s.y, zz, a, b, s.gamma], -1)
        return Poses(s.q, s.u, pose, rot, s.sphere_angle, s.valid(ideal=True), s.valid(ideal=False))

    def pose_dgm(self, q: ArrayLike) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Eq. (8-9) DGM: ``(pose6, u, converged)``."""
        r = dgm_array(self.design, np.asarray(q, dtype=float))
        pose = np.stack([r.x, r.y, r.z, r.alpha, r.beta, r.gamma], axis=-1)
        return pose, r.u, np.asarray(r.converged)

    def dets(
        self, alpha: ArrayLike, beta: ArrayLike, z: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """``(det A, det B)`` of eq. (21)."""
        j = jacobians(self.design, alpha, beta, z)
        return j.det_A, j.det_B

    def implicit_rows(self, pose6: ArrayLike, q: ArrayLike, u: ArrayLike) -> FloatArray:
        """Eq. (11) rows (type "a": each guiding point in its leg plane)."""
        return type_a_implicit_rows(self.design, pose6, q, u)

    def modes(self, q: ArrayLike) -> Modes:
        """The assembly modes of eq. (8) found from a grid of rod-angle seeds."""
        sols = dgm_solutions(self.design, np.asarray(q, dtype=float))
        poses = np.array(
            [[s.x, s.y, s.z, s.alpha, s.beta, s.gamma] for s in sols], dtype=float
        ).reshape(-1, 6)
        return Modes(poses, len(sols))

    def actuated_motion(
        self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Crank angles, rates and accelerations from the closed-form joint motion."""
        xx = self.coordinates_array(x).reshape(-1, 3)
        vd = np.broadcast_to(np.asarray(xd, dtype=float), xx.shape)
        ad = np.broadcast_to(np.asarray(xdd, dtype=float), xx.shape)
        mot = joint_motion(self.design, xx, vd, ad)
        closed = np.asarray(igm_array(self.design, xx[:, 0], xx[:, 1], xx[:, 2]).valid(ideal=True))
        nan = np.where(closed[:, None], 0.0, np.nan)
        return (
            np.asarray(mot.q) + nan,
            np.asarray(mot.qd) + nan,
            np.asarray(mot.qdd) + nan,
        )

    # ------------------------------------------------------------------ dynamics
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
        """Projected RNEA on the closed forms' joint motion, SPEC §6 friction."""
        # the 3-RRS inverse dynamics still live in analysis (moved down at the end of the
        # one-engine work; an explicit import-linter exception until then)
        from rrs_pin.analysis.dynamics import inverse_dynamics

        design = self.design
        if epsilon is not None:  # validated once, as for every chain (generic.with_epsilon)
            design = design.replace(friction=with_epsilon(design.friction, epsilon))
        res = inverse_dynamics(design, t, x, xd, xdd, friction=friction, model=self.variant)
        if flags is None:
            flags = pose_flags(self.design, res.x)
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
            bool(friction),
            design.friction.epsilon() if friction else None,
            # the closure of leg i joins the rod tip (frame_a) to the platform (frame_b): the
            # platform's force on the rod is minus the rod's on the platform
            -np.asarray(res.reaction).reshape(res.t.size, 9),
            res,
        )

    def statics(
        self,
        x: ArrayLike,
        wrench: ArrayLike | None = None,
        gravity: ArrayLike | None = None,
        joint_loads: bool = False,
    ) -> StaticsSolution:
        """Batched holding torques (projected RNEA at rest with the wrench at ``o``); the
        ``detail`` is the closed form's :class:`~rrs_pin.analysis.statics.StaticsResult`
        (reactions V, H, sphere forces; the B and C joint loads with ``joint_loads``)."""
        from rrs_pin.analysis.statics import static_torques

        xx = self.coordinates_array(x)
        shape = xx.shape[:-1]
        flat = xx.reshape(-1, 3)
        n = flat.shape[0]
        w = None
        if wrench is not None:
            w = np.broadcast_to(np.asarray(wrench, dtype=float), (*shape, 6)).reshape(n, 6)
        design = self.design
        if gravity is not None:
            design = design.replace(gravity=tuple(float(v) for v in np.reshape(gravity, 3)))
        flags = pose_flags(self.design, flat)
        closed = np.isfinite(flags.sphere_angle_max)
        tau = np.full((n, 3), np.nan)
        twist = np.full((n, 6, 3), np.nan)
        res = None
        if closed.any():
            res = static_torques(
                design,
                flat[closed],
                None if w is None else w[closed],
                model=self.variant,
                chain=None if gravity is not None else self.rrs_chain,
                joint_loads=joint_loads,
            )
            tau[closed] = res.tau
            twist[closed] = res.twist_map
        valid = closed & ~flags.flagged
        return StaticsSolution(
            tau.reshape(*shape, 3),
            valid.reshape(shape),
            flags,
            twist.reshape(*shape, 6, 3),
            res,
        )

    def length_variants(self, deltas: Mapping[str, float]) -> list[tuple[str, Mechanism]]:
        """The design with ``L``, ``l``, ``R`` or ``r`` deviating by its tolerance, one at a
        time (roles ``crank_length``, ``rod_length``, ``base_radius``, ``platform_radius``)."""
        fields = {
            "crank_length": "L",
            "rod_length": "l",
            "base_radius": "R",
            "platform_radius": "r",
        }
        out: list[tuple[str, Mechanism]] = []
        for role, name in fields.items():
            dv = float(deltas.get(role, 0.0))
            if dv <= 0.0:
                continue
            d2 = self.design.replace(**{name: getattr(self.design, name) + dv})
            out.append((role, RrsMechanism(d2, self.variant, self.name)))
        return out
