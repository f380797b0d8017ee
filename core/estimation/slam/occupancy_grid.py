"""Karto's OccupancyGrid::CreateFromScans as slam_toolbox publishes it (reference §3.3).

Every processed scan is raytraced at its corrected pose: each reading passes through the cells
from the laser to its end point (a *pass*); a valid end point adds one pass and one *hit* to
its cell. Readings ≤ range_min, ≥ range_max or NaN are skipped; readings beyond
``max_laser_range`` are traced up to that range with no hit. A cell with more than
``MIN_PASS_THROUGH`` = 2 passes is occupied when hits / passes > ``OCCUPANCY_THRESHOLD`` = 0.1
and free otherwise; any other cell is unknown. Values are only -1, 0 and 100.

The counts are sums over scans, so navlab keeps each scan's cells (in cells of a fixed world
lattice, k·resolution) and the running totals: adding a scan adds its cells; when the pose
graph moves a scan, its old cells are taken away and the new ones added. The grid published is
then exactly the one rebuilt from all scans at their corrected poses, without raytracing them
all again every ``map_update_interval``. Its bounds are the union of the scans' bounding boxes
(laser origins and traced end points), on that lattice (the origin is a multiple of the
resolution: a deviation from Karto's, whose origin is the raw box minimum, by under one cell).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MIN_PASS_THROUGH = 2
OCCUPANCY_THRESHOLD = 0.1
UNKNOWN, FREE, OCCUPIED = -1, 0, 100


@dataclass
class ScanCells:
    """One scan's contribution: passed and hit cells (absolute lattice indices) and its box."""

    pass_ix: np.ndarray
    pass_iy: np.ndarray
    hit_ix: np.ndarray
    hit_iy: np.ndarray
    box: tuple[int, int, int, int]  # ix_min, iy_min, ix_max, iy_max (inclusive)


def raytrace(origin: np.ndarray, ends: np.ndarray, hit: np.ndarray, resolution: float) -> ScanCells:
    """The cells of rays from ``origin`` (x, y) to ``ends`` (N, 2); ``hit[i]`` marks a valid end
    point. Cells along a ray are sampled every resolution/2 (each cell counted once per ray);
    the end cell is not a pass of its own ray except through the hit."""
    ox, oy = float(origin[0]), float(origin[1])
    o_ix, o_iy = math.floor(ox / resolution), math.floor(oy / resolution)
    if len(ends) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return ScanCells(empty, empty, empty, empty, (o_ix, o_iy, o_ix, o_iy))
    vx, vy = ends[:, 0] - ox, ends[:, 1] - oy
    length = np.hypot(vx, vy)
    step = resolution / 2.0
    counts = np.maximum(np.ceil(length / step).astype(np.int64), 1)
    ray = np.repeat(np.arange(len(ends)), counts)
    starts = np.cumsum(counts) - counts
    k = np.arange(counts.sum()) - np.repeat(starts, counts)
    t = k / counts[ray]
    ix = np.floor((ox + t * vx[ray]) / resolution).astype(np.int64)
    iy = np.floor((oy + t * vy[ray]) / resolution).astype(np.int64)
    end_ix = np.floor(ends[:, 0] / resolution).astype(np.int64)
    end_iy = np.floor(ends[:, 1] / resolution).astype(np.int64)
    keep = (ix != end_ix[ray]) | (iy != end_iy[ray])  # the end cell is not passed by its ray
    new = np.ones(len(ix), dtype=bool)  # a cell repeated along the same ray counts once
    new[1:] = (ix[1:] != ix[:-1]) | (iy[1:] != iy[:-1]) | (ray[1:] != ray[:-1])
    keep &= new
    hx, hy = end_ix[hit], end_iy[hit]
    all_x = np.concatenate([end_ix, [o_ix]])
    all_y = np.concatenate([end_iy, [o_iy]])
    box = (int(all_x.min()), int(all_y.min()), int(all_x.max()), int(all_y.max()))
    # hits add a pass as well (Karto increments both counters for a valid end point)
    return ScanCells(np.concatenate([ix[keep], hx]), np.concatenate([iy[keep], hy]), hx, hy, box)


class CountGrid:
    """Running pass / hit totals on the world lattice, growing as scans arrive."""

    def __init__(self, resolution: float) -> None:
        self.resolution = resolution
        self.ox = self.oy = 0  # lattice index of cell [0, 0]
        self.passes = np.zeros((0, 0), dtype=np.int32)
        self.hits = np.zeros((0, 0), dtype=np.int32)

    def _ensure(self, box: tuple[int, int, int, int]) -> None:
        h, w = self.passes.shape
        if h and box[0] >= self.ox and box[1] >= self.oy and box[2] < self.ox + w and box[3] < self.oy + h:
            return
        margin = 40
        if h:
            x0, y0 = min(box[0], self.ox) - margin, min(box[1], self.oy) - margin
            x1, y1 = max(box[2], self.ox + w - 1) + margin, max(box[3], self.oy + h - 1) + margin
        else:
            x0, y0, x1, y1 = box[0] - margin, box[1] - margin, box[2] + margin, box[3] + margin
        passes = np.zeros((y1 - y0 + 1, x1 - x0 + 1), dtype=np.int32)
        hits = np.zeros_like(passes)
        if h:
            passes[self.oy - y0:self.oy - y0 + h, self.ox - x0:self.ox - x0 + w] = self.passes
            hits[self.oy - y0:self.oy - y0 + h, self.ox - x0:self.ox - x0 + w] = self.hits
        self.passes, self.hits, self.ox, self.oy = passes, hits, x0, y0

    def add(self, cells: ScanCells, sign: int = 1) -> None:
        """Add (sign +1) or take away (-1) one scan's cells."""
        self._ensure(cells.box)
        h, w = self.passes.shape
        for counts, cx, cy in ((self.passes, cells.pass_ix, cells.pass_iy),
                               (self.hits, cells.hit_ix, cells.hit_iy)):
            if len(cx):
                flat = (cy - self.oy) * w + (cx - self.ox)
                counts.reshape(-1)[:] += sign * np.bincount(flat, minlength=h * w).astype(np.int32)

    def occupancy(self, box: tuple[int, int, int, int]) -> np.ndarray:
        """The -1 / 0 / 100 grid over ``box`` (rows = y), Karto's UpdateCell rule."""
        self._ensure(box)
        sl = (slice(box[1] - self.oy, box[3] - self.oy + 1), slice(box[0] - self.ox, box[2] - self.ox + 1))
        passes, hits = self.passes[sl], self.hits[sl]
        return occupancy_from_counts(passes, hits)


def occupancy_from_counts(passes: np.ndarray, hits: np.ndarray) -> np.ndarray:
    """-1 where passes <= 2; 100 where hits / passes > 0.1; 0 otherwise."""
    out = np.full(passes.shape, UNKNOWN, dtype=np.int8)
    seen = passes > MIN_PASS_THROUGH
    ratio = np.divide(hits, passes, out=np.zeros(passes.shape), where=seen)
    out[seen] = FREE
    out[seen & (ratio > OCCUPANCY_THRESHOLD)] = OCCUPIED
    return out


def union_box(boxes: list[tuple[int, int, int, int]]) -> tuple[int, int, int, int]:
    a = np.asarray(boxes)
    return int(a[:, 0].min()), int(a[:, 1].min()), int(a[:, 2].max()), int(a[:, 3].max())
