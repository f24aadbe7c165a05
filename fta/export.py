"""Export a locked arm as a URDF: the post-failure robot for any simulator or planner.

Each locked joint becomes a ``fixed`` joint whose origin has the lock folded in,

.. math:: T_\\text{origin}' = T_\\text{origin} \\, M(q_p),

with :math:`M` the joint's motion at its lock value (rotation about its axis for revolute and
continuous joints, translation along it for prismatic ones). Everything else (links, mesh
references, inertias, other joints and their limits) is kept. A joint that mimics a locked
joint is fixed too, at ``multiplier * q_p + offset``; transmissions of locked joints are dropped
(nothing drives a fixed joint); other top-level elements yourdfpy does not model (``gazebo``)
are copied from the source. yourdfpy reads and writes the file without loading any mesh.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yourdfpy
from lxml import etree
from numpy.typing import NDArray

from fta.errors import RobotError
from fta.files import atomic_write
from fta.locking import lock
from fta.robot import Arm, sources


def joint_motion(kind: str, axis: NDArray[np.float64] | None, value: float) -> NDArray[np.float64]:
    """(4, 4) motion of a URDF joint of type ``kind`` about/along ``axis`` at ``value``."""
    a = np.array([1.0, 0.0, 0.0]) if axis is None else np.asarray(axis, dtype=float)
    norm = float(np.linalg.norm(a))
    if norm == 0.0:
        raise RobotError("a joint axis has zero length")
    a = a / norm
    T = np.eye(4)
    if kind == "prismatic":
        T[:3, 3] = value * a
    elif kind in ("revolute", "continuous"):
        K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        T[:3, :3] = np.eye(3) + math.sin(value) * K + (1.0 - math.cos(value)) * (K @ K)
    else:
        raise RobotError(f"cannot lock a joint of type '{kind}'")
    return T


def export_locked_urdf(arm: Arm, lock_values: Mapping[str, float], out: str | Path) -> Path:
    """Write the arm with ``lock_values`` (joint -> rad, or m) as fixed joints to ``out``.

    Args:
        arm: the arm (its URDF file is read again).
        lock_values: the locked joints of the arm's chain and their values.
        out: the URDF file to write (atomically).

    Returns:
        ``out``.

    Raises:
        RobotError: an unknown joint, the arm has no URDF file, or yourdfpy cannot read it.
        LockError: a value outside its joint's limits, or every joint locked.
        FtaError: ``out`` cannot be written.
    """
    locked = lock(arm, lock_values)  # validates names, limits, leaves an active joint
    if arm.source is not None:  # a xacro expanded again (MJCF is refused there)
        source_text = sources.urdf_text(arm.source).encode()
    elif arm.urdf_path is not None:
        source_text = Path(arm.urdf_path).read_bytes()
    else:
        raise RobotError(f"arm '{arm.name}' was not loaded from a URDF file; nothing to export",
                         robot=arm.name)
    where = str(arm.urdf_path or (arm.source.path if arm.source else arm.name))
    try:  # the parser of _copy_extras, first: yourdfpy falls back to another one when it fails
        source = etree.fromstring(source_text, _PARSER)
    except etree.XMLSyntaxError as exc:
        raise RobotError(f"{where}: lxml cannot read it to export it: {exc}", robot=where) from None
    try:
        # the identity filename handler keeps mesh references exactly as written (package://...)
        urdf = yourdfpy.URDF.load(io.BytesIO(source_text), build_scene_graph=False,
                                  load_meshes=False, load_collision_meshes=False,
                                  filename_handler=lambda f: f)
    except Exception as exc:  # yourdfpy raises many types on odd files
        raise RobotError(f"yourdfpy cannot read '{where}': {exc}", robot=where) from None
    values = dict(locked.lock)
    joints = {j.name: j for j in urdf.robot.joints}
    for j in urdf.robot.joints:  # followers of a locked joint stay where the leader puts them
        if j.mimic is not None and j.mimic.joint in values and j.name not in values:
            values[j.name] = (j.mimic.multiplier or 1.0) * values[j.mimic.joint] + (
                j.mimic.offset or 0.0)
    for name, value in values.items():
        j = joints[name]
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        j.origin = origin @ joint_motion(j.type, j.axis, float(value))
        j.type, j.axis, j.limit, j.mimic = "fixed", None, None, None
        j.dynamics = j.calibration = j.safety_controller = None
    urdf.robot.transmission = []  # copied from the source below (yourdfpy drops most)
    urdf.robot.name = f"{urdf.robot.name}_locked"
    tree = urdf.write_xml()
    _copy_extras(source, tree.getroot(), set(values))
    text = etree.tostring(tree, xml_declaration=True, encoding="utf-8", pretty_print=True)
    return atomic_write(Path(out), text)


_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)


def _copy_extras(src: etree._Element, root: etree._Element, locked: set[str]) -> None:
    """Append the source's top-level elements yourdfpy does not model (``transmission``,
    ``gazebo``, ...), minus what refers to a locked joint."""
    for el in src:
        if not isinstance(el.tag, str) or el.tag in ("link", "joint", "material"):
            continue
        if el.tag == "transmission":
            for j in el.findall("joint"):
                if j.get("name") in locked:
                    el.remove(j)
            if el.find("joint") is None:
                continue  # nothing left to drive
        elif el.get("reference") in locked:
            continue
        root.append(el)
