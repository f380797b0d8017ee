"""RemovePassedGoals (nav2_behavior_tree/plugins/action/remove_passed_goals_action.cpp)."""

from __future__ import annotations

import copy

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Goals
from core.nav.behavior_tree.bt_utils import current_pose, frame_port
from core.nav.behavior_tree.conversions import (WaypointStatus, WaypointStatusList, goal_list,
                                                same_container)
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.geometry_utils import euclidean_distance


class RemovePassedGoals(ActionNodeBase):
    """Drops leading goals within ``radius`` of the robot (always keeping the last one) and
    marks them COMPLETED in the waypoint statuses."""

    @staticmethod
    def provided_ports():
        return [input_port("radius", 0.5, "radius (m) within which a goal counts as passed"),
                input_port("global_frame", None, "frame when the goals have none (Jazzy)",
                           type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str),
                input_port("input_goals", None, "goals", type=Goals),
                input_port("input_waypoint_statuses", None, "waypoint statuses",
                           type=WaypointStatusList),
                output_port("output_goals", None, "remaining goals", type=Goals),
                output_port("output_waypoint_statuses", None, "updated statuses",
                            type=WaypointStatusList)]

    def tick(self) -> NodeStatus:
        raw = self.get_input("input_goals", None)
        goals = goal_list(raw)
        if not goals:
            self.set_output("output_goals", same_container(raw, goals))
            return SUCCESS
        ctx = nav_context(self)
        frame = goals[0].header.frame_id or frame_port(self, ctx, "global_frame")
        pose = current_pose(ctx, frame, frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        statuses_in = self.get_input("input_waypoint_statuses", None)
        statuses = [copy.copy(s) for s in statuses_in] if statuses_in is not None else []
        radius = self.get_input("radius")
        while len(goals) > 1 and euclidean_distance(goals[0], pose) <= radius:
            if statuses_in is not None:
                i = next((k for k, s in enumerate(statuses) if s.waypoint_pose == goals[0]
                          and s.waypoint_status == WaypointStatus.PENDING), -1)
                if i < 0:
                    return FAILURE
                statuses[i].waypoint_status = WaypointStatus.COMPLETED
            goals.pop(0)
        self.set_output("output_goals", same_container(raw, goals))
        self.set_output("output_waypoint_statuses", statuses)
        return SUCCESS
