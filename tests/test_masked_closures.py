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
