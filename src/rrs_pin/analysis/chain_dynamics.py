"""Inverse dynamics and joint friction of any loaded closed chain (the generic path).

The algorithms live in the core: :mod:`rrs_pin.core.dynamics` (projected RNEA, friction,
statics) and :mod:`rrs_pin.core.motion` (along a motion), re-exported here. This module adds
the design's friction data (:class:`~rrs_pin.mechanisms.rrs.design.Friction`, SPEC §6) as the
core's per-joint :class:`~rrs_pin.core.loops.FrictionSpec`:

- actuated revolute joints: ``c_R``, ``d_R``; passive revolute joints: ``c_r``, ``d_r``;
- spherical joints (tree ``SPHERICAL`` joints, and every ``"3d"`` closure): ``c_s``, ``d_s``;

with ``μ``, ``s`` and ``ε`` of the design; for the symmetric 3-RRS the loads are exactly
SPEC's ``F`` of ``B_i``, ``C_i`` and ``A_i``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrs_pin.analysis.budget import require
from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.closed_chain import ClosedChainData, FloatArray
from rrs_pin.core.dynamics import closure_forces_as_external as _external
from rrs_pin.core.dynamics import friction_efforts
from rrs_pin.core.loops import FrictionSpec, JointFriction
from rrs_pin.core.model import ChainModel, as_model
from rrs_pin.core.motion import CHAIN_FLAG_COLUMNS, ChainDynamicsResult, chain_motion
from rrs_pin.core.motion import chain_inverse_dynamics as _chain_inverse_dynamics
from rrs_pin.mechanisms.rrs.design import Friction

__all__ = [
    "CHAIN_FLAG_COLUMNS",
    "ChainDynamicsResult",
    "chain_friction",
    "chain_inverse_dynamics",
    "chain_motion",
    "closure_forces_as_external",
    "design_friction",
]


def design_friction(chain: ChainModel | ClosedChainModel, friction: Friction) -> FrictionSpec:
    """The design's friction data as per-joint friction of a chain (see the module)."""
    model = as_model(chain)
    pm = model.pinocchio
    act = set(model.actuated_v.tolist())

    def joint(c: float, d: float) -> JointFriction:
        return JointFriction(c, friction.mu, friction.s, d)

    joints = []
    for jid in range(1, pm.njoints):
        jm = pm.joints[jid]
        short = jm.shortname()
        if jm.nv == 1 and short.startswith("JointModelR"):
            jf = (
                joint(friction.c_R, friction.d_R)
                if jm.idx_v in act
                else joint(friction.c_r, friction.d_r)
            )
        elif short.startswith("JointModelSpherical"):
            jf = joint(friction.c_s, friction.d_s)
        else:
            continue
        joints.append((str(pm.names[jid]), jf))
    closures = tuple(
        joint(friction.c_s, friction.d_s) if c.kind == "3d" else None for c in model.spec.closures
    )
    return FrictionSpec(tuple(joints), closures, friction.epsilon())


def closure_forces_as_external(
    chain: ChainModel | ClosedChainModel, data: ClosedChainData, lam: FloatArray
) -> list[pin.Force]:
    """:func:`rrs_pin.core.dynamics.closure_forces_as_external` of a chain."""
    return _external(as_model(chain), data, lam)


def chain_friction(
    chain: ChainModel | ClosedChainModel,
    data: ClosedChainData,
    q: FloatArray,
    v: FloatArray,
    lam: FloatArray,
    friction: Friction | FrictionSpec,
) -> tuple[FloatArray, float]:
    """Friction drive efforts ``Q_f`` (n_a,) and the dissipated power [W] at one state
    (:func:`rrs_pin.core.dynamics.friction_efforts`; a design's data through
    :func:`design_friction`)."""
    spec = friction if isinstance(friction, FrictionSpec) else design_friction(chain, friction)
    return friction_efforts(as_model(chain), data, q, v, lam, spec)


def chain_inverse_dynamics(
    chain: ChainModel | ClosedChainModel,
    t: ArrayLike,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    friction: Friction | FrictionSpec | None = None,
    flags: bool = True,
) -> ChainDynamicsResult:
    """:func:`rrs_pin.core.motion.chain_inverse_dynamics` with the friction of a design
    (:func:`design_friction`) or of a loop file (``chain.friction``).

    Raises:
        ValueError: bad shapes.
        ClosureNotConverged: a sample the IGM does not reach.
        MemoryLimitExceeded: too many samples for the memory limit.
    """
    n = int(np.asarray(t).size)
    require("dynamics", n, f"the inverse dynamics of {n} samples", "use fewer samples")
    spec = design_friction(chain, friction) if isinstance(friction, Friction) else friction
    return _chain_inverse_dynamics(chain, t, x, xd, xdd, friction=spec, flags=flags)


