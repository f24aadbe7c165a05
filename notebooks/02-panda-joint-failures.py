# %% [markdown]
# # Panda: every single-joint failure, and a pair
#
# The Franka Emika Panda has 7 revolute joints, one more than a spatial task needs, so with one
# joint failed and locked the arm keeps a square 6×6 Jacobian: Yoshikawa's manipulability
# (Eq. 8, 10) stays meaningful in the `spatial` task. For each joint we ask: how much workspace
# (Eq. 4) and manipulability (Eq. 11, averaged over the other joints, Eq. 3) is lost when it is
# stuck at each angle, and where it should be driven before being locked (Eq. 2)?
#
# **Settings.** The committed outputs were produced at FULL settings (`FTA_QUICK` unset): 37 lock
# values per joint (every ~9-10°, plus the best-lock search on a 73-point grid with refinement),
# workspace volumes from 300 000 configurations per lock (the Panda's first joint turns about a
# fixed axis, so a volume is measured on cross-sections about that axis with sub-cell boundary
# fractions: docs/workspace-methods.md), manipulability averaged over 20 000 samples
# (standard errors ≤ 0.003), pair heat maps on a 13×13 grid. `FTA_QUICK=1` (the test suite)
# uses 3 values, 4 000 / 2 000 samples and a 5×5 grid: same code, noisier numbers.
#
# The end effector is the default frame `panda_hand_tcp`; translation-only manipulability depends
# on that choice (the spatial one does not).

# %%
import math
import os
import tempfile
import time
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Image, display

import fta
from fta import plots

warnings.filterwarnings("ignore", message="IProgress not found")  # tqdm, no widgets needed

QUICK = os.environ.get("FTA_QUICK") == "1"
plt.rcParams["figure.dpi"] = plots.DPI
pd.set_option("display.float_format", "{:.4f}".format)
OUT = Path(tempfile.mkdtemp(prefix="fta-notebook-"))

def show(fig, name):
    """Save a figure as a modest PNG (the committed outputs stay small) and display it."""
    display(Image(filename=str(plots.save_png(fig, OUT / name))))

VALUES = 3 if QUICK else 37
WS_SAMPLES = 4_000 if QUICK else 300_000
M_SAMPLES = 2_000 if QUICK else 20_000
PAIR = 5 if QUICK else 13
arm = fta.load("panda")
print(f"fta {fta.__version__}; QUICK={QUICK}: values {VALUES}, workspace samples {WS_SAMPLES}, "
      f"manipulability samples {M_SAMPLES}, pair grid {PAIR}x{PAIR}")
print(f"ee {arm.ee}, default task {arm.default_task}")
pd.DataFrame([{"joint": j.name, "lower (deg)": math.degrees(j.lower),
               "upper (deg)": math.degrees(j.upper)}
              for j in arm.joints])

# %% [markdown]
# ## The lock tables
#
# `fta.build_table` computes, for every joint, each measure's loss and standard error on a grid of
# lock values and the refined best lock: the table a fault-recovery controller looks up ("joint k
# stuck at θ: how bad, and where should it be driven?"). Workspace and spatial manipulability in one
# table; translation manipulability (the 3 position rows only) in a second. The workspace is the
# 3-D set of end-effector positions, the same for both tasks.

# %%
t0 = time.time()
# workspace and manipulability want different sample counts: one table per measure and task
ws = fta.build_table(arm, measures=["workspace"], task="spatial", values=VALUES,
                     samples=WS_SAMPLES, out=OUT / "workspace", progress=False)
sp = fta.build_table(arm, measures=["manipulability"], task="spatial", values=VALUES,
                     samples=M_SAMPLES, out=OUT / "spatial", progress=False)
tr = fta.build_table(arm, measures=["manipulability"], task="translation", values=VALUES,
                     samples=M_SAMPLES, out=OUT / "translation", progress=False)
print(f"three tables in {time.time() - t0:.0f} s:", ws, sp, tr, sep="\n")

# %% [markdown]
# ## Loss curves per joint
#
# One line per failed joint over its lock range (degrees), ±2 standard-error bands, the best lock
# starred. Read a curve as "if this joint fails at this angle, this fraction is lost". A flat
# curve means the lock angle does not matter (joint 1 for the workspace: it only turns the workspace
# about the base axis, up to the joint-limit gap behind the robot).

