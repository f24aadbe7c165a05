"""Benchmark Panda's two collision models: the URDF's meshes and the ``primitive`` spheres and
cylinders (``--collision-model primitive``), on the same random configurations.

Per model (Panda's SRDF either way): a Python loop of ``pin.computeCollisions(...,
stop_at_first_collision=True)`` per configuration, fta's batched ``SelfCollision.in_collision``
(bounding spheres first, coal only where they overlap), and the share of configurations in
collision; then how often the two models disagree. Medians over ``--repeat`` runs; the load
average is printed, since the machine is shared.
Run: ``python benchmarks/bench_collision_models.py [--samples N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable
from typing import Any

import pinocchio as pin

import fta
from fta.collision import self_collision
from fta.sampling import uniform


def _median(f: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _loop(arm: Any, geom: Any, q: Any) -> Callable[[], Any]:
    """A plain Pinocchio loop over the configurations ``q`` (stop at the first collision)."""
    data, gdata = arm.model.createData(), geom.createData()
    return lambda: [pin.computeCollisions(arm.model, data, geom, gdata, x, True) for x in q]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    arm = fta.load("panda")
    theta = uniform(arm.limits, args.samples, seed=0)
    q = arm.configuration(theta)
    hits = {}
    for model in ("urdf", "primitive"):
        test = self_collision(arm, workers=1, model=model)
        geom = test.geometry
        test.in_collision(theta[:10])
        loop = _median(_loop(arm, geom, q), args.repeat)
        tf = _median(lambda t=test: t.in_collision(theta), args.repeat)
        hits[model] = test.in_collision(theta)
        p = float(hits[model].mean())
        print(f"{model:9s}: {len(geom.geometryObjects)} geometries, "
              f"{len(geom.collisionPairs)} geometry pairs ({len(test.pairs)} link pairs); "
              f"pinocchio loop {1e6 * loop / len(q):.1f} us, fta {1e6 * tf / len(q):.1f} us per "
              f"configuration; in collision {100 * p:.2f} % "
              f"+- {100 * (p * (1 - p) / len(q)) ** 0.5:.2f} %")
    a, b = hits["urdf"], hits["primitive"]
    print(f"in collision with the meshes only: {int((a & ~b).sum())}, with the primitives "
          f"only: {int((~a & b).sum())} of {len(a)}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
