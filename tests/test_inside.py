"""Which points a collision geometry's solid holds (fta.collision.inside), against coal's signed
distance for primitives and a point-in-polygon test for a non-convex prism mesh."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

import fta
from fta.collision import self_collision
from fta.collision.bounds import surface_depth
from fta.collision.inside import solid
from fta.sampling import uniform
from tests.collision_arms import FORK, FORK_PIECES, cube_obj, fork_obj
from tests.containment import contained
from tests.test_collision_stages import plain


def _convex() -> object:
    """The convex hull of 30 random points (coal's qhull)."""
    points = pin.coal.StdVec_Vec3s()
    for p in np.random.default_rng(2).normal(0.0, 0.15, (30, 3)):
        points.append(p)
    return pin.coal.ConvexBase.convexHull(points, True, "Qt")


def _mesh(text: str, tmp_path: Path, name: str) -> object:
    path = tmp_path / f"{name}.obj"
    path.write_text(text)
    return pin.coal.MeshLoader().load(str(path), np.ones(3))


@pytest.mark.parametrize("shape", [
    pin.coal.Box(0.3, 0.25, 0.4), pin.coal.Sphere(0.2), pin.coal.Capsule(0.12, 0.3),
    pin.coal.Cylinder(0.15, 0.4), pin.coal.Cone(0.25, 0.5), pin.coal.Ellipsoid(0.1, 0.25, 0.2),
    _convex()], ids=["box", "sphere", "capsule", "cylinder", "cone", "ellipsoid", "convex"])
def test_primitives_hold_the_points_coal_puts_inside(shape: object) -> None:
    points = np.random.default_rng(0).uniform(-0.3, 0.3, (3000, 3))
    probe, request = pin.coal.Sphere(1e-9), pin.coal.DistanceRequest()
    depth = np.empty(len(points))
    for i, p in enumerate(points):
        result = pin.coal.DistanceResult()
        depth[i] = pin.coal.distance(shape, pin.coal.Transform3s(), probe,
                                     pin.coal.Transform3s(np.eye(3), p), request, result)
    clear = np.abs(depth) > 1e-6
    got = solid(shape).holds(points)
    assert 0.05 < got.mean() < 0.6
    np.testing.assert_array_equal(got[clear], depth[clear] < 0)


def _in_fork(points: np.ndarray) -> np.ndarray:
    """Inside the fork's prism: z within its half thickness, (x, y) in one of its convex
    pieces (each counter-clockwise: left of every edge)."""
    inside = np.zeros(len(points), bool)
    for piece in FORK_PIECES:
        corners = np.array([FORK[i] for i in piece])
        edges = np.roll(corners, -1, axis=0) - corners
        rel = points[:, None, :2] - corners[None]
        left = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0] >= 0
        inside |= left.all(axis=1)
    return inside & (np.abs(points[:, 2]) <= 0.05)


def test_a_non_convex_mesh_holds_the_points_of_its_prism(tmp_path: Path) -> None:
    fork = solid(_mesh(fork_obj(), tmp_path, "fork"))
    assert fork is not None and fork.kind == "mesh" and len(fork.probes) == 1
    points = np.random.default_rng(1).uniform([0.25, -0.35, -0.08], [0.75, 0.35, 0.08],
                                              (4000, 3))
    want = _in_fork(points)
    assert 0.1 < want.mean() < 0.6
    # the gap between the prongs is in the hull, not in the fork
    gap = (points[:, 0] > 0.42) & (points[:, 0] < 0.58) & (points[:, 1] > -0.15)
    assert gap.sum() > 100 and not fork.holds(points[gap]).any()
    np.testing.assert_array_equal(fork.holds(points), want)
    # the faces turned inside out: the same solid (the winding number is -1 inside)
    text = "\n".join(" ".join([w[0], w[1], w[3], w[2]]) if w and w[0] == "f" else line
                     for line in fork_obj().splitlines() for w in [line.split()])
    flipped = solid(_mesh(text + "\n", tmp_path, "flipped"))
    assert flipped is not None
    np.testing.assert_array_equal(flipped.holds(points), want)


def test_an_open_mesh_bounds_no_solid_and_each_part_has_a_probe(tmp_path: Path) -> None:
    lines = cube_obj().splitlines()
    faces = [k for k, line in enumerate(lines) if line.startswith("f ")]
    opened = solid(_mesh("\n".join(lines[:faces[0]] + lines[faces[0] + 1:]) + "\n", tmp_path,
                         "open"))
    assert opened is not None and opened.mesh and not opened.closed
    assert len(opened.probes) == 1  # its parts can still lie inside another solid
    assert not opened.holds(np.zeros((1, 3))).any()  # but it holds nothing, not its centre
    # two cubes in one file, 1 m apart: two connected parts
    second = [f"v {float(w[1]) + 1.0} {w[2]} {w[3]}" if w[0] == "v" else
              "f " + " ".join(str(int(i) + 8) for i in w[1:])
              for w in (line.split() for line in lines)]
    two = solid(_mesh("\n".join(lines + second) + "\n", tmp_path, "two"))
    assert two is not None and len(two.probes) == 2
    assert sorted(np.round(two.probes[:, 0])) == [0.0, 1.0]
    np.testing.assert_array_equal(two.holds(np.array([[0.0, 0, 0], [1.0, 0, 0], [0.5, 0, 0]])),
                                  [True, True, False])


