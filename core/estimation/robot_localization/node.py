"""``ekf_filter_node`` and ``ukf_filter_node``: robot_localization's state estimation nodes.

The node (ros_filter.cpp) declares its parameters through core.parameters, subscribes the
inputs its file names (``odom0``, ``pose0``, ``twist0``, ``imu0`` …; relative topic names are
taken from the root namespace), and on its timer (``frequency``, default 30 Hz):

1. prepares the messages waiting in each input's queue (``*_queue_size``, KeepLast: the oldest
   are lost when more arrive between two ticks) into measurements (:mod:`.measurement`);
2. fuses every measurement stamped up to now, oldest first; with none queued, and
   ``sensor_timeout`` passed since the last one, it predicts up to now instead;
3. publishes ``/odometry/filtered`` (nav_msgs/Odometry in ``world_frame``, child
   ``base_link_frame_output``, stamped with the last measurement time), optionally
   ``/accel/filtered``, and on ``/tf`` odom→base_link (``world_frame`` = odom) or map→odom
   (``world_frame`` = map, through the latest base_link→odom). An output not newer than the
   last one is not published unless ``permit_corrected_publication``.

``/set_pose`` (PoseWithCovarianceStamped) and :meth:`RosFilterNode.set_pose` reset the pose;
``enable``/``toggle``/``reset`` stand in for the services. Parameters can be set while it runs
(``node.parameters.set_parameters_atomically``): the whole configuration is re-checked and a
refused set changes nothing.
"""

from __future__ import annotations

import time as _time
from collections import deque
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from core.component import Component
from core.estimation.robot_localization.ekf import Ekf
from core.estimation.robot_localization.filter_base import FilterBase
from core.estimation.robot_localization.measurement import (Diagnostics, FrameSettings,
                                                            InputConfig, MeasurementQueue)
from core.estimation.robot_localization.parameters import (INPUT_PARAMETERS,
                                                           FilterConfig, FilterNodeParameters,
                                                           UkfParameters, build_config,
                                                           input_names)
from core.estimation.robot_localization.rotations import rpy_to_matrix
from core.estimation.robot_localization.ukf import Ukf
from core.io.params import load_params, parameters_for
from core.messages import (Accel, AccelWithCovariance, AccelWithCovarianceStamped, Header,
                           Odometry, Point, Pose, PoseWithCovarianceStamped, Quaternion,
                           TFMessage, Time, Transform, TransformStamped, Twist, Vector3)
from core.parameters import (NodeParameters, ParameterDescriptor, ParameterError,
                             ParameterType, SetParametersResult, declare_dataclass, undeclared_in)
from core.parameters.rcl_interfaces import FloatingPointRange
from core.tf import Buffer, TransformException
from core.tf.transforms import matrix_to_quaternion, transform_to_matrix
from core.topics import TopicBus

ODOMETRY_TOPIC = "/odometry/filtered"
ACCEL_TOPIC = "/accel/filtered"
SET_POSE_TOPIC = "/set_pose"
CMD_VEL_TOPIC = "/cmd_vel"


def _arrival(item: tuple) -> int:
    return item[0]


