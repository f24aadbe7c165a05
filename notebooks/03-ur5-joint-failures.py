# %% [markdown]
# # UR5: a single failure already loses a spatial direction
#
# The UR5 has 6 revolute joints: exactly as many as a spatial task (3 translations, 3 rotations)
# needs. With one joint failed and locked, 5 joints remain for 6 task rows: the locked Jacobian
# $J_{I_p}$ (Eq. 9) is 6×5, so $\det(J_{I_p} J_{I_p}^T) = 0$ everywhere and Yoshikawa's
# manipulability (Eq. 10) is identically zero — the relative loss (Eq. 11) is 1 for every joint and
# every lock, which says nothing about which lock is better. Two meaningful questions instead:
#
# 1. **Translation task** (the 3 position rows): can the tool point still move in every direction,
#    and how well? The locked 3×5 Jacobian is generically full rank.
# 2. **Constrained index** (`index="constrained"`): in the spatial task, compare the product of the
#    locked arm's 5 nonzero singular values with the product of the full arm's 5 largest (the
#    paper's remedy when $w$ vanishes): how much of the remaining 5-D motion is kept.
#
# **Settings.** The committed outputs were produced at FULL settings (`FTA_QUICK` unset): 37 lock
# values per joint over its limits (the UR5's joints turn ±360°), 300 000 configurations per
# workspace measurement (meridian cross-sections: the workspace is a solid of revolution about the
# first active joint), 20 000 manipulability samples. `FTA_QUICK=1`: 3 values, 4 000 / 2 000
# samples.

# %%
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
arm = fta.load("ur5")
print(f"fta {fta.__version__}; QUICK={QUICK}: values {VALUES}, workspace samples {WS_SAMPLES}, "
      f"manipulability samples {M_SAMPLES}")
print(f"ee {arm.ee}; default task {arm.default_task} "
      "(a 6-joint arm: spatial would be rank deficient)")

# %% [markdown]
# ## The spatial Yoshikawa loss is identically 1
#
# `fta` detects the rank deficiency from the generic rank of the locked Jacobian and attaches a note
# to every result instead of silently printing 1.0 (the CLI prints it too). A `nan` is a lock at
# which the *full* arm is singular at every configuration, so the ratio $w_p/w$ is 0/0: the elbow
# straight or folded (0°, ±180°) and wrist 2 at a multiple of 180° (wrist 1 and wrist 3 aligned).
# The lock tables below show the same gaps.

# %%
rows = []
for j in arm.joint_names:
    study = fta.ManipulabilityStudy(arm, [j], task="spatial", samples=M_SAMPLES)
    lo, hi = arm.limits[arm.index(j)]
    locks = lo + (hi - lo) * np.array([0.0, 0.1, 0.3, 0.5, 0.7, 0.9])
    loss, err = study.losses(locks[:, None])
    rows.append({"joint": j, "rank of locked J (6 rows)": study.rank,
                 "locks (deg)": [plots.deg_text(v) for v in locks], "loss": loss.tolist()})
    assert np.nanmax(np.abs(loss - 1.0)) == 0.0 and "identically 1" in study.note
display(pd.DataFrame(rows).set_index("joint"))
print("note:", study.note)

# %% [markdown]
# ## Lock tables: workspace, translation manipulability, constrained spatial index

# %%
t0 = time.time()
ws = fta.build_table(arm, measures=["workspace"], task="translation", values=VALUES,
                     samples=WS_SAMPLES, out=OUT / "workspace", progress=False)
tr = fta.build_table(arm, measures=["manipulability"], task="translation", values=VALUES,
                     samples=M_SAMPLES, out=OUT / "translation", progress=False)
cs = fta.build_table(arm, measures=["manipulability"], task="spatial", index="constrained",
                     values=VALUES, samples=M_SAMPLES, out=OUT / "constrained", progress=False)
print(f"three tables in {time.time() - t0:.0f} s")
for table, name in ((ws, "workspace"), (tr, "translation"), (cs, "constrained")):
    (OUT / f"fig-{name}").mkdir(exist_ok=True)
    for path in plots.table_figures(table, OUT / f"fig-{name}"):
        display(Image(filename=str(path)))

