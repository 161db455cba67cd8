"""Inverse dynamics, friction and statics of a closed chain.

- :func:`inverse_dynamics`: projected RNEA, ``τ = rnea(q, v, a)`` on the open tree, then
  ``J_pᵀ λ = τ_p`` and ``τ_a = τ_a,tree − J_aᵀ λ`` (``= Gᵀ τ``); redundant closures share
  their load by minimum norm. ``λ`` is the force (and moment) body ``b`` exerts on body ``a``
  at the closure point, base axes (a masked closure: its kept components, in the axes of its
  ``frame_a``).
- :func:`statics`: the same at rest, with a wrench on the end-effector frame.
- :func:`friction_efforts`: SPEC §6's law per joint and per closure, declared by the loop file
  (:class:`~rrs_pin.core.loops.FrictionSpec`): ``M_f = −(c w + μ_j (d/2) F w/√(|w|² + ε²))``
  with ``w`` the joint's relative rate and ``F`` the load it transmits, computed from the
  frictionless closure forces as the paper does (an RNEA pass at rest with the closure forces
  as external forces, link inertia neglected): the radial load of a revolute joint, the
  force of a spherical joint or closure, the force across a slider. The drive efforts follow
  from virtual power, ``Q_f = −Σ (∂w/∂q̇_a)ᵀ M_f`` with ``v = G q̇_a``.

The pipeline along a motion of the main coordinates is :mod:`rrs_pin.core.motion`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrs_pin.core.closure import jacobian, lstsq, update
from rrs_pin.core.data import ClosedChainData
from rrs_pin.core.exceptions import SingularConfiguration
from rrs_pin.core.loops import FrictionSpec, JointFriction
from rrs_pin.core.matrices import basis, passive_solve_t
from rrs_pin.core.model import ChainModel, FloatArray
from rrs_pin.core.task import frame_jacobian

__all__ = [
    "FrictionEntry",
    "check_idle_balance",
    "closure_forces_as_external",
    "friction_efforts",
    "friction_entries",
    "friction_rates",
    "idle_directions",
    "inverse_dynamics",
    "joint_axis",
    "statics",
]


def inverse_dynamics(
    model: ChainModel, data: ClosedChainData, q: ArrayLike, v: ArrayLike, a: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Actuated efforts and closure forces by projected RNEA (see the module).

    ``(q, v, a)`` must be a closed motion (:func:`~rrs_pin.core.kinematics.actuated_motion`,
    :func:`~rrs_pin.core.kinematics.task_motion`).

    Returns:
        ``(tau_a, lam)``: actuated efforts (n_a,) [N·m or N]; closure forces (n_rows,)
        [N, N·m], the force (and moment) body ``b`` exerts on body ``a``, base axes
        (a masked closure: its kept components, ``frame_a`` axes).

    Raises:
        SingularConfiguration: the passive closure Jacobian does not have full column rank.
    """
    qq = np.asarray(q, dtype=float)
    tau = pin.rnea(
        model.pinocchio, data.data, qq, np.asarray(v, dtype=float), np.asarray(a, dtype=float)
    )
    update(model, data, qq)
    jac = jacobian(model, data)
    if model.idle_dof:
        tau = _balance_idle(model, data, qq, jac, np.array(tau))
    # passive rows: J_pᵀ λ = τ_p; actuated rows: τ_a = τ_a,tree − J_aᵀ λ (= Gᵀ τ)
    lam = passive_solve_t(model, jac, tau[model.passive_v])
    tau_a = tau[model.actuated_v] - jac[:, model.actuated_v].T @ lam
    return tau_a, lam


def idle_directions(model: ChainModel, jac: FloatArray) -> FloatArray:
    """The ``model.idle_dof`` idle passive freedoms (nv × k): the passive velocity directions
    the closures leave free with the actuators locked (orthonormal)."""
    n = np.zeros((model.nv, model.idle_dof))
    j_p = jac[:, model.passive_v]
    _, _, vt = np.linalg.svd(j_p)
    n[model.passive_v, :] = vt[j_p.shape[1] - model.idle_dof :].T
    return n


