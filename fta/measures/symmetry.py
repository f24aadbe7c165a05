"""Exact mirror symmetries of an arm's kinematics, so that a lock and its mirror image are
measured once.

A sign vector ``M`` (one +1 or -1 per chain joint, -1 only on joints whose limits are
symmetric about zero) is a *mirror* of the positions when ``FK(M q) = S FK(q) + b`` for one
orthogonal map ``S`` and one offset ``b``, at every configuration ``q`` (Panda: a reflection of
the world in the plane of its zero pose maps ``q`` to ``diag(-1, 1, -1, 1, -1, 1, -1) q``: the
joints turning about axes that lie in the mirror plane change sign). The workspace with the
passive joints locked at ``v`` and at ``M v`` are then congruent (the active joints' box maps
onto itself), so their sizes are equal. It is a mirror of the Jacobians when
``J(M q) diag(M) = D J(q)`` for one orthogonal ``D`` on the task rows: the locked Jacobians'
singular values, hence every manipulability index and its loss, are then equal too.

Mirrors are found from the kinematics, never from names: every candidate sign vector is
tested at random configurations on Pinocchio's forward kinematics (an orthogonal Procrustes
fit whose residual must be round-off). The accepted ones, closed under products, form a group;
a lock's canonical representative (:func:`canonical_lock`) is the largest of its images, so the
value measured for a lock depends only on its orbit, whatever was evaluated before.

References:
    Bergerman & Xu, "Dexterity of underactuated manipulators" (the losses being compared).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from fta.kinematics import pinocchio_jacobians, pinocchio_positions, unit_free
from fta.robot import Arm
from fta.sampling import uniform

#: A joint's limits are symmetric about zero when ``|lower + upper|`` is at most this share of
#: its range (the sign flip then maps the limits onto themselves up to round-off).
SYMMETRIC_LIMITS_RTOL = 1e-12
#: A mirror's fit residual must be at most this share of the arm's characteristic length
#: (positions) or of the largest Jacobian entry: round-off, not a near-symmetry.
FIT_RTOL = 1e-9
#: Configurations each candidate is tested at (random in the limits, fixed seed).
TEST_CONFIGURATIONS = 48
TEST_SEED = 20261220
#: Lock values of a mirrored joint are rounded to multiples of 2^-LOCK_BITS (rad or m,
#: about 1e-12) before the canonical image is chosen: a grid value and its mirror image that
#: differ by a unit in the last place (``linspace`` is not exactly antisymmetric) then share
#: one measurement, and the negation of a rounded value is exact.
LOCK_BITS = 40
#: The most joints with symmetric limits whose sign patterns are all tried (2^k candidates).
MAX_FLIPPABLE = 12

SignVector = tuple[int, ...]


def flippable_joints(arm: Arm) -> tuple[int, ...]:
    """Chain indices of the joints whose limits are symmetric about zero.

    Args:
        arm: the arm.

    Returns:
        The indices, ascending.
    """
    lim = arm.limits
    span = lim[:, 1] - lim[:, 0]
    return tuple(int(i) for i in np.flatnonzero(
        np.abs(lim[:, 0] + lim[:, 1]) <= SYMMETRIC_LIMITS_RTOL * span))


def candidates(arm: Arm) -> list[SignVector]:
    """Every sign vector other than the identity that flips only joints with symmetric limits
    (none when more than :data:`MAX_FLIPPABLE` joints could flip)."""
    flip = flippable_joints(arm)
    if len(flip) > MAX_FLIPPABLE:
        return []
    out = []
    for pattern in itertools.product((1, -1), repeat=len(flip)):
        if -1 not in pattern:
            continue
        signs = [1] * arm.n
        for i, s in zip(flip, pattern, strict=True):
            signs[i] = s
        out.append(tuple(signs))
    return out


def orthogonal_fit(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The residual of the best orthogonal map ``R`` (either determinant) with ``a ~ b R``
    (orthogonal Procrustes on the rows).

    Args:
        a, b: (N, d) matrices.

    Returns:
        ``max |a - b R|``.
    """
    u, _, vt = np.linalg.svd(b.T @ a)
    return float(np.max(np.abs(a - b @ (u @ vt))))


def _closure(found: Sequence[SignVector], n: int) -> tuple[SignVector, ...]:
    """The group the sign vectors ``found`` generate, identity first."""
    group = {tuple([1] * n)}
    frontier = set(group)
    while frontier:
        new = {tuple(x * y for x, y in zip(g, f, strict=True)) for g in frontier for f in found}
        frontier = new - group
        group |= frontier
    return tuple(sorted(group, reverse=True))


