"""The C export (rrs-pin export-c) against the Python library, compiled with the system cc.

Every family is exported once per session and compiled (-O2) into a shared library loaded with
ctypes; the IGM, DGM, A, B, flags and inverse dynamics agree with the Python models to 1e-12
on random reachable poses (efforts: 1e-12 relative to their largest value).
"""

from __future__ import annotations

import functools
import re
import subprocess
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest

from rrs_pin.core.conditioning import reciprocal_condition
from rrs_pin.mechanisms.c_loader import CExport, compiler, load
from rrs_pin.mechanisms.codegen import C_NAMES, export_c

FAMILIES = ["3rrs", "3prs", "3rsp"]
N_POSES = 12


class Exported(NamedTuple):
    name: str
    c_name: str
    folder: Path
    lib: CExport


def export_and_load(name: str, folder: Path) -> Exported:
    """Export family ``name`` into ``folder`` and compile it (``c_exports`` in conftest.py)."""
    export_c(name, None, folder)
    return Exported(name, C_NAMES[name], folder, load(folder, C_NAMES[name]))


@pytest.fixture(scope="session", params=FAMILIES)
def exported(request: Any, c_exports: Any) -> Exported:
    return c_exports(request.param)


# ----------------------------------------------------------------------------- references
class Reference(NamedTuple):
    """The Python results at one pose."""

    q: np.ndarray
    u: np.ndarray
    valid: bool
    closure: np.ndarray
    sphere: np.ndarray
    a: np.ndarray
    b: np.ndarray
    rcond_a: float
    rcond_b: float


def reference(name: str, x: np.ndarray) -> Reference:
    if name == "3rrs":
        from rrs_pin.mechanisms.rrs import geometry as geo
        from rrs_pin.mechanisms.rrs import kinematics as kin
        from rrs_pin.mechanisms.rrs.design import Design

        d = Design.paper()
        s = geo.igm_array(d, *x)
        j = kin.jacobians(d, *x)
        return Reference(
            s.q,
            s.u,
            bool(s.valid()),
            s.delta,
            s.sphere_angle,
            j.A,
            j.B,
            float(reciprocal_condition(j.A * np.array([1.0, 1.0, d.r]))),
            float(reciprocal_condition(j.B / (d.L * d.l))),
        )
    from rrs_pin.mechanisms.registry import family as mechanism

    mech = mechanism(name)
    d = mech.design
    geo: Any = _family_geometry(name)
    if name == "3prs":
        s = geo.igm_array(d, *x)
        k = geo.kinematics(d, *x)
    else:  # to machine precision (the default tolerance is 1e-13 m; the C polishes once more)
        from rrs_pin.mechanisms.guided.implicit import kinematic_matrices

        s = geo.igm_array(d, *x, tol=1e-16, max_iter=40)
        pose6 = np.array([float(s.x), float(s.y), x[2], x[0], x[1], float(s.gamma)])
        k = kinematic_matrices(*geo._rows(d, pose6, s.q, s.u))
    if name == "3prs":
        e_r = np.stack([np.cos(d.delta), np.sin(d.delta), np.zeros(3)], axis=-1)
        closure = d.l**2 - (np.einsum("ik,ik->i", s.points, e_r) - d.R) ** 2
        scale = d.r
    else:
        e_r = np.stack([np.cos(d.delta), np.sin(d.delta), np.zeros(3)], axis=-1)
        e_t = np.stack([-np.sin(d.delta), np.cos(d.delta), np.zeros(3)], axis=-1)
        guides = np.einsum("jk,ik->ij", s.rotation, e_r)
        closure = np.sum(geo._tangents(d, s.q) * np.cross(guides, e_t), axis=-1)
        scale = d.u_home
    return Reference(
        s.q,
        s.u,
        bool(s.valid()),
        closure,
        s.sphere_angle,
        k.A,
        k.B,
        float(reciprocal_condition(k.A * np.array([1.0, 1.0, scale]))),
        float(reciprocal_condition(k.B)),
    )


def _family_geometry(name: str) -> Any:
    from rrs_pin.mechanisms.prs import geometry as prs_geo
    from rrs_pin.mechanisms.rsp import geometry as rsp_geo

    return prs_geo if name == "3prs" else rsp_geo


def python_dgm(name: str, q: np.ndarray, x_start: np.ndarray) -> np.ndarray:
    """The Python DGM started from the passive joints of ``x_start`` (as the C)."""
    if name == "3rrs":
        from rrs_pin.mechanisms.rrs import geometry as geo
        from rrs_pin.mechanisms.rrs.design import Design

        d = Design.paper()
        r = geo.dgm_array(d, q, u_guess=geo.igm_array(d, *x_start).u)
        assert bool(r.converged)
        return np.array([r.alpha, r.beta, r.z])
    from rrs_pin.mechanisms.registry import family as mechanism

    d = mechanism(name).design
    geo = _family_geometry(name)
    fr = geo.dgm_array(d, q, u_guess=geo.igm_array(d, *x_start).u)
    assert bool(fr.converged)
    return np.asarray(fr.pose)[[3, 4, 2]]


