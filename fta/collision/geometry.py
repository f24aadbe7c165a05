"""An arm's collision geometry: Pinocchio's ``GeometryModel`` built from the URDF's
``<collision>`` elements (mesh references resolved as the arm's loader resolves them)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from fta.errors import CollisionError, FtaError, OptionError
from fta.robot import Arm, builtin_robots, sources

#: The collision model every arm has: its description's own ``<collision>`` elements.
URDF_MODEL = "urdf"
#: The collision model every arm has: its own elements, each mesh replaced by the convex hull
#: of its vertices (a hull holds its mesh: never "free" where the mesh collides, up to coal's
#: GJK tolerance). On an arm without meshes it is the ``urdf`` model.
HULL_MODEL = "hull"
#: How closely (m) a sphere must sit on a cylinder's end and match its radius to make a capsule.
CAPSULE_TOLERANCE = 1e-9


def _description(arm: Arm) -> tuple[str, Path]:
    """The arm's URDF text and the folder its relative mesh paths start from."""
    if arm.source is not None:
        return sources.urdf_text(arm.source), Path(arm.source.path).parent
    if arm.urdf_path is None:
        raise CollisionError(f"'{arm.name}' has no description file to read collision "
                             "geometry from")
    path = Path(arm.urdf_path)
    return path.read_text(encoding="utf-8"), path.parent


def own_collision_elements(arm: Arm) -> int | None:
    """How many ``<collision>`` elements the arm's own URDF (or expanded xacro) has.

    Args:
        arm: the arm.

    Returns:
        The count, or ``None`` when the description is no URDF text (MJCF, or none at all).
    """
    if arm.source is not None and arm.source.kind == "mjcf":
        return None
    try:
        text, _ = _description(arm)
        return sum(1 for _ in ET.fromstring(text).iter("collision"))
    except (CollisionError, OSError, ET.ParseError):
        return None


def collision_models(arm: Arm) -> dict[str, Path | None]:
    """The collision models of ``arm`` by name.

    Args:
        arm: the arm; a built-in robot's models are found by its URDF path.

    Returns:
        ``{"urdf": None, "hull": None, ...}``: ``urdf`` is the description's own
        ``<collision>`` elements, ``hull`` the same with each mesh's convex hull
        (:data:`HULL_MODEL`); the others, those its registry entry lists (Panda's
        ``primitive`` capsules), each a URDF file.
    """
    out: dict[str, Path | None] = {URDF_MODEL: None, HULL_MODEL: None}
    if arm.urdf_path is None:
        return out
    here = Path(arm.urdf_path).resolve()
    for entry in builtin_robots().values():
        if entry.urdf.resolve() == here:
            out.update(entry.collision_models)
    return out


def model_file(arm: Arm, model: str) -> Path | None:
    """The URDF of collision model ``model`` of ``arm``.

    Args:
        arm: the arm; model: a name of :func:`collision_models`.

    Returns:
        The model's URDF file, or ``None`` for ``urdf`` and ``hull`` (the arm's own
        description).

    Raises:
        OptionError: a model the arm does not have, naming those it has.
    """
    models = collision_models(arm)
    if model not in models:
        raise OptionError(f"unknown collision model '{model}' for '{arm.name}'; its models "
                          f"are: {', '.join(models)}", option="collision_model", value=model,
                          choices=tuple(models))
    return models[model]


def collision_geometry(arm: Arm, package_dirs: Mapping[str, str | Path] | None = None,
                       model: str = URDF_MODEL) -> pin.GeometryModel:
    """Pinocchio's collision geometry of ``arm`` (no collision pairs yet).

    Args:
        arm: the arm (URDF, xacro or MJCF).
        package_dirs: package name -> folder for ``package://`` references (default: the
            arm's own, as for a xacro, else the nearest folder of that name above the URDF).
        model: ``urdf`` (the description's own ``<collision>`` elements), ``hull`` (the
            same, each mesh's convex hull: :func:`hulls`) or another of
            :func:`collision_models`: that URDF's ``<collision>`` elements, placed on the
            arm's links of the same names (its joints are not read).

    Raises:
        CollisionError: a mesh file is missing, a model's link the arm does not have.
        OptionError: an unknown model.
    """
    path = model_file(arm, model)
    if model == HULL_MODEL:
        return hulls(collision_geometry(arm, package_dirs))
    if path is not None:
        return _model_geometry(arm, path, package_dirs)
    if arm.source is not None and arm.source.kind == "mjcf":
        return pin.buildGeomFromMJCF(arm.model, arm.source.path, pin.GeometryType.COLLISION)
    if package_dirs is None and arm.source is not None:
        package_dirs = dict(arm.source.package_dirs)
    text, base = _description(arm)
    return _geometry(arm, text, base, package_dirs)


