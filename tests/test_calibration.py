"""Workspace losses against the closed forms of tests/battery.py: every method (annulus,
meridian, sector, plane, voxel), accuracy and calibrated error bars.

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
from battery import Case, cases

import fta
from fta.measures.workspace import DEFAULT_SAMPLES, FullWorkspace, WorkspaceStudy, measure_full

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


@pytest.mark.parametrize(("dim", "radii"), [(2, (5.0,)), (2, (4.0, 11.0)), (3, (6.0,)),
                                            (3, (3.5, 8.0))])
def test_subcell_size_on_exact_boundary_points(dim, radii):
    """Sub-cell fractions from exact boundary points of a disc, an annulus (a concave inner
    boundary), a ball or a shell at random grid offsets: within 3 of its error estimates of the
    closed form, and far closer than the face rule's (which misses by its own 1/12-per-cell
    spread)."""
    from fta.measures.workspace.occupancy import mask_size

    rng = np.random.default_rng(7 * dim + len(radii))
    ro = radii[-1]
    ball = math.pi * ro**2 if dim == 2 else 4 / 3 * math.pi * ro**3
    hole = 0.0 if len(radii) == 1 else (math.pi * radii[0] ** 2 if dim == 2
                                        else 4 / 3 * math.pi * radii[0] ** 3)
    n = int(2 * ro) + 6
    kind = "plane" if dim == 2 else "voxel"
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
        face, face_err = mask_size(mask, 1.0, kind)
        exact = ball - hole
        assert abs(size - exact) <= 3 * err + 1e-9
        assert abs(size - exact) <= 0.1 * face_err
