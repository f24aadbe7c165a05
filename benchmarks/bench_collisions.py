"""Benchmark the self-collision check per configuration and per lock, in the same run.

(1) Per configuration, Panda (mesh model, its SRDF) and UR5 (its SRDF), random configurations
within the joint limits: a Python loop of ``pin.computeCollisions(..., stop_at_first_collision=
True)``; the whole geometry in one ``GeometryPool`` with ``computeCollisionsInParallel`` (fta's
check before the bounding spheres); fta's ``SelfCollision.in_collision`` (bounding spheres, coal
only where they overlap); fta's ee positions for scale.

(2) Per lock, Panda joint 4 at ``--locks`` values: the manipulability and the workspace study with
``collisions="off"``, ``"self"`` as it is, and ``"self"`` the way it was before (every
configuration checked with the whole pool: no lock-side cache, no lazy workspace check).

(3) With ``--table J1,J2``: the Panda lock table of those joints (``--values``, default
accuracy, workspace + manipulability, ``--workers``) with ``--collisions off`` and ``self``,
one after the other, wall time and ratio.

(4) With ``--models``: Panda's two collision models (``urdf`` meshes, ``primitive`` capsules,
``--collision-model``) on the same configurations: the Pinocchio loop, fta's check, the share in
collision of each, and how often they disagree.

(5) With ``--checker``: the cost of one check of one Panda configuration (mesh model, one
thread), at random configurations and at configurations near contact (those that the boundary
points' descents of Panda's joint 4 lock at -2.8 check, recorded in a lock at 62,500 samples;
or ``--boundary FILE.npy``, chain coordinates N x 7), by the stages of ``PairChecker``: the
meshes alone in the pairs' fixed order (before the seventh round), the convex-hull stage
before the meshes, and the hulls with the most-colliding pairs first (fta's check); also
Pinocchio's own requests (GJK warm-started from the pool's last call: the check before the
seventh round), and how many answers those change. The answers of the three stages must agree
(asserted).

Medians over ``--repeat`` runs for (1), (4) and (5); the load average is printed, since the
machine is shared. Run: ``python benchmarks/bench_collisions.py [--skip-locks] [--models]
[--checker]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import fta
from fta.collision import SelfCollision, self_collision
from fta.collision import pairs as checker_pairs
from fta.measures import collisions as collision_filter
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.workspace import WorkspaceStudy, occupancy
from fta.sampling import uniform


def _median(f: Callable[[], Any], repeat: int,
            clock: Callable[[], float] = time.perf_counter) -> float:
    times = []
    for _ in range(repeat):
        t = clock()
        f()
        times.append(clock() - t)
    return statistics.median(times)


def whole_pool(test: SelfCollision) -> Callable[[np.ndarray], np.ndarray]:
    """The check before the bounding spheres: every pair of the geometry, one pool."""
    pool = pin.GeometryPool(test.arm.model, test.geometry, 1)

    def check(theta: np.ndarray) -> np.ndarray:
        out = np.zeros(len(theta), bool)
        for s in range(0, len(theta), 4096):
            q = np.asfortranarray(test.arm.configuration(theta[s:s + 4096]).T)
            out[s:s + 4096] = pin.computeCollisionsInParallel(1, pool, q, True)
        return out
    return check


def _per_configuration(name: str, n: int, repeat: int) -> None:
    arm = fta.load(name)
    theta = uniform(arm.limits, n, seed=0)
    test = self_collision(arm, workers=1)
    geom = test.geometry
    data, gdata = arm.model.createData(), geom.createData()
    q = arm.configuration(theta)
    pool = whole_pool(test)
    test.in_collision(theta[:10])
    loop = _median(lambda: [pin.computeCollisions(arm.model, data, geom, gdata, x, True)
                            for x in q], repeat)
    tw = _median(lambda: pool(theta), repeat)
    tf = _median(lambda: test.in_collision(theta), repeat)
    fta.kinematics.positions(arm, theta)  # compiled before timing
    tp = _median(lambda: fta.kinematics.positions(arm, theta), repeat)
    hits = test.in_collision(theta)
    assert np.array_equal(hits, pool(theta))
    print(f"{name:6} {len(geom.collisionPairs):5d} {hits.mean():8.3f} {1e6 * loop / n:9.1f} "
          f"{1e6 * tw / n:10.1f} {1e6 * tf / n:9.1f} {1e6 * tp / n:9.2f}")


def _before(test: SelfCollision) -> Callable[[], None]:
    """Switch the studies to the check before this round; returns the undo."""
    pool = whole_pool(test)
    saved = (collision_filter.LockSideCache.in_collision, occupancy.checked_coords)

    def in_collision(self: Any, theta: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        return pool(theta if rows is None else theta[rows])

    def every(chain: Any, to_grid: Any, x: np.ndarray, occupied: Any, dims: Any) -> np.ndarray:
        return np.ascontiguousarray(to_grid(chain.positions(x)), dtype=np.float64)

    collision_filter.LockSideCache.in_collision = in_collision  # type: ignore[method-assign]
    occupancy.checked_coords = every

    def undo() -> None:
        collision_filter.LockSideCache.in_collision, occupancy.checked_coords = saved
    return undo


def _per_lock(nlocks: int, ws_samples: int, mp_samples: int) -> None:
    arm = fta.load("panda")
    test = self_collision(arm, workers=1)
    locks = np.linspace(-2.9, -0.2, nlocks)[:, None]
    rows = []
    for label, mode in (("off", "off"), ("self", test), ("self, before", test)):
        undo = _before(test) if label == "self, before" else None
        t = time.perf_counter()
        m = ManipulabilityStudy(arm, ["panda_joint4"], samples=mp_samples, collisions=mode,
                                workers=1)
        mloss = m.losses(locks)[0]
        tm = time.perf_counter() - t
        t = time.perf_counter()
        w = WorkspaceStudy(arm, ["panda_joint4"], samples=ws_samples, collisions=mode)
        wloss = w.losses(locks)[0]
        tw = time.perf_counter() - t
        if undo is not None:
            undo()
        rows.append((label, tm, tw, mloss, wloss))
        print(f"  {label:13} manipulability {tm:7.2f} s   workspace (incl. full arm) {tw:7.2f} s"
              f"   losses {np.round(mloss, 4)} {np.round(wloss, 4)}", flush=True)
    off = rows[0]
    for label, tm, tw, *_ in rows[1:]:
        print(f"  {label:13} / off: manipulability {tm / off[1]:6.1f}x, workspace "
              f"{tw / off[2]:6.1f}x")


def _table(joints: str, values: int, workers: int, samples: int | None) -> None:
    import tempfile  # lazy: only this part writes tables

    from fta.table import build_table

    arm = fta.load("panda")
    times = {}
    for mode in ("off", "self"):
        load = os.getloadavg()[0]
        t = time.perf_counter()
        with tempfile.TemporaryDirectory() as out:
            table = build_table(arm, joints=joints, values=values, collisions=mode, out=out,
                                workers=workers, progress=False, samples=samples)
            evaluations = sum(len(json.loads(p.read_text())["grid"]) for p in
                              Path(out, ".fta-checkpoint").glob("j*.json"))
            best = {j: {m: round(table.best(j, m)["loss"], 4) for m in table.measures}
                    for j in table.joints}
        times[mode] = time.perf_counter() - t
        print(f"  table {joints} x {values} values, samples {samples or 'default'}, collisions "
              f"{mode:4}: {times[mode]:8.1f} s wall (load {load:.1f} at start; {evaluations} "
              f"grid values); best losses {best}", flush=True)
    print(f"  ratio self / off: {times['self'] / times['off']:.1f}x")


def _loop(arm: Any, geom: Any, q: Any) -> Callable[[], Any]:
    """A plain Pinocchio loop over the configurations ``q`` (stop at the first collision)."""
    data, gdata = arm.model.createData(), geom.createData()
    return lambda: [pin.computeCollisions(arm.model, data, geom, gdata, x, True) for x in q]


def _models(n: int, repeat: int) -> None:
    """(4): Panda's ``urdf`` and ``primitive`` collision models on the same configurations."""
    arm = fta.load("panda")
    theta = uniform(arm.limits, n, seed=0)
    q = arm.configuration(theta)
    hits = {}
    for model in ("urdf", "primitive"):
        test = self_collision(arm, workers=1, model=model)
        geom = test.geometry
        test.in_collision(theta[:10])
        loop = _median(_loop(arm, geom, q), repeat)
        tf = _median(lambda t=test: t.in_collision(theta), repeat)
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


