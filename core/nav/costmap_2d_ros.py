"""Costmap2DROS: a layered costmap node wired to the session's topics and TF, like Nav2's.

The node ``/<name>/<name>`` (``/local_costmap/local_costmap``) declares its parameters and its
layers' (core.nav.layers), keeps the latest scan of each observation source's topic and the
``/map``, and at ``update_frequency`` brings each scan into its ``global_frame`` through TF (at
the scan's stamp), feeds the obstacle layers and updates the master grid around the robot. Each
update publishes ``/<name>/published_footprint`` (geometry_msgs/PolygonStamped: the padded
footprint at the robot's pose, in ``global_frame``); at ``publish_frequency`` it publishes
``/<name>/costmap`` (nav_msgs/OccupancyGrid through Nav2's cost translation table), as Nav2's
Costmap2DPublisher does. It offers the nav2_costmap_2d clearing services.

Live parameter sets: layer parameters apply at once (a changed inflation re-inflates);
``update_frequency`` and ``publish_frequency`` change the rates; ``footprint``,
``robot_radius`` and ``footprint_padding`` change the footprint; ``width``, ``height``,
``resolution`` and the origin resize a rolling window (or a costmap without a static layer) and
are refused for a costmap that takes its geometry from the map.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from core.clock import hz_to_period_ns
from core.component import Component
from core.geometry import Pose2D
from core.io.params import ParameterSet
from core.messages import (Header, LaserScan, OccupancyGrid, Point32, Polygon, PolygonStamped,
                           Time)
from core.nav.costmap_2d import Costmap2D
from core.nav.footprint import transform_footprint
from core.nav.layers import (CostmapParams, StaticLayer, costmap_problem, declare_layered_costmap,
                             footprint_from_params, scan_to_points)
from core.nav.node_utils import NodeParameterGroups, declare_common, parameter_set
from core.parameters import NodeParameters
from core.tf import Buffer, TransformException
from core.topics import TopicBus

GEOMETRY = ("width", "height", "resolution", "origin_x", "origin_y")
FOOTPRINT = ("footprint", "robot_radius", "footprint_padding")


def _changed(old: Any, new: Any, names: tuple[str, ...]) -> list[str]:
    return [n for n in names if getattr(old, n) != getattr(new, n)]


class Costmap2DROS(Component):
    """A named costmap node (``global_costmap`` or ``local_costmap``).

    ``params`` is the node's file block (``parameters_for(sets, "/local_costmap/local_costmap")``)
    or a dict; ``footprint`` (unpadded, the robot description's) is the default of the
    ``footprint`` parameter. Bad values raise ``ParameterError`` / ``PluginError`` with
    file:line; names the node does not declare are listed in ``warnings``."""

    def __init__(self, name: str, params: Mapping[str, Any] | ParameterSet | None, topics: TopicBus,
                 tf: Buffer, footprint: np.ndarray | None = None, where: str = "") -> None:
        self.name = name
        self.parameters = NodeParameters(f"/{name}/{name}")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where or name)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.layered = declare_layered_costmap(groups, block, name, footprint, self.warnings)
        costmap_group = groups.group(CostmapParams)
        costmap_group.check = self._check_live
        costmap_group.apply = self._apply
        p = self.layered.params
        self.rate_hz = p.update_frequency
        self.global_frame, self.robot_base_frame = p.global_frame, p.robot_base_frame
        self._publish_period_ns = hz_to_period_ns(p.publish_frequency) if p.publish_frequency > 0 else 0
        self._next_publish_ns = 0
        self._topics, self._tf = topics, tf
        self._scans: dict[str, LaserScan] = {}
        self.last_error = ""
        self.updates = 0
        for layer in self.layered.layers:
            if isinstance(layer, StaticLayer):
                topics.subscribe("/" + layer.params.map_topic.lstrip("/"), self._on_map)
                break
        for topic in sorted({layer.topic_of(src) for layer, src in self.layered.observation_sources()}):
            topics.subscribe(topic, lambda scan, topic=topic: self._on_scan(topic, scan))

    @property
    def costmap(self) -> Costmap2D:
        return self.layered.costmap

    @property
    def footprint(self) -> np.ndarray:
        return self.layered.footprint

    # --- live parameters ------------------------------------------------------------------------

    def _check_live(self, candidate: CostmapParams) -> tuple[str, str] | None:
        problem = costmap_problem(candidate)
        if problem is not None:
            return problem
        changed = _changed(self.layered.params, candidate, GEOMETRY)
        if changed and self.layered.sized_by_map:
            c = self.costmap
            return changed[0], (f"cannot change to {getattr(candidate, changed[0])!r} while running: "
                                f"{self.parameters.node_name} takes its size, resolution and origin "
                                f"from the map (a static layer, no rolling window): "
                                f"{c.size_in_meters_x:g} x {c.size_in_meters_y:g} m at "
                                f"{c.resolution:g} m per cell")
        return None

    def _apply(self, old: CostmapParams, new: CostmapParams) -> None:
        """Apply only what changed: rates, footprint, geometry (a resize)."""
        for layer in self.layered.layers:
            if isinstance(layer, StaticLayer):
                layer.costmap_params = new
        if _changed(old, new, FOOTPRINT):
            self.layered.set_footprint(footprint_from_params(new))
        if _changed(old, new, GEOMETRY):
            self.layered.resize(new)
        else:
            self.layered.params = new
        self.rate_hz = new.update_frequency
        self._publish_period_ns = hz_to_period_ns(new.publish_frequency) if new.publish_frequency > 0 else 0

    # --- inputs ---------------------------------------------------------------------------------

    def _on_map(self, grid: OccupancyGrid) -> None:
        self.layered.set_map(grid)

    def _on_scan(self, topic: str, scan: LaserScan) -> None:
        self._scans[topic] = scan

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
        if self._scans:
            scans, self._scans = self._scans, {}
            for topic, scan in scans.items():
                self._add_scan(topic, scan)
        self.layered.update_map(robot.x, robot.y, robot.yaw)
        self.updates += 1
        stamp = Time.from_nanoseconds(now_ns)
        self._topics.publish(f"/{self.name}/published_footprint", self.published_footprint(robot, stamp),
                             self.name)
        if self._publish_period_ns and now_ns >= self._next_publish_ns:
            # on a timer of publish_frequency (as Nav2's publisher), not update-rate multiples
            self._next_publish_ns = max(self._next_publish_ns + self._publish_period_ns,
                                        now_ns - self._publish_period_ns // 2)
            self._topics.publish(f"/{self.name}/costmap", self.costmap.to_occupancy_grid(stamp), self.name)

    def published_footprint(self, robot: Pose2D, stamp: Time) -> PolygonStamped:
        """The padded footprint at ``robot`` in ``global_frame`` (Nav2's published_footprint)."""
        placed = transform_footprint(self.footprint, robot.x, robot.y, robot.yaw)
        return PolygonStamped(header=Header(stamp=stamp, frame_id=self.global_frame),
                              polygon=Polygon([Point32(x, y, 0.0) for x, y in placed.tolist()]))

    def _add_scan(self, topic: str, scan: LaserScan) -> None:
        sources = [(layer, src) for layer, src in self.layered.observation_sources()
                   if layer.enabled and layer.topic_of(src) == topic]
        projected: dict[tuple[str, bool], tuple[Any, np.ndarray, np.ndarray]] = {}
        for layer, src in sources:
            sp = layer.sources[src]
            key = (sp.sensor_frame or scan.header.frame_id, sp.inf_is_valid)
            if key not in projected:
                try:
                    t = self._tf.lookup_transform(self.global_frame, key[0], scan.header.stamp)
                except TransformException as exc:
                    self.last_error = f"{self.name}: dropped a scan: {exc}"
                    return
                sensor = Pose2D.from_transform(t.transform)
                projected[key] = ((sensor.x, sensor.y),
                                  *scan_to_points(scan, sensor.x, sensor.y, sensor.yaw, key[1]))
            origin, points, hits = projected[key]
            layer.add_observation(origin, points, hits, src)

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

