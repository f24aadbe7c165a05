"""CPU cost of one Panda workspace lock at the default tolerance, for one or more source trees.

    python benchmarks/bench_workspace_lock.py [--trees TREE ...] [--joints 2 3 4 5 6 7]

Each (joint, tree) runs in a process of its own with ``PYTHONPATH=TREE`` and one kernel thread
(as the table's workers run), the trees alternating per joint so that they share the machine's
load: ``WorkspaceStudy(arm, [joint], full=measure_full(arm, seed=1), seed=2, tolerance=0.0015)``
at ``--values`` lock values over the joint's range, after one warm-up lock. Printed per row: the
load average, the CPU seconds per lock (``time.process_time``, which a shared machine inflates
far less than wall time), the mean samples spent and the median / maximum loss stderr. To
compare with an older version, export it first, e.g.
``git archive 02f7f6a fta | tar -x -C /tmp/base`` and pass ``--trees /tmp/base .``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one(joint: str, values: int) -> dict[str, object]:
    """Measure one joint in this process (the tree on ``sys.path``)."""
    import numpy as np

    import fta
    from fta.measures.workspace import WorkspaceStudy, measure_full

    arm = fta.load("panda")
    study = WorkspaceStudy(arm, [joint], full=measure_full(arm, seed=1), seed=2,
                           tolerance=0.0015)
    lo, hi = arm.limits[arm.index(joint)]
    study.result([0.5 * (lo + hi) + 0.01])  # warm-up: the JIT cache, first calls
    start = time.process_time()
    res = [study.result([v]) for v in np.linspace(lo, hi, values)]
    cpu = (time.process_time() - start) / values
    err = [r.stderr for r in res]
    samples = float(np.mean([r.samples for r in res]))
    return {"joint": joint, "cpu_per_lock": cpu, "samples": samples,
            "stderr_median": float(np.median(err)), "stderr_max": float(max(err))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trees", nargs="+", default=[str(ROOT)])
    ap.add_argument("--joints", nargs="+", type=int, default=[2, 3, 4, 5, 6, 7])
    ap.add_argument("--values", type=int, default=9)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(one(args.child, args.values)))
        return
    for j in args.joints:
        for tree in args.trees:
            env = {**os.environ, "PYTHONPATH": str(Path(tree).resolve()), "NUMBA_NUM_THREADS": "1"}
            load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
            out = subprocess.run([sys.executable, __file__, "--child", f"panda_joint{j}",
                                  "--values", str(args.values)], env=env, check=True,
                                 capture_output=True, text=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            print(f"load {load}  {tree}  {r['joint']}: {r['cpu_per_lock']:.3f} s CPU per lock, "
                  f"{r['samples'] / 1e3:.0f}k samples, stderr median {r['stderr_median']:.5f} "
                  f"max {r['stderr_max']:.5f}", flush=True)


if __name__ == "__main__":
    main()
