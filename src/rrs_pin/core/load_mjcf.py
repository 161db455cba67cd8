"""Load a closed chain from an MJCF file: MuJoCo compiles it, the Pinocchio tree is built from
the compiled model (bodies, hinge/slide/ball/free joints, inertias, sites as frames, gravity),
the loops from its ``<equality>`` ``connect`` (3-D) and ``weld`` (6-D) elements, the actuated
joints from its ``<actuator>`` joint transmissions, the home from its first keyframe.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from rrs_pin.core.build import build_model
from rrs_pin.core.exceptions import InvalidLoopFile, InvalidRobot
from rrs_pin.core.loops import (
    Closure,
    LoopSpec,
    parse_loops,
    read_loops_document,
    with_closures,
)
from rrs_pin.core.model import ChainModel
from rrs_pin.core.validate import check_model, compile_mjcf

__all__ = ["load_mjcf", "pinocchio_from_mujoco"]


def load_mjcf(
    mjcf: str | os.PathLike[str],
    loops: str | os.PathLike[str] | LoopSpec | None = None,
) -> ChainModel:
    """The :class:`ChainModel` of an MJCF file (see the module).

    A loop file, when given, adds to the MJCF: its closures come after the ``<equality>``
    ones (a closure the MJCF already has is not repeated; its type and mask are the loop
    file's; a file without ``closed_loop`` may give one ``type`` or ``mask`` per equality),
    its ``name_mot`` replaces the joints that carry an ``<actuator>`` (the default), its
    ``home`` values override the MJCF's pose, and it gives the task (``end_effector``,
    ``main_coordinates``) and the rest. The joints' ``armature`` is kept (Pinocchio's RNEA
    adds it); damping, springs and dry friction are not modelled and are listed in
    ``ChainModel.dropped``.

    Raises:
        ImportError: MuJoCo is not installed (``pip install 'rrs-pin[mujoco]'``).
        InvalidRobot: the file cannot be read or compiled.
        InvalidLoopFile: the loops are missing or wrong.
    """
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ImportError(
            "reading an MJCF robot needs mujoco: pip install 'rrs-pin[mujoco]'"
        ) from exc
    path = Path(mjcf)
    source = str(path)
    try:
        m = compile_mjcf(mujoco, path)  # validated: rrs_pin.core.validate
    except OSError as exc:
        raise InvalidRobot(source, exc.strerror or str(exc)) from None
    model, site_frames, body_frames = pinocchio_from_mujoco(mujoco, m, source)
    check_model(model, source)
    closures, actuated, home = _mujoco_loops(mujoco, m, model, site_frames, body_frames)
    if loops is None:
        if not actuated:
            raise InvalidLoopFile("name_mot", f"{source} has no <actuator> on a joint")
        spec = LoopSpec(closures=closures, actuated=actuated, home=home, default_task=True)
    else:
        spec = _merged(closures, actuated, home, loops)
    chain = build_model(model, spec, source, None)
    return dataclasses.replace(chain, dropped=_dropped(mujoco, m))


def _merged(
    closures: tuple[Closure, ...],
    actuated: tuple[str, ...],
    home: tuple[tuple[str, tuple[float, ...]], ...],
    loops: str | os.PathLike[str] | LoopSpec,
) -> LoopSpec:
    """The MJCF's own loops with a loop file's additions (see :func:`load_mjcf`)."""
    if isinstance(loops, LoopSpec):
        spec = loops
    else:
        doc = read_loops_document(loops)
        if isinstance(doc, dict) and doc.get("name_mot") is None:
            if not actuated:
                raise InvalidLoopFile(
                    "name_mot", "the MJCF has no <actuator> on a joint: give name_mot"
                )
            doc = {**doc, "name_mot": list(actuated)}
        spec = parse_loops(doc)
    if spec.closing_types:  # a type or mask for each <equality> of the MJCF
        spec = with_closures(spec, closures, "the MJCF's <equality> elements")
        closures, spec = spec.closures, dataclasses.replace(spec, closures=())
    # a loop-file closure the MJCF has is not repeated; its type and mask are the file's
    own = {(c.frame_b, c.frame_a): c for c in spec.closures}
    own |= {(c.frame_a, c.frame_b): c for c in spec.closures}

    def kept(c: Closure) -> Closure:
        o = own.get((c.frame_a, c.frame_b))
        return c if o is None or (o.kind, o.mask) == (c.kind, c.mask) else o

    closures = tuple(kept(c) for c in closures)
    seen = {(c.frame_a, c.frame_b) for c in closures}
    seen |= {(b, a) for a, b in seen}
    extra = tuple(c for c in spec.closures if (c.frame_a, c.frame_b) not in seen)
    given = {name for name, _ in spec.home}
    merged_home = tuple(h for h in home if h[0] not in given) + spec.home
    return dataclasses.replace(spec, closures=closures + extra, home=merged_home)


def _dropped(mj: Any, mm: Any) -> tuple[str, ...]:
    """What the MJCF's joints have that the Pinocchio model does not (armature is kept)."""
    out = []
    for j in range(mm.njnt):
        name = mj.mj_id2name(mm, mj.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        a, n = int(mm.jnt_dofadr[j]), _dofs(mj, int(mm.jnt_type[j]))
        damping = float(np.max(np.abs(mm.dof_damping[a : a + n])))
        loss = float(np.max(np.abs(mm.dof_frictionloss[a : a + n])))
        stiff = float(mm.jnt_stiffness[j])
        if damping:
            out.append(f"damping {damping:g} of joint {name}")
        if stiff:
            out.append(f"spring stiffness {stiff:g} of joint {name}")
        if loss:
            out.append(f"frictionloss {loss:g} of joint {name}")
    return tuple(out)


def _dofs(mj: Any, jtype: int) -> int:
    if jtype == int(mj.mjtJoint.mjJNT_FREE):
        return 6
    return 3 if jtype == int(mj.mjtJoint.mjJNT_BALL) else 1


def _se3(mujoco_quat: np.ndarray, pos: np.ndarray) -> pin.SE3:
    w, x, y, z = (float(c) for c in mujoco_quat)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), np.array(pos, dtype=float))


