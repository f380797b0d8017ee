"""DistanceController (nav2_behavior_tree/plugins/decorator/distance_controller.cpp)."""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, RUNNING, SKIPPED, SUCCESS, NodeStatus
from core.messages import PoseStamped
from core.nav.behavior_tree.bt_utils import current_pose, frame_port
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.geometry_utils import euclidean_distance


class DistanceController(DecoratorNode):
    """Tick the child on activation, while it runs, and each time the robot has travelled
    ``distance`` since the child last succeeded; otherwise RUNNING. FAILURE without TF."""

    @staticmethod
    def provided_ports():
        return [input_port("distance", 1.0, "distance between child ticks (m)"),
                input_port("global_frame", None, "reference frame", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._start: PoseStamped | None = None
        self._first = False

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        frames = frame_port(self, ctx, "global_frame"), frame_port(self, ctx, "robot_base_frame")
        if not self.status.is_active():
            self._start = current_pose(ctx, *frames)
            if self._start is None:
                return FAILURE
            self._first = True
        self.set_status(RUNNING)
        pose = current_pose(ctx, *frames)
        if pose is None:
            return FAILURE
        if (self._first or self.child.status is RUNNING
                or euclidean_distance(self._start, pose) >= self.get_input("distance")):
            self._first = False
            s = self.tick_child()
            if s is RUNNING or s is SKIPPED:
                return s
            if s is SUCCESS:
                self._start = current_pose(ctx, *frames)
                return FAILURE if self._start is None else SUCCESS
            return FAILURE
        return self.status
