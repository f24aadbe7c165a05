"""The staged pair check (bounding spheres and capsules, convex hulls with a margin, meshes)
against coal's plain mesh test: the same answer at every configuration, random ones and ones
bisected to within 1e-9 rad of contact, on Panda's meshes and on a non-convex mesh (the fork
arm)."""

from __future__ import annotations

import pickle
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import fta
from fta.collision import self_collision
from fta.collision.pairs import GJK_TOLERANCE, PairChecker
from fta.sampling import uniform
from tests.collision_arms import CUBE, FORK, FORK_PIECES, write_fork
from tests.containment import contained


def plain(arm: fta.Arm, geom: pin.GeometryModel, pairs: list[tuple[int, int]],
          theta: np.ndarray) -> np.ndarray:
    """Coal's answer, Pinocchio's loop over the pairs: a fresh ``GeometryData`` per
    configuration, every GJK started from coal's default guess (none cached from an earlier
    call, nor from an earlier triangle of the same call) with fta's tolerance."""
    model = pin.GeometryModel()
    for g in geom.geometryObjects:
        model.addGeometryObject(g)
    for a, b in pairs:
        model.addCollisionPair(pin.CollisionPair(a, b))
    data = arm.model.createData()
    out = np.zeros(len(theta), bool)
    for s, q in enumerate(arm.configuration(theta)):
        gdata = model.createData()
        for request in gdata.collisionRequests:
            request.gjk_initial_guess = pin.coal.GJKInitialGuess.DefaultGuess
            request.gjk_tolerance = GJK_TOLERANCE
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                request.enable_cached_gjk_guess = False
        out[s] = pin.computeCollisions(arm.model, data, model, gdata, q, True)
    return out


