"""Masked closures (issue 19): a planar five-bar closed by a ``planar`` closure.

The URDF is this file's own: a five-bar linkage in the vertical x-z plane (revolute axes along
y, gravity in the plane), motors ``mot1`` and ``mot2``. Leg 1 ends on a closing revolute
(``knee``) whose body carries ``knee_a``; leg 2's distal link carries ``knee_b``; the loop is
closed by a weld of the two frames, which in the plane is three constraints (``planar``: x, y
and rz of ``frame_a``, whose z axis is the plane's normal). The same linkage closed by the full
``6d`` weld has three redundant rows. A second variant without the knee closes on a point with
``mask: [[x, y]]``. Everything is checked against a planar kinematics written here (circle
intersections), virtual work and the power balance, not against the code's own output.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from rrs_pin.cli import main
from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.closure import masked_drift
from rrs_pin.core.constrained import ConstrainedEngine
from rrs_pin.core.exceptions import ExportRefused, InvalidLoopFile
from rrs_pin.core.loops import Closure, dump_loops, load_loops
from rrs_pin.core.model import raw_model
from rrs_pin.mechanisms import registry
from rrs_pin.mechanisms.generic import ChainMechanism

A, B, D = 0.2, 0.25, 0.15  # crank, distal link, half the base [m]
YAW = math.atan2(-D, A)  # distal direction of leg 1 at q = 0 (the URDF's pose closes)
HALF_PI = math.pi / 2
# in-plane coordinates (u, w) = (x, -z): a rotation about +y turns u towards w
M1, M2 = np.array([0.0, D]), np.array([0.0, -D])


def _inertial(m: float, lx: float) -> str:
    i = m * lx * lx / 12 + 1e-6
    return (
        f'<inertial><origin xyz="{lx / 2!r} 0 0"/><mass value="{m!r}"/>'
        f'<inertia ixx="1e-6" iyy="{i!r}" izz="{i!r}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _rev(name: str, parent: str, child: str, xyz: str, pitch: float = 0.0) -> str:
    return (
        f'<joint name="{name}" type="revolute"><origin xyz="{xyz}" rpy="0 {pitch!r} 0"/>'
        f'<parent link="{parent}"/><child link="{child}"/><axis xyz="0 1 0"/>'
        '<limit effort="1" velocity="20"/></joint>'
    )


def _frame(name: str, parent: str, xyz: str, pitch: float) -> str:
    """A frame whose z axis is the plane's normal (+y): rpy = (-pi/2, pitch, 0)."""
    return (
        f'<link name="{name}"/><joint name="{name}_frame" type="fixed">'
        f'<origin xyz="{xyz}" rpy="{-HALF_PI!r} {pitch!r} 0"/><parent link="{parent}"/>'
        f'<child link="{name}"/></joint>'
    )


def fivebar_xz(knee: bool = True) -> str:
    """The five-bar in the x-z plane; ``knee``: leg 1 ends on a closing revolute (a weld closes
    it), else on the frame ``tip1`` (a point closes it)."""
    out = ['<robot name="fivebar_xz">', '<link name="base"/>']
    for k, s in ((1, 1.0), (2, -1.0)):
        rod, dist = f"rod{k}", f"dist{k}"
        out += [
            f'<link name="{rod}">{_inertial(0.3, A)}</link>',
            f'<link name="{dist}">{_inertial(0.4, B)}</link>',
            _rev(f"mot{k}", "base", rod, f"0 0 {-s * D!r}"),
            _rev(f"free{k}", rod, dist, f"{A!r} 0 0", s * YAW),
        ]
    if knee:
        out += [
            f'<link name="knee_link">{_inertial(0.05, 0.0)}</link>',
            _rev("knee", "dist1", "knee_link", f"{B!r} 0 0", -YAW),
            _frame("knee_a", "knee_link", "0 0 0", 0.0),
        ]
    else:
        out.append(_frame("tip1", "dist1", f"{B!r} 0 0", -YAW))
    out += [
        _frame("knee_b" if knee else "tip2", "dist2", f"{B!r} 0 0", YAW),
        '<link name="effector"/>',
        f'<joint name="effector_frame" type="fixed"><origin xyz="{B!r} 0 0" '
        f'rpy="0 {YAW!r} 0"/><parent link="dist2"/><child link="effector"/></joint>',
        "</robot>",
    ]
    return "\n".join(out)


