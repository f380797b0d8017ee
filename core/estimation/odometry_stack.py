"""The session's odometry: which node publishes odom → base_footprint (the scenario's ``odometry``).

``ekf`` (the seed report's setup, the default): the laser scan matcher (KISS-ICP) publishes
``/laser_odom``, robot_localization's ``ekf_filter_node`` fuses it with the wheel odometry
(``/RosAria/pose``) and publishes ``/odometry/filtered`` and odom → base_footprint; ``ukf`` the
same with ``ukf_filter_node`` (its block of the file, or the ``ekf_filter_node`` block when the
file has none, as navlab's own has not); ``wheel``: the wheel odometry alone publishes the TF (no scan
matcher, no filter: the cheapest loop); ``lidar``: the scan matcher alone; ``ground_truth``:
:class:`GroundTruthOdometry`, the simulator's truth relative to the start pose.

Every node takes its parameters from its block of the scenario's ``ekf`` file
(scenarios/params/ekf.yaml: ``ekf_filter_node``, ``laser_scan_matcher``, ``wheel_odometry``),
then from the scenario's ``parameter_files`` and ``parameters`` (core.parameter_sources).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from core.estimation.laser_scan_matcher import LaserScanMatcher
from core.estimation.robot_localization import EkfFilterNode, RosFilterNode, UkfFilterNode
from core.estimation.robot_localization.node import ODOMETRY_TOPIC as FILTERED_TOPIC
from core.estimation.wheel_odometry import ODOMETRY_TOPIC as WHEEL_TOPIC
from core.geometry import Pose2D
from core.io.params import ParameterSet, load_params, parameters_for
from core.messages import Header, Odometry, TFMessage
from core.parameter_sources import ParameterSources
from core.parameters import NodeParameters
from core.scenario import Scenario, ScenarioError
from core.tf import Buffer
from core.topics import TopicBus

GROUND_TRUTH_ODOM_TOPIC = "/odom/ground_truth"
LIDAR_TOPIC_DEFAULT = "/laser_odom"


class GroundTruthOdometry:
    """Perfect odometry: on each ``/ground_truth`` (map → base) the pose relative to the first
    one, as nav_msgs/Odometry on ``/odom/ground_truth`` and TF odom → base_footprint."""

    name = "ground_truth_odometry"

    def __init__(self, topics: TopicBus, odom_frame: str = "odom",
                 base_frame: str = "base_footprint") -> None:
        self._topics, self._odom, self._base = topics, odom_frame, base_frame
        self._origin: Pose2D | None = None
        topics.subscribe("/ground_truth", self._on_truth)

    def _on_truth(self, truth: Odometry) -> None:
        pose = Pose2D.from_pose(truth.pose.pose)
        if self._origin is None:
            self._origin = pose
        local = self._origin.inverse().compose(pose)
        odom = Odometry(header=Header(stamp=truth.header.stamp, frame_id=self._odom),
                        child_frame_id=self._base)
        odom.pose.pose = local.to_pose()
        odom.twist.twist = truth.twist.twist
        ts = local.to_transform_stamped(self._odom, self._base, truth.header.stamp)
        self._topics.publish("/tf", TFMessage(transforms=[ts]), self.name)
        self._topics.publish(GROUND_TRUTH_ODOM_TOPIC, odom, self.name)


def odometry_sets(scenario: Scenario, warnings: list[str]) -> dict[str, ParameterSet]:
    """The scenario's ``ekf`` file, read (an unreadable or malformed one raises, naming the
    scenario's line or the file's own line)."""
    path = Path(scenario.ekf)
    if not path.is_file():
        raise ScenarioError(f"{scenario.where('ekf')}: expected a ROS 2 parameter file, got "
                            f"'{path}' (no such file)")
    return load_params(path, warnings)


def block(sets: dict[str, ParameterSet], sources: ParameterSources, node: str) -> ParameterSet:
    """Node ``node``'s block: the ekf file's, with the scenario's later sources laid over."""
    out = parameters_for(sets, node)
    for later in sources.later_blocks(node):
        out = out.merged(later)
    return out


def wheel_block(sets: dict[str, ParameterSet], sources: ParameterSources, mode: str) -> ParameterSet:
    """The wheel odometry's block: the ekf file's ``wheel_odometry`` (its covariances), then
    every scenario source; ``publish_tf`` only in ``wheel`` mode (one publisher of odom → base)."""
    out = parameters_for(sets, "wheel_odometry").merged(sources.block_for("/wheel_odometry"))
    return out.merged(ParameterSet(out.node, {"publish_tf": mode == "wheel"}))


class OdometryStack:
    """The odometry nodes of one session for ``scenario.odometry`` (see the module doc)."""

    def __init__(self, scenario: Scenario, sources: ParameterSources, sets: dict[str, ParameterSet],
                 topics: TopicBus, tf: Buffer, now_ns) -> None:
        self.mode = mode = scenario.odometry
        self.laser_scan_matcher: LaserScanMatcher | None = None
        self.filter: RosFilterNode | None = None
        self.ground_truth: GroundTruthOdometry | None = None
        if mode in ("ekf", "ukf", "lidar"):
            lsm = block(sets, sources, "laser_scan_matcher")
            if mode == "lidar":  # the matcher publishes odom → base, whatever the file says
                lsm = _with_defaults(lsm, {"publish_odom": LIDAR_TOPIC_DEFAULT})
                lsm = lsm.merged(ParameterSet(lsm.node, {"publish_tf": True}))
            self.laser_scan_matcher = LaserScanMatcher(topics, tf, lsm)
        if mode in ("ekf", "ukf"):
            cls = UkfFilterNode if mode == "ukf" else EkfFilterNode
            name = cls.default_name
            if mode == "ukf" and not len(parameters_for(sets, name)):
                # a file written for the EKF (navlab's own): the UKF takes its inputs as they are
                params = parameters_for(sets, EkfFilterNode.default_name)
                for later in sources.later_blocks(name):
                    params = params.merged(later)
                params.node = "/" + name
            else:
                params = block(sets, sources, name)
            self.filter = cls(topics, tf, params, now_ns=now_ns, name=name)
        if mode == "ground_truth":
            self.ground_truth = GroundTruthOdometry(topics)

    @property
    def odom_topic(self) -> str:
        """The topic of the odometry that odom → base comes from."""
        if self.filter is not None:
            return self.filter.topic(FILTERED_TOPIC)
        if self.laser_scan_matcher is not None:
            return self.laser_scan_matcher.params.publish_odom or LIDAR_TOPIC_DEFAULT
        if self.ground_truth is not None:
            return GROUND_TRUTH_ODOM_TOPIC
        return WHEEL_TOPIC

    def components(self) -> list[Any]:
        """What the scheduler runs (the filter's timer; the matcher is event-driven)."""
        return [self.filter] if self.filter is not None else []

    def parameter_nodes(self) -> list[NodeParameters]:
        return [n.parameters for n in (self.laser_scan_matcher, self.filter) if n is not None]

    @property
    def warnings(self) -> list[str]:
        return [w for n in (self.laser_scan_matcher, self.filter) if n is not None
                for w in n.warnings]


def _with_defaults(block: ParameterSet, defaults: dict[str, Any]) -> ParameterSet:
    """``block`` with ``defaults`` for the names it does not give."""
    base = ParameterSet(block.node, dict(defaults), source=block.source)
    return base.merged(block)
