"""Where a voxel size goes wrong on a Panda lock: its cells against the sector method's.

    NUMBA_NUM_THREADS=2 PYTHONPATH=. python benchmarks/voxel_cells.py panda_joint4=-1.5
        [--samples 1000000] [--lattice 6]

The lock is measured on voxels (the sector method turned off) at ``--samples``, its cells
captured as the size counts them: interior cells whole, band cells by their sub-cell fractions
(or the exposed-face rule where no boundary point is near). The truth of each cell is the
share of a ``--lattice``^3 lattice of its points inside the sector method's region, measured
at 4M samples on 1024 cells and at 16M on 2048, extrapolated per point to a zero cell (a
region's membership is a cell-level test, so it overstates by about half a cell along the
boundary; the two resolutions take that out). Printed: the voxel size and the references, and
the volume (cells) the estimate has too much (+) or too little (-) in the interior cells,
the band cells by how they were counted, the band cells by their true fraction, and the
interior cells that are not wholly inside (where they are). See benchmarks/README.md, "Eighth
round".
"""

from __future__ import annotations

import argparse

import numpy as np

import fta
import fta.measures.workspace.methods as methods
import fta.measures.workspace.occupancy as occupancy
from fta.measures.workspace.boundary import cell_fractions
from fta.measures.workspace.geometry import BoundingBox
from fta.measures.workspace.sizes import Region


def member(region: Region, q: np.ndarray) -> np.ndarray:
    """Whether each world point ``q`` (N, 3) lies in a sector region's swept cells (the cell
    test of ``ftw_grid.region_inside`` without its erosion by half a cell at the boundary:
    the two resolutions below take the whole cell-level excess out)."""
    g = region.grid
    assert g is not None and g.arcs is not None and g.narcs is not None
    i, j = np.floor((g.coords(q) - g.origin) / g.cell).astype(np.int64).T
    ok = (i >= 0) & (i < g.mask.shape[0]) & (j >= 0) & (j < g.mask.shape[1])
    ii, jj = i[ok], j[ok]
    n = g.narcs[ii, jj]
    arcs = g.arcs[ii, jj]
    off = np.mod(g.azimuth(q[ok])[:, None] - arcs[:, :, 0], 2 * np.pi)
    live = np.arange(arcs.shape[1])[None, :] < n[:, None]
    hit = (n < 0) | np.any(live & (off <= arcs[:, :, 1] + g.sweep), axis=1)
    out = np.zeros(len(q), bool)
    out[np.flatnonzero(ok)] = g.mask[ii, jj] & hit
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("lock", help="JOINT=VALUE, e.g. panda_joint4=-1.5")
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--lattice", type=int, default=6)
    a = ap.parse_args()
    arm = fta.load("panda")
    box = BoundingBox.of(arm, 0)
    joint, value = a.lock.split("=")
    passive, values = (arm.joint_names.index(joint),), (float(value),)

    seen: dict[str, object] = {}
    real = occupancy.subcell_size

    def spy(mask, w, edge, mirror0):  # the voxel grid's call (3-D), as the size counts it
        if mask.ndim == 3:
            seen.update(mask=mask, edge=edge)
        return real(mask, w, edge, mirror0)

    occupancy.subcell_size = spy  # type: ignore[assignment]
    methods.MAX_ARCS = 0
    vox = methods.measure_region(arm, passive, values, "spatial", box=box,
                                 samples=a.samples, seed=0)
    methods.MAX_ARCS = 8
    coarse = methods.measure_region(arm, passive, values, "spatial", box=box,
                                    samples=4_000_000, seed=7, resolution=1024)
    fine = methods.measure_region(arm, passive, values, "spatial", box=box,
                                  samples=16_000_000, seed=8, resolution=2048)
    print(f"voxel {vox.size.value:.5f} +- {vox.size.stderr:.5f} ({vox.size.samples} samples); "
          f"sector {coarse.size.value:.5f} (1024 cells), {fine.size.value:.5f} (2048)")
    g, mask, edge = vox.grid, seen["mask"], seen["edge"]
    assert g is not None
    mask = np.asarray(mask)
    c3 = g.cell**3
    k = a.lattice
    off = (np.arange(k) + 0.5) / k
    lattice = np.stack(np.meshgrid(off, off, off, indexing="ij"), -1).reshape(-1, 3)

    def truth(cells: np.ndarray) -> np.ndarray:
        out = np.empty(len(cells))
        for s in range(0, len(cells), 4096):
            pts = (g.origin + g.cell * (cells[s:s + 4096, None, :] + lattice[None])
                   ).reshape(-1, 3)
            t = 2.0 * member(fine, pts) - member(coarse, pts)
            out[s:s + 4096] = t.reshape(-1, len(lattice)).mean(axis=1)
        return out

    band = occupancy.band_cells(mask, False)
    cells = np.argwhere(band)
    f, _, known, _ = cell_fractions(edge, cells.astype(np.float64), False)  # type: ignore[arg-type]
    nface = np.sum(occupancy.exposed_faces(mask, False), axis=0)[band]
    part = np.where(known, f, np.where(mask[band], 1.0 - 0.5 * nface, 0.0))
    d = part - truth(cells)
    inner = np.argwhere(mask & ~band)
    t_in = truth(inner)
    print(f"cells: {mask.sum()} in the mask, {band.sum()} in the band ({known.sum()} from "
          f"boundary points); estimate - truth (cells, 1 cell = {c3:.3g} m^3):")
    print(f"  interior (counted whole): {(1.0 - t_in).sum():+8.2f}")
    print(f"  band from points:         {d[known].sum():+8.2f}")
    print(f"  band by the face rule:    {d[~known].sum():+8.2f}")
    true_f = part - d
    for lo, hi in [(0, 0.001), (0.001, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 0.999),
                   (0.999, 1.001)]:
        pick = (true_f >= lo) & (true_f < hi)
        print(f"    band cells {lo:5.3f}-{min(hi, 1):5.3f} inside: {pick.sum():6d}, "
              f"{d[pick].sum():+8.2f}")
    out = t_in < 0.99
    if out.any():
        centre = g.origin + g.cell * (inner[out] + 0.5)
        print(f"  interior cells not wholly inside: {out.sum()}, centres at x, y, z "
              f"(m) medians {np.round(np.median(centre, axis=0), 3)}, nearest the origin's "
              f"z axis {np.hypot(centre[:, 0], centre[:, 1]).min():.3f} m")


if __name__ == "__main__":
    main()
