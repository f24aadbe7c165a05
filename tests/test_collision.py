"""Self-collision: the pairs checked, the batched check against geometry and against Pinocchio's
own per-configuration loop, and bad input."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy import optimize

import fta
from fta.cli import main
from fta.collision import collision_geometry, collision_models, self_collision, shipped_srdf
from fta.collision.bounds import (
    PLANES,
    bounding_capsule,
    convex_solid,
    hull_points,
    inner_radius,
    pairs_near,
    support_planes,
)
from fta.collision.geometry import convex_hull
from fta.collision.pairs import GJK_TOLERANCE
from fta.errors import CollisionError, OptionError
from fta.robot import registry as reg
from fta.sampling import uniform
from tests.collision_arms import Q_STAR, sphere_cylinder_distance, write_folding
from tests.containment import contained


@pytest.fixture(scope="module")
def folding(tmp_path_factory: pytest.TempPathFactory) -> fta.Arm:
    return fta.load(write_folding(tmp_path_factory.mktemp("folding")), ee="ee")


@pytest.mark.parametrize("offset", [0.0, 0.12])
def test_answers_agree_with_the_sphere_cylinder_distance(tmp_path: Path, offset: float) -> None:
    arm = fta.load(write_folding(tmp_path, offset), ee="ee")
    test = self_collision(arm, workers=1)
    assert test.pairs == (("link1", "link3"),) and test.srdf is None
    theta = uniform(arm.limits, 4000, seed=1)
    d = sphere_cylinder_distance(theta, offset)
    clear = np.abs(d) > 1e-6  # coal's own tolerance decides exact contact
    hit = test.in_collision(theta)
    assert 0.05 < hit.mean() < 0.5
    np.testing.assert_array_equal(hit[clear], d[clear] < 0)


def test_folding_arm_collides_exactly_beyond_the_known_angle(folding: fta.Arm) -> None:
    q2 = np.array([Q_STAR - 1e-4, Q_STAR + 1e-4, -Q_STAR + 1e-4, -Q_STAR - 1e-4, 0.0, 3.1])
    theta = np.column_stack([np.full(6, 0.7), q2, np.full(6, -2.0)])
    np.testing.assert_array_equal(self_collision(folding, workers=1).in_collision(theta),
                                  [False, True, False, True, False, True])


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_fraction_matches_a_plain_pinocchio_loop_with_the_srdf(name: str) -> None:
    arm = fta.load(name)
    test = self_collision(arm)
    assert test.srdf is not None and test.srdf.name == f"{name}.srdf"
    theta = uniform(arm.limits, 300, seed=4)
    geom = collision_geometry(arm)
    loop = pinocchio_loop(arm, geom, test.srdf, theta)
    # coal's triangle test calls a geometry wholly inside a mesh free: UR5's end box inside
    # its upper arm or forearm (5 of these 300), by rays from its corners
    inside = contained(arm, geom, [(p.first, p.second) for p in geom.collisionPairs], theta)
    np.testing.assert_array_equal(test.in_collision(theta), loop | inside)
    assert (inside & ~loop).sum() == (5 if name == "ur5" else 0)
    assert 0.0 < loop.mean() < 0.3  # some, but not most, random configurations collide


def pinocchio_loop(arm: fta.Arm, geom: pin.GeometryModel, srdf: Path,
                   theta: np.ndarray) -> np.ndarray:
    """Pinocchio's own answers: every pair of ``geom`` but the SRDF's disabled ones, checked
    per configuration (stop at the first collision), with fta's GJK tolerance."""
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(arm.model, geom, str(srdf))
    data, gdata = arm.model.createData(), geom.createData()
    for request in gdata.collisionRequests:
        request.gjk_tolerance = GJK_TOLERANCE
    return np.array([pin.computeCollisions(arm.model, data, geom, gdata, q, True)
                     for q in arm.configuration(theta)])