def python_efforts(name: str, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray) -> np.ndarray:
    """Frictionless actuated efforts of the paper model by the Python library."""
    if name == "3rrs":
        from rrs_pin.analysis.dynamics import inverse_dynamics
        from rrs_pin.mechanisms.rrs.design import Design

        res = inverse_dynamics(Design.paper(), [0.0], x[None], xd[None], xdd[None], friction=False)
        return res.Q[0]
    from rrs_pin.mechanisms.registry import family

    mech = family(name)
    if name == "3rsp":  # the IGM to machine precision (its default tolerance is 1e-13 m)
        from rrs_pin.mechanisms.rsp import geometry as rsp_geo

        s = rsp_geo.igm_array(mech.design, *(np.array([v]) for v in x), tol=1e-16, max_iter=40)
        pos = np.array([float(s.x[0]), float(s.y[0]), x[2]])
        q = mech._config(s.q[0], s.u[0], pos, s.rotation[0])
    else:
        q = mech.igm(np.asarray(x, dtype=float)[None]).configuration[0]
    chain = mech.chain
    data = chain.create_data()
    v, a = chain.task_motion(data, q, xd, xdd)
    tau, _ = chain.inverse_dynamics(data, q, v, a)
    return np.asarray(tau)


def z_home(name: str) -> float:
    from rrs_pin.mechanisms.codegen import design_class

    return float(design_class(name).paper().z_home)


def random_poses(name: str, n: int, seed: int = 0) -> list[np.ndarray]:
    """``n`` random poses reachable with real joints (Python IGM), and the rejected ones."""
    rng = np.random.default_rng(seed)
    z0 = z_home(name)
    out = []
    while len(out) < n:
        x = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), z0 - rng.uniform(0, 0.3)])
        if reference(name, x).valid:
            out.append(x)
    return out


# ----------------------------------------------------------------------------- contract
def test_header_declares_the_contract(exported: Exported) -> None:
    m = exported.c_name
    header = (exported.folder / f"{m}.h").read_text()
    for decl in (
        f"int {m}_igm(const double x[3], double q[3]);",
        f"int {m}_dgm(const double q[3], const double x_start[3], double x[3]);",
        f"int {m}_matrices(const double x[3], double A[9], double B[9]);",
        f"int {m}_flags(const double x[3], double flags[{m.upper()}_N_FLAGS]);",
        f"int {m}_inverse_dynamics(const double x[3], const double xd[3], const double xdd[3],",
    ):
        assert decl in header
    assert "Design baked in" in header and " = 0.45  " in header  # R, named in the comment


def test_sources_need_only_math_h(exported: Exported) -> None:
    for path in exported.folder.glob(f"{exported.c_name}*"):
        text = path.read_text()
        includes = set(re.findall(r"#include\s+(\S+)", text))
        assert includes <= {"<math.h>", f'"{exported.c_name}.h"'}, (path.name, includes)
        assert text.isascii(), path.name  # portable to any C99 compiler


# ----------------------------------------------------------------------------- models
# The largest differences C - Python on the poses of the tests below, computed once per export
# (the README quotes them: tests/test_readme_figures.py::test_c_export_figures).
@functools.cache
def igm_difference(exported: Exported) -> float:
    """Largest |q_C - q_Python| [rad or m] over N_POSES random reachable poses."""
    worst = 0.0
    for x in random_poses(exported.name, N_POSES):
        ref = reference(exported.name, x)
        res = exported.lib.igm(x)
        assert res.code == 0
        worst = max(worst, float(np.max(np.abs(res.value - ref.q))))
    return worst


@functools.cache
def dgm_difference(exported: Exported) -> float:
    """Largest pose difference C - Python, both started from a perturbed pose."""
    rng = np.random.default_rng(1)
    worst = 0.0
    for x in random_poses(exported.name, N_POSES, seed=1):
        q = reference(exported.name, x).q
        start = x + rng.normal(0.0, [0.02, 0.02, 0.005])
        res = exported.lib.dgm(q, start)
        assert res.code == 0
        worst = max(worst, float(np.max(np.abs(res.value - python_dgm(exported.name, q, start)))))
        np.testing.assert_allclose(res.value, x, atol=1e-10)
    return worst


