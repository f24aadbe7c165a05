"""Compiled batch kinematics of a :class:`Chain`: ee positions, Jacobians, locked-column ratios.

Each function checks its arguments, then one parallel driver runs the block kernels over the
``(N, n)`` joint coordinates. Results do not depend on the batch, the block position or the
number of workers. How the kernels work: ``docs/kinematics-engine.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from fta.kinematics.chain import Chain
from fta.kinematics.fk import forward_kinematics, gather
from fta.kinematics.layout import FASTMATH, KERNEL_BLOCK
from fta.kinematics.ratios import cholesky, det_identity_minus_gram, solve_column
from fta.kinematics.trig import block_trig

__all__ = [
    "check_columns",
    "check_rows",
    "check_theta",
    "jacobians",
    "locked_ratio",
    "positions",
    "run_blocks",
]

_POSITIONS, _JACOBIANS, _LOCKED = 0, 1, 2


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def _run(theta, kinds, rot, trans, ee_t, nchunks, mode, rows, passive, out_pos, out_jac, out_w,
         out_ratio):
    """Drive the block kernels over theta (N, n) in ``nchunks`` parallel chunks of blocks."""
    N, n = theta.shape
    m = rows.shape[0]
    k = passive.shape[0]
    structural_zero = mode == _LOCKED and n - k < m
    nblocks = (N + KERNEL_BLOCK - 1) // KERNEL_BLOCK
    for chunk in prange(nchunks):
        th = np.empty((n, KERNEL_BLOCK))
        sn = np.empty((n, KERNEL_BLOCK))
        cs = np.empty((n, KERNEL_BLOCK))
        st = np.empty((12, KERNEL_BLOCK))
        ee = np.empty((3, KERNEL_BLOCK))
        jac = np.empty((6, n, KERNEL_BLOCK))
        gram = np.empty((m, m, KERNEL_BLOCK))
        chol = np.empty((m, m, KERNEL_BLOCK))
        inv_diag = np.empty((m, KERNEL_BLOCK))
        x = np.empty((m, KERNEL_BLOCK))
        trace_inv = np.empty(KERNEL_BLOCK)
        w = np.empty(KERNEL_BLOCK)
        singular = np.empty(KERNEL_BLOCK, dtype=np.bool_)
        y = np.empty((max(k, 1), m, KERNEL_BLOCK))
        mk = np.empty((k, k, KERNEL_BLOCK))
        det = np.empty(KERNEL_BLOCK)
        for blk in range(chunk * nblocks // nchunks, (chunk + 1) * nblocks // nchunks):
            s0 = blk * KERNEL_BLOCK
            cnt = min(KERNEL_BLOCK, N - s0)
            gather(theta, s0, cnt, th)
            block_trig(th, kinds, sn, cs)
            forward_kinematics(th, sn, cs, kinds, rot, trans, ee_t, st, ee, jac,
                               mode != _POSITIONS)
            if mode == _POSITIONS:
                for b in range(cnt):
                    for i in range(3):
                        out_pos[s0 + b, i] = ee[i, b]
                continue
            if mode == _JACOBIANS:
                for b in range(cnt):
                    for p in range(m):
                        for j in range(n):
                            out_jac[s0 + b, p, j] = jac[rows[p], j, b]
                continue
            cholesky(jac, rows, gram, chol, inv_diag, x, trace_inv, w, singular)
            for b in range(cnt):
                out_w[s0 + b] = w[b]
            if structural_zero:
                for b in range(KERNEL_BLOCK):
                    det[b] = 0.0
            else:
                for a in range(k):
                    solve_column(jac, rows, passive[a], chol, inv_diag, y[a])
                det_identity_minus_gram(y[:k], mk, det)
            for b in range(cnt):
                out_ratio[s0 + b] = np.nan if singular[b] else np.sqrt(det[b])


_EMPTY2 = np.empty((0, 0))
_EMPTY3 = np.empty((0, 0, 0))
_EMPTY1 = np.empty(0)
_NO_PASSIVE = np.empty(0, dtype=np.int64)


def check_theta(chain: Chain, theta: NDArray) -> NDArray[np.float64]:
    """``theta`` as a C-contiguous float array of shape ``(N, chain.n)``, all finite."""
    arr = np.asarray(theta)
    if arr.ndim != 2 or arr.shape[1] != chain.n:
        raise ValueError(
            f"theta must have shape (N, {chain.n}) for a {chain.n}-joint chain; "
            f"got shape {arr.shape}"
        )
    try:
        arr = np.ascontiguousarray(arr, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"theta of shape {arr.shape} is not numeric (dtype {arr.dtype})") from None
    if not np.isfinite(arr).all():
        raise ValueError(f"theta of shape {arr.shape} contains non-finite values")
    return arr


def check_rows(rows: Sequence[int]) -> NDArray[np.int64]:
    """Distinct Jacobian rows in 0..5, as an int64 array."""
    r = np.array(list(rows), dtype=np.int64).reshape(-1)
    if r.size == 0 or len(set(r.tolist())) != r.size or r.min() < 0 or r.max() > 5:
        raise ValueError(f"rows must be distinct Jacobian rows in 0..5; got {list(rows)}")
    return r


def check_columns(chain: Chain, passive: Sequence[int]) -> NDArray[np.int64]:
    """Distinct Jacobian columns (chain indices) of the passive joints, as an int64 array."""
    p = np.array(list(passive), dtype=np.int64).reshape(-1)
    if len(set(p.tolist())) != p.size or (p.size and (p.min() < 0 or p.max() >= chain.n)):
        raise ValueError(
            f"passive must be distinct column indices in 0..{chain.n - 1}; got {list(passive)}"
        )
    return p


def run_blocks(driver: Callable[..., None], chain: Chain, theta: NDArray, *args: object,
               workers: int | None) -> None:
    """Call ``driver(theta, kinds, rot, trans, ee_t, nchunks, *args)`` on ``workers`` threads.

    ``driver`` is a parallel numba function looping over ``nchunks`` chunks of
    :data:`~fta.kinematics.layout.KERNEL_BLOCK`-sample blocks of a checked ``theta``; the
    chain's z-aligned placements are passed as ``kinds, rot, trans, ee_t``.
    """
    if theta.shape[0] == 0:
        return
    available = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]  # set at runtime
    if workers is None:  # the process's setting: a table worker keeps to its share of cores
        workers = numba.get_num_threads()
    elif int(workers) < 1:
        raise ValueError(f"workers must be a positive integer or None; got {workers}")
    workers = min(int(workers), available)
    nblocks = -(-theta.shape[0] // KERNEL_BLOCK)
    nchunks = min(nblocks, 4 * workers)
    kinds, rot, trans, ee_t = chain.z_aligned
    previous = numba.get_num_threads()
    numba.set_num_threads(workers)
    try:
        driver(theta, kinds, rot, trans, ee_t, nchunks, *args)
    finally:
        numba.set_num_threads(previous)


def positions(chain: Chain, theta: NDArray, *, workers: int | None = None) -> NDArray[np.float64]:
    """End-effector origin positions in the world (root) frame.

    Args:
        chain: the serial chain.
        theta: ``(N, n)`` joint coordinates: angle (rad) for revolute/continuous joints,
            displacement (m) for prismatic ones.
        workers: threads to use; ``None`` uses all cores. Results do not depend on it.

    Returns:
        ``(N, 3)`` positions.
    """
    th = check_theta(chain, theta)
    out = np.empty((th.shape[0], 3))
    run_blocks(_run, chain, th, _POSITIONS, np.arange(6), _NO_PASSIVE, out, _EMPTY3, _EMPTY1,
               _EMPTY1, workers=workers)
    return out


def jacobians(
    chain: Chain, theta: NDArray, rows: Sequence[int] = range(6), *, workers: int | None = None
) -> NDArray[np.float64]:
    """End-effector frame Jacobians, Pinocchio's ``LOCAL_WORLD_ALIGNED`` convention.

    Rows 0-2 are the linear velocity of the ee origin in world axes, rows 3-5 the angular
    velocity in world axes; ``rows`` selects (and orders) the rows returned.

    Returns:
        ``(N, len(rows), n)`` Jacobians.
    """
    th = check_theta(chain, theta)
    r = check_rows(rows)
    out = np.empty((th.shape[0], r.size, chain.n))
    run_blocks(_run, chain, th, _JACOBIANS, r, _NO_PASSIVE, _EMPTY2, out, _EMPTY1, _EMPTY1,
               workers=workers)
    return out


def locked_ratio(
    chain: Chain,
    theta: NDArray,
    passive: Sequence[int],
    rows: Sequence[int] = range(6),
    *,
    workers: int | None = None,
) -> tuple[NDArray, NDArray]:
    r"""Manipulability and its ratio with the ``passive`` columns deleted, Eq. (8), (10)-(12).

    .. math:: w = \sqrt{\det G}, \quad \frac{w_p^2}{w^2} = \frac{\det(G - C C^T)}{\det G}
        = \det(I_k - Y^T Y), \quad Y = L^{-1} C

    with ``C`` the passive columns of the Jacobian and ``G = J J^T = L L^T`` on the ``rows``;
    ``w`` is the product of the Cholesky diagonal, 0 where the arm is singular,
    :math:`\mathrm{cond}(J) \gtrsim 10^5` (see :data:`~fta.kinematics.ratios.SINGULAR_TOL`).

    Returns:
        ``(w, ratio)``, both ``(N,)``; ``ratio`` is NaN where the full arm is singular, 1 for an
        empty passive set, exactly 0 where fewer active columns than rows remain.
    """
    th = check_theta(chain, theta)
    r = check_rows(rows)
    p = check_columns(chain, passive)
    w = np.empty(th.shape[0])
    ratio = np.empty(th.shape[0])
    run_blocks(_run, chain, th, _LOCKED, r, p, _EMPTY2, _EMPTY3, w, ratio, workers=workers)
    return w, ratio
