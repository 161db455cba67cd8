"""Full-tree forward dynamics of a closed chain on Pinocchio's constrained dynamics.

:class:`ConstrainedEngine` implements :class:`~rrs_pin.core.forward.ForwardEngine` with the
state ``y = (q, v)`` of the open tree:

- **every body with mass** (a positive-definite tree mass matrix): one
  ``pin.constraintDynamics`` call (the proximal Cholesky of the KKT system) per right-hand
  side. The constraints and their data are kept in Pinocchio's ``StdVec`` containers: a
  Python list is converted (copied) at every call, which cost three quarters of the call.
  With ``μ = 1e-9`` and two proximal iterations the accelerations equal the exact KKT
  solution to ~1e-13 relative (see :data:`DEFAULT_PROXIMAL`).
- **massless bodies** (e.g. the paper's rods, where ``M`` is singular and the proximal
  Cholesky returns NaN): ``constraintDynamics`` on a copy of the tree with a small armature
  ``E = ε I`` (``ε`` = 1e-10 of the largest diagonal entry of ``M``), refined to the exact
  motion: ``a_{k+1}`` solves the regularised system under ``τ + E a_k``, whose fixed point is
  ``M a + b = τ + Jᵀλ``. The error contracts by about ``ε`` over the effective inertia at each
  call: two calls reach 1e-14 relative on the paper's 3-RRS and 3-PRS. A chain where the
  refinement does not match the dense KKT solve to 1e-11 at home (the paper's 3-RSP, whose
  massless sliders sit under the platform) uses the latter throughout: the KKT system
  ``[[M, Jᵀ], [J, 0]] [a; ν] = [τ − b; −J̇ v]`` solved densely (LAPACK ``gesv``) from
  ``crba``, ``nonLinearEffects`` and the closure Jacobian and drift of
  :mod:`rrs_pin.core.closure` / :mod:`rrs_pin.core.kinematics` (``solver="kkt"`` selects
  it); it is regular as long as ``M`` is definite on the null space of ``J``.

``lcaba`` is not used: its accelerations drift from the KKT solution as ``μ`` shrinks (on
``rrs_cad.urdf`` along law 2: ~1e-11 at ``μ = 1e-3`` after 7 iterations, 1-4e-8 at 1e-6,
1-4e-5 at 1e-9, 0.7-3e-2 at 1e-12), while ``constraintDynamics`` reaches 3e-14 at any
``μ ≤ 1e-6`` for the same cost.

**Masked closures** (a loop file's ``mask``, a ``planar`` closure): Pinocchio's
``RigidConstraintModel`` constrains all 3 or 6 components, and the components a mask leaves
free are not in general redundant, so ``constraintDynamics`` would impose constraints the
mechanism does not have. A chain with a masked closure uses the dense KKT solve throughout
(``solver == "kkt"``), on the masked rows and their drift (:mod:`rrs_pin.core.closure`).

**Closure drift.** An integrator of ``(q, v)`` lets the closures drift by its local error.
:meth:`ConstrainedEngine.project` maps a state back onto the constraint manifold: Newton on
the passive coordinates with the actuated ones fixed (``close_loops``), then ``v ← G v_a``.
:func:`~rrs_pin.core.forward.simulate_chain` calls it after every accepted step and at every
output sample (the projection method, Hairer-Lubich-Wanner VII.2), so the sampled closure
residual is the Newton tolerance; the largest residual found *before* a projection is
reported too. Baumgarte stabilisation (``baumgarte=(K_p, K_d)``) is available for runs
without projection.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrs_pin.core.closure import close_loops, jacobian, residual
from rrs_pin.core.conditioning import singular_stack
from rrs_pin.core.data import create_data
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.core.kinematics import drift
from rrs_pin.core.model import ChainModel, FloatArray, as_model

__all__ = [
    "DEFAULT_PROXIMAL",
    "ConstrainedEngine",
    "configuration_rate",
    "stabilised_constraints",
]

DEFAULT_PROXIMAL = (1e-14, 1e-9, 2)
"""``(accuracy, μ, max_iter)`` of the proximal solver: with ``μ = 1e-9`` the first iterate is
within ~1e-8 relative of the KKT solution and the second within ~1e-14."""

PROJECTION_TOL = 1e-13
"""Closure tolerance [m] of a projection."""
_PROJECTION_ITER = 4
_REFINE_ITER = 6
_ARMATURE = 1e-10  # the armature of the regularised copy, relative to max diag M


def stabilised_constraints(
    model: ChainModel, baumgarte: tuple[float, float]
) -> list[pin.RigidConstraintModel]:
    """Copies of the closure constraints with Baumgarte gains ``(K_p [1/s²], K_d [1/s])``.

    Copies, so that a constrained solve never writes its gains into the model.
    """
    out = []
    for ref in model.constraint_models:
        cm = pin.RigidConstraintModel(
            ref.type,
            model.pinocchio,
            ref.joint1_id,
            ref.joint1_placement,
            ref.joint2_id,
            ref.joint2_placement,
            ref.reference_frame,
        )
        cm.setBaumgarteCorrectorParameters(
            pin.BaumgarteCorrectorParameters(float(baumgarte[0]), float(baumgarte[1]))
        )
        out.append(cm)
    return out


class _RatePlan:
    """Index plan of ``q̇(q, v)``: vector joints copy ``v``; free-flyers and spherical joints
    map ``v`` through their quaternion (``ṗ = R v_lin``, ``q̇uat = ½ quat ⊗ (0, ω)``)."""

    def __init__(self, model: pin.Model) -> None:
        copy_q: list[int] = []
        copy_v: list[int] = []
        self.free: list[tuple[int, int]] = []
        self.spherical: list[tuple[int, int]] = []
        for j in range(1, model.njoints):
            jm = model.joints[j]
            iq, iv = jm.idx_q, jm.idx_v
            short = jm.shortname()
            if short == "JointModelFreeFlyer":
                self.free.append((iq, iv))
            elif short == "JointModelSpherical":
                self.spherical.append((iq, iv))
            elif jm.nq == jm.nv:
                copy_q.extend(range(iq, iq + jm.nq))
                copy_v.extend(range(iv, iv + jm.nv))
            else:
                raise ValueError(f"joint {model.names[j]!r} ({short}): no configuration rate")
        self.copy_q = np.array(copy_q, dtype=np.intp)
        self.copy_v = np.array(copy_v, dtype=np.intp)
        # the common case (vector joints first and in order): two slices, no fancy indexing
        self.copy_slices: tuple[slice, slice] | None = None
        if copy_q and copy_q == list(range(copy_q[0], copy_q[0] + len(copy_q))):
            if copy_v == list(range(copy_v[0], copy_v[0] + len(copy_v))):
                self.copy_slices = (
                    slice(copy_q[0], copy_q[0] + len(copy_q)),
                    slice(copy_v[0], copy_v[0] + len(copy_v)),
                )
        self.quaternions = [iq + 3 for iq, _ in self.free] + [iq for iq, _ in self.spherical]
        self.nq = model.nq


def _quat_rate(
    x: float, y: float, z: float, w: float, wx: float, wy: float, wz: float
) -> list[float]:
    """``½ q ⊗ (0, ω)`` for ``q = (x, y, z, w)`` and ``ω`` in the body frame."""
    return [
        0.5 * (w * wx + y * wz - z * wy),
        0.5 * (w * wy + z * wx - x * wz),
        0.5 * (w * wz + x * wy - y * wx),
        -0.5 * (x * wx + y * wy + z * wz),
    ]


def _rates(
    plan: _RatePlan, q: FloatArray, v: FloatArray, out: FloatArray | None = None
) -> FloatArray:
    """``q̇`` (nq,), written into ``out`` when given."""
    if out is None:
        out = np.empty(plan.nq)
    if plan.copy_slices is not None:
        sq, sv = plan.copy_slices
        out[sq] = v[sv]
    else:
        out[plan.copy_q] = v[plan.copy_v]
    for iq, iv in plan.free:
        x, y, z, w = q[iq + 3 : iq + 7].tolist()
        vx, vy, vz, wx, wy, wz = v[iv : iv + 6].tolist()
        # R(quat) v_lin, the quaternion taken as unit (the caller normalises it)
        xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
        wx_, wy_, wz_ = w * x, w * y, w * z
        out[iq : iq + 3] = [
            (1 - 2 * (yy + zz)) * vx + 2 * (xy - wz_) * vy + 2 * (xz + wy_) * vz,
            2 * (xy + wz_) * vx + (1 - 2 * (xx + zz)) * vy + 2 * (yz - wx_) * vz,
            2 * (xz - wy_) * vx + 2 * (yz + wx_) * vy + (1 - 2 * (xx + yy)) * vz,
        ]
        out[iq + 3 : iq + 7] = _quat_rate(x, y, z, w, wx, wy, wz)
    for iq, iv in plan.spherical:
        x, y, z, w = q[iq : iq + 4].tolist()
        wx, wy, wz = v[iv : iv + 3].tolist()
        out[iq : iq + 4] = _quat_rate(x, y, z, w, wx, wy, wz)
    return out


def configuration_rate(model: pin.Model, q: ArrayLike, v: ArrayLike) -> FloatArray:
    """``q̇`` of the configuration vector under the velocity ``v`` (quaternion joints:
    ``½ q ⊗ (0, ω)``, unit quaternions assumed).

    Raises:
        ValueError: a joint whose configuration rate is not implemented (e.g. planar).
    """
    return _rates(_RatePlan(model), np.asarray(q, dtype=float), np.asarray(v, dtype=float))


def _positive_definite(m: FloatArray) -> bool:
    """``M`` numerically definite: its Cholesky exists and no pivot is below 1e-12 of the
    largest diagonal entry."""
    try:
        ll = np.linalg.cholesky(m)
    except np.linalg.LinAlgError:
        return False
    d = np.diag(ll) ** 2
    return bool(np.all(np.isfinite(d)) and d.min() > 1e-12 * float(np.max(np.diag(m))))


class ConstrainedEngine:
    """Full-tree constrained dynamics of a closed chain (see module).

    Args:
        chain: the loaded chain (a :class:`ChainModel` or anything :func:`as_model` takes).
        baumgarte: ``(K_p [1/s²], K_d [1/s])`` of a Baumgarte stabilisation of the closures
            (``None``: none; with the projection of :func:`simulate_chain` none is needed).
        proximal: ``(accuracy, μ, max_iter)`` of Pinocchio's proximal solver.
        q_ref: a configuration at which to test the tree mass matrix (default: home).
        solver: force ``"kkt"`` (the dense reference path); default: ``constraintDynamics``,
            regularised where bodies are massless.

    Raises:
        ValueError: an unknown solver.

    Attributes:
        massless: the tree mass matrix is singular (massless bodies).
        solver: ``"constraintDynamics"``, ``"regularised"`` (massless bodies) or ``"kkt"``
            (asked for, or a chain with a masked closure).
        evaluations: right-hand sides evaluated; projections: states projected.
    """

    def __init__(
        self,
        chain: Any,
        baumgarte: tuple[float, float] | None = None,
        proximal: tuple[float, float, int] = DEFAULT_PROXIMAL,
        q_ref: ArrayLike | None = None,
        solver: str | None = None,
    ) -> None:
        self.chain = chain
        self.model = model = as_model(chain)
        pm = model.pinocchio
        self.cms = pin.StdVec_RigidConstraintModel()
        for cm in stabilised_constraints(model, baumgarte or (0.0, 0.0)):
            self.cms.append(cm)
        self.cds = pin.StdVec_RigidConstraintData()
        for cm in self.cms:
            self.cds.append(cm.createData())
        self.data = pm.createData()
        pin.initConstraintDynamics(pm, self.data, self.cms, self.cds)
        self.prox = pin.ProximalSettings(proximal[0], proximal[1], int(proximal[2]))
        self.kin = create_data(model)  # closures, projections and the KKT path
        self._plan = _RatePlan(pm)
        self._quats = self._plan.quaternions
        self._tau = np.zeros(model.nv)
        self._nq, self._act, self._pm = model.nq, model.actuated_v, pm  # the hot path's
        q0 = model.home() if q_ref is None else np.asarray(q_ref, dtype=float)
        m_ref = pin.crba(pm, self.data, q0)
        self.massless = not _positive_definite(m_ref)
        if solver not in (None, "kkt"):
            raise ValueError(f"unknown solver {solver!r}: use 'kkt' or leave the default")
        self.solver = solver or ("regularised" if self.massless else "constraintDynamics")
        if model.masked:  # Pinocchio has no masked constraint: the KKT on the kept rows
            self.solver = "kkt"
        self._eps = _ARMATURE * float(np.max(np.diag(m_ref)))
        self._reg = pin.Model(pm)  # the armature copy; the chain's model is never written
        self._reg.armature = np.asarray(pm.armature) + self._eps
        self._reg_data = self._reg.createData()
        self._reg_cds = pin.StdVec_RigidConstraintData()
        for cm in self.cms:
            self._reg_cds.append(cm.createData())
        pin.initConstraintDynamics(self._reg, self._reg_data, self.cms, self._reg_cds)
        from scipy.linalg import lapack

        self._gesv = lapack.dgesv
        n = model.nv + model.n_rows
        self._kkt = np.zeros((n, n))
        self._kkt_rhs = np.zeros(n)
        self._square = model.n_rows == len(model.passive_v)
        self._g_template = np.zeros((model.nv, model.n_actuated))
        self._g_template[model.actuated_v, np.arange(model.n_actuated)] = 1.0
        self.evaluations = 0
        self.projections = 0
        if self.solver == "regularised" and not self._regularised_agrees(q0):
            self.solver = "kkt"

    def _regularised_agrees(self, q0: FloatArray) -> bool:
        """The armature refinement gives the dense KKT's accelerations to 1e-11 (relative) at
        ``q0`` under seeded random actuated rates and efforts. Where massless bodies sit
        deep in the tree (the 3-RSP's sliders under the platform) the regularised Cholesky
        loses digits as ``1/ε`` (2e-7 at ``ε`` = 1e-10 of max diag M on ``rsp_paper.urdf``,
        1e-11 at 1e-6); such chains keep the dense solve."""
        model = self.model
        rng = np.random.default_rng(0)
        try:
            for _ in range(2):
                v = np.zeros(model.nv)
                v[model.actuated_v] = rng.normal(size=model.n_actuated)
                y, _ = self.project(np.concatenate([q0, v]))
                self._tau[model.actuated_v] = rng.normal(size=model.n_actuated)
                a_reg = self._regularised_accelerations(y[: model.nq], y[model.nq :])
                a_kkt = self._kkt_accelerations(y[: model.nq], y[model.nq :])
                scale = max(1.0, float(np.max(np.abs(a_kkt))))
                if a_reg is None or float(np.max(np.abs(a_reg - a_kkt))) > 1e-11 * scale:
                    return False
        except RrsPinError:
            return False
        finally:
            self.projections = 0
        return True

    def initial_state(self, q: ArrayLike, qd_a: ArrayLike) -> FloatArray:
        """``(q, v)`` with ``q`` projected onto the closures and ``v = G q̇_a``."""
        qq = np.asarray(q, dtype=float)
        qd = np.asarray(qd_a, dtype=float)
        v = np.zeros(self.model.nv)
        v[self.model.actuated_v] = qd
        return self.project(np.concatenate([qq, v]))[0]

    def actuated(self, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(q_a, q̇_a)``."""
        nq = self.model.nq
        return y[self.model.actuated_q].copy(), y[nq + self.model.actuated_v].copy()

    def configuration(self, y: FloatArray) -> FloatArray:
        """``q`` with its quaternions normalised."""
        q = np.array(y[: self._nq], dtype=float)
        for i in self._quats:
            x, yy, z, w = q[i : i + 4].tolist()
            n = 1.0 / math.sqrt(x * x + yy * yy + z * z + w * w)
            q[i : i + 4] = (x * n, yy * n, z * n, w * n)
        return q

    def project(self, y: FloatArray) -> tuple[FloatArray, float]:
        """The state on the constraint manifold nearest along the passive coordinates:
        ``q`` closed with its actuated coordinates fixed, ``v = G v_a``; and the closure
        residual of ``y`` before the projection [m].

        Newton steps on the passive coordinates (a state one integrator step off the
        manifold closes in one); :func:`~rrs_pin.core.closure.close_loops` (damped,
        rank-revealing) takes over if they do not converge in :data:`_PROJECTION_ITER`.

        Raises:
            ClosureNotConverged: the loops do not close at these actuated coordinates.
            SingularConfiguration: the passive closure Jacobian is singular there.
        """
        self.projections += 1
        model, pm, kd = self.model, self.model.pinocchio, self.kin.data
        q = self.configuration(y)
        before = math.inf
        res = math.inf
        jac = None
        for it in range(_PROJECTION_ITER + 1):
            pin.computeJointJacobians(pm, kd, q)
            pin.updateFramePlacements(pm, kd)
            r = residual(model, self.kin)
            res = float(np.max(np.abs(r), initial=0.0))
            if it == 0:
                before = res
            jac = jacobian(model, self.kin)
            if res <= PROJECTION_TOL or it == _PROJECTION_ITER or not math.isfinite(res):
                break
            dv = np.zeros(model.nv)
            dv[model.passive_v] = -self._passive_solve(jac, r[:, None])[:, 0]
            q = pin.integrate(pm, q, dv)
        if not res <= PROJECTION_TOL:
            q = close_loops(model, self.kin, q, tol=PROJECTION_TOL).q
            jac = jacobian(model, self.kin)  # close_loops ends on a kinematics update at q
        assert jac is not None
        g = self._g_template.copy()
        g[model.passive_v] = -self._passive_solve(jac, jac[:, model.actuated_v])
        v = g @ np.asarray(y[model.nq :], dtype=float)[model.actuated_v]
        return np.concatenate([q, v]), before

    def _passive_solve(self, jac: FloatArray, rhs: FloatArray) -> FloatArray:
        """``J_p⁻¹ rhs`` (LAPACK ``gesv``; least squares when the closures are redundant)."""
        j_p = jac[:, self.model.passive_v]
        if self._square:
            _, _, sol, info = self._gesv(j_p, rhs)
            if info == 0 and np.all(np.isfinite(sol)):
                return np.asarray(sol)
        elif np.all(np.isfinite(j_p)):
            sol, _, rank, _ = np.linalg.lstsq(j_p, rhs, rcond=None)
            if rank == j_p.shape[1]:
                return np.asarray(sol)
        raise singular_stack("constraint", j_p, "the passive closure Jacobian")

    def accelerations(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """Joint accelerations ``a`` (nv,) of the tree under the actuated efforts ``tau``."""
        model = self.model
        self._tau[model.actuated_v] = tau
        if self.solver == "constraintDynamics":
            return np.array(
                pin.constraintDynamics(
                    model.pinocchio, self.data, q, v, self._tau, self.cms, self.cds, self.prox
                )
            )
        if self.solver == "regularised":
            a = self._regularised_accelerations(q, v)
            if a is not None:
                return a
        return self._kkt_accelerations(q, v)

    def _regularised_accelerations(self, q: FloatArray, v: FloatArray) -> FloatArray | None:
        """The refinement of the armature copy (see module); ``None`` if it does not settle."""
        reg, d, cds, eps = self._reg, self._reg_data, self._reg_cds, self._eps
        tau = self._tau
        a = np.array(pin.constraintDynamics(reg, d, q, v, tau, self.cms, cds, self.prox))
        scale = max(1.0, float(np.max(np.abs(a))))
        last = scale  # the first iterate's step from a = 0
        for _ in range(_REFINE_ITER):
            nxt = np.array(
                pin.constraintDynamics(reg, d, q, v, tau + eps * a, self.cms, cds, self.prox)
            )
            change = float(np.max(np.abs(nxt - a)))
            a = nxt
            rate = change / last if last > 0.0 else 0.0
            # geometric contraction: the error left is about rate / (1 - rate) * change
            if rate < 0.5 and rate * change <= 1e-14 * scale:
                return a
            last = change
        return None

    def _kkt_accelerations(self, q: FloatArray, v: FloatArray) -> FloatArray:
        model, pm, d = self.model, self.model.pinocchio, self.kin.data
        nv = model.nv
        pin.computeJointJacobians(pm, d, q)
        jac = jacobian(model, self.kin)
        jd, _ = drift(model, self.kin, q, v, task=False)
        kkt, rhs = self._kkt, self._kkt_rhs
        kkt[:nv, :nv] = pin.crba(pm, d, q)
        kkt[:nv, nv:] = jac.T
        kkt[nv:, :nv] = jac
        rhs[:nv] = self._tau - pin.nonLinearEffects(pm, d, q, v)
        rhs[nv:] = -jd
        _, _, sol, info = self._gesv(kkt, rhs)
        if info != 0 or not np.all(np.isfinite(sol)):
            raise singular_stack("constraint", kkt, "the closed-chain KKT matrix")
        return np.array(sol[:nv])

    def rhs(self, t: float, y: FloatArray, tau: FloatArray) -> FloatArray:
        """``(q̇, a)``: ``q̇`` from ``v`` on the configuration space (quaternion rates)."""
        self.evaluations += 1
        nq = self._nq
        q = self.configuration(y)
        v = y[nq:]
        out = np.empty(len(y))
        if self.solver == "constraintDynamics":  # the hot path, without a copy of a
            self._tau[self._act] = tau
            out[nq:] = pin.constraintDynamics(
                self._pm, self.data, q, v, self._tau, self.cms, self.cds, self.prox
            )
        else:
            out[nq:] = self.accelerations(q, v, tau)
        _rates(self._plan, q, v, out)
        return out
