"""Cut cells at the boundary of the configurations a collision test leaves out.

Where the workspace ends because collisions begin (not at a fold of the map or a joint limit),
the boundary pushes and perturbations step past the boundary into configurations that do not
count, so the cells it cuts thinly are sampled more sparsely than a fold's: on the folding arm of
``tests/collision_arms.py`` (collisions exactly beyond a joint angle), without this, dozens of cut
cells stayed empty and the collision-free area came out 4-7 standard errors low. Every empty cell
next to an occupied one is tested by a descent onto it, as
:func:`~fta.measures.workspace.distance.cut_cells_missed` does on voxels; a descent that reaches
the cell only through configurations in collision is redone sliding along the collision boundary
(:func:`~fta.measures.workspace.distance.stop_at_exclusion`), which costs a collision test per
step, so only those are (see docs/collisions.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from fta.measures.workspace.distance import CELL_STARTS, INSET, Surface, nearest_reachable
from fta.measures.workspace.geometry import FreeJoints

#: Occupied face neighbours an empty cell needs to be tested, per grid kind: in 2-D also one
#: (a boundary nearly along the grid's lines cuts a thin strip off a cell with one occupied
#: neighbour); on voxels two, as :func:`~fta.measures.workspace.distance.cut_cells_missed`
#: (one would test the whole outer shell of cells, with a descent each).
FACES_NEEDED = {"plane": 1, "voxel": 2}


def next_to_occupied(mask: NDArray[np.bool_], faces: int) -> NDArray[np.int64]:
    """Flat indices of the empty cells of ``mask`` with at least ``faces`` occupied neighbours
    across their faces (cells off the grid count as empty)."""
    m = mask.astype(np.int8)
    nb = ndimage.convolve(m, ndimage.generate_binary_structure(mask.ndim, 1).astype(np.int8),
                          mode="constant", cval=0) - m
    return np.flatnonzero(~mask & (nb >= faces))


def collision_cells_missed(surface: Surface, mask: NDArray[np.bool_],
                           faces: int) -> NDArray[np.bool_]:
    """Empty cells that the collision-free workspace meets after all.

    Each empty cell next to at least ``faces`` occupied ones is the target box of
    Levenberg-Marquardt descents (:func:`~fta.measures.workspace.distance.nearest_reachable`)
    from the configurations of the :data:`~fta.measures.workspace.distance.CELL_STARTS`
    nearest boundary cells. The descents first ignore collisions; one that reaches the cell at
    a configuration the chain's ``exclude`` leaves out is redone with every step cut back to
    where the collision begins (the descent then slides along the collision boundary), and
    the cell counts when a descent reaches it at a configuration kept.

    Args:
        surface: the grid's boundary cells and their configurations (its chain's ``exclude``
            set).
        mask: the occupied cells.
        faces: occupied face neighbours a candidate needs (1 in 2-D: a boundary nearly along
            the grid's lines cuts a thin strip off a cell with one occupied neighbour).

    Returns:
        The cells reached (a mask of ``mask``'s shape).
    """
    chain = surface.chain
    assert chain.exclude is not None, "only where a collision test leaves configurations out"
    cand = next_to_occupied(mask, faces)
    out = np.zeros(mask.shape, bool)
    if cand.size == 0 or len(surface.centres) == 0:
        return out
    lo = np.column_stack(np.unravel_index(cand, mask.shape)).astype(np.float64)
    k = min(CELL_STARTS, len(surface.centres))
    _, idx = surface.tree.query(lo + 0.5, k=k)
    x0 = surface.configs[np.asarray(idx).reshape(len(cand), k).ravel()]
    box_lo = np.repeat(lo, k, axis=0)
    plain = replace(surface, chain=FreeJoints(chain.arm, chain.free, chain.fixed))
    reached, conf = nearest_reachable(plain, x0, box_lo + INSET, box_lo + 1.0 - INSET)
    hit = np.all((reached >= box_lo) & (reached <= box_lo + 1.0), axis=1)
    free = hit.copy()
    if hit.any():
        free[hit] = ~chain.exclude(chain.theta(conf[hit]), None)
    redo = np.flatnonzero(hit & ~free & ~_any_per_cell(free, k))
    if redo.size:
        g, _ = nearest_reachable(surface, x0[redo], box_lo[redo] + INSET,
                                 box_lo[redo] + 1.0 - INSET)
        free[redo] = np.all((g >= box_lo[redo]) & (g <= box_lo[redo] + 1.0), axis=1)
    out.ravel()[cand[free.reshape(len(cand), k).any(axis=1)]] = True
    return out


def _any_per_cell(flags: NDArray[np.bool_], k: int) -> NDArray[np.bool_]:
    """Per descent, whether any of its cell's ``k`` descents has ``flags`` set."""
    return np.repeat(flags.reshape(-1, k).any(axis=1), k)
