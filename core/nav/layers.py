"""Costmap layers and the layered costmap, after nav2_costmap_2d.

- :class:`StaticLayer` turns an OccupancyGrid (the ``/map``) into costs (Nav2 ``interpretValue``).
- :class:`ObstacleLayer` marks laser hits as lethal and clears the cells each beam passes through
  (ray tracing), keeping its marks between updates as Nav2's obstacle layer does.
- :class:`InflationLayer` spreads Nav2's exponential cost around lethal cells.
- :class:`LayeredCostmap` is the costmap without topics (Nav2 ``LayeredCostmap``): a master
  :class:`Costmap2D` the layers write into in order; inputs (map, scan points, robot pose) are
  handed in by the caller.
- :func:`declare_layered_costmap` declares a costmap node's parameters (Nav2 names, defaults
  and ranges), loads its ``plugins`` and ``filters`` through :data:`LAYERS` (the one plugin
  loader for costmap layers) and builds the :class:`LayeredCostmap`.

Everything is numpy, with the ray walk compiled by numba; no clocks, no topics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Protocol

import numpy as np
from numba import njit
from scipy.ndimage import distance_transform_edt

from core.io.params import ParameterSet
from core.laser_geometry import beam_trig, valid_mask
from core.messages import LaserScan, OccupancyGrid
from core.nav.costmap_2d import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    MAX_COSTMAP_CELLS,
    NO_INFORMATION,
    Costmap2D,
)
from core.nav.footprint import (
    circumscribed_radius,
    footprint_cells,
    footprint_from_radius,
    footprint_to_string,
    inscribed_radius,
    pad_footprint,
    parse_footprint,
)
from core.nav.node_utils import (NodeParameterGroups, at_most, declare_plugin, finish,
                                 first_problem, load_plugin, parameter_set, stand_in_prefixes)
from core.parameters import NodeParameters, param
from core.plugins import ClassLoader, LoadedPlugin

class Layer(Protocol):
    """What the layered costmap asks of a layer (Nav2 ``Layer``). ``Params`` is the dataclass
    of the layer's own parameters (declared under ``<layer name>.``); ``set_params`` takes new
    values while running."""

    name: str
    enabled: bool
    clearable: bool
    Params: type

    def set_params(self, params: Any) -> None: ...

    def match_size(self, master: Costmap2D) -> None: ...
    def update_origin(self, origin_x: float, origin_y: float) -> None: ...
    def update_costs(self, master: Costmap2D, robot_pose: tuple[float, float, float]) -> None: ...
    def reset(self) -> None: ...


# --- static layer -------------------------------------------------------------------------


@dataclass
class StaticLayerParams:
    """StaticLayer's own parameters (``static_layer.*``); how map values become costs is read
    from the costmap node (:class:`CostmapParams`), as in Nav2."""

    enabled: bool = param(True, "Whether the layer writes into the costmap")
    map_topic: str = param("map", "Topic of the map (nav_msgs/OccupancyGrid); navlab's map "
                                  "is /map", read_only=True)
    map_subscribe_transient_local: bool = param(True, "Take the map with transient-local "
                                                      "(latched) QoS; /map is latched in navlab",
                                                read_only=True)
    footprint_clearing_enabled: bool = param(False, "Clear the map's cells under the robot's "
                                                    "footprint")


def occupancy_to_costs(grid: OccupancyGrid, params: "CostmapParams",
                       where: str = "OccupancyGrid") -> np.ndarray:
    """An OccupancyGrid's data (-1 unknown, 0..100) as costs, shape (height, width), following
    Nav2 ``StaticLayer::interpretValue`` with the costmap node's ``track_unknown_space``,
    ``lethal_cost_threshold``, ``unknown_cost_value`` and ``trinary_costmap``. Raises
    ``ValueError`` for malformed grids."""
    w, h = int(grid.info.width), int(grid.info.height)
    raw = np.asarray(grid.data)
    if raw.size != w * h:
        raise ValueError(f"{where}.data: expected width*height = {w}*{h} = {w * h} values, got {raw.size}")
    if not grid.info.resolution > 0:
        raise ValueError(f"{where}.info.resolution: expected > 0, got {grid.info.resolution}")
    if abs(grid.info.origin.orientation.yaw()) > 1e-6:
        raise ValueError(f"{where}.info.origin.orientation: rotated map origins are not supported")
    values = raw.astype(np.int64).reshape(h, w)
    bad = (values < -1) | (values > 100)
    if bad.any():
        i = int(np.flatnonzero(bad.ravel())[0])
        raise ValueError(f"{where}.data[{i}] = {int(values.ravel()[i])}: expected -1 (unknown) or 0..100")
    value = (values & 0xFF).astype(np.int64)  # int8 -> unsigned char, as Nav2 reads it
    unknown = value == params.unknown_cost_value
    lethal = (value >= params.lethal_cost_threshold) & ~unknown
    if params.trinary_costmap:
        costs = np.zeros((h, w), dtype=np.uint8)
    else:
        costs = (value / params.lethal_cost_threshold * LETHAL_OBSTACLE).astype(np.uint8)
    costs[lethal] = LETHAL_OBSTACLE
    costs[unknown] = NO_INFORMATION if params.track_unknown_space else FREE_SPACE
    return costs


class StaticLayer:
    """The map as costs. Not clearable (Nav2)."""

    clearable = False
    Params = StaticLayerParams
    changed: Any = None  # the layered costmap's callback after a parameter change

    def __init__(self, name: str = "static_layer", params: StaticLayerParams | None = None,
                 costmap_params: "CostmapParams | None" = None) -> None:
        self.name = name
        self.costmap_params = costmap_params or CostmapParams()
        self.set_params(params or StaticLayerParams())
        self.grid: Costmap2D | None = None
        self.footprint: np.ndarray | None = None
        self.maps_received = 0

    def set_params(self, params: StaticLayerParams) -> None:
        self.params = params
        self.enabled = params.enabled

    def set_map(self, grid: OccupancyGrid, where: str = "OccupancyGrid") -> None:
        """Take a new map (what Nav2 does on ``/map``)."""
        costs = occupancy_to_costs(grid, self.costmap_params, where)
        info = grid.info
        self.grid = Costmap2D(int(info.width), int(info.height), float(info.resolution),
                              float(info.origin.position.x), float(info.origin.position.y),
                              NO_INFORMATION, grid.header.frame_id or "map", costs)
        self.maps_received += 1

    def match_size(self, master: Costmap2D) -> None:
        pass

    def update_origin(self, origin_x: float, origin_y: float) -> None:
        pass

    def reset(self) -> None:
        pass  # the map stays; Nav2 reprocesses the same map

    def update_costs(self, master: Costmap2D, robot_pose: tuple[float, float, float]) -> None:
        if self.grid is None:
            return
        g = self.grid
        same = (g.size_x, g.size_y) == (master.size_x, master.size_y) and \
            abs(g.origin_x - master.origin_x) < 1e-9 and abs(g.origin_y - master.origin_y) < 1e-9 and \
            abs(g.resolution - master.resolution) < 1e-12
        if same:
            layer = g.data
        else:  # rolling window or other geometry: sample the map at each master cell centre
            xs = master.origin_x + (np.arange(master.size_x) + 0.5) * master.resolution
            ys = master.origin_y + (np.arange(master.size_y) + 0.5) * master.resolution
            mx, my, inside = g.world_to_map_array(*np.meshgrid(xs, ys))
            layer = np.full(master.data.shape, NO_INFORMATION, dtype=np.uint8)
            layer[inside] = g.data[my[inside], mx[inside]]
        if self.costmap_params.use_maximum:
            _update_with_max(master.data, layer)
        else:
            master.data[...] = layer
        if self.params.footprint_clearing_enabled and self.footprint is not None:
            mx, my, _ = footprint_cells(master, self.footprint, *robot_pose)
            master.data[my, mx] = FREE_SPACE


def _update_with_max(master: np.ndarray, layer: np.ndarray) -> None:
    """Nav2 ``updateWithMax``: unknown layer cells are skipped; a known layer cell replaces an
    unknown or lower master cell."""
    if master.shape != layer.shape:
        raise ValueError(f"updateWithMax: layer of shape {layer.shape} over a master of "
                         f"shape {master.shape}")
    if not master.flags.c_contiguous:  # no flat view to write through
        take = (layer != NO_INFORMATION) & ((master == NO_INFORMATION) | (master < layer))
        master[take] = layer[take]
        return
    _update_with_max_kernel(master.reshape(-1), np.ascontiguousarray(layer).reshape(-1))


@njit(cache=True)
def _update_with_max_kernel(master: np.ndarray, layer: np.ndarray) -> None:
    """:func:`_update_with_max` over flat views."""
    for i in range(master.shape[0]):
        v = layer[i]
        if v != NO_INFORMATION and (master[i] == NO_INFORMATION or master[i] < v):
            master[i] = v


# --- obstacle layer -----------------------------------------------------------------------


@dataclass
class ObservationSourceParams:
    """One entry of ``observation_sources`` (``obstacle_layer.<source>.*``, Nav2 names and
    defaults)."""

    topic: str = param("", "Topic of the source's sensor_msgs/LaserScan (relative names are "
                           "taken from the root: 'scan' is /scan); empty: /<source name>",
                       read_only=True)
    sensor_frame: str = param("", "Frame of the sensor; empty: the scan's header.frame_id",
                              read_only=True)
    data_type: str = param("LaserScan", "Message type of the source; navlab reads LaserScan",
                           read_only=True)
    marking: bool = param(True, "Mark the cells where the beams end as lethal")
    clearing: bool = param(False, "Clear the cells each beam passes through (ray tracing)")
    inf_is_valid: bool = param(False, "Take +inf readings as free space out to range_max "
                                      "(clearing rays)")
    obstacle_max_range: float = param(2.5, "Mark hits closer than this (m)", range=(0.0, 100.0))
    obstacle_min_range: float = param(0.0, "Mark hits at least this far (m)", range=(0.0, 100.0))
    raytrace_max_range: float = param(3.0, "Clear along beams up to this distance (m)",
                                      range=(0.0, 100.0))
    raytrace_min_range: float = param(0.0, "Clear along beams from this distance on (m)",
                                      range=(0.0, 100.0))
    min_obstacle_height: float = param(0.0, "Lowest obstacle height marked (m); navlab's "
                                            "scans are planar, so heights are not used",
                                       range=(-100.0, 100.0))
    max_obstacle_height: float = param(2.0, "Highest obstacle height marked (m); not used "
                                            "(planar scans)", range=(-100.0, 100.0))
    observation_persistence: float = param(0.0, "How long an observation is kept (s); navlab "
                                                "uses each scan once (0)", range=(0.0, 3600.0))
    expected_update_rate: float = param(0.0, "Expected time between readings (s), 0: no "
                                             "check; not checked by navlab", range=(0.0, 3600.0))

    def problem(self) -> tuple[str, str] | None:
        """A combination Nav2 would not accept (or navlab cannot read)."""
        if self.data_type != "LaserScan":
            return "data_type", f"navlab supports 'LaserScan', got {self.data_type!r}"
        return first_problem(
            at_most("obstacle_min_range", self.obstacle_min_range, "obstacle_max_range",
                    self.obstacle_max_range),
            at_most("raytrace_min_range", self.raytrace_min_range, "raytrace_max_range",
                    self.raytrace_max_range),
            at_most("min_obstacle_height", self.min_obstacle_height, "max_obstacle_height",
                    self.max_obstacle_height))


@dataclass
class ObstacleLayerParams:
    """ObstacleLayer's own parameters (``obstacle_layer.*``)."""

    enabled: bool = param(True, "Whether the layer writes into the costmap")
    footprint_clearing_enabled: bool = param(True, "Clear the layer's marks under the robot's "
                                                   "footprint")
    max_obstacle_height: float = param(2.0, "Highest obstacle height marked (m); not used "
                                            "(planar scans)", range=(-100.0, 100.0))
    combination_method: int = param(1, "How the layer writes into the costmap: 0 overwrite, "
                                       "1 maximum, 2 maximum without overwriting unknown cells",
                                    range=(0, 2, 1))
    observation_sources: str = param("", "Space-separated names of the sources; each one's "
                                         "parameters are under obstacle_layer.<name>.",
                                     read_only=True)


