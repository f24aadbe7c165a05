"""Where a lock table's CPU goes: the Panda table's cells computed one after the other in this
process, every workspace measurement logged (budget, CPU seconds).

Prints, per cell: its CPU time, the samples its workspace measurements drew, how many
measurements ran at each budget of the tolerance ladder and their CPU, and the median and
maximum stderr of its grid values. Sample counts do not depend on the machine's load; CPU
times do (run it with ``NUMBA_NUM_THREADS=1``, as the table's workers run).

Run: ``NUMBA_NUM_THREADS=1 python benchmarks/profile_table.py [--robot panda] [--values 73]
[--measures workspace,manipulability] [--joints J1,J2] [--collisions off|self] [--voxels]
[--out DIR]``. ``--voxels`` turns the sector method off (``methods.MAX_ARCS = 0``), so a
collision-free table is measured on the voxels a collision-aware one falls back to: what the
collision test itself costs, apart from the symmetry it breaks.
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import fta
import fta.measures.workspace.methods as methods_module
import fta.measures.workspace.study as study_module
from fta.table import cells
from fta.table.options import table_options

LOG: list[tuple[tuple[int, ...], int, float]] = []


def _logged(real: Any) -> Any:
    def measure(arm: Any, passive: Any, values: Any, task: Any, **kw: Any) -> Any:
        t = time.process_time()
        region = real(arm, passive, values, task, **kw)
        LOG.append((tuple(passive), int(kw["samples"]), time.process_time() - t))
        return region

    return measure


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="panda")
    ap.add_argument("--values", type=int, default=73)
    ap.add_argument("--measures", default="workspace,manipulability")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--joints", default=None, help="comma-separated joint names (default all)")
    ap.add_argument("--collisions", default="off", help="off, self or scene")
    ap.add_argument("--voxels", action="store_true", help="no sector method (voxels instead)")
    args = ap.parse_args()
    if args.voxels:
        methods_module.MAX_ARCS = 0
    study_module.measure_region = _logged(study_module.measure_region)
    arm = fta.load(args.robot)
    opts, points = table_options(
        arm, joints=args.joints, pairs=False, measures=args.measures.split(","), values=args.values,
        task=None, index="yoshikawa", samples=None, seed=0, points=None, length_scale=None,
        tolerance=None, gravity=None, reach_samples=1000, collisions=args.collisions, srdf=None,
        scene=None)
    folder = args.out or Path(tempfile.mkdtemp(prefix="fta-profile-"))
    folder.mkdir(parents=True, exist_ok=True)
    todo = cells.table_cells(arm, opts)
    t0 = time.process_time()
    full = cells.shared_full(arm, opts, todo)
    print(f"full arm: {time.process_time() - t0:.2f} s CPU")
    for c in todo:
        n0, t = len(LOG), time.process_time()
        rec = cells.compute_cell(arm, c, opts, points, folder, full)
        calls = LOG[n0:]
        count = collections.Counter(s for _, s, _ in calls)
        cpu: dict[int, float] = collections.defaultdict(float)
        for _, s, d in calls:
            cpu[s] += d
        rungs = ", ".join(f"{s // 1000}k: {count[s]} ({cpu[s]:.1f} s)" for s in sorted(count))
        err = np.asarray(rec["stderr"], dtype=float)
        print(f"{c.key}: {time.process_time() - t:6.2f} s CPU, "
              f"{sum(s for _, s, _ in calls) / 1e6:6.1f} M samples [{rungs}], stderr median "
              f"{np.nanmedian(err):.5f} max {np.nanmax(err):.5f}", flush=True)
    print(f"total {time.process_time() - t0:.1f} s CPU, "
          f"{sum(s for _, s, _ in LOG) / 1e6:.1f} M workspace samples")


if __name__ == "__main__":
    main()
