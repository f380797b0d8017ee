"""robot_state_publisher: URDF joints → transforms for /tf_static and /tf.

As the ROS 2 node does: fixed joints (and floating / planar ones, which kdl_parser turns into
fixed segments) are published once on /tf_static; revolute, continuous and prismatic joints are
published on /tf from joint positions, each as parent link → child link with the joint origin
followed by the joint motion. Names in the joint positions that the model lacks are ignored, and
joints missing from them are not published, as the node does with a JointState message.
Revolute limits are not enforced (the node does not either).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping

import numpy as np

from core.component import Component
from core.messages import Header, JointState, TFMessage, Time, TransformStamped
from core.topics import TopicBus
from core.tf.transforms import (
    Quat,
    Vec3,
    compose,
    make_transform,
    matrix_to_quaternion,
    quat_of,
    quat_from_axis_angle,
)

if TYPE_CHECKING:  # core.robot_description imports core.tf.transforms: avoid the import cycle
    from core.robot_description import RobotDescription

_MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin_t: Vec3
    origin_q: Quat
    axis: Vec3  # unit vector in the child frame at zero position


class RobotStatePublisher:
    """Publishes the transforms of a RobotDescription's joints.

    ``frame_prefix`` is prepended to every frame id, as the node's ``frame_prefix`` parameter."""

    def __init__(self, description: "RobotDescription", frame_prefix: str = "") -> None:
        self.description = description
        self.frame_prefix = frame_prefix
        self._fixed: list[_Joint] = []
        self._moving: dict[str, _Joint] = {}
        for j in description.urdf.robot.joints:
            joint = _make_joint(j)
            if joint.type in _MOVING:
                self._moving[joint.name] = joint
            else:
                self._fixed.append(joint)

    @property
    def moving_joint_names(self) -> list[str]:
        """Joints published on /tf (those that need a position)."""
        return list(self._moving)

    def static_transforms(self, stamp: Time) -> list[TransformStamped]:
        """Transforms of the fixed joints, for /tf_static."""
        return [self._stamped(j, stamp, j.origin_t, j.origin_q) for j in self._fixed]

    def moving_transforms(self, joint_positions: Mapping[str, float],
                          stamp: Time) -> list[TransformStamped]:
        """Transforms of the moving joints named in ``joint_positions`` (rad or m), for /tf."""
        out = []
        for name, position in joint_positions.items():
            joint = self._moving.get(name)
            if joint is None:
                continue
            position = float(position)
            if not math.isfinite(position):
                raise ValueError(f"joint '{name}': position {position} is not finite")
            t, q = self._motion(joint, position)
            out.append(self._stamped(joint, stamp, t, q))
        return out

    def joint_state_transforms(self, msg: JointState) -> list[TransformStamped]:
        """moving_transforms for a sensor_msgs/JointState, stamped with its header stamp."""
        if len(msg.name) != len(msg.position):
            raise ValueError(f"JointState has {len(msg.name)} names but {len(msg.position)} "
                             "positions; expected one position per name")
        return self.moving_transforms(dict(zip(msg.name, msg.position)), msg.header.stamp)

    @staticmethod
    def _motion(joint: _Joint, position: float) -> tuple[Vec3, Quat]:
        if joint.type == "prismatic":
            a = joint.axis
            motion_t, motion_q = (a[0] * position, a[1] * position, a[2] * position), \
                (0.0, 0.0, 0.0, 1.0)
        else:
            motion_t, motion_q = (0.0, 0.0, 0.0), quat_from_axis_angle(joint.axis, position)
        return compose(joint.origin_t, joint.origin_q, motion_t, motion_q)

    def _stamped(self, joint: _Joint, stamp: Time, t: Vec3, q: Quat) -> TransformStamped:
        return TransformStamped(
            header=Header(stamp=Time(sec=stamp.sec, nanosec=stamp.nanosec),
                          frame_id=self.frame_prefix + joint.parent),
            child_frame_id=self.frame_prefix + joint.child,
            transform=make_transform(t, q),
        )


def _make_joint(j) -> _Joint:
    origin = np.asarray(j.origin if j.origin is not None else np.eye(4), dtype=float)
    axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    norm = float(np.linalg.norm(axis))
    if j.type in _MOVING and norm == 0.0:
        raise ValueError(f"joint '{j.name}' has a zero-length axis; expected e.g. '0 1 0'")
    axis = axis / norm if norm else axis
    return _Joint(
        name=j.name,
        type=j.type,
        parent=j.parent,
        child=j.child,
        origin_t=tuple(float(v) for v in origin[:3, 3]),
        origin_q=quat_of(matrix_to_quaternion(origin[:3, :3])),
        axis=tuple(float(v) for v in axis),
    )


class RobotStatePublisherNode(Component):
    """robot_state_publisher: fixed joints once on ``/tf_static``, wheel joints on ``/tf``."""

    name = "robot_state_publisher"

    def __init__(self, topics: TopicBus, publisher: RobotStatePublisher) -> None:
        self._topics, self._rsp = topics, publisher
        topics.subscribe("/joint_states", self._on_joint_states)

    def publish_static(self, stamp: Time) -> None:
        self._topics.publish("/tf_static", TFMessage(self._rsp.static_transforms(stamp)), self.name)

    def _on_joint_states(self, msg: JointState) -> None:
        positions = dict(zip(msg.name, msg.position))
        transforms = self._rsp.moving_transforms(positions, msg.header.stamp)
        if transforms:
            self._topics.publish("/tf", TFMessage(transforms), self.name)
