"""The one place that knows the families: shipped mechanisms, detection, accelerators.

- :func:`shipped`: a family's mechanism of a design (``"3rrs"``, ``"3prs"``, ``"3rsp"``), built
  from the URDF and loop file the design writes (no file of the source tree is needed, so it
  works from a wheel).
- :func:`load`: any robot file (URDF or MJCF, plus its loop file). When the loaded chain is
  numerically the chain a family's design generates (:mod:`rrs_pin.mechanisms.matching`: the
  same tree, placements, inertias, joint limits, closures, actuation, task and gravity) the
  family's closed forms answer; otherwise the generic algorithms
  (:class:`~rrs_pin.mechanisms.generic.ChainMechanism`).
- :func:`from_design`: the mechanism of a family design object.

Nothing outside this module asks which mechanism it holds: analyses and applications take a
:class:`~rrs_pin.mechanisms.interface.Mechanism`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.intervals import IntervalModel
from rrs_pin.mechanisms.generic import ChainMechanism
from rrs_pin.mechanisms.guided.family import Modes, type_a_implicit_rows
from rrs_pin.mechanisms.guided.mechanism import FamilyForms, GuidedMechanism
from rrs_pin.mechanisms.interface import Mechanism
from rrs_pin.mechanisms.matching import chain_deviation
from rrs_pin.mechanisms.prs import geometry as prs_geometry
from rrs_pin.mechanisms.prs import urdf as prs_urdf
from rrs_pin.mechanisms.prs.design import Design as PrsDesign
from rrs_pin.mechanisms.prs.interval import PrsIntervalModel
from rrs_pin.mechanisms.rrs.design import Design as RrsDesign
from rrs_pin.mechanisms.rrs.detect import match_symmetric_rrs
from rrs_pin.mechanisms.rrs.interval import RrsIntervalModel
from rrs_pin.mechanisms.rrs.mechanism import RrsMechanism
from rrs_pin.mechanisms.rsp import geometry as rsp_geometry
from rrs_pin.mechanisms.rsp import urdf as rsp_urdf
from rrs_pin.mechanisms.rsp.design import Design as RspDesign
from rrs_pin.mechanisms.rsp.interval import RspIntervalModel

__all__ = [
    "FAMILIES",
    "Family",
    "MechanismLike",
    "as_mechanism",
    "family",
    "from_design",
    "interval_model",
    "load",
    "shipped",
]

MATCH_TOL = 1e-12
"""Largest numeric difference between a loaded chain and a family's generated chain for the
closed forms to answer (placements [m], inertias, limits, gravity)."""


@dataclass(frozen=True)
class Family:
    """A family of mechanisms with closed forms.

    Attributes:
        name: the CLI name (``--mechanism``).
        design_type: its ``Design`` class (``.paper()`` gives the default design).
        build: design → the accelerated mechanism.
        interval: ``(design, z, ideal, length_tol, offset_tol)`` → its interval model for
            certified sections (:mod:`rrs_pin.analysis.certified`).
    """

    name: str
    design_type: Any
    build: Callable[[Any], Mechanism]
    interval: Callable[..., IntervalModel]


MEANING_TYPE3 = "both at once (architecture singularity)"


def _prs_modes(design: Any, q: Any) -> Modes:
    s = prs_geometry.dgm_solutions(design, q)
    above = np.all(np.sin(s.u) > 0.0, axis=-1)  # the working mode: sphere above slider
    return Modes(np.asarray(s.pose), int(np.count_nonzero(above)))


def _rsp_modes(design: Any, q: Any) -> Modes:
    s = rsp_geometry.dgm_solutions(design, q)
    inside = np.all((s.u >= design.u_min) & (s.u <= design.u_max), axis=-1)
    return Modes(np.asarray(s.pose), int(np.count_nonzero(inside)))


PRS_FORMS = FamilyForms(
    label="3-PRS",
    geometry=prs_geometry,
    urdf_string=prs_urdf.urdf_string,
    loop_string=prs_urdf.loop_string,
    passive_joint="C",
    angle_scale=lambda d: float(d.r),
    key="3prs",
    paper_type="a",
    dgm_method="eq. 8 (Newton, 3 rod angles u_i) then the pose from the three points",
    singularity_meaning={
        "type1": "det B = 0: rod perpendicular to its slider (horizontal, sin u_i = 0): the "
        "slider moves, the sphere does not",
        "type2": "det A = 0: the rods' lines of action no longer hold the platform",
        "type3": MEANING_TYPE3,
    },
    implicit_rows=type_a_implicit_rows,
    modes=_prs_modes,
)
RSP_FORMS = FamilyForms(
    label="3-RSP",
    geometry=rsp_geometry,
    urdf_string=rsp_urdf.urdf_string,
    loop_string=rsp_urdf.loop_string,
    passive_joint="U",
    angle_scale=lambda d: float(d.u_home),
    key="3rsp",
    paper_type="b",
    dgm_method="eq. 8 (Newton, 3 unknowns u_i) then eq. 9 explicit",
    singularity_meaning={
        "type1": "det B = 0: the crank tip moves along its guide (q_i = pi/2 at the level "
        "pose): the crank turns, the platform does not",
        "type2": "det A = 0: with the cranks locked the platform still moves along the guides",
        "type3": MEANING_TYPE3,
    },
    implicit_rows=lambda d, p, q, u: rsp_geometry.implicit_rows(d, p, q, u),
    modes=_rsp_modes,
)


def _prs(design: Any) -> Mechanism:
    return GuidedMechanism(PRS_FORMS, design)


def _rsp(design: Any) -> Mechanism:
    return GuidedMechanism(RSP_FORMS, design)


FAMILIES: dict[str, Family] = {
    "3rrs": Family("3rrs", RrsDesign, lambda d: RrsMechanism(d), RrsIntervalModel),
    "3prs": Family("3prs", PrsDesign, _prs, PrsIntervalModel),
    "3rsp": Family("3rsp", RspDesign, _rsp, RspIntervalModel),
}
"""The families with closed forms, by CLI name."""


def family(name: str, design: Any = None) -> Any:
    """A family's accelerated mechanism with its family methods
    (:class:`~rrs_pin.mechanisms.guided.family.FamilyMethods`), for the family comparison."""
    return shipped(name, design)


def shipped(name: str, design: Any = None) -> Mechanism:
    """A family's mechanism (``"3rrs"``, ``"3prs"``, ``"3rsp"``) of a design (default the
    paper's).

    Raises:
        ValueError: an unknown name, or a design of another family.
    """
    if name not in FAMILIES:
        raise ValueError(f"unknown mechanism {name!r}: use one of {', '.join(FAMILIES)}")
    fam = FAMILIES[name]
    d = fam.design_type.paper() if design is None else design
    if not isinstance(d, fam.design_type):
        raise ValueError(f"a {type(d).__module__} design does not apply to {name}")
    return fam.build(d)


def from_design(design: Any) -> Mechanism:
    """The accelerated mechanism of a family design object."""
    for fam in FAMILIES.values():
        if isinstance(design, fam.design_type):
            return fam.build(design)
    raise ValueError(f"not a family design: {type(design).__name__}")


def interval_model(
    obj: Any,
    z: float,
    ideal: bool = False,
    length_tol: float = 0.0,
    offset_tol: float = 0.0,
) -> IntervalModel:
    """The interval model of a family design, or of an accelerated mechanism's design, at
    ``Z = z`` (for :func:`rrs_pin.analysis.certified.certified_section`).

    Args:
        obj: a family's design, or a mechanism answered by a family's closed forms.
        z: section height [m], > 0.
        ideal: ideal spherical joints (no cone test).
        length_tol: tolerance ± on the lengths (and the prismatic zero offsets) [m].
        offset_tol: tolerance ± on the crank zero offsets [rad].

    Raises:
        ValueError: ``z`` ≤ 0, a bad tolerance, or no family's closed forms (a generic chain).
    """
    if not (isinstance(z, (int, float)) and 0.0 < z < float("inf")):
        raise ValueError(f"z must be in (0, inf) m, got {z!r}")
    design = getattr(obj, "design", None) if isinstance(obj, Mechanism) else obj
    for fam in FAMILIES.values():
        if isinstance(design, fam.design_type):
            return fam.interval(design, float(z), ideal, length_tol, offset_tol)
    if isinstance(obj, Mechanism):
        raise ValueError(
            f"no interval model for {obj.name}: certified sections need the closed forms of a "
            "family (3-RRS, 3-PRS, 3-RSP), and this mechanism is answered by the generic "
            "closed-chain algorithms"
        )
    raise ValueError(f"no interval model for a {type(obj).__name__}: not a family design")


MechanismLike = Mechanism | RrsDesign | PrsDesign | RspDesign
"""What the applications take: a mechanism, or a family design (its accelerated mechanism)."""


def as_mechanism(obj: MechanismLike) -> Mechanism:
    """``obj`` itself when it is a mechanism, else the accelerated mechanism of a family
    design (:func:`from_design`), so that callers holding a design keep working."""
    if isinstance(obj, Mechanism):
        return obj
    return from_design(obj)


def _family_match(chain: ClosedChainModel, rrs_base: RrsDesign | None) -> Mechanism | None:
    """The accelerated mechanism that is numerically ``chain``, if any."""
    match = match_symmetric_rrs(chain, rrs_base, MATCH_TOL)
    if match is not None:
        return RrsMechanism(match.design, match.variant)
    for name in ("3prs", "3rsp"):
        mech = shipped(name)
        dev = chain_deviation(chain, mech.chain)
        if dev is not None and dev <= MATCH_TOL:
            return mech
    return None


def load(
    robot: str | os.PathLike[str],
    loops: str | os.PathLike[str] | None = None,
    generic: bool = False,
    rrs_base: RrsDesign | None = None,
    name: str | None = None,
) -> Mechanism:
    """The mechanism of a robot file: accelerated when it matches a family, else generic.

    Args:
        robot: a URDF or MJCF file (its loop file beside it, or ``loops``).
        loops: the loop file (default: found beside the robot file).
        generic: never use the closed forms.
        rrs_base: the 3-RRS design whose non-geometric data (friction, sphere cone) a
            recognised 3-RRS keeps (default: the paper's).
        name: a label (default: the file's stem).

    Raises:
        InvalidLoopFile, ClosureNotConverged, ...: the file does not load.
    """
    chain = ClosedChainModel.from_file(robot, loops)
    label = name or Path(robot).stem
    if not generic:
        fast = _family_match(chain, rrs_base)
        if fast is not None:
            fast.name = label
            return fast
    base = rrs_base if rrs_base is not None else RrsDesign.paper()
    # the loop file's joint friction when it declares one, else the 3-RRS design's SPEC §6 data
    return ChainMechanism(chain, label, chain.friction if chain.has_friction else base.friction)
