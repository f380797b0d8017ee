"""Costmap layers and the layered costmap, after nav2_costmap_2d.

- :class:`StaticLayer` turns an OccupancyGrid (the ``/map``) into costs (Nav2 ``interpretValue``).
- :class:`ObstacleLayer` marks laser hits as lethal and clears the cells each beam passes through
  (ray tracing), keeping its marks between updates as Nav2's obstacle layer does.
- :class:`InflationLayer` spreads Nav2's exponential cost around lethal cells.
- :class:`LayeredCostmap` is the costmap node without topics (Nav2 ``Costmap2DROS`` +
  ``LayeredCostmap``): Nav2 parameters in, a master :class:`Costmap2D` out; inputs (map, scan
  points, robot pose) are handed in by the caller.

Everything is numpy; no clocks, no topics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Protocol

import numpy as np
from scipy.ndimage import distance_transform_edt

from core.messages import LaserScan, OccupancyGrid
from core.nav.costmap_2d import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap2D,
    flatten_params,
    read_params,
    sub_params,
)
from core.nav.footprint import (
    circumscribed_radius,
    footprint_cells,
    footprint_from_radius,
    inscribed_radius,
    pad_footprint,
    parse_footprint,
)


class Layer(Protocol):
    """What the layered costmap asks of a layer (Nav2 ``Layer``)."""

    name: str
    enabled: bool
    clearable: bool

    def match_size(self, master: Costmap2D) -> None: ...
    def update_origin(self, origin_x: float, origin_y: float) -> None: ...
    def update_costs(self, master: Costmap2D, robot_pose: tuple[float, float, float]) -> None: ...
    def reset(self) -> None: ...


# --- static layer -------------------------------------------------------------------------


@dataclass
class StaticLayerParams:
    """StaticLayer parameters; the last five are read from the costmap node, as in Nav2."""

    enabled: bool = True
    map_topic: str = "map"
    footprint_clearing_enabled: bool = False
    track_unknown_space: bool = False
    use_maximum: bool = False
    lethal_cost_threshold: int = 100
    unknown_cost_value: int = 255
    trinary_costmap: bool = True


def occupancy_to_costs(grid: OccupancyGrid, params: StaticLayerParams, where: str = "OccupancyGrid") -> np.ndarray:
    """An OccupancyGrid's data (-1 unknown, 0..100) as costs, shape (height, width), following
    Nav2 ``StaticLayer::interpretValue``. Raises ``ValueError`` for malformed grids."""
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

    def __init__(self, name: str = "static_layer", params: StaticLayerParams | None = None) -> None:
        self.name = name
        self.params = params or StaticLayerParams()
        self.enabled = self.params.enabled
        self.grid: Costmap2D | None = None

    def set_map(self, grid: OccupancyGrid, where: str = "OccupancyGrid") -> None:
        """Take a new map (what Nav2 does on ``/map``)."""
        costs = occupancy_to_costs(grid, self.params, where)
        info = grid.info
        self.grid = Costmap2D(int(info.width), int(info.height), float(info.resolution),
                              float(info.origin.position.x), float(info.origin.position.y),
                              NO_INFORMATION, grid.header.frame_id or "map", costs)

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
        if self.params.use_maximum:
            _update_with_max(master.data, layer)
        else:
            master.data[...] = layer


def _update_with_max(master: np.ndarray, layer: np.ndarray) -> None:
    """Nav2 ``updateWithMax``: unknown layer cells are skipped; a known layer cell replaces an
    unknown or lower master cell."""
    take = (layer != NO_INFORMATION) & ((master == NO_INFORMATION) | (master < layer))
    master[take] = layer[take]


# --- obstacle layer -----------------------------------------------------------------------


@dataclass
class ObservationSourceParams:
    """One entry of ``observation_sources`` (Nav2 names and defaults)."""

    topic: str = ""
    sensor_frame: str = ""
    data_type: str = "LaserScan"
    marking: bool = True
    clearing: bool = False
    inf_is_valid: bool = False
    obstacle_max_range: float = 2.5
    obstacle_min_range: float = 0.0
    raytrace_max_range: float = 3.0
    raytrace_min_range: float = 0.0
    min_obstacle_height: float = 0.0
    max_obstacle_height: float = 2.0
    observation_persistence: float = 0.0
    expected_update_rate: float = 0.0


@dataclass
class ObstacleLayerParams:
    enabled: bool = True
    footprint_clearing_enabled: bool = True
    max_obstacle_height: float = 2.0
    combination_method: int = 1  # 0 overwrite, 1 max, 2 max without overwriting unknown
    observation_sources: str = ""
    track_unknown_space: bool = False  # from the costmap node


def scan_to_points(scan: LaserScan, sensor_x: float, sensor_y: float, sensor_yaw: float,
                   inf_is_valid: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A LaserScan as points in the frame the sensor pose is given in, plus a mask of the beams
    that hit something (the others are clearing-only rays at ``range_max``).

    As laser_geometry + Nav2: readings outside [range_min, range_max] or NaN are dropped, except
    that +inf becomes a clearing ray at ``range_max`` when ``inf_is_valid``."""
    r = np.asarray(scan.ranges, dtype=float)
    angles = scan.angle_min + scan.angle_increment * np.arange(r.size) + sensor_yaw
    hit = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
    ray = hit.copy()
    if inf_is_valid:
        free = np.isposinf(r)
        r = np.where(free, scan.range_max, r)
        ray |= free
    pts = np.column_stack([sensor_x + r[ray] * np.cos(angles[ray]), sensor_y + r[ray] * np.sin(angles[ray])])
    return pts, hit[ray]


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


