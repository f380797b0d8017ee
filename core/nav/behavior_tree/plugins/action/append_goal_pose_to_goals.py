"""AppendGoalPoseToGoals (nav2_behavior_tree/plugins/action/
append_goal_pose_to_goals_action.cpp)."""

from __future__ import annotations

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import SUCCESS, NodeStatus
from core.messages import Goals, PoseStamped
from core.nav.behavior_tree.conversions import goal_list, same_container


class AppendGoalPoseToGoals(ActionNodeBase):
    """``output_goals`` = ``input_goals`` + [``goal_pose``]."""

    @staticmethod
    def provided_ports():
        return [input_port("goal_pose", None, "pose to append", type=PoseStamped),
                input_port("input_goals", None, "goals", type=Goals),
                output_port("output_goals", None, "goals with the pose appended", type=Goals)]

    def tick(self) -> NodeStatus:
        raw = self.get_input("input_goals", None)
        pose = self.get_input("goal_pose", None) or PoseStamped()
        self.set_output("output_goals", same_container(raw, goal_list(raw) + [pose]))
        return SUCCESS
