"""ComputePathToPose (nav2_behavior_tree/plugins/action/compute_path_to_pose_action.cpp)."""

from __future__ import annotations

from core.bt.ports import input_port, output_port
from core.bt.status import NodeStatus
from core.messages import Path, PoseStamped
from core.nav.actions import ComputePathToPoseGoal
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode


class PathOutput:
    """ComputePath*: the path output on success, an empty path otherwise (Nav2)."""

    def on_success(self) -> NodeStatus:
        self.set_output("path", self.handle.result.value)
        return BtActionNode.on_success(self)

    def on_aborted(self) -> NodeStatus:
        self.set_output("path", Path())
        return BtActionNode.on_aborted(self)

    def on_cancelled(self) -> NodeStatus:
        self.set_output("path", Path())
        return BtActionNode.on_cancelled(self)


class ComputePathToPose(PathOutput, BtActionNode):
    default_server = "compute_path_to_pose"
    ports = [input_port("goal", None, "Destination to plan to", PoseStamped),
             input_port("start", None, "Start pose of the path if overriding current robot pose",
                        PoseStamped),
             input_port("use_start", None, "Use the start pose instead of the robot's", bool),
             input_port("planner_id", "", "Mapped name to the planner plugin type to use", str),
             input_port("viapoints", None, "Viapoints (not supported by NavFn)", list),
             output_port("path", None, "Path created by ComputePathToPose node")]

    def on_tick(self, ctx: NavContext) -> ComputePathToPoseGoal:
        goal = ComputePathToPoseGoal(goal=self.get_input("goal"), planner_id=self.get_input("planner_id", ""))
        start = self.get_input("start", None)
        use_start = self.get_input("use_start", None)
        if use_start is None:
            goal.use_start = start is not None  # Nav2's legacy rule: a given start is used
        else:
            goal.use_start = bool(use_start) and start is not None
        if start is not None:
            goal.start = start
        return goal
