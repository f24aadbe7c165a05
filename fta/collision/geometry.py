"""An arm's collision geometry: Pinocchio's ``GeometryModel`` built from the URDF's
``<collision>`` elements (mesh references resolved as the arm's loader resolves them)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import pinocchio as pin

from fta.errors import CollisionError, FtaError
from fta.robot import Arm, sources


def _description(arm: Arm) -> tuple[str, Path]:
    """The arm's URDF text and the folder its relative mesh paths start from."""
    if arm.source is not None:
        return sources.urdf_text(arm.source), Path(arm.source.path).parent
    if arm.urdf_path is None:
        raise CollisionError(f"'{arm.name}' has no description file to read collision "
                             "geometry from")
    path = Path(arm.urdf_path)
    return path.read_text(encoding="utf-8"), path.parent


def collision_geometry(arm: Arm,
                       package_dirs: Mapping[str, str | Path] | None = None) -> pin.GeometryModel:
    """Pinocchio's collision geometry of ``arm`` (no collision pairs yet).

    Args:
        arm: the arm (URDF, xacro or MJCF).
        package_dirs: package name -> folder for ``package://`` references (default: the
            arm's own, as for a xacro, else the nearest folder of that name above the URDF).

    Raises:
        CollisionError: a mesh file is missing.
    """
    if arm.source is not None and arm.source.kind == "mjcf":
        return pin.buildGeomFromMJCF(arm.model, arm.source.path, pin.GeometryType.COLLISION)
    if package_dirs is None and arm.source is not None:
        package_dirs = dict(arm.source.package_dirs)
    text, base = _description(arm)
    root = ET.fromstring(text)  # already parsed once safely by fta.robot.load
    for link in root.iter("link"):
        for el in link.findall("visual"):  # never checked; spares loading their meshes
            link.remove(el)
        for mesh in link.iter("mesh"):
            uri = str(mesh.get("filename", ""))
            try:
                file = sources.resolve_uri(uri, package_dirs, base)
            except FtaError as exc:
                raise CollisionError(f"collision mesh '{uri}': {exc}", path=uri) from None
            if not file.is_file():
                raise CollisionError(f"collision mesh '{uri}' not found ({file})",
                                     path=str(file))
            mesh.set("filename", str(file))
    return pin.buildGeomFromUrdfString(arm.model, ET.tostring(root, encoding="unicode"),
                                       pin.GeometryType.COLLISION)
