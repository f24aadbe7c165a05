"""Fused workspace sampling: random free-joint values, forward kinematics and grid coordinates in
one compiled loop, the samples then binned in their order (docs/workspace-methods.md).

Sample ``s`` of a draw is a pure function of the draw's key and ``s`` (a counter-based generator,
SplitMix64), so the numbers do not depend on the thread count or on how the draw is chunked.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from fta.kinematics.fk import forward_kinematics
from fta.kinematics.layout import FASTMATH, KERNEL_BLOCK
from fta.kinematics.logexp import exp, log
from fta.kinematics.trig import block_trig, sincos
from fta.measures.workspace.geometry import FreeJoints
from fta.measures.workspace.kernels import bin_range

#: Grid maps: world positions to cell coordinates (plane/voxel, meridian, sector).
CARTESIAN, MERIDIAN, SECTOR = 0, 1, 2
#: Random numbers one sample may draw (its free joints' steps, pairs for Box-Muller, one scale).
STRIDE = 64
#: Most free joints a fused draw takes (beyond, the numpy path samples).
MAX_FREE = (STRIDE - 2) // 2
_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TWO_PI = 2 * np.pi
_LN10_15 = 1.5 * np.log(10.0)


@dataclass(frozen=True, eq=False)
class GridMap:
    """How ee positions (N, 3) map to continuous cell coordinates, as one of three maps.

    ``CARTESIAN``: ``(p[:dim] - origin) / cell``. ``MERIDIAN``: ``(rho / cell, (z + R) / cell)``
    about the axis through ``c`` along ``u``. ``SECTOR``: the same and the azimuth about ``u``
    from ``ref`` (``side = u x ref``) as a third column.
    """

    kind: int
    cell: float
    dim: int = 3
    origin: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    c: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    u: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    ref: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    side: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    R: float = 0.0

    @property
    def columns(self) -> int:
        """Columns of the coordinates: the grid's axes (and the azimuth, for a sector)."""
        return self.dim if self.kind == CARTESIAN else (3 if self.kind == SECTOR else 2)

    def params(self) -> NDArray[np.float64]:
        """The map as the kernel takes it: origin, c, u, ref, side (3 each), cell, R."""
        o = np.zeros(3)
        o[: len(self.origin)] = self.origin
        return np.concatenate([o, self.c, self.u, self.ref, self.side, [self.cell, self.R]])

    def __call__(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Cell coordinates of positions ``p`` (N, 3) (the numpy path)."""
        out = np.empty((len(p), self.columns))
        grid_coords(np.ascontiguousarray(p, dtype=np.float64).T.copy(), self.kind, self.dim,
                    self.params(), out)
        return out


@njit(cache=True, inline="always")
def _uniform(key, counter):  # pragma: no cover - compiled
    """A uniform double in (0, 1]: SplitMix64 of the counter (53 bits)."""
    z = key + (counter + np.uint64(1)) * _GAMMA
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return (np.float64(z >> np.uint64(11)) + 1.0) * (1.0 / 9007199254740992.0)


# fdlibm's atan: minimax odd polynomial on |t| < 7/16 after reduction by atan(1/2), atan(1)
_AT = (3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
       -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
       6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
       -3.65315727442169155270e-02, 1.62858201153657823623e-02)
_ATAN_HALF, _ATAN_HALF_LO = 4.63647609000806093515e-01, 2.26987774529616870924e-17
_ATAN_ONE, _ATAN_ONE_LO = 7.85398163397448278999e-01, 3.06161699786838301793e-17
_PI_2, _PI = 1.57079632679489655800e00, 3.14159265358979311600e00


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def atan2(y, x):  # pragma: no cover - compiled
    """atan2 to a few ulp, branch-free so that a loop over samples vectorizes (0 at 0, 0).

    fdlibm's reduction of ``a = min / max`` in [0, 1]: ``a``, ``(2 a - 1) / (2 + a)`` or
    ``(a - 1) / (a + 1)``, written as one quotient of selected terms: a vectorized loop
    evaluates every branch, so this takes two divisions instead of three."""
    ax, ay = abs(x), abs(y)
    hi, lo = max(ax, ay), min(ax, ay)
    a = lo / hi if hi > 0.0 else 0.0  # in [0, 1]
    mid = a >= 0.4375
    top = a >= 0.6875
    num = a - 1.0 if top else (2.0 * a - 1.0 if mid else a)
    den = a + 1.0 if top else (2.0 + a if mid else 1.0)
    t = num / den
    z = t * t
    w = z * z
    s1 = z * (_AT[0] + w * (_AT[2] + w * (_AT[4] + w * (_AT[6] + w * (_AT[8] + w * _AT[10])))))
    s2 = w * (_AT[1] + w * (_AT[3] + w * (_AT[5] + w * (_AT[7] + w * _AT[9]))))
    base = _ATAN_ONE if top else _ATAN_HALF
    base_lo = _ATAN_ONE_LO if top else _ATAN_HALF_LO
    r = base - ((t * (s1 + s2) - base_lo) - t) if mid else t - t * (s1 + s2)
    r = _PI_2 - r if ay > ax else r
    r = _PI - r if x < 0.0 else r
    return -r if y < 0.0 else r


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def atan2_array(y, x, out):  # pragma: no cover - compiled
    """Elementwise :func:`atan2` of 1-D arrays (exposed for tests)."""
    for i in range(y.shape[0]):
        out[i] = atan2(y[i], x[i])


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def block_coords(ee, kind, dim, prm, out):  # pragma: no cover - compiled
    """out (3, KERNEL_BLOCK) = the grid map of the block's ee positions ee (3, KERNEL_BLOCK),
    one row per column of the coordinates. Every sample of a block, padding included, runs
    through the same vectorized loop, so a sample's coordinates do not depend on where it
    sits in its block."""
    cell = prm[15]
    if kind == CARTESIAN:
        for a in range(dim):
            for b in range(KERNEL_BLOCK):
                out[a, b] = (ee[a, b] - prm[a]) / cell
    elif kind == MERIDIAN:
        for b in range(KERNEL_BLOCK):
            out[0, b], out[1, b], _, _ = _meridian(ee, b, prm)
    else:
        for b in range(KERNEL_BLOCK):
            out[0, b], out[1, b], x, y = _meridian(ee, b, prm)
            out[2, b] = atan2(y, x)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _meridian(ee, b, prm):  # pragma: no cover - compiled
    """(rho / cell, (z + R) / cell, x, y) of sample b about the axis (c, u), x along ref."""
    d0, d1, d2 = ee[0, b] - prm[3], ee[1, b] - prm[4], ee[2, b] - prm[5]
    z = d0 * prm[6] + d1 * prm[7] + d2 * prm[8]
    x = d0 * prm[9] + d1 * prm[10] + d2 * prm[11]
    y = d0 * prm[12] + d1 * prm[13] + d2 * prm[14]
    return np.sqrt(x * x + y * y) / prm[15], (z + prm[16]) / prm[15], x, y


@njit(cache=True, fastmath=FASTMATH)
def grid_coords(ee, kind, dim, prm, out):  # pragma: no cover - compiled
    """out[s] = the grid map of ee[:, s] (3, N), block by block as :func:`draw` maps them."""
    n = ee.shape[1]
    cols = out.shape[1]
    blk = np.zeros((3, KERNEL_BLOCK))
    coords = np.empty((3, KERNEL_BLOCK))
    for s0 in range(0, n, KERNEL_BLOCK):
        cnt = min(KERNEL_BLOCK, n - s0)
        for a in range(3):
            for b in range(cnt):
                blk[a, b] = ee[a, s0 + b]
        block_coords(blk, kind, dim, prm, coords)
        for b in range(cnt):
            for a in range(cols):
                out[s0 + b, a] = coords[a, b]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def normal_pair(key, counter):  # pragma: no cover - compiled
    """Two independent standard normals from the uniforms ``counter`` and ``counter + 1``
    (Box-Muller, with the polynomial log and sin/cos: the loop over samples vectorizes)."""
    r = np.sqrt(-2.0 * log(_uniform(key, counter)))
    s, c = sincos(_TWO_PI * _uniform(key, counter + np.uint64(1)))
    return r * c, r * s


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def normals_array(key, out):  # pragma: no cover - compiled
    """out[2 i], out[2 i + 1] = :func:`normal_pair` of counter 2 i (exposed for tests)."""
    for i in range(out.shape[0] // 2):
        out[2 * i], out[2 * i + 1] = normal_pair(key, np.uint64(2 * i))


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def amplitudes_array(key, out):  # pragma: no cover - compiled
    """out[i] = the perturbation amplitude 10^U(0, 1.5) of counter i (exposed for tests)."""
    for i in range(out.shape[0]):
        out[i] = exp(_LN10_15 * _uniform(key, np.uint64(i)))


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _uniform_block(key, c0, free, lo, hi, th):  # pragma: no cover - compiled
    """th[free] = the block's uniform free-joint values in [lo, hi] (block counter c0)."""
    for a in range(free.shape[0]):
        fa, la, wa = free[a], lo[a], hi[a] - lo[a]
        for b in range(KERNEL_BLOCK):
            th[fa, b] = la + _uniform(key, c0 + np.uint64(b * STRIDE + a)) * wa


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _perturbed_block(key, c0, s0, count, seeds, ids, scale, free, lo, hi, periodic, th, amp, g,
                     g2, row):  # pragma: no cover - compiled
    """th[free] = the block's perturbations of their seeds (samples s0.., block counter c0):
    seeds[ids[s]] + a normal step times scale times 10^U(0, 1.5), wrapped or clipped into
    [lo, hi]; amp, g, g2, row (KERNEL_BLOCK,) are scratch."""
    for b in range(KERNEL_BLOCK):
        t = np.uint64(b * STRIDE + STRIDE - 1)
        amp[b] = exp(_LN10_15 * _uniform(key, c0 + t))  # 10^U(0, 1.5)
        row[b] = ids[min(s0 + b, count - 1)]
    for a in range(free.shape[0]):
        fa, la, wa = free[a], lo[a], hi[a] - lo[a]
        if a % 2 == 0:  # Box-Muller: two normals from two uniforms
            for b in range(KERNEL_BLOCK):
                g[b], g2[b] = normal_pair(key, c0 + np.uint64(b * STRIDE + a))
        else:
            for b in range(KERNEL_BLOCK):
                g[b] = g2[b]
        sa = scale[a]
        for b in range(KERNEL_BLOCK):
            th[fa, b] = seeds[row[b], a] + g[b] * sa * amp[b]
        if periodic[a]:
            for b in range(KERNEL_BLOCK):
                v = th[fa, b] - la
                th[fa, b] = la + v - wa * np.floor(v / wa)
        else:
            for b in range(KERNEL_BLOCK):
                th[fa, b] = min(max(th[fa, b], la), la + wa)


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def draw(key, first, count, lo, hi, periodic, seeds, ids, scale, free, fixed_idx, fixed_val,
         n, kinds, free_kinds, fixed_kinds, rot, trans, ee_t, kind, dim, prm, xs,
         coords):  # pragma: no cover - compiled
    """Samples first..first+count-1 of the draw ``key``: free-joint values into xs (count, k)
    and their grid coordinates into coords (count, columns).

    Without seeds (``seeds.shape[0] == 0``) uniform in [lo, hi]; otherwise sample s perturbs
    seeds[ids[s]] by a normal step times ``scale`` times 10^U(0, 1.5), full-turn joints wrapped
    into [lo, hi), the others clipped. ``free_kinds`` (``fixed_kinds``): ``kinds`` with the
    fixed (free) joints marked -1: the per-sample trigonometry skips the fixed joints, whose
    sines and cosines the same :func:`~fta.kinematics.trig.block_trig` computes once per
    thread.
    """
    k = free.shape[0]
    perturb = seeds.shape[0] > 0
    nblocks = (count + KERNEL_BLOCK - 1) // KERNEL_BLOCK
    nchunks = min(nblocks, 64)
    for chunk in prange(nchunks):
        th = np.empty((n, KERNEL_BLOCK))
        sn = np.empty((n, KERNEL_BLOCK))
        cs = np.empty((n, KERNEL_BLOCK))
        st = np.empty((12, KERNEL_BLOCK))
        ee = np.empty((3, KERNEL_BLOCK))
        jac = np.empty((6, 1, KERNEL_BLOCK))
        cc = np.empty((3, KERNEL_BLOCK))
        amp = np.empty(KERNEL_BLOCK)
        g = np.empty(KERNEL_BLOCK)
        g2 = np.empty(KERNEL_BLOCK)
        row = np.empty(KERNEL_BLOCK, np.int64)
        for a in range(fixed_idx.shape[0]):  # the fixed joints' rows, once per thread
            for b in range(KERNEL_BLOCK):
                th[fixed_idx[a], b] = fixed_val[a]
        block_trig(th, fixed_kinds, sn, cs)
        for blk in range(chunk * nblocks // nchunks, (chunk + 1) * nblocks // nchunks):
            s0 = blk * KERNEL_BLOCK
            cnt = min(KERNEL_BLOCK, count - s0)
            c0 = np.uint64(first + s0) * np.uint64(STRIDE)  # counter of the block's sample 0
            if perturb:
                _perturbed_block(key, c0, s0, count, seeds, ids, scale, free, lo, hi, periodic,
                                 th, amp, g, g2, row)
            else:
                _uniform_block(key, c0, free, lo, hi, th)
            for a in range(k):
                for b in range(cnt):
                    xs[s0 + b, a] = th[free[a], b]
            block_trig(th, free_kinds, sn, cs)
            forward_kinematics(th, sn, cs, kinds, rot, trans, ee_t, st, ee, jac, False)
            block_coords(ee, kind, dim, prm, cc)
            for b in range(cnt):
                for a in range(coords.shape[1]):
                    coords[s0 + b, a] = cc[a, b]


@njit(cache=True, parallel=True)
def bin_parallel(coords, dims, x, n0, counts, rep, arcs, narcs, reps, delta, sector,
                 nparts):  # pragma: no cover - compiled
    """:func:`~fta.measures.workspace.kernels.bin_cells` (``sector`` False) or ``bin_sector``,
    the grid split into ``nparts`` contiguous ranges of cells run in parallel: a cell's state
    depends only on the samples that land in it, in their order, so the result is the
    sequential one for any ``nparts`` and thread count. Returns the samples outside the grid."""
    d = dims.size if not sector else 2
    ncell = 1
    for a in range(d):
        ncell *= dims[a]
    outside = np.zeros(nparts, np.int64)
    for part in prange(nparts):
        first, last = part * ncell // nparts, (part + 1) * ncell // nparts
        outside[part] = bin_range(coords, dims, x, n0, counts, rep, arcs, narcs, reps, delta,
                                  sector, first, last, part == 0, np.zeros(0),
                                  np.zeros(0, np.int64))
    return outside.sum()


class FusedDraw:
    """Draws of one free-joint chain into one grid map, in chunks of bounded memory.

    Args:
        chain: the free joints (their arm must have a compiled chain: :func:`supports`).
        grid: the grid map.
        chunk: samples per kernel call.
    """

    def __init__(self, chain: FreeJoints, grid: GridMap, chunk: int) -> None:
        self.chain, self.grid, self.chunk = chain, grid, chunk
        self.kin = chain.arm.chain.z_aligned  # type: ignore[union-attr]  # see supports()
        self.free_kinds = self.kin[0].copy()
        self.free_kinds[chain._fixed_idx] = -1  # their trigonometry is computed once
        self.fixed_kinds = np.full_like(self.kin[0], -1)
        self.fixed_kinds[chain._fixed_idx] = self.kin[0][chain._fixed_idx]
        self.lo = np.ascontiguousarray(chain.limits[:, 0])
        self.hi = np.ascontiguousarray(chain.limits[:, 1])
        self.prm = grid.params()
        k = len(chain.free)
        self.xs = np.empty((chunk, k))
        self.coords = np.empty((chunk, grid.columns))
        self._none = np.empty((0, k))
        self._ids = np.empty(0, np.int64)

    def chunks(self, key: int, count: int, seeds: NDArray[np.float64] | None = None,
               ids: NDArray[np.int64] | None = None,
               scale: NDArray[np.float64] | None = None,
               ) -> Iterator[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Yield ``(xs, coords)`` views for samples 0..count-1 of draw ``key``, chunk by chunk
        (each view is overwritten by the next chunk)."""
        c = self.chain
        sd = self._none if seeds is None else np.ascontiguousarray(seeds, dtype=np.float64)
        sc = np.zeros(len(c.free)) if scale is None else np.asarray(scale, dtype=np.float64)
        kinds, rot, trans, ee_t = self.kin
        for start in range(0, count, self.chunk):
            m = min(self.chunk, count - start)
            i = self._ids if ids is None else np.ascontiguousarray(ids[start:start + m])
            xs, coords = self.xs[:m], self.coords[:m]
            draw(np.uint64(key), start, m, self.lo, self.hi, c.periodic, sd, i, sc, c._free,
                 c._fixed_idx, c._fixed_val, c.arm.n, kinds, self.free_kinds, self.fixed_kinds,
                 rot, trans, ee_t,
                 self.grid.kind, self.grid.dim, self.prm, xs, coords)
            yield xs, coords


def supports(chain: FreeJoints) -> bool:
    """Whether the fused kernel can sample ``chain`` (compiled kinematics, few free joints, no
    configurations to leave out: the exclusion test needs each configuration in Python)."""
    return (chain.arm.chain is not None and 0 < len(chain.free) <= MAX_FREE
            and chain.exclude is None)
