"""Wheel odometry: dead reckoning from the wheel encoders, as ARIA does inside RosAria.

Reads ``/joint_states`` (wheel angles), integrates the differential-drive motion with the
nominal wheel radius and separation (exact arcs), and publishes ``/RosAria/pose``
(nav_msgs/Odometry, ``odom`` → base frame) and, when ``publish_tf`` is set, the TF
``odom → base_footprint``. Like RosAria, the covariance is left at zero unless configured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.geometry import Pose2D, normalize_angle
from core.messages import Header, JointState, Odometry, TFMessage, Twist, Vector3
from core.sim.ros_interface import LEFT_WHEEL_JOINT, RIGHT_WHEEL_JOINT
from core.topics import TopicBus


@dataclass
class WheelOdometryParams:
    wheel_radius: float = 0.0975
    wheel_separation: float = 0.33
    odom_frame: str = "odom"
    base_frame: str = "base_footprint"
    publish_tf: bool = True
    topic: str = "/RosAria/pose"
    pose_covariance_diagonal: tuple[float, ...] = (0.0,) * 6
    twist_covariance_diagonal: tuple[float, ...] = (0.0,) * 6


class WheelOdometry:
    """Event-driven: integrates on every ``/joint_states`` message."""

    name = "wheel_odometry"

    def __init__(self, topics: TopicBus, params: WheelOdometryParams) -> None:
        self.params = params
        self._topics = topics
        self.pose = Pose2D()
        self._last: tuple[float, float, int] | None = None
        topics.subscribe("/joint_states", self._on_joint_states)

    def reset(self, pose: Pose2D = Pose2D()) -> None:
        self.pose = pose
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
        dt = (stamp_ns - last_ns) * 1e-9
        self._publish(msg, distance / dt if dt > 0 else 0.0, d_yaw / dt if dt > 0 else 0.0)

    def _publish(self, msg: JointState, v: float, w: float) -> None:
        p = self.params
        odom = Odometry(header=Header(stamp=msg.header.stamp, frame_id=p.odom_frame),
                        child_frame_id=p.base_frame)
        odom.pose.pose = self.pose.to_pose()
        odom.twist.twist = Twist(linear=Vector3(v, 0.0, 0.0), angular=Vector3(0.0, 0.0, w))
        for i in range(6):
            odom.pose.covariance[i * 7] = p.pose_covariance_diagonal[i]
            odom.twist.covariance[i * 7] = p.twist_covariance_diagonal[i]
        self._topics.publish(p.topic, odom)
        if p.publish_tf:
            ts = self.pose.to_transform_stamped(p.odom_frame, p.base_frame, msg.header.stamp)
            self._topics.publish("/tf", TFMessage(transforms=[ts]), self.name)


def _integrate_arc(pose: Pose2D, distance: float, d_yaw: float) -> Pose2D:
    """Move along a circular arc of length ``distance`` turning by ``d_yaw`` (exact)."""
    if abs(d_yaw) < 1e-9:
        dx, dy = distance, 0.0
    else:
        radius = distance / d_yaw
        dx, dy = radius * math.sin(d_yaw), radius * (1.0 - math.cos(d_yaw))
    moved = pose.compose(Pose2D(dx, dy, d_yaw))
    return Pose2D(moved.x, moved.y, normalize_angle(moved.yaw))