TASK = "name_mot: [mot1, mot2]\nend_effector: effector\nmain_coordinates: [X, Z]\n"
LOOPS = {
    "planar": "closed_loop: [[knee_a, knee_b]]\ntype: [planar]\n" + TASK,
    "6d": "closed_loop: [[knee_a, knee_b]]\ntype: [6d]\n" + TASK,
    "mask6": "closed_loop: [[knee_a, knee_b]]\ntype: [6d]\n"
    "mask: [[true, true, false, false, false, true]]\n" + TASK,
    "point": "closed_loop: [[tip1, tip2]]\ntype: [3d]\nmask: [[x, y]]\n" + TASK,
    "point3d": "closed_loop: [[tip1, tip2]]\ntype: [3d]\n" + TASK,
}


def _files(tmp_path, which: str, extra: str = ""):
    urdf = tmp_path / "fivebar.urdf"
    urdf.write_text(fivebar_xz(knee=which not in ("point", "point3d")))
    loops = tmp_path / f"{which}.yaml"
    loops.write_text(LOOPS[which] + extra)
    return str(urdf), str(loops)


def _chain(tmp_path, which: str, extra: str = "") -> ClosedChainModel:
    return ClosedChainModel.from_urdf(*_files(tmp_path, which, extra))


# ----------------------------------------------------------------------------- own kinematics
def _circles(c1, c2, r1, r2, side):
    """Intersection of two circles, the one on ``side`` (+1: left of c1 → c2)."""
    d = np.linalg.norm(c2 - c1)
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(r1 * r1 - a * a)
    u = (c2 - c1) / d
    return c1 + a * u + side * h * np.array([-u[1], u[0]])


def own_dgm(theta):
    """The end point (X, Z) [m] and the distal-link angle [rad] in the plane (u, w)."""
    e1 = M1 + A * np.array([math.cos(theta[0]), math.sin(theta[0])])
    e2 = M2 + A * np.array([math.cos(theta[1]), math.sin(theta[1])])
    p = _circles(e2, e1, B, B, -1.0)  # at q = 0: (u, w) = (0.4, 0)
    phi = math.atan2(p[1] - e2[1], p[0] - e2[0])
    return np.array([p[0], -p[1]]), phi


def own_igm(xz):
    """Crank angles of the end point (X, Z) (elbows outwards, as at q = 0)."""
    p = np.array([xz[0], -xz[1]])
    e1 = _circles(M1, p, A, B, 1.0)
    e2 = _circles(M2, p, A, B, -1.0)
    return np.array([math.atan2(*(e1 - M1)[::-1]), math.atan2(*(e2 - M2)[::-1])])


def test_own_kinematics_closes_at_q0():
    xz, _ = own_dgm([0.0, 0.0])
    np.testing.assert_allclose(xz, [0.4, 0.0], atol=1e-15)
    np.testing.assert_allclose(own_igm(xz), [0.0, 0.0], atol=1e-15)


# ----------------------------------------------------------------------------- loading, rank
@pytest.mark.parametrize(
    ("which", "rows"), [("planar", 3), ("mask6", 3), ("point", 2), ("6d", 6), ("point3d", 3)]
)
def test_rows_rank_and_the_kinematic_matrices(tmp_path, which, rows):
    """The masked closures keep full row rank (no redundant row); the full ones do not. A and
    B are 2 × 2 and satisfy A ẋ = B q̇_a with the own DGM's derivative."""
    chain = _chain(tmp_path, which)
    cm = chain.chain_model
    assert cm.n_rows == rows and cm.idle_dof == 0
    data = chain.create_data()
    theta = np.array([0.3, -0.2])
    q = chain.dgm(data, theta).q
    assert np.max(np.abs(chain.closure_residual(data, q))) < 1e-12
    jac = chain.constraint_jacobian(data, q)
    s = np.linalg.svd(jac, compute_uv=False)
    rank = int(np.sum(s > 1e-10 * s[0]))
    assert rank == (2 if which.startswith("point") else 3)  # the planar constraints
    assert (rank == rows) == (which in ("planar", "mask6", "point"))  # full row rank
    km = chain.kinematic_matrices(data, q)
    assert km.A.shape == (2, 2) and km.B.shape == (2, 2)
    h = 1e-6
    dx = np.column_stack(
        [(own_dgm(theta + h * e)[0] - own_dgm(theta - h * e)[0]) / (2 * h) for e in np.eye(2)]
    )
    np.testing.assert_allclose(km.A @ dx, km.B, atol=1e-7)
    assert not chain.flags(data, q).near_singularity