# %% [markdown]
# How to read these: each curve is one failed joint over its lock angle (degrees), ±2 standard-error
# bands, best lock starred; a flat curve means the angle does not matter.
#
# - **Workspace** (Eq. 4; numbers from the full run): a failed **base joint (shoulder_pan)** leaves
#   the arm sweeping a single slab instead of the full ball around the base: 87% lost, whatever the
#   angle (flat). The **shoulder lift** is best locked near 0° (upper arm horizontal; 52% lost) and
#   the **elbow** straight (≈0°; 40% lost). The **wrist joints** cost almost nothing (0-2%): they
#   orient the tool more than they move it.
# - **Translation manipulability** (Eq. 11 on the position rows): every single failure keeps the
#   tool point mobile in 3-D (the locked Jacobian has rank 3), and the losses say how much of the
#   velocity ellipsoid's volume is lost.
#   The base joint (75%) and shoulder lift (68%) hurt most; a failed wrist 3 costs nothing (it
#   only spins the flange, which is on its axis).
# - **Constrained index**: how much of the 5-D motion the locked arm keeps, relative to the full
#   arm's best 5 directions. It is a different question from the translation one: a wrist failure
#   hurts orientation, which only the spatial index sees — wrist 2 (68%) and wrist 3 (58%) are
#   among the worst here although they cost (almost) nothing for positioning; the elbow, locked
#   straight, is the mildest (18%).
# - The elbow's translation optimum sits at the straight elbow, where the full arm itself is
#   singular: the ratio $w_p/w$ stays finite as both vanish, and the grid value at exactly 0° is
#   undefined (a gap in the curve), as is wrist 2 at multiples of 180° in the spatial index.

# %%
rows, estimates = [], []
for j in arm.joint_names:
    row = {"joint": j}
    for table, label in ((ws, "workspace"), (tr, "manip translation"), (cs, "constrained spatial")):
        m = table.measures[0]
        b = table.best(j, m)
        row[f"{label}: best (deg)"] = "any (flat)" if b["flat"] else plots.deg_text(b["value"])
        row[f"{label}: loss"] = b["loss"]
        estimates.append((b["loss"], b["stderr"]))
    rows.append(row)
best = pd.DataFrame(rows).set_index("joint")
display(best)
for col in ("workspace: loss", "manip translation: loss", "constrained spatial: loss"):
    order = best[col].sort_values(ascending=False)
    print(f"{col.split(':')[0]:20s} worst: {order.index[0]} ({order.iloc[0]:.3f}); mildest: "
          f"{order.index[-1]} ({order.iloc[-1]:.3f})")
# losses are unbiased estimates, never clipped: in [0, 1] within a few standard errors
assert all(-4 * e <= loss <= 1 + 4 * e for loss, e in estimates), estimates

# %% [markdown]
# ## Workspaces at the best locks
#
# Sections of the full workspace (grey) and of the locked ones (blue). The thin gap along the base
# axis in the full arm's section is real: the tool flange of a UR5 cannot come within about 2 cm of
# the base axis (the wrist offsets $d_4 = 0.109$ m and $d_6 = 0.082$ m do not cancel), which is
# why Universal Robots warn about the cylinder above and below the base. With the base joint locked
# the workspace is a slab swept by the planar shoulder-elbow-wrist chain; the section plane is moved
# to where that slab is ($y$ = const, labelled in the panel).

# %%
fig = plots.plot_workspaces(
    arm, [{"shoulder_pan_joint": 0.0},
          {"elbow_joint": ws.best("elbow_joint", "workspace")["value"]},
          {"shoulder_lift_joint": ws.best("shoulder_lift_joint", "workspace")["value"]}],
    samples=WS_SAMPLES)
show(fig, "ur5-best-workspaces.png")

# %% [markdown]
# **What it means for a UR5 that loses a joint.** It can no longer place its tool at an arbitrary
# pose: one of the 6 spatial directions is gone at every configuration, so tasks that need full
# pose control (screwing, inserting at an angle) are off the table whatever the lock. It can still
# *position* its tool anywhere in the (reduced) workspace, with the manipulability losses above,
# and the lock table says where to drive the failed joint first: for the shoulder lift and the elbow
# the choice matters a lot; for the base joint and the last wrist joint it does not.

