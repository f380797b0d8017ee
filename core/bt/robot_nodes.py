"""Simple robot-acting leaves for teaching trees.

``register_robot_nodes(factory, robot)`` registers DriveFor, Turn, WaitFor and IsPathBlocked.
``robot`` is any object with ``send_cmd_vel(linear_x, angular_z)``, ``latest(topic)`` (the
latest message or None; '/scan' gives a LaserScan, '/ground_truth' an Odometry) and
``now_ns()``. Time comes from ``robot.now_ns()`` (simulated). The actions are
StatefulActionNodes: they send a velocity every tick while RUNNING and stop the robot when they
finish or are halted.
"""

from __future__ import annotations

import math

import numpy as np
from typing import Any

from core.bt.node import ConditionNode, NodeConfig, StatefulActionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus

_NS = 1_000_000_000


def _yaw(odom: Any) -> float | None:
    try:
        q = odom.pose.pose.orientation
    except AttributeError:
        return None
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class _RobotAction(StatefulActionNode):
    def __init__(self, name: str, config: NodeConfig, robot: Any):
        super().__init__(name, config)
        self.robot = robot

    def on_halted(self) -> None:
        self.robot.send_cmd_vel(0.0, 0.0)


class DriveFor(_RobotAction):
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


class Turn(_RobotAction):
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
            self.turned += _wrap(yaw - self.last_yaw)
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


class WaitFor(_RobotAction):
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


class IsPathBlocked(ConditionNode):
    """SUCCESS if a '/scan' return within ±``half_angle`` of straight ahead is closer than
    ``distance`` m; FAILURE otherwise or without a scan."""

    @staticmethod
    def provided_ports():
        return [input_port("distance", 0.5, "metres ahead"),
                input_port("half_angle", 0.35, "half width of the checked sector, rad")]

    def __init__(self, name: str, config: NodeConfig, robot: Any):
        super().__init__(name, config)
        self.robot = robot

    def tick(self) -> NodeStatus:
        scan = self.robot.latest("/scan")
        if scan is None or len(scan.ranges) == 0:
            return FAILURE
        dist = float(self.get_input("distance"))
        half = float(self.get_input("half_angle"))
        r = np.asarray(scan.ranges, dtype=float)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        a = np.arctan2(np.sin(a), np.cos(a))
        ahead = (np.abs(a) <= half) & np.isfinite(r) & (r >= scan.range_min) & (r < dist)
        return SUCCESS if ahead.any() else FAILURE


def register_robot_nodes(factory, robot: Any) -> None:
    """Register DriveFor, Turn, WaitFor and IsPathBlocked acting on ``robot``."""
    for node_id, cls in (("DriveFor", DriveFor), ("Turn", Turn), ("WaitFor", WaitFor),
                         ("IsPathBlocked", IsPathBlocked)):
        factory.register_node_type(node_id, cls, robot)
