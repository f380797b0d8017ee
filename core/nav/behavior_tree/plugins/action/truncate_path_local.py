"""TruncatePathLocal (nav2_behavior_tree/plugins/action/truncate_path_local_action.cpp)."""

from __future__ import annotations

import math

from core.bt.node import ActionNodeBase, NodeConfig
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus
from core.messages import Path, PoseStamped, Quaternion
from core.nav.behavior_tree.bt_utils import (closest_index, current_pose,
                                             first_after_integrated_distance, frame_port, same_path)
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.geometry_utils import euclidean_distance


def _angle_between(a: Quaternion, b: Quaternion) -> float:
    """tf2 angleShortestPath between two orientations."""
    dot = abs(a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w)
    na = math.sqrt(a.x ** 2 + a.y ** 2 + a.z ** 2 + a.w ** 2)
    nb = math.sqrt(b.x ** 2 + b.y ** 2 + b.z ** 2 + b.w ** 2)
    return 2.0 * math.acos(min(1.0, dot / (na * nb))) if na and nb else 0.0


class TruncatePathLocal(ActionNodeBase):
    """The part of ``input_path`` around the robot: from ``distance_backward`` behind the
    pose nearest the robot to ``distance_forward`` ahead (-1: to the end), measured along the
    path. ``max_robot_pose_search_dist`` (finite) bounds the nearest-pose search to that far
    ahead of the last one found (for looping paths)."""

    @staticmethod
    def provided_ports():
        return [input_port("input_path", None, "path", type=Path),
                input_port("distance_forward", 8.0, "distance ahead to keep (m); -1: all"),
                input_port("distance_backward", 4.0, "distance behind to keep (m)"),
                input_port("robot_base_frame", None, "robot base frame", type=str),
                input_port("robot_frame", None, "robot base frame (Jazzy name)", type=str),
                input_port("transform_tolerance", 0.2, "pose lookup tolerance (s)"),
                input_port("pose", None, "pose to use instead of the robot's", type=PoseStamped),
                input_port("angular_distance_weight", 0.0, "weight of the angular distance"),
                input_port("max_robot_pose_search_dist", math.inf, "search bound (m)"),
                output_port("output_path", None, "truncated path", type=Path)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._path: Path | None = None
        self._begin = 0

    def _robot_pose(self, frame: str) -> PoseStamped | None:
        pose = self.get_input("pose", None)
        if pose is not None:
            return pose
        ctx = nav_context(self)
        base = self.get_input("robot_frame", None) or frame_port(self, ctx, "robot_base_frame")
        return current_pose(ctx, frame or ctx.global_frame, base)

    def tick(self) -> NodeStatus:
        self.set_status(RUNNING)
        forward = self.get_input("distance_forward")
        backward = self.get_input("distance_backward")
        weight = self.get_input("angular_distance_weight")
        search = self.get_input("max_robot_pose_search_dist")
        pruning = math.isfinite(search)
        if forward < 0.0:
            forward = math.inf
        path = self.get_input("input_path", None) or Path()
        if not pruning or not same_path(path, self._path):
            self._path, self._begin = path, 0
        pose = self._robot_pose(path.header.frame_id)
        if pose is None:
            return FAILURE
        poses = path.poses
        if not poses:
            self.set_output("output_path", path)
            return SUCCESS
        end = first_after_integrated_distance(poses, self._begin, len(poses), search) \
            if pruning else len(poses)

        def distance(ps: PoseStamped) -> float:
            da = weight * _angle_between(pose.pose.orientation, ps.pose.orientation) \
                if weight else 0.0
            return math.sqrt(euclidean_distance(pose, ps) ** 2 + da * da)

        cur = closest_index(poses, self._begin, end, distance)
        if pruning:
            self._begin = cur
        stop = first_after_integrated_distance(poses, cur, len(poses), forward)
        first = first_after_integrated_distance(poses, cur, -1, backward, step=-1) + 1
        self.set_output("output_path", Path(path.header, list(poses[first:stop])))
        return SUCCESS
