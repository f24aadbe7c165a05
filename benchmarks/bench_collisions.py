"""Benchmark the self-collision check per configuration against Pinocchio in a Python loop and
against fta's kinematics, measured in the same run.

Panda (mesh model, its SRDF) and UR5 (its SRDF), random configurations within the joint limits:
fta's batched ``SelfCollision.in_collision`` (``GeometryPool`` + ``computeCollisionsInParallel``,
stopping at a configuration's first collision) on 1 and 2 threads; the baseline
``pin.computeCollisions(..., stop_at_first_collision=True)`` per configuration; fta's ee
positions for scale. Medians over ``--repeat`` runs; the load average is printed, since the
machine is shared. Run: ``python benchmarks/bench_collisions.py``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import pinocchio as pin

import fta
from fta.collision import self_collision
from fta.sampling import uniform


def _median(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _bench(name: str, n: int, repeat: int) -> None:
    arm = fta.load(name)
    theta = uniform(arm.limits, n, seed=0)
    one, two = self_collision(arm, workers=1), self_collision(arm, workers=2)
    geom = one.geometry
    data, gdata = arm.model.createData(), geom.createData()
    q = arm.configuration(theta)
    loop = _median(lambda: [pin.computeCollisions(arm.model, data, geom, gdata, x, True)
                            for x in q], repeat)
    t1 = _median(lambda: one.in_collision(theta), repeat)
    t2 = _median(lambda: two.in_collision(theta), repeat)
    fta.kinematics.positions(arm, theta)  # compiled before timing
    tp = _median(lambda: fta.kinematics.positions(arm, theta), repeat)
    hits = one.in_collision(theta)
    assert np.array_equal(hits, two.in_collision(theta))
    print(f"{name:6} {len(geom.collisionPairs):5d} {hits.mean():8.3f} {1e6 * loop / n:9.1f} "
          f"{1e6 * t1 / n:9.1f} {1e6 * t2 / n:9.1f} {1e6 * tp / n:9.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'robot':6} {'pairs':>5} {'in coll.':>8} {'pin loop':>9} {'fta 1 thr':>9} "
          f"{'fta 2 thr':>9} {'positions':>9}   (us per configuration)")
    for name in ("panda", "ur5"):
        _bench(name, args.samples, args.repeat)
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
