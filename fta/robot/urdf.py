"""Reading a URDF safely: bounded read, no DTD or entities, checks Pinocchio skips, model build."""

from __future__ import annotations

import os
import re
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pinocchio as pin

from fta.errors import FileTooLargeError, FtaWarning, RobotError
from fta.files import read_capped
from fta.robot.bounds import check_axis, check_size, check_tags, check_urdf_numbers
from fta.robot.registry import builtin_robots

MAX_URDF_BYTES = 50 * 2**20
"""Largest URDF read."""

_URDF_JOINT_TYPES = {"revolute", "continuous", "prismatic", "fixed", "floating", "planar"}


def read_urdf(path: Path) -> str:
    """The text of URDF file ``path``; a :class:`RobotError` says why it cannot be read."""
    where = str(path)
    too_big = f"a URDF larger than {MAX_URDF_BYTES // 2**20} MiB is refused"
    try:
        return read_capped(path, MAX_URDF_BYTES)
    except IsADirectoryError:
        raise RobotError(f"'{path}' is a directory, not a URDF file", robot=where) from None
    except FileNotFoundError:
        raise RobotError(
            f"robot '{path}' not found: not a built-in name ({', '.join(builtin_robots())}) "
            "nor an existing URDF file", robot=where,
        ) from None
    except OSError as exc:
        raise RobotError(f"cannot read '{path}': {exc.strerror}", robot=where) from None
    except FileTooLargeError as exc:
        if exc.size is None:
            raise RobotError(f"'{path}' holds more than {MAX_URDF_BYTES // 2**20} MiB; {too_big}",
                             robot=where) from None
        raise RobotError(f"'{path}' is {exc.size / 2**20:.0f} MiB; {too_big}",
                         robot=where) from None
    except UnicodeDecodeError as exc:
        raise RobotError(
            f"'{path}' is not a URDF: not UTF-8 text (byte {exc.start} is "
            f"0x{exc.object[exc.start]:02x})", robot=where,
        ) from None


def check_urdf_xml(text: str, where: str) -> set[str]:
    """Parse the URDF safely (no DTD, no entities), check what Pinocchio will not, and return the
    names of its mimic joints (Pinocchio would treat them as independent)."""
    if re.search(r"<!DOCTYPE|<!ENTITY", text, re.IGNORECASE):
        raise RobotError(
            f"{where}: DOCTYPE/ENTITY declarations are refused in a URDF (never expanded)",
            robot=where)
    check_tags(text, where)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotError(f"{where}: not a well-formed URDF (XML error: {exc})",
                         robot=where) from None
    if root.tag != "robot":
        raise RobotError(f"{where}: the root element is <{root.tag}>, a URDF needs <robot>",
                         robot=where)
    check_size(root, where)
    mimic = set()
    for joint in root.findall("joint"):
        name = str(joint.get("name"))
        if joint.find("mimic") is not None:
            mimic.add(name)
        jtype = joint.get("type")
        if jtype not in _URDF_JOINT_TYPES:
            raise RobotError(
                f"{where}: joint '{joint.get('name')}' has unknown type '{jtype}'; "
                "URDF joint types "
                f"are: {', '.join(sorted(_URDF_JOINT_TYPES))}", robot=where, joint=name,
            )
        for axis in joint.findall("axis"):  # a zero or denormal axis: Pinocchio accepts it
            check_axis(axis.get("xyz", "1 0 0"), name, jtype, where)
    check_urdf_numbers(root, where)
    return mimic


@contextmanager
def _c_stderr(captured: list[str]) -> Iterator[None]:
    """Collect what C++ code writes to file descriptor 2 (urdfdom reports errors there, several
    lines each, bypassing Python) into ``captured``."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no stderr to protect
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            captured.append(tmp.read(64 * 1024).decode("utf-8", "replace"))


def build_model(text: str, where: str) -> pin.Model:
    """Pinocchio's model of URDF ``text``; urdfdom's first error becomes a :class:`RobotError`."""
    captured: list[str] = []
    try:
        with _c_stderr(captured):
            model = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        # urdfdom's own first error says what is wrong; Pinocchio's exception only that it failed
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        why = _reports(captured, "Error:")[:1] or [first]
        raise RobotError(f"{where}: not a valid URDF, Pinocchio cannot build a model: {why[0]}",
                         robot=where) from None
    dropped = _reports(captured, "Error:")
    if dropped:  # urdfdom skipped an element it could not parse: the model is not the file's
        raise RobotError(f"{where}: not a valid URDF: {dropped[0]}", robot=where)
    for said in _reports(captured, ""):  # a model that built: urdfdom's warnings as warnings
        warnings.warn(f"{where}: urdfdom: {said}", FtaWarning, stacklevel=2)
    return model


def _reports(captured: list[str], kind: str) -> list[str]:
    """urdfdom's messages of ``kind`` (``Error:``, ``Warning:``; "" for every one), one line
    each: its console reports are a ``Kind: message`` line then an ``at line N in ...`` line."""
    lines = [ln.strip() for ln in "".join(captured).splitlines() if ln.strip()]
    said = [ln.split(":", 1)[1].strip() if ":" in ln.split()[0] else ln for ln in lines
            if ln.startswith(kind) and not ln.startswith("at line ")]
    return [s.split(".  ")[0] for s in said]  # urdfdom appends advice after two spaces
