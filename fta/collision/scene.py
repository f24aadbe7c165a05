"""Scene obstacles: boxes, spheres, cylinders and half-spaces (a floor) fixed in the world frame,
read from a TOML file and checked strictly, as coal geometries attached to the world."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from fta.collision.srdf import read_text
from fta.errors import CollisionError

coal = pin.coal  # the collision library Pinocchio's wheel ships

#: Largest scene file read, most obstacles, largest |coordinate| or size (m).
MAX_SCENE_BYTES = 2**20
MAX_OBSTACLES = 1000
MAX_LENGTH = 1e6
#: Each shape's keys: required, then optional (a pose: position [x, y, z] m, rpy [r, p, y] rad).
SHAPES: Mapping[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "box": (("size", "position"), ("rpy", "name")),
    "sphere": (("radius", "position"), ("name",)),
    "cylinder": (("radius", "length", "position"), ("rpy", "name")),
    "halfspace": (("normal", "offset"), ("name",)),
    "floor": (("height",), ("name",)),
}


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: its shape, a name, its sizes (m) and pose in the world frame.

    A ``halfspace`` is every point ``x`` with ``normal . x <= offset``; a ``floor`` is the
    half-space below ``z = height``.
    """

    shape: str
    name: str
    sizes: tuple[float, ...]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def geometry(self) -> Any:
        """The coal geometry (in the obstacle's own frame)."""
        s = self.sizes
        if self.shape == "box":
            return coal.Box(*s)
        if self.shape == "sphere":
            return coal.Sphere(s[0])
        if self.shape == "cylinder":
            return coal.Cylinder(s[0], s[1])
        if self.shape == "floor":
            return coal.Halfspace(np.array([0.0, 0.0, 1.0]), s[0])
        return coal.Halfspace(np.array(s[:3]) / np.linalg.norm(s[:3]), s[3] / np.linalg.norm(
            s[:3]))

    def placement(self) -> pin.SE3:
        """The pose in the world frame."""
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy), np.array(self.position))

    def object(self, rotation: Any = None) -> pin.GeometryObject:
        """A Pinocchio geometry object attached to the world (joint 0, frame 0); ``rotation``:
        the arm's world -> model rotation (:attr:`fta.robot.Arm.rotation`, a planar arm
        outside the xy plane), applied to the pose given in the world frame."""
        placement = self.placement()
        if rotation is not None:
            placement = pin.SE3(np.asarray(rotation, dtype=float), np.zeros(3)) * placement
        return pin.GeometryObject(f"scene:{self.name}", 0, 0, placement, self.geometry())

    def contains(self, points: Any, rotation: Any = None) -> Any:
        """Whether each point lies in the obstacle (its boundary included).

        Args:
            points: (N, 3) in the frame of :meth:`object`: the world's, or with ``rotation``
                (the arm's world -> model rotation) the arm's model frame, where a planar
                arm's figures are drawn.
            rotation: as for :meth:`object`.

        Returns:
            (N,) booleans.
        """
        p = self.object(rotation).placement
        local = (np.asarray(points, dtype=float) - p.translation) @ p.rotation
        s = self.sizes
        if self.shape == "box":
            return np.all(np.abs(local) <= 0.5 * np.asarray(s), axis=1)
        if self.shape == "sphere":
            return np.linalg.norm(local, axis=1) <= s[0]
        if self.shape == "cylinder":
            return (np.hypot(local[:, 0], local[:, 1]) <= s[0]) & (np.abs(local[:, 2])
                                                                   <= 0.5 * s[1])
        if self.shape == "floor":
            return local[:, 2] <= s[0]
        return local @ np.asarray(s[:3]) <= s[3]

    def to_dict(self) -> dict[str, Any]:
        return {"shape": self.shape, "name": self.name, "sizes": list(self.sizes),
                "position": list(self.position), "rpy": list(self.rpy)}


def _bad(where: str, what: str) -> CollisionError:
    return CollisionError(f"scene '{where}': {what}", path=where)