@functools.cache
def matrix_and_flag_differences(exported: Exported) -> dict[str, float]:
    """Largest differences C - Python of A, B and of each flag."""
    worst: dict[str, float] = {}

    def note(key: str, diff: Any) -> None:
        worst[key] = max(worst.get(key, 0.0), float(np.max(np.abs(diff))))

    for x in random_poses(exported.name, N_POSES, seed=2):
        ref = reference(exported.name, x)
        code, a, b = exported.lib.matrices(x)
        assert code == 0
        note("A", a - ref.a)
        note("B", b - ref.b)
        fl = exported.lib.flags(x)
        assert fl.code == 0
        note("closure", fl.value[0:3] - ref.closure)
        note("sphere", fl.value[3:6] - ref.sphere)
        note("det_A", fl.value[9] - np.linalg.det(ref.a))
        note("det_B", fl.value[10] - np.linalg.det(ref.b))
        note("rcond_A", fl.value[11] - ref.rcond_a)
        note("rcond_B", fl.value[12] - ref.rcond_b)
        assert np.all(fl.value[6:9] >= 0.0)  # inside the limits
    return worst


@functools.cache
def effort_difference(exported: Exported) -> tuple[float, float]:
    """Largest |Q_C - Q_Python| and largest |Q_Python| [N·m or N] at random motion states."""
    rng = np.random.default_rng(4)
    worst, scale = 0.0, 0.0
    for x in random_poses(exported.name, N_POSES // 2, seed=4):
        xd = rng.normal(0.0, [0.5, 0.5, 0.05])
        xdd = rng.normal(0.0, [2.0, 2.0, 0.2])
        ref = python_efforts(exported.name, x, xd, xdd)
        res = exported.lib.inverse_dynamics(x, xd, xdd)
        assert res.code == 0
        worst = max(worst, float(np.max(np.abs(res.value - ref))))
        scale = max(scale, float(np.max(np.abs(ref))))
    return worst, scale


def test_igm_matches_python(exported: Exported) -> None:
    assert igm_difference(exported) <= 1e-12


def test_igm_refusals_leave_q_untouched(exported: Exported) -> None:
    sentinel = np.array([7.0, 8.0, 9.0])
    z0 = z_home(exported.name)
    cases = {
        "out of reach": ([0.0, 0.0, z0 + 5.0], (2, 3)),  # the 3-PRS's sliders close, too short
        "not finite": ([np.nan, 0.0, z0], (1,)),
        "infinite": ([0.0, np.inf, z0], (1,)),
    }
    for what, (x, codes) in cases.items():
        res = exported.lib.igm(x, sentinel)
        assert res.code in codes, what
        np.testing.assert_array_equal(res.value, sentinel)
    # a tilt beyond the real-joint workspace (a cone or a limit refuses it) on a closed pose
    rng = np.random.default_rng(3)
    refused = 0
    for _ in range(400):
        x = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), z0 - rng.uniform(0, 0.3)])
        ref = reference(exported.name, x)
        res = exported.lib.igm(x, sentinel)
        assert (res.code == 0) == ref.valid, x
        if res.code != 0:
            refused += 1
            np.testing.assert_array_equal(res.value, sentinel)
            assert res.code in (2, 3, 4)
    assert refused > 10


def test_dgm_matches_python(exported: Exported) -> None:
    assert dgm_difference(exported) <= 1e-12


def test_matrices_and_flags_match_python(exported: Exported) -> None:
    worst = matrix_and_flag_differences(exported)
    assert max(worst.values()) <= 1e-12, worst


def test_inverse_dynamics_matches_python(exported: Exported) -> None:
    worst, scale = effort_difference(exported)
    # The 3-RSP's generic Python path (least squares on the 21 closure + task rows) carries
    # ~1e-12 relative noise: it meets the power balance to ~1e-12 J/s only, the C to 1e-14
    # (test_efforts_satisfy_the_power_balance).
    rel = 2e-12 if exported.name == "3rsp" else 1e-12
    assert worst <= rel * max(1.0, scale), (worst, scale)