def pinocchio_from_mujoco(
    mujoco: object, m: object, source: str
) -> tuple[pin.Model, dict[int, int], dict[int, int]]:
    """The Pinocchio tree of a compiled MuJoCo model; site and body ids → frame ids."""
    mj: Any = mujoco
    mm: Any = m
    model = pin.Model()
    model.name = source
    model.gravity.linear = np.array(mm.opt.gravity, dtype=float)
    body_joint = {0: 0}
    offset = {0: pin.SE3.Identity()}  # body frame relative to its Pinocchio joint frame
    body_frames: dict[int, int] = {0: 0}
    for b in range(1, mm.nbody):
        parent = int(mm.body_parentid[b])
        placement = offset[parent] * _se3(mm.body_quat[b], mm.body_pos[b])
        name = mj.mj_id2name(mm, mj.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        njnt = int(mm.body_jntnum[b])
        if njnt > 1:
            raise InvalidRobot(source, f"body {name!r} has {njnt} joints (one per body supported)")
        if njnt == 0:
            body_joint[b], offset[b] = body_joint[parent], placement
        else:
            j = int(mm.body_jntadr[b])
            jtype = int(mm.jnt_type[j])
            jname = mj.mj_id2name(mm, mj.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
            axis = np.array(mm.jnt_axis[j], dtype=float)
            anchor = pin.SE3(np.eye(3), np.array(mm.jnt_pos[j], dtype=float))
            # Pinocchio's q is MuJoCo's qpos: the body is at its MJCF pose at qpos0 (ref)
            ref = float(mm.qpos0[int(mm.jnt_qposadr[j])])
            shift = pin.SE3.Identity()
            if jtype == int(mj.mjtJoint.mjJNT_FREE):
                jm: Any = pin.JointModelFreeFlyer()
                placement = pin.SE3.Identity()  # qpos is the body's pose in the world
                anchor = pin.SE3.Identity()
            elif jtype == int(mj.mjtJoint.mjJNT_BALL):
                jm = pin.JointModelSpherical()
            elif jtype == int(mj.mjtJoint.mjJNT_HINGE):
                jm = pin.JointModelRevoluteUnaligned(axis)
                shift = pin.SE3(pin.AngleAxis(-ref, axis / np.linalg.norm(axis)).matrix(),
                                np.zeros(3))  # fmt: skip
            else:
                jm = pin.JointModelPrismaticUnaligned(axis)
                shift = pin.SE3(np.eye(3), -ref * axis / np.linalg.norm(axis))
            kw = {}
            if bool(mm.jnt_limited[j]) and jtype in (
                int(mj.mjtJoint.mjJNT_HINGE),
                int(mj.mjtJoint.mjJNT_SLIDE),
            ):
                lo, hi = (float(x) for x in mm.jnt_range[j])
                kw = dict(
                    max_effort=np.array([1e3]),
                    max_velocity=np.array([1e3]),
                    min_config=np.array([lo]),
                    max_config=np.array([hi]),
                )
            body_joint[b] = int(
                model.addJoint(body_joint[parent], jm, placement * anchor * shift, jname, **kw)
            )
            offset[b] = anchor.inverse()
        com = offset[b] * _se3(mm.body_iquat[b], mm.body_ipos[b])
        inertia = pin.Inertia(
            float(mm.body_mass[b]),
            com.translation,
            com.rotation @ np.diag(np.array(mm.body_inertia[b], dtype=float)) @ com.rotation.T,
        )
        model.appendBodyToJoint(body_joint[b], inertia, pin.SE3.Identity())
        if njnt:
            j = int(mm.body_jntadr[b])
            jm_pin = model.joints[body_joint[b]]
            arm = model.armature.copy()
            a = int(mm.jnt_dofadr[j])
            arm[jm_pin.idx_v : jm_pin.idx_v + jm_pin.nv] = mm.dof_armature[a : a + jm_pin.nv]
            model.armature = arm
        body_frames[b] = int(
            model.addFrame(pin.Frame(name, body_joint[b], offset[b], pin.FrameType.BODY))
        )
    site_frames: dict[int, int] = {}
    for s_id in range(mm.nsite):
        b = int(mm.site_bodyid[s_id])
        name = mj.mj_id2name(mm, mj.mjtObj.mjOBJ_SITE, s_id) or f"site{s_id}"
        pl = offset[b] * _se3(mm.site_quat[s_id], mm.site_pos[s_id])
        site_frames[s_id] = int(
            model.addFrame(pin.Frame(name, body_joint[b], pl, pin.FrameType.OP_FRAME))
        )
    return model, site_frames, body_frames


def _mujoco_loops(
    mujoco: object,
    m: object,
    model: pin.Model,
    site_frames: dict[int, int],
    body_frames: dict[int, int],
) -> tuple[tuple[Closure, ...], tuple[str, ...], tuple[tuple[str, tuple[float, ...]], ...]]:
    """The MJCF's closures (``<equality>``), actuated joints (``<actuator>`` on a joint) and
    home (first keyframe, else ``qpos0``)."""
    mj: Any = mujoco
    mm: Any = m
    closures = []
    for e in range(mm.neq):
        etype = int(mm.eq_type[e])
        if etype not in (int(mj.mjtEq.mjEQ_CONNECT), int(mj.mjtEq.mjEQ_WELD)):
            raise InvalidLoopFile("equality", f"equality {e} is neither a connect nor a weld")
        kind: Any = "3d" if etype == int(mj.mjtEq.mjEQ_CONNECT) else "6d"
        o1, o2 = int(mm.eq_obj1id[e]), int(mm.eq_obj2id[e])
        if int(mm.eq_objtype[e]) == int(mj.mjtObj.mjOBJ_SITE):
            fa, fb = site_frames[o1], site_frames[o2]
            closures.append(Closure(model.frames[fa].name, model.frames[fb].name, kind))
            continue
        data = np.array(mm.eq_data[e], dtype=float)
        names = []
        for k, (body, anchor) in enumerate(((o1, data[0:3]), (o2, data[3:6]))):
            f = model.frames[body_frames[body]]
            name = f"connect{e + 1}_{'ab'[k]}"
            pl = f.placement * pin.SE3(np.eye(3), anchor)
            model.addFrame(pin.Frame(name, f.parentJoint, pl, pin.FrameType.OP_FRAME))
            names.append(name)
        closures.append(Closure(names[0], names[1], kind))
    actuated = []
    for a in range(mm.nu):
        if int(mm.actuator_trntype[a]) == int(mj.mjtTrn.mjTRN_JOINT):
            j = int(mm.actuator_trnid[a, 0])
            actuated.append(mj.mj_id2name(mm, mj.mjtObj.mjOBJ_JOINT, j))
    return tuple(closures), tuple(actuated), _mujoco_home(mj, mm)


def _mujoco_home(mj: Any, mm: Any) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """Joint values of the MJCF's first keyframe, else of its reference pose ``qpos0`` (the
    joints' ``ref``, the free bodies' poses), in Pinocchio's layout (quaternions x, y, z, w)."""
    qpos = np.array(mm.key_qpos[0] if mm.nkey else mm.qpos0, dtype=float)
    out = []
    for j in range(mm.njnt):
        name = mj.mj_id2name(mm, mj.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        a = int(mm.jnt_qposadr[j])
        jtype = int(mm.jnt_type[j])
        if jtype == int(mj.mjtJoint.mjJNT_FREE):
            p, w = qpos[a : a + 3], qpos[a + 3 : a + 7]
            vals = (*p, w[1], w[2], w[3], w[0])
        elif jtype == int(mj.mjtJoint.mjJNT_BALL):
            w = qpos[a : a + 4]
            vals = (w[1], w[2], w[3], w[0])
        else:
            vals = (qpos[a],)
        out.append((name, tuple(float(v) for v in vals)))
    return tuple(out)