def position_mirrors(arm: Arm, dim: int) -> tuple[SignVector, ...]:
    """The group of sign vectors under which the end-effector positions (the first ``dim``
    coordinates of the arm frame: a planar arm moves in its xy) map by one isometry.

    Args:
        arm: the arm.
        dim: 2 (planar task) or 3.

    Returns:
        The group, identity first (only the identity: no mirror).
    """
    key = ("position_mirrors", dim)
    cache = arm.__dict__.setdefault("_fta_mirrors", {})
    if key not in cache:
        theta = uniform(arm.limits, TEST_CONFIGURATIONS, seed=TEST_SEED)
        p = pinocchio_positions(arm, theta)[:, :dim]
        pc = p - p.mean(axis=0)
        tol = FIT_RTOL * arm.characteristic_length
        found = []
        if np.linalg.svd(pc, compute_uv=False)[-1] > 1e3 * tol:  # points span the task space
            for signs in candidates(arm):
                q = pinocchio_positions(arm, theta * np.array(signs))[:, :dim]
                if orthogonal_fit(q - q.mean(axis=0), pc) <= tol:
                    found.append(signs)
        cache[key] = _closure(found, arm.n)
    return cache[key]


def jacobian_mirrors(arm: Arm, rows: Sequence[int], length_scale: float,
                     jacobians: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None
                     ) -> tuple[SignVector, ...]:
    """The group of sign vectors ``M`` with ``J(M q) diag(M) = D J(q)`` for one orthogonal
    ``D`` on the unit-free task rows ``rows``: every locked Jacobian's singular values are then
    the same at ``q`` and ``M q``.

    Args:
        arm: the arm.
        rows: the task rows.
        length_scale: the characteristic length the Jacobian is made unit-free with.
        jacobians: configurations (N, n) -> unit-free task-row Jacobians (default: Pinocchio's).

    Returns:
        The group, identity first.
    """
    key = ("jacobian_mirrors", tuple(rows), float(length_scale))
    cache = arm.__dict__.setdefault("_fta_mirrors", {})
    if key in cache:
        return cache[key]

    def unit_free_jacobians(theta: NDArray[np.float64]) -> NDArray[np.float64]:
        if jacobians is not None:
            return jacobians(theta)
        return unit_free(pinocchio_jacobians(arm, theta, rows), rows, arm.prismatic,
                         length_scale)

    theta = uniform(arm.limits, TEST_CONFIGURATIONS, seed=TEST_SEED)
    b = np.concatenate(list(unit_free_jacobians(theta)), axis=1).T  # (N n, m): columns as rows
    tol = FIT_RTOL * float(np.max(np.abs(b)))
    found = []
    for signs in candidates(arm):
        m = np.array(signs, dtype=float)
        a = np.concatenate(list(unit_free_jacobians(theta * m) * m), axis=1).T
        if orthogonal_fit(a, b) <= tol:
            found.append(signs)
    cache[key] = _closure(found, arm.n)
    return cache[key]


def passive_patterns(group: Sequence[SignVector], passive: Sequence[int]
                     ) -> tuple[tuple[int, ...], ...]:
    """The distinct sign patterns a mirror group puts on the ``passive`` joints (the identity's
    first); only the identity when no mirror flips a passive joint."""
    out: list[tuple[int, ...]] = []
    for g in group:
        p = tuple(g[i] for i in passive)
        if p not in out:
            out.append(p)
    return tuple(out)


def snap(value: float) -> float:
    """``value`` rounded to a multiple of 2^-:data:`LOCK_BITS` (exact in floating point, and
    ``snap(-x) == -snap(x)``)."""
    return float(np.rint(value * 2.0**LOCK_BITS) / 2.0**LOCK_BITS)


def canonical_lock(values: Sequence[float] | NDArray[np.float64],
                   patterns: Sequence[tuple[int, ...]]) -> tuple[float, ...]:
    """The representative of lock ``values`` (one per passive joint) among its mirror images
    ``patterns`` (:func:`passive_patterns`): the lexicographically largest. Components some
    pattern flips are first rounded (:func:`snap`); with only the identity, ``values`` as they
    are. Every image of a lock has the same representative.

    Args:
        values: the lock values.
        patterns: sign patterns on the passive joints, a group.

    Returns:
        The canonical lock values.
    """
    v = [float(x) for x in values]
    flipped = [any(p[k] < 0 for p in patterns) for k in range(len(v))]
    if not any(flipped):
        return tuple(v)
    v = [snap(x) if f else x for x, f in zip(v, flipped, strict=True)]
    # 0.0 * -1 is -0.0, which compares equal to 0.0: normalized below so keys are one float
    images = [tuple(x * s + 0.0 for x, s in zip(v, p, strict=True)) for p in patterns]
    return max(images)