# ----------------------------------------------------------------------------- benchmark
def benchmark(quick: bool = False) -> dict[str, float]:
    """Speed of the generic closed-chain path, against one bare ``pin.rnea`` of the paper
    model timed in the same run (best of several interleaved repeats).

    Returns:
        ``igm_generic_poses_per_s`` (the batched IGM from home of random poses, the paper URDF
        loaded as a generic chain: :meth:`~rrs_pin.core.chain.ClosedChainModel.igm_batch`),
        ``igm_generic_scalar_poses_per_s`` (the same poses by the scalar IGM one by one, the
        reference) and ``igm_generic_speedup`` (their ratio), ``igm_generic_path_poses_per_s``
        (the batched IGM along law 4, warm-started from solved samples) and
        ``igm_generic_path_speedup`` (over the scalar IGM along the path, each sample from the
        previous solution), ``igm_generic_grid_poses_per_s`` and ``igm_generic_grid_speedup``
        (the same over an (α, β) grid of ±0.3 rad at Z = 0.85 m, 21 × 21, 11 × 11 when
        quick; the reference walks the grid row by row from the previous point),
        ``id_generic_units_per_sample`` (projected inverse dynamics of one closed
        ``(q, v, a)``: efforts and closure forces), ``id_generic_pipeline_units_per_sample``
        (IGM continuation + task motion + inverse dynamics, per sample of law 4),
        ``forward_rhs_units`` (one right-hand side of the reduced forward dynamics of
        :mod:`rrs_pin.analysis.forward`, ``ReducedDynamics.evaluate`` as the integrator calls
        it, frictionless, along a sequence of nearby states of law 4),
        ``forward_rhs_units_generic`` (the same with the generic
        :class:`~rrs_pin.analysis.chain_forward.ReducedEngine` on the loaded chain),
        ``forward_rhs_units_constrained`` (one right-hand side of the generic
        :class:`~rrs_pin.core.constrained.ConstrainedEngine`, ``pin.constraintDynamics``, on
        the design's ``full`` URDF: rods with mass), ``forward_rhs_units_constrained_massless``
        (the same engine on the paper URDF, massless rods: the armature refinement, two calls),
        ``forward_projection_units`` (one projection of a state onto the closures, done once
        per integrator step), ``constraint_dynamics_units`` (the bare
        ``pin.constraintDynamics`` call inside the first), ``forward_run_speedup_constrained``
        (wall time of a 0.25 s run of the full URDF under constant efforts, DOP853 at 1e-10,
        with the reduced engine over the same run with the projected constrained engine) and
        ``rnea_call_us``.
    """
    import math
    import time
    from pathlib import Path

    from rrs_pin.analysis.chain_forward import ReducedEngine
    from rrs_pin.analysis.forward import ReducedDynamics
    from rrs_pin.analysis.projected_dynamics import closed_chain_model
    from rrs_pin.analysis.trajectory import paper_law, sample
    from rrs_pin.core.constrained import ConstrainedEngine
    from rrs_pin.mechanisms.rrs.design import Design
    from rrs_pin.mechanisms.rrs.urdf import loop_spec, urdf_string

    design = Design.paper()
    chain = ClosedChainModel.from_urdf(urdf_string(design), loop_spec(design))
    data = chain.create_data()
    n = 101 if quick else 401
    repeats = 3 if quick else 5
    t, mm = sample(paper_law(4), n)
    qs, vs, acc = chain_motion(chain, data, mm.x, mm.xd, mm.xdd)
    rng = np.random.default_rng(0)
    n_igm = 50 if quick else 300
    poses = np.column_stack(
        [
            rng.uniform(-0.4, 0.4, n_igm),
            rng.uniform(-0.4, 0.4, n_igm),
            rng.uniform(0.75, 0.88, n_igm),
        ]
    )
    model, pdata = chain.model, chain.model.createData()
    q0, v0, a0 = qs[n // 3].copy(), vs[n // 3].copy(), acc[n // 3].copy()
    calls = 5000 if quick else 50000
    rrs = closed_chain_model(design, "paper")
    dyn = ReducedDynamics(rrs, qs[0], friction=False)
    qa, qda = qs[:, chain.actuated_q], vs[:, chain.actuated_v]
    zero = np.zeros(3)

    def bare() -> None:
        for _ in range(calls):
            pin.rnea(model, pdata, q0, v0, a0)

    def ident() -> None:
        for j in range(n):
            chain.inverse_dynamics(data, qs[j], vs[j], acc[j])

    def pipeline() -> None:
        chain_inverse_dynamics(chain, t, mm.x, mm.xd, mm.xdd, flags=False)

    def igm() -> None:
        chain.igm_batch(data, poses)

    home = chain.home(data)

    def igm_scalar() -> None:  # the reference: the scalar IGM pose by pose, from home
        for x in poses:
            chain.igm(data, x, home, raise_on_failure=False, check_limits=False)

    path = mm.x
    side = 11 if quick else 21
    ang = np.linspace(-0.3, 0.3, side)
    grid = np.stack([*np.meshgrid(ang, ang, indexing="ij"), np.full((side, side), 0.85)], -1)

    def igm_path() -> None:
        chain.igm_batch(data, path, warm_start=True)

    def igm_grid() -> None:
        chain.igm_batch(data, grid, warm_start=True)

    def scalar_path(xs: FloatArray) -> None:  # each pose from the previous solution
        prev = home
        for x in xs:
            sol = chain.igm(data, x, prev, raise_on_failure=False, check_limits=False)
            if not sol.converged and prev is not home:
                sol = chain.igm(data, x, home, raise_on_failure=False, check_limits=False)
            prev = sol.q if sol.converged else prev

    def forward() -> None:
        dyn.reset(qs[0])
        for j in range(n):
            dyn.evaluate(float(t[j]), qa[j], qda[j], lambda *_: zero, reactions=False)

    engine = ReducedEngine(chain, qs[0])
    full = ClosedChainModel.from_urdf(urdf_string(design, "full"), loop_spec(design))
    fqs, fvs, _ = chain_motion(full, full.create_data(), mm.x, mm.xd, mm.xdd)
    con = ConstrainedEngine(full)
    kkt = ConstrainedEngine(chain)
    fy = np.array([con.initial_state(fqs[j], fvs[j][full.actuated_v]) for j in range(n)])
    ky = np.array([kkt.initial_state(qs[j], vs[j][chain.actuated_v]) for j in range(n)])
    tau3 = np.array([1.0, -0.5, 0.5])
    nq = full.model.nq

    def constrained() -> None:
        for j in range(n):
            con.rhs(float(t[j]), fy[j], tau3)

    def constrained_kkt() -> None:
        for j in range(n):
            kkt.rhs(float(t[j]), ky[j], tau3)

    def projection() -> None:
        for j in range(n):
            con.project(fy[j])

    from rrs_pin.core.forward import simulate_chain

    t_run = np.linspace(0.0, 0.25, 11)
    red_full = ReducedEngine(full, fqs[0])

    def run_reduced() -> None:
        y0 = red_full.initial_state(fqs[0], fvs[0][full.actuated_v])
        simulate_chain(red_full, lambda *_: tau3, t_run, y0)

    def run_constrained() -> None:
        y0 = con.initial_state(fqs[0], fvs[0][full.actuated_v])
        simulate_chain(con, lambda *_: tau3, t_run, y0)

    def bare_cd() -> None:
        for j in range(n):
            con.accelerations(fy[j][:nq], fy[j][nq:], tau3)

    def forward_generic() -> None:
        engine.anchor(qs[0])
        for j in range(n):
            engine.rhs(float(t[j]), np.concatenate([qa[j], qda[j]]), zero)

    runs = (
        ("bare", bare),
        ("id", ident),
        ("pipe", pipeline),
        ("igm", igm),
        ("igm_s", igm_scalar),
        ("igm_path", igm_path),
        ("igm_path_s", lambda: scalar_path(path)),
        ("igm_grid", igm_grid),
        ("igm_grid_s", lambda: scalar_path(grid.reshape(-1, 3))),
        ("fwd", forward),
        ("fwd_g", forward_generic),
        ("con", constrained),
        ("kkt", constrained_kkt),
        ("proj", projection),
        ("cd", bare_cd),
        ("run_red", run_reduced),
        ("run_con", run_constrained),
    )
    best = dict.fromkeys([k for k, _ in runs], math.inf)
    for _ in range(repeats):
        for key, fn in runs:
            t0 = time.perf_counter()
            fn()
            best[key] = min(best[key], time.perf_counter() - t0)
    unit = best["bare"] / calls
    _ = Path
    return {
        "igm_generic_poses_per_s": n_igm / best["igm"],
        "igm_generic_scalar_poses_per_s": n_igm / best["igm_s"],
        "igm_generic_speedup": best["igm_s"] / best["igm"],
        "igm_generic_path_poses_per_s": len(path) / best["igm_path"],
        "igm_generic_path_speedup": best["igm_path_s"] / best["igm_path"],
        "igm_generic_grid_poses_per_s": grid[..., 0].size / best["igm_grid"],
        "igm_generic_grid_speedup": best["igm_grid_s"] / best["igm_grid"],
        "id_generic_units_per_sample": best["id"] / n / unit,
        "id_generic_pipeline_units_per_sample": best["pipe"] / n / unit,
        "forward_rhs_units": best["fwd"] / n / unit,
        "forward_rhs_units_generic": best["fwd_g"] / n / unit,
        "forward_rhs_units_constrained": best["con"] / n / unit,
        "forward_rhs_units_constrained_massless": best["kkt"] / n / unit,
        "forward_projection_units": best["proj"] / n / unit,
        "constraint_dynamics_units": best["cd"] / n / unit,
        "forward_run_speedup_constrained": best["run_red"] / best["run_con"],
        "rnea_call_us": unit * 1e6,
    }