def descent_configurations(test: SelfCollision, n: int) -> np.ndarray:
    """``n`` of the configurations (seeded subset) that the boundary points' descents check
    (``distance.stop_at_exclusion``) in Panda's joint 4 workspace lock at -2.8 at 62,500
    samples: configurations near the collision boundary, most of them in collision."""
    seen: list[np.ndarray] = []
    check = checker_pairs.PairChecker.check

    def inside_descent() -> bool:
        frame = sys._getframe(2)
        while frame is not None and frame.f_code.co_name != "stop_at_exclusion":
            frame = frame.f_back  # type: ignore[assignment]
        return frame is not None

    def spy(self: Any, theta: np.ndarray, which: Any = None) -> np.ndarray:
        if inside_descent():
            seen.append(np.atleast_2d(theta).copy())
        return check(self, theta, which)
    checker_pairs.PairChecker.check = spy  # type: ignore[method-assign]
    try:
        WorkspaceStudy(test.arm, ["panda_joint4"], samples=62_500, collisions=test,
                       seed=0).result([-2.8])
    finally:
        checker_pairs.PairChecker.check = check  # type: ignore[method-assign]
    theta = np.concatenate(seen)
    return theta[np.random.default_rng(0).permutation(len(theta))[:n]]


def _cached_guess(checker: checker_pairs.PairChecker) -> None:
    """Pinocchio's own requests on every pool of ``checker``: GJK warm-started from the pool's
    last call (the check before the seventh round)."""
    for k in range(len(checker.pairs)):
        for data in checker._pool(k).getGeometryDatas():
            for request in data.collisionRequests:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", DeprecationWarning)
                    request.enable_cached_gjk_guess = True


