"""The sector method's arc ends: the kernels' quarters' nearest samples to each end, and the
shortfall estimated from them, against exact arcs (docs/workspace-methods.md, "Sector
coverage")."""

from __future__ import annotations

import math
import pathlib
import tempfile

import numpy as np
import pytest
from arms import write
from battery import cases

import fta
from fta.measures.workspace import measure_full
from fta.measures.workspace import methods as methods_module
from fta.measures.workspace.fused import bin_parallel
from fta.measures.workspace.kernels import ARC_FIELDS, bin_sector, max_arcs
from fta.measures.workspace.occupancy import cell_measures
from fta.measures.workspace.sector import END_MODEL, arc_overshoot, end_shortfall


def binned(psi: np.ndarray, cells: np.ndarray, ncell: int, delta: float, n0: int = 0):
    """The arcs and arc counts of samples at azimuths ``psi`` in cells ``cells`` of a grid of
    ``ncell`` x 1 cells (bin_sector, one sample at a time in order)."""
    coords = np.column_stack([cells + 0.5, np.full(psi.size, 0.5), psi])
    dims = np.array([ncell, 1], np.int64)
    x = np.zeros((psi.size, 1))
    K = max_arcs(delta)
    counts, rep = np.zeros((2, ncell), np.int64), np.zeros((ncell, 1))
    arcs, narcs = np.zeros((ncell, K, ARC_FIELDS)), np.zeros(ncell, np.int64)
    reps = np.zeros((ncell, K, 2, 1))
    bin_sector(coords, dims, x, n0, counts, rep, arcs, narcs, reps, delta)
    return arcs, narcs


def test_quarters_nearest_samples_are_kept_through_merges():
    """Each arc keeps, per quarter of the samples (index mod 4), the offsets of its sample
    nearest to each end: those of a brute-force sort of the azimuths it holds, with arcs
    merged across gaps below the sweep and cells with several arcs."""
    rng = np.random.default_rng(3)
    for _ in range(60):
        delta = rng.uniform(0.8, 3.0)
        centres = rng.uniform(0, 2 * math.pi, rng.integers(1, 4))
        psi = np.concatenate([c + rng.uniform(-0.3, 0.3, rng.integers(1, 12)) for c in centres])
        psi = np.mod(rng.permutation(psi), 2 * math.pi)
        n0 = int(rng.integers(0, 8))
        quarter = (n0 + np.arange(psi.size)) & 3
        arcs, narcs = binned(psi, np.zeros(psi.size, np.int64), 1, delta, n0)
        for a in arcs[0, : max(int(narcs[0]), 0)]:
            off = np.mod(psi - a[0], 2 * math.pi)
            held = off <= a[1] + 1e-12
            assert held.sum() == a[2]
            want = [off[held & (quarter == q)].min(initial=np.inf) for q in range(4)]
            want += [(a[1] - off[held & (quarter == q)]).min(initial=np.inf) for q in range(4)]
            np.testing.assert_allclose(a[3:], want, atol=1e-12)


