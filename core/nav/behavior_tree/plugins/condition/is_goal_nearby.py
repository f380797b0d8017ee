"""IsGoalNearby (nav2_behavior_tree/plugins/condition/is_goal_nearby_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Path
from core.nav.behavior_tree.bt_utils import (closest_index, current_pose,
                                             first_after_integrated_distance, frame_port, same_path)
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.geometry_utils import calculate_path_length, euclidean_distance
from core.tf import TransformException


class IsGoalNearby(ConditionNode):
    """SUCCESS when the path length from the pose nearest the robot to the end is below
    ``proximity_threshold``. With ``max_robot_pose_search_dist`` ≥ 0 the nearest-pose search
    starts where it ended last time and looks that far ahead along the path."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "planned path", type=Path),
                input_port("proximity_threshold", 1.0, "remaining length (m) that is nearby"),
                input_port("max_robot_pose_search_dist", -1.0, "search bound (m); < 0: all"),
                input_port("global_frame", None, "global frame", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._path: Path | None = None
        self._begin = 0

    def tick(self) -> NodeStatus:
        path = self.get_input("path", None)
        if path is None or not path.poses:
            return FAILURE
        search = self.get_input("max_robot_pose_search_dist")
        pruning = search >= 0.0
        if not pruning or not same_path(path, self._path):
            self._path, self._begin = path, 0
        ctx = nav_context(self)
        pose = current_pose(ctx, frame_port(self, ctx, "global_frame"),
                            frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        try:
            robot = ctx.transform_pose(pose, path.header.frame_id or pose.header.frame_id)
        except TransformException:
            return FAILURE
        poses = path.poses
        end = len(poses)
        if pruning:
            end = first_after_integrated_distance(poses, self._begin, end, search)
        idx = closest_index(poses, self._begin, end, lambda ps: euclidean_distance(robot, ps))
        self._begin = idx
        remaining = calculate_path_length(poses, idx)
        return SUCCESS if remaining < self.get_input("proximity_threshold") else FAILURE
