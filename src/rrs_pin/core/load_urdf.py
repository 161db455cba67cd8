"""Load a closed chain from a URDF (a tree) and its loop file."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from rrs_pin.core.build import build_model
from rrs_pin.core.exceptions import InvalidLoopFile, InvalidRobot
from rrs_pin.core.inputs import read_input_text
from rrs_pin.core.loops import LoopSpec, closing_frame_pairs, load_loops, with_closures
from rrs_pin.core.model import ChainModel
from rrs_pin.core.validate import build_urdf_model

__all__ = ["is_xml_text", "load_urdf", "resolve_loops", "unlimit_joints", "unlimited_joints"]


def is_xml_text(src: str | os.PathLike[str]) -> bool:
    """``src`` is XML text rather than a path."""
    return isinstance(src, str) and src.lstrip().startswith("<")


def load_urdf(
    urdf: str | os.PathLike[str],
    loops: str | os.PathLike[str] | LoopSpec | None = None,
) -> ChainModel:
    """The :class:`ChainModel` of a URDF (path or XML text) and its loops.

    Args:
        urdf: URDF path, or the XML text itself.
        loops: a :class:`LoopSpec`, a loop-file path or YAML text; default: the file with
            the URDF's stem and ``.yaml`` beside it, else onshape-to-robot's
            ``closing_<name>_1/_2`` frame pairs (then ``name_mot`` must come from a file).

    Raises:
        InvalidRobot: the URDF cannot be read or parsed.
        InvalidLoopFile: the loops are missing or wrong.
    """
    if is_xml_text(urdf):
        text, source, path = str(urdf), "<string>", None
    else:
        path = Path(urdf)
        source = str(path)
        try:
            text = read_input_text(path)
        except OSError as exc:
            raise InvalidRobot(source, exc.strerror or str(exc)) from None
    model = build_urdf_model(text, source)  # validated: rrs_pin.core.validate
    unlimit_joints(model, unlimited_joints(ET.fromstring(text)))
    spec = resolve_loops(model, loops, path)
    return build_model(model, spec, source, text)


def unlimited_joints(root: ET.Element) -> tuple[str, ...]:
    """Revolute and prismatic joints of a URDF whose ``<limit>`` gives no ``lower`` or no
    ``upper`` (or has no ``<limit>``): unlimited, as published robots (Gepetto's,
    onshape-to-robot's) mean them, where Pinocchio's parser reads ``[0, 0]``."""
    out = []
    for j in root.iter("joint"):
        if j.get("type") not in ("revolute", "prismatic"):
            continue
        lim = j.find("limit")
        if lim is None or lim.get("lower") is None or lim.get("upper") is None:
            out.append(str(j.get("name")))
    return tuple(out)


def unlimit_joints(model: pin.Model, names: tuple[str, ...]) -> None:
    """Give the joints ``names`` of a freshly parsed tree no position limits."""
    big = float(np.finfo(float).max)
    for name in names:
        if not model.existJointName(name):
            continue
        j = model.joints[model.getJointId(name)]
        lo = model.lowerPositionLimit.copy()
        hi = model.upperPositionLimit.copy()
        lo[j.idx_q : j.idx_q + j.nq] = -big
        hi[j.idx_q : j.idx_q + j.nq] = big
        model.lowerPositionLimit = lo
        model.upperPositionLimit = hi


def resolve_loops(
    model: pin.Model,
    loops: str | os.PathLike[str] | LoopSpec | None,
    urdf_path: Path | None,
) -> LoopSpec:
    """The loop file of a URDF tree (see :func:`load_urdf`)."""
    spec: LoopSpec | None = None
    if isinstance(loops, LoopSpec):
        spec = loops
    elif loops is not None:
        spec = load_loops(loops)
    elif urdf_path is not None and urdf_path.with_suffix(".yaml").is_file():
        spec = load_loops(urdf_path.with_suffix(".yaml"))
    pairs = closing_frame_pairs(f.name for f in model.frames)
    if spec is not None:
        if not spec.closures and pairs:  # onshape-to-robot: the frames say where
            spec = with_closures(spec, pairs, "the closing_* frame pairs")
        elif spec.closing_types:
            raise InvalidLoopFile(
                "closed_loop",
                "type (or mask) given without closed_loop, and the robot has no closing_* "
                "frame pairs: give closed_loop",
            )
        return spec
    where = f" beside {urdf_path}" if urdf_path is not None else ""
    if pairs:
        raise InvalidLoopFile(
            "name_mot",
            f"found closing_* frame pairs but no loop file{where} to name the actuated joints",
        )
    raise InvalidLoopFile("file", f"no loop file given and none found{where}")