def _model_geometry(arm: Arm, path: Path,
                    package_dirs: Mapping[str, str | Path] | None) -> pin.GeometryModel:
    """The ``<collision>`` elements of the model URDF ``path`` on the arm's links."""
    try:
        text = path.read_text(encoding="utf-8")
        root = ET.fromstring(text)
    except (OSError, ET.ParseError) as exc:
        raise CollisionError(f"collision model '{path}' cannot be read: {exc}",
                             path=str(path)) from None
    links = {f.name for f in arm.model.frames if f.type == pin.FrameType.BODY}
    for link in root.iter("link"):
        if link.find("collision") is not None and link.get("name") not in links:
            raise CollisionError(f"collision model '{path}' has geometry on link "
                                 f"'{link.get('name')}', which '{arm.name}' does not have",
                                 path=str(path))
    return capsules(_geometry(arm, text, path.parent, package_dirs))


def capsules(geom: pin.GeometryModel) -> pin.GeometryModel:
    """``geom`` with each cylinder whose two end caps are spheres of its radius on the same
    frame (a URDF's way of writing a capsule) replaced by one coal capsule: the same set of
    points, so the same answers, with one geometry where there were three (a link pair's 9
    geometry pairs become 1). Other geometries are kept, in order.

    Args:
        geom: a collision geometry (no collision pairs yet).

    Returns:
        A new geometry model, the capsules in their cylinder's place and name.
    """
    objs = list(geom.geometryObjects)
    merged: dict[int, set[int]] = {}
    used: set[int] = set()
    for i, c in enumerate(objs):
        if not isinstance(c.geometry, pin.coal.Cylinder):
            continue
        r, h = c.geometry.radius, c.geometry.halfLength
        ends = [c.placement.act(np.array([0.0, 0.0, z])) for z in (h, -h)]
        caps = set()
        for end in ends:
            for j, s in enumerate(objs):
                if (j not in used and j not in caps and isinstance(s.geometry, pin.coal.Sphere)
                        and s.parentFrame == c.parentFrame and s.parentJoint == c.parentJoint
                        and abs(s.geometry.radius - r) <= CAPSULE_TOLERANCE
                        and np.linalg.norm(s.placement.translation - end) <= CAPSULE_TOLERANCE):
                    caps.add(j)
                    break
        if len(caps) == 2:
            merged[i] = caps
            used |= caps | {i}
    out = pin.GeometryModel()
    for i, g in enumerate(objs):
        if i in merged:
            capsule = g.copy()
            capsule.geometry = pin.coal.Capsule(g.geometry.radius, 2 * g.geometry.halfLength)
            out.addGeometryObject(capsule)
        elif i not in used:
            out.addGeometryObject(g)
    return out


def convex_hull(g: pin.GeometryObject, faces: bool = False) -> pin.GeometryObject | None:
    """A copy of geometry ``g`` whose geometry is the convex hull of its mesh's vertices
    (qhull); ``None`` for a geometry that is no mesh (a primitive is its own hull) or a flat
    mesh qhull cannot wrap. ``faces``: keep the hull's triangles, which makes it a coal
    ``Convex`` that pickles (a model's geometry goes to every worker of a table); without,
    a bare ``ConvexBase`` (the staged test's own hulls, built in each process)."""
    geo = g.geometry
    if not isinstance(geo, pin.coal.BVHModelBase) or geo.num_vertices < 4:
        return None
    points = pin.coal.StdVec_Vec3s()
    for v in np.asarray(geo.vertices(), dtype=float):
        points.append(v)
    try:
        hull = pin.coal.ConvexBase.convexHull(points, faces, "Qt")
    except (RuntimeError, ValueError):  # qhull: flat or degenerate point set
        return None
    out = g.copy()
    out.geometry = hull
    return out


def hulls(geom: pin.GeometryModel) -> pin.GeometryModel:
    """``geom`` with each mesh replaced by its convex hull (:func:`convex_hull`; a flat mesh
    qhull cannot wrap is kept), in order and name.

    Args:
        geom: a collision geometry (no collision pairs yet).

    Returns:
        A new geometry model.
    """
    out = pin.GeometryModel()
    for g in geom.geometryObjects:
        h = convex_hull(g, faces=True)
        out.addGeometryObject(g if h is None else h)
    return out


def _geometry(arm: Arm, text: str, base: Path,
              package_dirs: Mapping[str, str | Path] | None) -> pin.GeometryModel:
    """The collision geometry of URDF ``text`` (meshes relative to ``base``) on ``arm``."""
    root = ET.fromstring(text)  # already parsed once safely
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
