"""FollowPath (nav2_behavior_tree/plugins/action/follow_path_action.cpp), and the
nav2_msgs/TrackingFeedback it writes, computed as Nav2 main's controller server does."""

from __future__ import annotations

import math

from core.bt.ports import input_port, output_port
from core.messages import Path, PoseStamped
from core.nav.actions import FollowPathGoal
from core.nav.behavior_tree.conversions import TrackingFeedback
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode
from core.nav.geometry_utils import calculate_path_length, euclidean_distance


class FollowPath(BtActionNode):
    default_server = "follow_path"
    ports = [input_port("path", None, "Path to follow", Path),
             input_port("controller_id", "", "", str),
             input_port("goal_checker_id", "", "", str),
             input_port("progress_checker_id", "", "", str),
             input_port("path_handler_id", "", "", str),
             output_port("tracking_feedback", None, "Tracking feedback from controller server")]

    def _read(self) -> FollowPathGoal:
        return FollowPathGoal(path=self.get_input("path"),
                              controller_id=self.get_input("controller_id", ""),
                              goal_checker_id=self.get_input("goal_checker_id", ""),
                              progress_checker_id=self.get_input("progress_checker_id", ""))

    def on_tick(self, ctx: NavContext) -> FollowPathGoal:
        return self._read()

    def on_wait_for_result(self, ctx: NavContext) -> None:
        # the ports read as _read() reads them, without building a goal each tick
        get = self.get_input
        path = get("path")
        ids = (get("controller_id", ""), get("goal_checker_id", ""), get("progress_checker_id", ""))
        old = self.goal
        if path is not old.path and path != old.path and path.poses:
            old.path = path
            self.goal_updated = True
        if ids != (old.controller_id, old.goal_checker_id, old.progress_checker_id):
            old.controller_id, old.goal_checker_id, old.progress_checker_id = ids
            self.goal_updated = True
        if self.goal_updated:
            self.goal = FollowPathGoal(old.path, old.controller_id, old.goal_checker_id,
                                       old.progress_checker_id)
        if "tracking_feedback" in self._out:  # only when the tree reads it
            robot = ctx.try_robot_pose(old.path.header.frame_id or ctx.global_frame)
            if robot is not None:
                speed, _ = ctx.robot_speed()
                self.set_output("tracking_feedback", tracking_feedback_from_path(old.path, robot, speed))


def tracking_feedback_from_path(path: Path, robot: PoseStamped, speed: float = 0.0,
                                start_index: int = 0) -> TrackingFeedback:
    """A TrackingFeedback for ``robot`` on ``path`` (same frame), as Nav2 main's controller
    server computes it: the nearest segment from ``start_index``, the signed distance to it
    (> 0 left), the heading error (path direction minus robot yaw, > 0 when the robot points
    right of the path), the remaining length and the distance to the goal."""
    poses = path.poses
    fb = TrackingFeedback(header=path.header, robot_pose=robot, speed=speed)
    if not poses:
        return fb
    p = robot.pose.position
    best, best_i, best_t = math.inf, start_index, 0.0
    for i in range(start_index, max(start_index + 1, len(poses) - 1)):
        a = poses[i].pose.position
        b = poses[min(i + 1, len(poses) - 1)].pose.position
        dx, dy = b.x - a.x, b.y - a.y
        seg = dx * dx + dy * dy
        t = 0.0 if seg <= 1e-9 else min(1.0, max(0.0, ((p.x - a.x) * dx + (p.y - a.y) * dy) / seg))
        d = math.hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy))
        if d < best:
            best, best_i, best_t = d, i, t
    a = poses[best_i].pose.position
    b = poses[min(best_i + 1, len(poses) - 1)].pose.position
    cross = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
    fb.position_tracking_error = math.copysign(best, cross) if cross else 0.0
    path_yaw = math.atan2(b.y - a.y, b.x - a.x) if (a.x, a.y) != (b.x, b.y) \
        else poses[best_i].pose.orientation.yaw()
    err = path_yaw - robot.pose.orientation.yaw()
    fb.heading_tracking_error = math.atan2(math.sin(err), math.cos(err))
    fb.current_path_index = best_i
    seg_len = math.hypot(b.x - a.x, b.y - a.y)
    fb.remaining_path_length = (1.0 - best_t) * seg_len + calculate_path_length(poses, best_i + 1)
    fb.distance_to_goal = euclidean_distance(robot, poses[-1])
    return fb

