"""Costmap2DROS: a layered costmap wired to the session's topics and TF, like Nav2's node.

It keeps the latest ``/scan`` and ``/map``, and at ``update_frequency`` brings the scan into its
``global_frame`` through TF (at the scan's stamp), feeds the obstacle layers, updates the
master grid around the robot and, at ``publish_frequency``, publishes it on
``/<name>/costmap`` (nav_msgs/OccupancyGrid, Nav2's cost → occupancy table). It offers the
nav2_costmap_2d clearing services.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from core.clock import hz_to_period_ns
from core.component import Component
from core.geometry import Pose2D
from core.messages import LaserScan, OccupancyGrid, Time
from core.nav.costmap_2d import Costmap2D, check_costmap_size, flatten_params
from core.nav.layers import LayeredCostmap, ObstacleLayer, scan_to_points
from core.tf import Buffer, TransformException
from core.topics import TopicBus


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_costmap_geometry(params: Mapping[str, Any], where: str) -> None:
    """Refuse, before anything is allocated, a ``resolution`` that is not a finite number > 0,
    a non-finite origin, and a ``width`` x ``height`` that would need more cells than a costmap
    may have. Values of the wrong type are left to the parameter reader to report."""
    flat = flatten_params(params)
    res, width, height = (flat.get(k, d) for k, d in (("resolution", 0.1), ("width", 5), ("height", 5)))
    if _number(res) and not (math.isfinite(res) and res > 0):
        raise ValueError(f"{where}: parameter 'resolution': expected a finite number > 0 "
                         f"(metres per cell), got {res!r}")
    for key in ("width", "height", "origin_x", "origin_y"):
        value = flat.get(key)
        if _number(value) and (not math.isfinite(value) or (key in ("width", "height") and value < 0)):
            raise ValueError(f"{where}: parameter '{key}': expected a finite number"
                             f"{' >= 0' if key in ('width', 'height') else ''}, got {value!r}")
    if _number(res) and _number(width) and _number(height):
        cells_x, cells_y = round(width / res), round(height / res)
        check_costmap_size(cells_x, cells_y, f"{where}: parameters 'width' {width} m x 'height' "
                                             f"{height} m at 'resolution' {res} m")


class Costmap2DROS(Component):
    """A named costmap node (``global_costmap`` or ``local_costmap``)."""

    def __init__(self, name: str, params: Mapping[str, Any], topics: TopicBus, tf: Buffer,
                 footprint: np.ndarray | None = None, where: str = "") -> None:
        self.name = name
        check_costmap_geometry(params, where or name)
        self.layered = LayeredCostmap.from_params(params, name, where or name, footprint)
        p = self.layered.params
        self.rate_hz = p.update_frequency
        self.global_frame, self.robot_base_frame = p.global_frame, p.robot_base_frame
        self._publish_period_ns = hz_to_period_ns(p.publish_frequency) if p.publish_frequency > 0 else 0
        self._next_publish_ns = 0
        self._topics, self._tf = topics, tf
        self._scan: LaserScan | None = None
        self._inf_is_valid = any(src.inf_is_valid for layer in self.layered.layers
                                 if isinstance(layer, ObstacleLayer) for src in layer.sources.values())
        self.last_error = ""
        self.updates = 0
        flat = flatten_params(params)
        if any(str(flat.get(f"{pl}.plugin", "")).endswith("StaticLayer") or pl == "static_layer"
               for pl in flat.get("plugins", [])):
            topics.subscribe("/map", self._on_map)
        topics.subscribe("/scan", self._on_scan)

    @property
    def costmap(self) -> Costmap2D:
        return self.layered.costmap

    @property
    def footprint(self) -> np.ndarray:
        return self.layered.footprint

    def _on_map(self, grid: OccupancyGrid) -> None:
        self.layered.set_map(grid)

    def _on_scan(self, scan: LaserScan) -> None:
        self._scan = scan

    def robot_pose(self, time: Time | None = None) -> Pose2D:
        """The robot in this costmap's frame (raises TransformException)."""
        t = self._tf.lookup_transform(self.global_frame, self.robot_base_frame, time or Time())
        return Pose2D.from_transform(t.transform)

    def update(self, now_ns: int) -> None:
        try:
            robot = self.robot_pose()
        except TransformException as exc:
            self.last_error = f"{self.name}: robot pose unavailable: {exc}"
            return
        if self._scan is not None:
            self._add_scan(self._scan)
            self._scan = None
        self.layered.update_map(robot.x, robot.y, robot.yaw)
        self.updates += 1
        if self._publish_period_ns and now_ns >= self._next_publish_ns:
            self._next_publish_ns = now_ns + self._publish_period_ns
            self._topics.publish(f"/{self.name}/costmap",
                                 self.costmap.to_occupancy_grid(Time.from_nanoseconds(now_ns)), self.name)

    def _add_scan(self, scan: LaserScan) -> None:
        try:
            t = self._tf.lookup_transform(self.global_frame, scan.header.frame_id, scan.header.stamp)
        except TransformException as exc:
            self.last_error = f"{self.name}: dropped a scan: {exc}"
            return
        sensor = Pose2D.from_transform(t.transform)
        points, hits = scan_to_points(scan, sensor.x, sensor.y, sensor.yaw, self._inf_is_valid)
        self.layered.add_observation((sensor.x, sensor.y), points, hits)

    # --- services (nav2_msgs/srv/ClearEntireCostmap, ClearCostmapAroundRobot, ...) -----------

    def clear_entirely(self) -> None:
        self.layered.reset_layers()
        self._refresh()

    def clear_around_robot(self, reset_distance: float) -> None:
        robot = self.robot_pose()
        self.layered.clear_region(robot.x, robot.y, reset_distance, invert=False)
        self._refresh()

    def clear_except_region(self, reset_distance: float) -> None:
        robot = self.robot_pose()
        self.layered.clear_region(robot.x, robot.y, reset_distance, invert=True)
        self._refresh()

    def _refresh(self) -> None:
        try:
            robot = self.robot_pose()
        except TransformException:
            return
        self.layered.update_map(robot.x, robot.y, robot.yaw)
