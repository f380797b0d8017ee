"""GoalReached (nav2_behavior_tree/plugins/condition/goal_reached_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import PoseStamped
from core.nav.behavior_tree.bt_utils import current_pose, frame_port
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.geometry_utils import euclidean_distance


class GoalReached(ConditionNode):
    """SUCCESS when the robot is within ``goal_reached_tol`` (bt_navigator's parameter, on
    the NavContext; 0.25 m by default) of ``goal`` in the goal's frame; FAILURE when TF is
    unavailable."""

    @staticmethod
    def provided_ports():
        return [input_port("goal", None, "destination", type=PoseStamped),
                input_port("global_frame", None, "reference frame (Jazzy/Humble)", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        goal = self.get_input("goal", None)
        if goal is None:
            return FAILURE
        frame = goal.header.frame_id or ctx.global_frame
        pose = current_pose(ctx, frame, frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        tol = ctx.goal_reached_tol
        return SUCCESS if euclidean_distance(goal, pose) ** 2 <= tol * tol else FAILURE