def test_planar_keeps_x_y_rz_of_frame_a(tmp_path):
    spec = _chain(tmp_path, "planar").spec
    (c,) = spec.closures
    assert (c.kind, c.mask, c.type_name, c.kept) == ("6d", ("x", "y", "rz"), "planar", (0, 1, 5))
    assert _chain(tmp_path, "mask6").spec.closures == spec.closures  # booleans: the same mask


# ----------------------------------------------------------------------------- dgm / igm (CLI)
def _json(capsys, argv):
    assert main(argv) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("which", ["planar", "point", "6d"])
def test_dgm_and_igm_against_the_own_kinematics(tmp_path, capsys, which):
    urdf, loops = _files(tmp_path, which)
    theta = np.array([0.25, -0.3])
    out = _json(capsys, ["--robot", urdf, "--loops", loops, "dgm", *map(str, theta), "--json"])
    xz, _ = own_dgm(theta)
    np.testing.assert_allclose(list(out["coordinates"].values()), xz, atol=1e-12)
    assert out["closure_residual"] < 1e-12 and not out["flags"]["flagged"]
    target = xz + np.array([-0.02, 0.03])
    out = _json(capsys, ["--robot", urdf, "--loops", loops, "igm", *map(str, target), "--json"])
    np.testing.assert_allclose([out["actuated"]["mot1"], out["actuated"]["mot2"]],
                               own_igm(target), atol=1e-11)  # fmt: skip


# ----------------------------------------------------------------------------- statics
@pytest.mark.parametrize("which", ["planar", "point", "6d"])
def test_statics_against_virtual_work(tmp_path, capsys, which):
    """Gravity along y (out of the plane: held by the joints, no work); an in-plane wrench."""
    urdf, loops = _files(tmp_path, which, "gravity: [0.0, -9.81, 0.0]\n")
    theta = np.array([0.2, -0.1])
    xz, _ = own_dgm(theta)
    w = np.array([3.0, 0.0, -2.0, 0.0, 0.4, 0.0])  # force in x-z, moment about y
    out = _json(capsys, ["--robot", urdf, "--loops", loops, "statics", *map(str, xz),
                         "--wrench", *map(str, w), "--json"])  # fmt: skip
    h = 1e-6
    ref = np.empty(2)
    for i, e in enumerate(np.eye(2)):
        (pp, fp), (pm, fm) = own_dgm(theta + h * e), own_dgm(theta - h * e)
        # a rotation about +y by dφ turns the plane's u axis towards w: dφ is the angle about y
        ref[i] = -(w[0] * (pp[0] - pm[0]) + w[2] * (pp[1] - pm[1]) + w[4] * (fp - fm)) / (2 * h)
    np.testing.assert_allclose([out["tau"]["mot1"], out["tau"]["mot2"]], ref, atol=1e-7)


# ----------------------------------------------------------------------------- dynamics
def _motion():
    t = np.linspace(0.0, 1.0, 401)
    s = 0.5 - 0.5 * np.cos(math.pi * t)
    sd = 0.5 * math.pi * np.sin(math.pi * t)
    sdd = 0.5 * math.pi**2 * np.cos(math.pi * t)
    dx = np.array([-0.05, 0.04])
    return t, np.array([0.4, 0.0]) + s[:, None] * dx, sd[:, None] * dx, sdd[:, None] * dx


def _dynamics(tmp_path, which):
    mech = registry.load(*_files(tmp_path, which))
    assert isinstance(mech, ChainMechanism)
    t, x, xd, xdd = _motion()
    return mech, mech.inverse_dynamics(t, x, xd, xdd, friction=False)


