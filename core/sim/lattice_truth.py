"""The world's ground-truth occupancy on any grid lattice (origin, resolution, size).

maps/lab.yaml is :meth:`core.sim.world.World.to_occupancy_grid` on its own 5 cm lattice (origin
a multiple of the resolution, ``margin`` beyond the bounds). A SLAM map has its own lattice
(slam_toolbox's origin is the raw bounding-box minimum of its scans), so comparing it cell by
cell with the file's lattice mixes two quantisations of the same wall. :func:`truth_on_lattice`
rasterises the same geometry straight onto the other grid's lattice instead.

The truth, exactly: cell (i, j) covers ``[ox + i·res, ox + (i+1)·res) × [oy + j·res,
oy + (j+1)·res)`` (closed below, open above: the cell :func:`math.floor` puts a point in). It is

* **occupied** (100) when a collision polygon (wall pieces, boxes, table legs: what the lidar
  sees, no people) overlaps it with positive area, or when a point of an edge the lidar can
  hit (:meth:`World.segments`, sampled every res/20) falls in it: what a perfect mapper with
  the lab's lidar marks, the cell a noiseless beam's end point falls in. The second rule only
  matters for a face lying exactly on a cell boundary (a wall's +x / +y face on ``ox + k·res``
  puts its end points in the cell on the free side);
* **undecided** (−1) with ``range_sigma`` σ > 0, when it is not occupied and a point of such an
  edge moved along the edge's normal by up to ``RANGE_NOISE_QUANTILE``·σ (1.28 σ: the
  normal's 90th percentile, as Karto's OccupancyThreshold is 0.1) falls in it. That is the
  free-side neighbour of a face lying within 1.28 σ of a cell boundary: even at the TRUE poses
  more than 10 % of the readings that end on that face at normal incidence end in this cell
  (range noise), so Karto's rule (hits / passes > 0.1) marks it occupied or free depending on
  the angles the face was seen at, not on the world. The truth decides neither and the IoUs
  score neither. With σ = 0 (the default) no cell is undecided;
* **unknown** (−1) when it is not occupied and cannot be reached from the world's start pose
  without crossing an obstacle or an outer door's opening (as ``to_occupancy_grid``'s
  ``unknown_outside``). The floods run on the lattice grown to enclose the whole world (two
  cells beyond its bounds) and are cut back to the grid afterwards: on the grid alone, one
  whose edge stops short of a wall (Karto's Round(size / res) can drop the strip holding the
  east wall's face) opened the room to the grid's border and every cell came out unknown;
* **free** (0) otherwise.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from core.sim.world import World, _opening_polygon, _outside, _reachable, rasterize

MAX_TRUTH_CELLS = 4_000_000
OCCUPANCY_THRESHOLD = 0.1  # Karto's OccupancyGrid threshold (hits / passes), reference §3.3
RANGE_NOISE_QUANTILE = NormalDist().inv_cdf(1.0 - OCCUPANCY_THRESHOLD)  # 1.2816
PAD_CELLS = 2


def face_cells(segments: np.ndarray, origin: tuple[float, float], resolution: float,
               width: int, height: int, normal_offset: float = 0.0) -> np.ndarray:
    """(height, width) bool: the cells that points of ``segments`` ((N, 4) x1 y1 x2 y2) fall in
    by ``floor((p - origin) / resolution)``, the edges sampled every resolution / 20 and moved
    ``normal_offset`` metres along their left normal (negative: the right one)."""
    grid = np.zeros((height, width), dtype=bool)
    if len(segments) == 0:
        return grid
    a, b = segments[:, :2], segments[:, 2:]
    length = np.hypot(*(b - a).T)
    if normal_offset:
        d = (b - a) / np.maximum(length, 1e-12)[:, None]
        shift = normal_offset * np.stack([-d[:, 1], d[:, 0]], axis=1)
        a, b = a + shift, b + shift
    n = np.maximum(np.ceil(length / (resolution / 20.0)).astype(np.int64), 1) + 1
    seg = np.repeat(np.arange(len(segments)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n - 1, n)
    p = a[seg] + t[:, None] * (b - a)[seg]
    ix = np.floor((p[:, 0] - origin[0]) / resolution).astype(np.int64)
    iy = np.floor((p[:, 1] - origin[1]) / resolution).astype(np.int64)
    inside = (ix >= 0) & (ix < width) & (iy >= 0) & (iy < height)
    grid[iy[inside], ix[inside]] = True
    return grid


def truth_on_lattice(world: World, origin: tuple[float, float], resolution: float,
                     width: int, height: int, range_sigma: float = 0.0) -> np.ndarray:
    """(height, width) int8 −1 / 0 / 100: the world's truth on this lattice (module docstring),
    ``range_sigma`` the lidar's range noise (m; 0: no cell undecided). Raises ValueError for a
    non-finite or non-positive resolution, a negative or non-finite ``range_sigma``, or a grid
    (grown to enclose the world) over MAX_TRUTH_CELLS cells."""
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"truth_on_lattice: resolution must be finite and > 0, got {resolution!r}")
    if not (math.isfinite(range_sigma) and range_sigma >= 0):
        raise ValueError(f"truth_on_lattice: range_sigma must be finite and >= 0, got {range_sigma!r}")
    if width <= 0 or height <= 0 or width * height > MAX_TRUTH_CELLS:
        raise ValueError(f"truth_on_lattice: {width} x {height} cells (1..{MAX_TRUTH_CELLS})")
    ox, oy = float(origin[0]), float(origin[1])
    # the same lattice grown to hold the whole world (cell (i0, j0) of it is the grid's (0, 0))
    x0, y0, x1, y1 = world.bounds
    i0 = max(0, PAD_CELLS - math.floor((x0 - ox) / resolution))
    j0 = max(0, PAD_CELLS - math.floor((y0 - oy) / resolution))
    big_w = max(width, math.ceil((x1 - ox) / resolution) + PAD_CELLS) + i0
    big_h = max(height, math.ceil((y1 - oy) / resolution) + PAD_CELLS) + j0
    if big_w * big_h > MAX_TRUTH_CELLS:
        raise ValueError(f"truth_on_lattice: the grid grown to enclose the world is {big_w} x "
                         f"{big_h} cells (at most {MAX_TRUTH_CELLS})")
    bo = (ox - i0 * resolution, oy - j0 * resolution)
    occupied = rasterize(world.collision_polygons(), bo, resolution, big_w, big_h)
    segments = world.segments()
    occupied |= face_cells(segments, bo, resolution, big_w, big_h)
    openings = [_opening_polygon(d, world.walls) for d in world.doors]
    closed = occupied | rasterize(openings, bo, resolution, big_w, big_h)
    outside = _outside(closed)
    out = np.where(occupied, 100, 0).astype(np.int8)
    start = (int(math.floor((world.start_pose.y - bo[1]) / resolution)),
             int(math.floor((world.start_pose.x - bo[0]) / resolution)))
    if 0 <= start[0] < big_h and 0 <= start[1] < big_w:
        reach = _reachable(occupied | outside, start)
    else:
        reach = np.zeros_like(occupied)
    out[~occupied & ~reach] = -1
    if range_sigma > 0:
        band = np.zeros_like(occupied)
        reach_m = RANGE_NOISE_QUANTILE * range_sigma
        steps = max(1, math.ceil(reach_m / (resolution / 20.0)))
        for k in range(1, steps + 1):
            for side in (1.0, -1.0):
                band |= face_cells(segments, bo, resolution, big_w, big_h, side * reach_m * k / steps)
        out[band & ~occupied] = -1
    return out[j0:j0 + height, i0:i0 + width].copy()
