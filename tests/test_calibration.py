"""Workspace and reachability losses, and boundary distances, against the closed forms of
tests/battery.py: every method (annulus, meridian, sector, plane, voxel), accuracy and
calibrated error bars.

The plane, meridian and sector cases run at half the default samples (their default grids
coarsen with them, docs/workspace-methods.md): they meet the same 0.002 target there, and the
error bars are checked at that budget; voxels, whose default grid (48^3) would coarsen to
38^3, run at default settings. `benchmarks/workspace_accuracy.py --battery` runs
every case at default settings over three seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arms import write
from battery import Case, ReachCase, cases, chord, reach_cases, shell_distance

import fta
from fta.measures.reachability import ReachabilityStudy
from fta.measures.workspace import (
    DEFAULT_SAMPLES,
    BoundingBox,
    FullWorkspace,
    WorkspaceStudy,
    measure_full,
    measure_region,
)

CASES = cases()
#: Samples per case: half the default where the 0.002 target holds with them.
SAMPLES = {"voxel": DEFAULT_SAMPLES}
HALF = DEFAULT_SAMPLES // 2


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """(case, loss, stderr, method) for every case; one full-arm measurement per arm."""
    tmp = tmp_path_factory.mktemp("battery")
    fulls: dict[str, tuple[fta.Arm, FullWorkspace]] = {}
    out = []
    for k, case in enumerate(CASES):
        samples = SAMPLES.get(case.method, HALF)
        if case.urdf not in fulls:
            arm = fta.load(str(write(tmp, case.urdf, f"case{k}")))
            fulls[case.urdf] = arm, measure_full(arm, samples=samples)
        arm, full = fulls[case.urdf]
        study = WorkspaceStudy(arm, list(case.lock), samples=samples, full=full)
        r = study.result(list(case.lock.values()))
        out.append((case, r.loss, r.stderr, r.details["method"]))
    return out


def test_battery_covers_every_method():
    assert len(CASES) >= 20
    assert {c.method for c in CASES} == {"annulus", "meridian", "sector", "plane", "voxel"}


@pytest.mark.parametrize("k", range(len(CASES)), ids=[c.name for c in CASES])
def test_loss_against_closed_form(results, k):
    case, loss, stderr, method = results[k]
    assert isinstance(case, Case) and method == case.method
    assert abs(loss - case.loss) <= 0.002
    assert abs(loss - case.loss) <= 3 * stderr + 1e-6  # exact methods: optimizer tolerance


def test_error_bars_calibrated(results):
    """Over the battery the error bars are neither much smaller nor much larger than the
    actual errors (the exact annulus cases, error ~1e-9, count with their ratio ~0)."""
    z = np.array([(loss - c.loss) / stderr for c, loss, stderr, _ in results])
    rms = math.sqrt(float(np.mean(z**2)))
    assert np.all(np.abs(z) <= 3.0)
    assert 0.3 <= rms <= 1.5


def test_voxel_losses_to_a_tenth_of_a_percent(results):
    """Voxel grids measure their cut cells from boundary points too: every voxel loss within
    0.001 of the closed form with an error bar of at most 0.001 (the exposed-face rule's bars
    are 0.0016-0.0038 here and its errors up to 0.0018; two points per sub-cell instead of
    six left the gantry's box 1 % large, its loss 0.0017 off)."""
    voxel = [(c, loss, stderr) for c, loss, stderr, method in results if method == "voxel"]
    assert len(voxel) == 4
    for case, loss, stderr in voxel:
        assert stderr <= 0.001, (case.name, stderr)
        assert abs(loss - case.loss) <= 0.001, (case.name, loss - case.loss)


def test_edge_losses_are_in_the_battery():
    """Losses 0 (a lock that keeps the region, not invariant) and near 1 (a thin band or
    shell) are among the cases above, so unclipped estimates at the ends of [0, 1] are held
    to the closed form and their error bars like the others."""
    assert any(c.loss == 0.0 and c.method in ("meridian", "sector") for c in CASES)
    assert any(c.loss > 0.96 and c.method == "plane" for c in CASES)
    assert any(c.loss > 0.96 and c.method == "meridian" for c in CASES)


def cells_meeting_ball(radius: float, offset: np.ndarray, n: int) -> np.ndarray:
    """The cells of an n^d unit grid that a ball of ``radius`` about n/2 + offset meets (the
    occupancy a perfect sampler would give), by the distance from the centre to each cell."""
    d = len(offset)
    idx = np.indices((n,) * d).astype(float)
    gap = [np.maximum(0.0, np.maximum(idx[a] - (n / 2 + offset[a]),
                                      (n / 2 + offset[a]) - idx[a] - 1)) for a in range(d)]
    return sum(g * g for g in gap) <= radius * radius


@pytest.mark.parametrize(("dim", "radius"), [(2, 5.0), (2, 12.0), (3, 4.0), (3, 9.0)])
def test_size_rule_unbiased_on_exact_balls(dim, radius):
    """The size rule (half a cell per exposed face, a quarter back per convex less concave
    corner or edge) on the exact occupancy of a disc or ball at random grid offsets: unbiased
    within 3 standard errors of the mean (the face rule alone is 0.5-10 % small here, the
    deficit growing as (cell / radius)^2)."""
    from fta.measures.workspace.occupancy import mask_size

    rng = np.random.default_rng(dim * 100 + int(radius))
    exact = math.pi * radius**2 if dim == 2 else 4 / 3 * math.pi * radius**3
    n = int(2 * radius) + 6
    rel = np.array([mask_size(cells_meeting_ball(radius, rng.random(dim), n), 1.0,
                              "plane" if dim == 2 else "voxel")[0] / exact - 1
                    for _ in range(60 if dim == 2 else 25)])
    assert abs(rel.mean()) <= 3 * rel.std() / math.sqrt(len(rel)) + 1e-4


# --------------------------------------------------------------------------- reachability

ALL_REACH = reach_cases()
#: The cases run here (every method; `benchmarks/workspace_accuracy.py --reach` runs all of
#: them at default settings), at a quarter of the default samples (coarser grids, where the
#: calibration criterion holds as well), seeds 0-2: 21 estimates.
REACH = [c for c in ALL_REACH if c.name in (
    "yawpitch p2=1.6", "yaw[-1,1] p2=0.6", "slide-x yawpitch p2=0.5", "slide-x yawpitch p2=1.8",
    "P+3R j2=2.2", "gantry r=0.7", "planar3r j3=1.0")]
REACH_SAMPLES = DEFAULT_SAMPLES // 4
SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def reach_results(tmp_path_factory):
    """(case, seed, loss, stderr, method) for every reachability case and seed."""
    tmp = tmp_path_factory.mktemp("reach")
    out = []
    fulls: dict[tuple[str, int], tuple[fta.Arm, FullWorkspace]] = {}
    for k, case in enumerate(REACH):
        for seed in SEEDS:
            if (case.urdf, seed) not in fulls:
                arm = fta.load(str(write(tmp, case.urdf, f"reach{k}")))
                fulls[case.urdf, seed] = arm, measure_full(arm, task=case.task,
                                                           samples=REACH_SAMPLES, seed=seed)
            arm, full = fulls[case.urdf, seed]
            study = ReachabilityStudy(arm, list(case.lock), case.points, task=case.task,
                                      samples=REACH_SAMPLES, seed=seed, full=full)
            r = study.result(list(case.lock.values()))
            out.append((case, seed, r.loss, r.stderr, r.details["method"]))
    return out


def test_reach_battery_covers_every_method():
    assert len(REACH) * len(SEEDS) >= 20
    assert {c.method for c in REACH} == {"annulus", "meridian", "sector", "plane", "voxel"}
    for c in ALL_REACH:  # the points lie inside both workspaces (the loss is defined)
        assert len(c.points) == 8 and np.all(c.locked(c.points) > 0)
        assert np.all(c.full(c.points) >= c.locked(c.points) - 1e-12)


#: A reachability loss error below this is exact for every purpose: the refined distances'
#: resolution (RESOLVED cells) over distances of a few cells, and far below any Monte-Carlo
#: loss's error.
EXACT_LOSS = 1e-6


def test_reachability_losses_calibrated(reach_results):
    """Eq. 7 against the exact distances on every method, seeds 0-2: |error| <= 3 stderr on
    every case; the losses whose error bars exceed EXACT_LOSS (voxel grids, distances left at
    the grid's value) have bars neither much smaller nor much larger than their errors (RMS of
    error/stderr in [0.3, 1.5]); the others (plane, meridian and sector on these circles and
    spheres, and the annulus) are exact to EXACT_LOSS. The bars are the refined distances' own
    estimates (the descents' convergence, the curvature correction's error, a nearer sheet met)
    and a cell for a distance left at the grid's value (docs/reachability.md)."""
    measured = []
    for case, seed, loss, stderr, method in reach_results:
        assert isinstance(case, ReachCase) and method == case.method, (case.name, seed)
        err = loss - case.loss
        assert abs(err) <= 3 * stderr + 1e-12, (case.name, seed, loss, stderr)
        assert stderr <= 0.07, (case.name, seed, stderr)  # the coarse voxel case: ~0.05
        if stderr > EXACT_LOSS:
            measured.append(err / stderr)
        else:
            assert abs(err) <= EXACT_LOSS, (case.name, seed, err)
    # the voxel cases (the capsule's points left at the grid's value on its coarse grid, the
    # rounded box): the per-distance criterion over many more points is
    # test_distance_error_bars_calibrated
    assert len(measured) >= 5
    assert 0.3 <= math.sqrt(float(np.mean(np.square(measured)))) <= 1.5


def forced(theta, rows=None):
    """An exclusion hook that leaves nothing out: it turns the symmetric methods off, so the
    plane or voxel grid measures a region whose boundary is a circle or sphere."""
    return np.zeros(len(theta) if rows is None else len(rows), bool)


def distance_cases() -> list[tuple[str, ReachCase, bool]]:
    """(method, case, forced) for one locked region per grid method: the gantry's box (flat
    faces), the shell on meridian cells, the wedges of a shell on a sector grid, and an
    annulus and a shell forced onto pixels and voxels."""
    by = {c.name: c for c in ALL_REACH}
    l12 = chord(0.3, 0.3, 1.0)
    annulus = ReachCase("planar3r j3=1.0 on pixels", by["planar3r j3=1.0"].urdf, {"j3": 1.0},
                        "plane", "planar", by["planar3r j3=1.0"].full,
                        shell_distance(abs(0.3 - l12), 0.3 + l12, np.zeros(2)), np.zeros((0, 2)))
    return [("plane", annulus, True), ("meridian", by["yawpitch p2=0.6"], False),
            ("voxel", by["yawpitch p2=0.6"], True), ("voxel", by["gantry r=0.7"], False),
            ("sector", by["yaw[-1,1] p2=0.6"], False)]


@pytest.fixture(scope="module")
def distance_errors(tmp_path_factory):
    """Per grid case and seed: (method, name, errors, error estimates) in cells of the points
    inside the region (60 uniform points of a box about it; truth > 0 and fta's verdict)."""
    tmp = tmp_path_factory.mktemp("dist")
    out = []
    for k, (method, case, force) in enumerate(distance_cases()):
        arm = fta.load(str(write(tmp, case.urdf, f"dist{k}")))
        dim = 2 if case.task == "planar" else 3
        rng = np.random.default_rng(100 + k)
        pts = rng.uniform(-0.95, 0.95, (60, dim)) + (0.0 if dim == 2 else [0.0, 0.0, 0.1])
        if case.name.startswith("gantry"):
            pts = case.points[0] + rng.uniform(-0.35, 0.35, (60, 3))
        truth = case.locked(pts)
        for seed in SEEDS:
            region = measure_region(arm, [arm.index(j) for j in case.lock],
                                    list(case.lock.values()), case.task,
                                    box=BoundingBox.of(arm, 0), samples=REACH_SAMPLES,
                                    seed=seed, exclude=forced if force else None)
            assert region.size.method == method
            inside, dist, err = region.boundary_distances(pts)
            keep = inside & (truth > 0)
            assert keep.sum() >= 10
            h = region.size.resolution
            out.append((method, case.name, (dist - truth)[keep] / h, err[keep] / h))
    return out


def test_distance_error_bars_calibrated(distance_errors):
    """Each distance's error estimate against its actual error, on every grid method: within
    3 estimates everywhere (a distance left at the grid's value: within 3 cells); the sum of a
    region's distances (what a loss adds) within 3 of its estimate; and where an estimate is
    more than the descents' resolution (RESOLVED: on these circles and spheres the curvature
    correction leaves plane, meridian and sector distances exact to it, and flat faces are met
    to round-off) the RMS of error/estimate in [0.3, 1.5]."""
    from fta.measures.reachability import sum_error
    from fta.measures.workspace.distance import RESOLVED

    measured = []
    for method, name, e, s in distance_errors:
        assert np.all(np.abs(e) <= 3 * s), (method, name, float(np.max(np.abs(e) / s)))
        assert abs(float(e.sum())) <= 3 * sum_error(s, 1.0), (method, name)
        refined = s < 1.0
        assert refined.mean() >= 0.9, (method, name)
        if method != "voxel":
            assert np.abs(e[refined]).max() <= 3 * RESOLVED, (method, name)
        measured.extend((e / s)[refined & (s > 10 * RESOLVED)])
    assert len(measured) >= 20
    assert 0.3 <= math.sqrt(float(np.mean(np.square(measured)))) <= 1.5


def test_box_fraction_against_a_fine_quadrature():
    """The clipped volume of a box below a plane (alternating vertex sum) against the midpoint
    rule on a 400^2 (2-D) or 80^3 (3-D) lattice, for random planes including ones along the
    grid axes (tilted about the box centre) and ones missing the box."""
    from fta.measures.workspace.boundary import box_fraction

    rng = np.random.default_rng(11)
    for d, m in ((2, 400), (3, 80)):
        n = rng.standard_normal((40, d))
        n[:6] = np.eye(d)[rng.integers(0, d, 6)] * rng.choice([-1.0, 1.0], (6, 1))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        a = 0.25
        b = rng.uniform(-0.4, 0.4, 40) * a
        u = (np.stack(np.meshgrid(*[np.arange(m)] * d, indexing="ij"), -1).reshape(-1, d)
             + 0.5) * a / m
        want = np.array([np.mean(u @ n[i] <= b[i]) for i in range(40)])
        # the lattice's own error: about one row of points per plane crossing (1/m)
        assert np.max(np.abs(box_fraction(n, b, a) - want)) <= 2.0 / m


def sphere_edge(centre: np.ndarray, radii: tuple[float, ...], mask: np.ndarray):
    """Exact boundary points and outward normals of a ball (or shell, inner radius first)
    about ``centre``: the nearest boundary point to every cell centre of the mask's
    boundary, as the descents find them (cell coordinates)."""
    from fta.measures.workspace.boundary import Edge
    from fta.measures.workspace.occupancy import boundary_cells

    x = np.argwhere(boundary_cells(mask, False)) + 0.5
    v = x - centre
    r = np.linalg.norm(v, axis=1, keepdims=True)
    u = v / r
    pts, nrm = [centre + radii[-1] * u], [u]
    if len(radii) == 2:
        pts.append(centre + radii[0] * u)
        nrm.append(-u)
    return Edge(np.concatenate(pts), np.concatenate(nrm))


#: Discs, an annulus (a concave inner boundary), balls and a shell (cells; inner radius first).
SUBCELL_REGIONS = [(2, (5.0,)), (2, (4.0, 11.0)), (3, (6.0,)), (3, (3.5, 8.0))]


def subcell_estimates(dim: int, radii: tuple[float, ...]) -> list[tuple[float, float, float]]:
    """(sub-cell size - closed form, its error estimate, the face rule's error estimate) of the
    region at 4 random grid offsets, from exact boundary points."""
    from fta.measures.workspace.occupancy import mask_size

    rng = np.random.default_rng(7 * dim + len(radii))
    ro = radii[-1]
    ball = math.pi * ro**2 if dim == 2 else 4 / 3 * math.pi * ro**3
    hole = 0.0 if len(radii) == 1 else (math.pi * radii[0] ** 2 if dim == 2
                                        else 4 / 3 * math.pi * radii[0] ** 3)
    n = int(2 * ro) + 6
    kind = "plane" if dim == 2 else "voxel"
    out = []
    for _ in range(4):
        offset = rng.random(dim)
        mask = cells_meeting_ball(ro, offset, n)
        centre = n / 2 + offset
        if hole:
            # a cell the shell does not meet lies inside the hole: its farthest corner does
            x = np.indices(mask.shape).reshape(dim, -1).T + 0.5
            corner = np.sqrt(np.sum((np.abs(x - centre) + 0.5) ** 2, axis=1))
            mask &= ~(corner < radii[0]).reshape(mask.shape)
        size, err = mask_size(mask, 1.0, kind, edge=sphere_edge(centre, radii, mask))
        out.append((size - (ball - hole), err, mask_size(mask, 1.0, kind)[1]))
    return out


@pytest.mark.parametrize(("dim", "radii"), SUBCELL_REGIONS)
def test_subcell_size_on_exact_boundary_points(dim, radii):
    """Sub-cell fractions from exact boundary points of a disc, an annulus (a concave inner
    boundary), a ball or a shell at random grid offsets: within 3 of its error estimates of the
    closed form, and far closer than the face rule's (which misses by its own 1/12-per-cell
    spread)."""
    for error, err, face_err in subcell_estimates(dim, radii):
        assert abs(error) <= 3 * err + 1e-9
        assert abs(error) <= 0.1 * face_err


def test_subcell_error_bars_are_not_inflated():
    """Over the 16 regions and offsets above the error estimates are at most ~10 times the
    actual errors (RMS of error/estimate >= 0.1; measured 0.21: on exact points of these
    curved boundaries the estimate is a conservative bound, docs/workspace-methods.md), so an
    inflated bar, which the 3-estimate test above cannot see, fails here."""
    z = [error / err for region in SUBCELL_REGIONS for error, err, _ in subcell_estimates(*region)]
    assert len(z) == 16
    assert math.sqrt(float(np.mean(np.square(z)))) >= 0.1


def test_so101_full_size_error_bar_covers_a_larger_budget():
    """Two estimates of one size, each with its error bar, agree within them (sizes of a
    built-in arm that is not a closed form; a budget four times larger, the same grid). Main's
    bars missed the rings left partial next to whole ones (16 combined bars apart); the bar
    must also not dwarf the drift it covers."""
    arm = fta.load("so101")
    a, b = (measure_full(arm, samples=n).region.size for n in (DEFAULT_SAMPLES,
                                                               4 * DEFAULT_SAMPLES))
    assert a.resolution == pytest.approx(b.resolution)
    assert abs(a.value - b.value) <= 3 * math.hypot(a.stderr, b.stderr), (a, b)
    assert a.stderr <= 3 * abs(a.value - b.value), (a, b)


def box_edge(rng: np.random.Generator, sides: np.ndarray):
    """A box of ``sides`` (cells) turned at random about a random centre of a unit grid: the
    cells it meets (separating-axis test of each cell against the box), its volume, and the
    boundary points as the descents find them: from every boundary cell's centre a target
    PUSH_REACH cells out along the mask normal, and the box point nearest it (on an edge or a
    corner where the target lies beyond one; the normal, toward the target, between the
    faces')."""
    from fta.measures.workspace.boundary import PUSH_REACH, TARGET_MET, Edge, outward_normals
    from fta.measures.workspace.occupancy import boundary_cells

    R = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    n = int(np.linalg.norm(sides)) + 6
    c = n / 2 + rng.random(3)
    centre = np.indices((n,) * 3).reshape(3, -1).T + 0.5
    axes = [*np.eye(3), *R.T] + [np.cross(e, r) for e in np.eye(3) for r in R.T]
    meets = np.ones(len(centre), bool)
    for u in axes:
        if np.linalg.norm(u) > 1e-9:
            u = u / np.linalg.norm(u)
            reach = 0.5 * np.abs(u).sum() + np.sum(sides / 2 * np.abs(u @ R))
            meets &= np.abs((centre - c) @ u) <= reach
    mask = meets.reshape((n,) * 3)
    flat = np.flatnonzero(boundary_cells(mask, False))
    normal = outward_normals(mask, flat, False)
    target = np.column_stack(np.unravel_index(flat, mask.shape)) + 0.5 + PUSH_REACH * normal
    p = c + np.clip((target - c) @ R, -sides / 2, sides / 2) @ R.T
    r = target - p
    gap = np.linalg.norm(r, axis=1)
    keep = gap > TARGET_MET
    return mask, float(np.prod(sides)), Edge(p[keep], r[keep] / gap[keep, None])


def test_voxel_subcell_size_of_turned_boxes():
    """Sub-cell voxel sizes of boxes of 5-14 cells turned off the grid, from boundary points as
    the descents find them (the nearest box point to each target, on an edge or a corner where
    the target lies beyond one): within 3 error estimates of the exact volume and within a
    quarter of the face rule's error bar. Two points per sub-cell (the 2-D rule) made them
    4-19 % large: a convex edge's points were united, and an edge point's normal, between its
    faces', cuts off less than the edge does."""
    from fta.measures.workspace.occupancy import mask_size

    rng = np.random.default_rng(1)
    for _ in range(3):
        mask, exact, edge = box_edge(rng, rng.uniform(5, 14, 3))
        size, err = mask_size(mask, 1.0, "voxel", edge=edge)
        face_err = mask_size(mask, 1.0, "voxel")[1]
        assert abs(size - exact) <= 3 * err
        assert abs(size - exact) <= 0.25 * face_err


@pytest.mark.parametrize(("gap", "thin"), [(2.0, True), (5.0, False)])
def test_a_thin_feature_is_one_between_close_sheets(gap, thin):
    """A cell halfway between two facing planes (z = 0 with normal -z, z = gap with +z: a slab
    ``gap`` cells thick, both planes within THIN_REACH of the cell's centre) is part of a thin
    feature when the slab is at most THIN_GAP thick: 2 cells is, 5 cells is not (the reach
    alone marked it, and so on Panda's coarse voxels cells between sheets six cells apart)."""
    from fta.measures.workspace.boundary import Edge, cell_fractions

    xy = np.array([(x, y) for x in range(-4, 5) for y in range(-4, 5)], np.float64) + 0.5
    low = np.column_stack([xy, np.zeros(len(xy))])
    high = np.column_stack([xy, np.full(len(xy), gap)])
    normals = np.concatenate([np.tile([0.0, 0.0, -1.0], (len(xy), 1)),
                              np.tile([0.0, 0.0, 1.0], (len(xy), 1))])
    edge = Edge(np.concatenate([low, high]), normals)
    cell = np.array([[0.0, 0.0, gap / 2 - 0.5]])
    assert bool(cell_fractions(edge, cell, False)[3][0]) is thin


def test_points_on_a_fold_just_inside_the_boundary_are_dropped():
    """Boundary points of an exact ball of 18 cells, one in ten moved 0.04 cells inward (as
    descents that end on a fold of the map just inside Panda's outer sphere): the convex rule
    takes the least of six surfaces, so they make the sub-cell size small by many error bars;
    ``unshadowed`` drops moved points only, and the size is back within 3 bars of the
    exact volume."""
    from fta.measures.workspace.boundary import Edge, unshadowed
    from fta.measures.workspace.occupancy import mask_size

    radius, offset, n = 18.0, np.array([0.3, 0.6, 0.1]), 42
    exact = 4 / 3 * math.pi * radius**3
    mask = cells_meeting_ball(radius, offset, n)
    edge = sphere_edge(n / 2 + offset, (radius,), mask)
    moved = np.random.default_rng(4).random(len(edge.points)) < 0.1
    p = edge.points - 0.04 * moved[:, None] * edge.normals
    raw = Edge(p, edge.normals)
    size, err = mask_size(mask, 1.0, "voxel", edge=raw)
    assert size - exact < -5 * err  # the fold points' cut
    kept = unshadowed(raw)
    dropped = ~(p[:, None, :] == kept.points[None, :, :]).all(axis=2).any(axis=1)
    assert not np.any(dropped & ~moved)  # no point of the sphere itself
    assert dropped[moved].mean() > 0.8
    size, err = mask_size(mask, 1.0, "voxel", edge=kept)
    assert abs(size - exact) <= 3 * err
    assert len(unshadowed(edge).points) == len(edge.points)  # nothing to drop on the sphere


def test_no_point_of_a_turned_box_is_shadowed():
    """A box's points as the descents find them, edge points with normals between their faces'
    among them: none is dropped (without the allowance for the normals' turn, the face points
    next to an edge were, and the battery's gantry box came out small by 3-4 of its bars)."""
    from fta.measures.workspace.boundary import unshadowed

    rng = np.random.default_rng(1)
    for _ in range(3):
        _, _, edge = box_edge(rng, rng.uniform(5, 14, 3))
        assert len(unshadowed(edge).points) == len(edge.points)
