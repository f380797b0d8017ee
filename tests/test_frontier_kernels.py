"""explore's compiled frontier search (core.nav.frontier_kernels) against the scipy.ndimage
search it replaced (``FrontierSearch(use_kernels=False)``): the same frontiers (cells, order,
sizes, costs, centroids) on random grids and on the lab's map partly unknown."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from core.geometry import Pose2D
from core.io.map_server import load_map
from core.messages import MapMetaData, OccupancyGrid
from core.nav.explore import FREE_MAX, FrontierSearch, cell_centres, grid_cells
from core.nav.frontier_kernels import frontier_cells

ROOT = Path(__file__).resolve().parent.parent


def as_grid(cells: np.ndarray, res: float = 0.05, origin=(-1.0, 0.5, 0.3)) -> OccupancyGrid:
    h, w = cells.shape
    return OccupancyGrid(info=MapMetaData(resolution=res, width=w, height=h,
                                          origin=Pose2D(*origin).to_pose()),
                         data=cells.astype(np.int8).ravel())


def same_frontiers(grid: OccupancyGrid, x: float, y: float) -> int:
    fast = FrontierSearch(min_frontier_size=0.1).search_from(grid, x, y)
    slow = FrontierSearch(min_frontier_size=0.1, use_kernels=False).search_from(grid, x, y)
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow):
        assert (a.size, a.min_distance, a.cost, a.centroid, a.middle) == \
            (b.size, b.min_distance, b.cost, b.centroid, b.middle)
        assert np.array_equal(a.points, b.points)
    return len(fast)


def blobs(rng: np.random.Generator, shape=(60, 90)) -> np.ndarray:
    """Free, occupied and unknown patches (smoothed noise), values as a SLAM grid's."""
    noise = ndimage.gaussian_filter(rng.normal(size=shape), 2.0)
    walls = ndimage.gaussian_filter(rng.normal(size=shape), 1.0)
    cells = np.where(noise > 0.05, 0, -1).astype(np.int16)
    cells[(walls > 0.25) & (cells == 0)] = 100
    cells[(rng.uniform(size=shape) < 0.01)] = 20  # some free values other than 0
    return cells


@pytest.mark.parametrize("seed", range(8))
def test_random_grids_give_the_numpy_frontiers(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cells = blobs(rng)
    g = as_grid(cells)
    found = 0
    for _ in range(4):
        x, y = rng.uniform(-1.5, 3.5), rng.uniform(0.0, 4.0)
        found += same_frontiers(g, x, y)
    assert found > 0


def test_group_numbers_follow_ndimage_label() -> None:
    """The kernel's ids rank the groups as ndimage.label numbers them (raster order of each
    group's first cell), including a group whose first cell is not next to the free region."""
    rng = np.random.default_rng(3)
    cells = blobs(rng, (50, 70))
    free = (cells >= 0) & (cells <= FREE_MAX)
    start = tuple(int(v) for v in np.argwhere(free)[0])
    rows, cols, ids = frontier_cells(cells, FREE_MAX, *start)
    candidates = (cells < 0) & ndimage.binary_dilation(
        free, structure=ndimage.generate_binary_structure(2, 1))
    labels, _ = ndimage.label(candidates, structure=np.ones((3, 3)))
    want = labels[rows, cols]
    assert rows.size > 0
    assert np.array_equal(np.argsort(want, kind="stable"), np.argsort(ids, kind="stable"))
    assert ((np.diff(rows * cells.shape[1] + cols)) > 0).all()  # raster order


def test_lab_map_with_unknown_parts() -> None:
    truth = load_map(ROOT / "maps" / "lab.yaml")
    cells = grid_cells(truth).copy()
    h, w = cells.shape
    cells[:, w // 2:] = -1  # the right half unexplored
    cells[: h // 3, : w // 4] = -1
    g = OccupancyGrid(info=truth.info, data=cells.astype(np.int8).ravel())
    free = np.argwhere((cells >= 0) & (cells <= FREE_MAX))
    for r, c in free[:: max(1, len(free) // 5)]:
        x, y = cell_centres(g, np.array([r]), np.array([c]))[0]
        assert same_frontiers(g, float(x), float(y)) > 0


def test_no_free_cell_and_no_frontier() -> None:
    allknown = np.zeros((10, 10), dtype=np.int16)
    assert same_frontiers(as_grid(allknown), 0.0, 0.0) == 0
    unknown = np.full((10, 10), -1, dtype=np.int16)
    search = FrontierSearch()
    assert search.search_from(as_grid(unknown), 0.0, 0.0) == [] and not search.started
