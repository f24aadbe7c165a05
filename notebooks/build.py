"""Write the study notebooks (``python notebooks/build.py``), then execute them at full settings.

    python notebooks/build.py            # write the .ipynb files (no outputs)
    python notebooks/build.py --execute  # and execute them in place at FULL settings (commit these)

The notebooks read ``FTA_QUICK=1`` to shrink sample counts and grids (the test suite runs them
so); the committed outputs come from a full run, as each notebook's first cell says.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

SETUP = '''\
import math, os, tempfile, time
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Image, display

import warnings
warnings.filterwarnings("ignore", message="IProgress not found")  # tqdm, no widgets needed

import fta
from fta import plots

QUICK = os.environ.get("FTA_QUICK") == "1"
plt.rcParams["figure.dpi"] = plots.DPI
pd.set_option("display.float_format", "{:.4f}".format)
OUT = Path(tempfile.mkdtemp(prefix="fta-notebook-"))

def show(fig, name):
    """Save a figure as a modest PNG (the committed outputs stay small) and display it."""
    display(Image(filename=str(plots.save_png(fig, OUT / name))))
'''


def md(text: str):
    return new_markdown_cell(text.strip())


def code(text: str):
    return new_code_cell(text.strip())


# --------------------------------------------------------------------------- 01


def paper_examples():
    cells = [
        md(r"""
# The paper's examples on `planar3r`

Bergerman & Xu, *Dexterity of underactuated manipulators*, study a 3-link planar arm
(links $l_1 = l_2 = l_3 = 0.3$ m, joints about $z$, limits $[-\pi, \pi]$) with one joint failed and
locked (*passive*). This notebook reproduces every example with `fta`'s public API and puts each
number next to the paper's and to the closed form.