def raytrace_cells(grid: Costmap2D, ox: float, oy: float, ends: np.ndarray,
                   max_range: float, min_range: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Cells on the lines from (ox, oy) to each end point, as Nav2's Bresenham ``raytraceLine``
    walks them: one cell per step along the major axis, from the origin cell to the end cell
    inclusive, cut at ``max_range`` and starting at ``min_range``. Returns flat (mx, my)."""
    o = grid.world_to_map(ox, oy)
    if o is None or len(ends) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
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
    k = np.arange(int(length.max()) + 1 if len(length) else 1)
    nn = np.maximum(n, 1)[:, None]
    cx = o[0] + np.sign(dx)[:, None] * np.floor(k[None, :] * np.abs(dx)[:, None] / nn + 0.5).astype(np.int64)
    cy = o[1] + np.sign(dy)[:, None] * np.floor(k[None, :] * np.abs(dy)[:, None] / nn + 0.5).astype(np.int64)
    valid = k[None, :] <= length[:, None]
    if min_cells > 0:
        valid &= (k[None, :] * dist[:, None] / nn) >= min_cells
    valid &= (dist >= min_cells)[:, None]
    return cx[valid], cy[valid]


class ObstacleLayer:
    """Marks sensor hits as lethal and clears along each ray; marks persist until cleared.

    Feed it with :meth:`add_observation` (points already in the costmap frame)."""

    clearable = True

    def __init__(self, name: str = "obstacle_layer", params: ObstacleLayerParams | None = None,
                 sources: dict[str, ObservationSourceParams] | None = None) -> None:
        self.name = name
        self.params = params or ObstacleLayerParams()
        self.enabled = self.params.enabled
        self.sources = sources if sources is not None else {"scan": ObservationSourceParams(clearing=True)}
        default = NO_INFORMATION if self.params.track_unknown_space else FREE_SPACE
        self.grid = Costmap2D(0, 0, 1.0, default_value=default)
        self.footprint: np.ndarray | None = None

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
            cx, cy = raytrace_cells(self.grid, ox, oy, pts, sp.raytrace_max_range, sp.raytrace_min_range)
            self.grid.data[cy, cx] = FREE_SPACE
        if sp.marking:
            d2 = ((pts - (ox, oy)) ** 2).sum(axis=1)
            mark = hits & (d2 < sp.obstacle_max_range ** 2) & (d2 >= sp.obstacle_min_range ** 2)
            mx, my, inside = self.grid.world_to_map_array(pts[mark, 0], pts[mark, 1])
            self.grid.data[my[inside], mx[inside]] = LETHAL_OBSTACLE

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
    enabled: bool = True
    inflation_radius: float = 0.55
    cost_scaling_factor: float = 10.0
    inflate_unknown: bool = False
    inflate_around_unknown: bool = False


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


class InflationLayer:
    """Inflates lethal cells of the master grid; distances by exact Euclidean distance transform."""

    clearable = False

    def __init__(self, name: str = "inflation_layer", params: InflationLayerParams | None = None,
                 inscribed_radius: float = 0.0) -> None:
        self.name = name
        self.params = params or InflationLayerParams()
        self.enabled = self.params.enabled
        self.inscribed_radius = inscribed_radius

    def match_size(self, master: Costmap2D) -> None:
        pass

    def update_origin(self, origin_x: float, origin_y: float) -> None:
        pass

    def reset(self) -> None:
        pass

    def update_costs(self, master: Costmap2D, robot_pose: tuple[float, float, float]) -> None:
        data = master.data
        seeds = data == LETHAL_OBSTACLE
        if self.params.inflate_around_unknown:
            seeds |= data == NO_INFORMATION
        if not seeds.any():
            return
        dist = distance_transform_edt(~seeds)
        cost = inflation_cost(dist, master.resolution, self.inscribed_radius,
                              self.params.cost_scaling_factor, self.params.inflation_radius)
        unknown = data == NO_INFORMATION
        out = np.maximum(data, cost)
        threshold = 1 if self.params.inflate_unknown else INSCRIBED_INFLATED_OBSTACLE
        out[unknown] = np.where(cost[unknown] >= threshold, cost[unknown], NO_INFORMATION)
        data[...] = out


# --- layered costmap ----------------------------------------------------------------------


@dataclass
class CostmapParams:
    """Costmap node parameters (Nav2 ``Costmap2DROS`` names and defaults)."""

    global_frame: str = "map"
    robot_base_frame: str = "base_link"
    rolling_window: bool = False
    width: int = 5
    height: int = 5
    resolution: float = 0.1
    origin_x: float = 0.0
    origin_y: float = 0.0
    track_unknown_space: bool = False
    footprint: str = "[]"
    robot_radius: float = 0.1
    footprint_padding: float = 0.01
    lethal_cost_threshold: int = 100
    unknown_cost_value: int = 255
    trinary_costmap: bool = True
    use_maximum: bool = False
    update_frequency: float = 5.0
    publish_frequency: float = 1.0
    transform_tolerance: float = 0.3
    always_send_full_costmap: bool = False


_DEFAULT_PLUGINS = ["static_layer", "obstacle_layer", "inflation_layer"]
_DEFAULT_TYPES = {"static_layer": "nav2_costmap_2d::StaticLayer",
                  "obstacle_layer": "nav2_costmap_2d::ObstacleLayer",
                  "inflation_layer": "nav2_costmap_2d::InflationLayer"}


class LayeredCostmap:
    """A Nav2 costmap without topics: layers in order over a master grid.

    ``update_map(x, y, yaw)`` is Nav2's update cycle: a rolling window first moves to centre on
    the robot; the master is reset and each enabled layer writes into it in order."""

    def __init__(self, params: CostmapParams, layers: list[Any], footprint: np.ndarray | None = None,
                 name: str = "costmap") -> None:
        self.name = name
        self.params = params
        self.layers = layers
        if footprint is None:
            footprint = self.footprint_from_params(params, name)
        self.footprint = footprint
        self.inscribed_radius = inscribed_radius(footprint)
        self.circumscribed_radius = circumscribed_radius(footprint)
        default = NO_INFORMATION if params.track_unknown_space else FREE_SPACE
        cells_x = int(round(params.width / params.resolution))
        cells_y = int(round(params.height / params.resolution))
        self.costmap = Costmap2D(cells_x, cells_y, params.resolution, params.origin_x, params.origin_y,
                                 default, params.global_frame)
        for layer in layers:
            if isinstance(layer, InflationLayer):
                layer.inscribed_radius = self.inscribed_radius
            if isinstance(layer, ObstacleLayer):
                layer.footprint = footprint
            layer.match_size(self.costmap)
        self.robot_pose: tuple[float, float, float] | None = None

    @staticmethod
    def footprint_from_params(params: CostmapParams, where: str) -> np.ndarray:
        """The padded footprint: the ``footprint`` polygon, or a 16-gon of ``robot_radius``."""
        if params.footprint.strip() not in ("", "[]"):
            poly = parse_footprint(params.footprint, f"{where}.footprint")
        else:
            poly = footprint_from_radius(params.robot_radius)
        return pad_footprint(poly, params.footprint_padding)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None, name: str = "costmap", where: str = "",
                    footprint: np.ndarray | None = None) -> "LayeredCostmap":
        """Build from a costmap node's ``ros__parameters`` (flat dotted or nested), e.g. the
        ``global_costmap`` section of nav2_params.yaml. ``footprint`` (unpadded) overrides the
        ``footprint``/``robot_radius`` parameters. VoxelLayer is taken as a 2D obstacle layer."""
        where = where or name
        flat = flatten_params(params or {})
        cp = read_params(CostmapParams, flat, where)
        plugins = flat.get("plugins", _DEFAULT_PLUGINS)
        if isinstance(plugins, str) or not all(isinstance(p, str) for p in plugins):
            raise ValueError(f"{where}: parameter 'plugins': expected a list of strings, got {plugins!r}")
        layers: list[Any] = []
        for plugin in plugins:
            sub = sub_params(flat, plugin)
            kind = sub.get("plugin", _DEFAULT_TYPES.get(plugin, ""))
            layers.append(cls._make_layer(plugin, str(kind), sub, cp, f"{where}.{plugin}"))
        if footprint is not None:
            footprint = pad_footprint(np.asarray(footprint, dtype=float), cp.footprint_padding)
        return cls(cp, layers, footprint, name)

    @staticmethod
    def _make_layer(name: str, kind: str, sub: dict[str, Any], cp: CostmapParams, where: str) -> Any:
        short = kind.split("::")[-1].split("/")[-1]
        if short == "StaticLayer":
            common = {"track_unknown_space": cp.track_unknown_space, "use_maximum": cp.use_maximum,
                      "lethal_cost_threshold": cp.lethal_cost_threshold,
                      "unknown_cost_value": cp.unknown_cost_value, "trinary_costmap": cp.trinary_costmap}
            return StaticLayer(name, read_params(StaticLayerParams, {**sub, **common}, where))
        if short in ("ObstacleLayer", "VoxelLayer"):
            op = read_params(ObstacleLayerParams, {**sub, "track_unknown_space": cp.track_unknown_space}, where)
            sources = {}
            for src in op.observation_sources.split():
                sp = read_params(ObservationSourceParams, sub_params(sub, src), f"{where}.{src}")
                if sp.data_type != "LaserScan":
                    raise ValueError(f"{where}.{src}.data_type: navlab supports 'LaserScan', got {sp.data_type!r}")
                sources[src] = sp
            return ObstacleLayer(name, op, sources)
        if short == "InflationLayer":
            return InflationLayer(name, read_params(InflationLayerParams, sub, where))
        raise ValueError(f"{where}.plugin: unsupported costmap layer {kind!r}; navlab provides "
                         "nav2_costmap_2d::StaticLayer, ObstacleLayer, VoxelLayer (as 2D) and InflationLayer")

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

    def add_observation(self, sensor_origin: tuple[float, float], points: np.ndarray,
                        hits: np.ndarray | None = None) -> None:
        """Pass a scan (points in this costmap's frame) to every obstacle layer."""
        for layer in self.layers:
            if isinstance(layer, ObstacleLayer):
                for source in layer.sources:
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
        for layer in self.layers:
            if layer.enabled:
                layer.update_costs(self.costmap, self.robot_pose)
        return self.costmap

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
