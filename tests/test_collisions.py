"""Collision-aware measures (``collisions="self"``): the workspace and the averaged
manipulability of an arm whose collision-free region has a closed form, and the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import fta
from fta.cli import main
from fta.collision import self_collision
from fta.measures.collisions import LockSideCache
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.workspace import WorkspaceStudy
from fta.sampling import uniform
from tests.collision_arms import (
    Q_STAR,
    exact_areas,
    exact_manipulability_loss,
    write_folding,
)

LOCK = 0.5  # joint 3


@pytest.fixture(scope="module")
def folding_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_folding(tmp_path_factory.mktemp("folding"))


@pytest.fixture(scope="module")
def folding(folding_path: Path) -> fta.Arm:
    return fta.load(folding_path, ee="ee")


def test_workspace_areas_match_the_collision_free_closed_form(folding: fta.Arm) -> None:
    full, locked = exact_areas(LOCK)
    study = WorkspaceStudy(folding, ["joint3"], collisions="self", samples=200_000,
                           resolution=128, seed=0)
    r = study.result([LOCK])
    assert r.details["method"] == "plane" and r.details["full_method"] == "plane"
    assert "symmetric methods (annulus, meridian, sector) are off" in r.note
    assert abs(r.details["full_size"] - full) <= 3 * r.details["full_stderr"] + 1e-3
    assert abs(r.details["size"] - locked) <= 3 * r.details["size_stderr"] + 1e-3
    assert abs(r.loss - (1 - locked / full)) <= 3 * r.stderr
    assert r.stderr < 0.01
    # error bars that could cover anything would make the three lines above unable to fail
    assert r.details["full_stderr"] < 0.004 * full and r.details["size_stderr"] < 0.004 * full
    # the collision-free answer differs: the fold-back beyond Q_STAR is gone
    off = WorkspaceStudy(folding, ["joint3"], samples=200_000, resolution=128, seed=0)
    assert off.result([LOCK]).details["full_size"] > full + 0.1
    share = (math.pi - Q_STAR) / math.pi
    assert abs(r.details["collision_fraction"] - share) <= 4 * r.details[
        "collision_fraction_stderr"]
    assert abs(r.details["full_collision_fraction"] - share) <= 4 * r.details[
        "full_collision_fraction_stderr"]
    assert max(r.details["collision_fraction_stderr"],
               r.details["full_collision_fraction_stderr"]) < 0.01  # binomial, 4096 samples


def test_manipulability_loss_matches_a_quadrature_of_the_collision_free_region(
        folding: fta.Arm) -> None:
    n = 80_000
    study = ManipulabilityStudy(folding, ["joint3"], collisions="self", samples=n, seed=1)
    r = study.result([LOCK])
    exact, plain = exact_manipulability_loss(Q_STAR, LOCK), exact_manipulability_loss(math.pi, LOCK)
    assert abs(r.loss - exact) <= 3 * r.stderr and r.stderr < 0.002
    assert abs(plain - exact) > 6 * r.stderr  # the folds beyond Q_STAR weigh on the plain mean
    off = ManipulabilityStudy(folding, ["joint3"], samples=n, seed=1).result([LOCK])
    assert abs(off.loss - plain) <= 3 * off.stderr
    hits = r.details["collision_samples"]
    assert hits == round(r.details["collision_fraction"] * n)
    assert abs(hits / n - (math.pi - Q_STAR) / math.pi) < 0.01
    assert r.details["singular_samples"] == 0


def test_no_pair_checked_leaves_manipulability_unchanged_bit_for_bit(
        folding: fta.Arm, tmp_path: Path) -> None:
    srdf = tmp_path / "none.srdf"
    srdf.write_text('<robot name="f"><disable_collisions link1="link1" link2="link3"/></robot>')
    on = ManipulabilityStudy(folding, ["joint3"], collisions="self", srdf=srdf, samples=5000)
    off = ManipulabilityStudy(folding, ["joint3"], samples=5000)
    locks = np.array([[0.5], [-2.0]])
    np.testing.assert_array_equal(on.losses(locks)[0], off.losses(locks)[0])
    assert "collisions" not in off.result([0.5]).to_dict()


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_reports_the_shares_in_collision(capsys: pytest.CaptureFixture[str],
                                             folding_path: Path) -> None:
    code, out, _ = run(capsys, "manipulability", str(folding_path), "--ee", "ee", "--lock",
                       "joint3=0.5", "--collisions", "self", "--samples", "4000", "--json")
    d = json.loads(out)
    assert code == 0 and d["collisions"] == "self" and d["collision_source"] == "automatic"
    assert d["collision_pairs"] == 1 and 0.15 < d["collision_fraction"] < 0.3
    code, out, _ = run(capsys, "best", str(folding_path), "--ee", "ee", "--measure",
                       "manipulability", "--passive", "joint3", "--collisions", "self",
                       "--samples", "2000")
    assert code == 0 and "collisions: self, 1 link pairs checked (automatic); in collision:" in out


@pytest.mark.parametrize("argv, message", [
    (["--collisions", "self", "--srdf", "/nonexistent.srdf"],
     "fta: error: SRDF '/nonexistent.srdf' not found\n"),
    (["--collisions", "floor"], "fta: error: unknown collision mode 'floor'; modes are: off, "
                                "self, scene\n"),
])
def test_cli_bad_collision_input_is_one_line(capsys: pytest.CaptureFixture[str],
                                             folding_path: Path, argv: list[str],
                                             message: str) -> None:
    code, out, err = run(capsys, "workspace", str(folding_path), "--ee", "ee", "--lock",
                         "joint3=0.5", *argv)
    assert (code, out, err) == (2, "", message)


def test_cli_refuses_collisions_where_not_supported(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "workspace", "planar3r", "--lock", "joint1=0", "--collisions",
                       "self")
    assert code == 2 and err.startswith("fta: error: 'planar3r' has no collision geometry")
    code, _, err = run(capsys, "best", "planar3r", "--measure", "reachability", "--passive",
                       "joint1", "--points", "x.csv", "--collisions", "self")
    assert code == 2 and err == ("fta: error: measure 'reachability' does not take --collisions "
                                 "or --srdf yet (manipulability and workspace do)\n")


def test_lock_side_cache_gives_the_plain_answers_and_rechecks_only_straddling_pairs() -> None:
    panda = fta.load("panda")
    test = self_collision(panda, workers=1)
    cache = LockSideCache(test, [3])  # joint 4: 8 of 44 pairs on one side of it
    calls: list[tuple[int, int]] = []
    check = test._checker.check

    def spy(theta: np.ndarray, which: list[int] | None = None) -> np.ndarray:
        calls.append((len(theta), len(which) if which is not None else 44))
        return check(theta, which)

    active = uniform(panda.limits, 600, seed=6)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(test._checker, "check", spy)
        for v in (-2.5, -1.0, -0.1):
            theta = active.copy()
            theta[:, 3] = v
            got = cache.in_collision(theta)
            np.testing.assert_array_equal(got, check(theta))  # the original: no call recorded
    same, straddling = len(cache.same), len(cache.straddling)
    assert (same, straddling) == (8, 36)
    assert [w for _, w in calls] == [same, straddling, straddling, straddling]
    assert calls[0][0] == 600  # every configuration once for the lock-independent pairs


def test_cache_leaves_a_study_unchanged_bit_for_bit(folding: fta.Arm) -> None:
    # joint 1 passive: the only pair is on one side of it, so every lock after the first is
    # answered from the cache
    locks = np.array([[0.3], [-1.2], [2.0]])
    cached = ManipulabilityStudy(folding, ["joint1"], collisions="self", samples=3000, seed=2)
    plain = ManipulabilityStudy(folding, ["joint1"], collisions="self", samples=3000, seed=2)
    plain.collisions._cache = None
    plain.collisions.in_collision = plain.collisions.test.in_collision  # type: ignore
    np.testing.assert_array_equal(cached.losses(locks)[0], plain.losses(locks)[0])


def test_lazy_check_occupies_the_cells_a_check_of_every_sample_does(folding: fta.Arm) -> None:
    from fta.measures.workspace.fused import CARTESIAN, GridMap
    from fta.measures.workspace.geometry import FreeJoints
    from fta.measures.workspace.occupancy import checked_coords

    test = self_collision(folding, workers=1)
    checked: list[int] = []

    def exclude(theta: np.ndarray, rows: np.ndarray | None) -> np.ndarray:
        rows = np.arange(len(theta)) if rows is None else rows
        checked.append(len(rows))
        return test.in_collision(theta[rows])

    chain = FreeJoints(folding, [0, 1], {2: LOCK}, exclude)
    dims = np.array([40, 40])
    grid = GridMap(CARTESIAN, 0.04, 2, origin=np.array([-0.8, -0.8]))
    x = uniform(chain.limits, 20_000, seed=3)

    def cells(coords: np.ndarray) -> set[int]:
        ok = np.isfinite(coords).all(axis=1)
        c = np.floor(coords[ok]).astype(int)
        return set(np.ravel_multi_index(c.T, tuple(dims)).tolist())

    every = cells(grid(chain.positions(x)))  # every sample checked
    assert checked == [20_000]
    lazy = checked_coords(chain, grid, x, np.zeros(tuple(dims), bool), dims)
    assert cells(lazy) == every and sum(checked[1:]) < 20_000 / 2
    theta = chain.theta(x[np.isfinite(lazy).all(axis=1)])
    assert not test.in_collision(theta).any()  # what is kept was checked
    # cells occupied before are not checked again
    before = np.zeros(tuple(dims), bool).ravel()
    before[sorted(every)[::2]] = True
    again = checked_coords(chain, grid, x, before.reshape(tuple(dims)), dims)
    assert cells(again) | set(np.flatnonzero(before).tolist()) == every
    assert not cells(again) & set(np.flatnonzero(before).tolist())


def test_part_of_the_loss_due_to_collisions_matches_the_quadratures(folding: fta.Arm) -> None:
    exact = (exact_manipulability_loss(Q_STAR, LOCK)
             - exact_manipulability_loss(math.pi, LOCK))
    test = self_collision(folding, workers=1)  # built once for the 13 studies
    r = ManipulabilityStudy(folding, ["joint3"], collisions=test, samples=40_000,
                            seed=4).result([LOCK])
    part, err = r.details["collision_part"], r.details["collision_part_stderr"]
    assert abs(part - exact) <= 3 * err and abs(exact) > 8 * err
    assert err < r.stderr  # one set of samples: far tighter than two losses' errors
    # the error bar is the size of the spread over seeds
    parts = [ManipulabilityStudy(folding, ["joint3"], collisions=test, samples=4000,
                                 seed=s).result([LOCK]).details for s in range(12)]
    spread = float(np.std([d["collision_part"] for d in parts], ddof=1))
    bars = float(np.mean([d["collision_part_stderr"] for d in parts]))
    assert 0.6 < spread / bars < 1.6