def test_automatic_list_disables_adjacent_and_default_pairs(tmp_path: Path) -> None:
    # link 2's box is adjacent to link 1 and link 3; the ee's big sphere (fixed to link 3)
    # overlaps link 1's cylinder at the neutral pose; link 1 and link 3 stay checked
    text = write_folding(tmp_path).read_text().replace(
        '<link name="link2"/>',
        '<link name="link2"><collision><geometry><box size="0.06 0.06 0.06"/></geometry>'
        '</collision></link>').replace(
        '<link name="ee"/>',
        '<link name="ee"><collision><geometry><sphere radius="0.9"/></geometry></collision>'
        '</link>')
    path = tmp_path / "three.urdf"
    path.write_text(text)
    test = self_collision(fta.load(path, ee="ee"), workers=1)
    assert test.pairs == (("link1", "link3"),)
    reasons = {(d.link1, d.link2): d.reason for d in test.disabled}
    assert reasons == {("link1", "link2"): "adjacent", ("link2", "link3"): "adjacent",
                       ("ee", "link2"): "adjacent", ("ee", "link1"): "default"}
    assert "automatic: adjacent 3, default 1" in test.summary()


def test_srdf_removes_its_pairs(folding: fta.Arm, tmp_path: Path) -> None:
    srdf = tmp_path / "f.srdf"
    srdf.write_text('<robot name="folding"><disable_collisions link1="link3" link2="link1" '
                    'reason="User"/></robot>')
    test = self_collision(folding, srdf=srdf)
    assert test.pairs == () and test.disabled[0].reason == "User"
    assert not test.in_collision(np.array([[0.0, 3.1, 0.0]])).any()


def test_builtin_srdfs_are_found_by_the_package_convention() -> None:
    ur5 = fta.load("ur5")
    assert ur5.urdf_path is not None and shipped_srdf(ur5.urdf_path).name == "ur5.srdf"
    assert shipped_srdf(Path("/nowhere/urdf/x.urdf")) is None


@pytest.mark.parametrize("body, message", [
    (None, "SRDF '{p}' not found"),
    ("<robot><disable", "SRDF '{p}' is not well-formed XML (unclosed token: line 1, column 7)"),
    ("<srdf/>", "SRDF '{p}': the root element is <srdf>, an SRDF needs <robot>"),
    ('<robot><disable_collisions link1="link1" link2="elbow"/></robot>',
     "SRDF '{p}' disables link 'elbow', which the robot does not have; its links are: base, "
     "ee, link1, link2, link3"),
    ('<robot><disable_collisions link1="link1"/></robot>',
     "SRDF '{p}': a <disable_collisions> entry lacks link1 or link2"),
])
def test_bad_srdf_is_one_clear_error(folding: fta.Arm, tmp_path: Path, body: str | None,
                                     message: str) -> None:
    path = tmp_path / "bad.srdf"
    if body is not None:
        path.write_text(body)
    with pytest.raises(CollisionError) as err:
        self_collision(folding, srdf=path)
    assert str(err.value) == message.format(p=path)


def test_robot_without_collision_geometry_is_refused(planar3r: fta.Arm) -> None:
    with pytest.raises(CollisionError, match=r"^'planar3r' has no collision geometry on links"):
        self_collision(planar3r)


def test_unknown_mode_and_srdf_without_self_are_refused(folding: fta.Arm) -> None:
    with pytest.raises(OptionError,
                       match=r"^unknown collision mode 'floor'; modes are: off, self, scene$"):
        fta.collision.resolve(folding, "floor")
    with pytest.raises(OptionError, match=r"^--srdf needs --collisions self or scene$"):
        fta.collision.resolve(folding, "off", srdf="x.srdf")


def test_spheres_hold_every_vertex_and_sit_with_the_capsules_where_pinocchio_places_them() -> None:
    arm = fta.load("panda")
    test = self_collision(arm, workers=1)
    checker = test._checker
    geom = test.geometry
    theta = uniform(arm.limits, 50, seed=2)
    centres = checker.centres(theta)
    ends = checker.place(theta, capsules=True)[1]
    data, gdata = arm.model.createData(), geom.createData()
    for s, q in enumerate(arm.configuration(theta)):
        pin.updateGeometryPlacements(arm.model, data, geom, gdata, q)
        for k, g in enumerate(geom.geometryObjects):
            sphere = checker.spheres[k]
            assert sphere is not None and sphere.ends is not None
            local = g.geometry.aabb_center
            np.testing.assert_allclose(centres[s, k], gdata.oMg[k].act(local), atol=1e-12)
            joint = data.oMi[g.parentJoint]  # the capsule's ends are in its joint's frame
            np.testing.assert_allclose(ends[s, k], [joint.act(e) for e in sphere.ends],
                                       atol=1e-12)
    for k, g in enumerate(geom.geometryObjects):
        sphere = checker.spheres[k]
        if hasattr(g.geometry, "vertices"):  # meshes: every vertex inside
            v = np.asarray(g.geometry.vertices())
            far = np.linalg.norm(v - g.geometry.aabb_center, axis=1).max()
            assert far <= sphere.radius * (1 + 1e-12)
        else:  # the fingers' boxes: the half diagonal
            assert isinstance(g.geometry, pin.coal.Box)
            half = np.asarray(g.geometry.halfSide)
            assert sphere.radius == pytest.approx(np.linalg.norm(half), rel=1e-12)