def test_efforts_satisfy_the_power_balance(exported: Exported) -> None:
    """``Q·q̇ = dE/dt`` (no friction): the virtual-power projection and the implicit second
    derivatives are right, independently of the Python models. ``E`` and its rate come from
    the bodies of the Pinocchio model by automatic differentiation."""
    import casadi as ca

    from rrs_pin.mechanisms.codegen import closed_forms
    from rrs_pin.mechanisms.symbolic import coordinate_rates

    forms = closed_forms(exported.name)
    x, w, xd, xdd = (ca.SX.sym(n, 3 if n != "w" else 9) for n in ("x", "w", "xd", "xdd"))
    rates = coordinate_rates(
        x, w, xd, xdd, explicit=forms.explicit, residual=None if forms.explicit else forms.residual
    )
    z, zd, zdd = ca.SX.sym("z", 12), ca.SX.sym("zd", 12), ca.SX.sym("zdd", 12)
    energy = 0
    g = ca.DM(forms.gravity)
    for b in forms.bodies(z):
        com = b.origin + ca.mtimes(b.rotation, ca.DM(b.com))
        v = ca.jtimes(com, z, zd)
        skew = ca.mtimes(b.rotation.T, ca.reshape(ca.jtimes(ca.vec(b.rotation), z, zd), 3, 3))
        om = ca.vertcat(skew[2, 1], skew[0, 2], skew[1, 0])
        energy += 0.5 * b.mass * ca.dot(v, v) + 0.5 * ca.mtimes([om.T, ca.DM(b.inertia), om])
        energy -= b.mass * ca.dot(g, com)
    rate = ca.jtimes(energy, z, zd) + ca.jtimes(energy, zd, zdd)
    z_x = ca.vertcat(ca.SX.eye(3), rates.jacobian)
    rate = ca.substitute(
        [rate], [z, zd, zdd], [ca.vertcat(x, w), z_x @ xd, ca.vertcat(xdd, rates.acceleration)]
    )[0]
    f = ca.Function("power", [x, w, xd, xdd], [rate, rates.jacobian[3:6, :] @ xd])
    rng = np.random.default_rng(5)
    for x0 in random_poses(exported.name, 4, seed=5):
        xd0, xdd0 = rng.normal(0.0, [0.5, 0.5, 0.05]), rng.normal(0.0, [2.0, 2.0, 0.2])
        w0 = _coordinates(exported.name, x0)
        e_rate, qd = (np.asarray(v, dtype=float).ravel() for v in f(x0, w0, xd0, xdd0))
        tau = exported.lib.inverse_dynamics(x0, xd0, xdd0)
        assert tau.code == 0
        assert abs(tau.value @ qd - e_rate[0]) <= 1e-13 * max(1.0, float(np.abs(tau.value @ qd)))


def _coordinates(name: str, x: np.ndarray) -> np.ndarray:
    """``w = (X, Y, γ, q, u)`` of a pose to machine precision (Python IGM)."""
    if name == "3rrs":
        from rrs_pin.mechanisms.rrs import geometry as geo
        from rrs_pin.mechanisms.rrs.design import Design

        s: Any = geo.igm_array(Design.paper(), *x)
    else:
        from rrs_pin.mechanisms.registry import family as mechanism

        geo = _family_geometry(name)
        d = mechanism(name).design
        s = geo.igm_array(d, *x, tol=1e-16, max_iter=40) if name == "3rsp" else geo.igm_array(d, *x)
    return np.concatenate([[float(s.x), float(s.y), float(s.gamma)], s.q, s.u])


# ----------------------------------------------------------------------------- example
def test_control_loop_example_compiles_and_runs(exported: Exported, tmp_path: Path) -> None:
    m = exported.c_name
    exe = tmp_path / "control_loop"
    subprocess.run(
        [
            compiler(),
            "-O2",
            "-std=c99",
            "-Wall",
            "-pedantic",
            "-Werror",
            "-o",
            str(exe),
            str(exported.folder / "control_loop.c"),
            str(exported.folder / f"{m}.c"),
            str(exported.folder / f"{m}_kernels.c"),
            "-lm",
        ],
        check=True,
        capture_output=True,
    )
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.startswith("max pose error")
    assert len((exported.folder / "control_loop.c").read_text().splitlines()) <= 40


# ----------------------------------------------------------------------------- validation
def test_export_refuses_an_unknown_mechanism_or_another_familys_design(tmp_path: Path) -> None:
    from rrs_pin.mechanisms.prs.design import Design as PrsDesign

    with pytest.raises(ValueError, match="unknown mechanism"):
        export_c("3upu", None, tmp_path / "a")
    with pytest.raises(ValueError, match=r"needs a rrs_pin\.mechanisms\.rrs\.design\.Design"):
        export_c("3rrs", PrsDesign.paper(), tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_loader_checks_its_inputs(exported: Exported, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="expected 3 values"):
        exported.lib.igm([0.0, 0.0])
    monkeypatch.setenv("CC", "no-such-compiler-rrs-pin")
    with pytest.raises(FileNotFoundError, match="no C compiler"):
        compiler()


def test_the_c_benchmark_runs(exported: Exported, tmp_path: Path) -> None:
    """A smoke run of the bench program (``rrs-pin bench --only export_c``; never timed here)."""
    import shutil

    from rrs_pin.mechanisms.c_bench import time_export
    from rrs_pin.mechanisms.codegen import closed_forms

    for path in exported.folder.glob(f"{exported.c_name}*"):
        shutil.copy(path, tmp_path / path.name)
    figures = time_export(exported.name, tmp_path, 200, closed_forms(exported.name).example_motion)
    assert set(figures) == {"igm_ns", "dgm_ns", "dynamics_ns"}
    assert all(v > 0.0 for v in figures.values())
