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
* **unknown** (−1) when it is not occupied and cannot be reached from the world's start pose
  without crossing an obstacle or an outer door's opening (as ``to_occupancy_grid``'s
  ``unknown_outside``);
* **free** (0) otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from core.sim.world import World, _opening_polygon, _outside, _reachable, rasterize

MAX_TRUTH_CELLS = 4_000_000


def face_cells(segments: np.ndarray, origin: tuple[float, float], resolution: float,
               width: int, height: int) -> np.ndarray:
    """(height, width) bool: the cells that points of ``segments`` ((N, 4) x1 y1 x2 y2) fall in
    by ``floor((p - origin) / resolution)``, the edges sampled every resolution / 20."""
    grid = np.zeros((height, width), dtype=bool)
    if len(segments) == 0:
        return grid
    a, b = segments[:, :2], segments[:, 2:]
    n = np.maximum(np.ceil(np.hypot(*(b - a).T) / (resolution / 20.0)).astype(np.int64), 1) + 1
    seg = np.repeat(np.arange(len(segments)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n - 1, n)
    p = a[seg] + t[:, None] * (b - a)[seg]
    ix = np.floor((p[:, 0] - origin[0]) / resolution).astype(np.int64)
    iy = np.floor((p[:, 1] - origin[1]) / resolution).astype(np.int64)
    inside = (ix >= 0) & (ix < width) & (iy >= 0) & (iy < height)
    grid[iy[inside], ix[inside]] = True
    return grid


def truth_on_lattice(world: World, origin: tuple[float, float], resolution: float,
                     width: int, height: int) -> np.ndarray:
    """(height, width) int8 −1 / 0 / 100: the world's truth on this lattice (module docstring).
    Raises ValueError for a non-finite or non-positive resolution, or a grid over
    MAX_TRUTH_CELLS cells."""
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"truth_on_lattice: resolution must be finite and > 0, got {resolution!r}")
    if width <= 0 or height <= 0 or width * height > MAX_TRUTH_CELLS:
        raise ValueError(f"truth_on_lattice: {width} x {height} cells (1..{MAX_TRUTH_CELLS})")
    ox, oy = float(origin[0]), float(origin[1])
    occupied = rasterize(world.collision_polygons(), (ox, oy), resolution, width, height)
    occupied |= face_cells(world.segments(), (ox, oy), resolution, width, height)
    openings = [_opening_polygon(d, world.walls) for d in world.doors]
    closed = occupied | rasterize(openings, (ox, oy), resolution, width, height)
    outside = _outside(closed)
    out = np.where(occupied, 100, 0).astype(np.int8)
    start = (int(math.floor((world.start_pose.y - oy) / resolution)),
             int(math.floor((world.start_pose.x - ox) / resolution)))
    if 0 <= start[0] < height and 0 <= start[1] < width:
        reach = _reachable(occupied | outside, start)
    else:
        reach = np.zeros_like(occupied)
    out[~occupied & ~reach] = -1
    return out