def near_contact(answer: Callable[[np.ndarray], np.ndarray], theta: np.ndarray,
                 steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Configurations on segments from each ``theta`` in collision (by ``answer``) to one that
    is not, bisected ``steps`` times (to ``2**-steps`` of the segment): every midpoint, and
    ``answer`` at each (the ends' answers first, then the midpoints')."""
    ends = answer(theta)
    hit, free = theta[ends], theta[~ends]
    lo, hi = hit[:len(free)], free[:len(hit)]  # lo in collision, hi not
    out, answers = [theta], [ends]
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        got = answer(mid)
        out.append(mid)
        answers.append(got)
        lo = np.where(got[:, None], mid, lo)
        hi = np.where(got[:, None], hi, mid)
    return np.concatenate(out), np.concatenate(answers)


def staged_agrees(arm: fta.Arm, random: int, segments: int, seed: int) -> None:
    test = self_collision(arm, workers=1)
    pairs = [(p.first, p.second) for p in test.geometry.collisionPairs]
    checker = PairChecker(arm, test.geometry, pairs, 1)

    def reference(theta: np.ndarray) -> np.ndarray:  # (a link wholly inside another too)
        return plain(arm, test.geometry, pairs, theta) | contained(arm, test.geometry, pairs,
                                                                   theta)
    theta, want = near_contact(reference, uniform(arm.limits, random, seed=seed), 34)
    assert len(theta) >= random + 34 * segments and 0.05 < want[random:].mean() < 0.95
    np.testing.assert_array_equal(checker.check(theta), want)
    # the hulls are tested, and the meshes spared, at these configurations
    assert any(checker._hull_pool(k) is not None for k in range(len(pairs)))


def test_staged_check_answers_as_the_solids_on_a_non_convex_mesh(tmp_path: Path) -> None:
    staged_agrees(fta.load(str(write_fork(tmp_path))), 400, 40, seed=3)


def test_staged_check_answers_as_the_solids_on_panda() -> None:
    staged_agrees(fta.load("panda"), 1200, 30, seed=11)


def test_answers_do_not_depend_on_what_was_checked_before() -> None:
    # coal starts GJK from the previous call's result unless told not to: near contact the
    # answer would then depend on the order, batching and stages of the configurations (as
    # it did for Panda's base mesh against a finger's box)
    arm = fta.load("panda")
    test = self_collision(arm, workers=1)
    objs, pairs = test.geometry.geometryObjects, test._checker.pairs
    k = [(objs[a].name, objs[b].name) for a, b in pairs].index(
        ("panda_link0_0", "panda_leftfinger_3"))

    def pair(theta: np.ndarray) -> np.ndarray:  # a fresh checker each time, no history
        return PairChecker(arm, test.geometry, pairs, 1, hulls=False).check(theta, [k])
    # ~250 segments bisected to contact: with Pinocchio's cached guess 8 of their 8,466
    # configurations changed their answer (20 segments, 884 configurations, showed 1)
    theta = near_contact(pair, uniform(arm.limits, 200_000, seed=2), 34)[0][200_000:]
    want = plain(arm, test.geometry, [pairs[k]], theta) | contained(arm, test.geometry,
                                                                    [pairs[k]], theta)
    assert len(theta) >= 34 * 200 and 0.05 < want.mean() < 0.95
    shuffled = np.random.default_rng(0).permutation(len(theta))
    for hulls in (False, True):
        checker = PairChecker(arm, test.geometry, pairs, 1, hulls=hulls)
        for order in (np.arange(len(theta)), np.arange(len(theta))[::-1], shuffled):
            got = np.empty(len(theta), bool)
            got[order] = checker.check(theta[order], [k])
            np.testing.assert_array_equal(got, want)


def _square(theta: np.ndarray) -> np.ndarray:
    """(N, 4, 2) the corners of the fork arm's cube (its xy square) at configurations theta."""
    a1, a = theta[:, 0], theta[:, 0] + theta[:, 1]
    c = (np.stack([0.5 * np.cos(a1), 0.5 * np.sin(a1)], 1)
         + 0.3 * np.stack([np.cos(a), np.sin(a)], 1))
    local = np.array([[-CUBE, -CUBE], [CUBE, -CUBE], [CUBE, CUBE], [-CUBE, CUBE]])
    rot = np.stack([np.stack([np.cos(a), -np.sin(a)], 1), np.stack([np.sin(a), np.cos(a)], 1)],
                   1)  # (N, 2, 2)
    return c[:, None, :] + np.einsum("nij,kj->nki", rot, local)


def _apart(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Whether convex polygons p (N, k, 2) and q (m, 2) (counter-clockwise) are apart: some
    edge normal of either separates them (the separating axis theorem)."""
    out = np.zeros(len(p), bool)
    for poly, per in ((p, True), (q[None], False)):
        edges = np.roll(poly, -1, axis=1) - poly
        normals = np.stack([edges[..., 1], -edges[..., 0]], -1)  # outward, counter-clockwise
        for e in range(poly.shape[1]):
            n = normals[:, e] if per else np.broadcast_to(normals[0, e], (len(p), 2))
            a = np.einsum("nkj,nj->nk", p, n)
            b = np.einsum("kj,nj->nk", q, n)
            out |= (a.max(1) < b.min(1)) | (b.max(1) < a.min(1))
    return out


@pytest.mark.parametrize("model", ["urdf", "hull", "primitive"])
def test_solids_collide_where_inner_capsules_decide(model: str) -> None:
    """Where two solids' inner capsules overlap the configuration is in collision without
    asking coal (on every Panda model: its closed meshes' capsules shrunk by how deep their
    surfaces go below their hulls): the staged check answers as Pinocchio's loop (and the test
    of a link inside another, by rays) at random configurations and ones bisected to 2^-34 of
    contact, and coal (or those rays) finds every pair the certificate names in collision."""
    arm = fta.load("panda")
    test = self_collision(arm, workers=1, model=model)
    checker = test._checker
    pairs = [(p.first, p.second) for p in test.geometry.collisionPairs]
    assert [tuple(p) for p in checker.pairs] == pairs

    def reference(theta: np.ndarray) -> np.ndarray:
        return plain(arm, test.geometry, pairs, theta) | contained(arm, test.geometry, pairs,
                                                                   theta)
    start = uniform(arm.limits, 1000, seed=3)
    start[::2, 3] = -2.8  # the wrist folded back against the base: deep collisions
    theta, want = near_contact(reference, start, 34)
    np.testing.assert_array_equal(checker.check(theta), want)
    _, sure, _ = checker._near(theta, list(range(len(pairs))))
    named = np.argwhere(sure)
    assert len(named) > 50 and want[sure.any(axis=1)].all()
    geom, data, gdata = test.geometry, arm.model.createData(), test.geometry.createData()
    qs = arm.configuration(theta)
    for s, k in named[:: max(1, len(named) // 300)]:
        pin.updateGeometryPlacements(arm.model, data, geom, gdata, qs[s])
        a, b = pairs[k]
        result = pin.coal.CollisionResult()
        pin.coal.collide(geom.geometryObjects[a].geometry, gdata.oMg[a],
                         geom.geometryObjects[b].geometry, gdata.oMg[b],
                         pin.coal.CollisionRequest(), result)
        assert result.isCollision() or contained(arm, geom, [pairs[k]], theta[s:s + 1])[0]


def _cube_in_prong() -> np.ndarray:
    """The fork arm's configurations on a 600 x 600 grid with the cube wholly inside the tall
    prong (x in [0.3, 0.4], y in [-0.2, 0.3]), clear of its faces."""
    grid = np.stack(np.meshgrid(np.linspace(-3.1, 3.1, 600), np.linspace(-3.1, 3.1, 600)),
                    -1).reshape(-1, 2)
    corners = _square(grid)
    inside = np.all((corners[..., 0] > 0.305) & (corners[..., 0] < 0.395)
                    & (corners[..., 1] > -0.195) & (corners[..., 1] < 0.295), axis=1)
    return grid[inside]


def test_both_models_answer_as_their_solids_and_see_a_link_inside_another(
        tmp_path: Path) -> None:
    """The fork arm against the separating axis theorem on the cube's square and, for the
    ``hull`` model, the convex hull of the fork's outline, for the default model each convex
    piece of the fork (both prisms overlap in z): the same answers at 3000 random
    configurations; the hull spans the gap between the prongs, where the fork is free. With
    the cube wholly inside the tall prong, coal's mesh test calls the pair free (it intersects
    triangles); both models say collision."""
    arm = fta.load(str(write_fork(tmp_path)))
    hull = self_collision(arm, workers=1, model="hull")
    mesh = self_collision(arm, workers=1)
    assert len(hull.pairs) == len(mesh.pairs) == 1
    theta = uniform(arm.limits, 3000, seed=5)
    polygon = np.array([FORK[i] for i in (0, 1, 5, 6, 7)])  # the outline's hull
    want = ~_apart(_square(theta), polygon)
    np.testing.assert_array_equal(hull.check(theta), want)
    # the model goes to a table's workers whole (its hulls keep their faces so as to pickle)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(hull)).check(theta), want)
    # the default model answers as the fork's solid: the union of its convex pieces
    pieces = [np.array([FORK[i] for i in piece]) for piece in FORK_PIECES]
    solid = np.any([~_apart(_square(theta), piece) for piece in pieces], axis=0)
    np.testing.assert_array_equal(mesh.check(theta), solid)
    gap = want & ~solid
    assert gap.sum() > 20  # in the hull, not in the fork
    held = _cube_in_prong()
    assert len(held) > 5
    assert hull.check(held).all() and mesh.check(held).all()
    # coal's mesh test calls it free there (it intersects triangles); fta's test of a point
    # of each connected part inside the other solid sees it
    pairs = [(p.first, p.second) for p in mesh.geometry.collisionPairs]
    assert not plain(arm, mesh.geometry, pairs, held).any()


def test_an_obstacle_wholly_inside_a_link_collides(tmp_path: Path) -> None:
    """The fork arm's cube against a small sphere obstacle it can swallow (both centred in the
    plane): in collision wherever the sphere comes within its radius of the cube's square or
    the cube meets the fork's pieces (the separating axis theorem), at random configurations
    and at ones with the sphere wholly inside the cube, which coal's mesh test calls free (a
    mesh wholly inside a box is coal's own "collision": its triangles are)."""
    arm = fta.load(str(write_fork(tmp_path)))
    scene = tmp_path / "ball.toml"
    scene.write_text("[[sphere]]\nradius = 0.02\nposition = [-0.6, 0.0, 0.0]\n")
    test = self_collision(arm, workers=1, scene=scene)
    pieces = [np.array([FORK[i] for i in piece]) for piece in FORK_PIECES]

    def ball_in_square(theta: np.ndarray) -> np.ndarray:  # the ball's centre, cube's frame
        a = theta[:, 0] + theta[:, 1]
        c = (np.stack([0.5 * np.cos(theta[:, 0]), 0.5 * np.sin(theta[:, 0])], 1)
             + 0.3 * np.stack([np.cos(a), np.sin(a)], 1))
        d = np.array([-0.6, 0.0]) - c
        return np.stack([np.cos(a) * d[:, 0] + np.sin(a) * d[:, 1],
                         -np.sin(a) * d[:, 0] + np.cos(a) * d[:, 1]], 1)

    def want(theta: np.ndarray) -> np.ndarray:
        gap = np.linalg.norm(np.maximum(np.abs(ball_in_square(theta)) - CUBE, 0.0), axis=1)
        return (gap < 0.02) | np.any([~_apart(_square(theta), p) for p in pieces], axis=0)
    theta = uniform(arm.limits, 3000, seed=6)
    # half of them near the ball: the cube's centre 0.6 m out (q2 = +-1.504), turned to it
    q2 = np.where(theta[::2, 1] > 0, 1.0, -1.0) * np.arccos(0.2 / 3) + theta[::2, 1] / 20
    reach = 0.5 + 0.3 * np.exp(1j * q2)
    theta[::2, 0] = np.pi - np.angle(reach) + theta[::2, 0] / 20
    theta[::2, 1] = q2
    ball = np.linalg.norm(np.maximum(np.abs(ball_in_square(theta)) - CUBE, 0.0), axis=1) < 0.02
    assert ball.sum() > 100
    np.testing.assert_array_equal(test.check(theta), want(theta))
    grid = np.stack(np.meshgrid(np.linspace(-3.1, 3.1, 400), np.linspace(-3.1, 3.1, 400)),
                    -1).reshape(-1, 2)
    held = grid[np.all(np.abs(ball_in_square(grid)) < CUBE - 0.021, axis=1)]
    assert len(held) > 5 and test.check(held).all()
    pairs = [(p.first, p.second) for p in test.geometry.collisionPairs]
    assert not plain(arm, test.geometry, pairs, held).any()