@pytest.mark.parametrize("model", ["urdf", "hull", "primitive"])
def test_no_pair_in_collision_has_apart_bounding_spheres_or_capsules(model: str) -> None:
    # per pair, against Pinocchio checking every pair at every configuration (no stop)
    arm = fta.load("panda")
    test = self_collision(arm, workers=1, model=model)
    geom, checker = test.geometry, test._checker
    theta = uniform(arm.limits, 400, seed=5)
    every = range(len(checker.pairs))
    spheres = checker.near(theta, every, capsules=False)
    near = checker.near(theta, every)
    data, gdata = arm.model.createData(), geom.createData()
    hits = np.zeros_like(near)
    for s, q in enumerate(arm.configuration(theta)):
        pin.computeCollisions(arm.model, data, geom, gdata, q, False)
        hits[s] = [r.isCollision() for r in gdata.collisionResults]
    assert hits.any() and not (hits & ~near).any()
    assert not (near & ~spheres).any()
    assert spheres.mean() < 0.2  # the spheres spare most pairs
    if model != "primitive":  # and the capsules most of the rest (on capsules: no gain)
        assert near.sum() < 0.5 * spheres.sum()


def segment_distance_by_search(p: np.ndarray, q: np.ndarray, r: np.ndarray,
                               s: np.ndarray) -> float:
    """The distance of segments pq and rs by a 401 x 401 grid of their points, refined by
    scipy's bounded minimiser from the best one."""
    u = np.linspace(0.0, 1.0, 401)
    a, b = p + u[:, None] * (q - p), r + u[:, None] * (s - r)
    d = np.linalg.norm(a[:, None] - b[None], axis=2)
    i, j = np.unravel_index(np.argmin(d), d.shape)
    res = optimize.minimize(lambda x: np.linalg.norm(p + x[0] * (q - p) - r - x[1] * (s - r)),
                            [u[i], u[j]], bounds=[(0, 1), (0, 1)], method="L-BFGS-B",
                            options={"ftol": 1e-15, "gtol": 1e-12})
    return float(min(res.fun, d[i, j]))


def capsules_apart(ends: np.ndarray, reach: float) -> bool:
    """Whether the compiled test calls the capsules of segments ``ends`` (2, 2, 3) with radii
    summing to ``reach`` apart (the spheres' test off)."""
    near = np.ones((1, 1), bool)
    none = np.zeros(2, np.int64)  # no planes
    pairs_near(np.zeros((1, 2, 3)), ends[None], np.zeros((1, 2, 4, 3)), np.array([0]),
               np.array([1]), np.array([-1.0]), np.array([reach]), np.array([-1.0]),
               np.full(2, -1.0), np.zeros(2), none, none, np.zeros((0, 3)), np.zeros(0), near,
               np.zeros((1, 1), bool))
    return not near[0, 0]