def _checker(n: int, repeat: int, boundary: str | None) -> None:
    """(5): one check of one Panda configuration, by stage, at random and near-contact
    configurations."""
    arm = fta.load("panda")
    test = self_collision(arm, workers=1)
    pairs = test._checker.pairs
    random = uniform(arm.limits, n, seed=0)
    near = np.load(boundary) if boundary else descent_configurations(test, 4 * n)

    def fixed_order(self: Any, which: Any) -> list[int]:
        return list(range(len(which)))

    def stage(hulls: bool, order: bool, cached: bool = False) -> Callable[[np.ndarray], Any]:
        c = checker_pairs.PairChecker(arm, test.geometry, pairs, 1, hulls=hulls)
        if not order:
            c._order = fixed_order.__get__(c)  # type: ignore[method-assign]
        if cached:
            _cached_guess(c)

        def run(theta: np.ndarray) -> np.ndarray:
            return np.concatenate([c.check(theta[s:s + 4096])
                                   for s in range(0, len(theta), 4096)])
        return run
    stages = {"meshes, fixed order (before)": stage(False, False),
              "hulls, then meshes": stage(True, False),
              "hulls, most-colliding pairs first (fta)": stage(True, True),
              "meshes, Pinocchio's warm-started GJK": stage(False, False, True)}
    for label, theta in (("random", random), ("near contact", near)):
        answers = {k: f(theta) for k, f in stages.items()}  # also builds every pool
        times = {k: _median(lambda f=f, x=theta: f(x), repeat, time.process_time)
                 for k, f in stages.items()}
        want = answers["meshes, fixed order (before)"]
        print(f"{label} configurations: {len(theta)}, in collision {want.mean():.3f} "
              f"(load {os.getloadavg()[0]:.2f})")
        for k, t in times.items():
            differ = int((answers[k] != want).sum())
            print(f"  {k:42s} {1e6 * t / len(theta):7.1f} us CPU   answers differing {differ}")
            assert differ == 0 or "warm" in k, k


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--locks", type=int, default=3)
    parser.add_argument("--workspace-samples", type=int, default=250_000)
    parser.add_argument("--manipulability-samples", type=int, default=20_000)
    parser.add_argument("--skip-locks", action="store_true")
    parser.add_argument("--skip-configurations", action="store_true")
    parser.add_argument("--models", action="store_true",
                        help="also compare Panda's collision models (urdf, primitive)")
    parser.add_argument("--checker", action="store_true",
                        help="also time the stages of one Panda check (random, near contact)")
    parser.add_argument("--boundary", metavar="FILE.npy",
                        help="near-contact configurations for --checker (N x 7)")
    parser.add_argument("--table", metavar="J1,J2", help="also time a Panda table of these joints")
    parser.add_argument("--values", type=int, default=9)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--table-samples", type=int, default=None,
                        help="a fixed budget per lock (default: the table's tolerance)")
    args = parser.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'robot':6} {'pairs':>5} {'in coll.':>8} {'pin loop':>9} {'whole pool':>10} "
          f"{'fta':>9} {'positions':>9}   (us per configuration, 1 thread)")
    for name in () if args.skip_configurations else ("panda", "ur5"):
        _per_configuration(name, args.samples, args.repeat)
    if not args.skip_locks:
        print(f"Panda joint 4 at {args.locks} locks, {args.manipulability_samples} "
              f"manipulability and {args.workspace_samples} workspace samples:")
        _per_lock(args.locks, args.workspace_samples, args.manipulability_samples)
    if args.table:
        _table(args.table, args.values, args.workers, args.table_samples)
    if args.models:
        _models(args.samples, args.repeat)
    if args.checker:
        _checker(args.samples, args.repeat, args.boundary)
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
