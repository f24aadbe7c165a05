"""Collision-aware workspace sizes against closed forms: error, error bar and CPU per lock.

    PYTHONPATH=. python benchmarks/collision_calibration.py [--samples 200000,1000000]
        [--seeds 3] [--resolution N] [--arms folding,wall,floor]

The two arms of tests/collision_arms.py whose collision-free regions have closed forms: the
folding arm (self-collision exactly when |q2| > Q*: an annulus whose inner circle is where
collisions begin) with joint 3 locked at 0.5, and the tip-ball arm whose end effector must stay
above the wall y = -0.3 (a scene: an annulus cut by a line, with kinks where the line meets the
outer circle) with joint 3 locked at 0.7, and the spatial tip-ball arm whose end effector must
stay above the floor z = -0.3 (a scene, so voxels: a ball cut by a plane, and with joint 3
locked at 2.2 a shell cut by it, with a convex kink where the plane meets the outer sphere).
For each sample count and seed, the full arm's and the
locked arm's size error, stderr and z = error / stderr, their root-mean-square and largest z,
and the CPU seconds of the full arm and of the lock (one kernel thread gives comparable figures:
set NUMBA_NUM_THREADS=1). See benchmarks/README.md, "Fifth round: sub-cell with collisions"
and "Sixth round: the collision-aware table on voxels".
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from collision_arms import (  # noqa: E402
    RT,
    exact_areas,
    floor_volumes,
    wall_areas,
    write_folding,
    write_spatial_tipball,
    write_tipball,
)

import fta  # noqa: E402
from fta.collision import self_collision  # noqa: E402
from fta.measures.workspace import WorkspaceStudy, measure_full  # noqa: E402

FOLD_LOCK = 0.5
WALL_LOCK = 0.7
WALL = -0.3  # the ee's ball stays above y = WALL
FLOOR_LOCK = 2.2
FLOOR = -0.3  # the spatial arm's ee ball stays above z = FLOOR
Case = tuple[str, fta.Arm, object, str, float, tuple[float, float]]


def cases(folder: Path) -> list[Case]:
    """(name, arm, collision test, task, lock of joint 3, exact full and locked sizes) per
    arm."""
    fold = fta.load(write_folding(folder), ee="ee")
    tip = fta.load(write_tipball(folder), ee="ee")
    spatial = fta.load(write_spatial_tipball(folder), ee="ee")
    wall = folder / "wall.toml"
    wall.write_text(f"[[halfspace]]\nnormal = [0, 1, 0]\noffset = {WALL - RT!r}\n")
    floor = folder / "floor.toml"
    floor.write_text(f"[floor]\nheight = {FLOOR - RT!r}\n")
    return [("folding", fold, self_collision(fold, workers=1), "planar", FOLD_LOCK,
             exact_areas(FOLD_LOCK)),
            ("wall", tip, self_collision(tip, scene=wall, workers=1), "planar", WALL_LOCK,
             wall_areas(WALL, WALL_LOCK)),
            ("floor", spatial, self_collision(spatial, scene=floor, workers=1), "translation",
             FLOOR_LOCK, floor_volumes(FLOOR, FLOOR_LOCK))]


def run(samples: list[int], seeds: int, resolution: int | None, arms: list[str]) -> None:
    """Print one line per arm, sample count and seed, and a summary per arm and count."""
    print("load average", os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        for name, arm, test, task, lock, (full, locked) in cases(Path(tmp)):
            if name not in arms:
                continue
            for n in samples:
                z = []
                for seed in range(seeds):
                    t0 = time.process_time()
                    fw = measure_full(arm, task=task, samples=n, seed=seed, collisions=test,
                                      resolution=resolution)
                    t1 = time.process_time()
                    r = WorkspaceStudy(arm, ["joint3"], task=task, collisions=test, samples=n,
                                       seed=seed, full=fw, resolution=resolution).result([lock])
                    d = r.details
                    t2 = time.process_time()
                    ef, el = d["full_size"] - full, d["size"] - locked
                    z += [ef / d["full_stderr"], el / d["size_stderr"]]
                    print(f"{name} n={n} seed={seed}: full error {ef:+.2e} stderr "
                          f"{d['full_stderr']:.2e} z {z[-2]:+.2f} | locked error {el:+.2e} stderr "
                          f"{d['size_stderr']:.2e} z {z[-1]:+.2f} | loss error "
                          f"{r.loss - (1 - locked / full):+.1e} stderr {r.stderr:.1e} | CPU full "
                          f"{t1 - t0:.2f} s, "
                          f"lock {t2 - t1:.2f} s", flush=True)
                za = np.array(z)
                print(f"== {name} n={n}: rms z {np.sqrt(np.mean(za**2)):.2f}, "
                      f"largest |z| {np.abs(za).max():.2f}", flush=True)
    print("load average", os.getloadavg())


def main() -> None:
    """Parse the options and run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", default="200000,1000000",
                        help="comma-separated sample counts (default 200000,1000000)")
    parser.add_argument("--arms", default="folding,wall,floor",
                        help="comma-separated arms (default folding,wall,floor)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1 (default 3)")
    parser.add_argument("--resolution", type=int, default=None,
                        help="grid cells along the longest side (default: the method's)")
    args = parser.parse_args()
    run([int(s) for s in args.samples.split(",")], args.seeds, args.resolution,
        args.arms.split(","))


if __name__ == "__main__":
    main()