def test_capsule_distances_match_closed_forms_and_a_search() -> None:
    def dist(p: list, q: list, r: list, s: list) -> float:
        """The reach at which the test stops calling the segments apart (bisected)."""
        ends = np.array([[p, q], [r, s]], float)
        lo, hi = 0.0, 10.0
        for _ in range(60):
            apart = capsules_apart(ends, 0.5 * (lo + hi))
            lo, hi = (0.5 * (lo + hi), hi) if apart else (lo, 0.5 * (lo + hi))
        return hi
    # skew perpendicular lines 1 apart, crossing within both: distance 1
    assert dist([-1, 0, 0], [1, 0, 0], [0, -1, 1], [0, 1, 1]) == pytest.approx(1.0, abs=1e-4)
    # parallel, overlapping: the offset; parallel, end to end: the gap between the ends
    assert dist([0, 0, 0], [2, 0, 0], [1, 0.5, 0], [3, 0.5, 0]) == pytest.approx(0.5, abs=1e-4)
    assert dist([0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]) == pytest.approx(1.0, abs=1e-4)
    # a point against a segment, and two points
    assert dist([0, 0, 0], [0, 0, 0], [1, -1, 0], [1, 1, 0]) == pytest.approx(1.0, abs=1e-4)
    assert dist([0, 0, 0], [0, 0, 0], [0.6, 0.8, 0], [0.6, 0.8, 0]) == pytest.approx(
        1.0, abs=1e-4)
    rng = np.random.default_rng(11)
    for _ in range(40):
        p, q, r, s = rng.normal(size=(4, 3))
        want = segment_distance_by_search(p, q, r, s)
        for reach, apart in ((want * (1 - 1e-6) - 1e-9, True), (want * (1 + 1e-6) + 1e-9,
                                                                 False)):
            assert capsules_apart(np.array([[p, q], [r, s]]), reach) == apart


def test_bounding_capsules_hold_every_vertex_and_are_no_larger_than_the_spheres() -> None:
    arm = fta.load("panda")
    for model in ("urdf", "hull"):
        checker = self_collision(arm, workers=1, model=model)._checker
        for g, sphere in zip(checker.geometry.geometryObjects, checker.spheres, strict=True):
            assert sphere is not None and sphere.ends is not None
            v = hull_points(g.geometry)
            assert v is not None
            v = np.array([g.placement.act(x) for x in v])  # the joint's frame, as the ends
            u = np.linspace(0.0, 1.0, 20001)
            along = sphere.ends[0] + u[:, None] * (sphere.ends[1] - sphere.ends[0])
            step = np.linalg.norm(sphere.ends[1] - sphere.ends[0]) / 20000
            far = max(np.linalg.norm(along - x, axis=1).min() for x in v)
            assert far <= sphere.capsule_radius + step
            r, length = sphere.capsule_radius, np.linalg.norm(sphere.ends[1] - sphere.ends[0])
            volume = np.pi * r * r * length + 4 / 3 * np.pi * r ** 3
            assert volume <= 4 / 3 * np.pi * sphere.radius ** 3 * (1 + 1e-9)


def test_pair_sides_of_a_lock(folding: fta.Arm) -> None:
    test = self_collision(folding, workers=1)
    # link1's cylinder and link3's sphere: joint 1 turns both, joints 2 and 3 only the sphere
    assert test.sides([0]) == ([0], [])
    assert test.sides([1]) == ([], [0]) and test.sides([2]) == ([], [0])
    panda = self_collision(fta.load("panda"), workers=1)
    objs = panda.geometry.geometryObjects
    base = [k for k, p in enumerate(panda.geometry.collisionPairs)
            if "panda_link0" in (objs[p.first].name[:11], objs[p.second].name[:11])]
    same, straddling = panda.sides([0])  # joint 1 moves everything but the base
    assert straddling == base and sorted(same + straddling) == list(range(44))


def test_answers_do_not_depend_on_the_thread_count(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fta.collision.pairs, "PARALLEL_MIN", 1)  # every pair on 2 threads
    arm = fta.load("ur5")
    theta = uniform(arm.limits, 500, seed=8)
    one, two = self_collision(arm, workers=1), self_collision(arm, workers=2)
    np.testing.assert_array_equal(one.in_collision(theta), two.in_collision(theta))


# --------------------------------------------------------------------------- collision models

#: This checkout's robots/ (an installed fta.robots may be another checkout's copy).
ROBOTS = Path(__file__).resolve().parents[1] / "robots"


@pytest.fixture
def registry(monkeypatch: pytest.MonkeyPatch) -> None:
    """The registry read from this checkout's robots/registry.toml."""
    monkeypatch.setattr(reg, "_robots_folder", lambda: ROBOTS)


def _origin(el: ET.Element | None) -> pin.SE3:
    """A URDF <origin> as a placement (identity when absent)."""
    if el is None:
        return pin.SE3.Identity()
    xyz = np.array([float(v) for v in el.get("xyz", "0 0 0").split()])
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


