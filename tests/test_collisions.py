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
from fta.measures.ftw import failure_tolerant_workspace, lock_values
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.reachability import ReachabilityStudy
from fta.measures.tolerance_study import fault_tolerance
from fta.measures.workspace import WorkspaceStudy, measure_full
from fta.measures.workspace.collision_boundary import fitted_normals
from fta.sampling import uniform
from fta.table import build_table
from tests.collision_arms import (
    L1,
    L2,
    L3,
    Q_STAR,
    exact_areas,
    exact_manipulability_loss,
    exact_rho_means,
    full_radii,
    locked_radii,
    record_edges,
    write_folding,
    write_spatial_folding,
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
    assert abs(r.details["full_size"] - full) <= 3 * r.details["full_stderr"]
    assert abs(r.details["size"] - locked) <= 3 * r.details["size_stderr"]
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


def test_collision_bounded_areas_are_calibrated_over_seeds(folding: fta.Arm) -> None:
    # where collisions begin the pushes step into configurations that do not count; without
    # the descents onto the cells there (collision_boundary.py) both areas came out 2-7
    # error bars low on every seed
    full, locked = exact_areas(LOCK)
    test = self_collision(folding, workers=1)
    z = []
    for seed in range(5):
        d = WorkspaceStudy(folding, ["joint3"], collisions=test, samples=200_000,
                           resolution=128, seed=seed).result([LOCK]).details
        z += [(d["full_size"] - full) / d["full_stderr"], (d["size"] - locked) / d["size_stderr"]]
        # sub-cell fractions from boundary points found where collisions begin: the face
        # rule's bars here were 2.0e-3 and 2.4e-3 (main's code fails this)
        assert max(d["full_stderr"], d["size_stderr"]) < 1.5e-4
    z_arr = np.array(z)
    assert np.all(np.abs(z_arr) <= 3), z_arr
    # the bars are mostly occupancy.RESIDUAL's floor (0.03 cell per cut cell, measured on
    # Panda): the actual errors are about 1e-6 here (rms z 0.06; 0.66 without the floor)
    assert float(np.sqrt(np.mean(z_arr**2))) <= 1.5, z_arr


def test_boundary_points_lie_where_collisions_begin(folding: fta.Arm,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    # the sub-cell fractions' boundary points (occupancy.edge_points) of the collision-free
    # workspace: the inner circle is where |q2| = Q_STAR (the closed-form angle), the outer
    # one the stretched arm's fold; main's code found none with collisions (the face rule)
    edges = record_edges(monkeypatch)
    test = self_collision(folding, workers=1)
    g = measure_full(folding, task="planar", samples=50_000, seed=3, collisions=test).region.grid
    assert g is not None and len(edges) == 1
    p = g.origin + g.cell * edges[0].points
    r = np.hypot(p[:, 0], p[:, 1])
    inner, outer = full_radii()
    on_inner = np.abs(r - inner) < 1e-6 * g.cell
    on_outer = np.abs(r - outer) < 1e-6 * g.cell
    # measured: all but one point within 1e-6 cell of a circle, the other 1.2e-3 cell
    assert on_inner.sum() > 50 and on_outer.sum() > 200
    assert np.mean(on_inner | on_outer) > 0.99
    assert np.all(np.minimum(abs(r - inner), abs(r - outer)) < 0.01 * g.cell)
    radial = p / r[:, None]
    # outward normals: toward the centre on the collision circle (measured within 5e-4 rad)
    assert np.all(np.sum(edges[0].normals[on_inner] * radial[on_inner], axis=1)
                  < -math.cos(2e-3))
    assert np.all(np.sum(edges[0].normals[on_outer] * radial[on_outer], axis=1)
                  > math.cos(1e-6))


@pytest.mark.parametrize(("d", "radius"), [(2, 30.0), (3, 20.0)])
def test_fitted_normals_are_a_circle_s_and_a_sphere_s(d: int, radius: float) -> None:
    # boundary points about a cell apart on a circle (sphere) of ``radius`` cells, their
    # normals tilted by up to 20 degrees (the slide's residuals were measured up to 17): the fit
    # through the neighbours gives the radial normal (measured within 1.4e-3 rad), outward on
    # the convex side and inward on the concave one; rows not asked for keep theirs
    rng = np.random.default_rng(0)
    if d == 2:
        m = int(2 * np.pi * radius)
        a = 2 * np.pi * (np.arange(m) + rng.uniform(-0.3, 0.3, m)) / m
        u = np.column_stack([np.cos(a), np.sin(a)])
    else:  # a Fibonacci lattice on the sphere
        m = int(4 * np.pi * radius**2)
        z = 1 - (2 * np.arange(m) + 1) / m
        phi = np.pi * (1 + 5**0.5) * np.arange(m)
        u = np.column_stack([np.sqrt(1 - z**2) * np.cos(phi), np.sqrt(1 - z**2) * np.sin(phi), z])
    side = rng.standard_normal(u.shape)
    side -= np.sum(side * u, axis=1, keepdims=True) * u
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    t = np.radians(rng.uniform(0.0, 20.0, m))[:, None]
    tilted = np.cos(t) * u + np.sin(t) * side
    which = np.arange(m) % 5 != 0
    for sign in (1.0, -1.0):
        n = fitted_normals(radius * u, sign * tilted, which, False)
        error = np.arccos(np.clip(np.sum(n[which] * sign * u[which], axis=1), -1.0, 1.0))
        assert error.max() < 3e-3, error.max()
        np.testing.assert_array_equal(n[~which], sign * tilted[~which])


def test_collision_free_mask_is_the_closed_form_s_cell_by_cell(folding: fta.Arm) -> None:
    # the cells the collision-free annulus meets, from its closed-form radii: the inner circle
    # is where collisions begin (|q2| = Q_STAR), the outer one the arm's stretch (a fold)
    test = self_collision(folding, workers=1)
    g = measure_full(folding, task="planar", samples=200_000, seed=1, collisions=test).region.grid
    assert g is not None and g.kind == "plane"
    inner, outer = full_radii()
    lo = [g.origin[a] + g.cell * np.arange(g.mask.shape[a]) for a in range(2)]
    x0, y0 = np.meshgrid(*lo, indexing="ij")
    x1, y1 = x0 + g.cell, y0 + g.cell
    near = np.hypot(np.maximum(np.maximum(x0, -x1), 0), np.maximum(np.maximum(y0, -y1), 0))
    far = np.hypot(np.maximum(abs(x0), abs(x1)), np.maximum(abs(y0), abs(y1)))
    meets = (near < outer) & (far > inner)
    # a cell cut by less than 1e-3 of its width may go either way (the descents stop 1e-6 of
    # a cell inside the target box)
    unsure = (abs(near - outer) < 1e-3 * g.cell) | (abs(far - inner) < 1e-3 * g.cell)
    assert meets.sum() > 1000 and not ((g.mask != meets) & ~unsure).any(), (
        int((meets & ~g.mask).sum()), int((g.mask & ~meets).sum()))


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
    # locks that are their own canonical images: without collisions a lock at -t is measured
    # at its mirror image +t (fta.measures.symmetry), which collisions turn off
    locks = np.array([[0.5], [2.0]])
    assert [off.lock_key(v) for v in locks] == [(0.5,), (2.0,)]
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
    for command in (["tolerance"], ["ftw", "--joints", "joint3"]):
        code, out, err = run(capsys, *command, str(folding_path), "--ee", "ee", *argv)
        assert (code, out, err) == (2, "", message)


def test_cli_refuses_collisions_where_not_supported(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "workspace", "planar3r", "--lock", "joint1=0", "--collisions",
                       "self")
    assert code == 2 and err.startswith("fta: error: 'planar3r' has no collision geometry")
    for command in ("tolerance", "ftw"):
        code, _, err = run(capsys, command, "planar3r", "--collisions", "self")
        assert code == 2 and err.startswith("fta: error: 'planar3r' has no collision geometry")
        assert err.count("\n") == 1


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


# ------------------------------------------------------------- reachability, tolerance, ftw

#: Task points of the folding arm (polar: radius, angle), near the inner (collision) boundary
#: and the outer one.
RADII = np.array([0.45, 0.5, 0.6, 0.68])
ANGLES = np.array([0.3, 2.0, -1.2, 4.0])


def test_reachability_distances_match_the_collision_free_annuli(folding: fta.Arm) -> None:
    points = np.column_stack([RADII * np.cos(ANGLES), RADII * np.sin(ANGLES)])
    study = ReachabilityStudy(folding, ["joint3"], points, collisions="self", samples=100_000,
                              resolution=96, seed=0)
    r = study.result([LOCK])
    r_in, r_out = full_radii()
    lo, hi = locked_radii(LOCK)
    full = np.minimum(r_out - RADII, RADII - r_in)
    locked = np.minimum(hi - RADII, RADII - lo)
    cell = r.details["full_resolution"]
    # sub-cell: the descents end on the collision boundary |q2| = Q_STAR (a grid distance is
    # good to a cell only)
    assert np.abs(np.array(r.details["full_distances"]) - full).max() < 0.02 * cell
    assert np.abs(np.array(r.details["distances"]) - locked).max() < 0.02 * r.details[
        "resolution"]
    exact = 1 - locked.sum() / full.sum()
    assert abs(r.loss - exact) <= 3 * r.stderr and r.stderr < 1e-3
    assert r.details["collisions"] == "self" and "symmetric methods" in r.note
    share = (math.pi - Q_STAR) / math.pi
    assert abs(r.details["full_collision_fraction"] - share) <= 4 * r.details[
        "full_collision_fraction_stderr"]
    # without collisions the hole is that of the fold |q2| = pi (radius 0.05 m): the first
    # point's nearest boundary is then the outer circle, 0.3 m away
    off = ReachabilityStudy(folding, ["joint3"], points, samples=100_000, seed=0)
    assert abs(off.full_distances[0] - 0.3) < 1e-3


def test_tolerance_averages_match_a_quadrature_of_the_collision_free_region(
        folding: fta.Arm) -> None:
    r = fault_tolerance(folding, task="planar", samples=40_000, seed=1, collisions="self")
    free, every = exact_rho_means(Q_STAR), exact_rho_means(math.pi)
    for j, f, e in zip(r.joints, free, every, strict=True):
        assert abs(j.rho_mean - f) <= 3.5 * j.rho_stderr and j.rho_stderr < 0.002
        assert j.rho_collision_part is not None and j.rho_collision_part_stderr is not None
        assert abs(j.rho_collision_part - (f - e)) <= 3.5 * j.rho_collision_part_stderr
    assert abs(free[0] - every[0]) > 20 * r.joints[0].rho_collision_part_stderr  # can fail
    c = r.collisions
    share = (math.pi - Q_STAR) / math.pi
    assert abs(c["collision_fraction"] - share) <= 4 * c["collision_fraction_stderr"]
    assert c["collision_samples"] == round(c["collision_fraction"] * r.samples)
    assert r.singular_samples == 0 and r.to_dict()["collisions"] == "self"
    off = fault_tolerance(folding, task="planar", samples=40_000, seed=1)
    assert off.collisions == {} and "rho_collision_part" not in off.to_dict()["joints"][0]


def test_ftw_region_is_the_intersection_of_the_collision_free_annuli(folding: fta.Arm) -> None:
    r = failure_tolerant_workspace(folding, joints=["joint3"], task="planar", samples=200_000,
                                   seed=0, resolution=200, collisions="self")
    lo, hi = locked_radii(lock_values(folding, 2, r.locks))
    inner, outer = float(lo.max()), float(hi.min())  # every lock's annulus holds [inner, outer]
    g = r.grid
    x = g.origin[0] + g.cell * (np.arange(g.mask.shape[0]) + 0.5)
    y = g.origin[1] + g.cell * (np.arange(g.mask.shape[1]) + 0.5)
    rho = np.hypot(*np.meshgrid(x, y, indexing="ij"))
    margin = 0.01  # m: a workspace grid cell (at 200,000 samples) and a half
    assert g.mask[(rho > inner + margin) & (rho < outer - margin)].all()
    assert not g.mask[(rho < inner - margin) | (rho > outer + margin)].any()
    exact = math.pi * (outer**2 - inner**2)
    # within its error bar, and far from the answer without collisions (the inner radius is
    # then that of the fold, |L1 - m|)
    assert abs(r.size - exact) <= 3 * r.stderr and r.stderr < 0.004 * exact
    off = failure_tolerant_workspace(folding, joints=["joint3"], task="planar",
                                     samples=200_000, seed=0, resolution=200)
    assert off.size > exact * 1.1 and off.collisions == {}
    c = r.to_dict()
    share = (math.pi - Q_STAR) / math.pi
    assert c["collisions"] == "self" and abs(c["collision_fraction"]["joint3"] - share) < 0.03
    assert abs(c["full_collision_fraction"] - share) <= 4 * c["full_collision_fraction_stderr"]


def test_cli_tolerance_and_ftw_report_collisions(capsys: pytest.CaptureFixture[str],
                                                 folding_path: Path) -> None:
    code, out, _ = run(capsys, "tolerance", str(folding_path), "--ee", "ee", "--task",
                       "planar", "--samples", "4000", "--collisions", "self")
    assert code == 0 and "collisions: self, 1 link pairs checked (automatic)" in out
    assert "rho mean due to collisions: joint1 -0.0" in out
    code, out, _ = run(capsys, "ftw", str(folding_path), "--ee", "ee", "--joints", "joint3",
                       "--samples", "20000", "--locks", "4", "--collisions", "self", "--json")
    d = json.loads(out)
    assert code == 0 and d["collisions"] == "self" and set(d["collision_fraction"]) == {
        "joint3"}


def test_workspace_part_due_to_collisions_matches_the_closed_forms(folding: fta.Arm) -> None:
    full, locked = exact_areas(LOCK)
    m = abs(L2 + L3 * np.exp(1j * LOCK))
    # without collisions: annuli of radii [L1 - L2 - L3, L1 + L2 + L3] and [L1 - m, L1 + m]
    plain = 1 - 4 * math.pi * L1 * m / (math.pi * ((L1 + L2 + L3) ** 2 - (L1 - L2 - L3) ** 2))
    exact = (1 - locked / full) - plain
    test = self_collision(folding, workers=1)
    parts = [WorkspaceStudy(folding, ["joint3"], collisions=test, samples=200_000,
                            resolution=128, seed=s).result([LOCK]).details for s in range(6)]
    part = np.array([d["collision_part"] for d in parts])
    bars = np.array([d["collision_part_stderr"] for d in parts])
    assert np.all(np.abs(part - exact) <= 3 * bars) and abs(exact) > 8 * bars.mean()
    # the bar is the collision-aware loss's (the loss without collisions is an exact annulus
    # here): with sub-cell fractions it is about 1e-4 (the face rule's was 1.9e-3) and
    # mostly occupancy.RESIDUAL's floor, so the spread over seeds is far below it (1.4e-6)
    assert float(np.std(part, ddof=1)) < 1.6 * float(bars.mean()) and bars.max() < 2e-4


def test_meridian_stays_where_no_checked_pair_straddles_the_axis_joint(
        tmp_path: Path) -> None:
    arm = fta.load(write_spatial_folding(tmp_path), ee="ee")
    # the folding arm turned about z by joint 0: its collision-free workspace is the annulus
    # of the planar one (in the vertical plane) turned about z, a spherical shell
    r_in, r_out = full_radii()
    lo, hi = locked_radii(LOCK)
    full = 4 / 3 * math.pi * (r_out**3 - r_in**3)
    locked = 4 / 3 * math.pi * (hi**3 - lo**3)
    r = WorkspaceStudy(arm, ["joint3"], collisions="self", samples=200_000,
                       seed=0).result([LOCK])
    d = r.details
    assert d["method"] == d["full_method"] == "meridian" and "meridian method stays" in r.note
    assert abs(d["full_size"] - full) <= 3 * d["full_stderr"] and d["full_stderr"] < 0.005
    assert abs(d["size"] - locked) <= 3 * d["size_stderr"] and d["size_stderr"] < 0.006
    assert abs(r.loss - (1 - locked / full)) <= 3 * r.stderr
    # an obstacle against a link joint 0 turns straddles it: the grid method again
    scene = tmp_path / "floor.toml"
    scene.write_text("[floor]\nheight = -2.0\n")
    with_scene = self_collision(arm, scene=scene, workers=1)
    assert with_scene.turns_with(0) is False
    assert self_collision(arm, workers=1).turns_with(0) is True


def test_a_collision_table_s_tolerance_entry_leaves_collisions_out(folding: fta.Arm,
                                                                     tmp_path: Path) -> None:
    table = build_table(folding, joints=["joint3"], values=3, samples=4000,
                        measures=["manipulability", "tolerance"], collisions="self",
                        out=tmp_path / "t", progress=False, workers=1)
    ft = table.summary["fault_tolerance"]
    assert ft["collisions"] == "self" and ft["task"] == "planar"
    free = exact_rho_means(Q_STAR)
    for j, f in zip(ft["joints"], free, strict=True):
        assert abs(j["rho_mean"] - f) <= 3.5 * j["rho_stderr"]


def test_a_collision_aware_full_workspace_pickles_for_a_tables_workers(folding: fta.Arm) -> None:
    # a table's workers get the shared full-arm workspace, whose refinement surface holds
    # the collision test: its coal pools are rebuilt in the other process, same answers
    import pickle

    full = measure_full(folding, task="planar", samples=5000, seed=0, collisions="self")
    assert full.region.surface is not None
    chain = full.region.surface.chain
    theta = uniform(folding.limits, 500, seed=2)
    before = chain.exclude(theta, None)
    assert 0 < before.mean() < 1
    copy = pickle.loads(pickle.dumps(full))
    np.testing.assert_array_equal(copy.region.surface.chain.exclude(theta, None), before)
    assert copy.region.size == full.region.size