def scan_to_points(scan: LaserScan, sensor_x: float, sensor_y: float, sensor_yaw: float,
                   inf_is_valid: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A LaserScan as points in the frame the sensor pose is given in, plus a mask of the beams
    that hit something (the others are clearing-only rays at ``range_max``).

    The hits are laser_geometry's projection (:func:`core.laser_geometry.project_laser`:
    finite readings within [range_min, range_max], the same numbers bit for bit, from the
    beams' cos and sin held per scan geometry); with ``inf_is_valid`` each +inf reading adds a
    clearing ray to ``range_max``, as Nav2's obstacle layer does."""
    ranges = np.asarray(scan.ranges, dtype=float)
    cos, sin = beam_trig(scan)
    ok = valid_mask(scan, ranges=ranges)
    r = ranges[ok]
    local = np.column_stack([r * cos[ok], r * sin[ok]])
    hits = np.ones(len(local), dtype=bool)
    if inf_is_valid:
        free = ranges == np.inf
        if free.any():
            rays = scan.range_max * np.column_stack([cos[free], sin[free]])
            local = np.vstack([local, rays])
            hits = np.concatenate([hits, np.zeros(len(rays), dtype=bool)])
    c, s = math.cos(sensor_yaw), math.sin(sensor_yaw)
    pts = np.column_stack([sensor_x + c * local[:, 0] - s * local[:, 1],
                           sensor_y + s * local[:, 0] + c * local[:, 1]])
    return pts, hits


def _clip_to_grid(grid: Costmap2D, ox: float, oy: float, pts: np.ndarray) -> np.ndarray:
    """Shorten rays from (ox, oy) that leave the grid to end on its border (Nav2 raytraceFreespace)."""
    x0, y0 = grid.origin_x, grid.origin_y
    x1 = x0 + grid.size_in_meters_x - 0.001
    y1 = y0 + grid.size_in_meters_y - 0.001
    d = pts - (ox, oy)
    t = np.ones(len(pts))
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo, hi, axis, o in ((x0, x1, 0, ox), (y0, y1, 1, oy)):
            p = pts[:, axis]
            t = np.where(p < lo, np.minimum(t, (lo - o) / d[:, axis]), t)
            t = np.where(p > hi, np.minimum(t, (hi - o) / d[:, axis]), t)
    return (ox, oy) + d * np.clip(t, 0.0, 1.0)[:, None]


def _ray_steps(grid: Costmap2D, ox: float, oy: float, ends: np.ndarray, max_range: float,
               min_range: float) -> tuple | None:
    """Per ray: the origin cell, the cell offsets to the end cell (dx, dy), the major-axis
    step count n, the length in cells, the last step index walked and the first cell distance
    kept (``min_range`` in cells); None when the origin is off the grid or there are no rays."""
    o = grid.world_to_map(ox, oy)
    if o is None or len(ends) == 0:
        return None
    ends = _clip_to_grid(grid, ox, oy, ends)
    emx, emy, inside = grid.world_to_map_array(ends[:, 0], ends[:, 1])
    emx, emy = np.clip(emx, 0, grid.size_x - 1), np.clip(emy, 0, grid.size_y - 1)
    dx, dy = emx - o[0], emy - o[1]
    n = np.maximum(np.abs(dx), np.abs(dy))
    dist = np.hypot(dx, dy)
    max_cells = grid.cell_distance(max_range)
    min_cells = grid.cell_distance(min_range) if min_range > 0 else 0
    scale = np.where(dist > 0, np.minimum(1.0, max_cells / np.maximum(dist, 1e-12)), 1.0)
    length = np.floor(scale * n).astype(np.int64)  # last step index, inclusive
    if min_cells > 0:
        keep = dist >= min_cells
        dx, dy, n, dist, length = dx[keep], dy[keep], n[keep], dist[keep], length[keep]
    return o, dx, dy, n, dist, length, min_cells


@njit(cache=True)
def _walk_rays(ox: int, oy: int, dx: np.ndarray, dy: np.ndarray, n: np.ndarray,
               dist: np.ndarray, length: np.ndarray, min_cells: int, out_x: np.ndarray,
               out_y: np.ndarray) -> int:
    """Every ray's cells (see :func:`raytrace_cells`) into ``out_x`` / ``out_y``; returns the
    count."""
    count = 0
    for r in range(dx.shape[0]):
        nn = max(n[r], 1)
        adx, ady = abs(dx[r]), abs(dy[r])
        sx = 1 if dx[r] > 0 else (-1 if dx[r] < 0 else 0)
        sy = 1 if dy[r] > 0 else (-1 if dy[r] < 0 else 0)
        for k in range(length[r] + 1):
            if min_cells > 0 and (k * dist[r] / nn) < min_cells:
                continue
            out_x[count] = ox + sx * int(np.floor(k * adx / nn + 0.5))
            out_y[count] = oy + sy * int(np.floor(k * ady / nn + 0.5))
            count += 1
    return count


def raytrace_cells(grid: Costmap2D, ox: float, oy: float, ends: np.ndarray,
                   max_range: float, min_range: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Cells on the lines from (ox, oy) to each end point, as Nav2's Bresenham ``raytraceLine``
    walks them: one cell per step along the major axis, from the origin cell to the end cell
    inclusive, cut at ``max_range`` and starting at ``min_range``. Returns flat (mx, my)."""
    rays = _ray_steps(grid, ox, oy, ends, max_range, min_range)
    if rays is None:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    o, dx, dy, n, dist, length, min_cells = rays
    total = int((length + 1).sum())
    cx, cy = np.empty(total, dtype=np.int64), np.empty(total, dtype=np.int64)
    if total == 0:
        return cx, cy
    count = _walk_rays(o[0], o[1], dx, dy, n, dist, length, min_cells, cx, cy)
    return cx[:count], cy[:count]


@njit(cache=True, error_model="numpy")
def _clear_rays_kernel(ox: float, oy: float, px: np.ndarray, py: np.ndarray, o0: int, o1: int,
                       grid_x: float, grid_y: float, resolution: float, max_cells: int,
                       min_cells: int, data: np.ndarray, value: int) -> None:
    """:func:`raytrace_clear` in one pass per ray: :func:`_clip_to_grid`, the end cell, the
    step count and cut of :func:`_ray_steps`, then :func:`_walk_rays`, with the same float
    operations in the same order (numpy's division semantics)."""
    size_y, size_x = data.shape
    x1 = grid_x + size_x * resolution - 0.001
    y1 = grid_y + size_y * resolution - 0.001
    for r in range(px.shape[0]):
        dxw = px[r] - ox
        dyw = py[r] - oy
        t = 1.0
        if px[r] < grid_x:
            t = min(t, (grid_x - ox) / dxw)
        if px[r] > x1:
            t = min(t, (x1 - ox) / dxw)
        if py[r] < grid_y:
            t = min(t, (grid_y - oy) / dyw)
        if py[r] > y1:
            t = min(t, (y1 - oy) / dyw)
        t = min(max(t, 0.0), 1.0)
        emx = int(np.floor((ox + dxw * t - grid_x) / resolution))
        emy = int(np.floor((oy + dyw * t - grid_y) / resolution))
        emx = min(max(emx, 0), size_x - 1)
        emy = min(max(emy, 0), size_y - 1)
        dx = emx - o0
        dy = emy - o1
        adx, ady = abs(dx), abs(dy)
        n = max(adx, ady)
        dist = math.hypot(float(dx), float(dy))
        scale = min(1.0, max_cells / max(dist, 1e-12)) if dist > 0 else 1.0
        length = int(np.floor(scale * n))
        if min_cells > 0 and not dist >= min_cells:
            continue
        nn = max(n, 1)
        sx = 1 if dx > 0 else (-1 if dx < 0 else 0)
        sy = 1 if dy > 0 else (-1 if dy < 0 else 0)
        for k in range(length + 1):
            if min_cells > 0 and (k * dist / nn) < min_cells:
                continue
            data[o1 + sy * int(np.floor(k * ady / nn + 0.5)),
                 o0 + sx * int(np.floor(k * adx / nn + 0.5))] = value


def raytrace_clear(grid: Costmap2D, ox: float, oy: float, ends: np.ndarray, max_range: float,
                   min_range: float = 0.0, value: int = FREE_SPACE) -> None:
    """Set every cell :func:`raytrace_cells` returns to ``value`` (the obstacle layer's
    clearing), without building the cell list."""
    o = grid.world_to_map(ox, oy)
    if o is None or len(ends) == 0:
        return
    ends = np.asarray(ends, dtype=np.float64)
    max_cells = grid.cell_distance(max_range)
    min_cells = grid.cell_distance(min_range) if min_range > 0 else 0
    _clear_rays_kernel(float(ox), float(oy), np.ascontiguousarray(ends[:, 0]),
                       np.ascontiguousarray(ends[:, 1]), o[0], o[1], float(grid.origin_x),
                       float(grid.origin_y), float(grid.resolution), max_cells, min_cells,
                       grid.data, value)


@njit(cache=True)
def _mark_kernel(px: np.ndarray, py: np.ndarray, hits: np.ndarray, ox: float, oy: float,
                 max2: float, min2: float, grid_x: float, grid_y: float, resolution: float,
                 data: np.ndarray, value: int) -> None:
    """The obstacle layer's marking: each hit whose squared distance from (ox, oy) is in
    [min2, max2) sets its cell (if on the grid) to ``value``."""
    size_y, size_x = data.shape
    for i in range(px.shape[0]):
        if not hits[i]:
            continue
        dx = px[i] - ox
        dy = py[i] - oy
        d2 = dx * dx + dy * dy
        if not (d2 < max2 and d2 >= min2):
            continue
        mx = np.floor((px[i] - grid_x) / resolution)
        my = np.floor((py[i] - grid_y) / resolution)
        if mx >= 0 and my >= 0 and mx < size_x and my < size_y:
            data[int(my), int(mx)] = value


class ObstacleLayer:
    """Marks sensor hits as lethal and clears along each ray; marks persist until cleared.

    Feed it with :meth:`add_observation` (points already in the costmap frame)."""

    clearable = True
    Params = ObstacleLayerParams
    changed: Any = None  # the layered costmap's callback after a parameter change

    def __init__(self, name: str = "obstacle_layer", params: ObstacleLayerParams | None = None,
                 sources: dict[str, ObservationSourceParams] | None = None,
                 track_unknown_space: bool = False) -> None:
        self.name = name
        self.set_params(params or ObstacleLayerParams())
        self.sources = sources if sources is not None else {"scan": ObservationSourceParams(clearing=True)}
        default = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self.grid = Costmap2D(0, 0, 1.0, default_value=default)
        self.footprint: np.ndarray | None = None

    def set_params(self, params: ObstacleLayerParams) -> None:
        self.params = params
        self.enabled = params.enabled

    def set_source(self, source: str, params: ObservationSourceParams) -> None:
        self.sources[source] = params

    def topic_of(self, source: str) -> str:
        """The absolute topic of ``source`` (``scan`` → ``/scan``; empty → ``/<source>``)."""
        topic = self.sources[source].topic or source
        return "/" + topic.lstrip("/")

    def match_size(self, master: Costmap2D) -> None:
        self.grid = Costmap2D(master.size_x, master.size_y, master.resolution, master.origin_x,
                              master.origin_y, self.grid.default_value, master.frame_id)

    def update_origin(self, origin_x: float, origin_y: float) -> None:
        self.grid.update_origin(origin_x, origin_y)

    def reset(self) -> None:
        self.grid.reset_map()

    def add_observation(self, sensor_origin: tuple[float, float], points: np.ndarray,
                        hits: np.ndarray | None = None, source: str | None = None) -> None:
        """Clear along the rays from ``sensor_origin`` to ``points`` (N, 2) (if the source is
        ``clearing``), then mark the ``hits`` among them (default: all) within the obstacle range
        (if ``marking``). Everything is in the costmap frame."""
        if source is None:
            source = next(iter(self.sources))
        if source not in self.sources:
            raise ValueError(f"{self.name}: unknown observation source '{source}', "
                             f"expected one of {sorted(self.sources)}")
        sp = self.sources[source]
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        hits = np.ones(len(pts), dtype=bool) if hits is None else np.asarray(hits, dtype=bool)
        ox, oy = float(sensor_origin[0]), float(sensor_origin[1])
        if sp.clearing:
            raytrace_clear(self.grid, ox, oy, pts, sp.raytrace_max_range, sp.raytrace_min_range)
        if sp.marking and len(pts):
            g = self.grid
            _mark_kernel(np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]),
                         np.ascontiguousarray(hits), ox, oy, sp.obstacle_max_range ** 2,
                         sp.obstacle_min_range ** 2, float(g.origin_x), float(g.origin_y),
                         float(g.resolution), g.data, LETHAL_OBSTACLE)

    def clear_area(self, x0: float, y0: float, x1: float, y1: float, invert: bool = False) -> None:
        """Reset the cells strictly inside the world box (or, with ``invert``, all the others)
        to the default value (Nav2 ``CostmapLayer::clearArea``)."""
        g = self.grid
        xs = np.arange(g.size_x)
        ys = np.arange(g.size_y)
        sx, ex = (math.floor((v - g.origin_x) / g.resolution) for v in (x0, x1))
        sy, ey = (math.floor((v - g.origin_y) / g.resolution) for v in (y0, y1))
        inside = ((ys > sy) & (ys < ey))[:, None] & ((xs > sx) & (xs < ex))[None, :]
        g.data[inside != invert] = g.default_value

    def update_costs(self, master: Costmap2D, robot_pose: tuple[float, float, float]) -> None:
        if self.params.footprint_clearing_enabled and self.footprint is not None:
            mx, my, _ = footprint_cells(self.grid, self.footprint, *robot_pose)
            self.grid.data[my, mx] = FREE_SPACE
        layer = self.grid.data
        method = self.params.combination_method
        if method == 0:  # updateWithOverwrite: every known layer cell
            known = layer != NO_INFORMATION
            master.data[known] = layer[known]
        elif method == 1:
            _update_with_max(master.data, layer)
        elif method == 2:  # max, but never over unknown master cells
            take = (layer != NO_INFORMATION) & (master.data != NO_INFORMATION) & (master.data < layer)
            master.data[take] = layer[take]
        else:
            raise ValueError(f"{self.name}.combination_method: expected 0, 1 or 2, got {method}")


# --- inflation layer ----------------------------------------------------------------------


@dataclass
class InflationLayerParams:
    """InflationLayer's parameters (``inflation_layer.*``)."""

    enabled: bool = param(True, "Whether the layer writes into the costmap")
    inflation_radius: float = param(0.55, "Distance from a lethal cell out to which costs are "
                                          "inflated (m)", range=(0.0, 50.0))
    cost_scaling_factor: float = param(10.0, "Exponential decay of the inflated cost with "
                                             "distance (1/m): 252 * exp(-k (d - inscribed))",
                                       range=(0.0, 100.0))
    inflate_unknown: bool = param(False, "Inflate into unknown cells too")
    inflate_around_unknown: bool = param(False, "Inflate around unknown cells as around lethal "
                                                "ones")


def _fields_key(params: Any) -> tuple:
    """The field values of a flat parameter dataclass, in order, as a cache key: what
    ``dataclasses.astuple`` gives for scalar fields, without its recursive deep copy (a fifth
    of the inflation layer's Python per update)."""
    return tuple(vars(params).values())


def inflation_cost(distance_cells: np.ndarray | float, resolution: float, inscribed_radius: float,
                   cost_scaling_factor: float, inflation_radius: float) -> np.ndarray:
    """Nav2 InflationLayer ``computeCost`` for distances (in cells) to the nearest lethal cell:
    254 at 0, 253 within the inscribed radius, ``(unsigned char)(252 * exp(-k (d - r_in)))``
    out to ``ceil(inflation_radius / resolution)`` cells, 0 beyond."""
    d = np.asarray(distance_cells, dtype=float)
    metres = d * resolution
    cell_radius = max(0.0, math.ceil(inflation_radius / resolution))
    with np.errstate(over="ignore"):
        factor = np.exp(-cost_scaling_factor * (metres - inscribed_radius))
    cost = np.where(d <= cell_radius, np.floor((INSCRIBED_INFLATED_OBSTACLE - 1) * factor), 0.0)
    cost = np.where(metres <= inscribed_radius, INSCRIBED_INFLATED_OBSTACLE, cost)
    cost = np.where(d == 0, LETHAL_OBSTACLE, cost)
    return cost.astype(np.uint8)


@njit(cache=True)
def _inflate_kernel(data: np.ndarray, table: np.ndarray, k_max: int, around_unknown: bool,
                    threshold: int, out: np.ndarray) -> bool:
    """:meth:`InflationLayer.inflate` for a non-increasing ``table`` (cost by squared cell
    distance, 0 beyond ``k_max``): each rim seed stamps ``table[k]`` over its disc, keeping the
    largest; then the layer's rule for known and unknown cells into ``out``. False (``out``
    untouched) when there is no seed at all."""
    h, w = data.shape
    cost = np.zeros((h, w), dtype=np.uint8)
    r = 0
    while (r + 1) * (r + 1) <= k_max:
        r += 1
    found = False
    for y in range(h):
        for x in range(w):
            v = data[y, x]
            if not (v == LETHAL_OBSTACLE or (around_unknown and v == NO_INFORMATION)):
                continue
            found = True
            cost[y, x] = table[0]
            rim = False
            for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
                ny, nx = y + dy, x + dx
                if 0 <= ny < h and 0 <= nx < w:
                    nv = data[ny, nx]
                    if not (nv == LETHAL_OBSTACLE or (around_unknown and nv == NO_INFORMATION)):
                        rim = True
            if not rim:
                continue
            for dy in range(-r, r + 1):
                yy = y + dy
                if yy < 0 or yy >= h:
                    continue
                for dx in range(-r, r + 1):
                    xx = x + dx
                    k = dx * dx + dy * dy
                    if xx < 0 or xx >= w or k > k_max:
                        continue
                    c = table[k]
                    if c > cost[yy, xx]:
                        cost[yy, xx] = c
    if not found:
        return False
    for y in range(h):
        for x in range(w):
            v = data[y, x]
            c = cost[y, x]
            if v == NO_INFORMATION:
                out[y, x] = c if c >= threshold else NO_INFORMATION
            else:
                out[y, x] = c if c > v else v
    return True


class InflationLayer:
    """Inflates lethal cells of the master grid; distances by exact Euclidean distance transform.

    As Nav2's inflation layer, it works only where the costs can have changed: the layer keeps
    the grid it was last given and what it made of it, and re-inflates the bounding box of the
    changed cells grown by the inflation's reach (from a window one reach wider still, so every
    obstacle that can matter is seen); everything else keeps its last inflated cost. A cell's
    cost depends only on the cells within that reach, so the result is the full inflation's,
    cell for cell."""

    clearable = False
    Params = InflationLayerParams
    changed: Any = None  # the layered costmap's callback after a parameter change

    def __init__(self, name: str = "inflation_layer", params: InflationLayerParams | None = None,
                 inscribed_radius: float = 0.0) -> None:
        self.name = name
        self.set_params(params or InflationLayerParams())
        self.inscribed_radius = inscribed_radius
        # (what the cache was made with, the last input grid, its inflation)
        self._cache: tuple[tuple, np.ndarray, np.ndarray] | None = None
        self._table: tuple[tuple, np.ndarray] | None = None
        self.windows = 0  # partial re-inflations (for tests)

    def set_params(self, params: InflationLayerParams) -> None:
        self.params = params
        self.enabled = params.enabled

    def match_size(self, master: Costmap2D) -> None:
        self._cache = None

    def update_origin(self, origin_x: float, origin_y: float) -> None:
        pass

    def reset(self) -> None:
        self._cache = None

    def reach_cells(self, resolution: float) -> int:
        """How far (cells) a cell's inflated cost can depend on other cells, plus one."""
        radius = max(0.0, math.ceil(self.params.inflation_radius / resolution))
        inscribed = max(0.0, math.ceil(self.inscribed_radius / resolution))
        return int(max(radius, inscribed)) + 1

    def inflate(self, data: np.ndarray, resolution: float) -> np.ndarray:
        """The inflation of a whole grid of costs, as a new array (``data`` untouched).

        The cost is a non-increasing function of the integer squared distance k to the nearest
        seed (lethal, or unknown with ``inflate_around_unknown``), tabled once
        (:meth:`_cost_table`); every cell takes the largest table value over the seeds within
        reach (:func:`_inflate_kernel`), which is the nearest seed's. Only seeds on an
        obstacle's rim stamp their disc: any other seed has a seed neighbour nearer to every
        free cell. (Should the table ever increase, scipy's exact distance transform is used.)"""
        table = self._cost_table(resolution)
        threshold = 1 if self.params.inflate_unknown else INSCRIBED_INFLATED_OBSTACLE
        if np.all(table[1:] <= table[:-1]):
            nonzero = np.flatnonzero(table)
            k_max = int(nonzero[-1]) if len(nonzero) else 0
            out = np.empty_like(data)
            if not _inflate_kernel(np.ascontiguousarray(data), table, k_max,
                                   self.params.inflate_around_unknown, threshold, out):
                return data.copy()
            return out
        seeds = data == LETHAL_OBSTACLE
        if self.params.inflate_around_unknown:
            seeds |= data == NO_INFORMATION
        if not seeds.any():
            return data.copy()
        dist = distance_transform_edt(~seeds)
        cost = inflation_cost(dist, resolution, self.inscribed_radius,
                              self.params.cost_scaling_factor, self.params.inflation_radius)
        unknown = data == NO_INFORMATION
        out = np.maximum(data, cost)
        out[unknown] = np.where(cost[unknown] >= threshold, cost[unknown], NO_INFORMATION)
        return out

    def _cost_table(self, resolution: float) -> np.ndarray:
        """:func:`inflation_cost` at distance sqrt(k) cells for k = 0 … reach², then one 0 for
        every k beyond (no cell that far gets any cost)."""
        key = (resolution, self.inscribed_radius, _fields_key(self.params))
        if self._table is None or self._table[0] != key:
            reach = self.reach_cells(resolution)
            d = np.sqrt(np.arange(reach * reach + 1, dtype=np.float64))
            table = np.append(inflation_cost(d, resolution, self.inscribed_radius,
                                             self.params.cost_scaling_factor,
                                             self.params.inflation_radius), np.uint8(0))
            self._table = (key, table)
        return self._table[1]

    def update_costs(self, master: Costmap2D, robot_pose: tuple[float, float, float]) -> None:
        data = master.data
        key = (data.shape, master.resolution, self.inscribed_radius, _fields_key(self.params))
        cache = self._cache
        if cache is None or cache[0] != key:
            out = self.inflate(data, master.resolution)
            self._cache = (key, data.copy(), out.copy())
            data[...] = out
            return
        _, last_in, last_out = cache
        changed = data != last_in
        rows = np.flatnonzero(changed.any(axis=1))
        if len(rows):
            cols = np.flatnonzero(changed.any(axis=0))
            h, w = data.shape
            r = self.reach_cells(master.resolution)
            y0, y1 = max(0, int(rows[0]) - r), min(h, int(rows[-1]) + 1 + r)
            x0, x1 = max(0, int(cols[0]) - r), min(w, int(cols[-1]) + 1 + r)
            wy0, wy1, wx0, wx1 = max(0, y0 - r), min(h, y1 + r), max(0, x0 - r), min(w, x1 + r)
            window = self.inflate(data[wy0:wy1, wx0:wx1], master.resolution)
            last_out[y0:y1, x0:x1] = window[y0 - wy0:y1 - wy0, x0 - wx0:x1 - wx0]
            np.copyto(last_in, data)
            self.windows += 1
        np.copyto(data, last_out)


# --- the costmap node's parameters ----------------------------------------------------------


@dataclass
class CostmapParams:
    """Costmap node parameters (Nav2 ``Costmap2DROS`` names, defaults and meaning)."""

    global_frame: str = param("map", "Frame the costmap is expressed in", read_only=True)
    robot_base_frame: str = param("base_link", "The robot's base frame", read_only=True)
    rolling_window: bool = param(False, "Keep the costmap centred on the robot (a local costmap)",
                                 read_only=True)
    width: int = param(5, "Width (m) of a rolling window, or of a costmap without a map",
                       range=(1, 1_000_000), constraints="width / resolution x height / "
                                                         "resolution at most 4194304 cells")
    height: int = param(5, "Height (m) of a rolling window, or of a costmap without a map",
                        range=(1, 1_000_000))
    resolution: float = param(0.1, "Metres per cell (a costmap with a static layer and no "
                                   "rolling window takes the map's)", range=(0.001, 100.0))
    origin_x: float = param(0.0, "World x of the lower-left corner (m) without a map or rolling "
                                 "window", range=(-1e6, 1e6))
    origin_y: float = param(0.0, "World y of the lower-left corner (m) without a map or rolling "
                                 "window", range=(-1e6, 1e6))
    track_unknown_space: bool = param(False, "Keep unknown cells (255) apart from free ones",
                                      read_only=True)
    footprint: str = param("[]", "Robot footprint polygon '[[x, y], ...]' in the base frame (m); "
                                 "'[]': a circle of robot_radius. navlab's default is the robot "
                                 "description's footprint")
    robot_radius: float = param(0.1, "Radius of a round robot (m), used when footprint is '[]'",
                                range=(0.0, 100.0))
    footprint_padding: float = param(0.01, "Padding added around the footprint (m)",
                                     range=(0.0, 10.0))
    lethal_cost_threshold: int = param(100, "Map value (0..100) from which a cell is lethal",
                                       range=(1, 100), read_only=True)
    unknown_cost_value: int = param(255, "Map value that means unknown (-1 is read as 255)",
                                    range=(0, 255), read_only=True)
    trinary_costmap: bool = param(True, "Map values become free, lethal or unknown only (else "
                                        "scaled to 0..254)", read_only=True)
    use_maximum: bool = param(False, "The static layer writes the maximum of its cost and the "
                                     "costmap's instead of overwriting", read_only=True)
    update_frequency: float = param(5.0, "Rate of the update cycle (Hz)", range=(0.01, 100.0))
    publish_frequency: float = param(1.0, "Rate of /<name>/costmap (Hz); 0: not published",
                                     range=(0.0, 100.0))
    transform_tolerance: float = param(0.3, "TF tolerance (s); navlab looks transforms up on one "
                                            "simulated clock", range=(0.0, 100.0))
    always_send_full_costmap: bool = param(False, "Publish the whole costmap each time (navlab "
                                                  "always does)")
    plugins: list[str] = param(["static_layer", "obstacle_layer", "inflation_layer"],
                               "Layer ids in update order; each one's type is <id>.plugin",
                               read_only=True)
    filters: list[str] = param([], "Costmap filter ids (KeepoutFilter, SpeedFilter, ...); "
                                   "navlab implements none and leaves them out", read_only=True)

    @property
    def cells(self) -> tuple[int, int]:
        return int(round(self.width / self.resolution)), int(round(self.height / self.resolution))


def footprint_from_params(params: CostmapParams) -> np.ndarray:
    """The padded footprint: the ``footprint`` polygon, or a 16-gon of ``robot_radius``."""
    if params.footprint.strip() not in ("", "[]"):
        poly = parse_footprint(params.footprint, "footprint")
    else:
        poly = footprint_from_radius(params.robot_radius)
    return pad_footprint(poly, params.footprint_padding)


def costmap_problem(params: CostmapParams) -> tuple[str, str] | None:
    """What is wrong with a costmap node's values (a geometry over the cell limit, a footprint
    that does not parse), as ``(parameter, reason)``. The cell limit names the side that is
    over :data:`MAX_COSTMAP_CELLS`' square, or ``resolution`` when both are."""
    cells_x, cells_y = params.cells
    if cells_x * cells_y > MAX_COSTMAP_CELLS:
        side = math.isqrt(MAX_COSTMAP_CELLS)
        name = ("resolution" if min(cells_x, cells_y) > side else
                "width" if cells_x >= cells_y else "height")
        return name, (f"'width' {params.width} m x 'height' {params.height} m at 'resolution' "
                      f"{params.resolution} m is {cells_x} x {cells_y} = {cells_x * cells_y} cells; "
                      f"costmaps are limited to {MAX_COSTMAP_CELLS} cells ({side} x {side})")
    try:
        footprint_from_params(params)
    except ValueError as exc:
        return "footprint", str(exc).removeprefix("footprint: ")
    return None


# --- the plugin loader for layers -----------------------------------------------------------

LAYERS: ClassLoader = ClassLoader("nav2_costmap_2d::Layer", "costmap layer")
LAYERS.register("nav2_costmap_2d::StaticLayer", StaticLayer)
LAYERS.register("nav2_costmap_2d::ObstacleLayer", ObstacleLayer)
LAYERS.register("nav2_costmap_2d::InflationLayer", InflationLayer)
LAYERS.stand_in("nav2_costmap_2d::VoxelLayer", "nav2_costmap_2d::ObstacleLayer")  # as 2D
for _left_out in ("KeepoutFilter", "SpeedFilter", "BinaryFilter", "RangeSensorLayer", "DenoiseLayer"):
    LAYERS.stand_in(f"nav2_costmap_2d::{_left_out}", None)

DEFAULT_LAYER_TYPES = {"static_layer": "nav2_costmap_2d::StaticLayer",
                       "obstacle_layer": "nav2_costmap_2d::ObstacleLayer",
                       "inflation_layer": "nav2_costmap_2d::InflationLayer"}


# --- layered costmap ----------------------------------------------------------------------


class LayeredCostmap:
    """A Nav2 costmap without topics: layers in order over a master grid.

    ``update_map(x, y, yaw)`` is Nav2's update cycle: a rolling window first moves to centre on
    the robot; the master is reset and each enabled layer writes into it in order. The master
    as it was before the first inflation layer is kept, so a changed inflation parameter
    re-inflates (:meth:`reinflate`) without running the layers below it again."""

    def __init__(self, params: CostmapParams, layers: list[Any], footprint: np.ndarray | None = None,
                 name: str = "costmap") -> None:
        self.name = name
        self.params = params
        self.layers = layers
        self.warnings: list[str] = []
        self.parameters: NodeParameters | None = None  # set when built by declare_layered_costmap
        default = NO_INFORMATION if params.track_unknown_space else FREE_SPACE
        cells_x, cells_y = params.cells
        self.costmap = Costmap2D(cells_x, cells_y, params.resolution, params.origin_x, params.origin_y,
                                 default, params.global_frame)
        self.set_footprint(footprint_from_params(params) if footprint is None else footprint)
        for layer in layers:
            layer.match_size(self.costmap)
        self.robot_pose: tuple[float, float, float] | None = None
        self._before_inflation: np.ndarray | None = None
        self.inflations = 0  # re-inflations on a parameter change (for tests and displays)

    def set_footprint(self, footprint: np.ndarray) -> None:
        """A new (padded) footprint: radii, the obstacle layers' footprint clearing and the
        inflation layers' inscribed radius follow."""
        self.footprint = np.asarray(footprint, dtype=float)
        self.inscribed_radius = inscribed_radius(self.footprint)
        self.circumscribed_radius = circumscribed_radius(self.footprint)
        for layer in self.layers:
            if isinstance(layer, InflationLayer):
                layer.inscribed_radius = self.inscribed_radius
            if isinstance(layer, (ObstacleLayer, StaticLayer)):
                layer.footprint = self.footprint

    @staticmethod
    def footprint_from_params(params: CostmapParams, where: str = "") -> np.ndarray:
        """The padded footprint the parameters describe (see :func:`footprint_from_params`)."""
        return footprint_from_params(params)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | ParameterSet | None, name: str = "costmap",
                    where: str = "", footprint: np.ndarray | None = None) -> "LayeredCostmap":
        """Build from a costmap node's ``ros__parameters`` (a file block, or a dict of flat
        dotted or nested names), e.g. the ``global_costmap`` section of nav2_params.yaml.
        ``footprint`` (unpadded) is the default of the ``footprint`` parameter. Bad values
        raise ``ParameterError`` / ``PluginError`` naming ``where`` (file:line for a file)."""
        node = NodeParameters(f"/{name}/{name}")
        block = parameter_set(params, node.node_name, where or name)
        warnings: list[str] = []
        return declare_layered_costmap(NodeParameterGroups(node), block, name, footprint, warnings)

    # --- parameters that change while running -------------------------------------------------

    @property
    def sized_by_map(self) -> bool:
        """A costmap with a static layer and no rolling window takes the map's geometry."""
        return not self.params.rolling_window and any(isinstance(l, StaticLayer) for l in self.layers)

    def resize(self, params: CostmapParams) -> None:
        """New width / height / resolution / origin (Nav2 ``resizeMap``): every layer matches
        the new grid; the obstacle layers' marks are dropped (the next scan marks again)."""
        cells_x, cells_y = params.cells
        self.params = params
        self.costmap.resize(cells_x, cells_y, params.resolution, params.origin_x, params.origin_y)
        for layer in self.layers:
            layer.match_size(self.costmap)
        self._before_inflation = None
        if self.robot_pose is not None:
            self.update_map(*self.robot_pose)

    def layer_changed(self, layer: Any) -> None:
        """A layer's parameters changed: an inflation layer re-inflates now; the others take
        effect on the next update."""
        if isinstance(layer, InflationLayer):
            self.reinflate()

    def reinflate(self) -> bool:
        """Run the inflation layer (and the layers after it) again over the master as it was
        before inflation; the static map and the obstacle marks are not processed again.
        False when there is nothing to re-inflate yet (no update so far)."""
        start = next((i for i, l in enumerate(self.layers) if isinstance(l, InflationLayer)), None)
        if start is None or self._before_inflation is None or self.robot_pose is None:
            return False
        np.copyto(self.costmap.data, self._before_inflation)
        for layer in self.layers[start:]:
            if layer.enabled:
                layer.update_costs(self.costmap, self.robot_pose)
        self.inflations += 1
        return True

    # --- inputs -------------------------------------------------------------------------------

    def layer(self, name: str) -> Any:
        for layer in self.layers:
            if layer.name == name:
                return layer
        raise KeyError(f"{self.name}: no layer named '{name}' (have {[l.name for l in self.layers]})")

    def set_map(self, grid: OccupancyGrid, where: str = "/map") -> None:
        """Give the static layer(s) a map; a non-rolling costmap takes the map's size and origin."""
        for layer in self.layers:
            if isinstance(layer, StaticLayer):
                layer.set_map(grid, where)
        if not self.params.rolling_window:
            info = grid.info
            self.costmap.resize(int(info.width), int(info.height), float(info.resolution),
                                float(info.origin.position.x), float(info.origin.position.y))
            for layer in self.layers:
                layer.match_size(self.costmap)
            self._before_inflation = None

    def observation_sources(self) -> list[tuple[ObstacleLayer, str]]:
        """Every (obstacle layer, source name) of this costmap."""
        return [(layer, src) for layer in self.layers if isinstance(layer, ObstacleLayer)
                for src in layer.sources]

    def add_observation(self, sensor_origin: tuple[float, float], points: np.ndarray,
                        hits: np.ndarray | None = None) -> None:
        """Pass a scan (points in this costmap's frame) to every obstacle layer."""
        for layer, source in self.observation_sources():
            layer.add_observation(sensor_origin, points, hits, source)

    def update_map(self, robot_x: float, robot_y: float, robot_yaw: float) -> Costmap2D:
        """One Nav2 update cycle with the robot at (x, y, yaw) in this costmap's frame."""
        self.robot_pose = (robot_x, robot_y, robot_yaw)
        if self.params.rolling_window:
            ox = robot_x - self.costmap.size_in_meters_x / 2.0
            oy = robot_y - self.costmap.size_in_meters_y / 2.0
            self.costmap.update_origin(ox, oy)
            for layer in self.layers:
                layer.update_origin(ox, oy)
        self.costmap.reset_map()
        snapshot_taken = False
        for layer in self.layers:
            if not snapshot_taken and isinstance(layer, InflationLayer):
                self._snapshot()
                snapshot_taken = True
            if layer.enabled:
                layer.update_costs(self.costmap, self.robot_pose)
        return self.costmap

    def _snapshot(self) -> None:
        data = self.costmap.data
        if self._before_inflation is None or self._before_inflation.shape != data.shape:
            self._before_inflation = data.copy()
        else:
            np.copyto(self._before_inflation, data)

    # --- clearing (the nav2_costmap_2d ClearCostmap* services) ----------------------------------

    def reset_layers(self) -> None:
        """ClearEntireCostmap: master and every layer back to their defaults."""
        self.costmap.reset_map()
        for layer in self.layers:
            layer.reset()

    def clear_region(self, robot_x: float, robot_y: float, reset_distance: float, invert: bool) -> None:
        """Clear clearable layers inside (``invert=False``: ClearCostmapAroundRobot) or outside
        (``invert=True``: ClearCostmapExceptRegion) the square of side ``reset_distance``
        centred on the robot."""
        h = reset_distance / 2.0
        for layer in self.layers:
            if layer.clearable:
                layer.clear_area(robot_x - h, robot_y - h, robot_x + h, robot_y + h, invert)


