"""Reachability loss (Eq. 6-7), feasible lock intervals, points input and the CLI.

Expected values come from geometry: with joint 1 of planar3r locked at q, the workspace is the
disc of radius 0.6 about the second joint, 0.3 (cos q, sin q); the full arm's is the disc of
radius 0.9 (the centre of an equal-link annulus is a zero-area hole, not a boundary).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from arms import chain_urdf, chord, planar_urdf, write, yaw_pitch_urdf
from scipy import optimize

import fta
from fta.best_lock import best_lock
from fta.cli import main
from fta.measures.points import MAX_POINTS_BYTES
from fta.measures.reachability import ReachabilityStudy, feasible_intervals, load_points

X = np.array([(-0.3, 0.3), (-0.3, 0.6), (-0.6, 0.3), (-0.6, 0.6)])


def elbow(q: float) -> np.ndarray:
    return 0.3 * np.array([math.cos(q), math.sin(q)])


def example2_loss(q: float) -> float:
    d = np.sum(0.9 - np.linalg.norm(X, axis=1))
    dp = np.sum(0.6 - np.linalg.norm(X - elbow(q), axis=1))
    return 1 - dp / d


def example2_interval() -> tuple[float, float]:
    """Locks where the farthest point is exactly 0.6 from the elbow (closed form by root)."""
    def slack(q):
        return 0.6 - np.linalg.norm(X - elbow(q), axis=1).max()
    best = optimize.minimize_scalar(lambda q: -slack(q), bounds=(1.5, 3.0), method="bounded").x
    return optimize.brentq(slack, 1.0, best), optimize.brentq(slack, best, 3.5)


@pytest.fixture(scope="module")
def planar3r():
    return fta.load("planar3r")


@pytest.fixture(scope="module")
def example2(planar3r):
    return ReachabilityStudy(planar3r, ["joint1"], X)


@pytest.fixture()
def points_csv(tmp_path):
    path = tmp_path / "points.csv"
    path.write_text("x,y\n" + "\n".join(f"{a},{b}" for a, b in X) + "\n")
    return path


# --------------------------------------------------------------------------- Example 2


def test_example2_feasible_interval(example2):
    lo, hi = example2_interval()
    assert math.degrees(lo) == pytest.approx(107.1, abs=0.05)
    assert math.degrees(hi) == pytest.approx(162.9, abs=0.05)
    (got,) = feasible_intervals(example2)
    # the interval search's tolerance is 1e-3 rad (its measured error 0.005 deg)
    assert got[0] == pytest.approx(lo, abs=1e-3)
    assert got[1] == pytest.approx(hi, abs=1e-3)


def test_example2_best_lock(example2, planar3r):
    best = best_lock(example2.losses, planar3r.limits[[0]])
    assert math.degrees(best.lock[0]) == pytest.approx(135.0, abs=1.5)
    assert best.loss == pytest.approx(example2_loss(math.radians(135)), abs=0.005)
    assert example2_loss(math.radians(135)) == pytest.approx(0.0545, abs=5e-4)


def test_example2_details(example2):
    r = example2.result([2.0])
    assert r.details["reachable"] and r.details["unreachable"] == []
    assert r.details["distances"] == pytest.approx(0.6 - np.linalg.norm(X - elbow(2.0), axis=1))
    assert r.details["d_full"] == pytest.approx(np.sum(0.9 - np.linalg.norm(X, axis=1)))
    assert r.details["resolution"] == 0.0 and r.loss == pytest.approx(example2_loss(2.0))
    r = example2.result([0.0])
    assert math.isnan(r.loss) and not r.details["reachable"]
    assert r.details["unreachable"] == [0, 1, 2, 3]
    assert r.note == ("infeasible lock: task point(s) 0, 1, 2, 3 (0-based) lie outside the locked "
                      "workspace")


def test_inner_boundary_counts(tmp_path):
    """Unequal links 0.5, 0.2, 0.15: an annulus [0.15, 0.85]; its inner circle is boundary."""
    arm = fta.load(str(write(tmp_path, planar_urdf([0.5, 0.2, 0.15]), "unequal")))
    pts = np.array([(0.3, 0.0), (0.0, -0.6)])
    r_pts = np.linalg.norm(pts, axis=1)
    study = ReachabilityStudy(arm, ["j3"], pts)
    assert study.full_distances == pytest.approx(np.minimum(r_pts - 0.15, 0.85 - r_pts))
    q = 1.0
    l23 = chord(0.2, 0.15, q)
    ri, ro = 0.5 - l23, 0.5 + l23
    assert ri < r_pts.min() and r_pts.max() < ro
    r = study.result([q])
    assert r.details["distances"] == pytest.approx(np.minimum(r_pts - ri, ro - r_pts))


def test_meridian_distances(tmp_path):
    """Yaw + pitch 0.4, 0.3, 0.2 with p2 locked at 1: a shell about (0, 0, 0.1)."""
    arm = fta.load(str(write(tmp_path, yaw_pitch_urdf([0.4, 0.3, 0.2]), "yp")))
    pts = np.array([(0.3, 0.2, 0.4), (-0.5, 0.1, -0.2), (0.0, 0.0, 0.7)])
    r_pts = np.linalg.norm(pts - [0, 0, 0.1], axis=1)
    study = ReachabilityStudy(arm, ["p2"], pts, samples=300_000)
    res = study.workspace.full.size.resolution
    assert study.full_distances == pytest.approx(0.9 - r_pts, abs=1.5 * res)
    l12 = chord(0.4, 0.3, 1.0)
    ri, ro = abs(l12 - 0.2), l12 + 0.2
    r = study.result([1.0])
    assert r.details["resolution"] == pytest.approx(res)
    assert r.details["distances"] == pytest.approx(np.minimum(r_pts - ri, ro - r_pts),
                                                   abs=1.5 * res)
    dp, d = np.sum(np.minimum(r_pts - ri, ro - r_pts)), np.sum(0.9 - r_pts)
    assert abs(r.loss - (1 - dp / d)) <= r.stderr and r.stderr < 0.05


# --------------------------------------------------------------------------- bad input


NO_POINTS = ("has no points; it needs 2 (x, y) numeric columns, comma-separated, one point per "
             "line (header optional)")


@pytest.mark.parametrize(("text", "message"), [
    ("", "points file '{p}' " + NO_POINTS),
    ("x,y\n", "points file '{p}' " + NO_POINTS),
    ("1,2\n3,abc\n", "points file '{p}', line 2: 'abc' is not a number"),
    ("1,2,3\n", "points file '{p}', line 1: 3 columns; the task needs 2 (x, y)"),
    ("1,2\nnan,1\n", "points file '{p}', line 2: non-finite value in nan,1"),
])
def test_bad_points_file(tmp_path, text, message):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(fta.PointsError) as exc:
        load_points(path, 2)
    assert str(exc.value) == message.format(p=path)


def test_missing_points_file(tmp_path):
    with pytest.raises(fta.PointsError, match=r"^points file '.*nope.csv' not found$"):
        load_points(tmp_path / "nope.csv", 2)


def test_an_oversized_points_file_is_refused(tmp_path):
    path = tmp_path / "big.csv"
    with open(path, "wb") as f:
        f.truncate(MAX_POINTS_BYTES + 1)  # sparse: no disk, and refused by its size
    with pytest.raises(fta.PointsError) as exc:
        load_points(path, 2)
    assert str(exc.value) == (f"points file '{path}' holds more than 64 MiB; a points file that "
                              "large is refused")


def test_header_optional(points_csv, tmp_path):
    bare = tmp_path / "bare.csv"
    bare.write_text("\n".join(f"{a}, {b}" for a, b in X))
    assert load_points(points_csv, 2) == pytest.approx(X)
    assert load_points(bare, 2) == pytest.approx(X)


def test_points_on_full_boundary(planar3r):
    with pytest.raises(fta.PointsError) as exc:
        ReachabilityStudy(planar3r, ["joint1"], [(0.9, 0.0), (0.0, -0.9)])
    assert str(exc.value) == ("the task points lie on the full arm's workspace boundary (d = 0), "
                              "so the relative reachability loss 1 - d_p/d (Eq. 7) is undefined")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_bad_input_exit_2(capsys, tmp_path, points_csv):
    wide = tmp_path / "wide.csv"
    wide.write_text("1,2,3\n")
    code, out, err = run(capsys, "reachability", "planar3r", "--points", str(wide),
                         "--lock", "joint1=2")
    assert code == 2 and out == ""
    assert err == f"fta: error: points file '{wide}', line 1: 3 columns; the task needs 2 (x, y)\n"
    code, out, err = run(capsys, "workspace", "ur5", "--lock", "elbow_joint=0", "--task", "planar")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("fta: error: task 'planar' needs a planar arm")
    code, _, err = run(capsys, "best", "planar3r", "--measure", "reachability",
                       "--passive", "joint1")
    assert code == 2 and err == ("fta: error: --measure reachability needs --points FILE "
                                 "(CSV of task points)\n")


def test_cli_json(capsys, points_csv):
    code, out, _ = run(capsys, "workspace", "planar3r", "--lock", "joint2=0", "--json")
    d = json.loads(out)
    assert code == 0 and {"loss", "stderr", "samples", "lock", "task"} <= d.keys()
    assert d["loss"] == pytest.approx(1 - 0.72 / 0.81, abs=1e-6) and d["lock"] == {"joint2": 0.0}
    code, out, _ = run(capsys, "reachability", "planar3r", "--points", str(points_csv),
                       "--lock", "joint1=135deg", "--json")
    d = json.loads(out)
    assert code == 0 and d["reachable"] is True and d["unreachable"] == []
    assert d["loss"] == pytest.approx(example2_loss(math.radians(135)), abs=1e-6)
    code, out, _ = run(capsys, "best", "planar3r", "--measure", "reachability", "--passive",
                       "joint1", "--points", str(points_csv), "--json")
    d = json.loads(out)
    assert code == 0 and len(d["feasible"]) == 1
    assert math.degrees(d["lock"]["joint1"]) == pytest.approx(135, abs=1.5)
    lo, hi = example2_interval()
    assert d["feasible"][0] == pytest.approx([lo, hi], abs=math.radians(1))


def test_cli_not_fault_tolerant(capsys, tmp_path):
    """(+-0.8, 0) are 1.6 apart: no disc of radius 0.6 holds both."""
    path = tmp_path / "far.csv"
    path.write_text("0.8,0\n-0.8,0\n")
    code, out, _ = run(capsys, "best", "planar3r", "--measure", "reachability", "--passive",
                       "joint1", "--points", str(path))
    assert code == 0 and "not fault tolerant for these points" in out
    code, out, _ = run(capsys, "best", "planar3r", "--measure", "reachability", "--passive",
                       "joint1", "--points", str(path), "--json")
    d = json.loads(out)
    assert code == 0 and d["feasible"] == [] and d["loss"] is None


# --------------------------------------------------------------------------- sub-cell distances
#
# Grid regions refine the distance transform's estimate onto the sampled boundary
# (fta.measures.workspace.distance). Truth: closed-form boundaries (annulus, spherical shell,
# box). `exclude` that leaves nothing out forces the plane/voxel grid on a symmetric arm.

def NOTHING(theta, rows=None):  # noqa: N802 - a constant-like hook: nothing is left out
    """The exclusion hook (configurations, optional rows of them) that leaves nothing out."""
    return np.zeros(len(theta) if rows is None else len(rows), bool)


def grid_errors(arm, passive, values, task, points, exact, *, force):
    """Per-point (distance - exact) / cell for the points inside, the error estimates in
    cells, and whether the region's inside/outside verdicts match the closed form's."""
    from fta.measures.workspace import BoundingBox, measure_region

    region = measure_region(arm, [arm.index(j) for j in passive], values, task,
                            box=BoundingBox.of(arm, 0), samples=250_000, seed=3,
                            exclude=NOTHING if force else None)
    inside, dist, err = region.boundary_distances(points)
    truth = exact(points)
    h = region.size.resolution
    return (dist - truth)[truth > 0] / h, err[truth > 0] / h, inside == (truth > 0), region


def annulus_distance(ri, ro, centre):
    def exact(p):
        r = np.linalg.norm(p - centre, axis=1)
        return np.where((r < ri) | (r > ro), -1.0, np.minimum(r - ri, ro - r))
    return exact


def random_ball(rng, n, dim, radius, centre):
    v = rng.normal(size=(n, dim))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return centre + v * radius * rng.uniform(0, 1, (n, 1)) ** (1 / dim)


def assert_unbiased(e, within):
    """Every error below ``within`` cells, and their mean zero within 3 standard errors (or
    1e-6 cell, the descents' resolution)."""
    assert np.abs(e).max() <= within
    assert abs(e.mean()) <= 3 * e.std() / math.sqrt(len(e)) + 1e-6


def test_plane_grid_distances_sub_cell(planar3r):
    """planar3r, joint 3 locked at 1: an annulus about the origin, measured on pixels."""
    ri, ro = abs(0.3 - chord(0.3, 0.3, 1.0)), 0.3 + chord(0.3, 0.3, 1.0)
    pts = random_ball(np.random.default_rng(1), 60, 2, 0.95, np.zeros(2))
    e, err, verdict, region = grid_errors(planar3r, ["joint3"], [1.0], "planar", pts,
                                          annulus_distance(ri, ro, np.zeros(2)), force=True)
    assert region.size.method == "plane" and verdict.all()
    assert_unbiased(e, 1e-5)  # the curvature correction: 1e-3 cell without it
    assert np.all(np.abs(e) <= 3 * err)


@pytest.mark.parametrize(("force", "method", "within"), [(False, "meridian", 1e-5),
                                                         (True, "voxel", 0.01)])
def test_shell_distances_sub_cell(tmp_path, force, method, within):
    """Yaw + pitch 0.4, 0.3, 0.2, p2 locked at 1: a spherical shell about (0, 0, 0.1), on its
    meridian grid and forced onto voxels; at least 90 % of the points refined to ``within``
    cells, the rest keep the distance transform's value (error bar one cell)."""
    arm = fta.load(str(write(tmp_path, yaw_pitch_urdf([0.4, 0.3, 0.2]), "yp")))
    l12 = chord(0.4, 0.3, 1.0)
    c = np.array([0.0, 0.0, 0.1])
    pts = random_ball(np.random.default_rng(2), 60, 3, 0.95, c)
    e, err, verdict, region = grid_errors(arm, ["p2"], [1.0], "translation", pts,
                                          annulus_distance(abs(l12 - 0.2), l12 + 0.2, c),
                                          force=force)
    assert region.size.method == method and verdict.mean() >= 0.95
    fine = err < 1.0
    assert fine.mean() >= 0.9
    assert_unbiased(e[fine], within)
    assert np.all(np.abs(e) <= 3 * err)


def test_box_distances_sub_cell(tmp_path):
    """A gantry whose slides are rotated 0.5 rad about z: a box off the grid's axes, its faces
    joint limits (voxels)."""
    c, s = math.cos(0.5), math.sin(0.5)
    text = chain_urdf([("x", "prismatic", "0 0 0", f"{c} {s} 0", 0.0, 0.5),
                       ("y", "prismatic", "0 0 0", f"{-s} {c} 0", 0.0, 0.4),
                       ("z", "prismatic", "0 0 0", "0 0 1", 0.0, 0.3),
                       ("r", "revolute", "0 0 0", "0 0 1", -3.0, 3.0)], "0 0 0")
    arm = fta.load(str(write(tmp_path, text, "gantry")))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def exact(p):
        q = p @ rot
        d = np.minimum.reduce([q[:, 0], 0.5 - q[:, 0], q[:, 1], 0.4 - q[:, 1], q[:, 2],
                               0.3 - q[:, 2]])
        return np.where(d < 0, -1.0, d)

    pts = np.random.default_rng(4).uniform([-0.05] * 3, [0.55, 0.45, 0.35], (60, 3)) @ rot.T
    e, err, verdict, region = grid_errors(arm, ["r"], [0.0], "translation", pts, exact,
                                          force=False)
    # a point within a fraction of a cell of a face may be misjudged (a cut cell missed, or a
    # refinement that does not settle there)
    assert region.size.method == "voxel" and verdict.mean() >= 0.95
    # a point almost equidistant from two faces may settle on the farther one
    assert np.mean(np.abs(e) <= 1e-9) >= 0.9 and np.abs(e).max() <= 1.0
    assert abs(np.median(e)) <= 1e-9  # flat faces are met exactly


def test_sector_distances_sub_cell(tmp_path):
    """Yaw over [-1, 1] + pitch 0.4, 0.3, 0.2, p2 locked at 1: the shell of radii ri, ro about
    (0, 0, 0.1) within the azimuths [-1, 1] and [pi - 1, pi + 1] (the pitch arm bends both
    ways); its boundary is the shell's spheres and four half-plane faces at the yaw limits."""
    from battery import yaw_limited

    arm = fta.load(str(write(tmp_path, yaw_limited([0.4, 0.3, 0.2], -1.0, 1.0), "yl")))
    l12 = chord(0.4, 0.3, 1.0)
    ri, ro = abs(l12 - 0.2), l12 + 0.2
    c = np.array([0.0, 0.0, 0.1])

    def beyond(r):  # distance of a radius r from the shell's radial range
        return np.where(r < ri, ri - r, np.where(r > ro, r - ro, 0.0))

    def exact(p):
        d = p - c
        rho, psi = np.hypot(d[:, 0], d[:, 1]), np.arctan2(d[:, 1], d[:, 0])
        r = np.linalg.norm(d, axis=1)
        wedge = (np.abs(psi) <= 1.0) | (np.abs(np.mod(psi, 2 * np.pi) - np.pi) <= 1.0)
        best = np.minimum(r - ri, ro - r)
        for face in (1.0, -1.0, np.pi - 1, np.pi + 1):  # nearest point of each face
            gap = np.abs(np.mod(psi - face + np.pi, 2 * np.pi) - np.pi)
            perp = np.where(gap <= np.pi / 2, rho * np.sin(gap), rho)
            along = np.where(gap <= np.pi / 2, rho * np.cos(gap), 0.0)
            best = np.minimum(best, np.hypot(perp, beyond(np.hypot(along, d[:, 2]))))
        return np.where(wedge & (r >= ri) & (r <= ro), best, -1.0)

    pts = random_ball(np.random.default_rng(5), 70, 3, 0.95, c)
    e, err, verdict, region = grid_errors(arm, ["p2"], [1.0], "translation", pts, exact,
                                          force=False)
    assert region.size.method == "sector" and verdict.mean() >= 0.95
    fine = err < 1.0
    assert fine.mean() >= 0.9
    assert_unbiased(e[fine], 1e-5)
    assert np.all(np.abs(e) <= 3 * err)


@pytest.fixture(scope="module")
def yaw_limited_ball(tmp_path_factory):
    """The full yaw [-1, 1] + pitch 0.4, 0.3, 0.2 arm: the ball of radius 0.9 about
    (0, 0, 0.1) within the azimuths [-1, 1] and [pi - 1, pi + 1], its exact distances (battery
    closed form), and the 16 task points of the battery's two sector reachability cases."""
    from battery import reach_cases, wedge_shell_distance, yaw_limited

    arm = fta.load(str(write(tmp_path_factory.mktemp("yl"), yaw_limited([0.4, 0.3, 0.2],
                                                                          -1.0, 1.0), "yl")))
    pts = np.concatenate([c.points for c in reach_cases() if c.method == "sector"])
    return arm, wedge_shell_distance(0.0, 0.9, np.array([0.0, 0.0, 0.1]), 1.0), pts


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sector_arc_gaps_do_not_shorten_distances(yaw_limited_ball, seed):
    """At the default 1,000,000 samples the sampled azimuth arcs of some cells inside this
    ball have gaps, which the grid takes for outside points 7-33 cells nearer than the
    boundary (on dad9d30 and before this fix: 1-3 of these 16 points per seed kept a grid
    distance 8-33 cells short). Every distance must be the closed form's to 1e-5 cell, and
    within 3 of its error bar."""
    from fta.measures.workspace import BoundingBox, measure_region

    arm, exact, pts = yaw_limited_ball
    region = measure_region(arm, [], [], "translation", box=BoundingBox.of(arm, 0),
                            samples=1_000_000, seed=seed)
    inside, dist, err = region.boundary_distances(pts)
    h = region.size.resolution
    assert region.size.method == "sector" and inside.all()
    e = (dist - exact(pts)) / h
    assert np.abs(e).max() <= 1e-5
    assert np.all(np.abs(e) <= 3 * err / h) and np.all(err / h < 1e-3)


def test_false_exits_tells_gaps_from_outside(yaw_limited_ball):
    """distance.false_exits on points the closed form puts well inside the ball (gaps, were
    the grid to call them outside: all reached) and well outside it (beyond its sphere or
    outside its wedges: none reached)."""
    from fta.measures.workspace import BoundingBox, measure_region
    from fta.measures.workspace.distance import false_exits

    arm, exact, _ = yaw_limited_ball
    region = measure_region(arm, [], [], "translation", box=BoundingBox.of(arm, 0),
                            samples=250_000, seed=0)
    surf = region.surface
    origin = np.asarray(surf.to_grid.origin)
    h = region.size.resolution
    rng = np.random.default_rng(7)
    p = rng.uniform([-1.1, -1.1, -1.0], [1.1, 1.1, 1.2], (400, 3))
    truth = exact(p)
    outside = (truth < 0) & (np.linalg.norm(p - [0.0, 0.0, 0.1], axis=1) > 0.9 + 2 * h)
    wedge_out = (truth < 0) & ~outside
    psi = np.arctan2(p[:, 1], p[:, 0])
    gap = np.minimum(np.abs(np.abs(psi) - 1.0), np.abs(np.abs(psi) - (np.pi - 1.0)))
    far = outside | (wedge_out & (gap * np.hypot(p[:, 0], p[:, 1]) > 2 * h))
    deep = truth > 2 * h
    assert deep.sum() >= 20 and far.sum() >= 50
    assert false_exits(surf, (p[deep] - origin) / h).all()
    assert not false_exits(surf, (p[far] - origin) / h).any()


def test_box_edge_and_corner_distances(tmp_path):
    """The battery's gantry box (turned off every grid axis, its faces joint limits; voxels at
    the default 1,000,000 samples): 100 points within 0.03 m (a cell or less) of two or three
    faces, near its edges and corners, where every start toward the grid's nearest empty and
    boundary cells may miss the nearest face (before the starts along the grid's axes: 3 of
    them 0.09-0.28 cell too long, two with a bar of 1e-6 cell). Every distance is the closed
    form's to 1e-6 cell, within 3 of its bar."""
    from battery import reach_cases

    from fta.measures.workspace import BoundingBox, measure_region

    case = [c for c in reach_cases() if c.name.startswith("gantry")][0]
    arm = fta.load(str(write(tmp_path, case.urdf, "gantry")))
    ca, sa, cb, sb = math.cos(0.5), math.sin(0.5), math.cos(0.4), math.sin(0.4)
    rot = np.array([[ca, -sa * cb, sa * sb], [sa, ca * cb, -ca * sb], [0.0, sb, cb]])
    low = np.array([0.2 * math.cos(0.7), 0.2 * math.sin(0.7), 0.0])  # the wrist's offset
    size = np.array([0.5, 0.4, 0.3])
    rng = np.random.default_rng(11)
    local = rng.uniform(0, 1, (100, 3)) * size
    for k in range(100):  # two coordinates (three for one point in three) near a face each
        for a in rng.permutation(3)[: 2 + (k % 3 == 0)]:
            inset = rng.uniform(0.001, 0.03)
            local[k, a] = inset if rng.uniform() < 0.5 else size[a] - inset
    pts = (low + local) @ rot.T
    region = measure_region(arm, [arm.index("r")], [0.7], "translation",
                            box=BoundingBox.of(arm, 0), samples=1_000_000, seed=0)
    inside, dist, err = region.boundary_distances(pts)
    truth = case.locked(pts)
    assert region.size.method == "voxel" and inside.all() and np.all(truth > 0)
    e = (dist - truth) / region.size.resolution
    assert np.abs(e).max() <= 1e-6
    assert np.all(np.abs(dist - truth) <= 3 * err)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sector_reach_loss_at_default_samples(tmp_path, seed):
    """The battery's yaw-limited reachability case (p2 locked at 0.6, sector grids) at the
    default 1,000,000 samples: Eq. 7 against the closed form (its exact distances), within 3 of
    its error bar and to 1e-6 (before the gaps in the arcs were checked it failed on two of the
    three seeds: the battery measured errors of 0.016-0.13)."""
    from battery import reach_cases

    case = [c for c in reach_cases() if c.name == "yaw[-1,1] p2=0.6"][0]
    arm = fta.load(str(write(tmp_path, case.urdf, "yl")))
    r = ReachabilityStudy(arm, list(case.lock), case.points, task=case.task,
                          seed=seed).result(list(case.lock.values()))
    assert r.details["method"] == "sector"
    assert abs(r.loss - case.loss) <= min(3 * r.stderr, 1e-6)


def test_checked_bound_keeps_real_exits(yaw_limited_ball):
    """distance.checked_bound on a point deep inside the yaw-limited ball (its centre line)
    whose only settled result (20 cells) lies beyond the grid's bound (5 cells): the grid's
    outside points nearer than 20 cells on a line through the ball (closed form: inside) are
    gaps, and the bound goes (infinity); one well outside the wedges among them keeps it at its
    distance; of more than EXIT_CHECKS, the first one not checked bounds it."""
    from fta.measures.workspace import BoundingBox, measure_region
    from fta.measures.workspace.distance import EXIT_CHECKS, Refined, checked_bound

    arm, exact, _ = yaw_limited_ball
    region = measure_region(arm, [], [], "translation", box=BoundingBox.of(arm, 0),
                            samples=250_000, seed=0)
    surf, h = region.surface, region.size.resolution
    origin = np.asarray(surf.to_grid.origin)
    x = (np.array([[0.0, 0.0, 0.1]]) - origin) / h
    run = Refined(np.array([20.0]), np.array([1e-6]), np.array([True]), np.array([20.0]))

    def line(n):  # n points 5-15 cells from x along +x (inside: the ball's radius is 0.9 m)
        return x + np.outer(np.linspace(5.0, 15.0, n), [1.0, 0.0, 0.0])

    assert np.all(exact(line(40) * h + origin) > 0)
    # 0.25 m from the centre at azimuth pi / 2: 0.135 m outside the wedges (17 and 9 cells)
    outside = (np.array([[0.0, 0.25, 0.1]]) - origin) / h
    assert exact(outside * h + origin)[0] < 0 and np.linalg.norm(outside - x) < 20.0
    cases = [(line(10), np.inf), (np.concatenate([line(10), outside]),
                                   np.linalg.norm(outside - x)),
             (line(EXIT_CHECKS + 8), np.sort(np.linalg.norm(line(EXIT_CHECKS + 8) - x,
                                                           axis=1))[EXIT_CHECKS])]
    for points, want in cases:
        def exits(of, radius, points=points):
            return np.zeros(len(points), np.int64), points
        got = checked_bound(surf, x, [run], np.array([20.0]), np.array([5.0]), exits)
        assert got[0] == pytest.approx(want)


@pytest.mark.parametrize("joints", [3, 7, 150])
@pytest.mark.parametrize(("damping", "rtol"), [(1e-3, 1e-9), (1e-10, 1e-4)])
def test_damped_step_is_the_damped_least_squares_step(joints, damping, rtol):
    """The descents' Levenberg-Marquardt step ``(J^T J + mu I)^-1 J^T r`` against the same step
    by another route, the least-squares solution of ``[J; sqrt(mu) I] x = [r; 0]`` (numpy's
    lstsq), in the joint-space form (up to 12 joints) and the task-space form (a 150-joint
    chain, where a 150 x 150 solve per point made a workspace take minutes). At a vanishing
    damping the joint-space form is ill-conditioned (round-off ~1e-6 of the step)."""
    from fta.measures.workspace.distance import damped_step

    rng = np.random.default_rng(joints)
    J = rng.standard_normal((20, 3, joints))
    r = rng.standard_normal((20, 3))
    step = damped_step(J, r, np.full(20, damping))
    for i in range(20):
        A = np.vstack([J[i], math.sqrt(damping) * np.eye(joints)])
        b = np.concatenate([r[i], np.zeros(joints)])
        expected = np.linalg.lstsq(A, b, rcond=None)[0]
        assert np.allclose(step[i], expected, rtol=rtol, atol=rtol * np.abs(expected).max())


def _cut_surface(excluded):
    """planar3r's free joints with configurations ``excluded(q)`` (N, 3) -> (N,) left out, on
    a 1 cm grid: what the distance descents' cut of a step into collision sees."""
    from fta.measures.workspace.distance import Surface
    from fta.measures.workspace.geometry import FreeJoints

    calls = []

    def exclude(theta, rows):
        calls.append(len(theta))
        return excluded(theta)

    chain = FreeJoints(fta.load("planar3r"), [0, 1, 2], {}, exclude)
    return Surface(chain, lambda p: p / 0.01, np.zeros((1, 2)), np.zeros((1, 3))), calls


def _bisected(excluded, x, dx, halvings=30):
    """The fraction of each step x -> x + dx that plain halvings of [0, 1] reach (one
    configuration per step at a time, the kept end of the last bracket)."""
    a, b = np.zeros(len(x)), np.ones(len(x))
    for _ in range(halvings):
        mid = 0.5 * (a + b)
        kept = ~excluded(x + mid[:, None] * dx)
        a, b = np.where(kept, mid, a), np.where(kept, b, mid)
    return a


@pytest.mark.parametrize("rows", [1, 5, 300])
def test_a_step_into_collision_is_cut_back_to_where_it_begins(rows):
    """Steps from outside a disc of excluded configurations (in the joint angles q1, q2) to a
    point inside it: the cut is within 2^-30 of the step short of the exact crossing (the
    smaller root of |x + t dx - c| = rho), the point there kept and the point 2^-30 further
    excluded, and bit for bit what 30 halvings give, however many halvings a collision check
    serves (1 row: 5 a call, 5 rows: 3, 300 rows: 1)."""
    from fta.measures.workspace.distance import kept_fractions

    c, rho = np.array([0.5, -0.2]), 0.4

    def excluded(q):
        return np.hypot(q[:, 0] - c[0], q[:, 1] - c[1]) < rho

    rng = np.random.default_rng(rows)
    angle = rng.uniform(0, 2 * np.pi, rows)
    x = np.column_stack([c + (rho + rng.uniform(0.01, 0.5, rows))[:, None]
                         * np.column_stack([np.cos(angle), np.sin(angle)]),
                         rng.uniform(-1, 1, rows)])
    end = np.column_stack([c + rng.uniform(0, 0.9 * rho, (rows, 1)) * rng.standard_normal(
        (rows, 2)) / np.sqrt(2), rng.uniform(-1, 1, rows)])
    end[:, :2] = c + (end[:, :2] - c) * np.minimum(1, 0.9 * rho / np.linalg.norm(
        end[:, :2] - c, axis=1))[:, None]
    dx = end - x
    assert not excluded(x).any() and excluded(end).all()
    surface, calls = _cut_surface(excluded)
    a, _ = kept_fractions(surface, x, dx, np.zeros((0, 3)))
    # the crossing: |u + t v| = rho, u = x - c, v = dx (first two joints), the smaller root
    u, v = x[:, :2] - c, dx[:, :2]
    A, B, C = np.sum(v * v, 1), 2 * np.sum(u * v, 1), np.sum(u * u, 1) - rho**2
    t = (-B - np.sqrt(B * B - 4 * A * C)) / (2 * A)
    assert np.all(t - a >= -1e-12) and np.all(t - a <= 2.0**-30 + 1e-12)
    assert not excluded(x + a[:, None] * dx).any()
    assert excluded(x + (a + 2.0**-30)[:, None] * dx).all()
    np.testing.assert_array_equal(a, _bisected(excluded, x, dx))
    assert len(calls) <= 31  # the first 2^-30 of every step, then the halvings


def test_a_step_crossing_twice_is_cut_where_halvings_cut_it():
    """A step that crosses a band of excluded configurations, then runs into a half-space of
    them (q1 in (0.2, 0.3) or q1 > 0.6, from q1 = 0 to 0.8): 30 halvings check 0.5 first and
    end at the second crossing, 0.6; so does the cut (one that took the first collision it
    met along the step would end at 0.2)."""
    from fta.measures.workspace.distance import kept_fractions

    def excluded(q):
        return ((q[:, 0] > 0.2) & (q[:, 0] < 0.3)) | (q[:, 0] > 0.6)

    x = np.zeros((2, 3))
    dx = np.array([[0.8, 0.1, 0.0], [0.8, -0.3, 0.2]])
    surface, _ = _cut_surface(excluded)
    a, _ = kept_fractions(surface, x, dx, np.zeros((0, 3)))
    np.testing.assert_array_equal(a, _bisected(excluded, x, dx))
    assert np.all(np.abs(a * 0.8 - 0.6) < 2.0**-30)


def test_a_step_that_starts_heading_into_collision_is_cut_to_nothing_at_one_check():
    """Steps from a point on the boundary of q1 > 0.5 into it (q1 from 0.5 - 1e-12), one of
    them out of it through a gap and in again: each is cut to a = 0 (its first crossing) in
    one collision check with one configuration a step, where halvings would check 30 a step
    (and end beyond the gap on the second)."""
    from fta.measures.workspace.distance import kept_fractions

    def excluded(q):
        return (q[:, 0] > 0.5) & ~((q[:, 0] > 0.8) & (q[:, 0] < 1.2))

    x = np.column_stack([np.full(3, 0.5 - 1e-12), np.zeros((3, 2))])
    dx = np.array([[0.3, 0.1, 0.0], [1.0, 0.0, 0.1], [0.2, -0.2, 0.0]])
    surface, calls = _cut_surface(excluded)
    a, g = kept_fractions(surface, x, dx, np.zeros((2, 3)))
    np.testing.assert_array_equal(a, 0.0)
    assert calls == [3 + 2] and np.isfinite(g).all()
    assert _bisected(excluded, x, dx)[1] > 0.5  # the halvings' crossing: q1 = 1.2


@pytest.mark.parametrize(("rows", "calls_at_most", "per_row_at_most"),
                         [(1, 7, 4 + 6 * 31), (8, 11, 4 + 10 * 7), (300, 31, 4 + 30)])
def test_a_cut_step_costs_a_few_collision_checks(rows, calls_at_most, per_row_at_most):
    """The cut of ``rows`` steps into collision and their slides with each joint held, counted
    by a wrapper round the collision test: the held steps (3 joints) and each step's first
    2^-30 go into the first check, and each check after it serves several halvings of every
    row: at one row 5 (31 configurations) a check, at 8 rows 3 (7 each), at 300 rows one
    (plain bisection's 30 configurations a row are then the cost, not the calls). Checked
    one halving at a time, with the held steps and the cut point each on their own, it took
    34 calls at any number of rows."""
    from fta.measures.workspace.distance import stop_at_exclusion

    def excluded(q):
        return q[:, 0] > 0.5

    x = np.column_stack([np.linspace(-0.5, 0.4, rows), np.zeros((rows, 2))])
    dx = np.tile([1.2, 0.2, -0.1], (rows, 1))
    surface, calls = _cut_surface(excluded)

    def held_step(cut, held):  # steps that end in collision too: the cut point is the best
        return 2 * dx[cut]

    lo = hi = np.zeros((rows, 2))
    trial, g = stop_at_exclusion(surface, x, dx, x + dx, np.full((rows, 2), np.nan),
                                 held_step, lo, hi)
    assert len(calls) <= calls_at_most and sum(calls) <= rows * per_row_at_most, calls
    assert calls[0] >= rows * 4  # the held steps in the first check
    # each row ends where q1 > 0.5 begins, kept: within 2^-30 of the step
    assert np.all(trial[:, 0] <= 0.5) and np.all(0.5 - trial[:, 0] <= 1.2 * 2.0**-30)
    assert np.isfinite(g).all()
