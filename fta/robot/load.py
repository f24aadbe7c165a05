"""Loading an arm: a built-in name or a URDF file, and the chain to its end effector."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
from collections.abc import Mapping
from pathlib import Path

import pinocchio as pin

from fta.errors import RobotError
from fta.robot import sources
from fta.robot.arm import Arm, Joint, JointKind
from fta.robot.bounds import MIN_ARM_LENGTH, check_model
from fta.robot.end_effector import default_ee, frame_id, gripper_note
from fta.robot.plane import plane_rotation, rotate_model
from fta.robot.registry import builtin_robots
from fta.robot.urdf import build_model, check_urdf_xml, read_urdf

_REVOLUTE = re.compile(r"^JointModel(R[XYZ]|RevoluteUnaligned)$")
_CONTINUOUS = re.compile(r"^JointModel(RUB[XYZ]|RevoluteUnboundedUnaligned)$")
_PRISMATIC = re.compile(r"^JointModel(P[XYZ]|PrismaticUnaligned)$")


def _joint_kind(model: pin.Model, jid: int) -> JointKind:
    short = model.joints[jid].shortname()
    if _REVOLUTE.match(short):
        return "revolute"
    if _CONTINUOUS.match(short):
        return "continuous"
    if _PRISMATIC.match(short):
        return "prismatic"
    if short == "JointModelFreeFlyer":
        raise RobotError(
            f"joint '{model.names[jid]}' is a floating joint (a floating base); fta analyses "
            "fixed-base arms with revolute, continuous and prismatic joints",
            joint=model.names[jid])
    raise RobotError(
        f"joint '{model.names[jid]}' is of type {short.removeprefix('JointModel')}; fta supports "
        "revolute, continuous and prismatic joints in the end effector's chain",
        joint=model.names[jid],
    )


def load(robot: str | Path, ee: str | None = None, *,
         xacro_args: Mapping[str, str] | None = None,
         package_dirs: Mapping[str, str | Path] | None = None) -> Arm:
    """Load a built-in robot by name, a URDF, a xacro or an MJCF file; extract the chain to ``ee``.

    Args:
        robot: a built-in name (see :func:`builtin_robots`) or a path to a URDF, ``.xacro`` or
            MJCF ``.xml`` file.
        ee: the end-effector frame (a link or joint name of the URDF). By default the built-in
            robot's own, or for a URDF the unique tip of the longest chain of movable joints.
        xacro_args: ``xacro:arg`` values for a ``.xacro`` file.
        package_dirs: package name -> folder, for ``package://`` and ``$(find pkg)``.

    Raises:
        RobotError: unknown robot, unreadable or malformed URDF, unknown frame, unsupported joint.
    """
    builtins = builtin_robots()
    name = str(robot)
    if name in builtins and not Path(name).exists():
        entry = builtins[name]
        path, default = entry.urdf, entry.ee
    else:
        path, default = Path(name), None
        name = path.stem.removesuffix(".urdf")  # ur5.urdf.xacro -> ur5
    where = str(robot)
    src = None if sources.source_kind(path) == "urdf" and not xacro_args else sources.describe(
        path, ee=ee, xacro_args=xacro_args, package_dirs=package_dirs)
    text = read_urdf(path) if src is None else src.text
    if src is not None and src.model is not None:  # MJCF: Pinocchio's MJCF parser built it
        model, mimic = src.model, set(src.coupled)
    else:
        mimic = check_urdf_xml(text, where)
        model = build_model(text, where)
    if model.nq == 0:
        raise RobotError(f"{where}: the URDF has no movable joints", robot=where)
    check_model(model, where)
    ee_name = ee or default or default_ee(model, where)
    if not model.existFrame(ee_name):
        frames = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        raise RobotError(f"frame '{ee_name}' not found in '{name}'; links are: {', '.join(frames)}",
                         robot=name)
    fid = frame_id(model, ee_name)
    support = [j for j in model.supports[model.frames[fid].parentJoint] if j > 0]
    if not support:
        raise RobotError(f"frame '{ee_name}' is not moved by any joint of '{name}'", robot=name)
    joints = []
    for jid in support:
        if model.names[jid] in mimic:
            raise RobotError(
                f"joint '{model.names[jid]}' in the chain to '{ee_name}' is a mimic joint; mimic "
                "joints are not supported (make it fixed or independent in the URDF)",
                robot=name, joint=model.names[jid],
            )
        kind = _joint_kind(model, jid)
        jm = model.joints[jid]
        lo = float(model.lowerPositionLimit[jm.idx_q])
        hi = float(model.upperPositionLimit[jm.idx_q])
        if kind == "continuous":
            lo, hi = -math.pi, math.pi
        elif not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
            fixed = " (one that cannot move is a fixed joint in a URDF)" if hi == lo else ""
            raise RobotError(
                f"joint '{model.names[jid]}' has limits [{lo}, {hi}]; a {kind} joint needs finite "
                f"limits with lower < upper{fixed}", robot=name, joint=model.names[jid],
            )
        joints.append(Joint(model.names[jid], kind, lo, hi, jid, jm.idx_q, jm.idx_v))
    arm = Arm(
        name=name,
        model=model,
        ee=ee_name,
        ee_frame_id=fid,
        joints=tuple(joints),
        urdf_sha256=hashlib.sha256(text.encode()).hexdigest(),
        urdf_path=path.resolve() if src is None else None,
        source=None if src is None else src.provenance,
        ee_note=None if ee or default else gripper_note(model, fid),
    )
    if arm.characteristic_length < MIN_ARM_LENGTH:
        raise RobotError(
            f"{where}: the arm's characteristic length (the distances between its joints and "
            f"the end effector, plus prismatic travel) is {arm.characteristic_length:g} m; fta "
            f"needs at least {MIN_ARM_LENGTH:g} m (is the URDF's length unit metres?)",
            robot=where)
    return _in_its_plane(arm)


def _in_its_plane(arm: Arm) -> Arm:
    """``arm``, or for a planar arm whose plane is not parallel to xy the same arm with its
    model rotated at the root into the plane's frame (:func:`fta.robot.plane.plane_rotation`),
    so that it moves in xy there. An arm already in xy is returned as it is (no rotation)."""
    normal = arm.plane_normal
    if normal is None or arm.is_planar:
        return arm
    rotation = plane_rotation(normal)
    return dataclasses.replace(arm, model=rotate_model(arm.model, rotation), rotation=rotation)