class RosFilterNode(Component):
    """The common node; :class:`EkfFilterNode` and :class:`UkfFilterNode` pick the filter."""

    default_name = "ekf_filter_node"

    def __init__(self, topics: TopicBus, tf: Buffer, parameters: Mapping[str, Any] | None = None,
                 *, now_ns: Callable[[], int], name: str | None = None,
                 where: Callable[[str], str] | None = None,
                 remappings: Mapping[str, str] | None = None) -> None:
        """``parameters``: the node's block of a parameter file (a core.io.params
        ParameterSet, whose ``where`` names file and line in errors) or a plain dict.
        ``remappings`` renames topics as ``ros2 run … --ros-args -r from:=to`` does
        (``{"/odometry/filtered": "/odometry/ukf"}``), inputs and outputs alike.
        Raises core.parameters.ParameterError for a bad value, before subscribing anything."""
        self.name = name or self.default_name
        self._remap = dict(remappings or {})
        self.topics, self.tf, self._now_ns = topics, tf, now_ns
        block = parameters if parameters is not None else {}
        where = where or getattr(block, "where", None)
        self.parameters = NodeParameters(self.name)
        self._declare(block, where)
        given = set(block.names() if hasattr(block, "names") else block)
        self.config = build_config(self.parameters.values(), self.parameters.node_name, where,
                                   ukf=self._is_ukf, given=given)
        self.warnings: list[str] = list(self.config.warnings) + self._undeclared(block)
        self.diagnostics = Diagnostics()
        self.filter = self._make_filter()
        self.queue = MeasurementQueue(tf, self._frame_settings(self.config),
                                      lambda: self.filter.state, lambda: self._angular_acceleration,
                                      self.diagnostics)
        self.enabled = not self.parameters.get_parameter("disabled_at_startup")
        self._inbox: dict[str, deque] = {}
        self._arrivals = 0
        self._last_published_ns: int | None = None
        self._last_rates: tuple[np.ndarray, float] | None = None
        self._angular_acceleration = np.zeros(3)
        self.update_seconds = 0.0  # CPU time of the timer callbacks (for benchmarks)
        self.fuse_seconds = 0.0  # CPU time of predict + correct per measurement, summed
        self.updates = 0  # measurements fused
        self._apply(self.config, first=True)
        self._subscribe()
        self.parameters.add_on_set_parameters_callback(self._on_set)
        self.parameters.add_post_set_parameters_callback(self._post_set)

    @classmethod
    def from_file(cls, path: str | Path, topics: TopicBus, tf: Buffer, *,
                  now_ns: Callable[[], int], name: str | None = None) -> "RosFilterNode":
        """Build the node from a ROS 2 parameter file (robot_localization's ekf.yaml)."""
        name = name or cls.default_name
        return cls(topics, tf, parameters_for(load_params(path), name), now_ns=now_ns, name=name)

    @property
    def _is_ukf(self) -> bool:
        return False

    def _make_filter(self) -> FilterBase:
        return Ekf()

    # --- parameters ---------------------------------------------------------------------------

    def _declare(self, block: Mapping[str, Any], where) -> None:
        node = self.parameters
        values = declare_dataclass(node, FilterNodeParameters, block, where=where)
        self._declare_one(block, where, "sensor_timeout", 1.0 / values.frequency,
                          "With no measurement for this long (s), predict up to now",
                          ParameterType.PARAMETER_DOUBLE, fp_range=(0.0, 3600.0))
        self._declare_one(block, where, "world_frame", values.odom_frame,
                          "odom_frame (publish odom→base_link) or map_frame (publish map→odom)",
                          ParameterType.PARAMETER_STRING, read_only=True)
        self._declare_one(block, where, "base_link_frame_output", values.base_link_frame,
                          "child_frame_id of the output", ParameterType.PARAMETER_STRING,
                          read_only=True)
        for kind, name in input_names(block):
            self._declare_one(block, where, name, "", f"Topic of input {name}",
                              ParameterType.PARAMETER_STRING, read_only=True)
            declare_dataclass(node, INPUT_PARAMETERS[kind], block, prefix=name + "_", where=where)
        if self._is_ukf:
            declare_dataclass(node, UkfParameters, block, where=where)

    def _declare_one(self, block, where, name: str, default: Any, description: str,
                     ptype: ParameterType, read_only: bool = False,
                     fp_range: tuple[float, float] | None = None) -> None:
        descriptor = ParameterDescriptor(name=name, type=ptype, description=description,
                                         read_only=read_only)
        if fp_range is not None:
            descriptor.floating_point_range = [FloatingPointRange(*fp_range)]
        override = block[name] if name in block else None
        self.parameters.declare_parameter(name, default, descriptor, override,
                                          where(name) if callable(where) else "")

    def _undeclared(self, block: Mapping[str, Any]) -> list[str]:
        if hasattr(block, "where") and hasattr(block, "names"):
            return undeclared_in(self.parameters, block)
        return [f"node '{self.parameters.node_name}' has no parameter '{n}'; ignored"
                for n in block if not self.parameters.has_parameter(n)]

    def _on_set(self, changes: dict[str, Any]) -> SetParametersResult:
        candidate = {**self.parameters.values(), **changes}
        try:
            build_config(candidate, self.parameters.node_name, ukf=self._is_ukf)
        except ParameterError as exc:
            return SetParametersResult(False, str(exc))
        return SetParametersResult(True)

    def _post_set(self, changes: dict[str, Any]) -> None:
        config = build_config(self.parameters.values(), self.parameters.node_name,
                              ukf=self._is_ukf)
        self._apply(config)

    def _frame_settings(self, config: FilterConfig) -> FrameSettings:
        return FrameSettings(world_frame=config.world_frame,
                             base_link_frame=config.base_link_frame,
                             two_d_mode=config.two_d_mode, gravity=config.gravity)

    def _apply(self, config: FilterConfig, first: bool = False) -> None:
        """Make ``config`` the running configuration (the filter's state is kept)."""
        self.config = config
        f = self.filter
        f.process_noise = config.process_noise
        f.initial_covariance = config.initial_covariance
        f.use_dynamic_process_noise = config.dynamic_process_noise
        f.sensor_timeout = config.sensor_timeout
        if config.control is not None and f.control is not None:  # keep the latest command
            config.control.command, config.control.command_time = (f.control.command,
                                                                   f.control.command_time)
        f.control = config.control
        if isinstance(f, Ukf) and config.ukf_weights is not None:
            f.set_weights(*config.ukf_weights)
        self.queue.frames = self._frame_settings(config)
        self.inputs: dict[str, InputConfig] = {c.name: c for c in config.inputs}
        for c in config.inputs:
            box = self._inbox.get(c.name)
            if box is None or box.maxlen != c.queue_size:
                self._inbox[c.name] = deque(box or (), maxlen=c.queue_size)
        if first:
            f.reset()
            if config.initial_state is not None:
                f.state = config.initial_state

    @property
    def rate_hz(self) -> float:  # the Scheduler reads it when the node is added
        return self.config.frequency

    # --- subscriptions --------------------------------------------------------------------------

    def topic(self, name: str) -> str:
        """The topic ``name`` after the node's remappings."""
        return self._remap.get(name, name)

    def _subscribe(self) -> None:
        for c in self.config.inputs:
            self.topics.subscribe(self.topic(c.topic),
                                  lambda msg, name=c.name: self._receive(name, msg))
        self.topics.subscribe(self.topic(SET_POSE_TOPIC), self.set_pose)
        self.topics.subscribe(self.topic(CMD_VEL_TOPIC), self._on_cmd_vel)

    def _receive(self, name: str, msg: Any) -> None:
        if not self.enabled:
            return
        self._arrivals += 1
        self._inbox[name].append((self._arrivals, msg))

    def _on_cmd_vel(self, msg: Twist) -> None:
        control = self.filter.control
        if control is None or not self.enabled:
            return
        control.command = (msg.linear.x, msg.linear.y, msg.linear.z,
                           msg.angular.x, msg.angular.y, msg.angular.z)
        control.command_time = self._now_ns() * 1e-9

    def _drain(self) -> None:
        """Prepare the waiting messages, in arrival order across inputs."""
        waiting = []
        for name, box in self._inbox.items():
            if box:
                waiting.extend((seq, name, msg) for seq, msg in box)
                box.clear()
        if not waiting:  # most timer ticks (30 Hz against inputs at 10 Hz)
            return
        waiting.sort(key=_arrival)
        handlers = {"odom": self.queue.odometry, "pose": self.queue.pose,
                    "twist": self.queue.twist, "imu": self.queue.imu}
        for _, name, msg in waiting:
            config = self.inputs.get(name)
            if config is not None:
                handlers[config.kind](config, msg)

    # --- the timer ------------------------------------------------------------------------------

    def update(self, now_ns: int) -> None:
        """RosFilter::periodicUpdate."""
        if not self.enabled:
            return
        start = _time.process_time()
        self._drain()
        f, config = self.filter, self.config
        now = now_ns * 1e-9
        predict_now = config.predict_to_current_time
        if self.queue.queue:
            for measurement in self.queue.pop_until(now_ns):
                t0 = _time.process_time()
                f.process_measurement(measurement)
                self.fuse_seconds += _time.process_time() - t0
                self.updates += 1
        elif f.initialized and now - f.last_measurement_time >= config.sensor_timeout:
            predict_now = True
        if f.initialized and predict_now:
            f.predict_to(now_ns)
        self.update_seconds += _time.process_time() - start
        self._publish()

    # --- output ---------------------------------------------------------------------------------

    def _publish(self) -> None:
        f, config = self.filter, self.config
        if not f.initialized:
            return
        stamp_ns = f.last_measurement_ns
        if (not config.permit_corrected_publication and self._last_published_ns is not None
                and stamp_ns <= self._last_published_ns):
            return
        x, p = f.state, f.covariance
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
            self.diagnostics.warn("output", "the filter state is not finite; nothing published")
            return
        self._last_published_ns = stamp_ns
        stamp = Time.from_nanoseconds(stamp_ns)
        odom = self.odometry_message(stamp)
        if config.publish_tf:
            self._publish_tf(odom, stamp_ns)
        self.topics.publish(self.topic(ODOMETRY_TOPIC), odom, self.name)
        if config.publish_acceleration:
            self.topics.publish(self.topic(ACCEL_TOPIC), self._accel_message(stamp, stamp_ns),
                                self.name)

    def odometry_message(self, stamp: Time | None = None) -> Odometry:
        """The filter's estimate as nav_msgs/Odometry (stamp: the last measurement time)."""
        x, p = self.filter.state, self.filter.covariance
        if stamp is None:
            stamp = Time.from_nanoseconds(self.filter.last_measurement_ns)
        odom = Odometry(header=Header(stamp=stamp, frame_id=self.config.world_frame),
                        child_frame_id=self.config.base_link_frame_output)
        v = x[0:12].tolist()  # Python floats
        odom.pose.pose = Pose(position=Point(v[0], v[1], v[2]),
                              orientation=Quaternion.from_rpy(v[3], v[4], v[5]))
        odom.pose.covariance = p[0:6, 0:6].ravel().tolist()  # Python floats
        odom.twist.twist = Twist(linear=Vector3(v[6], v[7], v[8]),
                                 angular=Vector3(v[9], v[10], v[11]))
        odom.twist.covariance = p[6:12, 6:12].ravel().tolist()
        return odom

    def _publish_tf(self, odom: Odometry, stamp_ns: int) -> None:
        config = self.config
        tf_stamp = Time.from_nanoseconds(stamp_ns + int(round(config.transform_time_offset * 1e9)))
        x = self.filter.state
        world_base = np.eye(4)
        world_base[:3, :3] = rpy_to_matrix(*x[3:6])
        world_base[:3, 3] = x[0:3]
        if config.world_frame == config.odom_frame:
            parent, child, transform = config.world_frame, config.base_link_frame_output, world_base
        else:
            try:
                base_odom = transform_to_matrix(self.tf.lookup_transform(
                    config.base_link_frame, config.odom_frame, Time()))
            except TransformException as exc:
                self.diagnostics.warn("transform", f"cannot publish {config.map_frame}→"
                                                   f"{config.odom_frame}: {exc}")
                return
            parent, child, transform = config.map_frame, config.odom_frame, world_base @ base_odom
        ts = TransformStamped(header=Header(stamp=tf_stamp, frame_id=parent), child_frame_id=child,
                              transform=Transform(translation=Vector3(*map(float, transform[:3, 3])),
                                                  rotation=matrix_to_quaternion(transform)))
        self.topics.publish(self.topic("/tf"), TFMessage(transforms=[ts]), self.name)

    def _accel_message(self, stamp: Time, stamp_ns: int) -> AccelWithCovarianceStamped:
        x, p = self.filter.state, self.filter.covariance
        rates, now = x[9:12].copy(), stamp_ns * 1e-9
        cov = np.zeros((6, 6))
        cov[:3, :3] = p[12:15, 12:15]
        if self._last_rates is not None and now > self._last_rates[1]:
            dt = now - self._last_rates[1]
            self._angular_acceleration = (rates - self._last_rates[0]) / dt
            cov[3:, 3:] = 2.0 * p[9:12, 9:12] / (dt * dt)
        self._last_rates = (rates, now)
        msg = AccelWithCovarianceStamped(header=Header(stamp=stamp,
                                                       frame_id=self.config.base_link_frame_output))
        msg.accel = AccelWithCovariance(
            accel=Accel(linear=Vector3(*map(float, x[12:15])),
                        angular=Vector3(*map(float, self._angular_acceleration))),
            covariance=cov.ravel().tolist())
        return msg

    # --- services -------------------------------------------------------------------------------

    def set_pose(self, msg: PoseWithCovarianceStamped) -> None:
        """RosFilter::setPoseCallback (the ``/set_pose`` topic and service)."""
        result = self.queue.set_pose(msg)
        for box in self._inbox.values():
            box.clear()
        if result is None:
            return
        state, covariance = result
        self.filter.state, self.filter.covariance = state, covariance
        self.filter.last_measurement_ns = self._now_ns()

    def enable(self) -> None:
        """The ``enable`` service."""
        self.enabled = True

    def toggle(self, on: bool) -> None:
        """The ``toggle`` service: stop or resume processing."""
        self.enabled = on

    def reset(self) -> None:
        """The ``reset`` service: uninitialised again, queues and references forgotten."""
        self.filter.reset()
        if self.config.initial_state is not None:
            self.filter.state = self.config.initial_state
        self.queue.clear()
        self.queue.last_set_pose_ns = None
        for box in self._inbox.values():
            box.clear()
        self._last_published_ns = None
        self._last_rates = None


class EkfFilterNode(RosFilterNode):
    """robot_localization's ``ekf_node`` (node name ``ekf_filter_node``)."""

    default_name = "ekf_filter_node"


class UkfFilterNode(RosFilterNode):
    """robot_localization's ``ukf_node`` (node name ``ukf_filter_node``), with alpha/kappa/beta."""

    default_name = "ukf_filter_node"

    @property
    def _is_ukf(self) -> bool:
        return True

    def _make_filter(self) -> FilterBase:
        return Ukf(*self.config.ukf_weights)
