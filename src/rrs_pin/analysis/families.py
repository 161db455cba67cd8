"""The two types of guided mechanisms compared (paper eq. 1-18): 3-RRS, 3-PRS (type "a") and
3-RSP (type "b") on the same tools.

- :func:`main_coordinates`: the 20-Jacobian analysis over poses sampled by the DGM;
- :func:`section`, :func:`area_scan`: IGM workspace sections "αβ" and their areas;
- :func:`classify`, :func:`home_margin`: singularity types 1/2/3 and the singularity-free
  margin around the level home pose;
- :func:`law_dynamics`: inverse dynamics with friction along a law (projected RNEA on the
  closed chain of the URDF + loop file; friction loads from the closure forces);
- :func:`compare`: the table of the report section "The two types compared".
"""

from __future__ import annotations

import io
import math
import time
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from rrs_pin.analysis.budget import require
from rrs_pin.analysis.trajectory import PaperLaw, sample
from rrs_pin.mechanisms.guided.implicit import CoordinateAnalysis, coordinate_analysis
from rrs_pin.mechanisms.registry import FAMILIES, family

# A family's accelerated mechanism: the one interface plus its family methods
# (rrs_pin.mechanisms.guided.family.FamilyMethods).
Mechanism = Any
MECHANISMS = tuple(FAMILIES)
mechanism = family

__all__ = [
    "FamilyDynamics",
    "Section",
    "area_scan",
    "benchmark",
    "classify",
    "comparable_law",
    "compare",
    "grid_sections",
    "home_margin",
    "law_dynamics",
    "main_coordinates",
    "section",
    "singularity_meaning",
]

FloatArray = NDArray[np.float64]


def singularity_meaning(name: str) -> dict[str, str]:
    """What singularity types 1, 2 and 3 mean for a family (its mechanism says)."""
    return dict(family(name).singularity_meaning)


