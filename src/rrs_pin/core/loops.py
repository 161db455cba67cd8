"""Loop files: which frames close which loops, which joints are actuated, what the task is.

The format is the Extended-URDF YAML of Gepetto's example-parallel-robots
(``robots/*/robot.yaml``)::

    closed_loop: [[rod1_tip, platform_A1], [rod2_tip, platform_A2]]
    type: ['3d', '3d']            # one per loop: '3d' (point contact), '6d' (weld), 'planar'
    mask: [null, [x, z]]          # optional: the components a closure constrains
    name_mot: [B1, B2]            # actuated joints
    joint_name: [knee1]           # optional joint overrides ...
    joint_type: [SPHERICAL]       # ... one type per name (JOINT_TYPES: UJOINT_XY, FIXED, ...)

plus keys of rrs-pin: ``end_effector`` (frame of the task, default ``platform``),
``main_coordinates`` (default ``[alpha, beta, Z]``: SPEC's pose convention
``Rx(alpha) Ry(beta) Rz(gamma)`` and the position of the end-effector frame; the name of a
one-degree-of-freedom joint is a coordinate too, e.g. a four-bar's rocker angle) and ``home``
(joint values of a configuration near the assembly branch to start from: ``{joint: value}``
or ``{joint: [values...]}`` for a multi-dof joint, Pinocchio's ``q`` layout) and ``gravity``
(``[gx, gy, gz]`` in the base frame [m/s²], since a URDF does not say how it is mounted).

Two keys hold what a URDF cannot:

- ``cones``: one entry per ``closed_loop`` (``null`` for none), the admissible cone of a
  spherical closure: ``{axis_a: [x, y, z], axis_b: [x, y, z], half_angle: θ0}``, the axis in
  the axes of ``frame_a`` and of ``frame_b``; the joint is "real" while the angle between the
  two axes (both in base axes) is at most ``θ0`` [rad] (the paper's 45° sphere-cone check,
  SPEC §4).
- ``friction``: SPEC §6's law ``M_f = −(c w + μ_j (d/2) F w/√(|w|² + ε²))``,
  ``μ_j = (μ + 2s/d)/√(1 + μ²)``, per joint and per closure::

      friction:
        eps: 0.0001                      # [rad/s] (or m/s for a slider)
        joints: {B1: {c: 0.04, mu: 0.2, s: 0.0005, d: 0.012}}
        closures: [{c: 0.02, mu: 0.2, s: 0.0005, d: 0.016}]   # one per closed_loop (or null)

  A joint without ``d`` is a slider: ``f = −(c w + μ F w/√(w² + ε²))``. An entry may set its
  own ``eps``. A loop file without ``friction`` declares a frictionless robot.

Masked closures (``mask``, and the ``planar`` type): Pinocchio's ``RigidConstraintModel`` has
``CONTACT_3D`` and ``CONTACT_6D`` only, so a closure that constrains fewer components (a planar
linkage, whose out-of-plane rows are redundant) keeps a subset of the rows, chosen by rrs-pin.
A masked closure is written in the axes of its ``frame_a`` (Pinocchio's ``LOCAL`` convention for
the first frame of a ``RigidConstraintModel``): the residual is ``R_aᵀ (p_a − p_b)`` and
``log3(R_bᵀ R_a)``, and the components are named ``x, y, z`` (translations) and ``rx, ry, rz``
(rotations) of those axes. ``planar`` is a ``6d`` closure keeping ``x, y, rz``: the weld of a
planar mechanism whose plane is the ``x``-``y`` plane of ``frame_a``. A mask that keeps every
component is no mask (the closure stays in base axes).

Loops can also be read from an MJCF file (``<equality>``, see
:meth:`rrs_pin.core.chain.ClosedChainModel.from_mjcf`) or, when the loop file lists no
``closed_loop``, from onshape-to-robot's ``closing_<name>_1`` / ``closing_<name>_2`` frame
pairs of the URDF (the loop file then only names the actuated joints and the task).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from rrs_pin.core.exceptions import InvalidLoopFile
from rrs_pin.core.inputs import read_input_text

__all__ = [
    "MASK_COMPONENTS",
    "PLANAR_MASK",
    "POSE_COORDINATES",
    "Closure",
    "Cone",
    "FrictionSpec",
    "JointFriction",
    "LoopSpec",
    "closing_frame_pairs",
    "dump_loops",
    "load_loops",
    "parse_loops",
    "read_loops_document",
    "with_closures",
]

POSE_COORDINATES = ("alpha", "beta", "gamma", "X", "Y", "Z")
JOINT_TYPES = (
    "SPHERICAL",
    "SPHERICAL_ZYX",
    "FREEFLYER",
    "TRANSLATION",
    "PLANAR",
    "FIXED",
    "UJOINT_XY",
    "UJOINT_XZ",
    "UJOINT_YX",
    "UJOINT_YZ",
    "UJOINT_ZX",
    "UJOINT_ZY",
)
"""Joint overrides of the loop file (Gepetto's ``joint_type``): ``UJOINT_AB`` is a universal
joint, a rotation about the joint frame's axis A then about the (moved) axis B; ``FIXED``
locks the joint at 0 (its bodies are merged, its frames kept)."""

ClosureKind = Literal["3d", "6d"]

MASK_COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")
"""The components of a closure a ``mask`` names: translations along and rotations about the
axes of the closure's ``frame_a``."""
PLANAR_MASK = ("x", "y", "rz")
"""The components of a ``planar`` closure: a weld in the ``x``-``y`` plane of ``frame_a``."""
CLOSURE_TYPES = ("3d", "6d", "planar")


@dataclass(frozen=True)
class Closure:
    """One loop closure between two frames of the tree.

    Attributes:
        frame_a, frame_b: frame names; the closure makes their origins coincide ("3d") or
            their placements coincide ("6d").
        kind: ``"3d"`` or ``"6d"``.
        mask: the components kept (names from :data:`MASK_COMPONENTS`, in that order), in the
            axes of ``frame_a``; ``None``: all of them, in base axes (an unmasked closure).
            A mask that keeps every component is stored as ``None``.
    """

    frame_a: str
    frame_b: str
    kind: ClosureKind = "3d"
    mask: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("3d", "6d"):
            raise InvalidLoopFile("type", f"{self.kind!r} is not '3d' or '6d'")
        if self.mask is None:
            return
        where = f"closure {self.frame_a}/{self.frame_b}" if self.frame_a else "a closing_* closure"
        names = list(self.mask)
        for n in names:
            if n not in MASK_COMPONENTS:
                raise InvalidLoopFile(
                    "mask", f"{where}: {n!r} is not one of {', '.join(MASK_COMPONENTS)}"
                )
        if len(set(names)) != len(names):
            raise InvalidLoopFile("mask", f"{where}: a component is listed twice")
        if self.kind == "3d" and any(n.startswith("r") for n in names):
            rot = [n for n in names if n.startswith("r")]
            raise InvalidLoopFile(
                "mask",
                f"{where}: {', '.join(rot)} asks for a rotation, but a '3d' closure constrains "
                "translations only (x, y, z); use a '6d' closure",
            )
        if not names:
            raise InvalidLoopFile("mask", f"{where}: the mask keeps no component")
        kept = tuple(n for n in MASK_COMPONENTS if n in names)
        full = MASK_COMPONENTS[:3] if self.kind == "3d" else MASK_COMPONENTS
        object.__setattr__(self, "mask", None if kept == full else kept)

    @property
    def components(self) -> tuple[str, ...]:
        """The names of the closure's rows: the mask, or every component of its kind."""
        if self.mask is not None:
            return self.mask
        return MASK_COMPONENTS[:3] if self.kind == "3d" else MASK_COMPONENTS

    @property
    def kept(self) -> tuple[int, ...]:
        """The indices of :attr:`components` in :data:`MASK_COMPONENTS` (0-2 translations,
        3-5 rotations)."""
        return tuple(MASK_COMPONENTS.index(n) for n in self.components)

    @property
    def type_name(self) -> str:
        """The loop file's ``type``: ``planar`` for a ``6d`` closure with the planar mask."""
        return "planar" if self.kind == "6d" and self.mask == PLANAR_MASK else self.kind


def _number(key: str, value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidLoopFile(key, f"{what} must be a finite number, got {value!r}")
    return float(value)


def _vector3(key: str, value: Any, what: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise InvalidLoopFile(key, f"{what} must be 3 numbers, got {value!r}")
    x, y, z = (_number(key, v, what) for v in value)
    if not math.sqrt(x * x + y * y + z * z) > 1e-12:
        raise InvalidLoopFile(key, f"{what} must not be zero")
    return (x, y, z)


@dataclass(frozen=True)
class Cone:
    """The admissible cone of a spherical closure (SPEC §4's "real joints").

    Attributes:
        axis_a: the cone axis in the axes of the closure's ``frame_a`` (any length, not 0).
        axis_b: the same axis in the axes of ``frame_b`` (where it points at the cone's centre).
        half_angle: ``θ0`` [rad], ``0 < θ0 ≤ π``: the joint is real while the angle between
            the two axes is at most ``θ0``.
    """

    axis_a: tuple[float, float, float]
    axis_b: tuple[float, float, float]
    half_angle: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "axis_a", _vector3("cones", self.axis_a, "axis_a"))
        object.__setattr__(self, "axis_b", _vector3("cones", self.axis_b, "axis_b"))
        h = _number("cones", self.half_angle, "half_angle")
        if not 0.0 < h <= math.pi:
            raise InvalidLoopFile("cones", f"half_angle must be in (0, pi] rad, got {h!r}")
        object.__setattr__(self, "half_angle", h)


@dataclass(frozen=True)
class JointFriction:
    """Friction of one joint or closure (SPEC §6).

    Attributes:
        c: viscous coefficient [N·m·s/rad] (a slider: [N·s/m]).
        mu: Coulomb coefficient of the contact [-].
        s: rolling-friction arm [m] (``μ_j = (μ + 2s/d)/√(1 + μ²)``).
        d: pin or ball diameter [m]; ``None`` for a slider (Coulomb force ``μ F``).
        eps: smoothing of the Coulomb term at rest for this joint [rad/s or m/s]; ``None``:
            the file's ``eps``.
    """

    c: float
    mu: float = 0.0
    s: float = 0.0
    d: float | None = None
    eps: float | None = None

    def __post_init__(self) -> None:
        for name in ("c", "mu", "s"):
            v = _number("friction", getattr(self, name), name)
            if v < 0.0:
                raise InvalidLoopFile("friction", f"{name} must be >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        for name in ("d", "eps"):
            raw = getattr(self, name)
            if raw is not None:
                v = _number("friction", raw, name)
                if not v > 0.0:
                    raise InvalidLoopFile("friction", f"{name} must be > 0, got {v!r}")
                object.__setattr__(self, name, v)
        if self.d is None and self.s != 0.0:
            raise InvalidLoopFile("friction", "s (rolling arm) needs d (the diameter)")

    @property
    def effective_mu(self) -> float:
        """``(μ + 2s/d)/√(1 + μ²)`` of a pin or ball; ``μ`` of a slider [-]."""
        if self.d is None:
            return self.mu
        return (self.mu + 2.0 * self.s / self.d) / math.sqrt(1.0 + self.mu**2)


@dataclass(frozen=True)
class FrictionSpec:
    """Joint friction of a loop file (see the module).

    Attributes:
        joints: ``(joint_name, JointFriction)`` pairs; joints not listed have no friction.
        closures: one entry (or ``None``) per closure, or empty: no closure friction.
        eps: default smoothing of the Coulomb terms [rad/s or m/s].
    """

    joints: tuple[tuple[str, JointFriction], ...] = ()
    closures: tuple[JointFriction | None, ...] = ()
    eps: float = 1e-4

    def __post_init__(self) -> None:
        eps = _number("friction", self.eps, "eps")
        if not eps > 0.0:
            raise InvalidLoopFile("friction", f"eps must be > 0, got {eps!r}")
        object.__setattr__(self, "eps", eps)
        names = [n for n, _ in self.joints]
        if len(set(names)) != len(names):
            raise InvalidLoopFile("friction", "a joint is listed twice")

    def joint(self, name: str) -> JointFriction | None:
        """The friction of joint ``name`` (``None``: none declared)."""
        for n, jf in self.joints:
            if n == name:
                return jf
        return None


@dataclass(frozen=True)
class LoopSpec:
    """The loop file: closures, actuated joints, task frame and coordinates.

    Attributes:
        closures: the loop closures.
        actuated: names of the actuated joints (YAML ``name_mot``).
        end_effector: frame whose pose the main coordinates describe.
        main_coordinates: names from :data:`POSE_COORDINATES` or names of 1-dof joints.
        joint_overrides: ``(joint_name, joint_type)`` pairs, e.g. ``("C1", "SPHERICAL")``.
        home: ``(joint_name, values)`` pairs of a configuration near the working branch.
        gravity: gravity vector in the base frame [m/s²]; ``None``: Pinocchio's default
            ``(0, 0, −9.81)``.
        cones: one :class:`Cone` (or ``None``) per closure, or empty: no cone declared.
        friction: the joint friction; ``None``: the file declares none (a frictionless robot).
        default_task: the file gives neither ``end_effector`` nor ``main_coordinates``: on a
            robot without a ``platform`` frame the main coordinates are then the actuated
            joints (a task frame is needed only by the commands that use one).
        closing_types: the ``type`` and ``mask`` of a file without ``closed_loop``, one
            closure each (frame names empty), for the closures the robot file brings:
            onshape-to-robot's ``closing_*`` frame pairs, an MJCF's ``<equality>`` elements.
    """

    closures: tuple[Closure, ...]
    actuated: tuple[str, ...]
    end_effector: str = "platform"
    main_coordinates: tuple[str, ...] = ("alpha", "beta", "Z")
    joint_overrides: tuple[tuple[str, str], ...] = ()
    home: tuple[tuple[str, tuple[float, ...]], ...] = ()
    gravity: tuple[float, float, float] | None = None
    cones: tuple[Cone | None, ...] = ()
    friction: FrictionSpec | None = None
    default_task: bool = False
    closing_types: tuple[Closure, ...] = ()

    def __post_init__(self) -> None:
        if len(self.actuated) == 0:
            raise InvalidLoopFile("name_mot", "at least one actuated joint is needed")
        if len(set(self.actuated)) != len(self.actuated):
            raise InvalidLoopFile("name_mot", "an actuated joint is listed twice")
        if len(self.main_coordinates) == 0:
            raise InvalidLoopFile("main_coordinates", "at least one coordinate is needed")
        if len(set(self.main_coordinates)) != len(self.main_coordinates):
            raise InvalidLoopFile("main_coordinates", "a coordinate is listed twice")
        for _, jt in self.joint_overrides:
            if jt not in JOINT_TYPES:
                raise InvalidLoopFile("joint_type", f"{jt!r} is not one of {list(JOINT_TYPES)}")
        if self.cones and len(self.cones) != len(self.closures):
            raise InvalidLoopFile(
                "cones", f"{len(self.cones)} cones for {len(self.closures)} loops: one per loop"
            )
        for c, cone in zip(self.closures, self.cones, strict=False):
            if cone is not None and c.kind != "3d":
                raise InvalidLoopFile("cones", "a cone applies to a '3d' (spherical) closure")
        fc = self.friction.closures if self.friction is not None else ()
        if fc and len(fc) != len(self.closures):
            raise InvalidLoopFile(
                "friction",
                f"{len(fc)} closure frictions for {len(self.closures)} loops: one per loop",
            )


def _str_list(doc: dict[str, Any], key: str, required: bool) -> list[str]:
    if key not in doc or doc[key] is None:
        if required:
            raise InvalidLoopFile(key, "missing")
        return []
    value = doc[key]
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InvalidLoopFile(key, f"must be a list of names, got {value!r}")
    return list(value)


def _parse(doc: Any) -> LoopSpec:
    if not isinstance(doc, dict):
        raise InvalidLoopFile("closed_loop", "the loop file is not a YAML mapping")
    known = {
        "closed_loop",
        "type",
        "name_mot",
        "joint_name",
        "joint_type",
        "end_effector",
        "main_coordinates",
        "home",
        "gravity",
        "cones",
        "friction",
        "mask",
    }
    for key in doc:
        if key not in known:
            raise InvalidLoopFile(str(key), f"unknown key (known: {sorted(known)})")
    loops = doc.get("closed_loop")
    if loops is None:
        loops = []
    if not isinstance(loops, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(n, str) for n in p) for p in loops
    ):
        raise InvalidLoopFile("closed_loop", "must be a list of [frame_a, frame_b] pairs")
    types = _str_list(doc, "type", required=bool(loops))
    for t in types:
        if t.lower() not in CLOSURE_TYPES:
            raise InvalidLoopFile("type", f"{t!r} is not '3d', '6d' or 'planar'")
    masks = _parse_masks(doc.get("mask"))
    if loops and len(types) != len(loops):
        raise InvalidLoopFile(
            "type", f"{len(types)} types for {len(loops)} loops: give one per loop"
        )
    n = len(loops) if loops else max(len(types), len(masks))
    if types and masks and len(masks) != len(types):
        raise InvalidLoopFile(
            "mask", f"{len(masks)} masks for {n} loops: give one per loop (null: no mask)"
        )
    if not types:
        types = ["3d"] * len(masks)  # the closures a robot file brings are points by default
    pairs = loops if loops else [["", ""]] * n
    built = tuple(
        _closure(a, b, t, masks[k] if masks else None)
        for k, ((a, b), t) in enumerate(zip(pairs, types, strict=True))
    )
    closures = built if loops else ()
    actuated = tuple(_str_list(doc, "name_mot", required=True))
    names = _str_list(doc, "joint_name", required=False)
    jtypes = _str_list(doc, "joint_type", required=False)
    if len(names) != len(jtypes):
        raise InvalidLoopFile(
            "joint_type", f"{len(jtypes)} types for {len(names)} joint names: give one per name"
        )
    ee = doc.get("end_effector", "platform")
    if not isinstance(ee, str):
        raise InvalidLoopFile("end_effector", f"must be a frame name, got {ee!r}")
    coords = doc.get("main_coordinates", ["alpha", "beta", "Z"])
    if not isinstance(coords, list) or not all(isinstance(c, str) for c in coords):
        raise InvalidLoopFile("main_coordinates", f"must be a list of names, got {coords!r}")
    home_doc = doc.get("home") or {}
    if not isinstance(home_doc, dict):
        raise InvalidLoopFile("home", "must be a mapping {joint: value or [values]}")
    home: list[tuple[str, tuple[float, ...]]] = []
    for name, val in home_doc.items():
        vals = val if isinstance(val, list) else [val]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
            raise InvalidLoopFile("home", f"joint {name!r}: values must be numbers, got {val!r}")
        home.append((str(name), tuple(float(x) for x in vals)))
    grav = doc.get("gravity")
    if grav is not None and (
        not isinstance(grav, list)
        or len(grav) != 3
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in grav)
    ):
        raise InvalidLoopFile("gravity", f"must be 3 numbers [m/s^2], got {grav!r}")
    return LoopSpec(
        cones=_parse_cones(doc.get("cones")),
        friction=_parse_friction(doc.get("friction")),
        gravity=None if grav is None else (float(grav[0]), float(grav[1]), float(grav[2])),
        closures=closures,
        actuated=actuated,
        end_effector=ee,
        main_coordinates=tuple(coords),
        joint_overrides=tuple(zip(names, (t.upper() for t in jtypes), strict=True)),
        home=tuple(home),
        default_task="end_effector" not in doc and "main_coordinates" not in doc,
        closing_types=() if loops else built,
    )


def _closure(a: str, b: str, type_name: str, mask: Any) -> Closure:
    """The closure of one loop: its ``type`` and its ``mask`` (names or booleans, or None)."""
    t = type_name.lower()
    where = f"closure {a}/{b}" if a else "a closing_* closure"
    if t == "planar":
        if mask is not None:
            raise InvalidLoopFile(
                "mask",
                f"{where}: type 'planar' already sets the mask {list(PLANAR_MASK)}: give null",
            )
        return Closure(a, b, "6d", PLANAR_MASK)
    kind: ClosureKind = "3d" if t == "3d" else "6d"
    if mask is None:
        return Closure(a, b, kind)
    if mask and all(isinstance(m, bool) for m in mask):
        if len(mask) not in (3, 6) or (kind == "6d" and len(mask) != 6):
            n = "3 or 6" if kind == "3d" else "6"
            raise InvalidLoopFile(
                "mask",
                f"{where}: {len(mask)} booleans; a '{kind}' closure takes {n} "
                f"(in the order {', '.join(MASK_COMPONENTS)})",
            )
        mask = [c for c, keep in zip(MASK_COMPONENTS, mask, strict=False) if keep]
    return Closure(a, b, kind, tuple(mask))


def _parse_masks(doc: Any) -> list[list[Any] | None]:
    """The ``mask`` key: one entry per loop, ``null`` or a list of names or of booleans."""
    if doc is None:
        return []
    if not isinstance(doc, list):
        raise InvalidLoopFile("mask", "must be a list with one mask (or null) per loop")
    out: list[list[Any] | None] = []
    for k, item in enumerate(doc):
        if item is None:
            out.append(None)
            continue
        if isinstance(item, str):
            item = [item]
        if not isinstance(item, list) or not (
            all(isinstance(m, str) for m in item) or all(isinstance(m, bool) for m in item)
        ):
            raise InvalidLoopFile(
                "mask",
                f"loop {k + 1}: a mask is a list of names ({', '.join(MASK_COMPONENTS)}) or of "
                f"booleans, got {item!r}",
            )
        out.append(list(item))
    return out


def _mapping(key: str, value: Any, allowed: set[str], what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InvalidLoopFile(key, f"{what} must be a mapping, got {value!r}")
    for k in value:
        if k not in allowed:
            raise InvalidLoopFile(key, f"{what}: unknown key {k!r} (known: {sorted(allowed)})")
    return value


def _parse_cones(doc: Any) -> tuple[Cone | None, ...]:
    if doc is None:
        return ()
    if not isinstance(doc, list):
        raise InvalidLoopFile("cones", "must be a list with one cone (or null) per loop")
    out: list[Cone | None] = []
    for k, item in enumerate(doc):
        if item is None:
            out.append(None)
            continue
        m = _mapping("cones", item, {"axis_a", "axis_b", "half_angle"}, f"cone {k + 1}")
        for req in ("axis_a", "axis_b", "half_angle"):
            if req not in m:
                raise InvalidLoopFile("cones", f"cone {k + 1}: missing {req!r}")
        out.append(Cone(m["axis_a"], m["axis_b"], m["half_angle"]))
    return tuple(out)


def _joint_friction(item: Any, what: str) -> JointFriction:
    m = _mapping("friction", item, {"c", "mu", "s", "d", "eps"}, what)
    if "c" not in m:
        raise InvalidLoopFile("friction", f"{what}: missing 'c' (viscous coefficient)")
    return JointFriction(m["c"], m.get("mu", 0.0), m.get("s", 0.0), m.get("d"), m.get("eps"))


def _parse_friction(doc: Any) -> FrictionSpec | None:
    if doc is None:
        return None
    m = _mapping("friction", doc, {"eps", "joints", "closures"}, "friction")
    joints_doc = m.get("joints") or {}
    if not isinstance(joints_doc, dict):
        raise InvalidLoopFile("friction", "joints must be a mapping {joint: {c, mu, s, d}}")
    joints = tuple(
        (str(name), _joint_friction(item, f"joint {name!r}")) for name, item in joints_doc.items()
    )
    closures_doc = m.get("closures") or []
    if not isinstance(closures_doc, list):
        raise InvalidLoopFile("friction", "closures must be a list, one entry (or null) per loop")
    closures = tuple(
        None if item is None else _joint_friction(item, f"closure {k + 1}")
        for k, item in enumerate(closures_doc)
    )
    return FrictionSpec(joints, closures, m.get("eps", 1e-4))


def load_loops(path_or_text: str | os.PathLike[str]) -> LoopSpec:
    """Read a loop file (a path, or the YAML text itself).

    Raises:
        InvalidLoopFile: the file is missing, not YAML, or a key is wrong (the error names it).
    """
    return parse_loops(read_loops_document(path_or_text))


def parse_loops(doc: Any) -> LoopSpec:
    """The :class:`LoopSpec` of a loop file's YAML document (a mapping).

    Raises:
        InvalidLoopFile: a key is wrong (the error names it).
    """
    return _parse(doc)


def read_loops_document(path_or_text: str | os.PathLike[str]) -> Any:
    """The YAML document of a loop file (a path, or the YAML text itself), unchecked.

    Raises:
        InvalidLoopFile: the file is missing or not YAML.
    """
    text: str
    looks_like_text = isinstance(path_or_text, str) and (
        "\n" in path_or_text or ":" in path_or_text
    )
    if not looks_like_text or ("\n" not in str(path_or_text) and Path(path_or_text).is_file()):
        p = Path(path_or_text)
        try:
            text = read_input_text(p)
        except OSError as exc:
            raise InvalidLoopFile("file", f"cannot read {p}: {exc.strerror or exc}") from None
    else:
        text = str(path_or_text)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InvalidLoopFile("file", f"not valid YAML: {str(exc).splitlines()[0]}") from None


def dump_loops(spec: LoopSpec) -> str:
    """The YAML text of a loop file (flow lists, as in example-parallel-robots)."""

    def flow(items: Iterable[Any]) -> str:
        return "[" + ", ".join(_scalar(x) for x in items) + "]"

    closures = spec.closures or spec.closing_types  # without closed_loop: the types only
    lines = [
        "closed_loop: [" + ", ".join(flow([c.frame_a, c.frame_b]) for c in spec.closures) + "]",
        "type: " + flow(c.type_name for c in closures),
    ]
    if any(c.mask is not None and c.type_name != "planar" for c in closures):
        masks = [
            "null" if c.mask is None or c.type_name == "planar" else flow(c.mask) for c in closures
        ]
        lines.append("mask: [" + ", ".join(masks) + "]")
    lines.append("name_mot: " + flow(spec.actuated))
    if spec.joint_overrides:
        lines.append("joint_name: " + flow(n for n, _ in spec.joint_overrides))
        lines.append("joint_type: " + flow(t for _, t in spec.joint_overrides))
    if not spec.default_task:  # a file without a task stays without one
        lines.append(f"end_effector: {_scalar(spec.end_effector)}")
        lines.append("main_coordinates: " + flow(spec.main_coordinates))
    if spec.gravity is not None:
        lines.append("gravity: " + flow(spec.gravity))
    if spec.cones:
        lines.append("cones:")
        for cone in spec.cones:
            lines.append("  - null" if cone is None else "  - " + _cone_flow(cone))
    if spec.friction is not None:
        fr = spec.friction
        lines.append("friction:")
        lines.append(f"  eps: {fr.eps!r}")
        if fr.joints:
            lines.append("  joints:")
            for name, jf in fr.joints:
                lines.append(f"    {_scalar(name)}: {_friction_flow(jf)}")
        if fr.closures:
            lines.append("  closures:")
            for cf in fr.closures:
                lines.append("    - null" if cf is None else "    - " + _friction_flow(cf))
    if spec.home:
        lines.append("home:")
        for name, vals in spec.home:
            val = repr(vals[0]) if len(vals) == 1 else "[" + ", ".join(map(repr, vals)) + "]"
            lines.append(f"  {_scalar(name)}: {val}")
    return "\n".join(lines) + "\n"


def _cone_flow(cone: Cone) -> str:
    def vec(v: tuple[float, ...]) -> str:
        return "[" + ", ".join(repr(x) for x in v) + "]"

    return (
        f"{{axis_a: {vec(cone.axis_a)}, axis_b: {vec(cone.axis_b)}, "
        f"half_angle: {cone.half_angle!r}}}"
    )


def _friction_flow(jf: JointFriction) -> str:
    parts = [f"c: {jf.c!r}", f"mu: {jf.mu!r}"]
    if jf.s:
        parts.append(f"s: {jf.s!r}")
    if jf.d is not None:
        parts.append(f"d: {jf.d!r}")
    if jf.eps is not None:
        parts.append(f"eps: {jf.eps!r}")
    return "{" + ", ".join(parts) + "}"


def _scalar(x: Any) -> str:
    if isinstance(x, str):
        return "'" + x.replace("'", "''") + "'"
    return repr(x)


def closing_frame_pairs(frame_names: Iterable[str]) -> tuple[Closure, ...]:
    """onshape-to-robot's ``closing_<name>_1`` / ``closing_<name>_2`` pairs as 3-D closures."""
    names = list(frame_names)
    pat = re.compile(r"^closing_(.+)_1$")
    out = []
    for n in names:
        m = pat.match(n)
        if m and f"closing_{m.group(1)}_2" in names:
            out.append(Closure(n, f"closing_{m.group(1)}_2", "3d"))
    return tuple(out)


def with_closures(spec: LoopSpec, closures: tuple[Closure, ...], where: str) -> LoopSpec:
    """``spec`` closed by the closures a robot file brings (``where`` names them), with the
    ``type`` and ``mask`` the file gives without ``closed_loop`` applied in order.

    Raises:
        InvalidLoopFile: the numbers of types (or masks) and of closures differ.
    """
    types = spec.closing_types
    if not types:
        return dataclasses.replace(spec, closures=closures)
    if len(types) != len(closures):
        raise InvalidLoopFile(
            "type" if any(t.mask is None for t in types) else "mask",
            f"{len(types)} types (or masks) without closed_loop for the {len(closures)} "
            f"closures of {where}: give one per closure",
        )
    out = tuple(
        Closure(c.frame_a, c.frame_b, t.kind, t.mask) for c, t in zip(closures, types, strict=True)
    )
    return dataclasses.replace(spec, closures=out, closing_types=())