# %%
for table, name in ((ws, "workspace"), (sp, "spatial"), (tr, "translation")):
    (OUT / f"fig-{name}").mkdir(exist_ok=True)
    for path in plots.table_figures(table, OUT / f"fig-{name}"):
        display(Image(filename=str(path)))

# %% [markdown]
# ## Best lock per joint, and which failures hurt most
#
# The best lock is refined beyond the grid (`fta best` gives the same); `optima` lists ties and
# symmetric optima (a loss that depends on a lock through $\cos q$ has two). A joint whose best
# loss is large is a failure that hurts whatever is done about it.

# %%
rows, estimates = [], []
for j in arm.joint_names:
    row = {"joint": j}
    for table, m, label in ((ws, "workspace", "workspace"), (sp, "manipulability", "manip spatial"),
                            (tr, "manipulability", "manip translation")):
        b = table.best(j, m)
        row[f"{label}: best (deg)"] = "any (flat)" if b["flat"] else plots.deg_text(b["value"])
        row[f"{label}: loss"] = b["loss"]
        estimates.append((b["loss"], b["stderr"]))
    rows.append(row)
best = pd.DataFrame(rows).set_index("joint")
display(best)
for col in ("workspace: loss", "manip spatial: loss", "manip translation: loss"):
    order = best[col].sort_values(ascending=False)
    print(f"{col.split(':')[0]:18s} worst failures: "
          + ", ".join(f"{j} ({v:.3f})" for j, v in order.head(3).items())
          + f"; mildest: {order.index[-1]} ({order.iloc[-1]:.3f})")
# losses are unbiased estimates, never clipped: in [0, 1] within a few standard errors
assert all(-4 * e <= loss <= 1 + 4 * e for loss, e in estimates), estimates

# %% [markdown]
# How to read it (numbers from the full run; the quick run is noisier):
#
# - **Workspace.** The **elbow (joint 4)** is the failure that costs the most workspace even at its
#   best lock (about 22% lost, locked near −47°): the elbow sets the distance from shoulder to
#   wrist, and no other joint can change it. The **base (joint 1)** costs a constant ~18% at any
#   angle (the other joints cannot sweep the arm around the base over the full 332°). The
#   **shoulder (joint 2)** is best locked near ±90° (~10% lost) and **joint 6** near 173° (~5%).
#   Joints **3, 5 and 7** cost nothing at their best lock: the 7th degree of freedom makes up for
#   them (joint 3 only when it is locked near 0°; at ±90° it costs ~25%).
# - **Spatial manipulability.** Every single failure costs 50-76% of Yoshikawa's index: the Panda
#   loses its redundancy, and the remaining 6×6 Jacobian is much closer to singular on average.
#   Joints 6 and 2 hurt most. The elbow's curve has a narrow dip at about −26° (loss 0.70 against
#   0.83-0.89 two degrees either side; checked on a 2° grid), narrower than the table's grid, so
#   its star sits below the drawn curve: the best-lock search (73 points, then refinement) found it.
# - **Translation manipulability** (the tool point's velocity ellipsoid only) loses much less:
#   the shoulder (joint 2, ~42%) and the base (joint 1, ~36%) hurt most; the wrist joints 5 and 7
#   cost almost nothing for positioning (joint 7 only turns the hand about the flange axis, which
#   barely moves the TCP).
#
# ## Workspaces at the best locks
#
# Grey: the full arm; blue: the arm with the most harmful failures locked at their best angles.
# Top: the vertical section through the base (plane $y = 0$); bottom: top view, darker where the
# workspace is thicker, drawn on a grid of 140 cells along the longest side.

# %%
fig = plots.plot_workspaces(arm, [{"panda_joint4": ws.best("panda_joint4", "workspace")["value"]},
                                  {"panda_joint2": ws.best("panda_joint2", "workspace")["value"]},
                                  {"panda_joint6": ws.best("panda_joint6", "workspace")["value"]}],
                            samples=WS_SAMPLES)
show(fig, "panda-best-workspaces.png")

