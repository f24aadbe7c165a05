"""Workspace loss at default settings: accuracy against closed forms and time per estimate.

    PYTHONPATH=. python benchmarks/workspace_accuracy.py

planar3r (Table 1) and a yaw + 3 pitch arm (ball / spherical shell) have closed forms; Panda and
UR5 have none, so only the error estimate and the time are printed. Times use whatever
``fta.kinematics.positions`` is (the Pinocchio loop until the compiled engine lands).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from arms import chord, write, yaw_pitch_urdf  # noqa: E402

import fta  # noqa: E402
from fta.measures.workspace import WorkspaceStudy  # noqa: E402


def shell(ri: float, ro: float) -> float:
    return 4 / 3 * math.pi * (ro**3 - ri**3)


def row(name, joint, q, study, exact=None):
    t = time.perf_counter()
    r = study.result([q])
    dt = time.perf_counter() - t
    err = "" if exact is None else f"{r.loss - exact:+.5f}"
    print(f"{name:10s} {joint:14s} {q:+5.2f} {r.details['method']:9s} {r.loss:.5f} "
          f"{r.stderr:.5f} {err:>9s} {dt:7.2f}s")


def main() -> None:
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


if __name__ == "__main__":
    main()
