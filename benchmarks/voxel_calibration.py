"""Voxel workspace sizes on Panda locks against the sector method: error, error bar and z.

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/voxel_calibration.py
        [--samples 62500,250000,1000000] [--seeds 0] [--reference 4000000]
        [--locks panda_joint2=0.3 panda_joint4=-1.5 ...]

Without collisions every Panda lock but joint 1's is measured by the sector method (joint 1
turns 332 deg about a fixed axis); with collisions the same locks fall back to the voxel grid
(docs/collisions.md). This measures each lock both ways on the same grid bounds: the voxel
grid (the sector method turned off, ``MAX_ARCS = 0``) at each budget, its default resolution
(19^3 cells at 62.5k, 30^3 at 250k, 48^3 at 1M), against a ``--reference``-sample sector
measurement (seed 7). The sector sizes converge with the budget and agree with closed forms
(workspace_accuracy.py), so the difference is the voxel estimate's error; z = error / the
combined stderr (both estimates' bars in quadrature) should be about N(0, 1) if the voxel bar
is calibrated. Printed per lock and budget: the error (m^3), the voxel stderr, z and the CPU
seconds; then the root-mean-square and largest |z| per budget. See benchmarks/README.md,
"Eighth round".
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import fta
import fta.measures.workspace.methods as methods
from fta.measures.workspace.geometry import BoundingBox

LOCKS = ["panda_joint2=-1.2", "panda_joint2=0.3", "panda_joint2=1.2", "panda_joint3=-1.5",
         "panda_joint3=0.5", "panda_joint4=-2.8", "panda_joint4=-1.5", "panda_joint4=-0.5",
         "panda_joint5=-1.0", "panda_joint5=2.0", "panda_joint6=0.5", "panda_joint6=2.5"]


def measure(arm: fta.Arm, box: BoundingBox, lock: str, samples: int, seed: int,
            sector: bool) -> tuple[float, float, float, str]:
    """Size, stderr, CPU seconds and method of one lock (``sector`` False: voxels)."""
    joint, value = lock.split("=")
    methods.MAX_ARCS = 8 if sector else 0
    t = time.process_time()
    size = methods.measure_region(arm, (arm.joint_names.index(joint),), (float(value),),
                                  "spatial", box=box, samples=samples, seed=seed).size
    return size.value, size.stderr, time.process_time() - t, size.method


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", default="62500,250000,1000000")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--reference", type=int, default=4_000_000)
    ap.add_argument("--locks", nargs="*", default=LOCKS)
    a = ap.parse_args()
    budgets = [int(s) for s in a.samples.split(",")]
    seeds = [int(s) for s in a.seeds.split(",")]
    arm = fta.load("panda")
    box = BoundingBox.of(arm, 0)
    zs: dict[int, list[float]] = {n: [] for n in budgets}
    for lock in a.locks:
        ref, ref_err, ref_cpu, how = measure(arm, box, lock, a.reference, 7, True)
        assert how == "sector", f"{lock}: the reference is {how}, not sector"
        print(f"{lock:18s} reference {ref:.5f} +- {ref_err:.5f} ({ref_cpu:.1f} s)", flush=True)
        for n in budgets:
            for seed in seeds:
                v, e, cpu, how = measure(arm, box, lock, n, seed, False)
                z = (v - ref) / math.hypot(e, ref_err)
                zs[n].append(z)
                print(f"    {how} {n:>8d} seed {seed}: error {v - ref:+.5f}, stderr {e:.5f}, "
                      f"z {z:+6.2f}, {cpu:5.1f} s", flush=True)
    for n in budgets:
        z = np.array(zs[n])
        print(f"budget {n:>8d}: rms z {math.sqrt(float(np.mean(z**2))):.2f}, "
              f"largest |z| {float(np.abs(z).max()):.2f}, mean z {float(z.mean()):+.2f} "
              f"({z.size} sizes)")


if __name__ == "__main__":
    main()