@pytest.mark.parametrize("nparts", [3, 8])
def test_quarters_do_not_depend_on_the_thread_split(nparts):
    """The quarters' ends come from each sample's index in the whole run: binning split by
    cell ranges over threads leaves them (and everything else) bit for bit as one thread."""
    rng = np.random.default_rng(2)
    n, dims, K = 20_000, np.array([40, 30], np.int64), 3
    coords = np.column_stack([rng.uniform(-2, 42, n), rng.uniform(-2, 32, n),
                              np.mod(rng.normal(0.0, 0.4, n) + np.repeat([0.5, 3.0], n // 2),
                                     2 * math.pi)])
    x = rng.standard_normal((n, 3))

    def run(fn, *extra):
        state = (np.zeros((2, 1200), np.int64), np.zeros((1200, 3)),
                 np.zeros((1200, K, ARC_FIELDS)), np.zeros(1200, np.int64),
                 np.zeros((1200, K, 2, 3)))
        fn(coords, dims, x, 7, *state, 1.6, *extra)
        return state

    for a, b in zip(run(bin_sector), run(bin_parallel, True, nparts), strict=True):
        assert np.array_equal(a, b)
    assert np.isfinite(run(bin_sector)[2][:, 0, 3:]).any()


@pytest.mark.parametrize("density", ["uniform", "end-dense"])
def test_end_shortfall_against_exact_arcs(density):
    """Samples on known arcs (length 0.5 rad, 128 per arc): uniform, or half of them piled
    near the ends (a normal of 0.02 rad inside each end, as the refinement rounds seed arc
    ends). The estimated shortfall's total is the exact one (the true ends less the outermost
    samples) within 10 %, and its error bar is calibrated over seeds (error/stderr
    root-mean-square within [0.5, 1.5], none beyond 3). (The former 2 L/(m - 1) per arc
    assumed uniform samples: right there, 5.5 times the exact total on the end-dense ones.)"""
    arc, per, ncell, delta = 0.5, 128, 400, 1.5
    z, ratio = [], []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        start = rng.uniform(0, 2 * math.pi, ncell)
        u = rng.uniform(0.0, arc, (ncell, per))
        if density == "end-dense":
            dense = np.abs(rng.normal(0.0, 0.02, (ncell, per // 2)))
            dense = np.where(rng.random((ncell, per // 2)) < 0.5, dense, arc - dense)
            u[:, : per // 2] = np.clip(dense, 0.0, arc)
        u = rng.permuted(u, axis=1)
        exact = float((u.min(axis=1) + arc - u.max(axis=1)).sum())
        order = rng.permutation(ncell * per)
        psi = np.mod(start[:, None] + u, 2 * math.pi).ravel()[order]
        cells = np.repeat(np.arange(ncell), per)[order]
        arcs, narcs = binned(psi, cells, ncell, delta)
        assert np.all(narcs == 1)
        short, err, covered = end_shortfall(arcs, narcs, np.ones(ncell))
        assert covered[:, 0].all()
        z.append((short.sum() - exact) / err)
        ratio.append(short.sum() / exact)
    z = np.array(z)
    assert abs(float(np.mean(ratio)) - 1.0) <= 0.1, ratio
    assert np.all(np.abs(z) <= 3.0), z
    assert 0.5 <= math.sqrt(float(np.mean(z**2))) <= 1.5, z


def test_offset_arm_interior_shortfall_against_the_exact_drift():
    """The battery's yaw over a lateral offset e: at the yaw's lower limit a point at radius r
    has azimuth psi0 + asin(e / r) (or pi less it), so a cross-section cell spanning radii
    [r_a, r_b] inside the region is reached over an arc of exactly |asin(e / r_a) -
    asin(e / r_b)| on each branch. Over the interior cells (all eight neighbours occupied) the
    sampled arcs fall short of that by what the ends' estimate says, within its error bar
    (the sampling error and END_MODEL of the estimate) and within 25 %."""
    case = next(c for c in cases() if c.name.startswith("offset yaw"))
    e = 0.15  # battery.py's offset
    got = {}
    real = methods_module.sector_size

    def keep(occ, cell, sweep, edge=None):
        got.update(occ=occ, cell=cell)
        return real(occ, cell, sweep, edge)

    with tempfile.TemporaryDirectory() as tmp, pytest.MonkeyPatch.context() as mp:
        mp.setattr(methods_module, "sector_size", keep)
        arm = fta.load(str(write(pathlib.Path(tmp), case.urdf, "offset")))
        measure_full(arm, samples=200_000, seed=1)
    occ, cell = got["occ"], got["cell"]
    shape = occ.counts.shape[1:]
    ring = cell_measures(shape, cell, "sector") / (2 * math.pi)
    o = occ.occupied
    inner = np.zeros_like(o)
    inner[1:-1, 1:-1] = np.all([np.roll(np.roll(o, di, 0), dj, 1)[1:-1, 1:-1]
                                for di in (-1, 0, 1) for dj in (-1, 0, 1)], axis=0)
    ra = np.maximum(np.arange(shape[0]) * cell, e)
    rb = np.maximum((np.arange(shape[0]) + 1) * cell, e)
    drift = 2 * np.abs(np.arcsin(e / ra) - np.arcsin(e / rb))[:, None]  # both branches
    short, err, covered = end_shortfall(occ.arcs, occ.narcs, ring)
    pick = (inner & (occ.narcs.reshape(shape) == 2)
            & covered[:, :2].all(axis=1).reshape(shape)).ravel()
    sampled = occ.arcs[:, :, 1].sum(axis=1)
    actual = float((ring.ravel() * (drift.ravel().repeat(shape[1]) - sampled))[pick].sum())
    estimate = float((ring.ravel() * short)[pick].sum())
    bar = math.hypot(err, END_MODEL * estimate)
    assert actual > 0
    assert abs(estimate - actual) <= 3 * bar, (estimate, actual, bar)
    assert abs(estimate / actual - 1.0) <= 0.25, (estimate, actual)
    over, _ = arc_overshoot(occ.arcs, occ.narcs, shape)  # the drift the size takes off
    assert float((ring * over).ravel()[pick].sum()) == pytest.approx(
        float((ring.ravel() * drift.ravel().repeat(shape[1]))[pick].sum()), rel=0.1)
