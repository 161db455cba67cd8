"""Identification regressors of any loaded closed chain, through the mechanism interface.

Inertial part: Pinocchio's joint-torque regressor of the open tree, ``τ = Y(q, v, a) π``, is
projected on the actuated joints through the engine's null-space basis ``G`` of the closures
(:func:`rrs_pin.core.matrices.basis`, ``v = G q̇_a``): ``Q = Gᵀ Y π = W π``, as the projected
inverse dynamics does (:func:`rrs_pin.core.dynamics.inverse_dynamics`). The closure forces
follow from the passive rows, ``J_pᵀ λ = Y_p π``: ``λ = Λ π``. Base parameters: the pivoted QR
of :func:`rrs_pin.analysis.ident_regressor.base_parameters_of` over random closed states.

Friction part: the loop file's friction (:class:`~rrs_pin.core.loops.FrictionSpec`; a
mechanism whose file declares none: its design's SPEC §6 data), joint by joint as
:func:`rrs_pin.core.dynamics.friction_efforts` applies it: each entry ``e`` (a revolute or
prismatic joint, a spherical joint, a ``"3d"`` closure) adds
``Q_f = c_e (∂w/∂q̇_a)ᵀ w + μ_e a_e F_e (∂w/∂q̇_a)ᵀ w/√(|w|² + ε²)`` (``a_e = d/2``, 1 for a
slider), linear in ``c_e`` and ``μ_e`` for given loads ``F_e``. The loads are the linear force
each joint transmits at rest under gravity and the frictionless closure forces, so they are
norms of linear functions of ``π``: ``f_e = −g m_sub,e(π) − B_e λ(π)`` (world axes; ``m_sub``
the mass of the subtree the joint carries, ``B_e`` how the closure forces on that subtree add
up), the component across the axis for a revolute or prismatic joint, ``|λ_c|`` for a
closure. The coefficients are identified per class (``R``/``P``: actuated revolute/prismatic
joints, ``r``/``p``: passive ones, ``s``: spherical joints and closures) or per entry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from rrs_pin.analysis.chain_dynamics import design_friction
from rrs_pin.analysis.ident_regressor import (
    INERTIAL_NAMES,
    BaseParameters,
    base_parameters_of,
    standard_parameters,
)
from rrs_pin.core.closure import jacobian, update
from rrs_pin.core.dynamics import FrictionEntry, friction_entries, friction_rates, joint_axis
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.core.loops import FrictionSpec
from rrs_pin.core.matrices import basis, passive_solve_t
from rrs_pin.core.model import ChainModel, as_model
from rrs_pin.mechanisms.interface import Mechanism

__all__ = [
    "ChainFriction",
    "ChainRegressor",
    "chain_base_parameters",
    "chain_friction_model",
    "chain_parameter_scale",
    "chain_priority",
    "chain_regressor",
    "chain_standard_names",
    "chain_states",
]

FloatArray = NDArray[np.float64]

CLASS_ORDER = ("R", "P", "r", "p", "s")
"""Friction classes: actuated revolute, actuated prismatic, passive revolute, passive
prismatic, spherical (tree spherical joints and ``"3d"`` closures)."""


class UnsupportedChain(RrsPinError, ValueError):
    """A chain the identification regressor does not handle (the message says why)."""


# ----------------------------------------------------------------------------- bodies
def _body_name(pm: pin.Model, jid: int) -> str:
    for fr in pm.frames:
        if fr.type == pin.FrameType.BODY and fr.parentJoint == jid:
            return str(fr.name)
    return str(pm.names[jid])


def chain_standard_names(model: ChainModel) -> list[str]:
    """Names ``link.param`` of the standard parameters (10 per moving body, joint order)."""
    pm = model.pinocchio
    return [f"{_body_name(pm, j)}.{p}" for j in range(1, pm.njoints) for p in INERTIAL_NAMES]


def chain_priority(model: ChainModel) -> list[int]:
    """Standard-parameter indices by priority: the end-effector body, the actuated bodies,
    then the others in joint order (for the 3-RRS: platform, cranks, rods)."""
    pm = model.pinocchio
    first = []
    if model.end_effector_frame >= 0:
        first.append(int(pm.frames[model.end_effector_frame].parentJoint))
    for name in model.spec.actuated:
        j = int(pm.getJointId(name))
        if j not in first:
            first.append(j)
    bodies = first + [j for j in range(1, pm.njoints) if j not in first]
    return [10 * (j - 1) + k for j in bodies for k in range(10)]


def chain_parameter_scale(model: ChainModel, pi_nom: FloatArray) -> FloatArray:
    """Scale of each standard parameter: its nominal value or, when smaller, a tenth of the
    body's typical value (``m``, ``m ℓ``, ``m ℓ²``; ``ℓ`` the body's size: its farthest child
    joint, frame or nominal centre of mass)."""
    pm = model.pinocchio
    s = np.empty_like(pi_nom)
    for j in range(1, pm.njoints):
        p = pi_nom[10 * (j - 1) : 10 * j]
        ell = float(np.linalg.norm(pm.inertias[j].lever))
        for k in range(1, pm.njoints):
            if pm.parents[k] == j:
                ell = max(ell, float(np.linalg.norm(pm.jointPlacements[k].translation)))
        for fr in pm.frames:
            if fr.parentJoint == j:
                ell = max(ell, float(np.linalg.norm(fr.placement.translation)))
        if ell <= 0.0:
            ell = float(model.length_scale)
        m = max(abs(p[0]), 1e-3)
        typ = np.array([m] + [m * ell] * 3 + [m * ell**2] * 6)
        s[10 * (j - 1) : 10 * j] = np.maximum(np.abs(p), 0.1 * typ)
    return s


# ----------------------------------------------------------------------------- friction model
@dataclass(frozen=True, eq=False)
class ChainFriction:
    """The friction parameters of a chain: which entry each coefficient acts on.

    Attributes:
        entries: the joints and closures with friction (:func:`~rrs_pin.core.dynamics.
            friction_entries`).
        names: ``c_<k>`` then ``mu_<k>`` per class (or per entry) ``k``.
        group: the class (or entry) index of each entry (E,).
        theta_nom: nominal coefficients (names' order): the mean over each class.
    """

    entries: list[FrictionEntry]
    names: list[str]
    group: NDArray[np.intp]
    theta_nom: FloatArray

    @property
    def n_groups(self) -> int:
        """Number of classes (or entries) with their own coefficients."""
        return len(self.names) // 2


def _entry_class(model: ChainModel, e: FrictionEntry) -> str:
    if e.kind != "across":
        return "s"
    jm = model.pinocchio.joints[e.item]
    prismatic = jm.shortname().startswith("JointModelP")
    actuated = int(jm.idx_v) in set(model.actuated_v.tolist())
    return ("P" if prismatic else "R") if actuated else ("p" if prismatic else "r")


def _entry_label(model: ChainModel, e: FrictionEntry) -> str:
    if e.kind == "closure":
        return f"closure{e.item + 1}"
    return str(model.pinocchio.names[e.item])


def friction_spec_of(mech: Mechanism) -> FrictionSpec | None:
    """The joint friction a mechanism's identification models: its loop file's, else its
    design's SPEC §6 data on the chain, else None (frictionless)."""
    chain = mech.chain
    if chain.friction is not None:
        return chain.friction
    fr = mech.friction
    if fr is None:
        return None
    if isinstance(fr, FrictionSpec):
        return fr
    return design_friction(chain, fr)


def chain_friction_model(mech: Mechanism, per_joint: bool = False) -> ChainFriction:
    """The friction parameters of a mechanism (per class, or per joint and closure)."""
    model = as_model(mech.chain)
    spec = friction_spec_of(mech)
    entries = friction_entries(model, spec) if spec is not None else []
    keys = [_entry_label(model, e) if per_joint else _entry_class(model, e) for e in entries]
    if per_joint:
        order = keys
    else:
        order = [k for k in CLASS_ORDER if k in keys]
    group = np.array([order.index(k) for k in keys], dtype=np.intp)
    c_nom = np.array([np.mean([entries[i].friction.c for i in np.flatnonzero(group == g)])
                      for g in range(len(order))])  # fmt: skip
    mu_nom = np.array([np.mean([entries[i].friction.effective_mu
                                for i in np.flatnonzero(group == g)])
                       for g in range(len(order))])  # fmt: skip
    names = [f"c_{k}" for k in order] + [f"mu_{k}" for k in order]
    return ChainFriction(entries, names, group, np.concatenate([c_nom, mu_nom]))


# ----------------------------------------------------------------------------- regressor
@dataclass(frozen=True, eq=False)
class ChainRegressor:
    """Regressors of sampled closed states of a chain (leading axis N).

    Attributes:
        W: actuated-effort regressor ``Q = W π`` (N, n, P).
        Lam: closure-force regressor ``λ = Λ π`` (N, rows, P).
        viscous: ``∂Q_f/∂c_e`` per friction entry (N, E, n).
        coulomb: ``∂Q_f/∂(μ_e F_e)`` per friction entry (N, E, n).
        force_map: ``B_e`` (N, E, 3, rows): the entry's load force is ``−g m_sub,e − B_e λ``.
        subtree_mass: (E, P) selects the masses the entry carries (0 for a closure).
        axis: world axis of a revolute or prismatic entry (N, E, 3), 0 otherwise.
        gravity: base-frame gravity [m/s²].
        qd: actuated rates (N, n).
    """

    W: FloatArray
    Lam: FloatArray
    viscous: FloatArray
    coulomb: FloatArray
    force_map: FloatArray
    subtree_mass: FloatArray
    axis: FloatArray
    gravity: FloatArray
    qd: FloatArray

    def loads(self, pi: FloatArray) -> FloatArray:
        """Friction loads ``F_e`` (N, E) [N] of standard parameters ``π``."""
        lam = self.Lam @ pi
        f = -np.einsum("e,i->ei", self.subtree_mass @ pi, self.gravity)[None]
        f = f - np.einsum("neir,nr->nei", self.force_map, lam)
        f = f - np.sum(f * self.axis, axis=-1, keepdims=True) * self.axis
        return np.asarray(np.linalg.norm(f, axis=-1))

    def friction_regressor(self, fric: ChainFriction, pi: FloatArray) -> FloatArray:
        """``Φ`` (N, n, F) with ``Q_f = Φ θ`` at the loads of ``π`` (columns: ``fric.names``)."""
        n, _, n_a = self.viscous.shape
        k = fric.n_groups
        out = np.zeros((n, n_a, 2 * k))
        if not fric.entries:
            return out
        loads = self.loads(pi)
        for g in range(k):
            sel = fric.group == g
            out[:, :, g] = np.sum(self.viscous[:, sel], axis=1)
            out[:, :, k + g] = np.einsum("ne,nei->ni", loads[:, sel], self.coulomb[:, sel])
        return out


def _closure_force_maps(model: ChainModel, data: pin.Data) -> list[FloatArray]:
    """Per closure, the (3, rows) map of its λ rows to its linear force in base axes
    (:func:`rrs_pin.core.dynamics.closure_forces_as_external`)."""
    out = []
    for c, (fa, _), rows in zip(model.spec.closures, model.closure_frames, model.rows,
                                strict=True):  # fmt: skip
        nr = rows.stop - rows.start
        e = np.zeros((3, nr))
        if c.mask is None:
            e[:, :3] = np.eye(3)  # the force rows first (3 of a point, 6 of a weld)
        else:
            rot = data.oMf[fa].rotation
            for col, comp in enumerate(c.kept):
                if comp < 3:
                    e[:, col] = rot[:, comp]
        out.append(e)
    return out


def chain_regressor(
    mech: Mechanism,
    configuration: FloatArray,
    v: FloatArray,
    a: FloatArray,
    fric: ChainFriction,
) -> ChainRegressor:
    """The regressors at closed states ``(q, v, a)`` (N, nq/nv) of a mechanism's chain.

    Raises:
        UnsupportedChain: the chain has idle passive freedoms.
        SingularConfiguration: where the passive closure Jacobian is singular.
    """
    model = as_model(mech.chain)
    if model.idle_dof:
        raise UnsupportedChain(
            f"{mech.name} has {model.idle_dof} idle passive freedom(s): the identification "
            "regressor does not model them"
        )
    pm = model.pinocchio
    data = mech.chain.create_data()
    pdata = pm.createData()
    n = configuration.shape[0]
    n_par = 10 * (pm.njoints - 1)
    n_a, rows = model.n_actuated, model.n_rows
    entries = fric.entries
    ne = len(entries)
    w_all = np.empty((n, n_a, n_par))
    lam_all = np.empty((n, rows, n_par))
    vis = np.zeros((n, ne, n_a))
    cou = np.zeros((n, ne, n_a))
    fmap = np.zeros((n, ne, 3, rows))
    axis = np.zeros((n, ne, 3))
    msub = np.zeros((ne, n_par))
    # which closure's bodies each entry's subtree holds: +1 frame_a's body, -1 frame_b's
    side = np.zeros((ne, len(model.closure_frames)))
    for i, e in enumerate(entries):
        if e.kind == "closure":
            continue
        sub = set(int(j) for j in pm.subtrees[e.item])
        for j in sub:
            msub[i, 10 * (j - 1)] = 1.0
        for c, (fa, fb) in enumerate(model.closure_frames):
            side[i, c] = float(pm.frames[fa].parentJoint in sub) - float(
                pm.frames[fb].parentJoint in sub
            )
    act, pas = model.actuated_v, model.passive_v
    for k in range(n):
        q, vk = configuration[k], v[k]
        y = np.array(pin.computeJointTorqueRegressor(pm, pdata, q, vk, a[k]))
        update(model, data, q)
        jac = jacobian(model, data)
        g = basis(model, jac)
        w_all[k] = g.T @ y
        lam_all[k] = passive_solve_t(model, jac, y[pas])
        maps = _closure_force_maps(model, data.data)
        for i, e in enumerate(entries):
            w, dw = friction_rates(model, data, e, vk, g)
            proj = dw.T @ w
            vis[k, i] = proj
            cou[k, i] = e.arm * proj / np.sqrt(float(w @ w) + e.eps**2)
            if e.kind == "closure":
                r = model.rows[e.item]
                fmap[k, i, : r.stop - r.start, r] = np.eye(r.stop - r.start)
                continue
            for c, r in enumerate(model.rows):
                if side[i, c] != 0.0:
                    fmap[k, i, :, r] += side[i, c] * maps[c]
            if e.kind == "across":
                axis[k, i] = data.data.oMi[e.item].rotation @ joint_axis(pm.joints[e.item])
    gravity = np.array(pm.gravity.linear, dtype=float)
    qd = v[:, act]
    return ChainRegressor(w_all, lam_all, vis, cou, fmap, msub, axis, gravity, qd)


# ----------------------------------------------------------------------------- states
def chain_states(
    mech: Mechanism, x: FloatArray, xd: FloatArray, xdd: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Configurations, velocities and accelerations (N, nq/nv) of a main-coordinate motion,
    on the mechanism's branch (its IGM along the path).

    Raises:
        IdentificationDataError: a sample where the loops do not close.
    """
    from rrs_pin.analysis.ident_data import IdentificationDataError

    chain = mech.chain
    sol = mech.igm(x)
    if not np.all(sol.closed):
        k = int(np.argmax(~np.asarray(sol.closed)))
        raise IdentificationDataError(
            f"the loops of {mech.name} do not close at sample {k} (x = {np.round(x[k], 6)})"
        )
    data = chain.create_data()
    n = x.shape[0]
    nv = chain.model.nv
    v = np.empty((n, nv))
    a = np.empty((n, nv))
    for k in range(n):
        v[k], a[k] = chain.task_motion(data, sol.configuration[k], xd[k], xdd[k])
    return np.asarray(sol.configuration, dtype=float), v, a


def random_states(
    mech: Mechanism, n: int, seed: int = 0
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Random closed states near the home pose (random rates and accelerations)."""
    rng = np.random.default_rng(seed)
    home = mech.home()
    lo, hi = mech.coordinate_bounds()
    span = 0.05 * (hi - lo)
    x = np.empty((0, home.size))
    for _ in range(4):  # small poses around home, each solved from a cold start: keep few
        cand = home + rng.uniform(-1.0, 1.0, (n + n // 4, home.size)) * span
        x = np.concatenate([x, cand[np.asarray(mech.igm(cand).closed, dtype=bool)]])[:n]
        if x.shape[0] >= n:
            break
        span = 0.5 * span
    ang = np.asarray(mech.angular_coordinates)
    rate_scale = np.where(ang, 1.0, float(mech.chain.length_scale))
    xd = rng.normal(0.0, 1.0, x.shape) * rate_scale
    xdd = rng.normal(0.0, 3.0, x.shape) * rate_scale
    return chain_states(mech, x, xd, xdd)


def chain_base_parameters(
    mech: Mechanism, n_states: int = 120, seed: int = 0, rtol: float = 1e-8
) -> BaseParameters:
    """Base parameters of a mechanism's chain (pivoted QR over random closed states)."""
    model = as_model(mech.chain)
    q, v, a = random_states(mech, n_states, seed)
    empty = ChainFriction([], [], np.zeros(0, dtype=np.intp), np.zeros(0))
    w = chain_regressor(mech, q, v, a, empty).W
    return base_parameters_of(
        w.reshape(-1, w.shape[-1]), chain_priority(model), chain_standard_names(model), rtol
    )


def nominal_parameters(mech: Mechanism) -> FloatArray:
    """The standard parameters of the mechanism's chain (its Pinocchio inertias)."""
    return standard_parameters(mech.chain.model)