def test_geometry_poses_from_the_compiled_frames_are_pinocchio_s() -> None:
    """The inside test places each geometry from the joint frames the bounds' compiled pass
    placed, or where those are unknown (NaN) by Pinocchio's forward kinematics: both are
    Pinocchio's own placements (``updateGeometryPlacements``)."""
    arm = fta.load("ur5")
    test = self_collision(arm, workers=1)
    checker, geom = test._checker, test.geometry
    theta = uniform(arm.limits, 20, seed=3)
    q = arm.configuration(theta)
    every = tuple(range(len(geom.geometryObjects)))
    frames = checker.place(theta, list(every), True)[2]
    data, gdata = arm.model.createData(), geom.createData()
    for known in (frames, np.full_like(frames, np.nan)):
        rot, trans = checker._poses(known, q, every)
        for i, config in enumerate(q):
            pin.updateGeometryPlacements(arm.model, data, geom, gdata, config)
            for g in every:
                np.testing.assert_allclose(rot[g, i], gdata.oMg[g].rotation, atol=1e-12)
                np.testing.assert_allclose(trans[g, i], gdata.oMg[g].translation, atol=1e-12)


def _sampled_depth(geo: object) -> float:
    """The deepest of many points spread over each triangle of mesh ``geo`` below the hull of
    its vertices (a point's depth: its least distance below the hull's facet planes)."""
    vertices = np.asarray(geo.vertices(), dtype=float)
    tris = np.array([[geo.tri_indices(i)[k] for k in range(3)] for i in range(geo.num_tris)])
    eq = ConvexHull(vertices).equations
    u, v = np.meshgrid(np.linspace(0, 1, 21), np.linspace(0, 1, 21))
    keep = u + v <= 1
    w = np.stack([1 - u[keep] - v[keep], u[keep], v[keep]], 1)  # barycentric, (P, 3)
    points = np.einsum("pk,tkj->tpj", w, vertices[tris]).reshape(-1, 3)
    return float((-(points @ eq[:, :3].T + eq[:, 3])).min(axis=1).max())


def test_surface_depth_bounds_how_deep_a_mesh_goes_below_its_hull(tmp_path: Path) -> None:
    cube = _mesh(cube_obj(), tmp_path, "cube")
    assert surface_depth(cube) == pytest.approx(0.0, abs=1e-15)
    fork = _mesh(fork_obj(), tmp_path, "fork")
    # the prism's walls between the prongs reach 0.05 below the hull (its half thickness);
    # the bound takes each wall triangle's corners against one facet: 0.1
    assert _sampled_depth(fork) == pytest.approx(0.05, abs=1e-6)  # (single-precision OBJ)
    assert surface_depth(fork) == pytest.approx(0.1, abs=1e-6)
    geom = self_collision(fta.load("panda")).geometry
    for g in geom.geometryObjects:
        if isinstance(g.geometry, pin.coal.BVHModelBase):
            bound = surface_depth(g.geometry)
            assert bound is not None and _sampled_depth(g.geometry) <= bound + 1e-12 < 1e-3


def _dented_cube(half: float, apex: float) -> str:
    """A cube's mesh whose +x face is a pyramid dent down to ``(apex, 0, 0)``."""
    corners = [(x, y, z) for x in (-half, half) for y in (-half, half) for z in (-half, half)]
    lines = [f"v {x} {y} {z}" for x, y, z in corners] + [f"v {apex} 0 0"]
    # corner k (1-based) = 1 + 4 (x > 0) + 2 (y > 0) + (z > 0)
    quads = [(1, 2, 4, 3), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]  # -x,-y,+y,-z,+z
    for a, b, c, d in quads:
        lines += [f"f {a} {b} {c}", f"f {a} {c} {d}"]
    ring = (5, 7, 8, 6)  # the +x face's corners
    for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
        lines.append(f"f {a} {b} 9")
    return "\n".join(lines) + "\n"


def test_a_ball_in_a_mesh_s_dent_is_not_taken_for_a_collision(tmp_path: Path) -> None:
    """A closed mesh's inner capsule is shrunk by how deep its surface goes below its hull: a
    ball in a cube's deep dent lies inside the cube's hull, within the hull's inner capsule,
    but outside the mesh. The staged check calls it free, as coal's mesh test and the rays do,
    and its certificate of deep collisions does not fire there; it does where the ball is
    inside the cube's solid."""
    (tmp_path / "dent.obj").write_text(_dented_cube(0.1, 0.05))  # the dent 0.05 deep
    joint = ('<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/>'
             '<origin xyz="{4} 0 0"/><axis xyz="1 0 0"/>'
             '<limit lower="-0.6" upper="0" effort="1" velocity="1"/></joint>')
    path = tmp_path / "dent.urdf"
    path.write_text(
        '<?xml version="1.0"?>\n<robot name="dent">\n'
        '<link name="base"><collision><geometry><mesh filename="dent.obj"/></geometry>'
        '</collision></link><link name="slide"/>'
        '<link name="ball"><collision><geometry><sphere radius="0.015"/></geometry>'
        '</collision></link>'
        + joint.format("j1", "prismatic", "base", "slide", 0.0)
        + joint.format("j2", "revolute", "slide", "ball", 0.5) + "</robot>\n")
    arm = fta.load(str(path), ee="ball")
    test = self_collision(arm, workers=1)
    assert test.pairs == (("ball", "base"),)
    ball_x = np.array([0.08, 0.05, 0.0, -0.05, 0.3])  # the dent, its apex, inside twice, out
    theta = np.column_stack([ball_x - 0.5, np.zeros(5)])
    checker = test._checker
    _, sure, _ = checker._near(theta, [0])
    np.testing.assert_array_equal(sure[:, 0], [False, True, True, True, False])
    want = [False, True, True, True, False]
    np.testing.assert_array_equal(checker.check(theta), want)
    pairs = [(p.first, p.second) for p in test.geometry.collisionPairs]
    np.testing.assert_array_equal(plain(arm, test.geometry, pairs, theta)
                                  | contained(arm, test.geometry, pairs, theta), want)
