"""The staged pair check (bounding spheres, convex hulls with a margin, meshes) against coal's
plain mesh test: the same answer at every configuration, random ones and ones bisected to
within 1e-9 rad of contact, on Panda's meshes and on a non-convex mesh (the fork arm)."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

import fta
from fta.collision import self_collision
from fta.collision.pairs import PairChecker
from fta.sampling import uniform
from tests.collision_arms import write_fork


def plain(arm: fta.Arm, geom: pin.GeometryModel, pairs: list[tuple[int, int]],
          theta: np.ndarray) -> np.ndarray:
    """Coal's answer, Pinocchio's loop over the pairs: a fresh ``GeometryData`` per
    configuration, every GJK started from coal's default guess (none cached from an earlier
    call, nor from an earlier triangle of the same call)."""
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

    def reference(theta: np.ndarray) -> np.ndarray:
        return plain(arm, test.geometry, pairs, theta)
    theta, want = near_contact(reference, uniform(arm.limits, random, seed=seed), 34)
    assert len(theta) >= random + 34 * segments and 0.05 < want[random:].mean() < 0.95
    np.testing.assert_array_equal(checker.check(theta), want)
    # the hulls are tested, and the meshes spared, at these configurations
    assert any(checker._hull_pool(k) is not None for k in range(len(pairs)))


def test_staged_check_answers_as_coal_s_meshes_on_a_non_convex_mesh(tmp_path: Path) -> None:
    staged_agrees(fta.load(str(write_fork(tmp_path))), 400, 40, seed=3)


def test_staged_check_answers_as_coal_s_meshes_on_panda() -> None:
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
    want = plain(arm, test.geometry, [pairs[k]], theta)
    assert len(theta) >= 34 * 200 and 0.05 < want.mean() < 0.95
    shuffled = np.random.default_rng(0).permutation(len(theta))
    for hulls in (False, True):
        checker = PairChecker(arm, test.geometry, pairs, 1, hulls=hulls)
        for order in (np.arange(len(theta)), np.arange(len(theta))[::-1], shuffled):
            got = np.empty(len(theta), bool)
            got[order] = checker.check(theta[order], [k])
            np.testing.assert_array_equal(got, want)