def _outside(points: np.ndarray, shape: object, placement: pin.SE3) -> np.ndarray:
    """Signed distance-like excess of world points beyond a sphere or a z-axis cylinder (< 0:
    inside), from the shape's own radius and half length."""
    local = (points - placement.translation) @ placement.rotation
    if isinstance(shape, pin.coal.Sphere):
        return np.linalg.norm(local, axis=1) - shape.radius
    assert isinstance(shape, pin.coal.Cylinder)
    return np.maximum(np.hypot(local[:, 0], local[:, 1]) - shape.radius,
                      np.abs(local[:, 2]) - shape.halfLength)


def test_primitive_model_is_placed_on_panda_s_links_as_its_urdf_says(registry: None) -> None:
    arm = fta.load("panda")
    models = collision_models(arm)
    assert list(models) == ["urdf", "hull", "primitive"] and models["urdf"] is None
    path = models["primitive"]
    assert path is not None and path.name == "panda_collision.urdf"
    geom = collision_geometry(arm, model="primitive")
    # Pinocchio names the k-th <collision> of a link "<link>_<k>"; a cylinder with a sphere of
    # its radius on each end is one capsule of its name (11 of the file's 13: on panda_link7's
    # second and panda_hand's, the spheres sit 4.5 and 60 um off the ends, so the three shapes
    # stay), everything else as the file gives it
    elements = {f"{link.get('name')}_{k}": (link.get("name"), c)
                for link in ET.parse(path).getroot().iter("link")
                for k, c in enumerate(link.findall("collision"))}
    kinds = [type(g.geometry).__name__ for g in geom.geometryObjects]
    assert (kinds.count("Capsule"), kinds.count("Cylinder"), kinds.count("Sphere")) == (11, 2, 4)
    data, gdata = arm.model.createData(), geom.createData()
    q = arm.configuration(uniform(arm.limits, 1, seed=7))[0]
    pin.framesForwardKinematics(arm.model, data, q)
    pin.updateGeometryPlacements(arm.model, data, geom, gdata, q)
    for k, g in enumerate(geom.geometryObjects):
        name, c = elements[g.name]
        want = data.oMf[arm.model.getFrameId(name)] * _origin(c.find("origin"))
        np.testing.assert_allclose(gdata.oMg[k].homogeneous, want.homogeneous, atol=1e-12)
        size = c.find("geometry")[0]  # type: ignore[index]
        assert g.geometry.radius == float(size.get("radius", "nan"))
        if kinds[k] != "Sphere":
            assert 2 * g.geometry.halfLength == pytest.approx(float(size.get("length", "nan")))


def test_capsules_answer_as_pinocchio_on_the_file_s_cylinders_and_spheres(
        registry: None) -> None:
    arm = fta.load("panda")
    path = collision_models(arm)["primitive"]
    raw = pin.buildGeomFromUrdf(arm.model, str(path), pin.GeometryType.COLLISION)
    assert len(raw.geometryObjects) == 39  # 13 capsules as a cylinder and two spheres each
    test = self_collision(arm, workers=1, model="primitive")
    assert test.srdf is not None
    theta = uniform(arm.limits, 300, seed=8)
    loop = pinocchio_loop(arm, raw, test.srdf, theta)
    np.testing.assert_array_equal(test.in_collision(theta), loop)
    assert 0.03 < loop.mean() < 0.3


def test_primitive_model_holds_the_meshes_and_is_conservative(registry: None) -> None:
    arm = fta.load("panda")
    mesh = collision_geometry(arm)
    # the file's own spheres and cylinders (a capsule is their union)
    raw = pin.buildGeomFromUrdf(arm.model, str(collision_models(arm)["primitive"]),
                                pin.GeometryType.COLLISION)
    data, gm, gp = arm.model.createData(), mesh.createData(), raw.createData()
    for q in arm.configuration(uniform(arm.limits, 3, seed=1)):
        pin.updateGeometryPlacements(arm.model, data, mesh, gm, q)
        pin.updateGeometryPlacements(arm.model, data, raw, gp, q)
        for k, g in enumerate(mesh.geometryObjects):
            if not hasattr(g.geometry, "vertices"):  # the fingers' boxes
                continue
            v = np.asarray(g.geometry.vertices())
            world = v @ gm.oMg[k].rotation.T + gm.oMg[k].translation
            out = np.min([_outside(world, h.geometry, gp.oMg[j])
                          for j, h in enumerate(raw.geometryObjects)], axis=0)
            # measured: the base's rim (link0) up to 10.5 mm and the hand's tip 6.5 mm stick
            # out of the capsules; every other mesh lies at least 5 mm inside them
            assert out.max() < 0.012 and (out > 0.005).mean() < 0.15, g.name
    theta = uniform(arm.limits, 2000, seed=3)
    a = self_collision(arm, workers=1).in_collision(theta)
    b = self_collision(arm, workers=1, model="primitive").in_collision(theta)
    assert not (a & ~b).any()  # every mesh collision is a capsule collision
    # and the capsules collide more often: 3.8 % against 10.9 % on 4000 configurations
    # (benchmarks/README.md), so the primitive model is a conservative, not a close, one
    extra = float((b & ~a).mean())
    assert 0.04 < extra < 0.11


