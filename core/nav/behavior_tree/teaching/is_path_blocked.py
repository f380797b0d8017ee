"""IsPathBlocked: a teaching condition over the latest '/scan'."""

from __future__ import annotations

import numpy as np

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.laser_geometry import beam_angles, valid_mask
from core.nav.behavior_tree.teaching.robot_interface import RobotInterface


class IsPathBlocked(ConditionNode):
    """SUCCESS if a valid '/scan' return within ±``half_angle`` of straight ahead is closer
    than ``distance`` m; FAILURE otherwise or without a scan."""

    @staticmethod
    def provided_ports():
        return [input_port("distance", 0.5, "metres ahead"),
                input_port("half_angle", 0.35, "half width of the checked sector, rad")]

    def __init__(self, name: str, config: NodeConfig, robot: RobotInterface):
        super().__init__(name, config)
        self.robot = robot

    def tick(self) -> NodeStatus:
        scan = self.robot.latest("/scan")
        if scan is None or len(scan.ranges) == 0:
            return FAILURE
        dist = float(self.get_input("distance"))
        half = float(self.get_input("half_angle"))
        r = np.asarray(scan.ranges, dtype=float)
        a = beam_angles(scan)
        a = np.arctan2(np.sin(a), np.cos(a))  # normalize_angle, per beam
        ahead = (np.abs(a) <= half) & valid_mask(scan, ranges=r) & (r < dist)
        return SUCCESS if ahead.any() else FAILURE