# %% [markdown]
# ## Before any failure: relative manipulability per joint
#
# `fta.fault_tolerance` averages Roberts & Maciejewski's relative manipulability
# $\rho_i = w(J \text{ without column } i) / w(J)$ over the joint limits. With the spatial task
# the UR5 has no redundancy (6 joints, 6 rows): every $\rho_i$ is 0, no configuration tolerates
# a failure, and fta says so. With the translation task (3 rows) it has three joints to spare.

# %%
spatial = fta.fault_tolerance(arm, task="spatial", samples=2_000, seed=0)
print("spatial:", spatial.note)
assert all(t.rho_mean == 0 for t in spatial.joints) and "no redundancy" in spatial.note
tol = fta.fault_tolerance(arm, task="translation", samples=M_SAMPLES, seed=0)
display(pd.DataFrame([{"joint": t.joint, "rho mean": t.rho_mean, "± stderr": t.rho_stderr,
                       "rho 5th pct": t.rho_p05, "intolerant fraction": t.intolerant_fraction}
                      for t in tol.joints]).set_index("joint"))
print(f"translation: worst joint per configuration {tol.worst_mean:.4f} ± {tol.worst_stderr:.4f}")

# %% [markdown]
# ## Free-swinging failures: which best locks gravity can reach
#
# A joint without a brake swings until gravity brings it to rest; the healthy joints steer it by
# moving slowly (docs/gravity.md). The UR5's base joint is vertical: it feels no gravity torque
# and drifts. The translation table, computed again with `gravity=` into the same folder (its
# cells are reused), says per joint which best locks gravity can reach.

# %%
t0 = time.time()
REACH = 2_000 if QUICK else 20_000
trg = fta.build_table(arm, measures=["manipulability"], task="translation", values=VALUES,
                      samples=M_SAMPLES, out=OUT / "translation", progress=False,
                      gravity=(0, 0, -9.81), reach_samples=REACH)
rows = []
for j, entry in trg.summary["gravity"]["joints"].items():
    a, b = entry["manipulability"], trg.best(j, "manipulability")
    rows.append({"joint": j, "best lock (deg)": plots.deg_text(b["value"]), "loss": b["loss"],
                 "gravity reaches it": a["best_reachable"],
                 "best reachable (deg)": None if a["lock"] is None else plots.deg_text(a["lock"]),
                 "its loss": a["loss"], "note": a["note"]})
display(pd.DataFrame(rows).set_index("joint"))
print(f"reachable locks of {len(rows)} joints in {time.time() - t0:.0f} s")

# %% [markdown]
# (Full run.) Wrist 2 and wrist 3 drift too: fta finds no gravity torque on them in any sampled
# configuration, so in this URDF the masses they carry lie on their axes. The shoulder lift's best
# lock is out of gravity's reach; the best it can be brought to costs about one point more.

# %% [markdown]
# ## Self-collisions: the best locks the real arm can use
#
# Every number above counts configurations in which the arm passes through itself. With
# `collisions="self"` (`--collisions self` on the command line) a configuration in self-collision
# is left out of the averages, for the full and the locked arm alike; the pairs checked are those
# the UR5's SRDF does not disable (docs/collisions.md). Below, the best manipulability lock of the
# shoulder lift and the elbow (translation task) with and without that filter, on the same
# samples, with the share of the locked arm's configurations in collision at the best lock and the
# part of the loss due to collisions (the loss with the filter minus the loss without, same
# samples).

# %%
t0 = time.time()
rows = []
for j in ("shoulder_lift_joint", "elbow_joint"):
    limits = arm.limits[[arm.index(j)]]
    for mode in ("off", "self"):
        study = fta.ManipulabilityStudy(arm, [j], task="translation", samples=M_SAMPLES, seed=0,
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
# (Full run.) The UR5 collides far more often (14 % of uniform configurations, its long links
# fold onto each other, and its end box can sit wholly inside the upper arm or forearm). With the
# shoulder lift locked, 15 % of the configurations at its new best lock collide: the best lock
# moves from 360° to −40° and costs 5 points more (0.73 instead of 0.68), all of it due to
# collisions. The elbow keeps its best lock (0°) and its loss.
