"""MJCF models through Pinocchio's MJCF parser, with one-line errors for what fta cannot
represent (a floating base, ball joints in the chain, several top-level bodies)."""

from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pinocchio as pin

from fta.errors import RobotError
from fta.robot.bounds import check_mjcf_size, check_tags
from fta.robot.sources.common import (
    MAX_BYTES,
    Description,
    Provenance,
    provenance,
    read_text,
    sha,
)


def model_from_mjcf(path: str | Path, ee: str | None = None) -> tuple[pin.Model, Provenance]:
    """Build an arm's model from an MJCF file with Pinocchio's MJCF parser.

    Hinges become revolute joints (a hinge without a range turns fully: limits [-pi, pi]),
    slides prismatic joints; ``<include>`` files are inlined first.

    Args:
        path: the MJCF (``.xml``) file.
        ee: the end-effector frame whose chain is checked (default: every joint).

    Raises:
        RobotError: one line for what fta cannot represent: a free joint (a floating base),
            a ball joint in the chain, several top-level bodies (Pinocchio reads only the
            first), a slide joint without a range, or a file Pinocchio cannot parse.
    """
    desc = describe_mjcf(Path(path), ee)
    assert desc.model is not None
    return desc.model, desc.provenance


def describe_mjcf(path: Path, ee: str | None) -> Description:
    where = f"MJCF '{path}'"
    try:
        text, raw = read_text(path)
    except OSError as exc:
        raise RobotError(f"cannot read '{path}': {exc.strerror}", robot=str(path)) from None
    hashes = {str(path.resolve()): sha(raw)}
    check_tags(text, where)
    root = _parse_xml(text, where)
    inlined = _inline_includes(root, path.parent, hashes, where, read=[len(raw)])
    check_mjcf_size(root, where)
    _check_mjcf_tree(root, where)
    coupled = frozenset(str(j.get("joint1")) for j in root.iter("joint")
                        if j.get("joint1") and j.get("joint2"))
    flat = ET.tostring(root, encoding="unicode") if inlined else text
    model = _build_mjcf(path, flat if inlined else None, where)
    _check_mjcf_model(model, ee, where)
    return Description(flat, provenance("mjcf", path, raw, {}, {}, hashes), model, coupled)


def _parse_xml(text: str, where: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotError(f"{where}: not well-formed XML ({exc})") from None
    if root.tag != "mujoco":
        raise RobotError(f"{where}: the root element is <{root.tag}>, MJCF needs <mujoco>")
    return root


def _inline_includes(root: ET.Element, folder: Path, hashes: dict[str, str], where: str,
                     read: list[int]) -> bool:
    """Replace each ``<include file=.../>`` by the children of the file's ``<mujoco>``, at most
    17 files deep; ``read[0]`` counts the bytes read, capped at MAX_BYTES for the whole tree (a
    file included twice at each of 16 levels would otherwise be read 65536 times)."""
    found = False
    stack = [(root, 0)]  # iterative: nesting depth is bounded later, after inlining
    while stack:
        el, depth = stack.pop()
        for child in list(el):
            if child.tag != "include":
                stack.append((child, depth))
                continue
            if depth > 16:
                raise RobotError(f"{where}: includes nested deeper than 16 files")
            file = folder / str(child.get("file", ""))
            try:
                text, raw = read_text(file)
            except OSError as exc:
                raise RobotError(f"{where}: <include file=\"{child.get('file')}\">: "
                                 f"{exc.strerror}") from None
            read[0] += len(raw)
            if read[0] > MAX_BYTES:
                raise RobotError(f"{where}: it and its includes hold more than "
                                 f"{MAX_BYTES // 2**20} MiB; larger descriptions are refused")
            hashes[str(file.resolve())] = sha(raw)
            check_tags(text, f"MJCF '{file}'")
            sub = _parse_xml(text, f"MJCF '{file}'")
            at = list(el).index(child)
            el.remove(child)
            for k, grandchild in enumerate(list(sub)):
                el.insert(at + k, grandchild)
                stack.append((grandchild, depth + 1))
            found = True
    return found


def _check_mjcf_tree(root: ET.Element, where: str) -> None:
    worldbody = root.find("worldbody")
    bodies = [] if worldbody is None else worldbody.findall("body")
    if not bodies:
        raise RobotError(f"{where}: <worldbody> holds no <body>")
    if len(bodies) > 1:
        names = ", ".join(str(b.get("name", "?")) for b in bodies)
        raise RobotError(f"{where}: <worldbody> holds {len(bodies)} top-level bodies ({names}); "
                         "Pinocchio's MJCF parser reads only the first: keep the arm alone")
    for body in root.iter("body"):
        for j in body:
            if j.tag == "freejoint" or (j.tag == "joint" and j.get("type") == "free"):
                raise RobotError(
                    f"{where}: body '{body.get('name', '?')}' has a free joint (a floating "
                    "base); fta analyses fixed-base arms: remove it to weld the body")


def _build_mjcf(path: Path, flat: str | None, where: str) -> pin.Model:
    try:
        if flat is None:
            return pin.buildModelFromMJCF(str(path))
        with tempfile.TemporaryDirectory() as tmp:  # the inlined model, parsed as hashed
            file = Path(tmp) / path.name
            file.write_text(flat)
            return pin.buildModelFromMJCF(str(file))
    except (RuntimeError, ValueError) as exc:
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        why = lines[lines.index("message:") + 1] if "message:" in lines[:-1] else lines[-1]
        raise RobotError(f"{where}: Pinocchio cannot build a model: {why}") from None


def _check_mjcf_model(model: pin.Model, ee: str | None, where: str) -> None:
    ids: list[int] = list(range(1, model.njoints))
    if ee is not None and model.existFrame(ee):
        ids = [j for j in model.supports[model.frames[model.getFrameId(ee)].parentJoint] if j]
    for jid in ids:
        short = model.joints[jid].shortname()
        if "Spherical" in short:
            raise RobotError(
                f"{where}: joint '{model.names[jid]}' is a ball joint; fta supports hinge and "
                "slide joints in an arm's chain (a ball is three hinges about crossing axes)",
                joint=model.names[jid])
        if "FreeFlyer" in short:
            raise RobotError(f"{where}: joint '{model.names[jid]}' is a free joint (a floating "
                             "base); fta analyses fixed-base arms", joint=model.names[jid])
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if jm.nq != 1:
            continue
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        if math.isfinite(lo) and math.isfinite(hi):
            continue
        if jm.shortname().startswith("JointModelP"):
            raise RobotError(f"{where}: slide joint '{model.names[jid]}' has no range; fta "
                             "needs the limits of a slide: add range=\"LO HI\"",
                             joint=model.names[jid])
        # an unlimited hinge turns fully: every pose is in [-pi, pi] (as a URDF continuous)
        model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q] = -math.pi, math.pi