@pytest.mark.parametrize("which", ["planar", "point"])
def test_dynamics_of_a_motion_balances_the_power(tmp_path, which):
    """Σ τ q̇_a = dE/dt along a motion of the end point, gravity in the plane (-z), the energy
    from Pinocchio's CRBA and potential energy."""
    mech, res = _dynamics(tmp_path, which)
    t, _, xd, xdd = _motion()
    chain = mech.chain
    data = chain.create_data()
    m = chain.model
    d = m.createData()
    energy = np.empty(t.size)
    for k in range(t.size):
        q = res.detail.configuration[k]
        assert np.max(np.abs(chain.closure_residual(data, q))) < 1e-12
        v, _ = chain.task_motion(data, q, xd[k], xdd[k])
        energy[k] = 0.5 * v @ pin.crba(m, d, q) @ v + pin.computePotentialEnergy(m, d, q)
    power = np.sum(res.Q * res.qd, axis=1)
    de = np.gradient(energy, t)
    err = np.max(np.abs(power[2:-2] - de[2:-2]))
    assert err < 1e-4 * float(np.max(np.abs(power)))
    assert float(np.max(np.abs(power))) > 0.05  # not trivially zero


def test_the_full_weld_gives_the_same_torques_and_in_plane_forces(tmp_path):
    """The ``6d`` weld (redundant rows, minimum-norm forces, base axes) and the ``planar``
    closure hold the same motion with the same torques; the planar closure's forces are the
    weld's in-plane components in the axes of ``knee_a`` (which turns with the knee), its
    moment the weld's moment about base y; the weld's out-of-plane rows carry nothing."""
    mech_p, res_p = _dynamics(tmp_path, "planar")
    _, res_w = _dynamics(tmp_path, "6d")
    np.testing.assert_allclose(res_p.Q, res_w.Q, atol=1e-9 * float(np.max(np.abs(res_w.Q))))
    lam_p, lam_w = res_p.closure_force, res_w.closure_force
    assert lam_p.shape[1] == 3 and lam_w.shape[1] == 6
    chain = mech_p.chain
    m = chain.model
    d = m.createData()
    fid = m.getFrameId("knee_a")
    scale = float(np.max(np.abs(lam_w)))
    for k in range(0, res_p.t.size, 20):
        pin.framesForwardKinematics(m, d, res_p.detail.configuration[k])
        rot = d.oMf[fid].rotation
        assert abs(rot[:, 2] @ [0.0, 1.0, 0.0] - 1.0) < 1e-12  # z: the plane's normal
        local = rot.T @ lam_w[k, :3]
        np.testing.assert_allclose(lam_p[k, :2], local[:2], atol=1e-9 * scale)
        assert abs(lam_p[k, 2] - lam_w[k, 4]) < 1e-9 * scale
        np.testing.assert_allclose(lam_w[k, [1, 3, 5]], 0.0, atol=1e-9 * scale)
    assert float(np.max(np.abs(lam_p[:, :2]))) > 1.0  # the weight of the links


def test_csv_names_the_kept_rows_only(tmp_path):
    from rrs_pin.analysis.motion import motion_csv

    mech, res = _dynamics(tmp_path, "planar")
    header = motion_csv(mech, res).splitlines()[0].split(",")
    assert [c for c in header if c.startswith(("f_", "m_"))] == [
        "f_knee_a_x", "f_knee_a_y", "m_knee_a_z"]  # fmt: skip


# ----------------------------------------------------------------------------- derivatives
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1] / "models" / "urdf"


def _spatial_masked():
    """The paper's 3-RRS tree with masked closures that leave components free, at open
    configurations: every term of the masked Jacobian and drift is exercised (the free
    components do not vanish, the rotation errors are large)."""
    from rrs_pin.core.data import create_data
    from rrs_pin.core.loops import LoopSpec

    tree = pin.buildModelFromUrdf(str(ROOT / "rrs_paper.urdf"))
    spec = LoopSpec(
        closures=(
            Closure("rod1_tip", "platform_A1", "6d", ("x", "ry", "rz")),
            Closure("rod2_tip", "platform_A2", "3d", ("y", "z")),
            Closure("rod3_tip", "platform_A3", "6d", ("rx", "z")),
        ),
        actuated=("B1", "B2", "B3"),
    )
    cm = raw_model(tree, spec)
    return cm, create_data(cm)