def test_collision_model_bad_input_is_one_line(registry: None, folding: fta.Arm,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["workspace", "panda", "--lock", "panda_joint4=-1", "--collisions", "self",
                 "--collision-model", "spheres"])
    assert (code, capsys.readouterr().err) == (2, "fta: error: unknown collision model "
                                                  "'spheres' for 'panda'; its models are: urdf, "
                                                  "hull, primitive\n")
    code = main(["workspace", "panda", "--lock", "panda_joint4=-1", "--collision-model",
                 "primitive"])
    assert (code, capsys.readouterr().err) == (
        2, "fta: error: --collision-model needs --collisions self or scene\n")
    with pytest.raises(OptionError, match=r"^unknown collision model 'primitive' for "
                                          r"'folding'; its models are: urdf, hull$"):
        self_collision(folding, model="primitive")
    assert main(["info", "panda"]) == 0
    assert ("collision models (--collision-model): urdf (the URDF's 17 <collision> elements), "
            "hull (each mesh of those by its convex hull), primitive (panda_collision.urdf)"
            ) in capsys.readouterr().out


def test_support_planes_hold_every_vertex_and_are_a_box_s_faces() -> None:
    # a box: its six faces, in closed form; a swept sphere moves them out by its radius
    box = pin.coal.Box(0.2, 0.1, 0.4)
    box.setSweptSphereRadius(0.01)
    planes = support_planes(box)
    assert planes is not None
    n, d = planes
    faces = {(tuple(np.round(v).astype(int)), round(float(o), 12)) for v, o in zip(n, d,
                                                                                 strict=True)}
    assert faces == {((sx * (i == 0), sx * (i == 1), sx * (i == 2)), round(h + 0.01, 12))
                     for i, h in enumerate((0.1, 0.05, 0.2)) for sx in (-1, 1)}
    assert support_planes(pin.coal.Sphere(0.1)) is None  # no points: no planes
    # Panda's meshes and hulls: unit normals, every vertex inside every plane, the largest kept
    checker = self_collision(fta.load("panda"), workers=1, model="hull")._checker
    for g, sphere in zip(checker.geometry.geometryObjects, checker.spheres, strict=True):
        assert sphere is not None and sphere.planes is not None
        n, d = sphere.planes  # the joint's frame, as the capsule
        v = np.array([g.placement.act(x) for x in hull_points(g.geometry)])
        assert len(d) == min(PLANES, len(d)) and len(d) >= 6
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
        assert (v @ n.T <= d + 1e-12).all()
        assert np.isclose(v @ n.T, d, atol=1e-12).any(axis=0).all()  # each touches the hull


def test_inner_capsule_of_a_box_in_closed_form() -> None:
    # a 0.2 x 0.1 x 0.4 box, the segment on its long axis to 0.15 of its centre: the inner
    # radius is the nearest face, the side at 0.05 (the end faces are 0.2 - 0.15 away)
    box = pin.coal.Box(0.2, 0.1, 0.4)
    assert inner_radius(box, np.array([[0, 0, -0.15], [0, 0, 0.15]])) == pytest.approx(0.05)
    assert inner_radius(box, np.array([[0, 0, -0.18], [0, 0, 0.18]])) == pytest.approx(0.02)
    assert inner_radius(box, np.array([[0, 0, 0.0], [0, 0, 0.3]])) == 0.0  # an end outside
    # a sphere and a capsule are their own inner capsules, about their own segments only
    assert inner_radius(pin.coal.Sphere(0.1), np.zeros((2, 3))) == 0.1
    assert inner_radius(pin.coal.Capsule(0.1, 0.4), np.array([[0, 0, -0.2], [0, 0, 0.2]])) == 0.1
    assert inner_radius(pin.coal.Capsule(0.1, 0.4), np.array([[0, 0, -0.1], [0, 0, 0.2]])) == 0.0
    assert inner_radius(pin.coal.Cylinder(0.1, 0.4), np.array([[0, 0, -0.2], [0, 0, 0.2]])) == 0.0


