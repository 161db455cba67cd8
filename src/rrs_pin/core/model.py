"""The immutable model of a closed chain: a Pinocchio tree, its closures and what the loop
file adds (actuation, task frame and main coordinates, limits, sphere cones, friction).

:class:`ChainModel` is built once (:func:`build_model`, or the loaders
:func:`~rrs_pin.core.load_urdf.load_urdf` and :func:`~rrs_pin.core.load_mjcf.load_mjcf`) and
never written to: its numpy arrays are read-only, and whatever an algorithm computes lives in
a :class:`~rrs_pin.core.data.ClosedChainData` that the caller owns (Pinocchio's
``Model``/``Data`` split). A shared model is therefore safe to share. The quantities of the
home configuration that every later call needs (the assembled home ``q``, the orientation of
the left null space that fixes the signs of ``det A`` and ``det B``, their home signs, the
characteristic length of the conditioning rule) are computed when the model is built.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.exceptions import ClosureNotConverged, InvalidLoopFile
from rrs_pin.core.loops import POSE_COORDINATES, Cone, FrictionSpec, LoopSpec

__all__ = [
    "ChainModel",
    "FloatArray",
    "JointLimit",
    "as_model",
    "raw_model",
    "readonly",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class JointLimit(NamedTuple):
    """A limited 1-dof joint (robot file ``<limit>``)."""

    name: str
    idx_q: int
    lower: float  # [rad or m]
    upper: float
    revolute: bool


def readonly(a: ArrayLike, dtype: Any = float) -> NDArray[Any]:
    """A read-only copy of ``a``."""
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ChainModel:
    """A Pinocchio tree closed by the loops of a :class:`~rrs_pin.core.loops.LoopSpec`.

    Attributes:
        pinocchio: the open-tree Pinocchio model (never written to by an algorithm).
        spec: the loop file.
        source: where the model came from (path, ``"<string>"``, ``"<design>"``).
        urdf_text: the URDF text (``None`` for an MJCF model).
        constraint_models: one :class:`pinocchio.RigidConstraintModel` per closure (a masked
            closure's is the full ``CONTACT_3D`` or ``CONTACT_6D``: Pinocchio 4 has no masked
            constraint, so its rows are selected by :mod:`rrs_pin.core.closure`).
        closure_frames: ``(frame_a, frame_b)`` ids per closure.
        rows: the rows of each closure in the stacked residual (3 per "3d", 6 per "6d", the
            kept components of a masked closure).
        n_rows: number of closure rows.
        all_3d: every closure is an unmasked point (spherical) closure.
        actuated_q, actuated_v: configuration / velocity indices of the actuated joints.
        passive_v: the other velocity indices.
        coordinates: ``(kind, index)`` per main coordinate: ``("joint", joint_id)`` or
            ``(pose name, index in POSE_COORDINATES)``.
        end_effector_frame: frame id of ``spec.end_effector`` (``-1`` when the task needs no
            frame and the file has none).
        angle_rows: main coordinates that are angles (wrapped in the IGM's task error).
        limits: the limited 1-dof joints.
        length_v: velocity columns that are lengths [m/s] (prismatic, translations).
        home_values: ``(idx_q, values)`` of the loop file's ``home``.
        gravity: gravity in the base frame [m/s²] (the Pinocchio model's).
        cones: one cone (or ``None``) per closure (empty: none declared).
        friction: the joint friction of the loop file (``None``: a frictionless robot).
        q_home: the assembled home configuration (``None`` if it failed: see home_failure).
        home_failure: ``(residual, iterations)`` of a failed home assembly.
        y_ref: the home configuration's left null-space basis (orients ``det A``, ``det B``).
        home_signs: signs of ``det A`` and ``det B`` at home.
        length_scale: characteristic length [m] of the conditioning rule.
        idle_dof: passive freedoms that no actuator drives and the closures leave free
            (rank deficiency of the passive closure block at home: a rod spinning between
            two spherical joints, coaxial closing revolutes); velocities are taken
            orthogonal to them (minimum norm).
        home_moved: ``(joint, from, to)`` of every actuated joint the home assembly had to
            move (the loop file's home did not give it; reported, never silent).
        home_residual: the closure residual of the file's pose (the neutral configuration
            with the loop file's home) before assembly [m, rad]: a CAD pose's gap.
        home_outside_limits: why the home configuration is outside the joint limits ("":
            inside); such a home is kept as the reference pose and reported.
        dropped: what the robot file declares that the model does not keep (an MJCF's
            joint damping, springs, dry friction), one phrase each.
    """

    pinocchio: pin.Model
    spec: LoopSpec
    source: str
    urdf_text: str | None
    constraint_models: tuple[pin.RigidConstraintModel, ...]
    closure_frames: tuple[tuple[int, int], ...]
    rows: tuple[slice, ...]
    n_rows: int
    all_3d: bool
    actuated_q: IntArray
    actuated_v: IntArray
    passive_v: IntArray
    coordinates: tuple[tuple[str, int], ...]
    end_effector_frame: int
    angle_rows: IntArray
    limits: tuple[JointLimit, ...]
    length_v: NDArray[np.bool_]
    home_values: tuple[tuple[int, FloatArray], ...]
    gravity: FloatArray
    cones: tuple[Cone | None, ...]
    friction: FrictionSpec | None
    q_home: FloatArray | None = None
    home_failure: tuple[float, int] | None = None
    y_ref: FloatArray | None = None
    home_signs: tuple[int, int] | None = None
    length_scale: float = 1.0
    idle_dof: int = 0
    home_moved: tuple[tuple[str, float, float], ...] = ()
    home_residual: float = 0.0
    dropped: tuple[str, ...] = ()
    home_outside_limits: str = ""

    @property
    def nq(self) -> int:
        """Configuration size."""
        return int(self.pinocchio.nq)

    @property
    def nv(self) -> int:
        """Velocity size."""
        return int(self.pinocchio.nv)

    @property
    def n_actuated(self) -> int:
        """Number of actuated velocity coordinates."""
        return len(self.actuated_v)

    @property
    def n_coordinates(self) -> int:
        """Number of main coordinates."""
        return len(self.coordinates)

    @property
    def frames_a(self) -> tuple[int, ...]:
        """``frame_a`` id of every closure."""
        return tuple(a for a, _ in self.closure_frames)

    @property
    def frames_b(self) -> tuple[int, ...]:
        """``frame_b`` id of every closure."""
        return tuple(b for _, b in self.closure_frames)

    @property
    def masked(self) -> bool:
        """Some closure keeps only part of its rows (a ``mask``, a ``planar`` closure)."""
        return any(c.mask is not None for c in self.spec.closures)

    @property
    def has_friction(self) -> bool:
        """The loop file declares joint friction (otherwise the robot is frictionless)."""
        return self.friction is not None

    @property
    def needs_frame(self) -> bool:
        """Some main coordinate is a pose coordinate of the end-effector frame."""
        return any(kind != "joint" for kind, _ in self.coordinates)

    def home(self) -> FloatArray:
        """A copy of the assembled home configuration.

        Raises:
            ClosureNotConverged: the home assembly failed when the model was built.
        """
        if self.q_home is None:
            res, it = self.home_failure if self.home_failure is not None else (math.inf, 0)
            raise ClosureNotConverged(res, it, f"closed chain {self.source}")
        return np.array(self.q_home)


def as_model(obj: Any) -> ChainModel:
    """The :class:`ChainModel` of ``obj`` (itself, or the ``chain_model`` of a facade)."""
    if isinstance(obj, ChainModel):
        return obj
    inner = getattr(obj, "chain_model", None)
    if isinstance(inner, ChainModel):
        return inner
    raise TypeError(f"expected a ChainModel (or a ClosedChainModel), got {type(obj).__name__}")


def _rebuild_with_overrides(model: pin.Model, overrides: tuple[tuple[str, str], ...]) -> pin.Model:
    """A copy of ``model`` with some joints replaced (e.g. revolute → spherical)."""
    if not overrides:
        return model
    for name, _ in overrides:
        if not model.existJointName(name):
            raise InvalidLoopFile("joint_name", f"unknown joint {name!r}")
    make: dict[str, Any] = {
        "SPHERICAL": pin.JointModelSpherical,
        "SPHERICAL_ZYX": pin.JointModelSphericalZYX,
        "FREEFLYER": pin.JointModelFreeFlyer,
        "TRANSLATION": pin.JointModelTranslation,
        "PLANAR": pin.JointModelPlanar,
    }
    for axes in ("XY", "XZ", "YX", "YZ", "ZX", "ZY"):
        make["UJOINT_" + axes] = _ujoint(axes)
    fixed = [name for name, kind in overrides if kind == "FIXED"]
    table = {name: kind for name, kind in overrides if kind != "FIXED"}
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    for jid in range(1, model.njoints):
        name = model.names[jid]
        jm = make[table[name]]() if name in table else model.joints[jid]
        if name not in table:
            j = model.joints[jid]
            sl_q = slice(j.idx_q, j.idx_q + j.nq)
            sl_v = slice(j.idx_v, j.idx_v + j.nv)
            kw = dict(
                max_effort=model.effortLimit[sl_v],
                max_velocity=model.velocityLimit[sl_v],
                min_config=model.lowerPositionLimit[sl_q],
                max_config=model.upperPositionLimit[sl_q],
            )
            new_id = new.addJoint(model.parents[jid], jm, model.jointPlacements[jid], name, **kw)
        else:
            new_id = new.addJoint(model.parents[jid], jm, model.jointPlacements[jid], name)
        new.appendBodyToJoint(new_id, model.inertias[jid], pin.SE3.Identity())
        new.addJointFrame(new_id, -1)  # the joint's own frame (a closure may name it)
    for f in model.frames:
        if f.name == "universe" or f.type == pin.FrameType.JOINT:
            continue
        parent_name = model.frames[f.parentFrame].name
        parent = int(new.getFrameId(parent_name)) if new.existFrame(parent_name) else 0
        new.addFrame(
            pin.Frame(f.name, f.parentJoint, parent, f.placement, f.type, f.inertia),
            False,
        )
    if fixed:  # locked at 0: Pinocchio merges the bodies and keeps the frames
        ids = [int(new.getJointId(name)) for name in fixed]
        new = pin.buildReducedModel(new, ids, pin.neutral(new))
    return new


def _ujoint(axes: str) -> Any:
    """A universal joint: rotation about ``axes[0]`` then about ``axes[1]`` (moved axes)."""
    one = {"X": pin.JointModelRX, "Y": pin.JointModelRY, "Z": pin.JointModelRZ}

    def make() -> pin.JointModelComposite:
        jm = pin.JointModelComposite(2)
        jm.addJoint(one[axes[0]]())
        jm.addJoint(one[axes[1]]())
        return jm

    return make


def _limits(model: pin.Model) -> tuple[tuple[JointLimit, ...], NDArray[np.bool_]]:
    """The limited 1-dof joints and the length velocity columns."""
    limits: list[JointLimit] = []
    length_v = np.zeros(model.nv, dtype=bool)
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        short = j.shortname()
        if short == "JointModelFreeFlyer":
            length_v[j.idx_v : j.idx_v + 3] = True
        elif short == "JointModelPlanar":
            length_v[j.idx_v : j.idx_v + 2] = True
        elif short.startswith(("JointModelP", "JointModelTranslation")):
            length_v[j.idx_v : j.idx_v + j.nv] = True
        if j.nq != 1:
            continue  # continuous (cos, sin), spherical, free-flyer: no scalar limit
        lo = float(model.lowerPositionLimit[j.idx_q])
        hi = float(model.upperPositionLimit[j.idx_q])
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi or hi - lo > 1e10:
            continue  # no usable limit (defaults of joints added without one)
        revolute = short.startswith("JointModelR")
        limits.append(JointLimit(str(model.names[jid]), int(j.idx_q), lo, hi, revolute))
    return tuple(limits), length_v


def _joint_task(model: pin.Model, spec: LoopSpec) -> tuple[str, ...]:
    """The actuated joints as main coordinates (a loop file without a task)."""
    for name in spec.actuated:
        if model.existJointName(name) and model.joints[model.getJointId(name)].nv != 1:
            raise InvalidLoopFile(
                "end_effector",
                f"actuated joint {name!r} has several dofs, so the main coordinates cannot "
                "default to the actuated joints: add the loop-file keys end_effector: <frame> "
                "and main_coordinates: [...]",
            )
    return tuple(spec.actuated)


def raw_model(
    model: pin.Model,
    spec: LoopSpec,
    source: str = "<model>",
    urdf_text: str | None = None,
) -> ChainModel:
    """The :class:`ChainModel` of a Pinocchio tree and a loop file, without its home
    quantities (:func:`rrs_pin.core.build.build_model` adds them).

    Args:
        model: the open tree (not modified: joint overrides build a copy; gravity from the
            loop file is set on that copy or on ``model`` itself before anything reads it).
        spec: the loop file.
        source: where it came from (for messages).
        urdf_text: the URDF text, when there is one.

    Raises:
        InvalidLoopFile: a frame, joint or coordinate of the loop file is not in the tree.
    """
    model = _rebuild_with_overrides(model, spec.joint_overrides)
    if spec.gravity is not None:
        model.gravity.linear = np.array(spec.gravity, dtype=float)

    def frame(name: str, key: str) -> int:
        if not model.existFrame(name):
            raise InvalidLoopFile(key, f"unknown frame {name!r}")
        return int(model.getFrameId(name))

    closure_frames = tuple(
        (frame(c.frame_a, "closed_loop"), frame(c.frame_b, "closed_loop")) for c in spec.closures
    )
    rows: list[slice] = []
    k = 0
    for c in spec.closures:
        n = len(c.components)  # a masked closure keeps the rows of its mask
        rows.append(slice(k, k + n))
        k += n
    act_q: list[int] = []
    act_v: list[int] = []
    for name in spec.actuated:
        if not model.existJointName(name):
            raise InvalidLoopFile("name_mot", f"unknown joint {name!r}")
        j = model.joints[model.getJointId(name)]
        act_q += list(range(j.idx_q, j.idx_q + j.nq))
        act_v += list(range(j.idx_v, j.idx_v + j.nv))
    if spec.default_task and not model.existFrame(spec.end_effector):
        spec = dataclasses.replace(spec, main_coordinates=_joint_task(model, spec))
    coords: list[tuple[str, int]] = []
    for name in spec.main_coordinates:
        if name in POSE_COORDINATES:
            coords.append((name, POSE_COORDINATES.index(name)))
        elif model.existJointName(name):
            j = model.joints[model.getJointId(name)]
            if j.nv != 1:
                raise InvalidLoopFile(
                    "main_coordinates", f"joint {name!r} has {j.nv} dofs (need 1)"
                )
            coords.append(("joint", int(model.getJointId(name))))
        else:
            raise InvalidLoopFile(
                "main_coordinates",
                f"{name!r} is neither a pose coordinate {list(POSE_COORDINATES)} nor a joint",
            )
    if any(kind != "joint" for kind, _ in coords):
        if not model.existFrame(spec.end_effector):
            raise InvalidLoopFile(
                "end_effector",
                f"the main coordinates {list(spec.main_coordinates)} are the pose of frame "
                f"{spec.end_effector!r}, which the robot does not have: add the loop-file key "
                "end_effector: <frame>",
            )
        ee = frame(spec.end_effector, "end_effector")
    else:
        ee = int(model.getFrameId(spec.end_effector)) if model.existFrame(spec.end_effector) else -1
    angle_rows = [
        k
        for k, (kind, idx) in enumerate(coords)
        if kind in ("alpha", "beta", "gamma")
        or (kind == "joint" and model.joints[idx].shortname().startswith("JointModelR"))
    ]
    constraint_models = []
    for c, (fa, fb) in zip(spec.closures, closure_frames, strict=True):
        a, b = model.frames[fa], model.frames[fb]
        constraint_models.append(
            pin.RigidConstraintModel(
                pin.ContactType.CONTACT_3D if c.kind == "3d" else pin.ContactType.CONTACT_6D,
                model,
                a.parentJoint,
                a.placement,
                b.parentJoint,
                b.placement,
                pin.ReferenceFrame.LOCAL,
            )
        )
    limits, length_v = _limits(model)
    home_values: list[tuple[int, FloatArray]] = []
    for name, vals in spec.home:
        if not model.existJointName(name):
            raise InvalidLoopFile("home", f"unknown joint {name!r}")
        j = model.joints[model.getJointId(name)]
        if len(vals) != j.nq:
            raise InvalidLoopFile("home", f"joint {name!r} needs {j.nq} values, got {len(vals)}")
        home_values.append((int(j.idx_q), readonly(vals)))
    if spec.friction is not None:
        for name, _ in spec.friction.joints:
            if not model.existJointName(name):
                raise InvalidLoopFile("friction", f"unknown joint {name!r}")
    act_v_arr = readonly(act_v, int)
    return ChainModel(
        pinocchio=model,
        spec=spec,
        source=source,
        urdf_text=urdf_text,
        constraint_models=tuple(constraint_models),
        closure_frames=closure_frames,
        rows=tuple(rows),
        n_rows=k,
        all_3d=all(c.kind == "3d" and c.mask is None for c in spec.closures),
        actuated_q=readonly(act_q, int),
        actuated_v=act_v_arr,
        passive_v=readonly(np.setdiff1d(np.arange(model.nv), act_v_arr), int),
        coordinates=tuple(coords),
        end_effector_frame=ee,
        angle_rows=readonly(angle_rows, int),
        limits=limits,
        length_v=readonly(length_v, bool),
        home_values=tuple(home_values),
        gravity=readonly(model.gravity.linear),
        cones=tuple(spec.cones),
        friction=spec.friction,
    )
