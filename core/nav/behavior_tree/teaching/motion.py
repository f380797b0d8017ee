"""DriveFor, Turn and WaitFor: timed motions for teaching trees.

They are StatefulActionNodes: they send a velocity every tick while RUNNING and stop the robot
when they finish or are halted. Time is the robot interface's simulated clock."""

from __future__ import annotations

import math
from typing import Any

from core.bt.node import NodeConfig, StatefulActionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus
from core.geometry import shortest_angular_distance
from core.nav.behavior_tree.teaching.robot_interface import RobotInterface

_NS = 1_000_000_000


def _yaw(odom: Any) -> float | None:
    """The yaw of an Odometry message (None when it is not one)."""
    try:
        q = odom.pose.pose.orientation
    except AttributeError:
        return None
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class RobotAction(StatefulActionNode):
    """A StatefulActionNode acting on a :class:`RobotInterface`; halting stops the robot."""

    def __init__(self, name: str, config: NodeConfig, robot: RobotInterface):
        super().__init__(name, config)
        self.robot = robot

    def on_halted(self) -> None:
        self.robot.send_cmd_vel(0.0, 0.0)


class DriveFor(RobotAction):
    """Drive straight at ``speed`` m/s for ``duration`` s, then stop: SUCCESS."""

    @staticmethod
    def provided_ports():
        return [input_port("speed", 0.2, "linear speed, m/s (negative = backwards)"),
                input_port("duration", 1.0, "seconds")]

    def on_start(self) -> NodeStatus:
        self.speed = float(self.get_input("speed"))
        self.end_ns = self.robot.now_ns() + int(float(self.get_input("duration")) * _NS)
        return self.on_running()

    def on_running(self) -> NodeStatus:
        if self.robot.now_ns() >= self.end_ns:
            self.robot.send_cmd_vel(0.0, 0.0)
            return SUCCESS
        self.robot.send_cmd_vel(self.speed, 0.0)
        return RUNNING


class Turn(RobotAction):
    """Turn in place by ``angle`` rad at ``angular_speed`` rad/s, measured with the
    '/ground_truth' odometry yaw (timed from the speed if no odometry arrives)."""

    @staticmethod
    def provided_ports():
        return [input_port("angle", 1.57, "rad, positive = counter-clockwise"),
                input_port("angular_speed", 0.5, "rad/s (magnitude)")]

    def on_start(self) -> NodeStatus:
        self.angle = float(self.get_input("angle"))
        w = abs(float(self.get_input("angular_speed")))
        if w <= 0.0:
            return FAILURE
        self.w = math.copysign(w, self.angle)
        self.turned = 0.0
        self.last_yaw = _yaw(self.robot.latest("/ground_truth"))
        self.end_ns = self.robot.now_ns() + int(abs(self.angle) / w * _NS)
        return self.on_running()

    def on_running(self) -> NodeStatus:
        yaw = _yaw(self.robot.latest("/ground_truth"))
        if yaw is not None and self.last_yaw is not None:
            self.turned += shortest_angular_distance(self.last_yaw, yaw)
            self.last_yaw = yaw
            done = abs(self.turned) >= abs(self.angle)
        else:
            self.last_yaw = yaw
            done = self.robot.now_ns() >= self.end_ns
        if done:
            self.robot.send_cmd_vel(0.0, 0.0)
            return SUCCESS
        self.robot.send_cmd_vel(0.0, self.w)
        return RUNNING


class WaitFor(RobotAction):
    """Stand still for ``seconds``, then SUCCESS."""

    @staticmethod
    def provided_ports():
        return [input_port("seconds", 1.0, "seconds to wait")]

    def on_start(self) -> NodeStatus:
        self.end_ns = self.robot.now_ns() + int(float(self.get_input("seconds")) * _NS)
        return self.on_running()

    def on_running(self) -> NodeStatus:
        self.robot.send_cmd_vel(0.0, 0.0)
        return SUCCESS if self.robot.now_ns() >= self.end_ns else RUNNING
