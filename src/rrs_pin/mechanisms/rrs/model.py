"""The paper's 3-RRS as one instance of the generic closed chain.

:class:`RrsChainModel` is :class:`rrs_pin.core.chain.ClosedChainModel` built from the URDF
and loop file generated from a :class:`Design` (``from_urdf(urdf_string(design),
loop_spec(design))``), plus the leg bookkeeping (crank / knee / platform indices) and the
paper-form kinematic matrices used by the closed-form paths.

Configuration layout (Pinocchio's, from the URDF tree): ``[q1, k1, q2, k2, q3, k3, P (3),
quaternion (x, y, z, w)]`` with ``k_i = u_i − q_i`` the knee angle; velocity
``[q̇1, k̇1, q̇2, k̇2, q̇3, k̇3, v_o (3), ω (3)]`` with the platform twist in platform axes
(LOCAL). Each sphere is a 3-D closure between the frame ``rod_i_tip`` and the frame
``platform_A_i``: 12 velocities − 9 constraint rows = 3 degrees of freedom.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.closed_chain import ClosedChainData, FloatArray
from rrs_pin.core.model import readonly
from rrs_pin.mechanisms.rrs.design import Design, Friction
from rrs_pin.mechanisms.rrs.geometry import Mode, euler_from_matrix, igm, platform_pose, wrap_angle
from rrs_pin.mechanisms.rrs.kinematics import euler_rate_matrix, inv3
from rrs_pin.mechanisms.rrs.urdf import Variant, loop_spec, urdf_string

__all__ = [
    "PinocchioJacobians",
    "RrsChainModel",
    "shared_chain",
]


class PinocchioJacobians(NamedTuple):
    """Kinematic matrices from the Pinocchio constraint Jacobians (compare with SPEC §5)."""

    A: FloatArray
    B: FloatArray
    K: FloatArray  # ẋ = K q̇
    J_u: FloatArray
    J_omega: FloatArray  # base frame


class RrsChainModel(ClosedChainModel):
    """The paper's mechanism as a Pinocchio tree closed by three spherical joints.

    Args:
        design: the mechanism (default: the paper's).
        variant: ``"paper"`` (massless rods) or ``"full"`` (rods with mass).

    Attributes:
        design, variant: as given.
        model: the Pinocchio model of the open tree (gravity set from the design).
        constraint_models: the three ``CONTACT_3D`` sphere constraints.
        crank_v, knee_v: velocity indices of the crank and knee joints (legs 1-3).
        crank_q, knee_q: configuration indices of the same joints.
        platform_q, platform_v: slices of the free-flyer in q and v.
        actuated_v, passive_v: index sets (3 actuated, 9 passive).
    """

    def __init__(self, design: Design | None = None, variant: Variant = "paper") -> None:
        self.design = design if design is not None else Design.paper()
        self.variant = variant
        self.urdf = urdf_string(self.design, variant)
        model = pin.buildModelFromXML(self.urdf)
        self.model = model  # the tree the closed-form home below is written for

        def jid(name: str) -> int:
            return int(model.getJointId(name))

        self.crank_joints = [jid(f"B{i}") for i in (1, 2, 3)]
        self.knee_joints = [jid(f"C{i}") for i in (1, 2, 3)]
        self.platform_joint = jid("platform_joint")
        self.crank_q = np.array([model.joints[j].idx_q for j in self.crank_joints])
        self.crank_v = np.array([model.joints[j].idx_v for j in self.crank_joints])
        self.knee_q = np.array([model.joints[j].idx_q for j in self.knee_joints])
        self.knee_v = np.array([model.joints[j].idx_v for j in self.knee_joints])
        pq = model.joints[self.platform_joint].idx_q
        pv = model.joints[self.platform_joint].idx_v
        self.platform_q = slice(pq, pq + 7)
        self.platform_v = slice(pv, pv + 6)
        # the model's home is the closed form's (the same closed configuration as Newton's)
        home = self.configuration_from_pose(0.0, 0.0, self.design.z_home)
        self._init_chain(model, loop_spec(self.design), "<design>", self.urdf, home=home)
        self.tip_frames = [a for a, _ in self.closure_frames]
        self.platform_frames = [b for _, b in self.closure_frames]

    @classmethod
    def from_design(cls, design: Design | None = None, variant: Variant = "paper") -> RrsChainModel:
        """The chain of a design: a thin wrapper over
        ``from_urdf(urdf_string(design, variant), loop_spec(design))``."""
        return cls(design, variant)

    def _under_loads(self, design: Design) -> RrsChainModel:
        """This chain for ``design``, which differs from :attr:`design` only in its gravity
        and friction: a copy of the Pinocchio tree with the gravity of ``design`` and the loop
        file of ``design``; the tree, the closures and the home quantities (kinematic only) are
        not rebuilt. The URDF does not depend on either, so the chain is the one
        ``RrsChainModel(design, variant)`` builds (a test compares them)."""
        spec = loop_spec(design)
        model = pin.Model(self.model)
        if spec.gravity is not None:
            model.gravity.linear = np.array(spec.gravity, dtype=float)
        chain_model = dataclasses.replace(
            self.chain_model,
            pinocchio=model,
            spec=spec,
            gravity=readonly(model.gravity.linear),
            friction=spec.friction,
        )
        out = copy.copy(self)
        out.design = design
        out._set_model(chain_model)
        return out

    # ------------------------------------------------------------------ configurations
    def configuration(
        self, q: ArrayLike, u: ArrayLike, position: ArrayLike, rotation: ArrayLike
    ) -> FloatArray:
        """Pinocchio configuration from crank and rod angles and the platform pose."""
        q, u = np.asarray(q, dtype=float), np.asarray(u, dtype=float)
        out = pin.neutral(self.model)
        out[self.crank_q] = q
        out[self.knee_q] = wrap_angle(u - q)
        quat = pin.Quaternion(np.asarray(rotation, dtype=float))
        quat.normalize()
        out[self.platform_q] = np.concatenate([np.asarray(position, dtype=float), quat.coeffs()])
        return out

    def configuration_from_pose(
        self,
        alpha: float,
        beta: float,
        z: float,
        mode: Mode | tuple[Mode, Mode, Mode] = "default",
        ideal: bool = True,
    ) -> FloatArray:
        """Closed configuration of the pose ``(α, β, Z)`` through the IGM.

        Raises:
            OutOfWorkspace: if the pose is not reachable.
        """
        sol = igm(self.design, alpha, beta, z, mode=mode, ideal=ideal)
        pose = platform_pose(self.design, alpha, beta, z)
        return self.configuration(sol.q, sol.u, pose.position, pose.rotation)

    def home(self, data: ClosedChainData | None = None) -> FloatArray:
        """Configuration of the home pose (α = β = 0, Z = Z_home), from the closed form."""
        return self.configuration_from_pose(0.0, 0.0, self.design.z_home)

    def crank_angles(self, q: ArrayLike) -> FloatArray:
        """Crank angles ``q_i`` [rad] of a configuration."""
        return np.asarray(q, dtype=float)[self.crank_q].copy()

    def rod_angles(self, q: ArrayLike) -> FloatArray:
        """Absolute rod angles ``u_i = q_i + k_i`` [rad] of a configuration."""
        qq = np.asarray(q, dtype=float)
        return np.asarray(wrap_angle(qq[self.crank_q] + qq[self.knee_q]))

    def platform_pose(self, q: ArrayLike) -> tuple[float, float, float, float, float, float]:
        """``(α, β, Z, X, Y, γ)`` of a configuration (XYZ angles)."""
        qq = np.asarray(q, dtype=float)
        pos = qq[self.platform_q][:3]
        rot = pin.Quaternion(qq[self.platform_q][3:]).normalized().matrix()
        a, b, g = euler_from_matrix(rot)
        return float(a), float(b), float(pos[2]), float(pos[0]), float(pos[1]), float(g)

    # ------------------------------------------------------------------ kinematic matrices
    def rrs_kinematic_matrices(self, data: ClosedChainData, q: ArrayLike) -> PinocchioJacobians:
        """``A``, ``B``, ``K``, ``J_u``, ``J_ω`` at a closed configuration, from ``G``.

        ``K`` maps ``q̇`` to ``(α̇, β̇, Ż)`` through the platform rows of ``G``; ``B`` is
        ``(A_i − C_i) · ∂C_i/∂q_i`` from Pinocchio's placements and ``A = B K⁻¹``.
        """
        qq = np.asarray(q, dtype=float)
        g = self.null_space_basis(data, qq)
        rot = data.data.oMi[self.platform_joint].rotation
        v_lin = rot @ g[self.platform_v][:3]
        omega = rot @ g[self.platform_v][3:]
        a, b, _, _, _, gam = self.platform_pose(qq)
        e_inv, _ = inv3(euler_rate_matrix(a, b, gam))
        k = np.vstack([(e_inv @ omega)[:2], v_lin[2:3]])
        big_b = np.zeros((3, 3))
        for i in range(3):
            b_i = data.data.oMi[self.crank_joints[i]]
            c_i = data.data.oMi[self.knee_joints[i]].translation
            a_i = data.data.oMf[self.tip_frames[i]].translation
            dc = np.cross(b_i.rotation[:, 2], c_i - b_i.translation)
            big_b[i, i] = float(np.dot(a_i - c_i, dc))
        k_inv, _ = inv3(k)
        j_u = g[self.knee_v] + np.eye(3)
        return PinocchioJacobians(big_b @ k_inv, big_b, k, j_u, omega)


_BASE_GRAVITY = Design().gravity
_BASE_FRICTION = Friction()


@functools.lru_cache(maxsize=16)
def _shared_chain(design: Design, variant: Variant) -> RrsChainModel:
    # The gravity (a mount) and the friction (a Coulomb smoothing) do not change the tree:
    # a design that differs from a built one only in those reuses its tree (the synthesis
    # evaluates each candidate under its mount's gravity and the tracking friction).
    if design.gravity == _BASE_GRAVITY and design.friction == _BASE_FRICTION:
        return RrsChainModel(design, variant)
    base = design.replace(gravity=_BASE_GRAVITY, friction=_BASE_FRICTION)
    return _shared_chain(base, variant)._under_loads(design)


def shared_chain(design: Design, variant: Variant = "paper") -> RrsChainModel:
    """The closed-chain model of a design, built once per design and variant and shared.

    The chain holds an immutable :class:`~rrs_pin.core.model.ChainModel` (read-only arrays,
    its home quantities computed at construction) and caches nothing: every computation writes
    into the caller's ``create_data()``, so every reader (dynamics, mass data, friction loads)
    can use the same one.
    """
    return _shared_chain(design, variant)
