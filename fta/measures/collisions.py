"""What a study does with a self-collision test: which configurations it leaves out, and the
share of sampled configurations in collision for the full and the locked arm
(docs/collisions.md)."""

from __future__ import annotations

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

    @property
    def on(self) -> bool:
        return self.test is not None

    def in_collision(self, theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N,) whether each chain configuration (N, n) is left out."""
        assert self.test is not None, "only called with collisions on"
        return self.test.in_collision(theta)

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
        return {"collisions": "self", "collision_source": self.test.source,
                "collision_pairs": len(self.test.pairs),
                "collision_fraction": lk[0], "collision_fraction_stderr": lk[1],
                "full_collision_fraction": full[0], "full_collision_fraction_stderr": full[1]}
