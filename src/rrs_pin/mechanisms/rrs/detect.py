"""Is a loaded closed chain the paper's symmetric 3-RRS? (the gate of the closed-form paths)

A candidate :class:`Design` is read off the loaded model (base radius, crank and rod lengths,
platform radius, masses, inertias, limits, gravity); the chain that design generates is then
compared numerically with the loaded one: joint tree, joint types, placements, inertias,
closure frames, actuated joints, task and gravity. Only when everything agrees (to ``tol``)
may the paper's closed forms stand in for the generic closed-chain algorithms.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.mechanisms.matching import chain_deviation
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.urdf import Variant

__all__ = ["RrsMatch", "match_symmetric_rrs"]


class RrsMatch(NamedTuple):
    """A loaded chain recognised as a symmetric 3-RRS."""

    design: Design
    variant: Variant
    max_deviation: float  # largest difference found against the generated model


def _snap(value: object, ref: object, tol: float = 1e-12) -> object:
    """``ref`` when ``value`` equals it to ``tol`` (round-off of the file), else ``value``."""
    a, b = (
        np.atleast_1d(np.asarray(value, dtype=float)),
        np.atleast_1d(np.asarray(ref, dtype=float)),
    )
    if a.shape == b.shape and float(np.max(np.abs(a - b))) <= tol:
        return ref
    return value


def _candidate(chain: ClosedChainModel, base: Design) -> tuple[Design, Variant] | None:
    model = chain.model
    spec = chain.spec
    if len(spec.closures) != 3 or any(c.kind != "3d" or c.mask for c in spec.closures):
        return None
    if len(spec.actuated) != 3 or tuple(spec.main_coordinates) != ("alpha", "beta", "Z"):
        return None
    cranks = [int(model.getJointId(n)) for n in spec.actuated]
    if any(model.parents[j] != 0 or model.joints[j].nv != 1 for j in cranks):
        return None
    knees = []
    for j in cranks:
        kids = [k for k in range(1, model.njoints) if model.parents[k] == j]
        if len(kids) != 1:
            return None
        knees.append(kids[0])
    ff = model.frames[chain.end_effector_frame].parentJoint
    if model.joints[ff].nv != 6 or model.parents[ff] != 0:
        return None
    try:
        fa, fb = zip(*chain.closure_frames, strict=True)
        tips = [model.frames[f] for f in fa]
        plats = [model.frames[f] for f in fb]
        rr = [float(np.linalg.norm(model.jointPlacements[j].translation[:2])) for j in cranks]
        ll = [float(np.linalg.norm(model.jointPlacements[k].translation)) for k in knees]
        rods = [float(np.linalg.norm(t.placement.translation)) for t in tips]
        rp = [float(np.linalg.norm(p.placement.translation)) for p in plats]
        inert = model.inertias[ff]
        rod_mass = float(model.inertias[knees[0]].mass)
        variant: Variant = "paper" if rod_mass == 0.0 else "full"
        fields = dict(
            R=float(np.mean(rr)),
            L=float(np.mean(ll)),
            l=float(np.mean(rods)),
            r=float(np.mean(rp)),
            q_min=float(model.lowerPositionLimit[model.joints[cranks[0]].idx_q]),
            q_max=float(model.upperPositionLimit[model.joints[cranks[0]].idx_q]),
            platform_mass=float(inert.mass),
            com_height=float(inert.lever[2]),
            platform_inertia=tuple(float(x) for x in np.diag(inert.inertia)),
            crank_mass=float(model.inertias[cranks[0]].mass),
            rod_mass=rod_mass if variant == "full" else base.rod_mass,
            gravity=tuple(float(x) for x in model.gravity.linear),
        )
        design = base.replace(**{k: _snap(v, getattr(base, k)) for k, v in fields.items()})
    except (RrsPinError, ValueError, IndexError):
        return None
    return design, variant


def match_symmetric_rrs(
    chain: ClosedChainModel, base: Design | None = None, tol: float = 1e-12
) -> RrsMatch | None:
    """The design of ``chain`` if it is numerically the symmetric 3-RRS that design generates.

    Args:
        chain: a loaded closed chain.
        base: the design whose non-geometric data (friction, sphere cone) are kept (default:
            the paper's).
        tol: largest accepted difference of a placement, inertia or gravity entry.

    Returns:
        ``None`` when the chain is anything else (then only the generic path applies).
    """
    from rrs_pin.mechanisms.rrs.model import RrsChainModel

    cand = _candidate(chain, base if base is not None else Design.paper())
    if cand is None:
        return None
    design, variant = cand
    ref = RrsChainModel(design, variant)
    lim = [
        (chain.model.lowerPositionLimit[jm.idx_q], chain.model.upperPositionLimit[jm.idx_q])
        for jm in list(chain.model.joints)[1:]
        if jm.nq == 1
    ]
    if any(not (math.isfinite(lo) and math.isfinite(hi)) for lo, hi in lim):
        return None
    dev = chain_deviation(chain, ref)  # every joint's limits included
    if dev is None or not dev <= tol:
        return None
    return RrsMatch(design, variant, dev)
