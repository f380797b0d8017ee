"""DistanceTraveled (nav2_behavior_tree/plugins/condition/distance_traveled_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import PoseStamped
from core.nav.behavior_tree.bt_utils import current_pose, frame_port
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.geometry_utils import euclidean_distance


class DistanceTraveled(ConditionNode):
    """FAILURE on activation (stores the pose); then SUCCESS each time the robot has moved
    ``distance`` from the stored pose (which then moves to the current pose)."""

    @staticmethod
    def provided_ports():
        return [input_port("distance", 1.0, "distance to travel (m)"),
                input_port("global_frame", None, "reference frame", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._start = PoseStamped()  # kept when TF fails at activation, as Nav2

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        frames = frame_port(self, ctx, "global_frame"), frame_port(self, ctx, "robot_base_frame")
        pose = current_pose(ctx, *frames)
        if not self.status.is_active():
            if pose is not None:
                self._start = pose
            return FAILURE
        if pose is None or euclidean_distance(self._start, pose) < self.get_input("distance"):
            return FAILURE
        self._start = pose
        return SUCCESS
