"""CPU of chosen collision-aware Panda workspace locks, for one or more source trees.

    python benchmarks/bench_collision_locks.py [--trees TREE ...] [--model M]
        [--locks panda_joint4=-2.8 panda_joint2=0.3 ...]

Each tree runs in a process of its own (``PYTHONPATH=TREE``, one numba thread), one after the
other: the full arm (``measure_full(arm, seed=0, collisions=...)``), then each lock as
``WorkspaceStudy(arm, [joint], full=full, seed=0, collisions=..., tolerance=0.0015)``.
Printed per row: the load average when the tree started, the CPU seconds
(``time.process_time``), the CPU in the collision check and the configurations and calls it
got, and the loss (the full arm: its size) with its stderr and samples. To compare with an
older version, export it first, e.g. ``git archive 15c65fb fta | tar -x -C /tmp/base`` and
pass ``--trees /tmp/base .``. A tree's first run may compile numba kernels (20-30 s more, in
its full arm and first lock): run it once before the timing.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
LOCKS = ["panda_joint4=-2.8", "panda_joint2=0.3", "panda_joint2=-1.2"]


def child(locks: list[str], model: str | None) -> None:
    """Measure the full arm and ``locks`` in this process (the tree on ``sys.path``)."""
    import numpy as np

    import fta
    from fta.collision import self_collision
    from fta.collision.pairs import PairChecker
    from fta.measures.workspace import WorkspaceStudy, measure_full

    arm = fta.load("panda")
    spent = {"check_cpu": 0.0, "configs": 0, "calls": 0}
    real = PairChecker.check

    def check(self: Any, theta: Any, which: Any = None) -> Any:
        t = time.process_time()
        out = real(self, theta, which)
        spent["check_cpu"] += time.process_time() - t
        spent["configs"] += len(np.atleast_2d(theta))
        spent["calls"] += 1
        return out

    PairChecker.check = check  # type: ignore[method-assign]
    collisions: Any = "self" if model is None else self_collision(arm, model=model)
    t = time.process_time()
    full = measure_full(arm, seed=0, collisions=collisions)
    size = full.region.size
    print(json.dumps({"lock": "full", "cpu": time.process_time() - t, "loss": size.value,
                      "stderr": size.stderr, "samples": size.samples, **spent}), flush=True)
    for lock in locks:
        joint, value = lock.split("=")
        study = WorkspaceStudy(arm, [joint], full=full, seed=0, collisions=collisions,
                               tolerance=0.0015)
        spent.update(check_cpu=0.0, configs=0, calls=0)
        t = time.process_time()
        r = study.result([float(value)])
        print(json.dumps({"lock": lock, "cpu": time.process_time() - t, "loss": r.loss,
                          "stderr": r.stderr, "samples": r.samples, **spent}), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trees", nargs="+", default=[str(ROOT)])
    ap.add_argument("--locks", nargs="+", default=LOCKS)
    ap.add_argument("--model", default=None, help="collision model (default: the URDF's)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.locks, args.model)
        return
    for tree in args.trees:
        env = {**os.environ, "PYTHONPATH": str(Path(tree).resolve()), "NUMBA_NUM_THREADS": "1"}
        load = Path("/proc/loadavg").read_text().split()[0]
        cmd = [sys.executable, __file__, "--child", "--locks", *args.locks]
        if args.model:
            cmd += ["--model", args.model]
        out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
        for line in out.strip().splitlines():
            r = json.loads(line)
            print(f"load {load}  {tree}  {r['lock']:18s} {r['cpu']:6.2f} s CPU (check "
                  f"{r['check_cpu']:6.2f} s, {r['configs']:7d} configurations, {r['calls']:5d} "
                  f"calls)  {r['loss']:.6f} +- {r['stderr']:.6f}, {r['samples']} samples",
                  flush=True)


if __name__ == "__main__":
    main()
