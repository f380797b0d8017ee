"""The costmap grid and Nav2's cost values, after nav2_costmap_2d's ``Costmap2D``.

A :class:`Costmap2D` is a 2D grid of ``uint8`` costs with a resolution (m/cell) and the world
position of its lower-left corner (``origin_x``, ``origin_y``) in frame ``frame_id``. The numpy
array ``data`` has shape ``(size_y, size_x)``: row ``my``, column ``mx``, as an OccupancyGrid's
row-major data. The cost values are Nav2's (nav2_costmap_2d/cost_values.hpp).

Nodes declare their parameters through core.parameters (see core.nav.node_utils).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.io.map_server import MAX_MAP_CELLS
from core.messages import Header, MapMetaData, OccupancyGrid, Point, Pose, Time

# Nav2 cost values (nav2_costmap_2d/include/nav2_costmap_2d/cost_values.hpp).
FREE_SPACE = 0
MAX_NON_OBSTACLE = 252
INSCRIBED_INFLATED_OBSTACLE = 253
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255

# A costmap has at most as many cells as a map may have (2048 x 2048): one byte a cell here, but
# the planner and the inflation layer keep several arrays of that size.
MAX_COSTMAP_CELLS = MAX_MAP_CELLS


class CostmapSizeError(ValueError):
    """A costmap geometry that would need more than :data:`MAX_COSTMAP_CELLS` cells."""


def check_costmap_size(size_x: int, size_y: int, where: str = "Costmap2D") -> None:
    """Refuse (before allocating) a grid of more than :data:`MAX_COSTMAP_CELLS` cells."""
    if size_x * size_y > MAX_COSTMAP_CELLS:
        side = math.isqrt(MAX_COSTMAP_CELLS)
        raise CostmapSizeError(f"{where}: {size_x} x {size_y} = {size_x * size_y} cells; "
                               f"costmaps are limited to {MAX_COSTMAP_CELLS} cells ({side} x {side})")


def _cost_translation_table() -> np.ndarray:
    """Costmap cost -> OccupancyGrid value, as Nav2's Costmap2DPublisher translates them:
    0 -> 0, 1..252 -> 1..98 linearly, 253 -> 99, 254 -> 100, 255 -> -1."""
    table = np.zeros(256, dtype=np.int8)
    for i in range(1, 253):
        table[i] = 1 + (97 * (i - 1)) // 251
    table[INSCRIBED_INFLATED_OBSTACLE] = 99
    table[LETHAL_OBSTACLE] = 100
    table[NO_INFORMATION] = -1
    return table


COST_TRANSLATION_TABLE = _cost_translation_table()


@dataclass
class Costmap2D:
    """A grid of costs. ``data[my, mx]`` is the cost of cell (mx, my)."""

    size_x: int
    size_y: int
    resolution: float
    origin_x: float = 0.0
    origin_y: float = 0.0
    default_value: int = FREE_SPACE
    frame_id: str = "map"
    data: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.size_x < 0 or self.size_y < 0:
            raise ValueError(f"Costmap2D: size must be >= 0, got {self.size_x} x {self.size_y}")
        if not self.resolution > 0.0:
            raise ValueError(f"Costmap2D: resolution must be > 0, got {self.resolution}")
        check_costmap_size(self.size_x, self.size_y)
        if self.data is None:
            self.data = np.full((self.size_y, self.size_x), self.default_value, dtype=np.uint8)
        else:
            self.data = np.asarray(self.data, dtype=np.uint8)
            if self.data.shape != (self.size_y, self.size_x):
                raise ValueError(f"Costmap2D: data has shape {self.data.shape}, expected "
                                 f"({self.size_y}, {self.size_x})")

    # --- geometry -------------------------------------------------------------------------

    @property
    def size_in_meters_x(self) -> float:
        return self.size_x * self.resolution

    @property
    def size_in_meters_y(self) -> float:
        return self.size_y * self.resolution

    def copy(self) -> "Costmap2D":
        return Costmap2D(self.size_x, self.size_y, self.resolution, self.origin_x, self.origin_y,
                         self.default_value, self.frame_id, self.data.copy())

    def cell_distance(self, world_dist: float) -> int:
        """A world distance in whole cells, rounded up (Nav2's ``cellDistance``)."""
        return int(max(0.0, math.ceil(world_dist / self.resolution)))

    def world_to_map(self, wx: float, wy: float) -> tuple[int, int] | None:
        """The cell holding world point (wx, wy), or None when it lies outside the grid."""
        if wx < self.origin_x or wy < self.origin_y:
            return None
        mx = int((wx - self.origin_x) / self.resolution)
        my = int((wy - self.origin_y) / self.resolution)
        if mx < self.size_x and my < self.size_y:
            return mx, my
        return None

    def world_to_map_array(self, wx: np.ndarray, wy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`world_to_map`: integer cell indices (mx, my) and a mask of the
        points that fall inside the grid (indices of the others are meaningless)."""
        fx = (np.asarray(wx, dtype=float) - self.origin_x) / self.resolution
        fy = (np.asarray(wy, dtype=float) - self.origin_y) / self.resolution
        mx = np.floor(fx).astype(np.int64)
        my = np.floor(fy).astype(np.int64)
        inside = (mx >= 0) & (my >= 0) & (mx < self.size_x) & (my < self.size_y)
        return mx, my, inside

    def map_to_world(self, mx: float, my: float) -> tuple[float, float]:
        """World coordinates of the centre of cell (mx, my)."""
        return (self.origin_x + (mx + 0.5) * self.resolution,
                self.origin_y + (my + 0.5) * self.resolution)

    def in_bounds(self, mx: int, my: int) -> bool:
        return 0 <= mx < self.size_x and 0 <= my < self.size_y

    # --- costs ----------------------------------------------------------------------------

    def get_cost(self, mx: int, my: int) -> int:
        return int(self.data[my, mx])

    def set_cost(self, mx: int, my: int, cost: int) -> None:
        self.data[my, mx] = cost

    def cost_at_world(self, wx: float, wy: float, outside: int = NO_INFORMATION) -> int:
        """Cost of the cell under world point (wx, wy); ``outside`` when off the grid."""
        cell = self.world_to_map(wx, wy)
        return outside if cell is None else int(self.data[cell[1], cell[0]])

    def reset_map(self) -> None:
        """Every cell back to ``default_value``."""
        self.data.fill(self.default_value)

    def resize(self, size_x: int, size_y: int, resolution: float, origin_x: float, origin_y: float) -> None:
        """New geometry; every cell back to ``default_value``. A geometry over the size limit
        raises :class:`CostmapSizeError` and leaves the costmap as it was."""
        check_costmap_size(int(size_x), int(size_y))
        self.size_x, self.size_y, self.resolution = int(size_x), int(size_y), float(resolution)
        self.origin_x, self.origin_y = float(origin_x), float(origin_y)
        self.data = np.full((self.size_y, self.size_x), self.default_value, dtype=np.uint8)

    def update_origin(self, new_origin_x: float, new_origin_y: float) -> None:
        """Move the grid (rolling window): the origin snaps to whole cells, the overlap keeps
        its costs and the newly uncovered cells get ``default_value`` (Nav2 ``updateOrigin``)."""
        cell_ox = int((new_origin_x - self.origin_x) / self.resolution)
        cell_oy = int((new_origin_y - self.origin_y) / self.resolution)
        if cell_ox == 0 and cell_oy == 0:
            return
        new = np.full_like(self.data, self.default_value)
        # Overlap in old-grid cell coordinates.
        x0, x1 = max(0, cell_ox), min(self.size_x, self.size_x + cell_ox)
        y0, y1 = max(0, cell_oy), min(self.size_y, self.size_y + cell_oy)
        if x0 < x1 and y0 < y1:
            new[y0 - cell_oy:y1 - cell_oy, x0 - cell_ox:x1 - cell_ox] = self.data[y0:y1, x0:x1]
        self.data = new
        self.origin_x += cell_ox * self.resolution
        self.origin_y += cell_oy * self.resolution

    # --- messages -------------------------------------------------------------------------

    def to_occupancy_grid(self, stamp: Time | None = None) -> OccupancyGrid:
        """The costmap as Nav2 publishes it (``/global_costmap/costmap``): an OccupancyGrid whose
        values are the costs through Nav2's translation table. ``data`` is a new int8 numpy
        array (one table lookup over the grid, no Python lists), so a message already
        published never changes under its subscribers."""
        info = MapMetaData(map_load_time=stamp or Time(), resolution=self.resolution,
                           width=self.size_x, height=self.size_y,
                           origin=Pose(position=Point(x=self.origin_x, y=self.origin_y)))
        data = np.take(COST_TRANSLATION_TABLE, self.data.reshape(-1))
        return OccupancyGrid(header=Header(stamp=stamp or Time(), frame_id=self.frame_id), info=info,
                             data=data)
