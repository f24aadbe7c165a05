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
