"""Workspace losses against the closed forms of tests/battery.py: every method (annulus,
meridian, sector, plane, voxel), accuracy and calibrated error bars.

The plane, meridian and sector cases run at half the default samples (their default grids
coarsen with them, docs/workspace-methods.md): they meet the same 0.002 target there, and the
error bars are checked at that budget; voxels, which need the default budget to stay within
their tolerance, run at default settings. `benchmarks/workspace_accuracy.py --battery` runs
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
#: Voxels (48^3) still undercount curved volumes by 1-3 % at default settings; their error
#: bars say so, but their losses miss the 0.002 target (docs/workspace-methods.md).
VOXEL_TOLERANCE = 0.006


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
    tol = VOXEL_TOLERANCE if method == "voxel" else 0.002
    assert abs(loss - case.loss) <= tol
    assert abs(loss - case.loss) <= 3 * stderr + 1e-6  # exact methods: optimizer tolerance


def test_error_bars_calibrated(results):
    """Over the battery the error bars are neither much smaller nor much larger than the
    actual errors (the exact annulus cases, error ~1e-9, count with their ratio ~0)."""
    z = np.array([(loss - c.loss) / stderr for c, loss, stderr, _ in results])
    rms = math.sqrt(float(np.mean(z**2)))
    assert np.all(np.abs(z) <= 3.0)
    assert 0.3 <= rms <= 1.5
