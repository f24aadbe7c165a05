"""Pushing samples onto the workspace boundary: from a configuration in a boundary cell, damped
least-squares steps toward a target just outside the region end on the boundary (a fold of the
map or a joint limit), so the cells the boundary cuts are hit however thin their inside part
(see docs/workspace-methods.md)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from fta import kinematics
from fta.measures.workspace.geometry import FreeJoints

#: Damped least-squares steps per push; each iterate is kept as a sample.
PUSH_STEPS = 6
#: How far beyond its cell the target lies, in cells along the outward normal.
PUSH_REACH = 1.5
#: Configurations per kinematics call.
PUSH_CHUNK = 4096


def face_neighbours(mask: NDArray[np.bool_], mirror0: bool = False) -> NDArray[np.int64]:
    """How many of each cell's 2 d face neighbours are occupied (cells off the grid are not;
    mirror0: axis 0 starts at an axis of symmetry, across which the mask continues mirrored)."""
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    cross = ndimage.generate_binary_structure(m.ndim, 1).astype(np.int64)
    cross[(1,) * m.ndim] = 0
    nb = ndimage.convolve(m.astype(np.int64), cross, mode="constant", cval=0)
    return nb[mask.shape[0]:] if mirror0 else nb


def outward_normals(mask: NDArray[np.bool_], cells: NDArray[np.int64],
                    mirror0: bool) -> NDArray[np.float64]:
    """Unit outward normals (len(cells), d) of the occupied region at flat cell indices
    ``cells``: minus the Sobel gradient of the mask (zero where the gradient vanishes).

    The gradient is evaluated at those cells only, as the sum over the 3^d neighbours of the
    Sobel weights times the mask (zeros beyond the grid): the same small integers
    ``scipy.ndimage.sobel`` gives there, without filtering the whole grid."""
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    d = m.ndim
    padded = np.pad(m, 1).astype(np.float64)
    idx = np.unravel_index(cells, mask.shape)
    at = [idx[a] + 1 + (mask.shape[0] if mirror0 and a == 0 else 0) for a in range(d)]
    grad = np.zeros((len(cells), d))
    for offset in np.ndindex(*(3,) * d):
        o = np.array(offset) - 1
        value = padded[tuple(at[a] + o[a] for a in range(d))]
        for a in range(d):
            if o[a] == 0:
                continue
            weight = o[a] * np.prod([2 - abs(o[b]) for b in range(d) if b != a])
            grad[:, a] += weight * value
    n = -grad
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)


def push(chain: FreeJoints, to_grid: Callable[[NDArray], NDArray], dim: int,
         x0: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray[np.float64]:
    """Damped least-squares steps from configurations ``x0`` (N, k) toward grid points
    ``target`` (N, dim), within the joint limits; returns every iterate (PUSH_STEPS * N, k)."""
    out = []
    for s in range(0, len(x0), PUSH_CHUNK):
        x = np.array(x0[s : s + PUSH_CHUNK], dtype=np.float64)
        t = target[s : s + PUSH_CHUNK]
        for _ in range(PUSH_STEPS):
            theta = chain.theta(x)
            p = kinematics.positions(chain.arm, theta)
            g = to_grid(p)[:, :dim]
            J = kinematics.jacobians(chain.arm, theta, (0, 1, 2))[:, :, chain.free]  # (n, 3, k)
            # the grid map's derivative by central differences (it is smooth off the axis)
            eps = 1e-7 * (1.0 + float(np.abs(p).max()))
            G = np.stack([(to_grid(p + eps * e)[:, :dim] - to_grid(p - eps * e)[:, :dim])
                          / (2 * eps) for e in np.eye(3)], axis=-1)  # (n, dim, 3)
            Jg = G @ J  # (n, dim, k)
            A = Jg @ np.swapaxes(Jg, 1, 2)
            lam = 1e-6 * np.trace(A, axis1=1, axis2=2)[:, None, None] / dim + 1e-12
            r = t - g
            step = np.linalg.solve(A + lam * np.eye(dim), r[:, :, None])
            x = chain.project(x + (np.swapaxes(Jg, 1, 2) @ step)[:, :, 0])
            out.append(x.copy())
    return np.concatenate(out) if out else np.empty((0, x0.shape[1]))
