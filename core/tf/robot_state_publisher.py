"""robot_state_publisher: URDF joints → transforms for /tf_static and /tf.

As the ROS 2 node does: fixed joints (and floating / planar ones, which kdl_parser turns into
fixed segments) are published once on /tf_static; revolute, continuous and prismatic joints are
published on /tf from joint positions, each as parent link → child link with the joint origin
followed by the joint motion. Names in the joint positions that the model lacks are ignored, and
joints missing from them are not published, as the node does with a JointState message.
Revolute limits are not enforced (the node does not either).

:class:`RobotStatePublisherNode` is the node ``/robot_state_publisher`` with the ROS node's
parameters: ``robot_description`` (the URDF text, read-only here: the simulated robot is
built from it), ``publish_frequency`` (the most a second a joint's transform is published:
a JointState arriving sooner after the last published one is dropped, as rsp does unless
``ignore_timestamp``), ``ignore_timestamp`` and ``frame_prefix``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from core.component import Component
from core.messages import NANOS_PER_SEC, Header, JointState, TFMessage, Time, TransformStamped
from core.parameters import (NodeParameters, dataclass_from, declare_dataclass, param,
                             undeclared_in)
from core.parameters.node_parameters import MAX_STRING_CHARS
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


@dataclass
class RobotStatePublisherParams:
    """robot_state_publisher's parameters, with the node's names, defaults and descriptions."""

    robot_description: str = param("", "The original description of the robot in URDF form "
                                   "(navlab: the scenario's robot file; the simulated robot is "
                                   "built from it, so it is read-only)", read_only=True)
    publish_frequency: float = param(20.0, "The maximum frequency at which non-static "
                                     "transforms (e.g. joint states) will be published to /tf "
                                     "(Hz)", range=(0.0, 1000.0),
                                     constraints="0 publishes every JointState")
    ignore_timestamp: bool = param(False, "Whether to accept all joint states no matter what "
                                   "the timestamp (true), or to only publish joint state updates "
                                   "if they are newer than the last publish_frequency (false)")
    use_sim_time: bool = param(True, "rclcpp: take time from /clock. navlab always runs on the "
                               "simulated clock; the value is kept for files that set it",
                               read_only=True)
    frame_prefix: str = param("", "An arbitrary prefix to add to the published tf2 frames "
                              "(a change republishes /tf_static with the new names)")


class RobotStatePublisherNode(Component):
    """robot_state_publisher: fixed joints once on ``/tf_static``, wheel joints on ``/tf``.

    ``params`` is the node's block of a parameter file (a core.io.params.ParameterSet, whose
    ``where`` names file and line in errors) or a dict; ``urdf_text`` the robot description
    (the file the RobotDescription was read from). A bad value raises ParameterError."""

    name = "robot_state_publisher"

    def __init__(self, topics: TopicBus, publisher: RobotStatePublisher,
                 params: Mapping[str, Any] | None = None, urdf_text: str = "",
                 clock: Any = None) -> None:
        self._topics, self._rsp = topics, publisher
        self._clock = clock  # () -> Time, for republishing /tf_static after a frame_prefix change
        self.warnings: list[str] = []
        self.parameters = NodeParameters(self.name)
        block = params if params is not None else {}
        where = getattr(block, "where", None)
        values = _values_of(block)
        values["robot_description"] = self._description_value(urdf_text, block)
        self.params: RobotStatePublisherParams = declare_dataclass(
            self.parameters, RobotStatePublisherParams, values, where=where)
        if hasattr(block, "names"):
            self.warnings += undeclared_in(self.parameters, block)
        self.parameters.add_post_set_parameters_callback(self._apply)
        self._rsp.frame_prefix = self.params.frame_prefix
        self._last_published_ns: dict[str, int] = {}
        topics.subscribe("/joint_states", self._on_joint_states)

    def _description_value(self, urdf_text: str, block: Mapping[str, Any]) -> str:
        if "robot_description" in block and block["robot_description"] != urdf_text:
            where = getattr(block, "where", lambda _n: "")("robot_description")
            self.warnings.append(f"{where + ': ' if where else ''}node '/{self.name}': parameter "
                                 f"'robot_description' comes from the scenario's robot file; "
                                 f"the value given here is ignored")
        if len(urdf_text) > MAX_STRING_CHARS:
            self.warnings.append(f"node '/{self.name}': the URDF is {len(urdf_text)} characters; a "
                                 f"parameter holds at most {MAX_STRING_CHARS}, so "
                                 f"'robot_description' is left empty (the robot is still the URDF's)")
            return ""
        return urdf_text

    def _apply(self, changes: dict[str, Any]) -> None:
        self.params = dataclass_from(self.parameters, RobotStatePublisherParams)
        if "frame_prefix" in changes:
            self._rsp.frame_prefix = self.params.frame_prefix
            if self._clock is not None:
                self.publish_static(self._clock())
        if "publish_frequency" in changes or "ignore_timestamp" in changes:
            self._last_published_ns.clear()

    @property
    def publish_interval_ns(self) -> int:
        """1 / publish_frequency (0: every JointState)."""
        hz = self.params.publish_frequency
        return int(NANOS_PER_SEC / hz) if hz > 0 else 0

    def publish_static(self, stamp: Time) -> None:
        self._topics.publish("/tf_static", TFMessage(self._rsp.static_transforms(stamp)), self.name)

    def _due(self, names: list[str], stamp_ns: int) -> bool:
        """rsp's callbackJointState: publish when the timestamp is at least one publish
        interval past the oldest last-published time of the message's joints."""
        if self.params.ignore_timestamp:
            return True
        last = min((self._last_published_ns.get(n) for n in names
                    if n in self._last_published_ns), default=None)
        if last is None:
            return True
        return stamp_ns >= last + self.publish_interval_ns

    def _on_joint_states(self, msg: JointState) -> None:
        stamp_ns = msg.header.stamp.nanoseconds()
        if not self._due(msg.name, stamp_ns):
            return
        positions = dict(zip(msg.name, msg.position))
        transforms = self._rsp.moving_transforms(positions, msg.header.stamp)
        for name in msg.name:
            self._last_published_ns[name] = stamp_ns
        if transforms:
            self._topics.publish("/tf", TFMessage(transforms), self.name)


def _values_of(block: Mapping[str, Any]) -> dict[str, Any]:
    """A parameter file block (ParameterSet) or a dict, as a dict of dotted names."""
    if hasattr(block, "names"):
        return {name: block[name] for name in block.names()}
    return dict(block)