def test_convex_solids_are_the_shapes_coal_treats_as_their_points_hull() -> None:
    assert all(convex_solid(g) for g in (pin.coal.Box(1, 2, 3), pin.coal.Sphere(0.1),
                                         pin.coal.Capsule(0.1, 0.4)))
    assert not convex_solid(pin.coal.Cylinder(0.1, 0.4))  # (no inner capsule about its axis)
    # a cube whose top is dented in to its centre: the mesh, and a convex that keeps its
    # triangles (a URDF's <convex> tag), are no solids; its hull is
    corners = [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    vertices = np.array([*corners, [0.0, 0.0, 0.5]])
    top = [(1, 3, 8), (3, 7, 8), (7, 5, 8), (5, 1, 8)]
    sides = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4), (2, 6, 7),
             (2, 7, 3), (0, 4, 6), (0, 6, 2)]
    mesh = pin.coal.BVHModelOBBRSS()
    mesh.beginModel(len(top) + len(sides), len(vertices))
    for v in vertices:
        mesh.addVertex(v)
    for t in top + sides:
        mesh.addTriangle(*(vertices[i] for i in t))
    mesh.endModel()
    assert not convex_solid(mesh)
    mesh.buildConvexRepresentation(False)
    assert mesh.convex.num_polygons == 14 and not convex_solid(mesh.convex)
    obj = pin.GeometryObject("dented", 0, pin.SE3.Identity(), mesh)
    hull = convex_hull(obj, faces=True)
    assert hull is not None and convex_solid(hull.geometry)
    # every hull of Panda's hull model is one
    arm = fta.load("panda")
    geom = self_collision(arm, workers=1, model="hull").geometry
    convex = [o.geometry for o in geom.geometryObjects
              if isinstance(o.geometry, pin.coal.ConvexBase)]
    assert len(convex) >= 9 and all(convex_solid(g) for g in convex)


def test_plane_test_clears_a_capsule_beyond_a_face_only() -> None:
    # a cube of half side 1 (its planes in the world), against capsules about the segment x = 1.5,
    # y in [-1, 1]: beyond the face x = 1 when the radius is below 0.5; near the edge x = y = 1
    # a capsule apart from the cube but beyond no face is left to coal (conservative)
    cube = support_planes(pin.coal.Box(2.0, 2.0, 2.0))
    assert cube is not None
    frames = np.zeros((1, 2, 4, 3))
    frames[0, :, 1:] = np.eye(3)
    start, count = np.array([0, 0]), np.array([6, 0])

    def near(ends: np.ndarray, radius: float) -> bool:
        out = np.ones((1, 1), bool)
        pairs_near(np.zeros((1, 2, 3)), np.stack([np.zeros((2, 3)), ends])[None], frames,
                   np.array([0]), np.array([1]), np.array([-1.0]), np.array([10.0]),
                   np.array([-1.0]), np.array([2.0, radius]), np.zeros(2), start, count,
                   cube[0], cube[1], out, np.zeros((1, 1), bool))
        return bool(out[0, 0])

    side = np.array([[1.5, -1.0, 0.0], [1.5, 1.0, 0.0]])
    assert not near(side, 0.49) and near(side, 0.51)
    assert near(np.array([[1.5, -1.0, 0.0], [0.9, 1.0, 0.0]]), 0.1)  # one end inside the face
    edge = np.array([[1.3, 1.3, -0.5], [1.3, 1.3, 0.5]])  # 0.42 from the edge, 0.3 from faces
    assert near(edge, 0.35)