def _number(where: str, label: str, value: Any, *, positive: bool = False,
            bound: float = MAX_LENGTH) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _bad(where, f"{label} must be a number; got {value!r}")
    x = float(value)
    if not math.isfinite(x) or abs(x) > bound:
        raise _bad(where, f"{label} must be a finite number within +-{bound:g}; got {value!r}")
    if positive and x <= 0:
        raise _bad(where, f"{label} must be positive; got {value!r}")
    return x


def _triple(where: str, label: str, value: Any, *, positive: bool = False,
            bound: float = MAX_LENGTH) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise _bad(where, f"{label} must be a list of 3 numbers; got {value!r}")
    x, y, z = (_number(where, f"{label}[{k}]", v, positive=positive, bound=bound)
               for k, v in enumerate(value))
    return x, y, z


def _obstacle(where: str, shape: str, k: int, entry: Any) -> Obstacle:
    label = f"{shape} {k + 1}"
    if not isinstance(entry, dict):
        raise _bad(where, f"{label} must be a table of keys; got {entry!r}")
    required, optional = SHAPES[shape]
    for key in entry:
        if key not in required + optional:
            raise _bad(where, f"{label} has an unknown key '{key}'; its keys are: "
                              f"{', '.join(required + optional)}")
    for key in required:
        if key not in entry:
            raise _bad(where, f"{label} lacks '{key}'")
    name = entry.get("name", f"{shape}{k + 1}")
    if not isinstance(name, str) or not name:
        raise _bad(where, f"{label}'s name must be a non-empty string; got {name!r}")
    pose = {}
    if "position" in required:
        pose["position"] = _triple(where, f"{label} position", entry["position"])
    if "rpy" in entry:
        pose["rpy"] = _triple(where, f"{label} rpy", entry["rpy"], bound=1e3)
    sizes: tuple[float, ...]
    if shape == "box":
        sizes = _triple(where, f"{label} size", entry["size"], positive=True)
    elif shape == "sphere":
        sizes = (_number(where, f"{label} radius", entry["radius"], positive=True),)
    elif shape == "cylinder":
        sizes = (_number(where, f"{label} radius", entry["radius"], positive=True),
                 _number(where, f"{label} length", entry["length"], positive=True))
    elif shape == "floor":
        sizes = (_number(where, f"{label} height", entry["height"]),)
    else:
        n = _triple(where, f"{label} normal", entry["normal"])
        if not 1e-9 < float(np.linalg.norm(n)):
            raise _bad(where, f"{label} normal must not be zero; got {list(n)}")
        sizes = (*n, _number(where, f"{label} offset", entry["offset"]))
    return Obstacle(shape, name, sizes, **pose)


def parse_scene(text: str, where: str) -> tuple[Obstacle, ...]:
    """The obstacles of scene TOML ``text``: arrays of tables ``[[box]]``, ``[[sphere]]``,
    ``[[cylinder]]``, ``[[halfspace]]`` and ``[[floor]]`` (or one ``[floor]``).

    Raises:
        CollisionError: malformed TOML, an unknown shape or key, a missing key, a size that is
            not positive, a number that is not finite or out of range, no obstacle, or two
            obstacles of one name.
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _bad(where, f"not valid TOML ({exc})") from None
    out: list[Obstacle] = []
    for shape, entries in doc.items():
        if shape not in SHAPES:
            raise _bad(where, f"unknown shape '{shape}'; shapes are: {', '.join(SHAPES)}")
        items: Sequence[Any] = entries if isinstance(entries, list) else [entries]
        out += [_obstacle(where, shape, k, e) for k, e in enumerate(items)]
    if not out:
        raise _bad(where, f"no obstacle; shapes are: {', '.join(SHAPES)}")
    if len(out) > MAX_OBSTACLES:
        raise _bad(where, f"{len(out)} obstacles; at most {MAX_OBSTACLES}")
    names = [o.name for o in out]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise _bad(where, f"two obstacles are named '{twice[0]}'")
    return tuple(out)


def read_scene(path: str | Path) -> tuple[Obstacle, ...]:
    """The obstacles of scene file ``path`` (:func:`parse_scene`).

    Raises:
        CollisionError: the file is missing, unreadable, too large, not UTF-8, or bad.
    """
    return parse_scene(read_text(path, "scene", MAX_SCENE_BYTES), str(path))
