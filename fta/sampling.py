"""Random configurations of the active joints: uniform within limits (Eq. 3), seeded."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from fta.errors import OptionError

#: Upper bound on one request, so a typo (``--samples 1e12``) is refused instead of tried.
MAX_SAMPLES = 200_000_000
#: Samples per second per core assumed for a count no measure names (each measure has its own
#: rate): the fastest measure's, so the refusal never overstates the time.
GENERIC_RATE = 2e6


def _duration(seconds: float) -> str:
    for unit, size in (("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= size:
            return f"{seconds / size:.0f} {unit}"
    return f"{seconds:.0f} s"


def check_samples(samples: int, *, rate: float = GENERIC_RATE, what: str = "fta") -> int:
    """Validate a sample count: a clear error for <= 0 or absurdly large counts.

    Args:
        samples: the count.
        rate: samples per second per core of the computation that will use them.
        what: that computation, for the message (e.g. ``"the workspace measure"``).

    Raises:
        OptionError: not a positive integer, or more than :data:`MAX_SAMPLES`.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)):
        raise OptionError(f"samples must be a positive integer; got {samples!r}",
                          option="samples", value=samples)
    if samples <= 0:
        raise OptionError(f"samples must be a positive integer; got {samples}",
                          option="samples", value=samples)
    if samples > MAX_SAMPLES:
        raise OptionError(
            f"samples {samples:,} is more than {MAX_SAMPLES:,}: {what} evaluates about "
            f"{rate / 1e6:g} M samples/s per core, so one estimate would take about "
            f"{_duration(samples / rate)} (fta best and fta table make one per lock value); "
            "use fewer samples", option="samples", value=samples,
        )
    return int(samples)


def check_tolerance(tolerance: float | None) -> float | None:
    """A target standard error: ``None`` (a fixed sample count) or a number in (0, 1).

    Raises:
        OptionError: anything else, naming the value.
    """
    if tolerance is None:
        return None
    ok = not isinstance(tolerance, bool) and isinstance(tolerance, (int, float, np.floating))
    if not ok or not (0.0 < float(tolerance) < 1.0):
        raise OptionError(f"tolerance must be a standard error in (0, 1), e.g. 0.0015; got "
                          f"{tolerance!r}", option="tolerance", value=tolerance)
    return float(tolerance)


def generator(seed: int | np.random.Generator | None) -> np.random.Generator:
    """A numpy Generator from a seed (same seed, same numbers)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                             or seed < 0):
        raise OptionError(f"seed must be a non-negative integer; got {seed!r}",
                          option="seed", value=seed)
    return np.random.default_rng(seed)


def uniform(
    limits: NDArray[np.float64], samples: int, seed: int | np.random.Generator | None
) -> NDArray[np.float64]:
    """``samples`` configurations uniform in the box ``limits`` (k, 2): shape (samples, k)."""
    limits = np.asarray(limits, dtype=float).reshape(-1, 2)
    u = generator(seed).random((check_samples(samples), limits.shape[0]))
    return limits[:, 0] + u * (limits[:, 1] - limits[:, 0])


#: Samples per block of a :class:`SampleStream`.
STREAM_BLOCK = 1 << 16
#: Streams smaller than this keep their blocks in memory instead of regenerating them.
CACHE_BYTES = 64 * 2**20


class SampleStream:
    """Active-joint samples, uniform in ``limits``, delivered in blocks of :data:`STREAM_BLOCK`.

    Block ``b`` is drawn from ``default_rng([seed, b])``, so every pass yields the same samples
    (common random numbers across lock values) for any worker count, while memory stays bounded:
    a large stream is regenerated on each pass instead of being held. A small one keeps the
    blocks a pass has drawn, so a pass that stops early (a tolerance run) draws no more.
    """

    def __init__(self, limits: NDArray[np.float64], samples: int, seed: int,
                 block: int = STREAM_BLOCK) -> None:
        generator(seed)  # validates the seed
        self.limits = np.asarray(limits, dtype=float).reshape(-1, 2)
        self.samples = check_samples(samples)
        self.seed = int(seed)
        self.block = block
        self._cache: list[NDArray[np.float64]] | None = None
        if self.samples * max(1, len(self.limits)) * 8 <= CACHE_BYTES:
            self._cache = []

    def _block(self, b: int) -> NDArray[np.float64]:
        lo, span = self.limits[:, 0], self.limits[:, 1] - self.limits[:, 0]
        size = min(self.block, self.samples - b * self.block)
        return lo + np.random.default_rng([self.seed, b]).random((size, len(self.limits))) * span

    def __iter__(self) -> Iterator[NDArray[np.float64]]:
        for b in range(-(-self.samples // self.block)):
            if self._cache is None:
                yield self._block(b)
                continue
            if b == len(self._cache):
                self._cache.append(self._block(b))
            yield self._cache[b]


class Mean:
    """Running mean and standard error of the finite values pushed (NaN values are skipped)."""

    def __init__(self) -> None:
        self.count, self.total, self.total_sq = 0, 0.0, 0.0
        self._shift: float | None = None  # shifted sums keep the variance accurate

    def push(self, values: NDArray[np.float64]) -> None:
        v = values[np.isfinite(values)]
        if v.size == 0:
            return
        if self._shift is None:
            self._shift = float(v[0])
        d = v - self._shift
        self.count += v.size
        self.total += float(d.sum())
        # not d @ d: BLAS splits a long dot product across its threads, so its last bits
        # would depend on the thread count (Dask workers run BLAS with one thread)
        self.total_sq += float(np.sum(d * d))

    @property
    def mean(self) -> float:
        return float("nan") if self._shift is None else self._shift + self.total / self.count

    @property
    def stderr(self) -> float:
        if self.count < 2:
            return float("nan") if self.count == 0 else float("inf")
        var = (self.total_sq - self.total**2 / self.count) / (self.count - 1)
        return float(np.sqrt(max(var, 0.0) / self.count))