def test_masked_jacobian_and_drift_are_the_derivatives_of_the_residual():
    from rrs_pin.core.closure import closure_residual, constraint_jacobian
    from rrs_pin.core.kinematics import drift

    cm, data = _spatial_masked()
    pm = cm.pinocchio
    rng = np.random.default_rng(11)
    q0 = pin.neutral(pm)
    q0[pm.joints[pm.getJointId("platform_joint")].idx_q + 2] = 0.9
    h = 1e-6
    for _ in range(4):
        q = pin.integrate(pm, q0, rng.normal(scale=0.6, size=pm.nv))
        v = rng.normal(size=pm.nv)
        r = closure_residual(cm, data, q)
        assert np.min(np.abs(r)) > 1e-3  # open: the free components do not vanish

        def along(t, q=q, v=v):
            return pin.integrate(pm, q, t * v)

        jac = constraint_jacobian(cm, data, q)
        r_p, r_m = closure_residual(cm, data, along(h)), closure_residual(cm, data, along(-h))
        fd = (r_p - r_m) / (2 * h)
        np.testing.assert_allclose(jac @ v, fd, atol=1e-8)
        # J̇ v: the rate of J(q(t)) v along q(t) = q ⊕ t v (a = 0)
        fd2 = (constraint_jacobian(cm, data, along(h)) @ v
               - constraint_jacobian(cm, data, along(-h)) @ v) / (2 * h)  # fmt: skip
        jd, _ = drift(cm, data, q, v, task=False)
        np.testing.assert_allclose(jd, fd2, atol=1e-7)


def test_closure_forces_map_through_the_masked_jacobian():
    """The external forces of λ have the generalized force Jᵀλ (RNEA with and without them),
    also at open configurations (the force of a masked closure acts at p_b)."""
    from rrs_pin.core.closure import constraint_jacobian
    from rrs_pin.core.dynamics import closure_forces_as_external

    cm, data = _spatial_masked()
    pm = cm.pinocchio
    rng = np.random.default_rng(5)
    z = np.zeros(pm.nv)
    for _ in range(3):
        q = pin.integrate(pm, pin.neutral(pm), rng.normal(scale=0.6, size=pm.nv))
        lam = rng.normal(size=cm.n_rows)
        jac = constraint_jacobian(cm, data, q)
        fext = closure_forces_as_external(cm, data, lam)
        d = pm.createData()
        gen = pin.rnea(pm, d, q, z, z) - pin.rnea(pm, d, q, z, z, fext)
        np.testing.assert_allclose(gen, jac.T @ lam, atol=1e-12)


def test_masked_drift_at_a_closed_planar_state_is_the_rate_of_j_v(tmp_path):
    chain = _chain(tmp_path, "planar")
    cm = chain.chain_model
    data = chain.create_data()
    q = chain.dgm(data, [0.1, 0.2]).q
    pm = cm.pinocchio
    v = chain.null_space_basis(data, q) @ np.array([0.7, -1.1])
    h = 1e-6
    j_p = chain.constraint_jacobian(data, pin.integrate(pm, q, h * v))
    j_m = chain.constraint_jacobian(data, pin.integrate(pm, q, -h * v))
    fd = (j_p - j_m) @ v / (2 * h)
    pin.forwardKinematics(pm, data.data, q, v, np.zeros(pm.nv))
    pin.updateFramePlacements(pm, data.data)
    (c,) = cm.spec.closures
    np.testing.assert_allclose(masked_drift(cm, data, c, *cm.closure_frames[0]), fd, atol=1e-7)


# ----------------------------------------------------------------------------- forward dynamics
def test_forward_dynamics_on_the_kept_rows(tmp_path):
    """A masked chain runs the dense KKT on its kept rows (Pinocchio has no masked
    constraint); its accelerations equal the reduced engine's and those of Pinocchio's
    constraintDynamics on the full weld (whose extra rows are redundant in the plane)."""
    from rrs_pin.core.forward import ReducedEngine

    planar = _chain(tmp_path, "planar")
    weld = _chain(tmp_path, "6d")
    con = ConstrainedEngine(planar)
    assert con.solver == "kkt"
    full = ConstrainedEngine(weld)
    assert full.solver == "constraintDynamics"
    data = planar.create_data()
    nq = planar.model.nq
    rng = np.random.default_rng(2)
    for theta in ([0.0, 0.0], [0.3, -0.2], [-0.25, 0.35]):
        q = planar.dgm(data, theta).q
        qd_a = rng.normal(size=2)
        tau = rng.normal(scale=2.0, size=2)
        red = ReducedEngine(planar, q)
        _, v, a, _ = red.accelerations(q[planar.actuated_q], qd_a, tau)
        y = con.initial_state(q, qd_a)
        np.testing.assert_allclose(y[nq:], v, atol=1e-12)
        a_con = con.rhs(0.0, y, tau)[nq:]
        np.testing.assert_allclose(a_con, a, atol=1e-9 * max(1.0, float(np.abs(a).max())))
        a_full = full.rhs(0.0, full.initial_state(q, qd_a), tau)[nq:]
        np.testing.assert_allclose(a_full, a_con, atol=1e-7 * max(1.0, float(np.abs(a).max())))
        jac = planar.constraint_jacobian(data, q)
        assert np.max(np.abs(jac @ a_con + masked_drift_of(planar, data, q, v))) < 1e-9


