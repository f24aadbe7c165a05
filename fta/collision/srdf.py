"""SRDF files: the link pairs a robot's semantic description disables for collision checking,
read safely, and the SRDF a description package ships beside its URDF."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

from fta.errors import CollisionError, FileTooLargeError
from fta.files import read_capped

#: Largest SRDF read.
MAX_SRDF_BYTES = 8 * 2**20
_DOCTYPE = re.compile(r"<!DOCTYPE|<!ENTITY", re.IGNORECASE)


def read_text(path: str | Path, what: str, cap: int) -> str:
    """The text of the ``what`` file (``SRDF``, ``scene``) at ``path``, at most ``cap`` bytes.

    Raises:
        CollisionError: the file is missing, unreadable, too large or not UTF-8.
    """
    where = str(path)
    try:
        return read_capped(Path(path), cap)
    except FileNotFoundError:
        raise CollisionError(f"{what} '{where}' not found", path=where) from None
    except IsADirectoryError:
        raise CollisionError(f"{what} '{where}' is a directory, not a file",
                             path=where) from None
    except FileTooLargeError:
        raise CollisionError(f"{what} '{where}' holds more than {cap // 2**20} MiB",
                             path=where) from None
    except UnicodeDecodeError:
        raise CollisionError(f"{what} '{where}' is not UTF-8 text", path=where) from None
    except OSError as exc:
        raise CollisionError(f"cannot read {what} '{where}': {exc.strerror}",
                             path=where) from None


def read_srdf(path: str | Path) -> str:
    """The text of SRDF file ``path``, capped and without DTD or entities.

    Raises:
        CollisionError: the file is missing, unreadable, too large, not UTF-8 or declares a DTD.
    """
    where = str(path)
    text = read_text(path, "SRDF", MAX_SRDF_BYTES)
    if _DOCTYPE.search(text):
        raise CollisionError(f"SRDF '{where}': DOCTYPE/ENTITY declarations are refused",
                             path=where)
    return text


def disabled_pairs(text: str, where: str, links: Iterable[str]) -> list[tuple[str, str, str]]:
    """The ``<disable_collisions link1= link2= reason=>`` entries of SRDF ``text``, as
    (link1, link2, reason), each link checked against ``links``.

    Raises:
        CollisionError: not well-formed XML, a root other than ``<robot>``, an entry without
            both links, or a link the robot does not have.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise CollisionError(f"SRDF '{where}' is not well-formed XML ({exc})",
                             path=where) from None
    if root.tag != "robot":
        raise CollisionError(f"SRDF '{where}': the root element is <{root.tag}>, an SRDF needs "
                             "<robot>", path=where)
    known = set(links)
    out = []
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise CollisionError(f"SRDF '{where}': a <disable_collisions> entry lacks link1 or "
                                 "link2", path=where)
        for link in (a, b):
            if link not in known:
                raise CollisionError(
                    f"SRDF '{where}' disables link '{link}', which the robot does not have; "
                    f"its links are: {', '.join(sorted(known))}", path=where, link=link)
        out.append((a, b, el.get("reason") or "SRDF"))
    return out


def shipped_srdf(urdf: Path | None) -> Path | None:
    """The SRDF a description package ships for URDF ``urdf``, or ``None``.

    The convention of example-robot-data and ROS description packages: ``<pkg>/srdf/<name>.srdf``
    beside ``<pkg>/urdf/<name>.urdf`` (``ur5_robot.urdf`` -> ``ur5.srdf``).
    """
    if urdf is None:
        return None
    stem = urdf.name.removesuffix(".xacro").removesuffix(".urdf")
    folder = urdf.parent.parent / "srdf"
    for name in (stem, stem.removesuffix("_robot")):
        candidate = folder / f"{name}.srdf"
        if candidate.is_file():
            return candidate
    return None
