"""End-to-end lock tables and CLI per-sample cost, fta's engine against the Pinocchio loop.

(c) The Panda single-failure lock table: 7 joints x 73 lock values, workspace + manipulability,
    ``--workers`` processes (default 2), with the default settings (a target standard error,
    ``--tolerance 0.0015``) and with the fixed budget tables used before (``--tolerance off``:
    1 000 000 workspace and 20 000 manipulability samples per lock): wall time, and the median
    and maximum standard error of each measure over the table. With ``--pairs``, the same for
    the UR5 and Panda pair tables (``--pairs --values 13``). The same table with every
    kinematics call going through Pinocchio in a Python loop would take hours, so that baseline
    is measured in the same run on a slice (``--baseline-values`` lock values of one joint, both
    measures, best-lock refinement off) and the engine on the same slice.
    With ``--pair-slice``, a slice of each pair table: two joints and their pair
    (``--joints A,B --pairs --values 13``), short enough to time against ``--baseline``.
(e) The workspace measure's CPU time per sample against the position kernel's, one kernel
    thread each: one Panda lock measured at 2M and at 500k samples, the difference over the
    extra samples, against ``positions`` of 1M configurations; with the default grid (finer
    for the larger budget, so its work is in the difference) and with one grid for both
    budgets (the per-lock grid work cancels).
(d) CLI per-sample cost: ``fta manipulability`` and ``fta workspace`` run at a small and a large
    ``--samples``; the difference divided by the extra samples is the per-sample cost (start-up
    and JIT-cache loading cancel), for the engine and for the Pinocchio loop
    (``FTA_KINEMATICS=pinocchio``).

With ``--baseline TREE`` every table is also timed with the fta of another source tree (a
checkout of main), right after this tree's run, so the ratio between them is measured at the same
load. The CPU time is the table's processes' (the command and its workers).

Run: ``python benchmarks/bench_table.py [--workers 2] [--skip-table] [--pairs] [--pair-slice]
[--skip-cli] [--baseline TREE]``. The full pair tables run with this tree only (each takes
many minutes); the single-failure table and the slices also with ``--baseline``.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

import fta
import fta.kinematics
import fta.sampling
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.workspace import WorkspaceStudy, measure_full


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


#: The slices of ``--pair-slice``: two joints of each arm and their pair (Panda's joint 3 has a
#: mirror symmetry, joint 4 none).
PAIR_SLICES = {"ur5": "shoulder_lift_joint,elbow_joint", "panda": "panda_joint3,panda_joint4"}


def run_table(robot: str, workers: int, extra: list[str], values: int = 73,
              tree: str | None = None) -> tuple[float, float, str]:
    """Wall and CPU time (s, the table's processes) of one ``fta table`` run, and the
    median/max stderr of each measure; ``tree``: run the fta package of that source tree."""
    out = Path(tempfile.mkdtemp(prefix="fta-bench-table-"))
    cmd = [sys.executable, "-m", "fta.cli", "table", robot, "--measures",
           "workspace,manipulability", "--values", str(values), "--workers", str(workers),
           "--quiet", "--out", str(out / "t"), *extra]
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")])
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    # cwd: `python -m` puts the working directory first on sys.path, before PYTHONPATH
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env, cwd=out)
    elapsed = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    used = (after.ru_utime - cpu.ru_utime) + (after.ru_stime - cpu.ru_stime)
    stats = []
    for name in ("table.csv", "pairs.csv"):
        if not (out / "t" / name).exists():
            continue
        frame = pd.read_csv(out / "t" / name)
        for m in ("workspace", "manipulability"):
            e = frame[f"{m}_stderr"].dropna()
            stats.append(f"{name[:-4]} {m} stderr median {e.median():.4f} max {e.max():.4f}")
    shutil.rmtree(out)
    return elapsed, used, "; ".join(stats)


def warm(tree: str | None) -> None:
    """Compile (or load) the kernels of ``tree``'s fta into its numba cache with a tiny table,
    so no timed run pays the JIT."""
    out = Path(tempfile.mkdtemp(prefix="fta-bench-warm-"))
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")])
    subprocess.run([sys.executable, "-m", "fta.cli", "table", "panda", "--joints",
                    "panda_joint4", "--values", "2", "--samples", "2000", "--workers", "1",
                    "--quiet", "--out", str(out / "t")], check=True, stdout=subprocess.DEVNULL,
                   env=env, cwd=out)
    shutil.rmtree(out)


#: Runs of each timing in (e), the fastest kept.
REPEATS = 5


def workspace_per_sample(arm: fta.Arm, joint: str, value: float,
                         resolution: int | None = None) -> tuple[float, float]:
    """Marginal workspace CPU time per sample and the position kernel's (s), the best of
    :data:`REPEATS` runs of each (interference only adds time).

    One kernel thread for both (``time.process_time``: a shared machine inflates wall time
    several-fold, CPU time far less). The workspace's is the difference between one lock
    measured at 2M and at 500k samples over the extra 1.5M; with the default ``resolution``
    the larger budget also gets a finer grid (``RESOLUTION_SAMPLES``), so that difference
    includes the finer grid's work; a fixed ``resolution`` makes the per-lock grid work
    cancel. The position kernel's is ``positions`` of 1M configurations.
    """
    theta = fta.sampling.uniform(arm.limits, 1_000_000, seed=0)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        fta.kinematics.positions(arm, theta[:1000], workers=1)
        studies = []
        for n in (500_000, 2_000_000):
            full = measure_full(arm, samples=n, seed=1, resolution=resolution)
            study = WorkspaceStudy(arm, [joint], samples=n, seed=2, full=full,
                                   resolution=resolution)
            study.region([value])  # warm-up: JIT cache, first calls
            studies.append(study)
        pos, cpu = [], [[], []]
        for _ in range(REPEATS):
            t = time.process_time()
            fta.kinematics.positions(arm, theta, workers=1)
            pos.append((time.process_time() - t) / len(theta))
            for study, times in zip(studies, cpu, strict=True):
                study._regions.clear()
                t = time.process_time()
                study.region([value])
                times.append(time.process_time() - t)
    finally:
        numba.set_num_threads(threads)
    return (min(cpu[1]) - min(cpu[0])) / 1_500_000, min(pos)


def report_per_sample(arm: fta.Arm) -> None:
    """(e): the workspace's CPU time per sample against the position kernel's, one thread,
    with the default grid and with one grid for both budgets."""
    for label, res in (("default grid", None), ("one grid (resolution 512)", 512)):
        per, pos = workspace_per_sample(arm, "panda_joint4", -1.5, res)
        print(f"(e) workspace per sample {per * 1e9:5.0f} ns CPU ({label}), position kernel "
              f"{pos * 1e9:5.0f} ns CPU, 1 thread: ratio {per / pos:4.2f} (target <= 2); "
              f"load {_load()}", flush=True)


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
    ap.add_argument("--skip-slice", action="store_true", help="no Pinocchio-loop slice")
    ap.add_argument("--skip-cli", action="store_true", help="no CLI per-sample costs (d)")
    ap.add_argument("--pairs", action="store_true",
                    help="also the UR5 and Panda pair tables (this tree only: long)")
    ap.add_argument("--pair-slice", action="store_true",
                    help="also a slice of each pair table: two joints and their pair")
    ap.add_argument("--skip-fixed", action="store_true",
                    help="only the default tables, not the fixed-budget ones")
    ap.add_argument("--skip-e", action="store_true", help="no workspace cost per sample (e)")
    ap.add_argument("--baseline", metavar="TREE",
                    help="also time each table with the fta package of this source tree (e.g. "
                         "`git worktree add /tmp/main main`), right after this tree's run")
    args = ap.parse_args()
    print(f"load average at start: {_load()} (2-core machine)")

    panda = fta.load("panda")
    if not args.skip_e:
        report_per_sample(panda)
    if not args.skip_slice:
        slow = _pinocchio_only(panda)
        v = args.baseline_values
        fast_s = slice_time(panda, "panda_joint4", v, 20_000, 1_000_000)
        base_s = slice_time(slow, "panda_joint4", v, 20_000, 1_000_000)
        print(f"(c) slice: panda_joint4 x {v} lock values, manipulability (20k) + workspace (1M):")
        print(f"    Pinocchio loop {base_s:7.2f} s   fta {fast_s:6.2f} s   "
              f"ratio {base_s / fast_s:5.1f}x")
    runs = [] if args.skip_table else [("panda", 73, [], "single-failure table")]
    for tree in [None, args.baseline] if args.baseline else [None]:
        warm(tree)
    if args.pair_slice:
        runs += [(r, 13, ["--pairs", "--joints", j], f"pair-table slice ({j} and their pair)")
                 for r, j in PAIR_SLICES.items()]
    if args.pairs:
        runs += [("ur5", 13, ["--pairs"], "pair table"), ("panda", 13, ["--pairs"], "pair table")]
    for robot, values, extra, what in runs:
        settings = [("default (--tolerance 0.0015)", [])]
        if not args.skip_fixed and what == "single-failure table":
            settings.append(("fixed budget (--tolerance off)", ["--tolerance", "off"]))
        for label, opt in settings:
            trees = [("this tree", None)] + ([("baseline", args.baseline)] if args.baseline
                                             and what != "pair table" else [])
            walls, cpus = {}, {}
            for name, tree in trees:  # one after the other: the same load for both
                wall, cpu, stats = run_table(robot, args.workers, [*extra, *opt], values, tree)
                walls[name], cpus[name] = wall, cpu
                print(f"(c) {robot} {what}, {values} values, {args.workers} workers, {label}, "
                      f"{name}: {wall:.1f} s wall, {cpu:.1f} s CPU (load {_load()})\n"
                      f"    {stats}", flush=True)
            if "baseline" in walls:
                print(f"    baseline / this tree: {walls['baseline'] / walls['this tree']:.2f}x "
                      f"wall, {cpus['baseline'] / cpus['this tree']:.2f}x CPU")
    if args.skip_cli:
        return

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


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


if __name__ == "__main__":
    sys.exit(main())