**Settings.** The committed outputs were produced at FULL settings (`FTA_QUICK` unset): manipulability
averaged over 200 000 samples of the active joints, 73 lock values per joint (every 5°), workspace
areas exact (the *annulus* method, see below). With `FTA_QUICK=1` (what the test suite uses) the
counts shrink (2 000 samples, 13 lock values, which is also the best-lock search's grid) and the numbers move within their standard errors;
the `assert` cells check the paper's values at either setting.
"""),
        code(SETUP + '''
M_SAMPLES = 2_000 if QUICK else 200_000
VALUES = 13 if QUICK else 73
arm = fta.load("planar3r")
print(f"fta {fta.__version__}; QUICK={QUICK}: manipulability samples {M_SAMPLES}, "
      f"lock values per joint {VALUES}")
print("joints:", arm.joint_names, "| default task:", arm.default_task)
l1 = l2 = l3 = 0.3
grid = np.linspace(-math.pi, math.pi, VALUES)
'''),
        md(r"""
## Example 1 / Table 1: workspace loss (Eq. 4)

With one joint locked the arm is a 2-link arm whose workspace is an annulus with radii $R_i$,
$R_o$ (Table 1): area $V_p = 4\pi l_{12} l_3$ (joint 2 passive), $4\pi l_1 l_{23}$ (joint 3),
$4\pi l_2 l_3$ (joint 1), against $V = \pi (l_1+l_2+l_3)^2 = 0.81\pi$ m² for the full arm, so the
relative loss $\tilde V_p = 1 - V_p/V$ (Eq. 4) has a closed form. `fta.WorkspaceStudy` measures the
area without knowing that: when the first active joint turns a full circle the workspace is a
figure of revolution, and its two extreme radii are found by sampling plus local optimization
(method `annulus`, exact to the optimizer's tolerance).
"""),
        code('''
def closed_form(joint, q):
    """Table 1: relative workspace loss 1 - V_p / V of planar3r with `joint` locked at q."""
    if joint == "joint1":
        return 1 - 4 * l2 * l3 / 0.81 + 0 * q
    l = np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * np.cos(q))  # l12 (joint 2) or l23 (joint 3)
    return 1 - 4 * l * 0.3 / 0.81

studies = {j: fta.WorkspaceStudy(arm, [j]) for j in arm.joint_names}
print(f"full arm area: fta {studies['joint1'].full.size.value:.6f} m^2, "
      f"closed form 0.81 pi = {0.81 * math.pi:.6f} m^2 (method {studies['joint1'].full.size.method})")
rows = []
for j, study in studies.items():
    for deg in (0, 60, 120, 150):
        q = math.radians(deg)
        loss, err = study.losses(np.array([[q]]))
        rows.append({"passive": j, "lock (deg)": deg, "fta loss": loss[0],
                     "closed form": float(closed_form(j, q)), "|diff|": abs(loss[0] - closed_form(j, q))})
table1 = pd.DataFrame(rows)
assert table1["|diff|"].max() < 0.005, table1
table1
'''),
        md(r"""
## Figure 2: workspace loss against the lock angle, all three joints

Each curve is the loss of one passive joint over its lock angle; the band is ±2 standard errors
(invisible here: the annulus method is exact) and the star the best lock from `fta.best_lock`
(Eq. 5: grid search, then local refinement). Joints 2 and 3 give the same curve for equal links
($l_{12}$ and $l_{23}$ have the same form), so the legend says so; joint 1's curve is flat: the
lock only rotates the annulus.
"""),
        code('''
curves, best_ws = [], {}
for j, study in studies.items():
    # the search's own grid is the curve (VALUES points), then local refinement
    b = fta.best_lock(study.losses, arm.limits[[arm.index(j)]], points=VALUES)
    best_ws[j] = b
    curves.append(plots.Curve(j, b.grid[:, 0], b.curve, b.curve_stderr, best=(b.lock[0], b.loss), flat=b.flat))
fig = plots.plot_curves(curves, "workspace", robot="planar3r", task="planar")
ax = fig.axes[0]
ax.plot(np.degrees(grid), closed_form("joint2", grid), "k:", lw=1, label="closed form (joints 2, 3)")
ax.legend(fontsize=8)
show(fig, "figure2.png")
for j, b in best_ws.items():
    print(f"{j}: best lock {plots.deg_text(b.lock[0])} deg, loss {b.loss:.4f}" + (" (flat: any lock)" if b.flat else ""))
assert best_ws["joint1"].flat and abs(best_ws["joint1"].loss - (1 - 0.36 / 0.81)) < 0.005
for j in ("joint2", "joint3"):
    assert abs(best_ws[j].lock[0]) < math.radians(1) and abs(best_ws[j].loss - 1 / 9) < 0.005
'''),
        md(r"""
The paper reads its Figure 2 as an optimum of "about 12%"; the closed form is
$1 - 0.72/0.81 = 1/9 = 11.1\%$, which `fta` reproduces: the paper's figure was read coarsely.
The loss reaches 1 as the lock approaches $\pi$, where the arm folds back on itself.

## Figure 3: the workspace with joint 2 locked at a few angles

Grey: the full arm's disc of radius 0.9 m; blue: the locked arm's annulus. At $q_2 = \pi$ links 1
and 2 fold onto each other and the end effector can only trace a circle of radius $l_3$ about the
base: the workspace collapses to a curve of zero area (drawn in red), loss 1.
"""),
        code('''
locks = [0.0, 2 * math.pi / 3, 5 * math.pi / 6, math.pi]
fig = plots.plot_workspaces(arm, [{"joint2": q} for q in locks])
show(fig, "figure3.png")
'''),
        md(r"""
## Example 2, Figure 4: reachability of four task points with joint 1 passive (Eq. 6-7)

The task points $X = \{(-0.3, 0.3), (-0.3, 0.6), (-0.6, 0.3), (-0.6, 0.6)\}$ must all be inside
the locked workspace; the reachability $d = \sum_i \lVert X_i - B_i \rVert$ (Eq. 6) sums their
distances to the workspace boundary, and the loss is $1 - d_p/d$ (Eq. 7). A lock where some point
is outside is *infeasible* (no loss is drawn there); `fta.feasible_intervals` finds where every
point is reachable, by bisection of the feasibility changes.

Closed form: with joint 1 locked at $q_1$ the workspace is the disc of radius $l_2 + l_3 = 0.6$
about the elbow $l_1(\cos q_1, \sin q_1)$ (inner radius $|l_2 - l_3| = 0$ is a zero-area hole,
not a boundary), so each point's distance to the boundary is $0.6 - \lVert X_i - p_1 \rVert$.
"""),
        code('''
X = np.array([[-0.3, 0.3], [-0.3, 0.6], [-0.6, 0.3], [-0.6, 0.6]])
reach = fta.ReachabilityStudy(arm, ["joint1"], X)
feasible = fta.feasible_intervals(reach)
# the feasible interval is 56 deg wide: the search keeps its fine default grid (73 points)
best_r = fta.best_lock(reach.losses, arm.limits[[0]])
loss, err = reach.losses(grid[:, None])

def reach_closed_form(q):
    """Eq. 7 in closed form at locks q (N,): NaN where a point is outside the locked disc."""
    p1 = l1 * np.stack([np.cos(q), np.sin(q)], -1)  # the elbow, (N, 2)
    dist = 0.6 - np.linalg.norm(X[None] - p1[:, None], axis=2)  # (N, 4) to the boundary
    d_full = (0.9 - np.linalg.norm(X, axis=1)).sum()
    return np.where((dist >= 0).all(1), 1 - dist.sum(1) / d_full, np.nan)

fine = np.linspace(-math.pi, math.pi, 400_001)  # 0.0009 deg steps
exact = reach_closed_form(fine)
fig = plots.plot_curves([plots.Curve("joint1", grid, loss, err, best=(best_r.lock[0], best_r.loss))],
                        "reachability", robot="planar3r", task="planar")
ax = fig.axes[0]
ax.plot(np.degrees(fine), exact, "k:", lw=1, label="closed form")
for lo, hi in feasible:
    ax.axvspan(math.degrees(lo), math.degrees(hi), color="tab:green", alpha=0.12,
               label=f"feasible: [{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg")
ax.set_xlim(-180, 180)
ax.text(-60, 0.5, "infeasible locks:\\na task point is outside\\nthe locked workspace", ha="center",
        fontsize=8, color="0.3")
ax.legend(fontsize=8, loc="upper left")
show(fig, "figure4.png")
ok = ~np.isnan(exact)
print("feasible locks (deg):", [[round(math.degrees(a), 1), round(math.degrees(b), 1)] for a, b in feasible])
print(f"closed form: feasible [{math.degrees(fine[ok][0]):.1f}, {math.degrees(fine[ok][-1]):.1f}] deg, "
      f"best {math.degrees(fine[np.nanargmin(exact)]):.1f} deg, loss {np.nanmin(exact):.4f}")
print(f"fta best lock {math.degrees(best_r.lock[0]):.2f} deg, loss {best_r.loss:.4f} +- {best_r.stderr:.1g}")
assert len(feasible) == 1
assert abs(math.degrees(feasible[0][0]) - 107.1) < 0.3 and abs(math.degrees(feasible[0][1]) - 162.9) < 0.3
assert abs(math.degrees(best_r.lock[0]) - 135) < 0.5 and abs(best_r.loss - 0.0545) < 0.002
'''),
        md(r"""
The paper reads the feasible set off its Figure 4 as "[−105°, 165°]" (the sign is a typo: the
points lie in the second quadrant, so the elbow must point there too); the closed form and `fta`
give [107.1°, 162.9°]. The optimum is at 135° (the lock that points the elbow at the centre of the
four points, by symmetry) with loss 0.0545, the paper's "about 6%".

## Figure 5: the optimal workspace and the task points
"""),
        code('''
fig = plots.plot_workspaces(arm, [{"joint1": best_r.lock[0]}, {"joint1": math.radians(60)}],
                            points=X, suptitle="planar3r, joint 1 passive: the optimal lock (135°) "
                            "reaches all four points; 60° does not")
show(fig, "figure5.png")
'''),
        md(r"""
## Example 3, Figure 6: averaged manipulability loss (Eq. 3, 8-11)

Yoshikawa's manipulability $w = \sqrt{\det J J^T}$ (Eq. 8) of the locked arm uses the Jacobian
with the passive columns deleted (Eq. 9-10); its relative loss $1 - w_p/w$ (Eq. 11) depends on the
active joints too, so it is averaged over them uniformly within their limits (Eq. 3), with the
same samples for every lock value (common random numbers: smooth curves). The band is ±2 standard
errors of that Monte-Carlo mean.

Closed form for comparison: the planar Jacobian's $2\times2$ minors are
$m_{ab} = (p_e - p_{a-1}) \times (p_e - p_{b-1})$, so $w^2 = m_{12}^2 + m_{13}^2 + m_{23}^2$ and,
with joint $p$ locked, $w_p = |m_{ab}|$ for the other two; the average is a 1-D integral over the
one active angle that matters ($q_1$ only rotates the arm), computed below by quadrature.
"""),
        code('''
mstudies = {j: fta.ManipulabilityStudy(arm, [j], samples=M_SAMPLES) for j in arm.joint_names}
curves, best_m = [], {}
for j, study in mstudies.items():
    b = fta.best_lock(study.losses, arm.limits[[arm.index(j)]], points=VALUES)
    best_m[j] = b
    curves.append(plots.Curve(j, b.grid[:, 0], b.curve, b.curve_stderr, best=(b.lock[0], b.loss), flat=b.flat))

def minors(q2, q3):
    """The three 2x2 minors of planar3r's Jacobian at q1 = 0 (cross products of ee offsets)."""
    p1 = np.stack([l1 + 0 * q2, 0 * q2], -1)
    p2 = p1 + l2 * np.stack([np.cos(q2), np.sin(q2)], -1)
    pe = p2 + l3 * np.stack([np.cos(q2 + q3), np.sin(q2 + q3)], -1)
    r = [pe, pe - p1, pe - p2]
    cross = lambda a, b: a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return cross(r[0], r[1]), cross(r[0], r[2]), cross(r[1], r[2])

def manip_closed_form(joint, q, n=20000):
    t = -math.pi + 2 * math.pi * (np.arange(n) + 0.5) / n  # even n: midpoints skip t = 0
    m12, m13, m23 = minors(q + 0 * t, t) if joint == "joint2" else minors(t, q + 0 * t)
    w = np.sqrt(m12**2 + m13**2 + m23**2)
    wp = np.abs(m13 if joint == "joint2" else m12)
    return float(np.mean(1 - wp / w))

exact_j2, exact_j3 = manip_closed_form("joint2", 0.0), manip_closed_form("joint3", 0.0)
fig = plots.plot_curves(curves, "manipulability", robot="planar3r", task="planar")
ax = fig.axes[0]
sub = grid[1:-1:2]
ax.plot(np.degrees(sub), [manip_closed_form("joint2", q, 4000) for q in sub], "k.", ms=3, label="closed form, joint 2")
ax.plot(np.degrees(sub), [manip_closed_form("joint3", q, 4000) for q in sub], "kx", ms=3, label="closed form, joint 3")
ax.legend(fontsize=8)
show(fig, "figure6.png")
for j, b in best_m.items():
    print(f"{j}: best lock {plots.deg_text(b.lock[0])} deg, loss {b.loss:.4f} +- {b.stderr:.1g}" + (" (flat: any lock)" if b.flat else ""))
print(f"closed form at 0: joint 2 {exact_j2:.4f} (1 - 2/sqrt 6 = {1 - 2 / math.sqrt(6):.4f}), joint 3 {exact_j3:.4f}")
assert best_m["joint1"].flat
for j, target in (("joint2", 1 - 2 / math.sqrt(6)), ("joint3", 0.1056)):
    b = best_m[j]
    assert abs(b.lock[0]) < math.radians(3), (j, b.lock)
    assert abs(b.loss - target) < max(4 * b.stderr, 0.003), (j, b.loss, target)
assert abs(exact_j2 - (1 - 2 / math.sqrt(6))) < 1e-4 and abs(exact_j3 - 0.1056) < 1e-4
'''),
        md(r"""
Joint 1's manipulability loss is constant: rotating the whole arm does not change $w$ or $w_p$
(Eq. 8, 10 depend on $q_2, q_3$ only), so any lock is as good and `best_lock` reports the curve as
flat. Joints 2 and 3 are best locked at 0 (the arm stretched), with losses 18.4% and 10.6%,
the paper's "about 19%" and "about 11%". With joint 2 locked at 0 all three minors are
proportional to $\sin q_3$, so $w_2/w = (l_1+l_2)/\sqrt{l_1^2+(l_1+l_2)^2+l_2^2} = 2/\sqrt 6$ at
every configuration: the loss $1 - 2/\sqrt 6$ is exact and its standard error ~0.

## Summary: every number against the paper and the closed form
"""),
        code('''
b_r = best_r
summary = pd.DataFrame([
    ("full workspace area (m^2)", "0.81 pi", 0.81 * math.pi, studies["joint1"].full.size.value),
    ("ws loss, joint 1 (any lock)", "-", 1 - 0.36 / 0.81, best_ws["joint1"].loss),
    ("ws loss, joint 2 best (lock 0)", "about 12%", 1 / 9, best_ws["joint2"].loss),
    ("ws loss, joint 3 best (lock 0)", "about 12%", 1 / 9, best_ws["joint3"].loss),
    ("reach: feasible from (deg)", "-105 [sic]", math.degrees(fine[ok][0]), math.degrees(feasible[0][0])),
    ("reach: feasible to (deg)", "165", math.degrees(fine[ok][-1]), math.degrees(feasible[0][1])),
    ("reach: best lock (deg)", "-", math.degrees(fine[np.nanargmin(exact)]), math.degrees(b_r.lock[0])),
    ("reach: best loss", "about 6%", float(np.nanmin(exact)), b_r.loss),
    ("manip loss, joint 2 best (lock 0)", "about 19%", exact_j2, best_m["joint2"].loss),
    ("manip loss, joint 3 best (lock 0)", "about 11%", exact_j3, best_m["joint3"].loss),
], columns=["quantity", "paper", "closed form", "fta"])
summary["fta - closed form"] = summary["fta"] - summary["closed form"]
summary
'''),
        md(r"""
Every `fta` number matches the closed form to its stated accuracy. The differences from the
paper are the paper's coarse readings of its own figures ("about 12%" for 11.1%, "about 6%" for
5.45%, "about 19%" for 18.4%, "about 11%" for 10.6%, and the feasible interval read as
[−105°, 165°] for [107.1°, 162.9°]).
"""),
    ]
    return cells


# --------------------------------------------------------------------------- 02


def panda():
    return [
        md(r"""
# Panda: every single-joint failure, and a pair

The Franka Emika Panda has 7 revolute joints, one more than a spatial task needs, so with one joint
failed and locked the arm keeps a square 6×6 Jacobian: Yoshikawa's manipulability (Eq. 8, 10)
stays meaningful in the `spatial` task. For each joint we ask: how much workspace (Eq. 4) and
manipulability (Eq. 11, averaged over the other joints, Eq. 3) is lost when it is stuck at each
angle, and where it should be driven before being locked (Eq. 2)?

**Settings.** The committed outputs were produced at FULL settings (`FTA_QUICK` unset): 37 lock
values per joint (every ~9-10°, plus the best-lock search on a 73-point grid with refinement),
workspace volumes from 300 000 configurations per lock on the full arm's voxel grid (48 cells
along the longest side, ~4.7 cm), manipulability averaged over 20 000 samples (standard errors
≤ 0.003), pair heat maps on a 13×13 grid. `FTA_QUICK=1` (the test suite) uses 5 values, 10 000 /
2 000 samples and a 5×5 grid: same code, noisier numbers.

The end effector is the default frame `panda_hand_tcp`; translation-only manipulability depends on
that choice (the spatial one does not).
"""),
        code(SETUP + '''
VALUES = 5 if QUICK else 37
WS_SAMPLES = 10_000 if QUICK else 300_000
M_SAMPLES = 2_000 if QUICK else 20_000
PAIR = 5 if QUICK else 13
arm = fta.load("panda")
print(f"fta {fta.__version__}; QUICK={QUICK}: values {VALUES}, workspace samples {WS_SAMPLES}, "
      f"manipulability samples {M_SAMPLES}, pair grid {PAIR}x{PAIR}")
print(f"ee {arm.ee}, default task {arm.default_task}")
pd.DataFrame([{"joint": j.name, "lower (deg)": math.degrees(j.lower), "upper (deg)": math.degrees(j.upper)}
              for j in arm.joints])
'''),
        md(r"""
## The lock tables

`fta.build_table` computes, for every joint, each measure's loss and standard error on a grid of
lock values and the refined best lock: the table a fault-recovery controller looks up ("joint k
stuck at θ: how bad, and where should it be driven?"). Workspace and spatial manipulability in one
table; translation manipulability (the 3 position rows only) in a second. The workspace is the
3-D set of end-effector positions, the same for both tasks.
"""),
        code('''
t0 = time.time()
# workspace and manipulability want different sample counts: one table per measure and task
ws = fta.build_table(arm, measures=["workspace"], task="spatial", values=VALUES,
                     samples=WS_SAMPLES, out=OUT / "workspace", progress=False)
sp = fta.build_table(arm, measures=["manipulability"], task="spatial", values=VALUES,
                     samples=M_SAMPLES, out=OUT / "spatial", progress=False)
tr = fta.build_table(arm, measures=["manipulability"], task="translation", values=VALUES,
                     samples=M_SAMPLES, out=OUT / "translation", progress=False)
print(f"three tables in {time.time() - t0:.0f} s:", ws, sp, tr, sep="\\n")
'''),
        md(r"""
## Loss curves per joint

One line per failed joint over its lock range (degrees), ±2 standard-error bands, the best lock
starred. Read a curve as "if this joint fails at this angle, this fraction is lost". A flat
curve means the lock angle does not matter (joint 1 for the workspace: it only turns the workspace
about the base axis, up to the joint-limit gap behind the robot).
"""),
        code('''
for table, name in ((ws, "workspace"), (sp, "spatial"), (tr, "translation")):
    (OUT / f"fig-{name}").mkdir(exist_ok=True)
    for path in plots.table_figures(table, OUT / f"fig-{name}"):
        display(Image(filename=str(path)))
'''),
        md(r"""
## Best lock per joint, and which failures hurt most

The best lock is refined beyond the grid (`fta best` gives the same); `optima` lists ties and
symmetric optima (a loss that depends on a lock through $\cos q$ has two). A joint whose best
loss is large is a failure that hurts whatever is done about it.
"""),
        code('''
rows = []
for j in arm.joint_names:
    row = {"joint": j}
    for table, m, label in ((ws, "workspace", "workspace"), (sp, "manipulability", "manip spatial"),
                            (tr, "manipulability", "manip translation")):
        b = table.best(j, m)
        row[f"{label}: best (deg)"] = "any (flat)" if b["flat"] else plots.deg_text(b["value"])
        row[f"{label}: loss"] = b["loss"]
    rows.append(row)
best = pd.DataFrame(rows).set_index("joint")
display(best)
for col in ("workspace: loss", "manip spatial: loss", "manip translation: loss"):
    order = best[col].sort_values(ascending=False)
    print(f"{col.split(':')[0]:18s} worst failures: " + ", ".join(f"{j} ({v:.3f})" for j, v in order.head(3).items())
          + f"; mildest: {order.index[-1]} ({order.iloc[-1]:.3f})")
assert ((best.filter(like="loss") >= 0) & (best.filter(like="loss") <= 1)).all().all()
'''),
        md(r"""
How to read it (numbers from the full run; the quick run is noisier):

- **Workspace.** The **elbow (joint 4)** is the failure that costs the most workspace even at its
  best lock (about 23% lost, locked near −55°): the elbow sets the distance from shoulder to wrist,
  and no other joint can change it. The **base (joint 1)** costs a constant ~18% at any angle (the
  other joints cannot sweep the arm around the base over the full 332°). The **shoulder (joint 2)**
  is best locked near ±90° (~10% lost) and **joint 6** near 173° (~5%). Joints **3, 5 and 7** cost
  nothing at their best lock: the 7th degree of freedom makes up for them (joint 3 only when it
  is locked near 0°; at ±90° it costs ~25%).
- **Spatial manipulability.** Every single failure costs 50-76% of Yoshikawa's index: the Panda
  loses its redundancy, and the remaining 6×6 Jacobian is much closer to singular on average.
  Joints 6 and 2 hurt most. The elbow's curve has a narrow dip at about −26° (loss 0.70 against
  0.83-0.89 two degrees either side; checked on a 2° grid), narrower than the table's grid, so
  its star sits below the drawn curve: the best-lock search (73 points, then refinement) found it.
- **Translation manipulability** (the tool point's velocity ellipsoid only) loses much less:
  the shoulder (joint 2, ~42%) and the base (joint 1, ~36%) hurt most; the wrist joints 5 and 7
  cost almost nothing for positioning (joint 7 only turns the hand about the flange axis, which
  barely moves the TCP).

## Workspaces at the best locks

Grey: the full arm; blue: the arm with the most harmful failures locked at their best angles.
Top: the vertical section through the base (plane $y = 0$); bottom: top view, darker where the
workspace is thicker. The cells are the 48-cell voxel grid the volume was measured on.
"""),
        code('''
fig = plots.plot_workspaces(arm, [{"panda_joint4": ws.best("panda_joint4", "workspace")["value"]},
                                  {"panda_joint2": ws.best("panda_joint2", "workspace")["value"]},
                                  {"panda_joint6": ws.best("panda_joint6", "workspace")["value"]}],
                            samples=WS_SAMPLES)
show(fig, "panda-best-workspaces.png")
'''),
        md(r"""
## Two joints failed: shoulder (2) and elbow (4)

With two passive joints the loss is a function of both lock angles. The heat maps show it on a
coarse grid (dark = little lost); the star is the best pair from `fta.best_lock` over both
joints (grid, then Nelder-Mead). Workspace first, then spatial manipulability — with two joints
locked the Panda has only 5 active joints for 6 task rows, so its spatial Yoshikawa index is
identically zero (loss 1, `fta` says so) and the translation task is used instead.
"""),
        code('''
pair = ["panda_joint2", "panda_joint4"]
lim = arm.limits[[arm.index(j) for j in pair]]
va, vb = (np.linspace(lo, hi, PAIR) for lo, hi in lim)
locks = np.array([(a, b) for a in va for b in vb])
t0 = time.time()
for study, measure in ((fta.WorkspaceStudy(arm, pair, samples=WS_SAMPLES // 3), "workspace"),
                       (fta.ManipulabilityStudy(arm, pair, task="translation", samples=M_SAMPLES), "manipulability")):
    loss, _ = study.losses(locks)
    i = int(np.nanargmin(loss))
    fig = plots.plot_heatmap(va, vb, loss.reshape(PAIR, PAIR), joint_a=pair[0], joint_b=pair[1],
                             measure=measure, robot=f"panda, task {study.task}", best=tuple(locks[i]))
    show(fig, f"pair-{measure}.png")
    print(f"{measure}: best of the grid at {plots.deg_text(locks[i][0])}, {plots.deg_text(locks[i][1])} deg, "
          f"loss {loss[i]:.3f}")
note = fta.ManipulabilityStudy(arm, pair, task="spatial", samples=200).note
print("spatial task with two joints locked:", note)
assert note and "identically 1" in note
print(f"pair heat maps in {time.time() - t0:.0f} s")
'''),
        md(r"""
Shoulder and elbow together (full run): the workspace loss is lowest with the shoulder near
±84° and the elbow near −76° (about 24% lost, hardly more than the elbow alone: the remaining
joints 1, 3, 5, 6, 7 still reach most of the volume), and highest with the shoulder upright (0°),
where the arm can no longer lean. Translation manipulability (about 72% lost at
best) prefers the shoulder at the other extreme (about −84°) and a more bent elbow (about −104°). The heat maps are a coarse grid; `fta table --pairs` or
`fta best --passive panda_joint2 --passive panda_joint4` refine the optimum.
"""),
    ]


# --------------------------------------------------------------------------- 03


def ur5():
    return [
        md(r"""
# UR5: a single failure already loses a spatial direction

The UR5 has 6 revolute joints: exactly as many as a spatial task (3 translations, 3 rotations)
needs. With one joint failed and locked, 5 joints remain for 6 task rows: the locked Jacobian
$J_{I_p}$ (Eq. 9) is 6×5, so $\det(J_{I_p} J_{I_p}^T) = 0$ everywhere and Yoshikawa's
manipulability (Eq. 10) is identically zero — the relative loss (Eq. 11) is 1 for every joint and
every lock, which says nothing about which lock is better. Two meaningful questions instead:

1. **Translation task** (the 3 position rows): can the tool point still move in every direction,
   and how well? The locked 3×5 Jacobian is generically full rank.
2. **Constrained index** (`index="constrained"`): in the spatial task, compare the product of the
   locked arm's 5 nonzero singular values with the product of the full arm's 5 largest (the
   paper's remedy when $w$ vanishes): how much of the remaining 5-D motion is kept.

**Settings.** The committed outputs were produced at FULL settings (`FTA_QUICK` unset): 37 lock
values per joint over its limits (the UR5's joints turn ±360°), 300 000 configurations per
workspace measurement (meridian cross-sections: the workspace is a solid of revolution about the
first active joint), 20 000 manipulability samples. `FTA_QUICK=1`: 5 values, 10 000 / 2 000
samples.
"""),
        code(SETUP + '''
VALUES = 5 if QUICK else 37
WS_SAMPLES = 10_000 if QUICK else 300_000
M_SAMPLES = 2_000 if QUICK else 20_000
arm = fta.load("ur5")
print(f"fta {fta.__version__}; QUICK={QUICK}: values {VALUES}, workspace samples {WS_SAMPLES}, "
      f"manipulability samples {M_SAMPLES}")
print(f"ee {arm.ee}; default task {arm.default_task} (a 6-joint arm: spatial would be rank deficient)")
'''),
        md(r"""
## The spatial Yoshikawa loss is identically 1

`fta` detects the rank deficiency from the generic rank of the locked Jacobian and attaches a note
to every result instead of silently printing 1.0 (the CLI prints it too). A `nan` is a lock at
which the *full* arm is singular at every configuration, so the ratio $w_p/w$ is 0/0: the elbow
straight or folded (0°, ±180°) and wrist 2 at a multiple of 180° (wrist 1 and wrist 3 aligned).
The lock tables below show the same gaps.
"""),
        code('''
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
'''),
        md(r"""
## Lock tables: workspace, translation manipulability, constrained spatial index
"""),
        code('''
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
'''),
        md(r"""
How to read these: each curve is one failed joint over its lock angle (degrees), ±2 standard-error
bands, best lock starred; a flat curve means the angle does not matter.

- **Workspace** (Eq. 4; numbers from the full run): a failed **base joint (shoulder_pan)** leaves
  the arm sweeping a single slab instead of the full ball around the base: 87% lost, whatever the
  angle (flat). The **shoulder lift** is best locked near 0° (upper arm horizontal; 52% lost) and
  the **elbow** straight (≈0°; 40% lost). The **wrist joints** cost almost nothing (0-2%): they
  orient the tool more than they move it.
- **Translation manipulability** (Eq. 11 on the position rows): every single failure keeps the
  tool point mobile in 3-D (the locked Jacobian has rank 3), and the losses say how much of the
  velocity ellipsoid's volume is lost.
  The base joint (75%) and shoulder lift (68%) hurt most; a failed wrist 3 costs nothing (it
  only spins the flange, which is on its axis).
- **Constrained index**: how much of the 5-D motion the locked arm keeps, relative to the full
  arm's best 5 directions. It is a different question from the translation one: a wrist failure
  hurts orientation, which only the spatial index sees — wrist 2 (68%) and wrist 3 (58%) are
  among the worst here although they cost (almost) nothing for positioning; the elbow, locked
  straight, is the mildest (18%).
- The elbow's translation optimum sits at the straight elbow, where the full arm itself is
  singular: the ratio $w_p/w$ stays finite as both vanish, and the grid value at exactly 0° is
  undefined (a gap in the curve), as is wrist 2 at multiples of 180° in the spatial index.
"""),
        code('''
rows = []
for j in arm.joint_names:
    row = {"joint": j}
    for table, label in ((ws, "workspace"), (tr, "manip translation"), (cs, "constrained spatial")):
        m = table.measures[0]
        b = table.best(j, m)
        row[f"{label}: best (deg)"] = "any (flat)" if b["flat"] else plots.deg_text(b["value"])
        row[f"{label}: loss"] = b["loss"]
    rows.append(row)
best = pd.DataFrame(rows).set_index("joint")
display(best)
for col in ("workspace: loss", "manip translation: loss", "constrained spatial: loss"):
    order = best[col].sort_values(ascending=False)
    print(f"{col.split(':')[0]:20s} worst: {order.index[0]} ({order.iloc[0]:.3f}); mildest: "
          f"{order.index[-1]} ({order.iloc[-1]:.3f})")
assert ((best.filter(like="loss") >= 0) & (best.filter(like="loss") <= 1)).all().all()
'''),
        md(r"""
## Workspaces at the best locks

Sections of the full workspace (grey) and of the locked ones (blue). The thin gap along the base
axis in the full arm's section is real: the tool flange of a UR5 cannot come within about 2 cm of
the base axis (the wrist offsets $d_4 = 0.109$ m and $d_6 = 0.082$ m do not cancel), which is
why Universal Robots warn about the cylinder above and below the base. With the base joint locked
the workspace is a slab swept by the planar shoulder-elbow-wrist chain; the section plane is moved
to where that slab is ($y$ = const, labelled in the panel).
"""),
        code('''
fig = plots.plot_workspaces(arm, [{"shoulder_pan_joint": 0.0},
                                  {"elbow_joint": ws.best("elbow_joint", "workspace")["value"]},
                                  {"shoulder_lift_joint": ws.best("shoulder_lift_joint", "workspace")["value"]}],
                            samples=WS_SAMPLES)
show(fig, "ur5-best-workspaces.png")
'''),
        md(r"""
**What it means for a UR5 that loses a joint.** It can no longer place its tool at an arbitrary
pose: one of the 6 spatial directions is gone at every configuration, so tasks that need full
pose control (screwing, inserting at an angle) are off the table whatever the lock. It can still
*position* its tool anywhere in the (reduced) workspace, with the manipulability losses above,
and the lock table says where to drive the failed joint first: for the shoulder lift and the elbow
the choice matters a lot; for the base joint and the last wrist joint it does not.
"""),
    ]


NOTEBOOKS = {
    "01-paper-examples.ipynb": paper_examples,
    "02-panda-joint-failures.ipynb": panda,
    "03-ur5-joint-failures.ipynb": ur5,
}


def write(name: str) -> Path:
    nb = new_notebook(cells=NOTEBOOKS[name]())
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    path = HERE / name
    nbformat.write(nb, path)
    return path


def execute(path: Path, timeout: int = 1800) -> float:
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    env_quick = os.environ.pop("FTA_QUICK", None)  # committed outputs: full settings
    try:
        t0 = time.time()
        NotebookClient(nb, timeout=timeout, kernel_name="python3",
                       resources={"metadata": {"path": str(HERE)}}).execute()
        elapsed = time.time() - t0
    finally:
        if env_quick is not None:
            os.environ["FTA_QUICK"] = env_quick
    nbformat.write(nb, path)
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--execute", action="store_true", help="execute at full settings, in place")
    parser.add_argument("names", nargs="*", help="notebooks (default: all)")
    args = parser.parse_args()
    for name in args.names or NOTEBOOKS:
        path = write(Path(name).name)
        print(f"wrote {path}")
        if args.execute:
            print(f"  executed in {execute(path):.0f} s")


if __name__ == "__main__":
    main()
