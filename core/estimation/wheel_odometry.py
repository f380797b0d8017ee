"""Wheel odometry: dead reckoning from the wheel encoders, as ARIA does inside RosAria.

Reads ``/joint_states`` (wheel angles), integrates the differential-drive motion with the
nominal wheel radius and separation (exact arcs), and publishes ``/RosAria/pose``
(nav_msgs/Odometry, ``odom`` → base frame) and, when ``publish_tf`` is set, the TF
``odom → base_footprint``. Like RosAria, the covariance is left at zero unless configured.

The node ``/wheel_odometry`` declares its parameters as ROS 2 parameters, named as RosAria
names its own where it has them (``odom_frame``, ``base_link_frame``): the wheel radius and
separation used for dead reckoning (by default the URDF's; set them off the true values to see
odometry drift), the frames, whether to broadcast the TF, and the covariance diagonals of the
published pose and twist (robot_localization needs non-zero ones: a zero variance is clamped to
1e-9 and the filter then believes the wheels over every other input), plus a pose variance
that grows with the distance driven. All may be set live.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from core.geometry import Pose2D, normalize_angle
from core.messages import Header, JointState, Odometry, TFMessage, Twist, Vector3
from core.parameters import (NodeParameters, ParameterError, SetParametersResult, dataclass_from,
                             declare_dataclass, param, undeclared_in)
from core.robot_description import MIN_WHEEL_RADIUS, MIN_WHEEL_SEPARATION
from core.sim.ros_interface import LEFT_WHEEL_JOINT, RIGHT_WHEEL_JOINT
from core.topics import TopicBus

ODOMETRY_TOPIC = "/RosAria/pose"
COVARIANCE_LIMIT = 1e6  # m², rad²: beyond this a variance says "unknown" (and breaks filters)


@dataclass
class WheelOdometryParams:
    """The parameters of ``/wheel_odometry``."""

    wheel_radius: float = param(0.0975, "Wheel radius used for dead reckoning (m); by default "
                                "the URDF's", range=(MIN_WHEEL_RADIUS, 10.0))
    wheel_separation: float = param(0.33, "Distance between the wheels used for dead reckoning "
                                    "(m); by default the URDF's", range=(MIN_WHEEL_SEPARATION, 20.0))
    odom_frame: str = param("odom", "Frame of the odometry pose (RosAria's odom_frame)")
    base_link_frame: str = param("base_footprint", "Frame the pose is of (RosAria's "
                                 "base_link_frame)")
    publish_tf: bool = param(True, "Broadcast odom_frame → base_link_frame on /tf (false when "
                             "a filter such as the EKF publishes it)")
    use_sim_time: bool = param(True, "rclcpp: take time from /clock. navlab always runs on the "
                               "simulated clock; the value is kept for files that set it",
                               read_only=True)
    pose_covariance_diagonal: list[float] = param(
        [0.0] * 6, "Variances of x, y, z, roll, pitch, yaw in the published pose (m², rad²); "
        "RosAria leaves them at zero", range=(0.0, COVARIANCE_LIMIT),
        constraints="six values")
    pose_covariance_per_metre: list[float] = param(
        [0.0] * 6, "Variance added to each pose variance per metre driven (m²/m, rad²/m): a "
        "covariance that grows with the distance, as dead reckoning's error does; RosAria has "
        "none", range=(0.0, COVARIANCE_LIMIT), constraints="six values")
    twist_covariance_diagonal: list[float] = param(
        [0.0] * 6, "Variances of vx, vy, vz, wx, wy, wz in the published twist ((m/s)², "
        "(rad/s)²)", range=(0.0, COVARIANCE_LIMIT), constraints="six values")


class WheelOdometry:
    """Event-driven: integrates on every ``/joint_states`` message.

    ``params`` is the node's block of a parameter file (a core.io.params.ParameterSet, whose
    ``where`` names file and line in errors), a dict, or a :class:`WheelOdometryParams`.
    ``defaults`` are values that stand in for the dataclass defaults (the URDF's wheel radius
    and separation); the block overrides them."""

    name = "wheel_odometry"

    def __init__(self, topics: TopicBus, params: Mapping[str, Any] | WheelOdometryParams | None = None,
                 defaults: Mapping[str, Any] | None = None) -> None:
        self._topics = topics
        self.warnings: list[str] = []
        self.parameters = NodeParameters(self.name)
        block: Any = params if params is not None else {}
        if isinstance(block, WheelOdometryParams):
            block = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(block).items()}
        values = {**(defaults or {}), **_values_of(block)}
        self.params: WheelOdometryParams = declare_dataclass(
            self.parameters, WheelOdometryParams, values, where=getattr(block, "where", None))
        _check_covariances(self.params, getattr(block, "where", None))
        if hasattr(block, "names"):
            self.warnings += undeclared_in(self.parameters, block)
        self.parameters.add_on_set_parameters_callback(self._validate)
        self.parameters.add_post_set_parameters_callback(self._apply)
        self.pose = Pose2D()
        self.distance = 0.0  # metres driven (either way) since the start or reset
        self._last: tuple[float, float, int] | None = None
        topics.subscribe("/joint_states", self._on_joint_states)

    def _validate(self, changes: dict[str, Any]) -> SetParametersResult:
        for name in ("pose_covariance_diagonal", "pose_covariance_per_metre",
                     "twist_covariance_diagonal"):
            if name in changes and len(changes[name]) != 6:
                return SetParametersResult(False, f"parameter '{name}': expected six variances, "
                                                  f"got {len(changes[name])}")
        return SetParametersResult(True)

    def _apply(self, _changes: dict[str, Any]) -> None:
        self.params = dataclass_from(self.parameters, WheelOdometryParams)

    def reset(self, pose: Pose2D = Pose2D()) -> None:
        self.pose = pose
        self.distance = 0.0
        self._last = None

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            left = msg.position[msg.name.index(LEFT_WHEEL_JOINT)]
            right = msg.position[msg.name.index(RIGHT_WHEEL_JOINT)]
        except ValueError:
            return
        stamp_ns = msg.header.stamp.nanoseconds()
        if self._last is None:
            self._last = (left, right, stamp_ns)
            return self._publish(msg, 0.0, 0.0)
        last_left, last_right, last_ns = self._last
        self._last = (left, right, stamp_ns)
        p = self.params
        d_left = (left - last_left) * p.wheel_radius
        d_right = (right - last_right) * p.wheel_radius
        distance = (d_left + d_right) / 2.0
        d_yaw = (d_right - d_left) / p.wheel_separation
        self.pose = _integrate_arc(self.pose, distance, d_yaw)
        self.distance += abs(distance)
        dt = (stamp_ns - last_ns) * 1e-9
        self._publish(msg, distance / dt if dt > 0 else 0.0, d_yaw / dt if dt > 0 else 0.0)

    def _publish(self, msg: JointState, v: float, w: float) -> None:
        p = self.params
        odom = Odometry(header=Header(stamp=msg.header.stamp, frame_id=p.odom_frame),
                        child_frame_id=p.base_link_frame)
        odom.pose.pose = self.pose.to_pose()
        odom.twist.twist = Twist(linear=Vector3(v, 0.0, 0.0), angular=Vector3(0.0, 0.0, w))
        for i in range(6):
            odom.pose.covariance[i * 7] = (p.pose_covariance_diagonal[i]
                                           + self.distance * p.pose_covariance_per_metre[i])
            odom.twist.covariance[i * 7] = p.twist_covariance_diagonal[i]
        self._topics.publish(ODOMETRY_TOPIC, odom)
        if p.publish_tf:
            ts = self.pose.to_transform_stamped(p.odom_frame, p.base_link_frame, msg.header.stamp)
            self._topics.publish("/tf", TFMessage(transforms=[ts]), self.name)


def _values_of(block: Mapping[str, Any]) -> dict[str, Any]:
    if hasattr(block, "names"):  # a ParameterSet
        return {name: block[name] for name in block.names()}
    return dict(block)


def _check_covariances(p: WheelOdometryParams, where: Any) -> None:
    for name in ("pose_covariance_diagonal", "pose_covariance_per_metre",
                 "twist_covariance_diagonal"):
        value = getattr(p, name)
        if len(value) != 6:
            place = where(name) if callable(where) else ""
            raise ParameterError(f"{place + ': ' if place else ''}node '/wheel_odometry': "
                                 f"parameter '{name}': expected six variances, got {len(value)}")


def _integrate_arc(pose: Pose2D, distance: float, d_yaw: float) -> Pose2D:
    """Move along a circular arc of length ``distance`` turning by ``d_yaw`` (exact)."""
    if abs(d_yaw) < 1e-9:
        dx, dy = distance, 0.0
    else:
        radius = distance / d_yaw
        dx, dy = radius * math.sin(d_yaw), radius * (1.0 - math.cos(d_yaw))
    moved = pose.compose(Pose2D(dx, dy, d_yaw))
    return Pose2D(moved.x, moved.y, normalize_angle(moved.yaw))