def masked_drift_of(chain, data, q, v):
    from rrs_pin.core.kinematics import drift

    return drift(chain.chain_model, data, q, v, task=False)[0]


def test_a_free_fall_keeps_its_energy(tmp_path):
    """Motors off, gravity in the plane: the linkage swings, closed, with constant energy."""
    from rrs_pin.core.forward import simulate_chain

    chain = _chain(tmp_path, "planar")
    eng = ConstrainedEngine(chain)
    y0 = eng.initial_state(chain.home(), [0.0, 0.0])
    t = np.linspace(0.0, 0.5, 26)
    run = simulate_chain(eng, lambda t, qa, qda: np.zeros(2), t, y0)
    assert run.success
    assert float(np.max(run.closure_residual)) < 1e-12
    m = chain.model
    d = m.createData()
    data = chain.create_data()
    energy = []
    for q, qd in zip(run.configuration, run.qd, strict=True):
        v = chain.null_space_basis(data, q) @ qd
        energy.append(0.5 * v @ pin.crba(m, d, q) @ v + pin.computePotentialEnergy(m, d, q))
    swing = float(np.max(np.abs(run.q - run.q[0])))
    assert swing > 0.1  # it moved
    assert float(np.ptp(energy)) < 1e-7 * max(1.0, abs(energy[0]))


# ----------------------------------------------------------------------------- validation
BASE = "closed_loop: [[tip1, tip2]]\nname_mot: [mot1, mot2]\n"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("type: [3d]\nmask: [[x, w]]\n", r"closure tip1/tip2: 'w' is not one of x, y, z, rx"),
        (
            "type: [3d]\nmask: [[x, rz]]\n",
            r"closure tip1/tip2: rz asks for a rotation, but a '3d' closure constrains "
            r"translations only",
        ),
        ("type: [3d]\nmask: [[true, true, false, false, false, true]]\n", "rz asks for a rot"),
        ("type: [planar]\nmask: [[x, y]]\n", "type 'planar' already sets the mask"),
        ("type: [6d]\nmask: [[true, false, true]]\n", "3 booleans; a '6d' closure takes 6"),
        ("type: [3d]\nmask: [[]]\n", "the mask keeps no component"),
        ("type: [3d]\nmask: [[x, x]]\n", "a component is listed twice"),
        ("type: [3d]\nmask: [null, [x]]\n", "2 masks for 1 loops"),
        ("type: [3d]\nmask: [[x, 1]]\n", "a list of names"),
        ("type: [3d]\nmask: x\n", "one mask"),
        ("type: [plane]\n", "'plane' is not '3d', '6d' or 'planar'"),
    ],
)
def test_invalid_masks_are_refused_with_one_message(text, match):
    with pytest.raises(InvalidLoopFile, match=match) as err:
        load_loops(BASE + text)
    assert err.value.key in ("mask", "type")
    assert "\n" not in str(err.value)


