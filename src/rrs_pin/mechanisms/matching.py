"""Is a loaded chain numerically the chain a family's design generates? (the accelerators' gate)

An accelerator (closed forms) may answer for a loaded chain only when the two chains are the
same mechanism: the same joint tree and joint types, the same placements, inertias and joint
limits of every joint, the same closures (frames, kinds, placements), the same actuated
joints, task frame, main coordinates and gravity. :func:`chain_deviation` measures the
largest difference; anything structural that differs makes it ``None``.
"""

from __future__ import annotations

import math

import numpy as np

from rrs_pin.core.chain import ClosedChainModel

__all__ = ["chain_deviation"]


def _limits(chain: ClosedChainModel, j: int) -> tuple[float, float] | None:
    model = chain.model
    jm = model.joints[j]
    if jm.nq != 1:
        return None
    return (
        float(model.lowerPositionLimit[jm.idx_q]),
        float(model.upperPositionLimit[jm.idx_q]),
    )


def _close(a: float, b: float) -> float:
    """|a − b|, with two equal infinities at distance 0 and one infinity at distance inf."""
    if a == b:
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b)


def chain_deviation(chain: ClosedChainModel, ref: ClosedChainModel) -> float | None:
    """Largest numeric difference between two chains, or ``None`` if their structure differs.

    Compared: joint tree, joint types, joint placements, inertias (mass, centre of mass,
    rotational inertia), the position limits of every 1-dof joint, closure kinds and masks,
    frames and placements, actuated joints, task frame, main coordinates and gravity.
    """
    a, b = chain.model, ref.model
    if (a.nq, a.nv, a.njoints) != (b.nq, b.nv, b.njoints):
        return None
    if tuple(chain.spec.main_coordinates) != tuple(ref.spec.main_coordinates):
        return None
    kinds = [(c.kind, c.mask) for c in chain.spec.closures]
    if kinds != [(c.kind, c.mask) for c in ref.spec.closures]:
        return None
    if not np.array_equal(chain.actuated_v, ref.actuated_v):
        return None
    dev = 0.0
    for j in range(1, a.njoints):
        if a.parents[j] != b.parents[j] or a.joints[j].shortname() != b.joints[j].shortname():
            return None
        dev = max(
            dev,
            float(
                np.max(np.abs(a.jointPlacements[j].homogeneous - b.jointPlacements[j].homogeneous))
            ),
        )
        ia, ib = a.inertias[j], b.inertias[j]
        dev = max(
            dev,
            abs(ia.mass - ib.mass),
            float(np.max(np.abs(ia.lever - ib.lever))),
            float(np.max(np.abs(ia.inertia - ib.inertia))),
        )
        la, lb = _limits(chain, j), _limits(ref, j)
        if la is not None and lb is not None:
            dev = max(dev, _close(la[0], lb[0]), _close(la[1], lb[1]))
    for (fa, fb), (ga, gb) in zip(chain.closure_frames, ref.closure_frames, strict=True):
        for f, g in ((fa, ga), (fb, gb)):
            if a.frames[f].parentJoint != b.frames[g].parentJoint:
                return None
            dev = max(
                dev,
                float(
                    np.max(
                        np.abs(
                            a.frames[f].placement.homogeneous - b.frames[g].placement.homogeneous
                        )
                    )
                ),
            )
    if (chain.end_effector_frame >= 0) != (ref.end_effector_frame >= 0):
        return None
    if chain.end_effector_frame >= 0:
        ee_a, ee_b = a.frames[chain.end_effector_frame], b.frames[ref.end_effector_frame]
        if ee_a.parentJoint != ee_b.parentJoint:
            return None
        dev = max(
            dev, float(np.max(np.abs(ee_a.placement.homogeneous - ee_b.placement.homogeneous)))
        )
    dev = max(dev, float(np.max(np.abs(a.gravity.linear - b.gravity.linear))))
    return dev
