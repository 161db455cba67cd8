"""MJCF export of any loaded closed chain, derived from its Pinocchio model.

Every Pinocchio joint becomes a MuJoCo body (named after the joint's body frame, i.e. the
URDF link) at the joint placement, with the joint (``hinge``, ``slide``, ``ball`` or
``freejoint``), the inertia of the Pinocchio body (``fullinertia`` about the centre of mass)
and a site for each frame a closure uses; every closure becomes an ``equality`` (``connect``
for ``"3d"``, ``weld`` for ``"6d"``) between the two sites, every actuated joint a
``motor``. A masked closure (a loop file's ``mask``, a ``planar`` closure) has no MJCF
equality (a ``connect`` or a ``weld`` constrains every component): its export is refused,
naming the closure. MuJoCo rejects a moving body without mass, so masses and inertias are floored by
the compiler's ``boundmass`` / ``boundinertia`` (1e-9 kg, 1e-12 kg·m²): a massless body of
the Pinocchio model weighs 1e-9 kg in MuJoCo. The inverse reading is
:meth:`ClosedChainModel.from_mjcf`.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from rrs_pin.atomic import write_text_atomic
from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.exceptions import ExportRefused
from rrs_pin.core.validate import check_mjcf_text

__all__ = ["chain_mjcf_string", "write_chain_mjcf"]


def _f(x: float) -> str:
    return repr(float(x)) if abs(x) > 1e-300 else "0"


def _v(xs: np.ndarray) -> str:
    return " ".join(_f(float(x)) for x in xs)


def _quat_wxyz(rot: np.ndarray) -> str:
    q = pin.Quaternion(rot)
    q.normalize()
    return _v(np.array([q.w, q.x, q.y, q.z]))


def _joint_xml(model: pin.Model, jid: int) -> str:
    jm = model.joints[jid]
    name = quoteattr(model.names[jid])
    short = jm.shortname()
    iq = jm.idx_q
    lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    rng = ""
    if jm.nq == 1 and np.isfinite(lo) and np.isfinite(hi) and hi - lo < 1e3:
        rng = f' limited="true" range="{_f(lo)} {_f(hi)}"'
    if short == "JointModelFreeFlyer":
        return f"<freejoint name={name}/>"
    if short.startswith("JointModelSpherical"):
        return f'<joint name={name} type="ball"/>'
    for kind, prefix in (("hinge", "JointModelR"), ("slide", "JointModelP")):
        if short.startswith(prefix) and jm.nv == 1:
            last = short[-1]
            if last in "XYZ" and not short.endswith("Unaligned"):
                axis = np.eye(3)["XYZ".index(last)]
            else:
                axis = np.asarray(jm.extract().axis, dtype=float)
            return f'<joint name={name} type="{kind}" axis="{_v(axis)}"{rng}/>'
    raise ValueError(f"joint {model.names[jid]!r} ({short}) has no MJCF counterpart")


def _mujoco_qpos(chain: ClosedChainModel, q: np.ndarray) -> np.ndarray:
    """MuJoCo ``qpos`` of a Pinocchio configuration (joints in tree order, quaternions w first)."""
    model = chain.model
    out: list[float] = []

    def visit(j: int) -> None:
        jm = model.joints[j]
        vals = q[jm.idx_q : jm.idx_q + jm.nq]
        short = jm.shortname()
        if short == "JointModelFreeFlyer":
            out.extend([*vals[:3], vals[6], vals[3], vals[4], vals[5]])
        elif short.startswith("JointModelSpherical") and jm.nq == 4:
            out.extend([vals[3], vals[0], vals[1], vals[2]])
        else:
            out.extend(vals)
        for k in range(1, model.njoints):
            if model.parents[k] == j:
                visit(k)

    for k in range(1, model.njoints):
        if model.parents[k] == 0:
            visit(k)
    return np.array(out)


def chain_mjcf_string(chain: ClosedChainModel, timestep: float = 1e-3) -> str:
    """The MJCF text of a loaded chain (see module).

    Raises:
        ExportRefused: a closure is masked (MJCF has no masked equality).
    """
    for c in chain.spec.closures:
        if c.mask is not None:
            raise ExportRefused(
                chain.source,
                "MJCF",
                f"closure {c.frame_a}/{c.frame_b} is masked (type {c.type_name}, keeps "
                f"{', '.join(c.mask)}), and an MJCF <connect> or <weld> constrains every "
                "component: export it without the mask, or keep the URDF and loop file",
            )
    model = chain.model
    body_name = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint not in body_name:
            body_name[f.parentJoint] = f.name
    sites: dict[int, list[str]] = {}
    used = {fid for pair in chain.closure_frames for fid in pair}
    if chain.end_effector_frame >= 0:
        used.add(chain.end_effector_frame)
    for fid in sorted(used):
        fr = model.frames[fid]
        sites.setdefault(fr.parentJoint, []).append(
            f'<site name={quoteattr(fr.name + "_site")} pos="{_v(fr.placement.translation)}" '
            f'quat="{_quat_wxyz(fr.placement.rotation)}" size="0.005"/>'
        )
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(int(model.parents[j]), []).append(j)

    def body(j: int, indent: str) -> list[str]:
        pl = model.jointPlacements[j]
        inert = model.inertias[j]
        i_m = np.asarray(inert.inertia)
        full = np.array([i_m[0, 0], i_m[1, 1], i_m[2, 2], i_m[0, 1], i_m[0, 2], i_m[1, 2]])
        lines = [
            f"{indent}<body name={quoteattr(body_name.get(j, model.names[j] + '_body'))} "
            f'pos="{_v(pl.translation)}" quat="{_quat_wxyz(pl.rotation)}">',
            f"{indent}  {_joint_xml(model, j)}",
            f'{indent}  <inertial pos="{_v(inert.lever)}" mass="{_f(inert.mass)}" '
            f'fullinertia="{_v(full)}"/>',
        ]
        lines += [f"{indent}  {s}" for s in sites.get(j, [])]
        for k in children.get(j, []):
            lines += body(k, indent + "  ")
        lines.append(f"{indent}</body>")
        return lines

    out = [
        f"<mujoco model={quoteattr(model.name or 'chain')}>",
        '  <compiler angle="radian" boundmass="1e-9" boundinertia="1e-12" balanceinertia="false"/>',
        f'  <option timestep="{_f(timestep)}" gravity="{_v(model.gravity.linear)}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    out += [f"    {s}" for s in sites.get(0, [])]
    for j in children.get(0, []):
        out += body(j, "    ")
    out.append("  </worldbody>")
    out.append("  <equality>")
    for c, (fa, fb) in zip(chain.spec.closures, chain.closure_frames, strict=True):
        kind = "connect" if c.kind == "3d" else "weld"
        out.append(
            f"    <{kind} site1={quoteattr(model.frames[fa].name + '_site')} "
            f"site2={quoteattr(model.frames[fb].name + '_site')}/>"
        )
    out.append("  </equality>")
    out.append("  <actuator>")
    for name in chain.spec.actuated:
        out.append(f"    <motor name={quoteattr(name + '_motor')} joint={quoteattr(name)}/>")
    out.append("  </actuator>")
    out.append("  <keyframe>")
    out.append(f'    <key name="home" qpos="{_v(_mujoco_qpos(chain, chain.home()))}"/>')
    out.append("  </keyframe>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


def write_chain_mjcf(path: str | os.PathLike[str], chain: ClosedChainModel) -> Path:
    """Write :func:`chain_mjcf_string` atomically and return the path.

    With MuJoCo installed the text is compiled first, so that a file MuJoCo refuses is never
    written.

    Raises:
        ExportRefused: MuJoCo refuses the export (with its reason).
    """
    p = Path(path)
    text = chain_mjcf_string(chain)
    try:
        import mujoco
    except ImportError:  # pragma: no cover - optional dependency
        mujoco = None
    if mujoco is not None:
        check_mjcf_text(mujoco, text, chain.source)
    write_text_atomic(p, text)
    return p