@pytest.mark.parametrize("model", ["urdf", "hull"])
def test_pairs_the_planes_clear_are_apart_by_coal_s_distance(model: str) -> None:
    # near contact: configurations where some pair's capsules meet, bisected towards collision
    arm = fta.load("panda")
    test = self_collision(arm, workers=1, model=model)
    geom, checker = test.geometry, test._checker
    every = list(range(len(checker.pairs)))
    theta = uniform(arm.limits, 3000, seed=11)
    capsules = checker.near(theta, every, planes=False)
    rows = np.flatnonzero(capsules.any(axis=1))
    theta, capsules = theta[rows], capsules[rows]
    planes = checker.near(theta, every)
    assert not (planes & ~capsules).any()
    cleared = np.argwhere(capsules & ~planes)
    assert len(cleared) > 0.3 * capsules.sum()  # most of what the capsules leave
    data, gdata = arm.model.createData(), geom.createData()
    qs = arm.configuration(theta)
    for s, k in cleared[:: max(1, len(cleared) // 400)]:
        pin.updateGeometryPlacements(arm.model, data, geom, gdata, qs[s])
        a, b = checker.pairs[k]
        result = pin.coal.DistanceResult()
        pin.coal.distance(geom.geometryObjects[a].geometry, gdata.oMg[a],
                          geom.geometryObjects[b].geometry, gdata.oMg[b],
                          pin.coal.DistanceRequest(), result)
        assert result.min_distance >= 1e-4 - 1e-6  # BOUND_SLACK, within GJK's tolerance
    # where the inner capsules meet (no plane is tried there) the hulls are in collision
    if model == "hull":
        _, ends, _ = checker.place(theta, capsules=True)
        inner = checker._planes[1]
        deep = 0
        for s, k in np.argwhere(capsules)[::7]:
            a, b = checker.pairs[k]
            d = segment_distance_by_search(*ends[s, a], *ends[s, b])
            if inner[a] > 0 and inner[b] > 0 and d < inner[a] + inner[b] - 1e-9:
                pin.updateGeometryPlacements(arm.model, data, geom, gdata, qs[s])
                result = pin.coal.CollisionResult()
                pin.coal.collide(geom.geometryObjects[a].geometry, gdata.oMg[a],
                                 geom.geometryObjects[b].geometry, gdata.oMg[b],
                                 pin.coal.CollisionRequest(), result)
                assert result.isCollision()
                deep += 1
        assert deep >= 10


def test_a_swept_sphere_radius_widens_the_capsule() -> None:
    # coal inflates a shape by its swept-sphere radius (its bounding box too)
    plain, swollen = pin.coal.Box(0.2, 0.1, 0.4), pin.coal.Box(0.2, 0.1, 0.4)
    swollen.setSweptSphereRadius(0.05)
    a, b = bounding_capsule(plain), bounding_capsule(swollen)
    assert a is not None and b is not None
    np.testing.assert_array_equal(a[0], b[0])
    assert b[1] == pytest.approx(a[1] + 0.05, abs=1e-15)


def test_spheres_and_capsules_sit_where_pinocchio_places_them_on_a_branching_robot() -> None:
    # Tiago: a prismatic torso, an arm, a head and wheels: chains that branch, joints outside
    # the arm's chain held at their neutral, chains continuing from others
    arm = fta.load("tiago")
    test = self_collision(arm, workers=1)
    checker, geom = test._checker, test.geometry
    kinds, _, _, length, column, _, parent, _, _ = checker._packed
    joints = np.arange(column.shape[1]) < length[:, None]
    assert (kinds[joints] == 1).any() and (parent >= 0).any()  # prismatic; continued chains
    assert (column[joints] < 0).any()  # held
    theta = uniform(arm.limits, 20, seed=4)
    centres, ends, frames = checker.place(theta, capsules=True)
    data, gdata = arm.model.createData(), geom.createData()
    placed = 0
    for s, q in enumerate(arm.configuration(theta)):
        pin.updateGeometryPlacements(arm.model, data, geom, gdata, q)
        for k, g in enumerate(geom.geometryObjects):
            sphere = checker.spheres[k]
            if sphere is None or sphere.plane is not None:
                continue
            np.testing.assert_allclose(centres[s, k], gdata.oMg[k].act(g.geometry.aabb_center),
                                       atol=1e-12)
            if sphere.ends is not None:
                joint = data.oMi[g.parentJoint]
                np.testing.assert_allclose(ends[s, k], [joint.act(e) for e in sphere.ends],
                                           atol=1e-12)
                # the planes' frame: the parent joint's origin and axes
                np.testing.assert_allclose(frames[s, k, 0], joint.translation, atol=1e-12)
                np.testing.assert_allclose(frames[s, k, 1:] - frames[s, k, 0],
                                           joint.rotation.T, atol=1e-12)
            placed += 1
    assert placed >= 20 * 40
