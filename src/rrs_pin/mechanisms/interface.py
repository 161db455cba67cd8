"""The one mechanism interface every analysis and application uses.

A :class:`Mechanism` is a loaded closed chain (:class:`rrs_pin.core.chain.ClosedChainModel`:
a URDF or MJCF plus its loop file) seen through its ``n`` actuated joints and its ``m`` named
main coordinates. Its methods broadcast over poses (leading dimensions ``S``):

- :meth:`Mechanism.igm`: main coordinates ``x`` (S, m) → actuated values ``q`` (S, n), the
  closure, the joint limits and the sphere cones checked;
- :meth:`Mechanism.dgm`: actuated values → main coordinates (the home assembly branch);
- :meth:`Mechanism.matrices`: ``A ẋ = B q̇`` (SPEC §5);
- :meth:`Mechanism.flags`: per-pose workspace and conditioning flags (:class:`SampleFlags`);
- :meth:`Mechanism.inverse_dynamics`: efforts with friction along a sampled motion;
- :meth:`Mechanism.statics`: holding efforts under gravity and a wrench at the task frame;
- :meth:`Mechanism.task_pose`: position and orientation of the task frame.

The generic implementation (:class:`rrs_pin.mechanisms.generic.ChainMechanism`) answers for
any chain; the closed forms of the 3-RRS, 3-PRS and 3-RSP are accelerators: subclasses that
override these methods for a chain that matches their family exactly, chosen in one place
(:mod:`rrs_pin.mechanisms.registry`). Nothing outside the registry asks which one it holds.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.conditioning import SINGULARITY_RCOND
from rrs_pin.core.exceptions import OutsideModelValidity

if TYPE_CHECKING:
    from rrs_pin.core.chain import ClosedChainModel

__all__ = [
    "ANGULAR_COORDINATES",
    "LOAD_LIMIT",
    "DgmSolution",
    "IgmSolution",
    "Matrices",
    "Mechanism",
    "MotionDynamics",
    "SampleFlags",
    "StaticsSolution",
    "check_load_magnitude",
    "checked_flags",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

ANGULAR_COORDINATES = ("alpha", "beta", "gamma")
"""Main coordinates of the task frame that are angles [rad] (SPEC §3); X, Y, Z are in m."""


LOAD_LIMIT = 1e150
"""Largest joint force or torque [N, N·m] the statics reports: beyond it the squares of the
forces (their magnitudes, the friction loads) overflow float64 (1.8e308)."""


def checked_flags(flags: SampleFlags, n: int) -> SampleFlags:
    """``flags`` given for ``n`` samples (the ``flags`` argument of an inverse dynamics).

    Raises:
        ValueError: they are not ``n`` samples' flags.
    """
    if flags.n_samples != n:
        raise ValueError(f"flags of {flags.n_samples} samples given for a motion of {n}")
    return flags


def check_load_magnitude(values: FloatArray, w: FloatArray) -> None:
    """Refuse a load whose joint forces or efforts ``values`` (S, ...) overflow or exceed
    :data:`LOAD_LIMIT` (``w``: the wrenches (S, 6), named in the message).

    Raises:
        OutsideModelValidity: naming the wrench.
    """
    with np.errstate(invalid="ignore"):
        bad = ~np.all(np.abs(values.reshape(values.shape[0], -1)) <= LOAD_LIMIT, axis=-1)
    if np.any(bad):
        k = int(np.argmax(bad))
        peak = float(np.max(np.abs(w[k])))
        raise OutsideModelValidity(
            "the external load",
            f"{peak:.3g} N or N·m" + (f" (sample {k})" if w.shape[0] > 1 else ""),
            f"joint forces up to {LOAD_LIMIT:.0e} N, so that their magnitudes stay finite",
            "its joint forces would overflow to non-finite values",
        )


@dataclass(frozen=True)
class SampleFlags:
    """Workspace and conditioning figures of N sampled poses.

    Attributes:
        sphere_angle_max: largest spherical-joint angle of the legs (N,) [rad] (0 for a chain
            that declares no cone); NaN where a leg cannot close.
        joint_limit_margin: smallest distance of an actuated (closed forms) or limited (loaded
            chain) joint to its limits (N,) [rad or m], negative outside.
        cond_A, cond_B: condition numbers of ``A`` and ``B`` (N,) [-]; inf at a singularity or
            where a leg cannot close.
        theta0: the sphere cone half-angle [rad] (inf when no cone is declared).
    """

    sphere_angle_max: FloatArray
    joint_limit_margin: FloatArray
    cond_A: FloatArray
    cond_B: FloatArray
    theta0: float

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.sphere_angle_max.shape[0])

    @property
    def outside_cone(self) -> BoolArray:
        """Samples where a spherical joint leaves its cone (real joints) or a leg is open."""
        with np.errstate(invalid="ignore"):
            return ~(self.sphere_angle_max <= self.theta0)

    @property
    def outside_limits(self) -> BoolArray:
        """Samples where a joint is outside its limits."""
        with np.errstate(invalid="ignore"):
            return ~(self.joint_limit_margin >= 0.0)

    @property
    def near_singularity(self) -> BoolArray:
        """Samples near a type-1 or type-2 singularity (:data:`SINGULARITY_RCOND`)."""
        lim = 1.0 / SINGULARITY_RCOND
        with np.errstate(invalid="ignore"):
            return ~(self.cond_A < lim) | ~(self.cond_B < lim)

    @property
    def flagged(self) -> BoolArray:
        """Samples with any flag."""
        return self.outside_cone | self.outside_limits | self.near_singularity

    def table(self) -> FloatArray:
        """(N, 4) array in the order of the CSV flag columns."""
        return np.column_stack(
            [self.sphere_angle_max, self.joint_limit_margin, self.cond_A, self.cond_B]
        )

    def summary(self) -> dict[str, Any]:
        """Counts and extremes (JSON-ready)."""

        def _max(v: FloatArray) -> float | None:
            return float(np.nanmax(v)) if np.any(np.isfinite(v)) else None

        return {
            "samples": self.n_samples,
            "flagged": int(np.count_nonzero(self.flagged)),
            "outside_sphere_cone": int(np.count_nonzero(self.outside_cone)),
            "outside_joint_limits": int(np.count_nonzero(self.outside_limits)),
            "near_singularity": int(np.count_nonzero(self.near_singularity)),
            "max_sphere_angle_rad": _max(self.sphere_angle_max),
            "sphere_cone_rad": self.theta0 if math.isfinite(self.theta0) else None,
            "min_joint_limit_margin_rad": float(np.nanmin(self.joint_limit_margin))
            if self.n_samples and np.any(np.isfinite(self.joint_limit_margin))
            else None,
            "max_cond_A": float(np.max(self.cond_A)) if self.n_samples else None,
            "max_cond_B": float(np.max(self.cond_B)) if self.n_samples else None,
            "singularity_rcond": SINGULARITY_RCOND,
        }

    def singularity(self, k: int = 0) -> str | None:
        """Which singularity sample ``k`` is near (:data:`SINGULARITY_RCOND`), with its
        reciprocal condition number, or None: type 1 (``B``: an actuator's motion does not
        move the platform), type 2 (``A``: the platform moves with the actuators locked)."""
        lim = 1.0 / SINGULARITY_RCOND
        kinds, values = [], []
        for kind, m, cond in (("type-1", "B", self.cond_B[k]), ("type-2", "A", self.cond_A[k])):
            if not float(cond) < lim:
                rc = 1.0 / float(cond) if math.isfinite(float(cond)) else 0.0
                kinds.append(kind)
                values.append(f"1/cond {m} = {rc:.2g}")
        if not kinds:
            return None
        return (
            f"near a {' and '.join(kinds)} singularity ({', '.join(values)} <= "
            f"{SINGULARITY_RCOND:g})"
        )

    def warning(
        self, what: str = "samples", where: str | None = "flag columns in the CSV"
    ) -> str | None:
        """One line for standard error, or None when no sample is flagged; ``where`` says
        where the per-sample flags are (``None``: nothing said)."""
        n = int(np.count_nonzero(self.flagged))
        if n == 0:
            return None
        parts = []
        k = int(np.count_nonzero(self.outside_cone))
        if k:
            finite = np.isfinite(self.sphere_angle_max)
            tm = float(np.nanmax(self.sphere_angle_max)) if finite.any() else math.nan
            open_ = int(np.count_nonzero(~finite))
            text = f"{k} outside the {math.degrees(self.theta0):.4g} deg sphere cone"
            if finite.any():
                text += f" (up to {math.degrees(tm):.4g} deg)"
            if open_:
                text += f", of them {open_} where a loop does not close"
            parts.append(text)
        k = int(np.count_nonzero(self.outside_limits))
        if k:
            parts.append(f"{k} outside the joint limits")
        k = int(np.count_nonzero(self.near_singularity))
        if k:
            parts.append(
                f"{k} near a singularity (cond A or cond B >= {1 / SINGULARITY_RCOND:.0e})"
            )
        return (
            f"warning: {n} of {self.n_samples} {what} are outside the real-joint workspace or "
            f"near a singularity: {'; '.join(parts)}" + (f" ({where})" if where else "")
        )


class IgmSolution(NamedTuple):
    """Inverse geometric model of poses (leading shape S).

    Attributes:
        q: actuated values (S, n) [rad or m]; NaN where the loops do not close.
        configuration: Pinocchio configurations (S, nq); NaN where the loops do not close.
        closed: the loops close (limits and cones not checked) (S,).
        valid: closed, inside the joint limits and inside the sphere cones (real joints) (S,).
        sphere_angle: angles of the spherical closures that declare a cone (S, k) [rad].
        valid_ideal: closed and inside the joint limits (ideal spherical joints: no cone
            test) (S,).
    """

    q: FloatArray
    configuration: FloatArray
    closed: BoolArray
    valid: BoolArray
    sphere_angle: FloatArray
    valid_ideal: BoolArray


class DgmSolution(NamedTuple):
    """Direct geometric model of actuated values (leading shape S).

    Attributes:
        x: main coordinates (S, m); NaN where not converged.
        configuration: Pinocchio configurations (S, nq); NaN where not converged.
        converged: the loops close at ``x`` on the home assembly branch (S,).
    """

    x: FloatArray
    configuration: FloatArray
    converged: BoolArray


class Matrices(NamedTuple):
    """``A ẋ = B q̇`` at poses: A (S, r, m), B (S, r, n); NaN where the loops do not close."""

    A: FloatArray
    B: FloatArray


class StaticsSolution(NamedTuple):
    """Holding efforts at poses (leading shape S).

    Attributes:
        tau: actuated efforts (S, n) [N·m or N] balancing gravity and the wrench.
        valid: the pose is in the real-joint workspace (S,); efforts outside are still
            computed where the loops close, and NaN where they do not.
        flags: the :class:`SampleFlags` of the poses (flattened).
        twist_map: task-frame twist ``(ṗ, ω)`` (base axes, at the task-frame origin) per
            actuated rate, (S, 6, n); NaN where the loops do not close; None without a task
            frame. Efforts are linear in the wrench: ``τ(w) = τ(0) − Tᵀ w``.
        detail: the implementation's own result, with ``summary(k)`` (a JSON-ready dict of
            pose ``k``) and ``tau`` over the closed poses in order (e.g. the 3-RRS reactions
            V, H and joint loads); None where no pose closes.
    """

    tau: FloatArray
    valid: BoolArray
    flags: SampleFlags
    twist_map: FloatArray | None = None
    detail: Any = None

    @property
    def closed(self) -> BoolArray:
        """The loops close at the pose (efforts computed) (S,)."""
        return np.asarray(np.all(np.isfinite(self.tau), axis=-1))


@dataclass(frozen=True, eq=False)
class MotionDynamics:
    """Efforts along a sampled motion of the main coordinates (N samples).

    Attributes:
        t: times (N,) [s]; x, xd, xdd: main coordinates and derivatives (N, m).
        q, qd, qdd: actuated values and derivatives (N, n).
        Q: frictionless actuated efforts (N, n) [N·m or N]; Qf: friction part; Qm = Q + Qf.
        flags: per-sample :class:`SampleFlags`.
        with_friction: friction applied (False also when the mechanism declares none).
        friction_epsilon: the Coulomb smoothing velocity used [rad/s] (None without friction).
        closure_force: force (and moment, 6d closures) of each closure's second body on its
            first (``frame_b`` on ``frame_a``) at the closure point, base axes (a masked
            closure: its kept components, ``frame_a`` axes) (N, rows) [N, N·m].
        detail: the implementation's own result (more columns, e.g. the 3-RRS reactions
            V, H, or a loaded chain's closure forces), for the CSV writers.
    """

    t: FloatArray
    x: FloatArray
    xd: FloatArray
    xdd: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    Q: FloatArray
    Qf: FloatArray
    Qm: FloatArray
    flags: SampleFlags
    with_friction: bool
    friction_epsilon: float | None = None
    closure_force: FloatArray | None = None
    detail: Any = field(default=None, repr=False)

    def power(self) -> FloatArray:
        """Motor power ``Σ Q_m q̇`` (N,) [W]."""
        return np.sum(self.Qm * self.qd, axis=-1)


class Mechanism(ABC):
    """A closed-chain mechanism with ``n`` actuated joints and ``m`` main coordinates.

    Attributes:
        name: a short label for titles and outputs.
        chain: the loaded closed chain (the generic engine's model).
    """

    name: str
    chain: ClosedChainModel

    # ------------------------------------------------------------------ description
    @property
    def actuated(self) -> tuple[str, ...]:
        """Names of the actuated joints (the loop file's ``name_mot``)."""
        return tuple(self.chain.spec.actuated)

    @property
    def coordinates(self) -> tuple[str, ...]:
        """Names of the main coordinates (the loop file's ``main_coordinates``)."""
        return tuple(self.chain.spec.main_coordinates)

    @property
    def n_actuated(self) -> int:
        """Number of actuated joints ``n``."""
        return len(self.actuated)

    @property
    def n_coordinates(self) -> int:
        """Number of main coordinates ``m``."""
        return len(self.coordinates)

    @property
    def angular_coordinates(self) -> tuple[bool, ...]:
        """Per main coordinate: an angle [rad] (True) or a length [m] (False)."""
        model = self.chain.model
        out = []
        for c in self.coordinates:
            if c in ANGULAR_COORDINATES:
                out.append(True)
            elif c in ("X", "Y", "Z"):
                out.append(False)
            else:  # a 1-dof joint named as a coordinate
                short = model.joints[model.getJointId(c)].shortname()
                out.append(short.startswith("JointModelR"))
        return tuple(out)

    @property
    def prismatic_actuators(self) -> tuple[bool, ...]:
        """Per actuated joint: prismatic (effort in N, value in m) or revolute (N·m, rad)."""
        model = self.chain.model
        out = []
        for name in self.actuated:
            short = model.joints[model.getJointId(name)].shortname()
            out.append(short.startswith("JointModelP"))
        return tuple(out)

    @property
    def effort_units(self) -> tuple[str, ...]:
        """Unit of each actuated effort: ``"N"`` (prismatic) or ``"N·m"`` (revolute)."""
        return tuple("N" if p else "N·m" for p in self.prismatic_actuators)

    @property
    def has_task_frame(self) -> bool:
        """The loop file names an end-effector frame found in the model."""
        return bool(self.chain.end_effector_frame >= 0)

    @property
    def can_point(self) -> bool:
        """The main coordinates include ``alpha`` and ``beta``: the task frame's z axis
        (a boresight, SPEC §3: ``[R] = Rx(α) Ry(β) Rz(γ)``) can be aimed."""
        return "alpha" in self.coordinates and "beta" in self.coordinates

    @property
    def sphere_cone(self) -> float:
        """Half-angle of the sphere cones [rad] (inf when none is declared)."""
        return math.inf

    @property
    def paper_law_placement(self) -> tuple[float, float] | None:
        """``(Z [m], tilt amplitude [rad])`` at which the paper's motion laws run on this
        mechanism, when it declares one (None: placed around home by the analyses)."""
        return None

    @property
    def gravity(self) -> FloatArray:
        """Gravity in the base frame [m/s²]."""
        return np.array(self.chain.model.gravity.linear, dtype=float)

    @property
    def has_friction(self) -> bool:
        """Joint friction is declared for this mechanism."""
        return self.friction is not None

    @property
    def friction(self) -> Any:
        """The declared joint friction data (SPEC §6's form), or None."""
        return None

    @property
    def closed_form(self) -> bool:
        """The geometric methods (IGM, matrices, flags) are vectorised closed forms, so a
        whole grid of poses at once is cheap; the generic engine solves pose by pose, each
        warm-started from the previous one (a scan then continues from neighbours)."""
        return False

    @abstractmethod
    def home(self) -> FloatArray:
        """Main coordinates of the home configuration (m,)."""

    def working_pose(self) -> FloatArray:
        """Main coordinates of the default working pose of the pointing applications (``sun``,
        ``satellite``: the height they track at); the home configuration unless the family
        states another (m,)."""
        return self.home()

    def coordinate_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of each main coordinate for scans, (m,) each [rad or m].

        Angles: ±π/2; lengths: home ± the chain's length scale (a family with closed forms
        states its own, e.g. the 3-RRS's ``[Z_min, Z_max]`` of the paper).
        """
        home = self.home()
        ell = float(self.chain.length_scale)
        span = np.where(self.angular_coordinates, 0.5 * math.pi, ell)
        lo = np.where(self.angular_coordinates, -span, home - span)
        hi = np.where(self.angular_coordinates, span, home + span)
        return lo.astype(float), hi.astype(float)

    # ------------------------------------------------------------------ geometry
    @abstractmethod
    def igm(self, x: ArrayLike) -> IgmSolution:
        """Inverse geometric model of poses ``x`` (S, m)."""

    def reachable(self, x: ArrayLike, ideal: bool = False) -> BoolArray:
        """Poses ``x`` (S, m) in the workspace: the loops close within the joint limits and,
        unless ``ideal``, within the sphere cones (S,).

        The default is :attr:`IgmSolution.valid` (a chain without declared cones has the same
        answer either way); a family with cones overrides it for ``ideal``.
        """
        return np.asarray(self.igm(x).valid, dtype=bool)

    @abstractmethod
    def dgm(self, q: ArrayLike) -> DgmSolution:
        """Direct geometric model of actuated values ``q`` (S, n), home assembly branch."""

    def dgm_near(self, x: ArrayLike, q: ArrayLike) -> DgmSolution:
        """DGM of actuated values ``q`` (S, n) on the assembly branch of the nearby poses
        ``x`` (S, m), e.g. for small perturbations of ``q`` (default: :meth:`dgm`, whose
        branch is the home one; a loaded chain starts Newton from the configuration of ``x``)."""
        return self.dgm(q)

    @abstractmethod
    def matrices(self, x: ArrayLike) -> Matrices:
        """``A`` and ``B`` of ``A ẋ = B q̇`` at poses ``x`` (S, m)."""

    @abstractmethod
    def flags(self, x: ArrayLike) -> SampleFlags:
        """Workspace and conditioning flags of poses ``x`` (N, m)."""

    def flags_and_matrices(self, x: ArrayLike) -> tuple[SampleFlags, Matrices]:
        """:meth:`flags` and :meth:`matrices` of poses ``x`` (N, m), for a caller that needs
        both (a closed form computes them in one pass)."""
        return self.flags(x), self.matrices(x)

    @abstractmethod
    def task_pose(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Task-frame origin (S, 3) [m] and rotation (S, 3, 3) at poses ``x`` (S, m)."""

    @abstractmethod
    def actuated_motion(
        self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Actuated values, rates and accelerations ``(q, q̇, q̈)`` (N, n) of a motion of the
        main coordinates (N, m); NaN where the loops do not close."""

    # ------------------------------------------------------------------ dynamics
    @abstractmethod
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
        """Actuated efforts (with the declared friction) along a motion ``x(t)`` (N, m).

        Args:
            epsilon: Coulomb smoothing velocity [rad/s] (SPEC §6; None: the mechanism's
                default for the paper's laws).
            flags: the :meth:`flags` of ``x`` when the caller has them (returned as
                :attr:`MotionDynamics.flags`, not computed again); None: computed here.
        """

    @abstractmethod
    def with_gravity(self, gravity: ArrayLike) -> Mechanism:
        """The same mechanism under another base-frame gravity [m/s²] (another mount); the
        model of this one is not written to."""

    @abstractmethod
    def statics(
        self,
        x: ArrayLike,
        wrench: ArrayLike | None = None,
        gravity: ArrayLike | None = None,
        joint_loads: bool = False,
    ) -> StaticsSolution:
        """Holding efforts at poses ``x`` (S, m) under gravity and a wrench.

        Args:
            wrench: ``(F, M)`` (S, 6) or (6,) applied at the task-frame origin, base axes
                [N, N·m] (None: none).
            gravity: base-frame gravity [m/s²] (None: the mechanism's own).
            joint_loads: also the implementation's joint loads in ``detail`` (slower).
        """

    def length_variants(self, deltas: Mapping[str, float]) -> list[tuple[str, Mechanism]]:
        """Mechanisms whose named lengths deviate by ``deltas``, one at a time, for a
        tolerance study (:func:`rrs_pin.analysis.stiffness.pointing_budget`).

        Args:
            deltas: deviation per role [m]: ``crank_length``, ``rod_length``,
                ``base_radius``, ``platform_radius``.

        Returns:
            ``(label, mechanism)`` pairs; empty for a loaded chain, which declares no length
            parameters (a family's accelerator answers from its design).
        """
        return []

    def actuated_link_lengths(self) -> FloatArray:
        """Length of the link each actuated joint moves: the distance from the joint to the
        next joint on that link (n,) [m] (the crank length ``L`` of the 3-RRS); NaN when the
        link carries no further joint."""
        model = self.chain.model
        out = np.full(self.n_actuated, np.nan)
        for i, name in enumerate(self.actuated):
            jid = model.getJointId(name)
            kids = [k for k in range(1, model.njoints) if model.parents[k] == jid]
            if kids:
                out[i] = min(
                    float(np.linalg.norm(model.jointPlacements[k].translation)) for k in kids
                )
        return out

    # ------------------------------------------------------------------ helpers
    def joint_index(self, name: str) -> tuple[int, int]:
        """``(idx_q, idx_v)`` of a named joint of :attr:`chain`."""
        model = self.chain.model
        if not model.existJointName(name):
            raise ValueError(f"{self.name} has no joint {name!r}")
        j = model.joints[model.getJointId(name)]
        return int(j.idx_q), int(j.idx_v)

    def coordinates_array(self, x: ArrayLike) -> FloatArray:
        """``x`` as a float array whose last axis has the ``m`` main coordinates.

        Raises:
            ValueError: the last axis is not of length ``m`` or a value is not finite.
        """
        arr = np.asarray(x, dtype=float)
        if arr.ndim == 0 or arr.shape[-1] != self.n_coordinates:
            raise ValueError(
                f"{self.name} has {self.n_coordinates} main coordinates "
                f"{list(self.coordinates)}: got an array of shape {arr.shape}"
            )
        return arr

    def actuated_array(self, q: ArrayLike) -> FloatArray:
        """``q`` as a float array whose last axis has the ``n`` actuated values."""
        arr = np.asarray(q, dtype=float)
        if arr.ndim == 0 or arr.shape[-1] != self.n_actuated:
            raise ValueError(
                f"{self.name} has {self.n_actuated} actuated joints {list(self.actuated)}: "
                f"got an array of shape {arr.shape}"
            )
        return arr

    def pose_from(self, **values: float) -> FloatArray:
        """Main coordinates from named values; unnamed ones take their home value."""
        x = self.home().copy()
        for k, v in values.items():
            if k not in self.coordinates:
                raise ValueError(f"{self.name} has no main coordinate {k!r}")
            x[self.coordinates.index(k)] = float(v)
        return x