# %% [markdown]
# ## Two joints failed: shoulder (2) and elbow (4)
#
# With two passive joints the loss is a function of both lock angles. The heat maps show it on a
# coarse grid (dark = little lost); the star is the best pair from `fta.best_lock` over both
# joints (grid, then Nelder-Mead). Workspace first, then spatial manipulability — with two joints
# locked the Panda has only 5 active joints for 6 task rows, so its spatial Yoshikawa index is
# identically zero (loss 1, `fta` says so) and the translation task is used instead.

# %%
pair = ["panda_joint2", "panda_joint4"]
lim = arm.limits[[arm.index(j) for j in pair]]
va, vb = (np.linspace(lo, hi, PAIR) for lo, hi in lim)
locks = np.array([(a, b) for a in va for b in vb])
t0 = time.time()
for study, measure in ((fta.WorkspaceStudy(arm, pair, samples=WS_SAMPLES // 3), "workspace"),
                       (fta.ManipulabilityStudy(arm, pair, task="translation", samples=M_SAMPLES),
                        "manipulability")):
    loss, _ = study.losses(locks)
    i = int(np.nanargmin(loss))
    fig = plots.plot_heatmap(va, vb, loss.reshape(PAIR, PAIR), joint_a=pair[0], joint_b=pair[1],
                             measure=measure, robot=f"panda, task {study.task}",
                             best=tuple(locks[i]))
    show(fig, f"pair-{measure}.png")
    print(f"{measure}: best of the grid at {plots.deg_text(locks[i][0])}, "
          f"{plots.deg_text(locks[i][1])} deg, loss {loss[i]:.3f}")
note = fta.ManipulabilityStudy(arm, pair, task="spatial", samples=200).note
print("spatial task with two joints locked:", note)
assert note and "identically 1" in note
print(f"pair heat maps in {time.time() - t0:.0f} s")

# %% [markdown]
# Shoulder and elbow together (full run): the workspace loss is lowest with the shoulder near
# ±84° and the elbow near −76° (about 24% lost, hardly more than the elbow alone: the remaining
# joints 1, 3, 5, 6, 7 still reach most of the volume), and highest with the shoulder upright (0°),
# where the arm can no longer lean. Translation manipulability (about 72% lost at best) prefers the
# shoulder at the other extreme (about −84°) and a more bent elbow (about −104°). The heat maps are
# a coarse grid; `fta table --pairs` or `fta best --passive panda_joint2 --passive panda_joint4`
# refine the optimum.

# %% [markdown]
# ## Before any failure: which joint's failure costs most, locally
#
# The fault-tolerance literature asks the question before a failure: at a configuration, how much
# manipulability survives if joint $i$ fails there? Roberts & Maciejewski's relative
# manipulability $\rho_i = w(J \text{ without column } i) / w(J)$ answers it locally, and
# $\sum_i \rho_i^2 = n - m$ = 1 for the Panda's spatial task. `fta.fault_tolerance` averages
# $\rho_i$ over the joint limits (the same Eq. 3-style average as the manipulability loss, whose
# $1 - \text{mean}$ is close but not equal: that loss is a ratio of means), with the fraction of
# configurations where $\rho_i < 0.05$ (locally intolerant of that failure) and the worst joint.

# %%
t0 = time.time()
tol = fta.fault_tolerance(arm, task="spatial", samples=M_SAMPLES, seed=0)
rho = pd.DataFrame([{"joint": t.joint, "rho mean": t.rho_mean, "± stderr": t.rho_stderr,
                     "rho 5th pct": t.rho_p05, "intolerant fraction": t.intolerant_fraction,
                     "manip. loss at best lock": sp.best(t.joint, "manipulability")["loss"]}
                    for t in tol.joints]).set_index("joint")
display(rho)
print(f"worst joint per configuration, min_i rho_i: {tol.worst_mean:.4f} ± {tol.worst_stderr:.4f}; "
      f"Maciejewski's worst singular value {tol.sigma_worst_mean:.4f} ± "
      f"{tol.sigma_worst_stderr:.4f} ({tol.samples} configurations, {time.time() - t0:.1f} s)")
# sum_i rho_i^2 = n - m = 1 per configuration, so the means of rho_i^2 add up to 1: the mean of
# rho_i is at most sqrt(mean rho_i^2), and the squares of the means add up to at most 1
assert (rho["rho mean"] ** 2).sum() <= 1 + 1e-9

# %% [markdown]
# The two numbers answer different questions. $\rho_i$ is the share of manipulability kept at the
# configuration where joint $i$ fails; the table's loss is what is lost after the joint has been
# driven to its best lock. Joint 4 (the elbow) has by far the smallest mean $\rho_i$ (about 0.06:
# in half the configurations the arm is locally intolerant of its failure), yet locked at its best
# angle it costs no more than the others (full run: 0.70). Joints 6 and 2 are weak on both counts.
#
# ## Free-swinging failures: which best locks gravity can reach
#
# A joint that loses torque without a brake swings until gravity brings it to rest. The healthy
# joints can steer it there by moving slowly, but only to the angles where its gravity torque
# vanishes with positive stiffness (`fta settle`, docs/gravity.md). The spatial manipulability
# table is computed again with `gravity=` into the same folder (its cells are reused): its
# `summary.json` then says, per joint, whether the best lock is one gravity can reach, and the
# best reachable one. Joint 1 turns about a vertical axis: no gravity torque, it drifts.

# %%
t0 = time.time()
REACH = 2_000 if QUICK else 20_000
spg = fta.build_table(arm, measures=["manipulability"], task="spatial", values=VALUES,
                      samples=M_SAMPLES, out=OUT / "spatial", progress=False,
                      gravity=(0, 0, -9.81), reach_samples=REACH)
rows = []
for j, entry in spg.summary["gravity"]["joints"].items():
    a, b = entry["manipulability"], spg.best(j, "manipulability")
    rows.append({"joint": j, "best lock (deg)": plots.deg_text(b["value"]), "loss": b["loss"],
                 "gravity reaches it": a["best_reachable"],
                 "best reachable (deg)": None if a["lock"] is None else plots.deg_text(a["lock"]),
                 "its loss": a["loss"], "note": a["note"]})
display(pd.DataFrame(rows).set_index("joint"))
print(f"reachable locks of {len(rows)} joints in {time.time() - t0:.0f} s")

# %% [markdown]
# ## Self-collisions: the best locks the real arm can use
#
# Every number above counts configurations in which the arm passes through itself. With
# `collisions="self"` (`--collisions self` on the command line) a configuration in self-collision
# is left out of the averages, for the full and the locked arm alike; the pairs checked are those
# the Panda's SRDF does not disable (docs/collisions.md). Below, the best manipulability lock of
# the shoulder (2), the elbow (4) and the wrist (6) with and without that filter, on the same
# samples, with the share of the locked arm's configurations in collision at the best lock and the
# part of the loss due to collisions (the loss with the filter minus the loss without, same
# samples).

# %%
t0 = time.time()
rows = []
for j in ("panda_joint2", "panda_joint4", "panda_joint6"):
    limits = arm.limits[[arm.index(j)]]
    for mode in ("off", "self"):
        study = fta.ManipulabilityStudy(arm, [j], task="spatial", samples=M_SAMPLES, seed=0,
                                        collisions=mode)
        b = fta.best_lock(study.losses, limits, points=VALUES)
        r = study.result(list(b.lock))
        rows.append({"joint": j, "collisions": mode, "best lock (deg)": plots.deg_text(b.lock[0]),
                     "loss": b.loss, "± stderr": b.stderr,
                     "in collision at it": r.details.get("collision_fraction"),
                     "loss part due to collisions": r.details.get("collision_part")})
        if mode == "self":
            assert 0 <= r.details["collision_fraction"] <= 1
            full_share = r.details["full_collision_fraction"]
display(pd.DataFrame(rows).set_index(["joint", "collisions"]))
print(f"full arm in self-collision in {100 * full_share:.1f}% of uniform configurations; "
      f"{len(rows)} best locks in {time.time() - t0:.0f} s")

# %% [markdown]
# (Full run.) The Panda's SRDF leaves few pairs to check and only 4 % of uniform configurations
# collide, so the filter changes little: the elbow (joint 4) at its best lock never collides and
# keeps its loss; the shoulder's best lock moves to its mirror optimum (+95° instead of −90°, a
# loss within 0.003 of the other); the wrist (6) moves by 6° and loses 0.005 more, the part due to
# configurations where the hand folds onto the forearm.
