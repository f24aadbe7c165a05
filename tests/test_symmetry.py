"""Mirror symmetries of the kinematics (fta.measures.symmetry): found where they are exact,
never where a limit or an offset breaks them, and a lock measured once with its mirror image.

Truths from outside the code under test: Pinocchio's forward kinematics and Jacobians (an
isometry keeps every pairwise distance; singular values compared directly), closed-form
workspaces and a one-dimensional quadrature of a planar arm's manipulability.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from arms import chain_urdf, chord, planar_radii, planar_urdf, write, yaw_pitch_urdf
from scipy import integrate

import fta
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.symmetry import canonical_lock, passive_patterns, position_mirrors, snap
from fta.measures.workspace import WorkspaceStudy

PANDA_MIRROR = (-1, 1, -1, 1, -1, 1, -1)


def _pin_positions(arm: fta.Arm, theta: np.ndarray) -> np.ndarray:
    """End-effector positions straight from Pinocchio."""
    data = arm.model.createData()
    out = []
    for q in arm.configuration(theta):
        pin.forwardKinematics(arm.model, data, q)
        out.append(pin.updateFramePlacement(arm.model, data, arm.ee_frame_id).translation.copy())
    return np.array(out)


def _distances(p: np.ndarray) -> np.ndarray:
    return np.linalg.norm(p[:, None] - p[None], axis=-1)


def test_pinocchio_shows_the_panda_mirror_and_fta_finds_it(panda):
    theta = fta.sampling.uniform(panda.limits, 40, seed=5)
    p = _pin_positions(panda, theta)
    q = _pin_positions(panda, theta * np.array(PANDA_MIRROR))
    # the reflection y -> -y of the world (the zero pose lies in the xz plane)
    np.testing.assert_allclose(q, p * [1, -1, 1], atol=1e-12)
    group = position_mirrors(panda, 3)
    assert PANDA_MIRROR in group
    # joint 2 alone (symmetric limits too) is no mirror: Pinocchio's distances change
    flip2 = np.ones(7)
    flip2[1] = -1
    assert np.abs(_distances(_pin_positions(panda, theta * flip2)) - _distances(p)).max() > 0.01
    assert tuple(flip2.astype(int)) not in group


def test_the_mirrored_panda_jacobian_keeps_every_locked_singular_value(panda):
    """Spatial task rows, joint 3 deleted (locked): the singular values at q and M q agree."""
    theta = fta.sampling.uniform(panda.limits, 20, seed=6)
    m = np.array(PANDA_MIRROR, dtype=float)
    J = fta.kinematics.pinocchio_jacobians(panda, theta)
    Jm = fta.kinematics.pinocchio_jacobians(panda, theta * m)
    for cols in ([0, 1, 3, 4, 5, 6], list(range(7))):
        s = np.linalg.svd(J[:, :, cols], compute_uv=False)
        sm = np.linalg.svd(Jm[:, :, cols], compute_uv=False)
        np.testing.assert_allclose(sm, s, rtol=1e-10, atol=1e-12)
    study = ManipulabilityStudy(panda, ["panda_joint3"], samples=4096, seed=1)
    assert study.mirrors == ((1,), (-1,))
    assert ManipulabilityStudy(panda, ["panda_joint2"], samples=4096, seed=1).mirrors == ((1,),)


def test_a_lock_and_its_mirror_share_one_measurement_in_any_order(panda):
    t = np.linspace(*panda.limits[2], 73)  # not exactly antisymmetric: an ulp apart
    assert np.any(t + t[::-1] != 0.0)
    first = WorkspaceStudy(panda, ["panda_joint3"], samples=20_000, seed=4)
    a = first.losses(np.array([[t[10]], [t[62]], [-t[10]]]))
    second = WorkspaceStudy(panda, ["panda_joint3"], samples=20_000, seed=4)
    b = second.losses(np.array([[-t[62]], [t[10]]]))
    assert a[0][0] == a[0][1] == a[0][2] == b[0][0] == b[0][1]
    assert a[1][0] == b[1][0]
    assert len(first._sizes) == 1 and len(second._sizes) == 1
    # a joint no mirror flips keeps its value exactly (no rounding)
    study = WorkspaceStudy(panda, ["panda_joint4"], samples=20_000, seed=4)
    assert study.lock_key([-1.2345678901234567]) == (-1.2345678901234567,)


def test_canonical_lock_is_one_per_orbit():
    patterns = ((1, 1), (-1, 1), (1, -1), (-1, -1))
    v = (0.3, -2.1)
    keys = {canonical_lock((x * a, y * b), patterns) for x, y in [v] for a, b in patterns}
    assert keys == {(snap(0.3), snap(2.1))}
    assert canonical_lock((0.0, -0.5), ((1, 1), (-1, -1))) == (0.0, snap(0.5))
    assert str(canonical_lock((-0.0,), ((1,), (-1,)))[0]) == "0.0"  # one key for +-0
    assert canonical_lock((0.25, -0.5), ((1, 1),)) == (0.25, -0.5)  # identity: untouched
    assert snap(-1.1) == -snap(1.1) and abs(snap(1.1) - 1.1) <= 2.0**-41


LINKS = [0.5, 0.3, 0.2]


def _planar_locked_loss(links: list[float], q2: float) -> float:
    """Yoshikawa loss of the planar 3R (x, y rows) with joint 2 locked at q2: the mean over
    q3 of 1 - |D13| / sqrt(D12^2 + D13^2 + D23^2), D_jk the 2x2 minors of the Jacobian in
    closed form (q1 only turns the arm)."""
    a, b, c = links

    def ratio(q3: float) -> float:
        d12 = a * b * math.sin(q2) + a * c * math.sin(q2 + q3)
        d13 = a * c * math.sin(q2 + q3) + b * c * math.sin(q3)
        d23 = b * c * math.sin(q3)
        return abs(d13) / math.sqrt(d12**2 + d13**2 + d23**2)

    mean, _ = integrate.quad(ratio, -math.pi, math.pi, limit=200, points=[0.0])
    return 1.0 - mean / (2 * math.pi)


def test_a_planar_arm_s_mirrored_locks_match_the_closed_forms(tmp_path):
    """Planar 3R, full ranges: q -> -q is the reflection of the plane, so joint 2 locked at
    -t has the workspace and the manipulability of +t (closed forms in cos t and a
    quadrature); the study measures -t at its mirror image +t and gets the truth at -t."""
    arm = fta.load(write(tmp_path, planar_urdf(LINKS), "p3"))
    assert position_mirrors(arm, 2) == ((1, 1, 1), (-1, -1, -1))
    r_in, r_out = planar_radii(LINKS)
    full = math.pi * (r_out**2 - r_in**2)
    ws = WorkspaceStudy(arm, ["j2"], samples=20_000, seed=2)
    man = ManipulabilityStudy(arm, ["j2"], samples=40_000, seed=2)
    for t in (0.7, 2.2):
        r = chord(LINKS[0], LINKS[1], -t)
        area = math.pi * ((r + LINKS[2]) ** 2 - max(0.0, r - LINKS[2]) ** 2)
        loss, err = ws.losses(np.array([[-t], [t]]))
        assert loss[0] == loss[1]
        assert abs(loss[0] - (1 - area / full)) <= 1e-6
        loss, err = man.losses(np.array([[-t], [t]]))
        assert loss[0] == loss[1] and err[0] == err[1]
        truth = _planar_locked_loss(LINKS, -t)
        assert abs(truth - _planar_locked_loss(LINKS, t)) <= 1e-9  # symmetric by construction
        assert abs(loss[0] - truth) <= 4 * err[0]


def test_an_asymmetric_limit_or_an_offset_is_no_mirror(tmp_path):
    """A mirror needs the flipped joints' limits symmetric and the kinematics to map by an
    isometry: a pitch limit of (-pi, 2.5) rules the pitch flips out; a first pitch axis off
    the yaw axis in x and y breaks every one (Pinocchio's pairwise distances change)."""
    sym = fta.load(write(tmp_path, yaw_pitch_urdf([0.4, 0.3]), "yp"))
    assert (-1, 1, 1) in position_mirrors(sym, 3) and (-1, -1, -1) in position_mirrors(sym, 3)
    limited = chain_urdf([("yaw", "revolute", "0 0 0", "0 0 1", -math.pi, math.pi),
                          ("p1", "revolute", "0 0 0.1", "0 1 0", -math.pi, 2.5),
                          ("p2", "revolute", "0 0 0.4", "0 1 0", -math.pi, math.pi)],
                         "0 0 0.3", name="limited")
    arm = fta.load(write(tmp_path, limited, "limited"))
    assert all(g[1] == 1 for g in position_mirrors(arm, 3))
    offset = chain_urdf([("yaw", "revolute", "0 0 0", "0 0 1", -math.pi, math.pi),
                         ("p1", "revolute", "0.05 0.05 0.1", "0 1 0", -math.pi, math.pi),
                         ("p2", "revolute", "0 0 0.4", "0 1 0", -math.pi, math.pi)],
                        "0 0 0.3", name="offset")
    arm = fta.load(write(tmp_path, offset, "offset"))
    theta = fta.sampling.uniform(arm.limits, 30, seed=8)
    d = _distances(_pin_positions(arm, theta))
    for signs in [(-1, 1, 1), (1, -1, -1), (-1, -1, -1), (1, -1, 1), (1, 1, -1)]:
        moved = _distances(_pin_positions(arm, theta * np.array(signs)))
        assert np.abs(moved - d).max() > 1e-3  # no isometry maps one set onto the other
    assert position_mirrors(arm, 3) == ((1, 1, 1),)
    assert WorkspaceStudy(arm, ["p1"], samples=20_000, seed=1).mirrors == ((1,),)


def test_collisions_turn_the_mirrors_off(panda):
    study = WorkspaceStudy(panda, ["panda_joint3"], samples=20_000, seed=1, collisions="self")
    assert study.mirrors == ()
    assert passive_patterns(position_mirrors(panda, 3), (2,)) == ((1,), (-1,))
