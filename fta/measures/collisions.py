"""What a study does with a self-collision test: which configurations it leaves out, and the
share of sampled configurations in collision for the full and the locked arm
(docs/collisions.md)."""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.collision import SelfCollision, resolve
from fta.robot import Arm
from fta.sampling import uniform

#: Uniform configurations per estimate of a share in collision (stderr <= 0.008).
FRACTION_SAMPLES = 4096
#: Most configurations whose lock-independent answers the lock-side cache keeps (1 byte each).
CACHE_CONFIGURATIONS = 1 << 22


class CollisionFilter:
    """A study's self-collision test (or none: ``collisions="off"``, every number unchanged).

    Args:
        arm: the full arm.
        passive: chain indices of the passive joints.
        collisions: ``off``, ``self`` or a :class:`~fta.collision.SelfCollision` built before.
        srdf: the SRDF for ``self`` (default: the one the arm's package ships, else automatic).
        seed: the study's seed (the shares are estimated from seeds derived from it).

    Attributes:
        test: the self-collision test, ``None`` when off.
    """

    def __init__(self, arm: Arm, passive: Sequence[int], collisions: str | SelfCollision,
                 srdf: str | Path | None, seed: int) -> None:
        self.arm, self.passive, self.seed = arm, tuple(passive), seed
        self.test = resolve(arm, collisions, srdf=srdf)
        self._shares: dict[tuple[float, ...], tuple[float, float]] = {}
        self._cache = LockSideCache(self.test, self.passive) if self.test is not None else None

    @property
    def on(self) -> bool:
        return self.test is not None

    @property
    def mode(self) -> str:
        """``off``, ``self`` or ``scene``."""
        return "off" if self.test is None else self.test.mode

    def region_options(self) -> dict[str, Any]:
        """The collision arguments of
        :func:`~fta.measures.workspace.methods.measure_region` (``exclude`` and
        ``collision``, both ``None`` when off): every measurement of a study passes the same
        two, so a workspace measured for a loss, a table or the fault-tolerant workspace is
        measured by the same method."""
        return {"exclude": self.excluded if self.on else None, "collision": self.test}

    def in_collision(self, theta: NDArray[np.float64],
                     rows: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        """Whether each chain configuration ``theta`` (N, n) is left out: (N,), or for the
        configurations ``rows`` only (the lock-side cache keys the whole block)."""
        assert self._cache is not None, "only called with collisions on"
        return self._cache.in_collision(theta, rows)

    def excluded(self, theta: NDArray[np.float64],
                 rows: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        """A workspace measurement's test (its ``exclude``): a block of samples asked for by
        ``rows`` (the lazy check of each chunk) goes through the lock-side cache, as
        :meth:`in_collision`; configurations asked for whole (``rows`` ``None``: the steps of
        the boundary pushes and descents, which never recur) go straight to the checker, in
        one call over every pair rather than two (the pairs on one side and the straddling
        ones) and without a cache entry. The answers are the same either way."""
        if rows is None:
            assert self.test is not None, "only called with collisions on"
            return self.test.check(theta)
        return self.in_collision(theta, rows)

    def share(self, values: Sequence[float] | NDArray[np.float64] | None) -> tuple[float, float]:
        """Share in collision (and its stderr) of uniform configurations of the arm locked at
        ``values`` (``None``: the full arm, every joint uniform)."""
        key = () if values is None else tuple(float(v) for v in values)
        if key not in self._shares:
            assert self.test is not None, "only called with collisions on"
            locked = () if values is None else self.passive
            active = [i for i in range(self.arm.n) if i not in locked]
            theta = np.empty((FRACTION_SAMPLES, self.arm.n))
            theta[:, active] = uniform(self.arm.limits[active], FRACTION_SAMPLES,
                                       seed=self.seed + 104729)
            theta[:, list(locked)] = key
            self._shares[key] = self.test.fraction(theta)
        return self._shares[key]

    def details(self, values: Sequence[float] | NDArray[np.float64],
                locked: tuple[float, float] | None = None) -> dict[str, Any]:
        """What a result reports: the mode, the pairs, and the shares in collision of the
        locked arm (``locked`` when the study counted them itself) and of the full arm."""
        if self.test is None:
            return {}
        lk = locked if locked is not None else self.share(values)
        full = self.share(None)
        return {"collisions": self.test.mode, "collision_source": self.test.source,
                "collision_pairs": len(self.test.pairs),
                "collision_fraction": lk[0], "collision_fraction_stderr": lk[1],
                "full_collision_fraction": full[0], "full_collision_fraction_stderr": full[1]}


class LockSideCache:
    """A self-collision test that checks the pairs a lock cannot change once per sample.

    A pair whose relative pose does not depend on the passive joints (both geometries before
    them, or both after and moved by the same of them) gives the same answer at every lock
    value. Those pairs are checked with the passive joints at the middle of their limits (so
    the answer is a function of the other coordinates alone, whatever order the locks come
    in), and the answers of each block of configurations are kept, keyed by those coordinates:
    a study that draws the same active samples for every lock (common random numbers) checks
    only the straddling pairs from the second lock on. The answers equal a plain check's
    (coal sees the same relative poses). Consecutive calls on the same block object (a
    workspace's lazy check asks for one batch of rows of its chunk at a time) reuse its key
    instead of hashing the block again, so a block must not be changed in place between calls.

    Args:
        test: the self-collision test.
        passive: chain indices of the passive joints.
    """

    def __init__(self, test: SelfCollision, passive: Sequence[int]) -> None:
        self.test, self.passive = test, list(passive)
        self.same, self.straddling = test.sides(self.passive)
        limits = test.arm.limits[self.passive]
        self._middle = limits.mean(axis=1)
        self._other = [i for i in range(test.arm.n) if i not in self.passive]
        self._blocks: OrderedDict[bytes, NDArray[np.int8]] = OrderedDict()
        self._kept = 0
        #: the block of the last call and its states (kept alive, so its id is not reused)
        self._last: tuple[NDArray[np.float64], NDArray[np.int8]] | None = None

    def in_collision(self, theta: NDArray[np.float64],
                     rows: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        """Whether each chain configuration ``theta`` (N, n) is in self-collision: (N,), or
        (len(rows),) for the configurations ``rows`` only."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        rows = np.arange(len(theta)) if rows is None else np.asarray(rows, dtype=np.int64)
        if not self.passive or not self.same:
            return self.test.check(theta[rows])
        hit = self._same_side(theta, rows)
        rest = np.flatnonzero(~hit)
        if rest.size and self.straddling:
            hit[rest] = self.test.check(theta[rows[rest]], self.straddling)
        return hit

    def _same_side(self, theta: NDArray[np.float64],
                   rows: NDArray[np.int64]) -> NDArray[np.bool_]:
        """The lock-independent pairs' answers at ``rows`` of block ``theta``, from the cache
        where known (states: -1 unknown, 0 clear, 1 in collision)."""
        if self._last is not None and self._last[0] is theta:
            state = self._last[1]
        else:
            state = self._block_states(theta)
            self._last = (theta, state)
        need = rows[state[rows] < 0]
        if need.size:
            canonical = np.array(theta[need], dtype=float)
            canonical[:, self.passive] = self._middle
            state[need] = self.test.check(canonical, self.same)
        return state[rows] == 1

    def _block_states(self, theta: NDArray[np.float64]) -> NDArray[np.int8]:
        """The states kept for block ``theta``, keyed by a hash of its other coordinates (a new
        block's all unknown; the oldest blocks dropped beyond :data:`CACHE_CONFIGURATIONS`)."""
        other = np.ascontiguousarray(theta[:, self._other])
        key = hashlib.blake2b(other.tobytes(), digest_size=20,
                              person=str(other.shape).encode()[:16]).digest()
        state = self._blocks.get(key)
        if state is None:
            state = np.full(len(theta), -1, np.int8)
            self._blocks[key] = state
            self._kept += len(state)
            while self._kept > CACHE_CONFIGURATIONS and len(self._blocks) > 1:
                self._kept -= len(self._blocks.popitem(last=False)[1])
        self._blocks.move_to_end(key)
        return state
