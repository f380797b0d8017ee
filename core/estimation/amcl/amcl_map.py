"""nav2_amcl's map (``map_t``, ``convertMap``, ``map_update_cspace``), quirks included.

What AMCL makes of a nav_msgs/OccupancyGrid (reference localization.md §2.5):

* cell value 0 → free (occ_state −1), 100 → occupied (+1), **every other value → unknown (0)**:
  a scale-mode map with values 1–99 is unknown to AMCL;
* world → grid is ``i = floor((x − origin_x) / res + 0.5)``: rounding, so a cell's reference
  point is ``origin + i·res``, the cell's *corner* in OccupancyGrid terms (half a cell off the
  usual centre convention); grid → world is ``origin + i·res``;
* the origin's yaw is ignored (AMCL reads only position.x and position.y);
* the likelihood field ``occ_dist``: distance (m) from each cell to the nearest occupied cell,
  capped at ``max_occ_dist`` (laser_likelihood_max_dist); only value-100 cells seed it. navlab
  computes it with an exact Euclidean distance transform (scipy.ndimage) instead of nav2's
  brushfire, which is exact up to the brushfire's own approximations;
* free cells (occ_state −1) are the candidates for uniform (global / recovery) samples, in
  nav2's order (i outer, j inner); with ``freespace_downsampling`` every 2nd i and j.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from core.messages import OccupancyGrid

FREE, UNKNOWN, OCCUPIED = -1, 0, 1


class AmclMapError(ValueError):
    """A map message AMCL cannot use (nav2_util::validateMsg would reject it)."""


@dataclass
class AmclMap:
    """The map as nav2_amcl holds it. Arrays are indexed [j, i] (row = y, column = x)."""

    size_x: int
    size_y: int
    resolution: float
    origin_x: float
    origin_y: float
    occ_state: np.ndarray  # int8 (size_y, size_x): -1 free, 0 unknown, +1 occupied
    occ_dist: np.ndarray  # float64 (size_y, size_x), metres, capped at max_occ_dist
    max_occ_dist: float
    free_cells: np.ndarray  # (k, 2) int (i, j) of the free cells, nav2's order

    @classmethod
    def from_grid(cls, grid: OccupancyGrid, max_occ_dist: float,
                  freespace_downsampling: bool = False) -> "AmclMap":
        """convertMap + map_update_cspace + createFreeSpaceVector."""
        info = grid.info
        width, height, res = int(info.width), int(info.height), float(info.resolution)
        data = np.asarray(grid.data)
        if width <= 0 or height <= 0 or data.size != width * height:
            raise AmclMapError(f"map: expected width*height = {width}*{height} cells with "
                               f"width, height > 0, got {data.size} cells")
        if not np.isfinite(res) or res <= 0:
            raise AmclMapError(f"map: resolution must be a positive number, got {res}")
        ox, oy = float(info.origin.position.x), float(info.origin.position.y)
        if not (np.isfinite(ox) and np.isfinite(oy)):
            raise AmclMapError(f"map: origin must be finite, got ({ox}, {oy})")
        values = data.astype(np.int16).reshape(height, width)
        occ = np.full((height, width), UNKNOWN, dtype=np.int8)
        occ[values == 0] = FREE
        occ[values == 100] = OCCUPIED
        amcl_map = cls(width, height, res, ox, oy, occ, np.empty(0), 0.0,
                       _free_cells(occ, freespace_downsampling))
        amcl_map.update_cspace(max_occ_dist)
        return amcl_map

    def update_cspace(self, max_occ_dist: float) -> None:
        """(Re)compute the likelihood field, capped at ``max_occ_dist`` metres."""
        obstacles = self.occ_state == OCCUPIED
        if obstacles.any():
            dist = distance_transform_edt(~obstacles) * self.resolution
            self.occ_dist = np.minimum(dist, max_occ_dist)
        else:
            self.occ_dist = np.full(self.occ_state.shape, float(max_occ_dist))
        self.max_occ_dist = float(max_occ_dist)

    def world_to_grid(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MAP_GXWX / MAP_GYWY: ``floor((x − origin) / res + 0.5)`` (rounding, the quirk)."""
        i = np.floor((np.asarray(x) - self.origin_x) / self.resolution + 0.5).astype(np.int64)
        j = np.floor((np.asarray(y) - self.origin_y) / self.resolution + 0.5).astype(np.int64)
        return i, j

    def grid_to_world(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MAP_WXGX / MAP_WYGY: ``origin + i·res`` (a cell corner in OccupancyGrid terms)."""
        return (self.origin_x + np.asarray(i) * self.resolution,
                self.origin_y + np.asarray(j) * self.resolution)

    def valid(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """MAP_VALID."""
        return (i >= 0) & (i < self.size_x) & (j >= 0) & (j < self.size_y)

    def padded(self, field: np.ndarray, off_map: float) -> np.ndarray:
        """``field`` with a one-cell border of ``off_map`` and flattened: look up cell (i, j),
        clipped to [-1, size], at ``(j + 1) * (size_x + 2) + i + 1`` (off-map → the border)."""
        out = np.full((self.size_y + 2, self.size_x + 2), off_map, dtype=float)
        out[1:-1, 1:-1] = field
        return out.reshape(-1)

    def padded_index(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Flat indices into :meth:`padded` arrays; off-map cells land on the border."""
        np.clip(i, -1, self.size_x, out=i)
        np.clip(j, -1, self.size_y, out=j)
        return (j + 1) * (self.size_x + 2) + (i + 1)


def _free_cells(occ: np.ndarray, downsample: bool) -> np.ndarray:
    step = 2 if downsample else 1
    sub = occ[::step, ::step]  # [j, i]
    i_idx, j_idx = np.nonzero(sub.T == FREE)  # i outer, j inner, as nav2's double loop
    return np.stack([i_idx * step, j_idx * step], axis=1).astype(np.int64)
