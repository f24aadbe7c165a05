"""The built-in robots: ``robots/registry.toml`` read into typed, frozen entries."""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from fta.errors import RobotError

Source = Literal["fta", "example-robot-data"]
SOURCES: tuple[Source, ...] = get_args(Source)


@dataclass(frozen=True)
class BuiltinRobot:
    """One built-in robot.

    Attributes:
        name: the name ``fta.load`` and the CLI take.
        urdf: the URDF file.
        ee: the default end-effector frame.
        description: one line for ``fta robots``.
        source: ``fta`` (a file shipped with fta) or ``example-robot-data`` (a file of that
            package's installed robots folder).
        collision_models: other collision models the robot ships, by name (``primitive``: a
            sphere/cylinder model), each a URDF whose links carry the same names; the URDF's
            own ``<collision>`` elements are the model ``urdf``, always there.
    """

    name: str
    urdf: Path
    ee: str
    description: str
    source: Source = "fta"
    collision_models: Mapping[str, Path] = field(default_factory=dict)


def _erd_robots_dir() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - a dependency
        raise RobotError(
            "example-robot-data is not installed; pip install example-robot-data") from exc
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


def _robots_folder() -> Path:
    """``robots/``: installed as ``fta.robots``; in a source checkout, beside the package."""
    try:
        return Path(str(importlib.resources.files("fta.robots")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "robots"


def _entry(name: str, entry: dict, folder: Path) -> BuiltinRobot:
    source = entry.get("source")
    if source not in SOURCES:
        raise RobotError(f"built-in robot '{name}' has source {source!r}; sources are: "
                         f"{', '.join(SOURCES)}", robot=name)
    base = folder if source == "fta" else _erd_robots_dir()
    models = {str(k): Path(str(base / v)) for k, v in entry.get("collision_models", {}).items()}
    return BuiltinRobot(name, Path(str(base / entry["urdf"])), entry["ee"], entry["description"],
                        source, models)


def builtin_robots() -> dict[str, BuiltinRobot]:
    """The built-in robots by name, in the order of ``robots/registry.toml``."""
    folder = _robots_folder()
    table = tomllib.loads((folder / "registry.toml").read_text())
    return {name: _entry(name, entry, folder) for name, entry in table.items()}