def check_idle_balance(model: ChainModel, jac: FloatArray, tau: FloatArray) -> None:
    """Refuse a load ``τ`` (nv,) of the tree that an idle freedom would have to hold at rest.

    Raises:
        SingularConfiguration: ``Nᵀ τ`` is not zero (the freedom would move on its own).
    """
    miss = float(np.max(np.abs(idle_directions(model, jac).T @ tau), initial=0.0))
    if miss > 1e-7 * max(1.0, float(np.max(np.abs(tau), initial=0.0))):
        raise SingularConfiguration(
            "constraint",
            0.0,
            what=f"an idle passive freedom loaded by {miss:.3e} N·m (or N), which it cannot hold",
        )


def _balance_idle(
    model: ChainModel, data: ClosedChainData, q: FloatArray, jac: FloatArray, tau: FloatArray
) -> FloatArray:
    """``τ`` of the tree with the idle freedoms' acceleration that their own equation
    demands (``Nᵀ (τ + M N α) = 0``: no closure force or drive acts along them), so the
    dynamics stays exact where the velocities leave them out (minimum norm)."""
    n = idle_directions(model, jac)
    mass = pin.crba(model.pinocchio, data.data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    mn = mass @ n
    alpha, _ = lstsq(n.T @ mn, -(n.T @ tau))
    return np.asarray(tau + mn @ alpha)


def statics(
    model: ChainModel, data: ClosedChainData, q: ArrayLike, wrench: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray]:
    """Holding efforts and closure forces at rest under gravity and an external wrench.

    Args:
        q: a closed configuration.
        wrench: ``(F, M)`` (6,) [N, N·m] applied to the end-effector body at the origin of
            the end-effector frame, base axes (default none).

    Returns:
        ``(tau_a, lam)`` as :func:`inverse_dynamics`: the efforts that hold the chain.

    Raises:
        ValueError: a wrench without an end-effector frame, or of the wrong shape.
        SingularConfiguration: the passive closure Jacobian does not have full column rank.
    """
    qq = np.asarray(q, dtype=float)
    gen = np.array(pin.computeGeneralizedGravity(model.pinocchio, data.data, qq))
    update(model, data, qq)
    if wrench is not None:
        w = np.asarray(wrench, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise ValueError(f"wrench must be 6 finite numbers (F, M), got {wrench!r}")
        if model.end_effector_frame < 0:
            raise ValueError("a wrench needs the loop file's end_effector frame")
        gen -= frame_jacobian(model, data, model.end_effector_frame).T @ w
    jac = jacobian(model, data)
    lam = passive_solve_t(model, jac, gen[model.passive_v])
    return gen[model.actuated_v] - jac[:, model.actuated_v].T @ lam, lam


def closure_forces_as_external(
    model: ChainModel, data: ClosedChainData, lam: FloatArray
) -> list[pin.Force]:
    """Closure forces as Pinocchio external forces (per joint, joint frame) at the current
    placements: ``+λ`` on ``frame_a``'s body, ``−λ`` on ``frame_b``'s, at the closure point."""
    pm, d = model.pinocchio, data.data
    fext = [pin.Force.Zero() for _ in range(pm.njoints)]
    blocks = zip(model.spec.closures, model.closure_frames, model.rows, strict=True)
    for c, (fa, fb), rows in blocks:
        f = np.zeros(6)
        points = (d.oMf[fa].translation, d.oMf[fb].translation)
        if c.mask is None:
            f[: rows.stop - rows.start] = lam[rows]
        else:  # frame_a's axes; the force acts at p_b on both bodies (Jᵀλ, rrs_pin.core.closure)
            ma, mb = d.oMf[fa], d.oMf[fb]
            loc = np.zeros(6)
            loc[list(c.kept)] = lam[rows]
            f[:3] = ma.rotation @ loc[:3]
            if c.kind == "6d":
                f[3:] = ma.rotation @ (pin.Jlog3(mb.rotation.T @ ma.rotation).T @ loc[3:])
            points = (mb.translation, mb.translation)
        for fid, sign, p in ((fa, 1.0, points[0]), (fb, -1.0, points[1])):
            world = pin.Force(sign * f[:3], sign * (f[3:] + np.cross(p, f[:3])))
            j = pm.frames[fid].parentJoint
            fext[j] = fext[j] + d.oMi[j].actInv(world)
    return fext


def joint_axis(jm: pin.JointModel) -> FloatArray:
    """The axis of a revolute or prismatic joint, in its joint frame."""
    short = jm.shortname()
    for tail, axis in (("X", (1.0, 0.0, 0.0)), ("Y", (0.0, 1.0, 0.0)), ("Z", (0.0, 0.0, 1.0))):
        if short.endswith(tail):
            return np.array(axis)
    return np.asarray(jm.extract().axis, dtype=float)


class FrictionEntry(NamedTuple):
    """One joint or closure that carries friction (:func:`friction_entries`).

    Attributes:
        kind: ``"across"`` (a 1-dof revolute or prismatic joint: the load is the force across
            its axis), ``"force"`` (a spherical tree joint: the load is its force) or
            ``"closure"`` (a ``"3d"`` closure: the load is its closure force).
        item: the joint id, or the closure index.
        friction: the joint's friction data.
        eps: its Coulomb smoothing [rad/s or m/s].
    """

    kind: str
    item: int
    friction: JointFriction
    eps: float

    @property
    def arm(self) -> float:
        """``d/2`` of a pin or ball [m] (1 for a slider): the Coulomb effort is
        ``μ_j · arm · F``."""
        return 0.5 * self.friction.d if self.friction.d is not None else 1.0


def friction_entries(model: ChainModel, friction: FrictionSpec) -> list[FrictionEntry]:
    """The joints and closures of ``model`` that carry friction under ``friction``, in the
    order :func:`friction_efforts` sums them (tree joints by id, then the closures)."""
    pm = model.pinocchio
    out = []
    for jid in range(1, pm.njoints):
        jf = friction.joint(str(pm.names[jid]))
        if jf is None:
            continue
        jm = pm.joints[jid]
        short = jm.shortname()
        eps = jf.eps if jf.eps is not None else friction.eps
        if jm.nv == 1 and short.startswith(("JointModelR", "JointModelP")):
            out.append(FrictionEntry("across", jid, jf, eps))
        elif short.startswith("JointModelSpherical"):
            out.append(FrictionEntry("force", jid, jf, eps))
    for k, cl in enumerate(model.spec.closures):
        jf = friction.closures[k] if friction.closures else None
        if jf is None or cl.kind != "3d":
            continue
        out.append(FrictionEntry("closure", k, jf, jf.eps if jf.eps is not None else friction.eps))
    return out


def friction_rates(
    model: ChainModel, data: ClosedChainData, entry: FrictionEntry, v: FloatArray, g: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``(w, ∂w/∂q̇_a)`` of a friction entry at the placements in ``data``: the joint's
    relative rate and its map from the actuated rates (``v = G q̇_a``)."""
    if entry.kind == "closure":
        fa, fb = model.closure_frames[entry.item]
        jw = (frame_jacobian(model, data, fa) - frame_jacobian(model, data, fb))[3:]
        return jw @ v, jw @ g
    jm = model.pinocchio.joints[entry.item]
    iv, nv = jm.idx_v, jm.nv
    return v[iv : iv + nv], g[iv : iv + nv]


def friction_efforts(
    model: ChainModel,
    data: ClosedChainData,
    q: FloatArray,
    v: FloatArray,
    lam: FloatArray,
    friction: FrictionSpec,
) -> tuple[FloatArray, float]:
    """Friction drive efforts ``Q_f`` (n_a,) and the dissipated power [W] at one state.

    Args:
        q, v: a closed state; lam: its frictionless closure forces
            (:func:`inverse_dynamics`); friction: the joint friction (``model.friction`` for
            the loop file's).

    After the call ``data.data.f`` holds the joint forces of the loads.
    """
    pm = model.pinocchio
    zeros = np.zeros(pm.nv)
    update(model, data, q)  # placements + Jacobians at q
    g = basis(model, jacobian(model, data))
    fext = closure_forces_as_external(model, data, lam)
    pin.rnea(pm, data.data, q, zeros, zeros, fext)
    qf = np.zeros(model.n_actuated)
    power = 0.0
    for entry in friction_entries(model, friction):
        w, dw = friction_rates(model, data, entry, v, g)
        if entry.kind == "closure":
            load = float(np.linalg.norm(lam[model.rows[entry.item]]))  # the kept force rows
        else:
            f = data.data.f[entry.item]
            if entry.kind == "across":
                axis = joint_axis(pm.joints[entry.item])
                load = float(np.linalg.norm(f.linear - (f.linear @ axis) * axis))
            else:
                load = float(np.linalg.norm(f.linear))
        jf = entry.friction
        coef = jf.effective_mu * entry.arm
        m_f = -(jf.c * w + coef * load * w / np.sqrt(float(w @ w) + entry.eps**2))
        qf -= dw.T @ m_f
        power += float(m_f @ w)
    return qf, power
