"""Building a :class:`~rrs_pin.core.model.ChainModel`: the tree and the loop file
(:func:`~rrs_pin.core.model.raw_model`), then the quantities of the home configuration that
every later call needs, computed once with the stage functions: the assembled home ``q``, the
orientation ``Y`` of the left null space that fixes the signs of ``det A`` and ``det B``, their
home signs, and the characteristic length of the conditioning rule.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrs_pin.core import closure, limits, matrices
from rrs_pin.core.data import ClosedChainData, create_data
from rrs_pin.core.exceptions import InvalidLoopFile, JointLimitViolated, RrsPinError
from rrs_pin.core.loops import LoopSpec
from rrs_pin.core.model import ChainModel, FloatArray, raw_model, readonly
from rrs_pin.core.task import task_jacobian

__all__ = ["build_model", "closure_tolerance", "idle_freedoms", "with_home"]


def build_model(
    model: pin.Model,
    spec: LoopSpec,
    source: str = "<model>",
    urdf_text: str | None = None,
    home: ArrayLike | None = None,
) -> ChainModel:
    """The :class:`~rrs_pin.core.model.ChainModel` of a Pinocchio tree and a loop file.

    Args:
        model: the open tree (joint overrides build a copy; the loop file's gravity is set
            on the tree used).
        spec: the loop file.
        source: where it came from (for messages).
        urdf_text: the URDF text, when there is one.
        home: the closed home configuration when the caller knows it (a closed form);
            default: the loop file's ``home`` closed by Newton steps (passive joints first,
            then every joint). A failed assembly is kept and raised by ``model.home()``.

    Raises:
        InvalidLoopFile: a frame, joint or coordinate of the loop file is not in the tree.
    """
    return with_home(raw_model(model, spec, source, urdf_text), home)


def with_home(raw: ChainModel, home: ArrayLike | None) -> ChainModel:
    """``raw`` with the quantities of its home configuration (see the module)."""
    data = create_data(raw)
    moved: tuple[tuple[str, float, float], ...] = ()
    published = 0.0
    if home is not None:
        q_home = np.array(home, dtype=float)
    else:
        q0 = closure.neutral(raw)
        r0 = closure.closure_residual(raw, data, q0)
        published = float(np.max(np.abs(r0))) if r0.size else 0.0
        tol = closure_tolerance(raw, data, q0)
        res = closure.close_loops(raw, data, q0, tol=tol, raise_on_failure=False)
        if not res.converged:
            res = closure.newton(raw, data, q0, None, tol, 100, False)
            if not res.converged:
                return dataclasses.replace(
                    raw, home_failure=(res.residual, res.iterations), home_residual=published
                )
            moved = _moved_actuators(raw, q0, res.q)
        q_home = res.q
    outside = ""
    try:
        q_home = limits.check_joint_limits(raw, q_home)
    except JointLimitViolated as exc:  # kept (a reference pose), and reported
        outside = str(exc)
    model = dataclasses.replace(
        raw,
        q_home=readonly(q_home),
        home_moved=moved,
        home_residual=published,
        home_outside_limits=outside,
    )
    model = dataclasses.replace(
        model,
        length_scale=matrices.home_length_scale(model, data),
        idle_dof=idle_freedoms(model, data, q_home),
    )
    try:
        km, y_ref = matrices.matrices_and_basis(model, data, q_home, None)
    except (RrsPinError, np.linalg.LinAlgError, ValueError):
        return model  # computed (and raised) where it is needed
    model = dataclasses.replace(model, y_ref=readonly(y_ref))
    # The signs at home: kinematic_matrices at q_home would orient Y by y_ref, which is this
    # Y itself (orthonormal rows: the projection and re-orthonormalisation return it), so
    # these matrices are its matrices and are not computed twice.
    signs = (matrices.det_sign(km.A), matrices.det_sign(km.B))
    return dataclasses.replace(model, home_signs=signs)


def closure_tolerance(model: ChainModel, data: ClosedChainData, q: FloatArray) -> float:
    """The home assembly's closure tolerance [m]: 1e-13 relative to the model's size (the
    largest distance of a closure frame from the base at ``q``, at least 1 m)."""
    closure.update(model, data, q)
    pts = [data.data.oMf[f].translation for pair in model.closure_frames for f in pair]
    size = max([1.0, *(float(np.linalg.norm(p)) for p in pts)])
    return 1e-13 * size


def _moved_actuators(
    model: ChainModel, q0: FloatArray, q: FloatArray
) -> tuple[tuple[str, float, float], ...]:
    """Actuated 1-dof joints the assembly moved: ``(name, from, to)``.

    Raises:
        InvalidLoopFile: the loop file's ``home`` gives that joint's value (it is kept).
    """
    pm = model.pinocchio
    given = {name for name, _ in model.spec.home}
    out = []
    for name in model.spec.actuated:
        j = pm.joints[pm.getJointId(name)]
        a, b = q0[j.idx_q : j.idx_q + j.nq], q[j.idx_q : j.idx_q + j.nq]
        if float(np.max(np.abs(a - b))) <= 1e-9:
            continue
        if name in given:
            raise InvalidLoopFile(
                "home",
                f"the loops close only by moving actuated joint {name!r} away from its home "
                f"value {list(map(float, a))} (to {list(map(float, b))}): give the passive "
                "joints home values that close with it",
            )
        out.append((name, float(a[0]), float(b[0])))
    return tuple(out)


def idle_freedoms(model: ChainModel, data: ClosedChainData, q: FloatArray) -> int:
    """Passive freedoms left free by the closures with the actuators locked, that move
    neither the actuated joints nor the main coordinates (the rank deficiency of the passive
    closure block, ``J_p``, at ``q`` whose null directions ``T`` does not see)."""
    closure.update(model, data, q)
    jac = closure.jacobian(model, data)
    j_p = jac[:, model.passive_v]
    if j_p.shape[1] == 0:
        return 0
    if j_p.shape[0] == 0:
        return 0  # an open tree: nothing closes, nothing is idle (refused where it matters)
    _, s, vt = np.linalg.svd(j_p)
    r = int(np.sum(s > closure.rank_tolerance(s)))
    null = vt[r:].T  # passive directions the closures leave free
    if null.shape[1] == 0:
        return 0
    t = task_jacobian(model, data, q)[:, model.passive_v]
    seen = np.linalg.svd(t @ null, compute_uv=False) if t.size else np.zeros(0)
    s_t = np.asarray(np.linalg.svd(t, compute_uv=False), dtype=float) if t.size else None
    tol = closure.rank_tolerance(s_t) if s_t is not None else 0.0
    return int(null.shape[1] - np.sum(seen > tol))