# --- declaring a costmap node -------------------------------------------------------------


def declare_layered_costmap(groups: NodeParameterGroups, block: ParameterSet, name: str,
                            robot_footprint: np.ndarray | None, warnings: list[str]) -> LayeredCostmap:
    """Declare a costmap node's parameters on ``groups.node`` from its file block, load its
    layers (``plugins``, then ``filters``) through :data:`LAYERS` and build the costmap.

    ``robot_footprint`` (unpadded; the robot description's) is the default of ``footprint``.
    Layer parameters stay live: a layer's post-set hands it its new values, and an inflation
    layer re-inflates at once. The costmap-level group has no ``apply`` here: the node
    (:class:`core.nav.costmap_2d_ros.Costmap2DROS`) sets one."""
    node = groups.node
    if robot_footprint is not None and "footprint" not in block:
        block = block.merged(ParameterSet(block.node, {"footprint": footprint_to_string(robot_footprint)}))
    cp = groups.declare(CostmapParams, block, check=costmap_problem)
    layers: list[Any] = []
    loaded_all: list[tuple[str, LoadedPlugin]] = []
    for list_name in ("plugins", "filters"):
        for pid in getattr(cp, list_name):
            default = DEFAULT_LAYER_TYPES.get(pid, "") if list_name == "plugins" else ""
            loaded = load_plugin(node, LAYERS, block, pid, default, list_name, warnings)
            loaded_all.append((pid, loaded))
            if loaded.factory is not None:
                layers.append(_declare_layer(groups, block, pid, loaded, cp, warnings))
    costmap = LayeredCostmap(cp, layers, None, name)
    costmap.parameters = node
    costmap.warnings = warnings
    for layer in layers:
        layer.changed = costmap.layer_changed
    finish(node, block, stand_in_prefixes(loaded_all), warnings)
    return costmap


def _declare_layer(groups: NodeParameterGroups, block: ParameterSet, pid: str, loaded: LoadedPlugin,
                   cp: CostmapParams, warnings: list[str]) -> Any:
    cls = loaded.factory
    if cls is StaticLayer:
        layer: Any = StaticLayer(pid, None, cp)
    elif cls is ObstacleLayer:
        layer = ObstacleLayer(pid, None, {}, cp.track_unknown_space)
    else:
        layer = cls(pid)

    def apply(old: Any, new: Any) -> None:
        layer.set_params(new)
        if layer.changed is not None:
            layer.changed(layer)

    layer.set_params(declare_plugin(groups, loaded, block, pid, cls.Params, warnings, apply=apply))
    if isinstance(layer, ObstacleLayer):
        for src in layer.params.observation_sources.split():
            sp = groups.declare(ObservationSourceParams, block, f"{pid}.{src}.",
                                check=ObservationSourceParams.problem,
                                apply=lambda old, new, src=src: layer.set_source(src, new))
            layer.set_source(src, sp)
    return layer
