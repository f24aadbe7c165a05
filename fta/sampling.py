"""Random configurations of the active joints: uniform within limits (Eq. 3), seeded."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fta.errors import OptionError

#: Upper bound on one request, so a typo (``--samples 1e12``) is refused instead of tried.
MAX_SAMPLES = 200_000_000


def check_samples(samples: int) -> int:
    """Validate a sample count; a clear error for <= 0 or absurdly large counts."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)):
        raise OptionError(f"samples must be a positive integer; got {samples!r}")
    if samples <= 0:
        raise OptionError(f"samples must be a positive integer; got {samples}")
    if samples > MAX_SAMPLES:
        raise OptionError(
            f"samples {samples:,} is more than {MAX_SAMPLES:,}: at ~5 M configurations/s that "
            f"is over {samples / 5e6 / 60:.0f} min per estimate; use fewer samples"
        )
    return int(samples)


def generator(seed: int | np.random.Generator | None) -> np.random.Generator:
    """A numpy Generator from a seed (same seed, same numbers)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                             or seed < 0):
        raise OptionError(f"seed must be a non-negative integer; got {seed!r}")
    return np.random.default_rng(seed)


def uniform(
    limits: NDArray[np.float64], samples: int, seed: int | np.random.Generator | None
) -> NDArray[np.float64]:
    """``samples`` configurations uniform in the box ``limits`` (k, 2): shape (samples, k)."""
    limits = np.asarray(limits, dtype=float).reshape(-1, 2)
    u = generator(seed).random((check_samples(samples), limits.shape[0]))
    return limits[:, 0] + u * (limits[:, 1] - limits[:, 0])
