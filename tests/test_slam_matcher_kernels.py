"""slam_toolbox's correlative matcher: the compiled kernels (core.estimation.slam.matcher_kernels)
against the numpy code they replace (``use_kernels=False``), bit for bit, on a synthetic room
with the node's own sequential and loop matcher settings; the float64 sums of the coarse
search are exact (so any order gives the same bits) and the float32 BLAS sums they replaced
picked the same poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.estimation.slam import SlamToolboxNode
from core.estimation.slam import matcher_kernels as mk
from core.estimation.slam.scan_matcher import CorrelationGrid, ScanMatcher, subsample
from core.tf import Buffer
from core.topics import TopicBus


def room_points(rng: np.random.Generator, n: int = 1500) -> np.ndarray:
    """Points on the walls of a 6 × 4 m room with a 1 m box in it, 5 mm noise (world frame)."""
    walls = [((-3, -2), (3, -2)), ((3, -2), (3, 2)), ((3, 2), (-3, 2)), ((-3, 2), (-3, -2)),
             ((0.5, 0.0), (1.5, 0.0)), ((1.5, 0.0), (1.5, 1.0)), ((1.5, 1.0), (0.5, 1.0))]
    pts = []
    for (x0, y0), (x1, y1) in walls:
        t = rng.uniform(0.0, 1.0, n // len(walls))
        pts.append(np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)], axis=1))
    return np.concatenate(pts) + rng.normal(0.0, 0.005, (n // len(walls) * len(walls), 2))


def in_base(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points seen from a base at ``pose`` (x, y, yaw)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = points - pose[:2]
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


@pytest.fixture(scope="module")
def node() -> SlamToolboxNode:
    return SlamToolboxNode(TopicBus(), Buffer())


@pytest.mark.parametrize("which", ["sequential", "loop"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_match_is_the_numpy_match_bit_for_bit(node: SlamToolboxNode, which: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    settings = getattr(node, which).s
    reference = room_points(rng)
    true_pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 0.5), rng.uniform(-0.3, 0.3)])
    scan = in_base(room_points(rng, 700), true_pose)
    # the prediction off by a few cm and a few degrees (within the search window)
    offset = np.array([0.06, -0.04, 0.05]) if which == "sequential" else np.array([1.2, -0.9, 0.1])
    predicted = true_pose + offset
    fast, slow = ScanMatcher(settings), ScanMatcher(settings, use_kernels=False)
    g_fast, g_slow = fast.grid_for(reference), slow.grid_for(reference)
    assert np.array_equal(g_fast.field, g_slow.field)
    for penalize in (True, False):
        a = fast.match(g_fast, scan, predicted, penalize=penalize)
        b = slow.match(g_slow, scan, predicted, penalize=penalize)
        assert a.response == b.response
        assert np.array_equal(a.pose, b.pose)
        assert np.array_equal(a.covariance, b.covariance)
    # and the match is a match: it finds the true pose (the loop matcher at its coarse lattice)
    tol = 2.5 * settings.resolution if which == "sequential" else 2 * settings.resolution
    assert np.hypot(*(a.pose[:2] - true_pose[:2])) < tol
    assert abs(a.pose[2] - true_pose[2]) < 2 * settings.coarse_angle_resolution
    assert a.response > 0.3


def test_coarse_sums_are_exact_so_their_order_does_not_matter(node: SlamToolboxNode) -> None:
    rng = np.random.default_rng(5)
    grid = ScanMatcher(node.sequential.s).grid_for(room_points(rng))
    nonzero = grid.field[grid.field > 0]
    assert nonzero.min() >= math.exp(-4.5) * (1 - 1e-6)  # the premise of the exactness
    lim = grid.margin_cells
    base = rng.integers(lim, grid.nx - lim, (7, 300)) + grid.nx * rng.integers(lim, grid.ny - lim, (7, 300))
    valid = rng.uniform(size=base.shape) < 0.8
    sh = np.arange(-12, 13)
    shift = (sh[:, None] * grid.nx + sh[None, :]).ravel()
    got = mk.integer_responses(grid.field, base, valid, shift)
    for a, p in [(0, 0), (3, 312), (6, 624), (2, 100)]:
        values = grid.field[base[a][valid[a]] + shift[p]].astype(np.float64)
        assert got[a, p] == math.fsum(values.tolist())  # the exactly rounded sum
        assert got[a, p] == values[::-1].sum() == np.sort(values).sum()
    # the float32 BLAS sums of the code before differ from the exact ones in the last bits only
    f32 = np.stack([grid.field[base[a][None, :] + shift[:, None]] @ valid[a].astype(np.float32)
                    for a in range(base.shape[0])])
    assert np.allclose(f32, got, rtol=1e-6, atol=1e-5)


def test_bilinear_kernel_is_lookup_summed_in_numpy_order(node: SlamToolboxNode) -> None:
    rng = np.random.default_rng(7)
    grid = ScanMatcher(node.sequential.s).grid_for(room_points(rng))
    wx = rng.uniform(-3.5, 3.5, (5, 257))  # some points off the grid: they read 0
    wy = rng.uniform(-2.5, 2.5, (5, 257))
    wx[0, :10] = grid.origin[0] - 1.0
    d = 0.01 * np.arange(-1, 2)
    dy, dx = np.meshgrid(d, d, indexing="ij")
    want = grid.lookup(wx[:, None, :] + dx.ravel()[None, :, None],
                       wy[:, None, :] + dy.ravel()[None, :, None]).sum(axis=2)
    got = mk.bilinear_responses(grid.field, grid.nx, grid.ny, float(grid.origin[0]),
                                float(grid.origin[1]), grid.cell, wx, wy, dx.ravel(), dy.ravel())
    assert np.array_equal(got, want)


@pytest.mark.parametrize("resolution, smear", [(0.01, 0.1), (0.05, 0.03), (0.02, 0.05)])
def test_field_is_kartos_smear_of_the_cells_holding_points(resolution: float, smear: float) -> None:
    """Karto's SmearPoint: 1 in a cell holding a point, exp(-d²/2σ²) elsewhere with d from
    the cell's centre to the centre of the nearest cell holding a point (so a point moved
    within its cell changes nothing), 0 beyond 3σ; checked by brute force."""
    pts = room_points(np.random.default_rng(11), 700)[::25] * 0.3
    grid = CorrelationGrid(pts, resolution, smear, 0.25)
    cell = grid.cell
    ix = ((pts[:, 0] - grid.origin[0]) / cell).astype(np.int64)
    iy = ((pts[:, 1] - grid.origin[1]) / cell).astype(np.int64)
    marked = np.unique(np.stack([ix, iy], axis=1), axis=0)
    cx, cy = np.meshgrid(np.arange(grid.nx), np.arange(grid.ny))
    d2 = ((cx[..., None] - marked[:, 0]) ** 2 + (cy[..., None] - marked[:, 1]) ** 2).min(axis=2)
    d = np.sqrt(d2) * cell
    want = np.where(d <= 3 * smear, np.exp(-0.5 * (d / smear) ** 2), 0.0)
    field = grid.field.reshape(grid.ny, grid.nx)
    assert np.allclose(field, want, rtol=1e-6, atol=0.0)
    assert (field[iy, ix] == 1.0).all() and (field == 0).any()
    numpy = CorrelationGrid(pts, resolution, smear, 0.25, use_kernels=False)  # the EDT oracle
    assert np.array_equal(numpy.field, grid.field)


def test_field_does_not_depend_on_the_order_of_the_points() -> None:
    """Karto's smear keeps the maximum over all points. Before 2026-12-24 each cell of a
    coarser distance transform kept one point, the last written: the field changed with the
    order of the scans' points (and the vertex yaw error was twice today's on the tour)."""
    pts = room_points(np.random.default_rng(5), 1500)
    order = np.random.default_rng(6).permutation(len(pts))
    for use_kernels in (True, False):
        a = CorrelationGrid(pts, 0.01, 0.1, 0.25, use_kernels)
        b = CorrelationGrid(pts[order], 0.01, 0.1, 0.25, use_kernels)
        assert np.array_equal(a.field, b.field)


def test_a_subsampled_scan_keeps_its_order() -> None:
    pts = np.arange(2000, dtype=float).reshape(1000, 2)
    sub = subsample(pts, 400)
    assert len(sub) == 400 and (np.diff(sub[:, 0]) > 0).all()
