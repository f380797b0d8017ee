"""Planar (SE(2)) poses for a ground robot, and their ROS message forms."""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.messages import (Header, Pose, Point, Quaternion, Time, Transform,
                           TransformStamped, Vector3)


def normalize_angle(angle: float) -> float:
    """Wrap to (-π, π] (the ``angles`` package's ``normalize_angle``)."""
    return math.atan2(math.sin(angle), math.cos(angle))


def shortest_angular_distance(from_angle: float, to_angle: float) -> float:
    """The signed turn from ``from_angle`` to ``to_angle``, in (-π, π] (``angles`` package)."""
    return normalize_angle(to_angle - from_angle)


@dataclass(frozen=True)
class Pose2D:
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def compose(self, other: "Pose2D") -> "Pose2D":
        """self ⊕ other: ``other`` expressed in self's frame, brought to self's parent."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(self.x + c * other.x - s * other.y, self.y + s * other.x + c * other.y,
                      normalize_angle(self.yaw + other.yaw))

    def inverse(self) -> "Pose2D":
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, normalize_angle(-self.yaw))

    def to_pose(self) -> Pose:
        return Pose(position=Point(self.x, self.y, 0.0), orientation=Quaternion.from_yaw(self.yaw))

    @classmethod
    def from_pose(cls, pose: Pose) -> "Pose2D":
        return cls(pose.position.x, pose.position.y, pose.orientation.yaw())

    @classmethod
    def from_transform(cls, transform: Transform) -> "Pose2D":
        t = transform.translation
        return cls(t.x, t.y, transform.rotation.yaw())

    def to_transform_stamped(self, parent: str, child: str, stamp: Time) -> TransformStamped:
        return TransformStamped(
            header=Header(stamp=stamp, frame_id=parent), child_frame_id=child,
            transform=Transform(translation=Vector3(self.x, self.y, 0.0),
                                rotation=Quaternion.from_yaw(self.yaw)))