def test_an_open_mesh_is_named_in_the_summary(tmp_path: Path) -> None:
    """A mesh with a face missing bounds no solid: where the disabled pairs came from (every
    result's ``collision_source`` and the summary) says that a link wholly inside it is not
    seen; Panda's closed meshes are not named."""
    path = write_fork(tmp_path)
    lines = (tmp_path / "cube.obj").read_text().splitlines()
    first_face = next(k for k, line in enumerate(lines) if line.startswith("f "))
    (tmp_path / "cube.obj").write_text("\n".join(lines[:first_face] + lines[first_face + 1:]))
    test = self_collision(fta.load(str(path)), workers=1)
    assert test.open_meshes == ("link2_0",)
    assert test.source == ("automatic; open meshes, which bound no solid (a link wholly inside "
                           "one is not seen): link2_0")
    assert test.source in test.summary()
    assert self_collision(fta.load("panda")).open_meshes == ()


def test_an_open_mesh_wholly_inside_a_closed_one_collides(tmp_path: Path) -> None:
    """The fork arm's cube with a face missing (no solid) wholly inside the fork's tall prong:
    coal's mesh test calls the pair free, fta finds the cube's vertex inside the fork's solid.
    Where the open cube would hold the fork's prong tip it stays free: it holds nothing."""
    path = write_fork(tmp_path)
    lines = (tmp_path / "cube.obj").read_text().splitlines()
    first_face = next(k for k, line in enumerate(lines) if line.startswith("f "))
    (tmp_path / "cube.obj").write_text("\n".join(lines[:first_face] + lines[first_face + 1:]))
    arm = fta.load(str(path))
    test = self_collision(arm, workers=1)
    assert test.open_meshes == ("link2_0",)
    held = _cube_in_prong()
    assert len(held) > 5 and test.check(held).all()
    pairs = [(p.first, p.second) for p in test.geometry.collisionPairs]
    assert not plain(arm, test.geometry, pairs, held).any()
    # at random configurations: coal's answer, or the cube's square wholly in the fork's
    # outline (every corner in one of its convex pieces: left of each counter-clockwise edge)
    theta = uniform(arm.limits, 2000, seed=4)
    square = _square(theta)
    within = np.zeros(square.shape[:2], bool)
    for piece in FORK_PIECES:
        poly = np.array([FORK[i] for i in piece])
        edges = np.roll(poly, -1, axis=0) - poly
        rel = square[:, :, None, :] - poly[None, None]
        within |= (edges[..., 0] * rel[..., 1] - edges[..., 1] * rel[..., 0] >= 0).all(axis=2)
    want = plain(arm, test.geometry, pairs, theta) | within.all(axis=1)
    assert (want & ~plain(arm, test.geometry, pairs, theta)).any()
    np.testing.assert_array_equal(test.check(theta), want)


def test_the_hull_model_checks_the_pairs_the_meshes_check(tmp_path: Path) -> None:
    """Without an SRDF the pairs left out are chosen on the meshes, also for the ``hull``
    model: the fork arm with its cube in the gap between the prongs at the neutral pose, where
    the hulls collide and the meshes do not (the automatic list leaves out pairs in collision
    at the neutral pose)."""
    path = write_fork(tmp_path)
    path.write_text(path.read_text().replace('<origin xyz="0.3 0 0" rpy="0 0 0"/><geometry>',
                                             '<origin xyz="0 0 0" rpy="0 0 0"/><geometry>'))
    arm = fta.load(str(path))
    zero = np.zeros((1, arm.n))
    mesh, hull = self_collision(arm, workers=1), self_collision(arm, workers=1, model="hull")
    assert mesh.srdf is None and len(mesh.pairs) == 1 and not mesh.check(zero)[0]
    assert hull.pairs == mesh.pairs and hull.check(zero)[0]