# ----------------------------------------------------------------------------- coordinates
def sample_poses(
    mech: Mechanism, n: int = 2000, seed: int = 0, spread: float = 0.35
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses of the home assembly mode sampled through the DGM: ``(pose6, q, u)`` (home first).

    The actuated coordinates are drawn uniformly within ``spread`` of the stroke around home.
    """
    rng = np.random.default_rng(seed)
    lo, hi = mech.q_limits
    span = spread * (hi - lo)
    q = mech.q_home + rng.uniform(-span, span, (12 * n, 3))
    q = np.clip(q, lo, hi)
    q = np.vstack([mech.q_home, q])
    pose, u, ok = mech.pose_dgm(q)
    poses = mech.poses(pose[:, 3], pose[:, 4], pose[:, 2])
    same = ok & poses.valid_real & np.all(np.abs(poses.q - q) < 1e-7, axis=-1)
    keep = np.flatnonzero(same)[:n]
    return pose[keep], q[keep], u[keep]


def main_coordinates(mech: Mechanism, n: int = 2000, seed: int = 0) -> CoordinateAnalysis:
    """The 20-Jacobian analysis (eq. 11/15-17) over DGM-sampled poses of the home branch."""
    pose, q, u = sample_poses(mech, n, seed)
    return coordinate_analysis(mech.implicit_rows(pose, q, u), mech.angle_scale)


# ----------------------------------------------------------------------------- workspace
class Section(NamedTuple):
    """An "αβ" section at height z: grids [rad] and validity masks."""

    z: float
    alpha: FloatArray
    beta: FloatArray
    valid_real: NDArray[np.bool_]
    valid_ideal: NDArray[np.bool_]
    step: float

    def area_deg2(self, real: bool = True) -> float:
        """Section area [deg²]."""
        mask = self.valid_real if real else self.valid_ideal
        return float(np.count_nonzero(mask)) * math.degrees(self.step) ** 2

    def inscribed_radius(self, real: bool = True) -> float:
        """Radius of the largest disc centred on (0, 0) inside the section [rad]."""
        mask = self.valid_real if real else self.valid_ideal
        if not mask[mask.shape[0] // 2, mask.shape[1] // 2]:
            return 0.0
        rr = np.hypot(self.alpha[:, None], self.beta[None, :])
        out = rr[~mask]
        return float(out.min()) if out.size else float(rr.max())


def section(
    mech: Mechanism, z: float, step: float = math.radians(1.0), half: float = math.radians(70)
) -> Section:
    """IGM workspace section at height ``z`` on a square grid of ±``half`` [rad]."""
    n = round(half / step)
    g = np.arange(-n, n + 1, dtype=float) * step
    sol = mech.poses(g[:, None], g[None, :], z)
    return Section(float(z), g, g, sol.valid_real, sol.valid_ideal, step)


def grid_sections(
    mech: Mechanism, alpha: FloatArray, beta: FloatArray, zs: FloatArray, real: bool = True
) -> list[dict[str, Any]]:
    """IGM sections on a rectangular ``(α, β)`` grid [rad] at each ``Z`` [m]: valid mask,
    point count and area [deg², rad²] (grid steps from the first two values)."""
    da = float(alpha[1] - alpha[0]) if alpha.size > 1 else 0.0
    db = float(beta[1] - beta[0]) if beta.size > 1 else 0.0
    out = []
    for z in np.asarray(zs, dtype=float):
        sol = mech.poses(alpha[:, None], beta[None, :], z)
        mask = sol.valid_real if real else sol.valid_ideal
        n = int(np.count_nonzero(mask))
        out.append(
            {
                "Z": float(z),
                "points": n,
                "area_rad2": n * da * db,
                "area_deg2": n * math.degrees(da) * math.degrees(db),
                "mask": mask,
            }
        )
    return out


def area_scan(
    mech: Mechanism, n_z: int = 24, step: float = math.radians(2.0)
) -> tuple[FloatArray, FloatArray]:
    """Real-joint section areas [deg²] at ``n_z`` heights around the family's home (±0.35 m)."""
    zs = mech.z_home + np.linspace(-0.35, 0.35, n_z)
    zs = zs[zs > 0.02]
    areas = np.array([section(mech, float(z), step).area_deg2() for z in zs])
    return zs, areas


# ----------------------------------------------------------------------------- singularities
def classify(det_a: Any, det_b: Any, tol_a: float = 1e-9, tol_b: float = 1e-9) -> NDArray[np.int_]:
    """Singularity type per pose: 0 regular, 1 (det B = 0), 2 (det A = 0), 3 (both)."""
    a = np.abs(np.asarray(det_a, dtype=float)) <= tol_a
    b = np.abs(np.asarray(det_b, dtype=float)) <= tol_b
    return np.where(a & b, 3, np.where(b, 1, np.where(a, 2, 0)))


class Margin(NamedTuple):
    """Singularity-free margins around the level home pose.

    Attributes:
        orientation: smallest tilt ``√(α² + β²)`` at ``Z_home`` reaching a singularity [rad]
            (NaN if every ray leaves the workspace first); kind: its type (1, 2, 3) or 0.
        z_down, z_up: distance along the level line to the first singularity below/above
            home [m] (NaN if the workspace ends first); kind_down, kind_up: its type.
    """

    orientation: float
    kind: int
    z_down: float
    kind_down: int
    z_up: float
    kind_up: int


def _path_event(
    mech: Mechanism, path: Any, ts: FloatArray, ref: tuple[float, float], rel: float = 1e-3
) -> tuple[float, int]:
    """First singularity along ``path(t)`` (poses (α, β, Z)) for ``t`` in ``ts``.

    An event is a sign change of det A or det B, or the end of the home working mode; the
    first one is refined by bisection (1e-10) and classified by ``|det|/|det_home| < rel``:
    1 (det B), 2 (det A), 3 (both), 0 (a workspace limit, not a singularity).
    """

    def state(t: Any) -> tuple[Any, Any, Any]:
        a, b, z = path(np.asarray(t, dtype=float))
        da, db = mech.dets(a, b, z)
        ok = mech.poses(a, b, z).valid_ideal
        regular = ok & (np.sign(da) == np.sign(ref[0])) & (np.sign(db) == np.sign(ref[1]))
        return regular, da, db

    regular, _, _ = state(ts)
    bad = np.flatnonzero(~regular)
    if bad.size == 0:
        return math.nan, 0
    k = int(bad[0])
    lo, hi = (0.0 if k == 0 else float(ts[k - 1])), float(ts[k])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if bool(state(mid)[0]):
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-10:
            break
    _, da, db = state(lo)
    sa = abs(float(da)) < rel * abs(ref[0])
    sb = abs(float(db)) < rel * abs(ref[1])
    kind = 3 if (sa and sb) else 1 if sb else 2 if sa else 0
    return (lo, kind) if kind else (math.nan, 0)


def home_margin(
    mech: Mechanism,
    n_dir: int = 36,
    step: float = math.radians(0.5),
    max_tilt: float = math.radians(70),
    dz: float = 1e-3,
) -> Margin:
    """Singularity-free margins around the level home pose (tilt rays and the level line)."""
    ref = tuple(float(v) for v in mech.dets(0.0, 0.0, mech.z_home))
    radii = np.arange(1, int(max_tilt / step) + 1) * step
    best, kind = math.nan, 0
    for phi in np.linspace(0.0, 2 * math.pi, n_dir, endpoint=False):
        c, s_ = math.cos(phi), math.sin(phi)

        def ray(t: Any, c: float = c, s_: float = s_) -> tuple[Any, Any, Any]:
            return t * c, t * s_, np.full(np.shape(t), mech.z_home)

        r, k = _path_event(mech, ray, radii, ref)  # type: ignore[arg-type]
        if k and not r >= best:
            best, kind = r, k
    res: list[tuple[float, int]] = []
    for sign in (-1.0, 1.0):
        dzs = np.arange(1, 800) * dz
        dzs = dzs[mech.z_home + sign * dzs > 1e-3]

        def level(t: Any, sign: float = sign) -> tuple[Any, Any, Any]:
            return np.zeros(np.shape(t)), np.zeros(np.shape(t)), mech.z_home + sign * t

        res.append(_path_event(mech, level, dzs, ref))  # type: ignore[arg-type]
    return Margin(best, kind, res[0][0], res[0][1], res[1][0], res[1][1])


# ----------------------------------------------------------------------------- dynamics
class ChainState(NamedTuple):
    """A closed motion state of the chain: ``q``, ``v``, ``a`` (``J v = 0``, ``J a + J̇ v = 0``)."""

    q: FloatArray
    v: FloatArray
    a: FloatArray


class FamilyDynamics(NamedTuple):
    """Inverse dynamics along a law (arrays over the N samples).

    Attributes:
        t: times [s]; x: main coordinates (N, 3); qa, qad: actuated coordinates and rates.
        Q: frictionless actuator efforts (projected RNEA) [N·m or N]; Qf: friction efforts;
        Qm = Q + Qf. lam: closure forces (N, 3, 3) [N] (force of the platform side on the leg
        side of each sphere). kinetic, potential: energies [J]. in_real: real-joint samples.
        states: the Pinocchio states used.
    """

    t: FloatArray
    x: FloatArray
    qa: FloatArray
    qad: FloatArray
    Q: FloatArray
    Qf: FloatArray
    Qm: FloatArray
    lam: FloatArray
    kinetic: FloatArray
    potential: FloatArray
    in_real: NDArray[np.bool_]
    states: list[ChainState]

    def to_csv(self) -> str:
        """CSV of the samples: t, α, β, Z, q_i, q̇_i, Q_i, Qf_i, Qm_i (SI units)."""
        cols = ["t", "alpha", "beta", "Z"]
        for name in ("q", "qd", "Q", "Qf", "Qm"):
            cols += [f"{name}{i}" for i in (1, 2, 3)]
        table = np.column_stack([self.t, self.x, self.qa, self.qad, self.Q, self.Qf, self.Qm])
        buf = io.StringIO()
        np.savetxt(buf, table, delimiter=",", header=",".join(cols), comments="", fmt="%.12g")
        return buf.getvalue()

    def summary(self) -> dict[str, Any]:
        """Peaks [N·m or N], the energy balance residual of the frictionless efforts
        (``max |∫ Q·q̇ dt − ΔT − ΔV|``, cumulative Simpson) [J], the friction energy [J]."""
        from scipy.integrate import cumulative_simpson

        work = cumulative_simpson(np.sum(self.Q * self.qad, axis=1), x=self.t, initial=0.0)
        energy = self.kinetic + self.potential - self.kinetic[0] - self.potential[0]
        fric = cumulative_simpson(np.sum(self.Qf * self.qad, axis=1), x=self.t, initial=0.0)
        return {
            "samples": int(self.t.size),
            "peak_abs_Q": np.max(np.abs(self.Q), axis=0).tolist(),
            "peak_abs_Qf": np.max(np.abs(self.Qf), axis=0).tolist(),
            "peak_abs_Qm": np.max(np.abs(self.Qm), axis=0).tolist(),
            "energy_balance_residual_J": float(np.max(np.abs(work - energy))),
            "friction_energy_J": float(fric[-1]),
            "real_joint_fraction": float(np.mean(self.in_real)),
        }


def prismatic_friction(
    mech: Mechanism, data: Any, state: ChainState, basis: FloatArray
) -> FloatArray:
    """Drive efforts (n_a,) that overcome the friction of the prismatic joints.

    ``f = −(c_p w + μ_p F w/√(w² + ε_p²))`` per prismatic joint, ``w`` its rate [m/s] and ``F``
    the force it transmits across its axis, read from the joint forces of the RNEA at rest
    with the closure forces applied that :func:`~rrs_pin.analysis.chain_dynamics.chain_friction`
    has just run (call it first); ``Q_f = −Gᵀ Σ W_jᵀ f_j`` by virtual power. The core's friction
    covers revolute and spherical joints; this adds the families' sliders and guides.
    """
    d = mech.design
    model, pdata = mech.chain.model, data.data
    out = np.zeros(basis.shape[1])
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if not jm.shortname().startswith("JointModelP"):
            continue
        axis = (
            np.asarray(jm.extract().axis, dtype=float)
            if jm.shortname().endswith("Unaligned")
            else np.eye(3)["XYZ".index(jm.shortname()[-1])]
        )
        f = pdata.f[jid].linear
        across = float(np.linalg.norm(f - (f @ axis) * axis))
        w = float(state.v[jm.idx_v])
        force = -(d.c_p * w + d.mu_p * across * w / math.sqrt(w * w + d.eps_p**2))
        out -= basis[jm.idx_v] * force
    return out


def friction_efforts(mech: Mechanism, data: Any, state: ChainState, lam: FloatArray) -> FloatArray:
    """``Q_f`` (n_a,) of every joint: the core's revolute and spherical friction
    (:func:`~rrs_pin.analysis.chain_dynamics.chain_friction`, loads from the closure forces)
    plus :func:`prismatic_friction`."""
    from rrs_pin.analysis.chain_dynamics import chain_friction

    ch = mech.chain
    qf, _ = chain_friction(ch, data, state.q, state.v, lam, mech.design.friction)
    return qf + prismatic_friction(mech, data, state, ch.null_space_basis(data, state.q))


def comparable_law(
    mech: Mechanism,
    k: int = 2,
    step: float = math.radians(2.0),
    scan: tuple[FloatArray, FloatArray] | None = None,
) -> PaperLaw:
    """The paper's law ``k`` scaled to the family's workspace.

    ``Z`` = the height of the largest real-joint section; amplitude = ``min(π/6, 0.8 r_in)``
    with ``r_in`` the largest tilt disc around (0, 0) inside that section. ``scan``: the
    ``area_scan(mech, step=step)`` already computed, if any (it is the costly part).
    """
    zs, areas = scan if scan is not None else area_scan(mech, step=step)
    z = float(np.median(zs[areas >= 0.995 * areas.max()]))  # middle of a plateau
    r_in = section(mech, z, step).inscribed_radius(real=True)
    return PaperLaw(k, z=z, amplitude=min(math.pi / 6.0, 0.8 * r_in))


def law_dynamics(
    mech: Mechanism, law: PaperLaw, n: int = 201, friction: bool = True
) -> FamilyDynamics:
    """Projected RNEA (+ friction by virtual power) along a law, 3-PRS or 3-RSP.

    Raises:
        OutOfWorkspace: a sample has no closure on the home branch.
    """
    from rrs_pin.core.exceptions import OutOfWorkspace

    require("dynamics", n, f"the inverse dynamics of {n} samples", "use fewer --samples")
    t, mm = sample(law, n)
    sol = mech.poses(mm.x[:, 0], mm.x[:, 1], mm.x[:, 2])
    bad = ~np.all(np.isfinite(sol.q), axis=-1) | ~sol.valid_ideal
    if np.any(bad):
        j = int(np.argmax(bad))
        raise OutOfWorkspace(mm.x[j], 1, "delta", f"sample {j} of the law")
    ch = mech.chain
    data = ch.create_data()
    ns = len(t)
    Q = np.zeros((ns, 3))
    Qf = np.zeros((ns, 3))
    lam = np.zeros((ns, 3, 3))
    kin = np.zeros(ns)
    pot = np.zeros(ns)
    states = []
    configs = mech.igm(mm.x).configuration  # closed configurations of the closed forms
    for j in range(ns):
        q = configs[j]
        v, a = ch.task_motion(data, q, mm.xd[j], mm.xdd[j])
        st = ChainState(q, v, a)
        states.append(st)
        tau_a, lj = ch.inverse_dynamics(data, q, v, a)
        Q[j] = tau_a
        lam[j] = lj.reshape(3, 3)
        if friction:
            Qf[j] = friction_efforts(mech, data, st, lj)
        kin[j] = pin.computeKineticEnergy(ch.model, data.data, q, v)
        pot[j] = pin.computePotentialEnergy(ch.model, data.data, q)
    qa = np.array([st.q[ch.actuated_q] for st in states])
    qad = np.array([st.v[ch.actuated_v] for st in states])
    return FamilyDynamics(t, mm.x, qa, qad, Q, Qf, Q + Qf, lam, kin, pot, sol.valid_real, states)


# ----------------------------------------------------------------------------- comparison
def reachable_triplets(mech: Mechanism, n: int, seed: int = 1) -> FloatArray:
    """Actuated triplets of ``n`` random real-joint poses (tilt ≤ 15°, ``Z_home`` ± 0.03 m)."""
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-0.26, 0.26, (2, 3 * n))
    z = mech.z_home - rng.uniform(0.0, 0.03, 3 * n)
    sol = mech.poses(a, b, z)
    q = sol.q[sol.valid_real]
    if len(q) < n:
        q = np.concatenate([q] * (n // max(len(q), 1) + 1))
    return q[:n]


def dgm_rate(mech: Mechanism, n: int = 20000, seed: int = 1) -> float:
    """DGM solves per second (batched, from the home guess) on reachable triplets [1/s]."""
    q = reachable_triplets(mech, n, seed)
    mech.pose_dgm(q[:100])
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        mech.pose_dgm(q)
        best = min(best, time.perf_counter() - t0)
    return n / best


def modes_in_working_mode(mech: Mechanism, q: FloatArray) -> tuple[int, int]:
    """DGM solutions at ``q``: ``(found, in the home working mode and limits)``; a solution
    counts when the IGM of its pose (home working mode, ideal joints) gives ``q`` back."""
    modes = mech.modes(q)
    n_all, poses = int(modes.poses.shape[0]), modes.poses
    back = mech.poses(poses[:, 3], poses[:, 4], poses[:, 2])
    same = back.valid_ideal & np.all(np.abs(back.q - q) < 1e-6, axis=-1)
    same &= np.all(np.abs(back.pose - poses) < 1e-6, axis=-1)
    return n_all, int(np.count_nonzero(same))


def compare(
    names: tuple[str, ...] = MECHANISMS, n_samples: int = 201, quick: bool = False
) -> dict[str, Any]:
    """The comparison table: one entry per mechanism (SI units, angles in rad and deg)."""
    out: dict[str, Any] = {}

    def num(x: float) -> float | None:  # JSON has no NaN: "none found" is null
        return float(x) if math.isfinite(x) else None

    for name in names:
        mech = mechanism(name)
        ca = main_coordinates(mech, n=500 if quick else 2000)
        zs, areas = area_scan(mech, n_z=12 if quick else 24)
        kbest = int(np.argmax(areas))
        margin = home_margin(mech, n_dir=12 if quick else 36)
        law = comparable_law(mech, scan=None if quick else (zs, areas))  # the same 24 heights
        dyn = law_dynamics(mech, law, n=n_samples, friction=True)
        peak = float(np.max(np.abs(dyn.Qm)))
        peak_q = float(np.max(np.abs(dyn.Q)))
        q_near = reachable_triplets(mech, 1, seed=7)[0]
        n_all, n_in = modes_in_working_mode(mech, q_near)
        out[name] = {
            "family": mech.paper_type,
            "actuation": "P" if mech.prismatic_actuators[0] else "R",
            "main_coordinates": list(ca.main),
            "valid_main_coordinates": [list(m) for m in ca.valid_main],
            "dgm_method": mech.dgm_method,
            "dgm_solves_per_s": dgm_rate(mech, 2000 if quick else 20000),
            "assembly_modes_found": n_all,
            "assembly_modes_in_working_mode": n_in,
            "assembly_modes_at_q": q_near.tolist(),
            "largest_section_area_deg2": float(areas[kbest]),
            "largest_section_z_m": float(zs[kbest]),
            "largest_section_z_range_m": [
                float(zs[areas >= 0.995 * areas.max()].min()),
                float(zs[areas >= 0.995 * areas.max()].max()),
            ],
            "margin_tilt_rad": num(margin.orientation),
            "margin_tilt_deg": num(math.degrees(margin.orientation)),
            "margin_tilt_type": margin.kind,
            "margin_z_down_m": num(margin.z_down),
            "margin_z_down_type": margin.kind_down,
            "margin_z_up_m": num(margin.z_up),
            "margin_z_up_type": margin.kind_up,
            "law": {"k": law.k, "z_m": law.z, "amplitude_rad": law.amplitude},
            "peak_effort": peak,
            "peak_effort_frictionless": peak_q,
            "effort_unit": mech.effort_units[0],
            "singularities": dict(mech.singularity_meaning),
        }
    return out


# ----------------------------------------------------------------------------- benchmark
def benchmark(quick: bool = False) -> dict[str, float]:
    """DGM and IGM cost of the three mechanisms against one bare ``pinocchio.rnea`` call on
    the 3-PRS model, measured in the same run (best of several repeats, interleaved).

    Returns:
        per mechanism ``<name>_dgm_solves_per_s``, ``<name>_dgm_units`` (cost of one batched
        DGM solve / one RNEA call), ``<name>_igm_units``, and ``rnea_call_us``.
    """
    n = 2000 if quick else 20000
    repeats = 3 if quick else 5
    mechs = {name: mechanism(name) for name in MECHANISMS}
    qs = {name: reachable_triplets(m, n) for name, m in mechs.items()}
    poses = {name: m.pose_dgm(qs[name])[0] for name, m in mechs.items()}
    ch = mechs["3prs"].chain
    data = ch.model.createData()
    q0 = ch.home()
    v0 = np.zeros(ch.model.nv)
    calls = 20000 if quick else 100000

    def bare() -> None:
        for _ in range(calls):
            pin.rnea(ch.model, data, q0, v0, v0)

    best: dict[str, float] = {}
    for _ in range(repeats):
        for name, m in mechs.items():
            t0 = time.perf_counter()
            m.pose_dgm(qs[name])
            best[f"{name}_dgm"] = min(best.get(f"{name}_dgm", math.inf), time.perf_counter() - t0)
            p = poses[name]
            t0 = time.perf_counter()
            m.poses(p[:, 3], p[:, 4], p[:, 2])
            best[f"{name}_igm"] = min(best.get(f"{name}_igm", math.inf), time.perf_counter() - t0)
        t0 = time.perf_counter()
        bare()
        best["rnea"] = min(best.get("rnea", math.inf), time.perf_counter() - t0)
    unit = best["rnea"] / calls
    out: dict[str, float] = {"rnea_call_us": unit * 1e6}
    for name in mechs:
        out[f"{name}_dgm_solves_per_s"] = n / best[f"{name}_dgm"]
        out[f"{name}_dgm_units"] = best[f"{name}_dgm"] / n / unit
        out[f"{name}_igm_units"] = best[f"{name}_igm"] / n / unit
    return out
