"""A generic closed chain as one object: :class:`ClosedChainModel`, a facade over the
immutable :class:`~rrs_pin.core.model.ChainModel` and the stage functions.

The facade keeps the API that analyses, applications and the CLI use
(``chain.igm(data, x)``, ``chain.model`` the Pinocchio tree, ...). It holds one
:class:`~rrs_pin.core.model.ChainModel` (``chain_model``) and delegates every algorithm to the
stage modules, which take ``(model, data, ...)``:

- :mod:`rrs_pin.core.closure`: closure residual and Jacobian, Newton, assembly, continuation;
- :mod:`rrs_pin.core.task`: main coordinates and their Jacobian;
- :mod:`rrs_pin.core.kinematics`: IGM (batched), DGM, velocities and accelerations;
- :mod:`rrs_pin.core.matrices`: the null-space basis, ``A`` and ``B``, the flags;
- :mod:`rrs_pin.core.limits`: joint limits and sphere cones;
- :mod:`rrs_pin.core.dynamics`: inverse dynamics, friction, statics.

Nothing is cached on the facade: what is computed lives in the caller's
:class:`~rrs_pin.core.data.ClosedChainData`, what the home configuration fixes was computed
once in the model. A facade (and its model) is therefore safe to share.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core import closure, dynamics, kinematics, limits, matrices, task
from rrs_pin.core.build import build_model
from rrs_pin.core.closure import rank_tolerance
from rrs_pin.core.data import ClosedChainData, ClosureResult
from rrs_pin.core.kinematics import BatchIgmResult
from rrs_pin.core.load_mjcf import load_mjcf
from rrs_pin.core.load_urdf import is_xml_text, load_urdf
from rrs_pin.core.loops import Cone, FrictionSpec, LoopSpec
from rrs_pin.core.matrices import ChainFlags, KinematicMatrices
from rrs_pin.core.model import ChainModel, FloatArray

__all__ = [
    "BatchIgmResult",
    "ChainFlags",
    "ClosedChainModel",
    "KinematicMatrices",
    "rank_tolerance",
]


class ClosedChainModel:
    """A Pinocchio tree closed by the loops of a :class:`~rrs_pin.core.loops.LoopSpec`.

    Build with :meth:`from_urdf`, :meth:`from_mjcf`, :meth:`from_model` (an existing
    :class:`~rrs_pin.core.model.ChainModel`) or the constructor with a
    :class:`pinocchio.Model`.

    Attributes:
        chain_model: the immutable model every method delegates to.
        model: the open-tree Pinocchio model.
        spec: the loop file.
        constraint_models: one :class:`pinocchio.RigidConstraintModel` per closure.
        actuated_q, actuated_v: configuration / velocity indices of the actuated joints.
        passive_v: the other velocity indices.
        end_effector_frame: frame id of ``spec.end_effector`` (``-1`` if the task uses joint
            coordinates only and the frame does not exist).
        closure_frames: ``(frame_a, frame_b)`` ids per closure.
        n_rows: number of closure rows (3 per ``"3d"``, 6 per ``"6d"``, the kept components of
            a masked closure).
        source: where the model came from (path or ``"<string>"``).
        urdf_text: the URDF text (``None`` for an MJCF model).
    """

    def __init__(
        self,
        model: pin.Model,
        spec: LoopSpec,
        source: str = "<model>",
        urdf_text: str | None = None,
    ) -> None:
        self._set_model(build_model(model, spec, source, urdf_text))

    def _set_model(self, chain_model: ChainModel) -> None:
        self.chain_model = chain_model
        m = chain_model
        self.model = m.pinocchio
        self.spec = m.spec
        self.source = m.source
        self.urdf_text = m.urdf_text
        self.constraint_models = list(m.constraint_models)
        self.closure_frames = list(m.closure_frames)
        self.n_rows = m.n_rows
        self.actuated_q: NDArray[Any] = m.actuated_q
        self.actuated_v: NDArray[Any] = m.actuated_v
        self.passive_v: NDArray[Any] = m.passive_v
        self.n_actuated = m.n_actuated
        self.end_effector_frame = m.end_effector_frame
        self.n_coordinates = m.n_coordinates

    def _init_chain(
        self,
        model: pin.Model,
        spec: LoopSpec,
        source: str,
        urdf_text: str | None,
        home: ArrayLike | None = None,
    ) -> None:
        """Build the model (for subclasses that construct their own tree)."""
        self._set_model(build_model(model, spec, source, urdf_text, home=home))

    @classmethod
    def from_model(cls, chain_model: ChainModel) -> ClosedChainModel:
        """The facade of an existing :class:`~rrs_pin.core.model.ChainModel`."""
        obj = cls.__new__(cls)
        ClosedChainModel._set_model(obj, chain_model)
        return obj

    # ------------------------------------------------------------------ loaders
    @classmethod
    def from_urdf(
        cls,
        urdf: str | os.PathLike[str],
        loops: str | os.PathLike[str] | LoopSpec | None = None,
    ) -> ClosedChainModel:
        """Load a URDF (path or XML text) and its loops (:func:`~rrs_pin.core.load_urdf.
        load_urdf`).

        Raises:
            InvalidRobot: the URDF cannot be read or parsed.
            InvalidLoopFile: the loops are missing or wrong.
        """
        return cls.from_model(load_urdf(urdf, loops))

    @classmethod
    def from_mjcf(
        cls,
        mjcf: str | os.PathLike[str],
        loops: str | os.PathLike[str] | LoopSpec | None = None,
    ) -> ClosedChainModel:
        """Load an MJCF file (:func:`~rrs_pin.core.load_mjcf.load_mjcf`). A loop file, when
        given, replaces the closures and the actuated joints.

        Raises:
            ImportError: MuJoCo is not installed (``pip install 'rrs-pin[mujoco]'``).
            InvalidRobot, InvalidLoopFile: as :meth:`from_urdf`.
        """
        return cls.from_model(load_mjcf(mjcf, loops))

    @classmethod
    def from_file(
        cls,
        robot: str | os.PathLike[str],
        loops: str | os.PathLike[str] | LoopSpec | None = None,
    ) -> ClosedChainModel:
        """:meth:`from_mjcf` for ``.xml`` / ``.mjcf`` files, :meth:`from_urdf` otherwise."""
        if not is_xml_text(robot) and Path(robot).suffix.lower() in (".xml", ".mjcf"):
            return cls.from_mjcf(robot, loops)
        return cls.from_urdf(robot, loops)

    # ------------------------------------------------------------------ what the file adds
    @property
    def cones(self) -> tuple[Cone | None, ...]:
        """The loop file's sphere cones, one (or ``None``) per closure (empty: none)."""
        return self.chain_model.cones

    @property
    def friction(self) -> FrictionSpec | None:
        """The loop file's joint friction (``None``: the robot is frictionless)."""
        return self.chain_model.friction

    @property
    def has_friction(self) -> bool:
        """The loop file declares joint friction."""
        return self.chain_model.has_friction

    def cone_angles(self, data: ClosedChainData, q: ArrayLike) -> FloatArray:
        """Cone angle of every closure at ``q`` [rad] (NaN without a cone)."""
        return limits.cone_angles(self.chain_model, data, q)

    # ------------------------------------------------------------------ limits
    @property
    def joint_limits(self) -> tuple[tuple[str, float, float], ...]:
        """``(joint, lower, upper)`` of every limited 1-dof joint [rad or m]."""
        return limits.joint_limits(self.chain_model)

    def wrap_to_limits(self, q: ArrayLike) -> FloatArray:
        """``q`` with each limited revolute joint shifted by a multiple of 2π into its limits
        when one is (the same geometric configuration); other values unchanged (a copy)."""
        return limits.wrap_to_limits(self.chain_model, q)

    def joint_limit_margin(self, q: ArrayLike) -> tuple[float, str]:
        """Smallest distance of a limited joint to its limits [rad or m] (negative outside)
        and that joint's name (``(inf, "")`` when no joint is limited)."""
        return limits.joint_limit_margin(self.chain_model, q)

    def check_joint_limits(self, q: ArrayLike) -> FloatArray:
        """:meth:`wrap_to_limits`, then refuse a joint outside its limits.

        Raises:
            JointLimitViolated: naming the first joint outside and the limit it violates.
        """
        return limits.check_joint_limits(self.chain_model, q)

    @property
    def length_scale(self) -> float:
        """Characteristic length [m] that puts the length columns of ``J_p``, ``A`` and ``B``
        in the unit of the angle columns (:func:`~rrs_pin.core.matrices.home_length_scale`).

        Raises:
            ClosureNotConverged: the model has no home configuration.
        """
        if self.chain_model.q_home is None:
            self.chain_model.home()
        return self.chain_model.length_scale

    def flags(self, data: ClosedChainData, q: ArrayLike) -> ChainFlags:
        """Assembly branch, conditioning, joint-limit and cone margins of a closed
        configuration (:func:`~rrs_pin.core.matrices.flags`)."""
        return matrices.flags(self.chain_model, data, q)

    # ------------------------------------------------------------------ data
    def stabilised_constraints(
        self, baumgarte: tuple[float, float]
    ) -> list[pin.RigidConstraintModel]:
        """Copies of the closure constraints with Baumgarte gains ``(K_p [1/s²], K_d [1/s])``.

        Copies, so that a constrained solve never writes its gains into this model.
        """
        from rrs_pin.core.forward import stabilised_constraints

        return stabilised_constraints(self.chain_model, baumgarte)

    def create_data(self) -> ClosedChainData:
        """Fresh workspace buffers."""
        return ClosedChainData(self.model, self.constraint_models)

    # ------------------------------------------------------------------ closure
    def closure_residual(self, data: ClosedChainData, q: ArrayLike) -> FloatArray:
        """Stacked closure residuals in the base frame (a masked closure: its kept components,
        ``frame_a`` axes), (n_rows,) [m, rad]."""
        return closure.closure_residual(self.chain_model, data, q)

    def constraint_jacobian(
        self, data: ClosedChainData, q: ArrayLike, world: bool = True
    ) -> FloatArray:
        """The closure Jacobian (n_rows × nv): the derivative of :meth:`closure_residual`
        along ``pin.integrate(q, v)``; ``world=False``: each block in its ``frame_a`` axes."""
        return closure.constraint_jacobian(self.chain_model, data, q, world)

    def null_space_basis(self, data: ClosedChainData, q: ArrayLike) -> FloatArray:
        """``G`` (nv × n_a) with ``v = G q̇_a`` for every velocity satisfying ``J v = 0``.

        Raises:
            SingularConfiguration: the passive motion is not determined by the actuators.
        """
        return matrices.null_space_basis_at(self.chain_model, data, q)

    def neutral(self) -> FloatArray:
        """Pinocchio's neutral configuration with the loop file's ``home`` values applied."""
        return closure.neutral(self.chain_model)

    def home(self, data: ClosedChainData | None = None) -> FloatArray:
        """The assembled home configuration (computed with the model; a copy).

        Raises:
            ClosureNotConverged: no assembly is found near the neutral configuration.
        """
        return self.chain_model.home()

    def assemble(
        self, data: ClosedChainData, q0: ArrayLike, tol: float = 1e-13, max_iter: int = 100
    ) -> ClosureResult:
        """Close the loops moving every joint (minimum-norm Newton steps).

        Raises:
            ClosureNotConverged: if the residual stays above ``tol``.
        """
        return closure.assemble(self.chain_model, data, q0, tol, max_iter)

    def close_loops(
        self,
        data: ClosedChainData,
        q0: ArrayLike,
        tol: float = 1e-13,
        max_iter: int = 50,
        raise_on_failure: bool = True,
    ) -> ClosureResult:
        """Close the loops by Newton steps on the passive coordinates, actuated ones fixed
        (least squares, on the Lie group, limited to 0.3 per coordinate).

        Raises:
            ClosureNotConverged: if the residual stays above ``tol`` (and
                ``raise_on_failure``).
        """
        return closure.close_loops(self.chain_model, data, q0, tol, max_iter, raise_on_failure)

    # ------------------------------------------------------------------ geometric models
    def dgm(
        self,
        data: ClosedChainData,
        q_act: ArrayLike,
        q_guess: ArrayLike | None = None,
        steps: int = 4,
        tol: float = 1e-13,
    ) -> ClosureResult:
        """Direct geometric model (:func:`~rrs_pin.core.kinematics.dgm`).

        Raises:
            ValueError: ``q_act`` has the wrong shape or is not finite.
            ClosureNotConverged: if the continuation fails.
            JointLimitViolated: the closed configuration has a joint outside the limits.
        """
        return kinematics.dgm(self.chain_model, data, q_act, q_guess, steps, tol)

    def igm(
        self,
        data: ClosedChainData,
        x: ArrayLike,
        q_guess: ArrayLike | None = None,
        tol: float = 1e-12,
        max_iter: int = 60,
        raise_on_failure: bool = True,
        check_limits: bool = True,
    ) -> ClosureResult:
        """Inverse geometric model (:func:`~rrs_pin.core.kinematics.igm`).

        Raises:
            ClosureNotConverged: if the residual stays above ``tol``.
            JointLimitViolated: (``check_limits``) a joint is outside its limits.
        """
        return kinematics.igm(
            self.chain_model, data, x, q_guess, tol, max_iter, raise_on_failure, check_limits
        )

    def igm_batch(
        self,
        data: ClosedChainData,
        xs: ArrayLike,
        q_guess: ArrayLike | None = None,
        warm_start: bool = False,
        tol: float = 1e-12,
    ) -> BatchIgmResult:
        """:meth:`igm` of many poses ``xs`` (N × n_c); never raises for one pose."""
        return kinematics.igm_batch(self.chain_model, data, xs, q_guess, warm_start, tol)

    # ------------------------------------------------------------------ task coordinates
    def pose(self, data: ClosedChainData, q: ArrayLike) -> FloatArray:
        """Main coordinates of a configuration, (n_c,) [rad, m] (spec order)."""
        return task.pose(self.chain_model, data, q)

    def end_effector_pose(self, data: ClosedChainData, q: ArrayLike) -> FloatArray:
        """``(α, β, γ, X, Y, Z)`` of the end-effector frame [rad, m] (SPEC's convention)."""
        return task.end_effector_pose(self.chain_model, data, q)

    def task_jacobian(self, data: ClosedChainData, q: ArrayLike) -> FloatArray:
        """``T`` (n_c × nv) with ``ẋ = T v`` (the main coordinates' rates)."""
        return kinematics.task_jacobian_at(self.chain_model, data, q)

    # ------------------------------------------------------------------ velocities
    def actuated_motion(
        self, data: ClosedChainData, q: ArrayLike, qd_a: ArrayLike, qdd_a: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Full ``(v, a)`` of a closed configuration from the actuated rates and accelerations
        (``J v = 0``, ``J a + J̇ v = 0``)."""
        return kinematics.actuated_motion(self.chain_model, data, q, qd_a, qdd_a)

    def task_motion(
        self, data: ClosedChainData, q: ArrayLike, xd: ArrayLike, xdd: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Full ``(v, a)`` of a closed configuration from the main-coordinate rates
        ``ẋ`` and accelerations ``ẍ``.

        Raises:
            SingularConfiguration: the closure and task rows do not determine ``v``.
        """
        return kinematics.task_motion(self.chain_model, data, q, xd, xdd)

    # ------------------------------------------------------------------ matrices, dynamics
    def kinematic_matrices(self, data: ClosedChainData, q: ArrayLike) -> KinematicMatrices:
        """``A ẋ = B q̇_a`` from the partitioned closure Jacobian
        (:func:`~rrs_pin.core.matrices.kinematic_matrices`)."""
        return matrices.kinematic_matrices(self.chain_model, data, q)

    def inverse_dynamics(
        self, data: ClosedChainData, q: ArrayLike, v: ArrayLike, a: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Actuated torques and closure forces by projected RNEA
        (:func:`~rrs_pin.core.dynamics.inverse_dynamics`).

        Returns:
            ``(tau_a, lam)``: actuated efforts (n_a,) [N·m or N]; closure forces (n_rows,)
            [N, N·m], the force (and moment) body ``b`` exerts on body ``a``, base axes
            (a masked closure: its kept components, ``frame_a`` axes).
        """
        return dynamics.inverse_dynamics(self.chain_model, data, q, v, a)

    def statics(
        self, data: ClosedChainData, q: ArrayLike, wrench: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Holding efforts and closure forces at rest (:func:`~rrs_pin.core.dynamics.
        statics`)."""
        return dynamics.statics(self.chain_model, data, q, wrench)

    # ------------------------------------------------------------------ old private helpers
    # (kept for callers written against the one-class chain; new code calls the stages)
    def _update(self, data: ClosedChainData, q: FloatArray) -> None:
        closure.update(self.chain_model, data, q)

    def _residual(self, data: ClosedChainData) -> FloatArray:
        return closure.residual(self.chain_model, data)

    def _jacobian(self, data: ClosedChainData) -> FloatArray:
        return closure.jacobian(self.chain_model, data)

    def _frame_jac(self, data: ClosedChainData, fid: int) -> FloatArray:
        return task.frame_jacobian(self.chain_model, data, fid)

    def _basis(self, jac: FloatArray) -> FloatArray:
        return matrices.basis(self.chain_model, jac)

    def _drift(
        self, data: ClosedChainData, q: FloatArray, v: FloatArray, task: bool = True
    ) -> tuple[FloatArray, FloatArray]:
        return kinematics.drift(self.chain_model, data, q, v, task)
