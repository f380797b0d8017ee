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

**A/B** (what no robot_localization user has): :meth:`OdometryStack.enable_ab` runs a second
filter, of the same kind or the other one (``ekf_filter_node_b`` / ``ukf_filter_node_b``: an
EKF beside the UKF on identical data), on the same inputs, with
the first filter's running parameters and the caller's overrides laid over them. It publishes
``/odometry/filtered_b`` (and ``/accel/filtered_b``), never TF (``publish_tf`` is forced
false: odom → base stays the first filter's). Built on first use, it then stays, so its
parameters are reachable as any node's; :meth:`OdometryStack.disable_ab` stops it (its timer
off, its inputs dropped on arrival) and a later ``enable_ab`` applies the first filter's values
and the new overrides again as one atomic set and restarts it from the next measurement. Its
inputs and kind are those it was first built with (topics are read-only, as in ROS).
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
from core.parameters import ParameterError
from core.messages import Header, Odometry, TFMessage
from core.parameter_sources import ParameterSources
from core.parameters import NodeParameters
from core.scenario import Scenario, ScenarioError
from core.tf import Buffer
from core.topics import TopicBus

GROUND_TRUTH_ODOM_TOPIC = "/odom/ground_truth"
LIDAR_TOPIC_DEFAULT = "/laser_odom"
AB_KINDS = {"ekf": EkfFilterNode, "ukf": UkfFilterNode}
AB_SUFFIX = "_b"  # the second filter's node name and output topics: ekf_filter_node_b, ..._b
AB_REMAPPINGS = {FILTERED_TOPIC: FILTERED_TOPIC + AB_SUFFIX,
                 "/accel/filtered": "/accel/filtered" + AB_SUFFIX}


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
        self._topics, self._tf, self._now_ns = topics, tf, now_ns
        self.filter_b: RosFilterNode | None = None  # the A/B filter, once enabled
        self.ab_enabled = False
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

    # --- A/B --------------------------------------------------------------------------------

    @property
    def ab_topic(self) -> str:
        """The B filter's odometry topic (``/odometry/filtered_b``)."""
        return AB_REMAPPINGS[FILTERED_TOPIC]

    def ab_values(self, overrides: dict[str, Any]) -> dict[str, Any]:
        """What B should run: the first filter's running values, ``overrides`` over them,
        ``publish_tf`` false."""
        if self.filter is None:
            raise ParameterError(f"odometry '{self.mode}' runs no filter to compare with "
                                 f"(scenario field 'odometry': ekf or ukf)")
        values = {**self.filter.parameters.values(), **overrides}
        values["publish_tf"] = False  # one publisher of odom → base: the first filter
        return values

    def enable_ab(self, overrides: dict[str, Any],
                  kind: str | None = None) -> tuple[RosFilterNode, bool]:
        """Start (or restart) B with the first filter's values and ``overrides``; ``kind``
        "ekf" or "ukf" (None: the first filter's). Returns (node, newly built). Raises
        ParameterError naming the parameter, and changes nothing, for a bad value, an
        undeclared name, (once built) a read-only one that differs or another kind."""
        values = self.ab_values(overrides)
        if "publish_tf" in overrides and overrides["publish_tf"]:
            raise ParameterError("Parameter {publish_tf}: the A/B filter never publishes TF "
                                 "(odom → base is the first filter's)")
        if kind is not None and kind not in AB_KINDS:
            raise ParameterError(f"the A/B filter's kind must be one of {', '.join(AB_KINDS)}, "
                                 f"got {kind!r}")
        cls = type(self.filter) if kind is None else AB_KINDS[kind]
        if self.filter_b is not None and kind is not None and type(self.filter_b) is not cls:
            raise ParameterError(f"this session's A/B filter is {self.filter_b.name}: its kind is "
                                 f"fixed when it is first built")
        name = cls.default_name + AB_SUFFIX
        if self.filter_b is None:
            # built once on a bus of its own: a refused set subscribes nothing on the real one
            trial = cls(TopicBus(), self._tf, values, now_ns=self._now_ns, name=name,
                        remappings=AB_REMAPPINGS)
            unknown = [n for n in overrides if not trial.parameters.has_parameter(n)]
            del trial
            if unknown:
                raise ParameterError(f"node '/{name}' has no parameter '{unknown[0]}'")
            self.filter_b = cls(self._topics, self._tf, values, now_ns=self._now_ns, name=name,
                                remappings=AB_REMAPPINGS)
            self.ab_enabled = True
            return self.filter_b, True
        b = self.filter_b
        name = b.name
        unknown = [n for n in overrides if not b.parameters.has_parameter(n)]
        if unknown:
            raise ParameterError(f"node '/{name}' has no parameter '{unknown[0]}' (B's inputs "
                                 f"are those it was first built with)")
        changed = {n: v for n, v in values.items()
                   if b.parameters.has_parameter(n) and v != b.parameters.get_parameter(n)}
        if changed:
            result = b.parameters.set_parameters_atomically(changed)
            if not result.successful:
                raise ParameterError(result.reason)
        b.reset()
        b.toggle(True)
        self.ab_enabled = True
        return b, False

    def disable_ab(self) -> None:
        """Stop B: it drops what arrives; its parameters stay declared."""
        if self.filter_b is not None:
            self.filter_b.toggle(False)
        self.ab_enabled = False

    @property
    def warnings(self) -> list[str]:
        return [w for n in (self.laser_scan_matcher, self.filter) if n is not None
                for w in n.warnings]


def _with_defaults(block: ParameterSet, defaults: dict[str, Any]) -> ParameterSet:
    """``block`` with ``defaults`` for the names it does not give."""
    base = ParameterSet(block.node, dict(defaults), source=block.source)
    return base.merged(block)
