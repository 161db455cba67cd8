"""The IGM of many poses at once: the Newton of :func:`rrs_pin.core.closure.newton` run in
lockstep over a batch.

Per pose and per iteration only Pinocchio's ``computeJointJacobians`` (which also places the
joints; it returns a copy of ``data.J``) and the placements of the few joints that carry a
closure or the task frame are read; everything else is numpy over the whole batch: the frame
placements, the closure and task residuals, the LOCAL_WORLD_ALIGNED frame Jacobians
(``v_O + ω × p`` of the world-frame joint Jacobians), the Euler-rate map and the steps.

Each pose follows the scalar algorithm step for step (same residual, same step rule, same
limit of 0.3 per coordinate, same stopping tests), so a pose solved in a batch lands where the
scalar :func:`~rrs_pin.core.closure.newton` lands from the same start (same convergence, same
iterations), then takes one more step: this polish brings the error from the tolerance down to
rounding, so that a solution no longer depends on the start it came from (finite differences
of neighbouring solutions, as the stiffness takes, would otherwise see the tolerance divided
by their step). A batched
solve stands in for the rank-revealing least squares only where it provably gives the same
step: a square system whose smallest singular value is certainly above the rank tolerance
(``1/‖M⁻¹‖_F``, or Weyl's bound from the pose's previous Jacobian, above
``1e-9 max(1, ‖M‖_F)``); any other pose takes :func:`~rrs_pin.core.closure.lstsq`.

The schedules that choose the starts (paths, grids) are in
:mod:`rrs_pin.core.batch_schedule`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from rrs_pin.core.closure import STEP_LIMIT, lstsq, newton
from rrs_pin.core.conditioning import SINGULAR_RCOND
from rrs_pin.core.data import ClosedChainData
from rrs_pin.core.model import ChainModel, FloatArray

__all__ = ["BatchPlan", "BatchSolve", "cone_angles_batch", "newton_batch", "plan_of"]

IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]


class BatchSolve(NamedTuple):
    """Outcome of many IGM solves."""

    q: FloatArray  # (N, nq) the last iterate (the solution where converged)
    residual: FloatArray  # (N,) max |closure and task residual| [m, rad]
    iterations: NDArray[np.int_]  # (N,)
    converged: BoolArray  # (N,)


_UNIT_BLOCKS = {  # (offset in the joint's q, length) of its unit-norm block
    "JointModelFreeFlyer": (3, 4),
    "JointModelSpherical": (0, 4),
    "JointModelPlanar": (2, 2),
    "JointModelRUBX": (0, 2),
    "JointModelRUBY": (0, 2),
    "JointModelRUBZ": (0, 2),
    "JointModelRevoluteUnboundedUnaligned": (0, 2),
}


class BatchPlan:
    """What a batched evaluation reads of a model: the joints whose placements it needs, the
    frames' fixed placements on them and the velocity columns that move each frame.

    Built once per model (:func:`plan_of` keeps it in the data's cache); never written to.
    """

    def __init__(self, model: ChainModel) -> None:
        pm = model.pinocchio
        frames = [f for pair in model.closure_frames for f in pair]
        self.ee = -1
        if model.needs_frame:
            self.ee = len(frames)
            frames.append(model.end_effector_frame)
        parents = [int(pm.frames[f].parentJoint) for f in frames]
        self.joints = tuple(sorted(set(parents)))
        self.frame_joint = np.array([self.joints.index(j) for j in parents], dtype=np.intp)
        self.placement = np.array([pm.frames[f].placement.homogeneous for f in frames])
        # the base (joint 0) has the identity placement: nothing to read
        self.read = tuple(j for j in self.joints if j > 0)
        self.read_slot = np.array([i for i, j in enumerate(self.joints) if j > 0], dtype=np.intp)
        self.base_slot = tuple(i for i, j in enumerate(self.joints) if j == 0)
        mask = np.zeros((len(frames), model.nv))
        for i, j in enumerate(parents):
            for sj in pm.supports[j]:
                if sj > 0:
                    jm = pm.joints[sj]
                    mask[i, jm.idx_v : jm.idx_v + jm.nv] = 1.0
        self.mask_t = mask[:, None, :, None]  # (nf, 1, nv, 1): batch last
        self.six_d = tuple(
            (k, rows)
            for k, (c, rows) in enumerate(zip(model.spec.closures, model.rows, strict=True))
            if c.kind == "6d"
        )
        # configuration blocks that are unit vectors (quaternions, unit complex numbers):
        # the midpoint of two configurations averages, then normalises these
        self.unit_blocks: list[tuple[int, int]] = []
        self.averageable = True
        for jm in list(pm.joints)[1:]:
            if jm.nq == jm.nv:
                continue
            block = _UNIT_BLOCKS.get(jm.shortname())
            if block is None:
                self.averageable = False
            else:
                self.unit_blocks.append((jm.idx_q + block[0], block[1]))
        self.n_rows = model.n_rows + model.n_coordinates
        self.square = self.n_rows == model.nv
        self.joint_q = {
            k: int(pm.joints[idx].idx_q)
            for k, (kind, idx) in enumerate(model.coordinates)
            if kind == "joint"
        }
        self.joint_v = {
            k: int(pm.joints[idx].idx_v)
            for k, (kind, idx) in enumerate(model.coordinates)
            if kind == "joint"
        }


def plan_of(model: ChainModel, data: ClosedChainData) -> BatchPlan:
    """The :class:`BatchPlan` of ``model``, cached in ``data`` (one data per model)."""
    plan = data.cache.get("batch_igm_plan")
    if not isinstance(plan, BatchPlan):
        plan = BatchPlan(model)
        data.cache["batch_igm_plan"] = plan
    return plan


class _Frames(NamedTuple):
    h: FloatArray  # (B, nf, 4, 4) frame placements
    jw: FloatArray  # (B, 6, nv) world-frame joint Jacobians (data.J)


def _place(
    model: ChainModel,
    data: ClosedChainData,
    plan: BatchPlan,
    qs: FloatArray,
    jacobians: bool = True,
) -> _Frames:
    """The Pinocchio part: one ``computeJointJacobians`` (``forwardKinematics`` without
    ``jacobians``) per pose, then numpy."""
    pm, d = model.pinocchio, data.data
    b = qs.shape[0]
    # views into the Pinocchio data, refreshed by every forward kinematics
    placed = [d.oMi[j] for j in plan.read]
    jl: list[FloatArray] = []
    hl: list[FloatArray] = []
    keep_j, keep_h = jl.append, hl.append
    if jacobians:
        cjj = pin.computeJointJacobians
        for q in qs:
            keep_j(cjj(pm, d, q))  # a copy of data.J
            for m in placed:
                keep_h(m.homogeneous)
    else:
        fk = pin.forwardKinematics
        for q in qs:
            fk(pm, d, q)
            for m in placed:
                keep_h(m.homogeneous)
    hj = np.empty((b, len(plan.joints), 4, 4))
    if placed:
        hj[:, plan.read_slot] = np.array(hl).reshape(b, len(placed), 4, 4)
    for i in plan.base_slot:
        hj[:, i] = np.eye(4)
    jw = np.array(jl).reshape(b, 6, model.nv) if jacobians else np.empty((b, 6, 0))
    return _Frames(hj[:, plan.frame_joint] @ plan.placement, jw)


def _euler(rot: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Batched :func:`~rrs_pin.core.rotations.euler_xyz_from_matrix` (same formulas)."""
    beta = np.arctan2(rot[:, 0, 2], np.hypot(rot[:, 1, 2], rot[:, 2, 2]))
    alpha = np.arctan2(-rot[:, 1, 2], rot[:, 2, 2])
    gamma = np.arctan2(-rot[:, 0, 1], rot[:, 0, 0])
    return alpha, beta, gamma


def _residual(
    model: ChainModel, plan: BatchPlan, fr: _Frames, qs: FloatArray, targets: FloatArray
) -> FloatArray:
    """Closure rows then task rows (B, n_rows + n_c), as the scalar Newton stacks them."""
    b = qs.shape[0]
    nc = len(model.closure_frames)
    p = fr.h[:, :, :3, 3]
    out = np.empty((b, plan.n_rows))
    if model.all_3d:
        out[:, : model.n_rows] = (p[:, 0 : 2 * nc : 2] - p[:, 1 : 2 * nc : 2]).reshape(b, -1)
    else:
        for k, rows in enumerate(model.rows):
            out[:, rows.start : rows.start + 3] = p[:, 2 * k] - p[:, 2 * k + 1]
        for k, rows in plan.six_d:
            rel = fr.h[:, 2 * k, :3, :3] @ np.swapaxes(fr.h[:, 2 * k + 1, :3, :3], 1, 2)
            for i in range(b):
                out[i, rows.start + 3 : rows.stop] = pin.log3(rel[i])
    task = out[:, model.n_rows :]
    ang = None
    for k, (kind, idx) in enumerate(model.coordinates):
        if kind == "joint":
            task[:, k] = qs[:, plan.joint_q[k]]
        elif idx >= 3:
            task[:, k] = p[:, plan.ee, idx - 3]
        else:
            if ang is None:
                ang = _euler(fr.h[:, plan.ee, :3, :3])
            task[:, k] = ang[idx]
    task -= targets
    angles = model.angle_rows
    if angles.size:
        task[:, angles] = np.remainder(task[:, angles] + np.pi, 2 * np.pi) - np.pi
    return out


def _jacobian(model: ChainModel, plan: BatchPlan, fr: _Frames) -> FloatArray:
    """Closure Jacobian then task Jacobian (B, n_rows + n_c, nv), base axes."""
    b, nv = fr.jw.shape[0], model.nv
    nc = len(model.closure_frames)
    # LOCAL_WORLD_ALIGNED: v_O + ω × p on the columns that move each frame, with the batch
    # as the last (contiguous) axis: (frame, xyz, column, pose)
    jt = np.ascontiguousarray(np.moveaxis(fr.jw, 0, -1))
    pt = np.ascontiguousarray(np.moveaxis(fr.h[:, :, :3, 3], 0, -1))[:, :, None]
    px, py, pz = pt[:, 0], pt[:, 1], pt[:, 2]
    vx, vy, vz, wx, wy, wz = jt
    lin = np.empty((pt.shape[0], 3, nv, b))
    np.subtract(vx, py * wz - pz * wy, out=lin[:, 0])
    np.subtract(vy, pz * wx - px * wz, out=lin[:, 1])
    np.subtract(vz, px * wy - py * wx, out=lin[:, 2])
    lin *= plan.mask_t
    out = np.zeros((b, plan.n_rows, nv))
    if model.all_3d:
        diff = (lin[0 : 2 * nc : 2] - lin[1 : 2 * nc : 2]).reshape(-1, nv, b)
        out[:, : model.n_rows] = np.moveaxis(diff, -1, 0)
    else:
        for k, rows in enumerate(model.rows):
            out[:, rows.start : rows.start + 3] = np.moveaxis(lin[2 * k] - lin[2 * k + 1], -1, 0)
        for k, rows in plan.six_d:
            dm = (plan.mask_t[2 * k] - plan.mask_t[2 * k + 1]) * jt[3:]
            out[:, rows.start + 3 : rows.stop] = np.moveaxis(dm, -1, 0)
    task = out[:, model.n_rows :]
    rates = None
    for k, (kind, idx) in enumerate(model.coordinates):
        if kind == "joint":
            task[:, k, plan.joint_v[k]] = 1.0
        elif idx >= 3:
            task[:, k] = lin[plan.ee, idx - 3].T
        else:
            if rates is None:  # Euler-angle rates: E⁻¹ ω of the task frame
                e_inv = _euler_rate_inverse(fr.h[:, plan.ee, :3, :3])
                rates = e_inv @ np.moveaxis(jt[3:] * plan.mask_t[plan.ee], -1, 0)
            task[:, k] = rates[:, idx]
    return out


def _euler_rate_inverse(rot: FloatArray) -> FloatArray:
    """``E⁻¹`` (B, 3, 3) of :func:`~rrs_pin.core.rotations.euler_rate_matrix_xyz` (closed
    form; ``det E = cos β``)."""
    a, b, _ = _euler(rot)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    out = np.zeros((rot.shape[0], 3, 3))
    out[:, 0, 0] = 1.0
    out[:, 0, 1] = sa * sb / cb
    out[:, 0, 2] = -ca * sb / cb
    out[:, 1, 1] = ca
    out[:, 1, 2] = sa
    out[:, 2, 1] = -sa / cb
    out[:, 2, 2] = ca / cb
    return out


def _steps(
    plan: BatchPlan,
    m: FloatArray,
    r: FloatArray,
    m_prev: FloatArray | None = None,
    s_prev: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Minimum-norm least-squares steps ``m dv = −r`` (B, nv), as :func:`lstsq` gives them,
    and a certified lower bound of each ``m``'s smallest singular value (0: none).

    A square ``m`` whose smallest singular value is certainly above the rank tolerance has
    the inverse's step: certified by Weyl's inequality from the previous matrix of the same
    pose (``s_min(m) ≥ s_prev − ‖m − m_prev‖_F``, then one batched solve), else by a batched
    inverse (``s_min ≥ 1/‖m⁻¹‖_F``). Any other pose takes :func:`lstsq`.
    """
    b = m.shape[0]
    s_low = np.zeros(b)
    dv = np.empty((b, m.shape[2]))
    slow = np.arange(b)
    if plan.square and b:
        with np.errstate(all="ignore"):
            need = SINGULAR_RCOND * np.maximum(1.0, np.sqrt(np.sum(m * m, axis=(1, 2))))
            known = np.zeros(b, dtype=bool)
            if m_prev is not None and s_prev is not None:
                d = m - m_prev
                bound = s_prev - np.sqrt(np.sum(d * d, axis=(1, 2)))
                known = bound > need
                s_low[known] = bound[known]
            if known.all():
                dv[:] = -np.linalg.solve(m, r[:, :, None])[:, :, 0]
                return dv, s_low
            if known.any():
                dv[known] = -np.linalg.solve(m[known], r[known][:, :, None])[:, :, 0]
            rest = np.flatnonzero(~known)
            try:
                inv = np.linalg.inv(m[rest])
            except np.linalg.LinAlgError:
                inv = None
            if inv is not None:
                s_min = 1.0 / np.sqrt(np.sum(inv * inv, axis=(1, 2)))
                fast = s_min > need[rest]
                dv[rest[fast]] = -np.matmul(inv[fast], r[rest[fast]][:, :, None])[:, :, 0]
                s_low[rest[fast]] = s_min[fast]
                slow = rest[~fast]
            else:
                slow = rest
    for i in slow:
        dv[i], _ = lstsq(m[i], -r[i])
    return dv, s_low


def cone_angles_batch(model: ChainModel, data: ClosedChainData, qs: FloatArray) -> FloatArray:
    """:func:`~rrs_pin.core.limits.cone_angles` of configurations ``qs`` (N, nq): (N,
    n_closures) [rad], NaN for a closure without a cone."""
    q = np.asarray(qs, dtype=float).reshape(-1, model.nq)
    out = np.full((q.shape[0], len(model.closure_frames)), np.nan)
    if all(c is None for c in model.cones) or not q.shape[0]:
        return out
    plan = plan_of(model, data)
    h = _place(model, data, plan, q, jacobians=False).h
    for k, cone in enumerate(model.cones):
        if cone is None:
            continue
        a = h[:, 2 * k, :3, :3] @ np.asarray(cone.axis_a, dtype=float)
        b = h[:, 2 * k + 1, :3, :3] @ np.asarray(cone.axis_b, dtype=float)
        c = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        out[:, k] = np.arccos(np.clip(c, -1.0, 1.0))
    return out


def newton_batch(
    model: ChainModel,
    data: ClosedChainData,
    q0: FloatArray,
    targets: FloatArray,
    tol: float = 1e-12,
    max_iter: int = 60,
) -> BatchSolve:
    """:func:`~rrs_pin.core.closure.newton` with a task target, for B poses in lockstep,
    plus one polishing step of each converged pose (its residual is the one before it).

    Args:
        q0: starts (B, nq); targets: main coordinates (B, n_c).
    """
    pm = model.pinocchio
    q = np.array(q0, dtype=float).reshape(-1, model.nq)
    tg = np.asarray(targets, dtype=float).reshape(q.shape[0], model.n_coordinates)
    b = q.shape[0]
    if any(c.mask is not None for c in model.spec.closures):
        # masked closures (rows in frame_a's axes): the scalar residual and Jacobian, pose by
        # pose (the batched ones below stack whole 3d/6d closures)
        outs = [newton(model, data, q[k], None, tol, max_iter, False, target=tg[k])
                for k in range(b)]  # fmt: skip
        return BatchSolve(
            np.array([o.q for o in outs]).reshape(b, model.nq),
            np.array([o.residual for o in outs]),
            np.array([o.iterations for o in outs], dtype=int),
            np.array([o.converged for o in outs], dtype=bool),
        )
    plan = plan_of(model, data)
    if b == 1:  # one pose: the scalar Newton, the same algorithm with less overhead
        one = newton(model, data, q[0], None, tol, max_iter, False, target=tg[0])
        q1 = one.q[None].copy()
        if one.converged:
            fr = _place(model, data, plan, q1)
            r = _residual(model, plan, fr, q1, tg)
            dv, _ = _steps(plan, _jacobian(model, plan, fr), r)
            if np.all(np.isfinite(dv)) and np.max(np.abs(dv), initial=0.0) <= STEP_LIMIT:
                q1[0] = pin.integrate(pm, q1[0], dv[0])
        return BatchSolve(
            q1, np.array([one.residual]), np.array([one.iterations]), np.array([one.converged])
        )
    m_last = np.zeros((b, plan.n_rows, model.nv))  # each pose's last Jacobian and its
    s_last = np.zeros(b)  # certified smallest singular value (0: none)
    res = np.full(b, math.inf)
    iters = np.zeros(b, dtype=int)
    conv = np.zeros(b, dtype=bool)
    active = np.arange(b)
    for it in range(max_iter + 1):
        if not active.size:
            break
        qa = q[active]
        fr = _place(model, data, plan, qa)
        r = _residual(model, plan, fr, qa, tg[active])
        rn = np.max(np.abs(r), axis=1) if r.shape[1] else np.zeros(active.size)
        res[active] = rn
        iters[active] = it
        done = rn <= tol
        conv[active[done]] = True
        go = ~done & np.isfinite(rn)
        if it == max_iter:
            go[:] = False
        # the converged poses take one more (polishing) step: their error falls from the
        # tolerance to rounding, whichever start they came from
        take = go | done
        if not take.any():
            break
        every = bool(take.all())
        sub = fr if every else _Frames(fr.h[take], fr.jw[take])
        stepping = active[take]
        jac = _jacobian(model, plan, sub)
        first = it == 0
        dv, s_low = _steps(
            plan,
            jac,
            r if every else r[take],
            None if first else m_last[stepping],
            None if first else s_last[stepping],
        )
        m_last[stepping], s_last[stepping] = jac, s_low
        step = np.max(np.abs(dv), axis=1) if dv.shape[1] else np.zeros(dv.shape[0])
        ok = np.isfinite(step)
        big = ok & (step > STEP_LIMIT)
        polish = done[take]
        ok &= ~(polish & big)  # a polishing step is never a large one
        dv[big] *= (STEP_LIMIT / step[big])[:, None]
        moving = stepping[ok]
        integrate = pin.integrate
        q[moving] = [integrate(pm, a, d) for a, d in zip(q[moving], dv[ok], strict=True)]
        active = stepping[ok & ~polish]
    return BatchSolve(q, res, iters, conv)
