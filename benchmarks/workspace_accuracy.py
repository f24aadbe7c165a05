"""Workspace loss at default settings: accuracy against closed forms and time per estimate.

    PYTHONPATH=. python benchmarks/workspace_accuracy.py [--battery | --reach]

``--battery``: the closed-form arms of tests/battery.py (every method) over three seeds.
``--reach``: its closed-form reachability losses (every method) over three seeds, with the
largest per-point distance error (in cells) of the locked and the full arm.

planar3r (Table 1) and a yaw + 3 pitch arm (ball / spherical shell) have closed forms, and so has
the same arm with its yaw limited to [-a, a] (sector method: two wedges of the ball or shell,
min(1, 4a / 2 pi) of its volume). Panda and UR5 have none, so only the error estimate and
the time are printed; for Panda the sector estimate (joint 1 turns 332 deg) is also compared
with the 48^3 voxel one it replaced and with an 8 M-sample, 1024-cell sector reference. Times
use whatever ``fta.kinematics.positions`` is (the Pinocchio loop until the compiled engine lands).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from arms import chord, write, yaw_pitch_urdf  # noqa: E402
from battery import cases, reach_cases  # noqa: E402

import fta  # noqa: E402
import fta.measures.workspace.methods as ws  # noqa: E402
from fta.measures.workspace import WorkspaceStudy  # noqa: E402

PI = f"{math.pi:.17g}"


def shell(ri: float, ro: float) -> float:
    return 4 / 3 * math.pi * (ro**3 - ri**3)


def row(name, joint, q, study, exact=None):
    t = time.perf_counter()
    r = study.result([q])
    dt = time.perf_counter() - t
    err = "" if exact is None else f"{r.loss - exact:+.5f}"
    print(f"{name:10s} {joint:14s} {q:+5.2f} {r.details['method']:9s} {r.loss:.5f} "
          f"{r.stderr:.5f} {err:>9s} {dt:7.2f}s")


def battery(seeds: tuple[int, ...] = (0, 1, 2)) -> None:
    """The closed-form battery of tests/battery.py over several seeds: error, stderr, z."""
    import numpy as np

    tmp = Path(tempfile.mkdtemp())
    z = []
    print(f"{'case':34s} {'seed':>4s} {'method':9s} {'error':>9s} {'stderr':>8s} {'z':>6s}")
    for k, case in enumerate(cases()):
        arm = fta.load(str(write(tmp, case.urdf, f"case{k}")))
        for seed in seeds:
            r = WorkspaceStudy(arm, list(case.lock), seed=seed).result(list(case.lock.values()))
            e = r.loss - case.loss
            z.append(e / r.stderr if r.details["method"] != "annulus" else 0.0)
            print(f"{case.name:34s} {seed:4d} {r.details['method']:9s} {e:+.6f} {r.stderr:.6f} "
                  f"{z[-1]:+6.2f}", flush=True)
    za = np.array(z)
    print(f"battery: {len(za)} estimates, rms z = {math.sqrt(float(np.mean(za**2))):.2f}, "
          f"max |z| = {float(np.abs(za).max()):.2f}")


def reach_battery(seeds: tuple[int, ...] = (0, 1, 2)) -> None:
    """The closed-form reachability losses of tests/battery.py at default settings over
    several seeds: loss error, stderr, z, and the largest distance errors (cells)."""
    import numpy as np

    from fta.measures.reachability import ReachabilityStudy

    tmp = Path(tempfile.mkdtemp())
    z, exact = [], 0
    print(f"{'case':26s} {'seed':>4s} {'method':9s} {'error':>10s} {'stderr':>9s} {'z':>6s} "
          f"{'locked':>8s} {'full':>8s} {'time':>6s}")
    for k, case in enumerate(reach_cases()):
        arm = fta.load(str(write(tmp, case.urdf, f"reach{k}")))
        for seed in seeds:
            t = time.perf_counter()
            study = ReachabilityStudy(arm, list(case.lock), case.points, task=case.task,
                                      seed=seed)
            r = study.result(list(case.lock.values()))
            dt = time.perf_counter() - t
            e = r.loss - case.loss
            cells = []
            for key, res, exact_d in (("distances", "resolution", case.locked),
                                      ("full_distances", "full_resolution", case.full)):
                h = r.details[res]
                d = np.array(r.details[key]) - exact_d(case.points)
                cells.append(float(np.abs(d).max() / h) if h > 0 else 0.0)
            if r.stderr > 1e-6:
                z.append(e / r.stderr)
            else:
                exact += 1
            print(f"{case.name:26s} {seed:4d} {r.details['method']:9s} {e:+.3e} "
                  f"{r.stderr:.2e} {e / r.stderr:+6.2f} {cells[0]:8.1e} {cells[1]:8.1e} "
                  f"{dt:5.1f}s", flush=True)
    za = np.array(z)
    print(f"reachability: {len(za) + exact} estimates, {exact} with stderr <= 1e-6; over the "
          f"others rms z = {math.sqrt(float(np.mean(za**2))):.2f}, "
          f"max |z| = {float(np.abs(za).max()):.2f}")


def main() -> None:
    if "--battery" in sys.argv:
        battery()
        return
    if "--reach" in sys.argv:
        reach_battery()
        return
    print(f"{'arm':10s} {'joint':14s} {'lock':>5s} {'method':9s} {'loss':7s} {'stderr':7s} "
          f"{'error':>9s} {'time':>8s}")
    arm = fta.load("planar3r")
    for j in ("joint1", "joint2"):
        s = WorkspaceStudy(arm, [j])
        for q in (0.0, 2.0):
            exact = 1 - (4 * 0.09 if j == "joint1" else 4 * chord(0.3, 0.3, q) * 0.3) / 0.81
            row("planar3r", j, q, s, exact)
    yp = fta.load(str(write(Path(tempfile.mkdtemp()), yaw_pitch_urdf([0.4, 0.3, 0.2]), "yp")))
    t = time.perf_counter()
    s = WorkspaceStudy(yp, ["p2"])
    print(f"  yawpitch full arm: {time.perf_counter() - t:.2f}s, V = {s.full.size.value:.5f} "
          f"+- {s.full.size.stderr:.5f} (exact {shell(0, 0.9):.5f})")
    for q in (0.0, 1.0, 2.0):
        l12 = chord(0.4, 0.3, q)
        row("yawpitch", "p2", q, s, 1 - shell(abs(l12 - 0.2), l12 + 0.2) / shell(0, 0.9))
    for a in (math.pi / 4, 1.0, 2.0):
        text = yaw_pitch_urdf([0.4, 0.3, 0.2]).replace(
            f'lower="-{PI}" upper="{PI}"', f'lower="{-a:.17g}" upper="{a:.17g}"', 1)
        yl = fta.load(str(write(Path(tempfile.mkdtemp()), text, "yl")))
        t = time.perf_counter()
        s = WorkspaceStudy(yl, ["p2"])
        V = shell(0, 0.9) * min(1.0, 4 * a / (2 * math.pi))
        print(f"  yaw in [-{a:.3f}, {a:.3f}] full arm: {time.perf_counter() - t:.2f}s, "
              f"V = {s.full.size.value:.5f} +- {s.full.size.stderr:.5f} (exact {V:.5f}, "
              f"{s.full.size.method})")
        for q in (0.0, 1.0, 2.0):
            l12 = chord(0.4, 0.3, q)
            row(f"yaw{a:.2f}", "p2", q, s, 1 - shell(abs(l12 - 0.2), l12 + 0.2) / shell(0, 0.9))
    panda_sector()
    for name, joints in (("panda", ("panda_joint2", "panda_joint4")),
                         ("ur5", ("shoulder_lift_joint", "elbow_joint"))):
        arm = fta.load(name)
        for j in joints:
            t = time.perf_counter()
            s = WorkspaceStudy(arm, [j])
            print(f"  {name} full arm: {time.perf_counter() - t:.2f}s, "
                  f"V = {s.full.size.value:.4f} +- {s.full.size.stderr:.4f} ({s.full.size.method})")
            lo, hi = arm.limits[arm.index(j)]
            row(name, j, 0.5 * (lo + hi), s)


def panda_sector() -> None:
    """Panda single failures: sector (default) vs voxel (the old method) vs a reference."""
    arm = fta.load("panda")
    print("  panda: sector (1 M) vs voxel 48^3 (1 M) vs sector reference (8 M samples, 1024 "
          "cells, seed 1); z = (sector - reference) / both stderrs")
    cases = [(j, -1.57 if j == "panda_joint4" else float(sum(arm.limits[arm.index(j)])) / 2)
             for j in arm.joint_names]
    for j, q in cases:
        out = {}
        for key, kw, arcs in (("sector", {}, ws.MAX_ARCS), ("voxel", {}, 0),
                              ("ref", {"samples": 8_000_000, "resolution": 1024, "seed": 1},
                               ws.MAX_ARCS)):
            saved, ws.MAX_ARCS = ws.MAX_ARCS, arcs
            try:
                t = time.perf_counter()
                study = WorkspaceStudy(arm, [j], **kw)
                t1 = time.perf_counter()
                r = study.result([q])
                out[key] = (r, time.perf_counter() - t1, t1 - t)
            finally:
                ws.MAX_ARCS = saved
        (rs, ts, _), (rv, tv, _), (rr, tr, _) = out["sector"], out["voxel"], out["ref"]
        z = (rs.loss - rr.loss) / math.hypot(rs.stderr, rr.stderr)
        print(f"panda      {j:14s} {q:+5.2f} {rs.details['method']:6s} {rs.loss:.5f} +- "
              f"{rs.stderr:.5f} ({ts:.2f}s) | {rv.details['method']} {rv.loss:.5f} +- "
              f"{rv.stderr:.5f} ({tv:.2f}s) | ref {rr.loss:.5f} +- {rr.stderr:.5f} ({tr:.1f}s)"
              f" z = {z:+.2f}")


if __name__ == "__main__":
    main()
