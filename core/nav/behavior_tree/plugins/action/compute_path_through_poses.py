"""ComputePathThroughPoses (nav2_behavior_tree/plugins/action/
compute_path_through_poses_action.cpp)."""

from __future__ import annotations

from core.bt.ports import input_port, output_port
from core.messages import Goals, PoseStamped
from core.nav.actions import ComputePathThroughPosesGoal
from core.nav.behavior_tree.conversions import goal_list
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode
from core.nav.behavior_tree.plugins.action.compute_path_to_pose import PathOutput


class ComputePathThroughPoses(PathOutput, BtActionNode):
    default_server = "compute_path_through_poses"
    ports = [input_port("goals", None, "Destinations to plan through", Goals),
             input_port("start", None, "Start pose of the path if overriding current robot pose",
                        PoseStamped),
             input_port("use_start", None, "Use the start pose instead of the robot's", bool),
             input_port("planner_id", "", "Mapped name to the planner plugin type to use", str),
             output_port("path", None, "Path created by ComputePathThroughPoses node")]

    def on_tick(self, ctx: NavContext) -> ComputePathThroughPosesGoal:
        goal = ComputePathThroughPosesGoal(goals=goal_list(self.get_input("goals")),
                                           planner_id=self.get_input("planner_id", ""))
        start = self.get_input("start", None)
        if start is not None:
            goal.start, goal.use_start = start, bool(self.get_input("use_start", True))
        return goal
