"""The default end effector of a URDF: the unique tip of its longest chain of movable joints."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin

from fta.errors import RobotError

#: Names of gripper joints and their links (Z1's ``jointGripper``, SO-101's ``gripper``).
_GRIPPER = re.compile(r"grip|finger|jaw|claw|thumb", re.IGNORECASE)


def _tips(model: pin.Model) -> list[int]:
    """Frames that are tips: body frames no other frame hangs from."""
    parents = {f.parentFrame for f in model.frames}
    return [
        i for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.BODY and i not in parents and i > 0
    ]


def default_ee(model: pin.Model, where: str) -> str:
    """The name of the tip frame with the most movable joints above it.

    Tips on the same joint at the same origin (UR's ``ee_link`` and ``tool0``) count as one end
    effector: ``LOCAL_WORLD_ALIGNED`` Jacobians and positions depend only on the frame origin.

    Raises:
        RobotError: no links, no movable joints, or several distinct tips of equal depth.
    """
    tips = _tips(model)
    if not tips:
        raise RobotError(f"{where}: the URDF has no links", robot=where)
    depth = {i: len(model.supports[model.frames[i].parentJoint]) - 1 for i in tips}
    longest = max(depth.values())
    if longest == 0:
        raise RobotError(f"{where}: the URDF has no movable joints", robot=where)
    best = sorted(i for i in tips if depth[i] == longest)
    world = model.createData()
    pin.framesForwardKinematics(model, world, pin.neutral(model))
    key = {i: (model.frames[i].parentJoint, tuple(np.round(world.oMf[i].translation, 9)))
           for i in best}
    if len(set(key.values())) == 1:
        return min(model.frames[i].name for i in best)
    if len(best) > 1:
        names = ", ".join(sorted(model.frames[i].name for i in best))
        raise RobotError(
            f"{where}: ambiguous end effector, {len(best)} chains of {longest} "
            f"joint{'s' if longest > 1 else ''} end at: "
            f"{names}; choose one with --ee", robot=where,
        )
    return model.frames[best[0]].name


def frame_id(model: pin.Model, name: str) -> int:
    """The id of frame ``name``: its body frame when a link and a joint share the name (Z1's
    ``gripperStator``), else the first frame of that name."""
    if model.existFrame(name, pin.FrameType.BODY):
        return int(model.getFrameId(name, pin.FrameType.BODY))
    return next(i for i, f in enumerate(model.frames) if f.name == name)


def gripper_note(model: pin.Model, fid: int) -> str | None:
    """A note when frame ``fid`` is moved by a joint that looks like a gripper's (its name or
    its link's names a gripper, finger, jaw, claw or thumb): the default end effector is then a
    jaw, and the gripper joint counts as an arm joint. It names the frames fixed to the joint
    before, farthest from that joint first, for ``--ee``; ``None`` for any other frame."""
    jid = model.frames[fid].parentJoint
    names = [model.names[jid]] + [f.name for f in model.frames
                                  if f.parentJoint == jid and f.type == pin.FrameType.BODY]
    parent = model.parents[jid]
    if jid == 0 or parent == 0 or not any(_GRIPPER.search(n) for n in names):
        return None
    fixed = [f for f in model.frames if f.parentJoint == parent and f.type == pin.FrameType.BODY]
    fixed.sort(key=lambda f: (-round(float(np.linalg.norm(f.placement.translation)), 9), f.name))
    return (f"the end effector '{model.frames[fid].name}' is moved by '{model.names[jid]}', "
            "which looks like a gripper joint (it counts as an arm joint here); for the arm "
            f"alone pick its tool flange or tool centre point with --ee, a frame fixed to "
            f"'{model.names[parent]}': {', '.join(dict.fromkeys(f.name for f in fixed))}")
