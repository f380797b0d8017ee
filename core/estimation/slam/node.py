"""The ``slam_toolbox`` node: slam_toolbox's online asynchronous mapper (reference §3).

In: ``scan_topic`` (sensor_msgs/LaserScan) and TF ``odom_frame → base_frame`` (at the scan
stamp) and ``base_frame → laser``. Out: ``/map`` (nav_msgs/OccupancyGrid, latched: the bus keeps
the last message), ``/pose`` (PoseWithCovarianceStamped, covariance scaled by
``position_covariance_scale`` / ``yaw_covariance_scale``), ``/slam_toolbox/graph_visualization``
(visualization_msgs/MarkerArray: namespaces ``nodes``, ``edges``, ``loop_closures``) and
``map_frame → odom_frame`` on /tf every ``transform_publish_period``, stamped with the last scan
stamp + ``transform_timeout`` (future-dated, as slam_toolbox).

Per scan (``laserCallback`` → ``addScan`` → Karto's ``Mapper::Process``): the async node keeps
one scan in its queue (``scan_queue_size`` 1: a scan whose TF has not arrived is replaced by the
next), ignores ``throttle_scans`` / ``minimum_time_interval``; the scan is processed when the
laser moved ``minimum_travel_distance`` or turned ``minimum_travel_heading`` since the last
processed one (the first scan always). The pose predicted from odometry is refined by
correlative scan matching against the running buffer (core.estimation.slam.scan_matcher), the
scan becomes a vertex linked to the previous one and to near chains (Karto's LinkNearChains:
runs of older vertices within ``link_scan_maximum_distance``, reached through the graph but not
its own running chain, matched without penalty; their matches are averaged into its pose, see
:meth:`SlamToolboxNode.near_chains`), and, with ``do_loop_closing``, a loop closure
is searched among older vertices within ``loop_search_maximum_distance`` (a chain of at least
``loop_match_minimum_chain_size`` vertices not linked to the current one; coarse match with the
loop matcher, then fine with the sequential one); a closure optimises the graph with GTSAM and
the scans it moved are raytraced again. ``/map`` is rebuilt at most once per
``map_update_interval`` from all processed scans at their corrected poses
(core.estimation.slam.occupancy_grid).

Modes: ``mapping``; ``localization`` on a deserialized graph (:meth:`deserialize_map`): scans are
matched against the graph's nearest vertices and a short buffer of recent scans, which are not
added to the graph, so the map does not change. The first scan after deserialize_map and any
poor match (response below ``loop_match_minimum_response_fine``) start the relocalization
search that Karto's loop closure gives slam_toolbox's localization mode: the loop matcher's
wide coarse search (``loop_search_space_dimension``) against the graph's chains near the
estimate. Services as methods: :meth:`serialize_map`,
:meth:`deserialize_map`, :meth:`pause_new_measurements`, :meth:`clear_changes` (with
:meth:`move_node`, an interactive-mode edit that is kept pending until cleared).

The map frame is slam_toolbox's: the odom origin sits at ``map_start_pose`` (the session sets it
to the robot's start, so the SLAM map lies over the world's map). Event-driven on the scan and
TF topics plus a timer component for TF and the map; no thread, no clock of its own.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from core.component import Component
from core.estimation.slam import serialization
from core.estimation.slam.occupancy_grid import CountGrid, ScanCells, karto_dimensions, raytrace
from core.estimation.slam.params import (NODE_NAME, SlamToolboxParams, declare_slam_parameters,
                                         effective_resolution, refusal)
from core.estimation.slam.pose_graph import (LOOP_CLOSURE, NEAR_CHAIN, SEQUENTIAL, PoseGraph,
                                             compose, relative, rotate_covariance, weighted_mean)
from core.estimation.slam.scan_matcher import MAX_LOOP_POINTS, MatcherSettings, ScanMatcher
from core.geometry import Pose2D
from core.messages import (NANOS_PER_SEC, ColorRGBA, Header, LaserScan, MapMetaData, Marker,
                           MarkerArray, OccupancyGrid, Point, Pose, PoseWithCovarianceStamped,
                           TFMessage, Time, Vector3)
from core.parameters import NodeParameters, SetParametersResult, dataclass_from
from core.tf import Buffer
from core.tf.exceptions import TransformException
from core.topics import TopicBus, absolute_topic

POSE_TOPIC = "/pose"
MAP_TOPIC = "/map"
GRAPH_TOPIC = "/slam_toolbox/graph_visualization"
MAX_BEAMS = 10_000  # a scan with more readings is refused (bounded work per scan)
ODOMETRY_COVARIANCE = np.diag([0.01, 0.01, 0.005])  # a link without scan matching


@dataclass
class ScanRecord:
    """A processed scan: what the map and the matcher need of it."""

    stamp_ns: int
    odom: np.ndarray  # base in odom (x, y, yaw)
    ranges: np.ndarray  # float32
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    points: np.ndarray  # (N, 2) valid end points in the base frame (for matching)
    cells: ScanCells | None = None
    cells_pose: np.ndarray | None = None


@dataclass
class SlamStatus:
    """What a panel shows."""

    mode: str
    vertices: int
    edges: int
    loop_closures: int
    scans_received: int
    scans_processed: int
    paused: bool
    last_response: float
    pending_changes: int
    near_chain_links: int = 0


class SlamToolboxNode(Component):
    """slam_toolbox's ``async_slam_toolbox_node``. ``params`` is the node's block of a parameter
    file (ParameterSet: errors name file and line) or a dict; ``start_pose`` (x, y, yaw) is
    used as ``map_start_pose`` when the block does not give one. Raises
    :class:`core.parameters.ParameterError` for a bad parameter; nothing is subscribed then."""

    def __init__(self, topics: TopicBus, tf: Buffer, params: Mapping[str, Any] | None = None, *,
                 start_pose: tuple[float, float, float] | None = None,
                 node_name: str = NODE_NAME, tf_topic: str = "/tf") -> None:
        self.name = node_name
        self.topics, self.tf, self.tf_topic = topics, tf, tf_topic
        self.parameters = NodeParameters(node_name)
        block: Any = params if params is not None else {}
        if start_pose is not None and "map_start_pose" not in block:
            start = [float(v) for v in start_pose]
            if hasattr(block, "values") and dataclasses.is_dataclass(block):
                block = dataclasses.replace(block, values={**block.values, "map_start_pose": start})
            else:
                block = {**dict(block), "map_start_pose": start}
        self.params, self.warnings = declare_slam_parameters(self.parameters, block)
        self.parameters.add_on_set_parameters_callback(self._validate_set)
        self.parameters.add_post_set_parameters_callback(self._apply_set)
        self._configure()
        self.graph = PoseGraph()
        self.records: list[ScanRecord] = []
        self.laser_offset: np.ndarray | None = None  # laser in base (x, y, yaw)
        self._laser_frame = ""
        self.counts = CountGrid(self.resolution)
        self.lattice_rebuilds = 0  # full retraces because the grid's origin moved
        self.running_links = 0  # LinkChainToScan edges to a running scan other than the previous
        self.map_to_odom = np.array(self.params.map_start_pose, dtype=float)
        self._map_to_odom_known = False
        self._last_index: int | None = None  # vertex of the last scan processed in this run
        self._localization_buffer: collections.deque[tuple[ScanRecord, np.ndarray]] = (
            collections.deque(maxlen=self.params.scan_buffer_size))
        self._last_localized: tuple[np.ndarray, np.ndarray] | None = None  # (odom, pose)
        self._pending: LaserScan | None = None
        self._relocalize_hint: np.ndarray | None = None  # deserialize_map's initial_pose
        self._last_scan_stamp_ns: int | None = None
        self._last_map_ns: int | None = None
        self._map_dirty = False
        self.paused = False
        self.pending_changes: dict[int, np.ndarray] = {}
        self.loop_closures = 0
        self.near_chain_links = 0
        self.relocalizations = 0  # localization mode: scans placed by the relocalization search
        self.last_loop_closure_ns: int | None = None
        self.scans_received = self.scans_processed = 0
        self.last_response = 0.0
        self.last_covariance = np.diag([0.0, 0.0, 0.0])
        self.scan_topic = absolute_topic(self.params.scan_topic)
        topics.subscribe(self.scan_topic, self._on_scan)
        topics.subscribe("/tf", self._on_tf)

    # --- parameters ----------------------------------------------------------------------------

    def _configure(self) -> None:
        p = self.params
        self.resolution = effective_resolution(p)
        common = dict(fine_angle_offset=p.fine_search_angle_offset,
                      distance_variance_penalty=p.distance_variance_penalty,
                      angle_variance_penalty=p.angle_variance_penalty,
                      minimum_distance_penalty=p.minimum_distance_penalty,
                      minimum_angle_penalty=p.minimum_angle_penalty,
                      use_response_expansion=p.use_response_expansion,
                      coarse_angle_offset=p.coarse_search_angle_offset,
                      coarse_angle_resolution=p.coarse_angle_resolution)
        self.sequential = ScanMatcher(MatcherSettings(
            p.correlation_search_space_dimension, p.correlation_search_space_resolution,
            p.correlation_search_space_smear_deviation, **common))
        self.loop = ScanMatcher(MatcherSettings(
            p.loop_search_space_dimension, p.loop_search_space_resolution,
            p.loop_search_space_smear_deviation, **common, max_points=MAX_LOOP_POINTS))
        self.rate_hz = 1.0 / p.transform_publish_period if p.transform_publish_period > 0 else 10.0

    def _validate_set(self, changes: dict[str, Any]) -> SetParametersResult:
        candidate = dataclass_from(self.parameters, SlamToolboxParams, changes)
        reason = refusal(candidate)
        return SetParametersResult(not reason, reason)

    def _apply_set(self, changes: dict[str, Any]) -> None:
        old_resolution = self.resolution
        self.params = dataclass_from(self.parameters, SlamToolboxParams)
        self._configure()
        if self._localization_buffer.maxlen != self.params.scan_buffer_size:
            self._localization_buffer = collections.deque(self._localization_buffer,
                                                          maxlen=self.params.scan_buffer_size)
        if self.resolution != old_resolution or "max_laser_range" in changes:
            self._retrace_all()

    # --- services -------------------------------------------------------------------------------

    def pause_new_measurements(self, paused: bool) -> None:
        """slam_toolbox's ``pause_new_measurements``: while paused, scans are not processed
        (map → odom keeps being published)."""
        self.paused = bool(paused)

    def move_node(self, index: int, x: float, y: float, yaw: float) -> None:
        """An interactive-mode edit (the marker dragged in RViz): kept pending, never applied
        until a manual loop closure; :meth:`clear_changes` drops it."""
        if not self.params.enable_interactive_mode:
            raise ValueError("move_node: enable_interactive_mode is false")
        if not (0 <= index < len(self.graph.poses)):
            raise ValueError(f"move_node: no vertex {index} (the graph has {len(self.graph.poses)})")
        self.pending_changes[index] = np.array([x, y, yaw], dtype=float)

    def clear_changes(self) -> None:
        """slam_toolbox's ``clear_changes``: drop the interactive edits not yet applied."""
        self.pending_changes.clear()

    def serialize_map(self, path: str | Path) -> Path:
        """slam_toolbox's ``serialize_map``: the pose graph and its scans in navlab's documented
        .npz format (core.estimation.slam.serialization). Returns the path written."""
        g = self.graph
        data = serialization.PoseGraphData(
            resolution=self.resolution,
            laser_offset=self.laser_offset if self.laser_offset is not None else np.zeros(3),
            poses=np.array(g.poses).reshape(-1, 3),
            odom=np.array([r.odom for r in self.records]).reshape(-1, 3),
            stamps=np.array([r.stamp_ns for r in self.records], dtype=np.int64),
            scan_info=np.array([[r.angle_min, r.angle_increment, r.range_min, r.range_max]
                                for r in self.records]).reshape(-1, 4),
            ranges=[r.ranges for r in self.records],
            edges=np.array([[e.source, e.target] for e in g.edges], dtype=np.int64).reshape(-1, 2),
            edge_kind=np.array([e.kind for e in g.edges], dtype=np.int64),
            edge_measurement=np.array([e.measurement for e in g.edges]).reshape(-1, 3),
            edge_covariance=np.array([e.covariance for e in g.edges]).reshape(-1, 3, 3))
        return serialization.write(path, data)

    def deserialize_map(self, path: str | Path,
                        initial_pose: tuple[float, float, float] | None = None) -> None:
        """slam_toolbox's ``deserialize_map``: replace the graph by the file's (a bad file raises
        PoseGraphFileError and changes nothing). The next scan is matched against the graph
        around ``initial_pose`` (the robot's pose in map), or where map → odom puts it now.
        In mapping mode the map goes on growing from there; in localization mode it does not."""
        data = serialization.read(path)
        if abs(data.resolution - self.resolution) > 1e-9:
            self.warnings.append(f"{path}: graph built at resolution {data.resolution}, the node "
                                 f"maps at {self.resolution}")
        graph = PoseGraph()
        records = []
        for i in range(len(data.poses)):
            graph.add_vertex(data.poses[i])
            info = data.scan_info[i]
            records.append(self._record(int(data.stamps[i]), data.odom[i], data.ranges[i],
                                        float(info[0]), float(info[1]), float(info[2]),
                                        float(info[3]), data.laser_offset))
        for (s, t), k, m, c in zip(data.edges, data.edge_kind, data.edge_measurement,
                                   data.edge_covariance):
            graph.add_edge(int(s), int(t), int(k), m, c)
        self.graph, self.records = graph, records
        self.laser_offset = data.laser_offset.copy()
        self.loop_closures = sum(1 for e in graph.edges if e.kind == LOOP_CLOSURE)
        self.near_chain_links = sum(1 for e in graph.edges if e.kind == NEAR_CHAIN)
        self._last_index = None
        self._last_localized = None
        self._localization_buffer.clear()
        self.pending_changes.clear()
        if initial_pose is not None:
            self._relocalize_hint = np.array(initial_pose, dtype=float)
        else:
            self._relocalize_hint = None
        self._retrace_all()
        self._publish_map(self._last_scan_stamp_ns or 0)

    # --- inputs ---------------------------------------------------------------------------------

    def _on_scan(self, scan: LaserScan) -> None:
        self.scans_received += 1
        self._pending = scan  # scan_queue_size 1: the newest replaces a waiting one
        self._drain()

    def _on_tf(self, msg: TFMessage) -> None:
        if self._pending is not None:
            self._drain()

    def _drain(self) -> None:
        scan = self._pending
        p = self.params
        try:
            t = self.tf.lookup_transform(p.odom_frame, p.base_frame, scan.header.stamp)
        except TransformException:
            return  # waits for TF (the message filter); a newer scan replaces it
        self._pending = None
        odom = Pose2D.from_transform(t.transform)
        self._last_scan_stamp_ns = scan.header.stamp.nanoseconds()
        if self.paused:
            return
        self.add_scan(scan, np.array([odom.x, odom.y, odom.yaw]))

    def _laser_in_base(self, scan: LaserScan) -> np.ndarray | None:
        frame = scan.header.frame_id.lstrip("/")
        if self.laser_offset is None or frame != self._laser_frame:
            try:
                t = self.tf.lookup_transform(self.params.base_frame, frame, scan.header.stamp)
            except TransformException as exc:
                self.warnings.append(f"slam_toolbox: no transform {self.params.base_frame} <- "
                                     f"{frame}: {exc}")
                return None
            o = Pose2D.from_transform(t.transform)
            self.laser_offset, self._laser_frame = np.array([o.x, o.y, o.yaw]), frame
        return self.laser_offset

    def _scan_problem(self, scan: LaserScan) -> str:
        values = (scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max)
        if not all(math.isfinite(v) for v in values):
            return "non-finite angle_min, angle_increment, range_min or range_max"
        if not (scan.range_max > 0 and scan.range_min >= 0 and scan.range_min < scan.range_max):
            return f"range_min {scan.range_min} / range_max {scan.range_max} unusable"
        if not (0 < len(scan.ranges) <= MAX_BEAMS):
            return f"{len(scan.ranges)} ranges (expected 1..{MAX_BEAMS})"
        if scan.angle_increment == 0:
            return "angle_increment 0"
        return ""

    def _record(self, stamp_ns: int, odom: np.ndarray, ranges: np.ndarray, angle_min: float,
                angle_increment: float, range_min: float, range_max: float,
                laser: np.ndarray) -> ScanRecord:
        ranges = np.asarray(ranges, dtype=np.float32)
        r = ranges.astype(float)
        a = angle_min + angle_increment * np.arange(len(r))
        limit = self._range_threshold(range_max)
        valid = np.isfinite(r) & (r > range_min) & (r < range_max) & (r < limit)
        lx = r[valid] * np.cos(a[valid])
        ly = r[valid] * np.sin(a[valid])
        c, s = math.cos(laser[2]), math.sin(laser[2])
        points = np.stack([laser[0] + c * lx - s * ly, laser[1] + s * lx + c * ly], axis=1)
        return ScanRecord(stamp_ns, np.asarray(odom, dtype=float).copy(), ranges, angle_min,
                          angle_increment, range_min, range_max, points)

    def _range_threshold(self, range_max: float) -> float:
        m = self.params.max_laser_range
        return min(m, range_max) if m > 0 else range_max

    # --- Mapper::Process ------------------------------------------------------------------------

    def add_scan(self, scan: LaserScan, odom: np.ndarray) -> bool:
        """addScan with the odom pose of the base at the scan stamp; True if it was processed."""
        problem = self._scan_problem(scan)
        if problem:
            self.warnings.append(f"slam_toolbox: scan at {scan.header.stamp.nanoseconds()} ns "
                                 f"discarded: {problem}")
            return False
        laser = self._laser_in_base(scan)
        if laser is None:
            return False
        if self.params.mode == "localization":
            return self._localize(scan, odom, laser)
        if self._last_index is not None and not self._moved_enough(
                self.records[self._last_index].odom, odom):
            return False
        rec = self._record(scan.header.stamp.nanoseconds(), odom, scan.ranges, scan.angle_min,
                           scan.angle_increment, scan.range_min, scan.range_max, laser)
        self.scans_processed += 1
        if not self.graph.poses:
            pose = compose(np.array(self.params.map_start_pose, dtype=float), odom)
            index = self._add_vertex(rec, pose)
        elif self._last_index is None:  # first scan on a deserialized graph
            index = self._continue_graph(rec)
        else:
            last = self._last_index
            predicted = compose(self.graph.poses[last], relative(self.records[last].odom, odom))
            pose, cov = self._match_running(rec, predicted, last)
            index = self._add_vertex(rec, pose)
            self._link(last, index, cov, SEQUENTIAL)
            self._link_running_scans(index, pose, cov, last)
            self._link_near_chains(index, pose, cov)
            if self.params.do_loop_closing:
                self._try_close_loop(index)
        self._last_index = index
        self._after_pose_change(index, scan.header.stamp)
        return True

    def _moved_enough(self, last_odom: np.ndarray, odom: np.ndarray) -> bool:
        """Karto's HasMovedEnough on the laser's odometric poses."""
        p = self.params
        a = compose(last_odom, self.laser_offset)
        b = compose(odom, self.laser_offset)
        turn = abs(math.atan2(math.sin(b[2] - a[2]), math.cos(b[2] - a[2])))
        if turn >= p.minimum_travel_heading:
            return True
        return (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 >= p.minimum_travel_distance ** 2 - 1e-12

    def _world_points(self, index: int) -> np.ndarray:
        return _transform(self.graph.poses[index], self.records[index].points)

    def _running_buffer(self, newest: int) -> list[int]:
        """The last scan_buffer_size vertices of this run within
        scan_buffer_maximum_scan_distance of the newest."""
        p = self.params
        out: list[int] = []
        ref = self.graph.poses[newest]
        i = newest
        while i >= 0 and len(out) < p.scan_buffer_size:
            pose = self.graph.poses[i]
            if math.hypot(pose[0] - ref[0], pose[1] - ref[1]) > p.scan_buffer_maximum_scan_distance:
                break
            out.append(i)
            i = self._previous_in_run(i)
        return out

    def _previous_in_run(self, i: int) -> int:
        for e in self.graph.edges:
            if e.target == i and e.kind == SEQUENTIAL:
                return e.source
        return -1

    def _match_running(self, rec: ScanRecord, predicted: np.ndarray, last: int
                       ) -> tuple[np.ndarray, np.ndarray]:
        if not self.params.use_scan_matching or len(rec.points) == 0:
            return predicted, ODOMETRY_COVARIANCE.copy()
        buffer = self._running_buffer(last)
        reference = np.concatenate([self._world_points(i) for i in buffer])
        if len(reference) == 0:
            return predicted, ODOMETRY_COVARIANCE.copy()
        grid = self.sequential.grid_for(reference)
        result = self.sequential.match(grid, rec.points, predicted)
        self.last_response = result.response
        if result.response <= 0.0:
            return predicted, ODOMETRY_COVARIANCE.copy()
        return result.pose, result.covariance

    def _link_running_scans(self, index: int, pose: np.ndarray, cov: np.ndarray, last: int) -> None:
        """Karto's AddEdges → LinkChainToScan on the running scans: the scan of the running
        buffer (before this one) closest to the new pose is linked to it with the match's
        covariance when within ``link_scan_maximum_distance``; when that is the previous scan,
        LinkScans finds the edge already there and adds none. Distances between vertex poses,
        as :meth:`near_chains` measures them."""
        buffer = self._running_buffer(last)
        poses = np.array([self.graph.poses[j] for j in buffer])
        d2 = (poses[:, 0] - pose[0]) ** 2 + (poses[:, 1] - pose[1]) ** 2
        closest = buffer[int(np.argmin(d2))]
        if closest != last and float(d2.min()) < self.params.link_scan_maximum_distance ** 2 + 1e-9:
            self._link(closest, index, cov, SEQUENTIAL)
            self.running_links += 1

    def _add_vertex(self, rec: ScanRecord, pose: np.ndarray) -> int:
        self.records.append(rec)
        index = self.graph.add_vertex(pose)
        self._trace(index)
        return index

    def _link(self, source: int, target: int, cov_world: np.ndarray, kind: int,
              measured_target: np.ndarray | None = None) -> None:
        src = self.graph.poses[source]
        tgt = self.graph.poses[target] if measured_target is None else measured_target
        self.graph.add_edge(source, target, kind, relative(src, tgt),
                            rotate_covariance(cov_world, src[2]))

    def _continue_graph(self, rec: ScanRecord) -> int:
        """Mapping on a deserialized graph: place the first scan by matching it against the
        vertices nearest its hint, then link it to the nearest."""
        hint = self._hint(rec.odom)
        near = self._nearest_vertices(hint, self.params.scan_buffer_size)
        pose, cov = self._match_against(rec, hint, near)
        index = self._add_vertex(rec, pose)
        if near:
            self._link(near[0], index, cov, SEQUENTIAL)
        return index

    def _hint(self, odom: np.ndarray) -> np.ndarray:
        hint = self._relocalize_hint
        if hint is not None:
            self._relocalize_hint = None
            return hint
        return compose(self.map_to_odom, odom)

    def _nearest_vertices(self, pose: np.ndarray, count: int) -> list[int]:
        if not self.graph.poses:
            return []
        poses = np.array(self.graph.poses)
        d = np.hypot(poses[:, 0] - pose[0], poses[:, 1] - pose[1])
        order = np.argsort(d, kind="stable")
        limit = self.params.scan_buffer_maximum_scan_distance
        return [int(i) for i in order[:count] if d[i] <= limit]

    def _match_against(self, rec: ScanRecord, center: np.ndarray, vertices: list[int],
                       extra: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        parts = [self._world_points(i) for i in vertices] + list(extra or [])
        parts = [q for q in parts if len(q)]
        if not parts or len(rec.points) == 0 or not self.params.use_scan_matching:
            return center, ODOMETRY_COVARIANCE.copy()
        result = self.sequential.match(self.sequential.grid_for(np.concatenate(parts)),
                                       rec.points, center)
        self.last_response = result.response
        if result.response <= 0.0:
            return center, ODOMETRY_COVARIANCE.copy()
        return result.pose, result.covariance

    # --- near chains (Karto's LinkNearChains) ----------------------------------------------------

    def near_chains(self, index: int) -> list[list[int]]:
        """FindNearChains: for each vertex linked to ``index`` through edges within
        link_scan_maximum_distance (FindNearLinkedScans), the run of consecutive vertices
        around it that stay within that distance of ``index``; a run that reaches ``index``
        itself (its own running chain) is not a near chain. Each vertex joins one run."""
        p = self.params
        poses = self.graph.poses
        ref = poses[index]
        limit2 = p.link_scan_maximum_distance ** 2 + 1e-9

        def near(k: int) -> bool:
            return (poses[k][0] - ref[0]) ** 2 + (poses[k][1] - ref[1]) ** 2 < limit2

        processed: set[int] = set()
        chains: list[list[int]] = []
        for j in sorted(self._near_linked(index, p.link_scan_maximum_distance)):
            if j == index or j in processed:
                continue
            processed.add(j)
            valid, chain = True, collections.deque([j])
            for step, stop in ((-1, -1), (1, len(poses))):
                for k in range(j + step, stop, step):
                    valid &= k != index
                    if not near(k):
                        break
                    if step < 0:
                        chain.appendleft(k)
                    else:
                        chain.append(k)
                    processed.add(k)
            if valid:
                chains.append(list(chain))
        return chains

    def _link_near_chains(self, index: int, pose: np.ndarray, cov: np.ndarray) -> int:
        """LinkNearChains: match the new scan (no penalty, sequential search space, centred
        on its matched pose) against each near chain of at least loop_match_minimum_chain_size
        vertices; a response ≥ link_match_minimum_response_fine links the chain's vertex
        nearest the scan (when within link_scan_maximum_distance) to it, an edge of kind
        NEAR_CHAIN holding the match. The scan's pose becomes
        Karto's weighted mean of its running-buffer match and the chain matches. Returns the
        number of edges added."""
        p = self.params
        rec = self.records[index]
        if not p.use_scan_matching or len(rec.points) == 0:
            return 0
        means, covariances = [pose], [cov]
        linked = 0
        for chain in self.near_chains(index):
            if len(chain) < p.loop_match_minimum_chain_size:
                continue
            reference = np.concatenate([self._world_points(j) for j in chain])
            if len(reference) == 0:
                continue
            result = self.sequential.match(self.sequential.grid_for(reference), rec.points,
                                           pose, refine=True, penalize=False)
            if result.response < p.link_match_minimum_response_fine - 1e-9:
                continue
            # LinkChainToScan: the chain's vertex nearest the scan's pose, if within
            # link_scan_maximum_distance (the match counts in the mean either way)
            poses = np.array([self.graph.poses[j] for j in chain])
            d = np.hypot(poses[:, 0] - pose[0], poses[:, 1] - pose[1])
            closest = int(np.argmin(d))
            if d[closest] ** 2 < p.link_scan_maximum_distance ** 2 + 1e-9:
                self._link(chain[closest], index, result.covariance, NEAR_CHAIN,
                           measured_target=result.pose)
                linked += 1
            means.append(result.pose)
            covariances.append(result.covariance)
        if len(means) > 1:
            self.graph.poses[index] = weighted_mean(means, covariances)
            self._trace(index)
        self.near_chain_links += linked
        return linked

    # --- loop closure (Karto's TryCloseLoop) ------------------------------------------------------

    def _near_linked(self, index: int, limit: float | None = None) -> set[int]:
        """FindNearLinkedScans: vertices reachable through edges, staying within ``limit``
        (loop_search_maximum_distance unless given) of ``index``."""
        if limit is None:
            limit = self.params.loop_search_maximum_distance
        ref = self.graph.poses[index]
        adjacency: dict[int, list[int]] = collections.defaultdict(list)
        for e in self.graph.edges:
            adjacency[e.source].append(e.target)
            adjacency[e.target].append(e.source)
        seen, todo = {index}, [index]
        while todo:
            i = todo.pop()
            for j in adjacency[i]:
                if j not in seen:
                    pj = self.graph.poses[j]
                    if math.hypot(pj[0] - ref[0], pj[1] - ref[1]) <= limit:
                        seen.add(j)
                        todo.append(j)
        return seen

    def _candidate_chain(self, index: int) -> list[int]:
        """FindPossibleLoopClosure: the first run of consecutive vertices near ``index``, not
        linked to it, at least loop_match_minimum_chain_size long."""
        p = self.params
        ref = self.graph.poses[index]
        linked = self._near_linked(index)
        chain: list[int] = []
        for j in range(index):
            pj = self.graph.poses[j]
            if math.hypot(pj[0] - ref[0], pj[1] - ref[1]) <= p.loop_search_maximum_distance:
                if j in linked:
                    chain = []
                else:
                    chain.append(j)
            else:
                if len(chain) >= p.loop_match_minimum_chain_size:
                    return chain
                chain = []
        return chain if len(chain) >= p.loop_match_minimum_chain_size else []

    def _try_close_loop(self, index: int) -> bool:
        p = self.params
        chain = self._candidate_chain(index)
        rec = self.records[index]
        if not chain or len(rec.points) == 0:
            return False
        reference = np.concatenate([self._world_points(j) for j in chain])
        current = self.graph.poses[index].copy()
        coarse = self.loop.match(self.loop.grid_for(reference), rec.points, current,
                                 refine=False, penalize=False)  # Karto: no penalty, no refinement
        if not (coarse.response > p.loop_match_minimum_response_coarse
                and coarse.covariance[0, 0] < p.loop_match_maximum_variance_coarse
                and coarse.covariance[1, 1] < p.loop_match_maximum_variance_coarse):
            return False
        fine = self.sequential.match(self.sequential.grid_for(reference), rec.points,
                                     coarse.pose, refine=True, penalize=False)
        if fine.response < p.loop_match_minimum_response_fine:
            return False
        poses = np.array([self.graph.poses[j] for j in chain])
        closest = chain[int(np.argmin(np.hypot(poses[:, 0] - fine.pose[0],
                                               poses[:, 1] - fine.pose[1])))]
        self.graph.poses[index] = fine.pose.copy()
        self._link(closest, index, fine.covariance, LOOP_CLOSURE)
        self.graph.optimize()
        self.loop_closures += 1
        self.last_loop_closure_ns = rec.stamp_ns
        for i in range(len(self.records)):
            self._trace(i)
        return True

    # --- localization mode ------------------------------------------------------------------------

    def _localize(self, scan: LaserScan, odom: np.ndarray, laser: np.ndarray) -> bool:
        """Localization on the graph (Karto's ProcessLocalization): match against the nearest
        vertices and the recent scans; on the first scan after deserialize_map (where Karto's
        TryCloseLoop finds no vertex linked to the scan yet) and whenever that match is poor
        (response below loop_match_minimum_response_fine), the relocalization search of
        :meth:`_relocalize`, whose pose wins when its response is higher. Nothing is added to
        the graph."""
        if self._last_localized is not None and not self._moved_enough(self._last_localized[0], odom):
            return False
        rec = self._record(scan.header.stamp.nanoseconds(), odom, scan.ranges, scan.angle_min,
                           scan.angle_increment, scan.range_min, scan.range_max, laser)
        self.scans_processed += 1
        if self._last_localized is None:
            predicted = self._hint(odom)
        else:
            last_odom, last_pose = self._last_localized
            predicted = compose(last_pose, relative(last_odom, odom))
        near = self._nearest_vertices(predicted, self.params.scan_buffer_size)
        extra = [_transform(pose, r.points) for r, pose in self._localization_buffer]
        self.last_response = 0.0
        pose, cov = self._match_against(rec, predicted, near, extra)
        first = self._last_localized is None
        if (self.params.do_loop_closing and self.params.use_scan_matching
                and (first or self.last_response < self.params.loop_match_minimum_response_fine)):
            found = self._relocalize(rec, predicted)
            if found is not None and found[2] > self.last_response:
                pose, cov, self.last_response = found
                self.relocalizations += 1
                self._localization_buffer.clear()  # the recent scans were placed wrongly
        self._localization_buffer.append((rec, pose))
        self._last_localized = (odom.copy(), pose)
        self.last_covariance = cov
        self.map_to_odom = compose(pose, _inverse(odom))
        self._map_to_odom_known = True
        self._publish_pose(pose, cov, scan.header.stamp)
        return True

    def _candidate_chains(self, center: np.ndarray) -> list[list[int]]:
        """The runs of consecutive graph vertices within loop_search_maximum_distance of
        ``center``, each at least loop_match_minimum_chain_size long (FindPossibleLoopClosure's
        chains; in localization no vertex is linked to the scan being localized)."""
        p = self.params
        if not self.graph.poses:
            return []
        poses = np.array(self.graph.poses)
        inside = np.hypot(poses[:, 0] - center[0], poses[:, 1] - center[1]) <= p.loop_search_maximum_distance
        chains, run = [], []
        for j, ok in enumerate(inside):
            if ok:
                run.append(j)
            else:
                if len(run) >= p.loop_match_minimum_chain_size:
                    chains.append(run)
                run = []
        if len(run) >= p.loop_match_minimum_chain_size:
            chains.append(run)
        return chains

    def _relocalize(self, rec: ScanRecord, predicted: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """The search slam_toolbox's localization mode gets from Karto's TryCloseLoop on the
        deserialized graph: for each candidate chain near the predicted pose, the loop
        matcher's coarse search (± loop_search_space_dimension / 2 at
        2·loop_search_space_resolution, no penalty, no refinement), accepted when its response
        > loop_match_minimum_response_coarse and its x / y variances <
        loop_match_maximum_variance_coarse, then the sequential matcher's fine match there (no
        penalty), accepted when ≥ loop_match_minimum_response_fine. Of the accepted chains
        the best fine response wins (Karto links each and optimises; the localization buffer
        keeps no graph of its own here). None when no chain passes."""
        p = self.params
        if len(rec.points) == 0:
            return None
        best: tuple[np.ndarray, np.ndarray, float] | None = None
        for chain in self._candidate_chains(predicted):
            reference = np.concatenate([self._world_points(j) for j in chain])
            if len(reference) == 0:
                continue
            coarse = self.loop.match(self.loop.grid_for(reference), rec.points, predicted,
                                     refine=False, penalize=False)
            if not (coarse.response > p.loop_match_minimum_response_coarse
                    and coarse.covariance[0, 0] < p.loop_match_maximum_variance_coarse
                    and coarse.covariance[1, 1] < p.loop_match_maximum_variance_coarse):
                continue
            fine = self.sequential.match(self.sequential.grid_for(reference), rec.points,
                                         coarse.pose, refine=True, penalize=False)
            if fine.response >= p.loop_match_minimum_response_fine and (
                    best is None or fine.response > best[2]):
                best = (fine.pose, fine.covariance, fine.response)
        return best

    # --- outputs ----------------------------------------------------------------------------------

    def _after_pose_change(self, index: int, stamp: Time) -> None:
        pose = self.graph.poses[index]
        self.map_to_odom = compose(pose, _inverse(self.records[index].odom))
        self._map_to_odom_known = True
        source = self._source_of(index)
        cov = np.zeros((3, 3))
        if source >= 0:  # the last link into the vertex, back from its source's frame
            edge = next(e for e in reversed(self.graph.edges) if e.target == index)
            cov = rotate_covariance(edge.covariance, -self.graph.poses[source][2])
        self.last_covariance = cov
        self._publish_pose(pose, cov, stamp)
        self._map_dirty = True

    def _source_of(self, index: int) -> int:
        for e in reversed(self.graph.edges):
            if e.target == index:
                return e.source
        return -1

    def _trace(self, index: int) -> None:
        """(Re)raytrace scan ``index`` at its corrected pose if it moved at all, updating the
        counts (so the grid is exactly all scans raytraced at their corrected poses)."""
        rec, pose = self.records[index], self.graph.poses[index]
        if rec.cells is not None and rec.cells_pose is not None:
            if np.array_equal(pose, rec.cells_pose):
                return
            self.counts.add(rec.cells, -1)
        laser_world = compose(pose, self.laser_offset)
        r = rec.ranges.astype(float)
        a = rec.angle_min + rec.angle_increment * np.arange(len(r))
        limit = self._range_threshold(rec.range_max)
        usable = np.isfinite(r) & (r > rec.range_min) & (r < rec.range_max)
        r, a = r[usable], a[usable]
        hit = r < limit
        r = np.minimum(r, limit)
        c, s = np.cos(laser_world[2] + a), np.sin(laser_world[2] + a)
        ends = np.stack([laser_world[0] + r * c, laser_world[1] + r * s], axis=1)
        rec.cells = raytrace(laser_world[:2], ends, hit, self.resolution, self.counts.lattice)
        rec.cells_pose = pose.copy()
        self.counts.add(rec.cells, +1)
        self._map_dirty = True

    def _retrace_all(self, lattice: tuple[float, float] | None = None) -> None:
        """Raytrace every scan again at its corrected pose (on ``lattice``, default the current)."""
        self.counts = CountGrid(self.resolution, self.counts.lattice if lattice is None else lattice)
        for rec in self.records:
            rec.cells = rec.cells_pose = None
        for i in range(len(self.records)):
            self._trace(i)
        self._map_dirty = True

    def _publish_pose(self, pose: np.ndarray, cov: np.ndarray, stamp: Time) -> None:
        p = self.params
        msg = PoseWithCovarianceStamped(header=Header(stamp=stamp, frame_id=p.map_frame))
        msg.pose.pose = Pose2D(float(pose[0]), float(pose[1]), float(pose[2])).to_pose()
        c = msg.pose.covariance
        c[0] = float(cov[0, 0]) * p.position_covariance_scale
        c[1] = float(cov[0, 1]) * p.position_covariance_scale
        c[6] = float(cov[1, 0]) * p.position_covariance_scale
        c[7] = float(cov[1, 1]) * p.position_covariance_scale
        c[35] = float(cov[2, 2]) * p.yaw_covariance_scale
        self.topics.publish(POSE_TOPIC, msg, self.name)

    def update(self, now_ns: int) -> None:
        """The timers: map → odom every transform_publish_period, /map every
        map_update_interval (when something changed)."""
        p = self.params
        if p.transform_publish_period > 0 and self._map_to_odom_known and self._last_scan_stamp_ns is not None:
            stamp = Time.from_nanoseconds(self._last_scan_stamp_ns
                                          + int(round(p.transform_timeout * NANOS_PER_SEC)))
            ts = Pose2D(*(float(v) for v in self.map_to_odom)).to_transform_stamped(
                p.map_frame, p.odom_frame, stamp)
            self.topics.publish(self.tf_topic, TFMessage(transforms=[ts]), self.name)
        interval = int(round(p.map_update_interval * NANOS_PER_SEC))
        if self._last_map_ns is None:
            self._last_map_ns = now_ns
        elif now_ns - self._last_map_ns >= interval:
            self._last_map_ns = now_ns
            if self._map_dirty:
                self._publish_map(self._last_scan_stamp_ns or now_ns)

    def occupancy_grid(self, stamp_ns: int = 0) -> OccupancyGrid | None:
        """The grid from all processed scans at their corrected poses (None before a scan), on
        Karto's geometry: origin the raw minimum of the scans' bounding boxes, width / height
        rounded (core.estimation.slam.occupancy_grid). When that minimum moved since the counts
        were made, every scan is raytraced again on the new lattice first."""
        extents = [r.cells.extent for r in self.records if r.cells is not None]
        if not extents:
            return None
        ox, oy, width, height = karto_dimensions(extents, self.resolution)
        for _ in range(3):  # after one full retrace every extent is at its scan's current pose
            if (ox, oy) == self.counts.lattice:
                break
            self._retrace_all((ox, oy))
            self.lattice_rebuilds += 1
            extents = [r.cells.extent for r in self.records if r.cells is not None]
            ox, oy, width, height = karto_dimensions(extents, self.resolution)
        width, height = max(width, 1), max(height, 1)
        data = self.counts.occupancy((0, 0, width - 1, height - 1))
        res = self.resolution
        info = MapMetaData(map_load_time=Time.from_nanoseconds(stamp_ns), resolution=res,
                           width=int(data.shape[1]), height=int(data.shape[0]),
                           origin=Pose(position=Point(ox, oy, 0.0)))
        return OccupancyGrid(header=Header(stamp=Time.from_nanoseconds(stamp_ns),
                                           frame_id=self.params.map_frame),
                             info=info, data=data.ravel())

    def _publish_map(self, stamp_ns: int) -> None:
        grid = self.occupancy_grid(stamp_ns)
        self._map_dirty = False
        if grid is None:
            return
        self.topics.publish(MAP_TOPIC, grid, self.name)
        self.topics.publish(GRAPH_TOPIC, self.graph_markers(stamp_ns), self.name)

    def graph_markers(self, stamp_ns: int = 0) -> MarkerArray:
        """Vertices as a SPHERE_LIST (ns ``nodes``), scan-matching links and loop closures as
        LINE_LISTs (``edges``, ``loop_closures``), as slam_toolbox's visualization."""
        header = Header(stamp=Time.from_nanoseconds(stamp_ns), frame_id=self.params.map_frame)
        pts = [Point(float(p[0]), float(p[1]), 0.0) for p in self.graph.poses]
        nodes = Marker(header=header, ns="nodes", id=0, type=Marker.SPHERE_LIST,
                       scale=Vector3(0.1, 0.1, 0.1), color=ColorRGBA(1.0, 0.0, 0.0, 1.0),
                       points=pts)
        lines: dict[int, list[Point]] = {SEQUENTIAL: [], LOOP_CLOSURE: []}
        for e in self.graph.edges:  # near-chain links are scan-matching links too
            lines[LOOP_CLOSURE if e.kind == LOOP_CLOSURE else SEQUENTIAL] += [pts[e.source],
                                                                              pts[e.target]]
        edges = Marker(header=header, ns="edges", id=1, type=Marker.LINE_LIST,
                       scale=Vector3(0.02, 0.0, 0.0), color=ColorRGBA(0.0, 0.0, 1.0, 1.0),
                       points=lines[SEQUENTIAL])
        loops = Marker(header=header, ns="loop_closures", id=2, type=Marker.LINE_LIST,
                       scale=Vector3(0.03, 0.0, 0.0), color=ColorRGBA(0.0, 1.0, 0.0, 1.0),
                       points=lines[LOOP_CLOSURE])
        return MarkerArray(markers=[nodes, edges, loops])

    # --- reading ----------------------------------------------------------------------------------

    def trajectory(self) -> np.ndarray:
        """(N, 4): stamp (s), x, y, yaw of every vertex, corrected."""
        if not self.records:
            return np.zeros((0, 4))
        return np.array([[r.stamp_ns / NANOS_PER_SEC, *p] for r, p in zip(self.records,
                                                                          self.graph.poses)])

    def status(self) -> SlamStatus:
        return SlamStatus(self.params.mode, len(self.graph.poses), len(self.graph.edges),
                          self.loop_closures, self.scans_received, self.scans_processed,
                          self.paused, self.last_response, len(self.pending_changes),
                          self.near_chain_links)


def _transform(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.stack([pose[0] + c * points[:, 0] - s * points[:, 1],
                     pose[1] + s * points[:, 0] + c * points[:, 1]], axis=1)


def _inverse(p: np.ndarray) -> np.ndarray:
    c, s = math.cos(p[2]), math.sin(p[2])
    return np.array([-c * p[0] - s * p[1], s * p[0] - c * p[1], -p[2]])
