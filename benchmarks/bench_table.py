"""End-to-end lock tables and CLI per-sample cost, fta's engine against the Pinocchio loop.

(c) The Panda single-failure lock table: 7 joints x 73 lock values, workspace + manipulability,
    default accuracy, ``--workers`` processes (default 2). The same table with every kinematics
    call going through Pinocchio in a Python loop would take hours, so the baseline is measured
    in the same run on a slice (``--baseline-values`` lock values of one joint, both measures,
    best-lock refinement off) and the engine on the same slice; their ratio is printed next to
    the full table's wall time.
(d) CLI per-sample cost: ``fta manipulability`` and ``fta workspace`` run at a small and a large
    ``--samples``; the difference divided by the extra samples is the per-sample cost (start-up
    and JIT-cache loading cancel), for the engine and for the Pinocchio loop
    (``FTA_KINEMATICS=pinocchio``).

Run: ``python benchmarks/bench_table.py [--workers 2] [--skip-table]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import fta
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.workspace import WorkspaceStudy


def _pinocchio_only(arm: fta.Arm) -> fta.Arm:
    """The same arm with the compiled engine switched off (Pinocchio loop for all kinematics)."""
    slow = fta.load(arm.urdf_path, ee=arm.ee)
    slow.__dict__["chain"] = None  # Arm.chain is a cached property: None -> Pinocchio fallback
    return slow


def slice_time(arm: fta.Arm, joint: str, values: int, samples_m: int, samples_w: int) -> float:
    locks = np.linspace(*arm.limits[arm.index(joint)], values)[:, None]
    t = time.perf_counter()
    ManipulabilityStudy(arm, [joint], samples=samples_m, workers=1).losses(locks)
    WorkspaceStudy(arm, [joint], samples=samples_w).losses(locks)
    return time.perf_counter() - t


def run_table(workers: int) -> float:
    out = Path(tempfile.mkdtemp(prefix="fta-bench-table-"))
    cmd = ["fta", "table", "panda", "--measures", "workspace,manipulability", "--values", "73",
           "--workers", str(workers), "--quiet", "--out", str(out / "t")]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    elapsed = time.perf_counter() - t
    shutil.rmtree(out)
    return elapsed


def cli_per_sample(command: list[str], small: int, large: int, env: dict[str, str]) -> float:
    def once(n: int) -> float:
        t = time.perf_counter()
        subprocess.run(["fta", *command, "--samples", str(n)], check=True, env=env,
                       stdout=subprocess.DEVNULL)
        return time.perf_counter() - t

    once(small)  # warm the JIT cache
    a = min(once(small) for _ in range(2))
    b = min(once(large) for _ in range(2))
    return (b - a) / (large - small)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline-values", type=int, default=3)
    ap.add_argument("--skip-table", action="store_true")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2-core machine)")

    panda = fta.load("panda")
    slow = _pinocchio_only(panda)
    v = args.baseline_values
    fast_s = slice_time(panda, "panda_joint4", v, 20_000, 1_000_000)
    base_s = slice_time(slow, "panda_joint4", v, 20_000, 1_000_000)
    print(f"(c) slice: panda_joint4 x {v} lock values, manipulability (20k) + workspace (1M):")
    print(f"    Pinocchio loop {base_s:7.2f} s   fta {fast_s:6.2f} s   "
          f"ratio {base_s / fast_s:5.1f}x")
    if not args.skip_table:
        wall = run_table(args.workers)
        print(f"(c) full Panda table, 7 joints x 73 values, workspace + manipulability, "
              f"{args.workers} workers: {wall:.1f} s wall (target < 120 s)")
        print(f"    Pinocchio loop, extrapolated from the slice: "
              f"~{wall * base_s / fast_s / 60:.0f} min")

    env_fast = dict(os.environ)
    env_slow = dict(os.environ, FTA_KINEMATICS="pinocchio")
    for name, cmd, small, large in [
        ("manipulability", ["manipulability", "panda", "--lock", "panda_joint4=-1.5"],
         10_000, 1_000_000),
        ("workspace", ["workspace", "panda", "--lock", "panda_joint4=-1.5"], 100_000, 2_000_000),
    ]:
        fast = cli_per_sample(cmd, small, large, env_fast)
        base = cli_per_sample(cmd, small // 10, large // 10, env_slow)
        print(f"(d) fta {name:15s} per sample: engine {fast * 1e9:6.0f} ns, Pinocchio loop "
              f"{base * 1e9:6.0f} ns, ratio {base / fast:5.1f}x")


if __name__ == "__main__":
    sys.exit(main())