def test_a_bad_mask_on_the_command_line(tmp_path, capsys):
    urdf, _ = _files(tmp_path, "point")
    loops = tmp_path / "bad.yaml"
    loops.write_text(BASE + "type: [3d]\nmask: [[x, ry]]\n")
    assert main(["--robot", urdf, "--loops", str(loops), "dgm", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert "mask" in err and "tip1/tip2" in err and "ry asks for a rotation" in err


def test_a_full_mask_is_no_mask_and_booleans_read_as_names():
    spec = load_loops(BASE + "type: [3d]\nmask: [[z, x, y]]\n")
    assert spec.closures[0].mask is None  # every component: the unmasked closure, base axes
    spec = load_loops(BASE + "type: [3d]\nmask: [[true, false, true]]\n")
    assert spec.closures[0].mask == ("x", "z")
    spec = load_loops(BASE + "type: [6d]\nmask: [[rz, y, x]]\n")
    assert spec.closures[0].type_name == "planar"  # the order of the names does not matter


@pytest.mark.parametrize("which", ["planar", "point", "mask6"])
def test_the_loop_file_writer_round_trips(tmp_path, which):
    spec = _chain(tmp_path, which).spec
    text = dump_loops(spec)
    assert ("type: ['planar']" in text) == (which != "point")
    assert ("mask:" in text) == (which == "point")
    assert load_loops(text).closures == spec.closures


def test_the_mjcf_export_refuses_a_masked_closure(tmp_path, capsys):
    from rrs_pin.analysis.chain_mjcf import chain_mjcf_string

    with pytest.raises(ExportRefused, match="closure knee_a/knee_b is masked"):
        chain_mjcf_string(_chain(tmp_path, "planar"))
    urdf, loops = _files(tmp_path, "point")
    out = tmp_path / "x.xml"
    assert main(["--robot", urdf, "--loops", loops, "mjcf", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "tip1/tip2" in err
    assert not out.exists()


# ----------------------------------------------------------------------------- CAD closures
def test_onshape_closing_frames_take_the_type_of_a_file_without_closed_loop(tmp_path):
    """onshape-to-robot's ``closing_<name>_1/_2`` frames with ``type: [planar]``."""
    text = fivebar_xz().replace("knee_a", "closing_k_1").replace("knee_b", "closing_k_2")
    urdf = tmp_path / "onshape.urdf"
    urdf.write_text(text)
    chain = ClosedChainModel.from_urdf(str(urdf), "type: [planar]\n" + TASK)
    (c,) = chain.spec.closures
    assert (c.frame_a, c.frame_b, c.type_name) == ("closing_k_1", "closing_k_2", "planar")
    data = chain.create_data()
    theta = np.array([-0.2, 0.15])
    np.testing.assert_allclose(chain.pose(data, chain.dgm(data, theta).q), own_dgm(theta)[0],
                               atol=1e-12)  # fmt: skip
    with pytest.raises(InvalidLoopFile, match=r"2 types .* for the 1 closures"):
        ClosedChainModel.from_urdf(str(urdf), "type: [planar, 3d]\n" + TASK)
    plain = tmp_path / "plain.urdf"
    plain.write_text(fivebar_xz())
    with pytest.raises(InvalidLoopFile, match="without closed_loop"):
        ClosedChainModel.from_urdf(str(plain), "type: [planar]\n" + TASK)


@pytest.mark.filterwarnings("ignore:overflow encountered")  # unlimited joints' ranges
def test_an_mjcf_point_closure_masked_by_the_loop_file(tmp_path):
    """The MJCF of the point-closed five-bar (its <connect> is a 3d closure) with a loop file
    that masks it: the out-of-plane row is gone, the kinematics is the same."""
    pytest.importorskip("mujoco")
    from rrs_pin.analysis.chain_mjcf import write_chain_mjcf

    xml = tmp_path / "fivebar.xml"
    write_chain_mjcf(xml, _chain(tmp_path, "point3d"))
    task = TASK.replace("effector\n", "effector_site\n")
    plain = ClosedChainModel.from_mjcf(str(xml), task)
    masked = ClosedChainModel.from_mjcf(str(xml), "mask: [[x, y]]\n" + task)
    assert plain.chain_model.n_rows == 3 and masked.chain_model.n_rows == 2
    (c,) = masked.spec.closures
    assert (c.frame_a, c.mask) == ("tip1_site", ("x", "y"))
    again = ClosedChainModel.from_mjcf(
        str(xml), "closed_loop: [[tip1_site, tip2_site]]\ntype: [3d]\nmask: [[x, y]]\n" + task
    )
    assert again.spec.closures == masked.spec.closures  # the file's mask, not repeated
    theta = np.array([0.2, 0.1])
    data = masked.create_data()
    np.testing.assert_allclose(masked.pose(data, masked.dgm(data, theta).q), own_dgm(theta)[0],
                               atol=1e-12)  # fmt: skip
