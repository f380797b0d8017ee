"""The scripting API for navigation tasks, after nav2_simple_commander's BasicNavigator.

Mixed into :class:`core.session.Session`, so a plain script reads as a Nav2 user expects::

    s = Session()
    s.go_to_pose(4.6, 3.9, 0.0)
    while not s.is_task_complete():
        s.step()
    print(s.get_result(), s.get_feedback())

Each call starts an action on the session's servers and returns its goal handle; the session
keeps the last one as ``current_task``. Every argument is checked first (core.validate): a
refused call raises CommandError and leaves the running task as it was.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from core.geometry import Pose2D
from core.messages import (NANOS_PER_SEC, Duration, Header, Point, PoseStamped,
                           PoseWithCovarianceStamped)
from core.nav.actions import DriveOnHeadingGoal, GoalHandle, SpinGoal, TaskResult
from core.nav.bt_navigator import NavigateFeedback, NavigateThroughPosesGoal, NavigateToPoseGoal
from core import validate

if TYPE_CHECKING:
    from core.nav.stack import Nav2Stack

# RViz's 2D Pose Estimate tool: (0.5 m)² on x and y, (π/12)² on yaw.
INITIAL_POSE_COVARIANCE = {0: 0.25, 7: 0.25, 35: 0.06853891909122467}


class SimpleCommander:
    """BasicNavigator's methods over the session's navigation stack (``self.nav``), its
    bt_navigator and its topics; needs ``_task``, ``clock``, ``step``."""

    _task: GoalHandle | None

    def _require_nav(self) -> Nav2Stack:
        if self.nav is None:
            raise RuntimeError("navigation is off in this scenario (navigation: false)")
        return self.nav

    def _behavior(self, name: str):
        behaviors = self._require_nav().behavior_server.behaviors
        if name not in behaviors:
            raise RuntimeError(f"the behavior server has no '{name}' behavior "
                               f"(behavior_plugins: {sorted(behaviors)})")
        return behaviors[name]

    def _pose(self, x: float, y: float, yaw: float, frame: str = "map") -> PoseStamped:
        return PoseStamped(header=Header(stamp=self.clock.now(), frame_id=frame),
                           pose=Pose2D(x, y, yaw).to_pose())

    def set_initial_pose(self, x: float, y: float, yaw: float) -> None:
        """Publish /initialpose (what AMCL listens to), as RViz's 2D Pose Estimate does: with
        its default covariance, x and y 0.25 m², yaw 0.0685 rad² (BasicNavigator.setInitialPose
        sends zeros, which would put every particle on one pose)."""
        x, y, yaw = validate.pose("set_initial_pose", x, y, yaw)
        msg = PoseWithCovarianceStamped(header=Header(stamp=self.clock.now(), frame_id="map"))
        msg.pose.pose = Pose2D(x, y, yaw).to_pose()
        for index, value in INITIAL_POSE_COVARIANCE.items():
            msg.pose.covariance[index] = value
        self.topics.publish("/initialpose", msg, "simple_commander")

    def go_to_pose(self, x: float, y: float, yaw: float = 0.0,
                   behavior_tree: str | None = None) -> GoalHandle:
        """Start NavigateToPose to (x, y, yaw) in map; ``behavior_tree`` is a file or XML."""
        target = validate.pose("go_to_pose", x, y, yaw)
        tree = validate.text("go_to_pose", "behavior_tree", behavior_tree, optional=True)
        self._require_nav()
        goal = NavigateToPoseGoal(self._pose(*target), tree)
        self._task = self.bt_navigator.navigate_to_pose.send_goal(goal)
        return self._task

    def go_through_poses(self, poses: list[tuple[float, float, float]],
                         behavior_tree: str | None = None) -> GoalHandle:
        """Start NavigateThroughPoses through [(x, y, yaw), ...]."""
        checked = validate.pose_list("go_through_poses", "poses", poses)
        tree = validate.text("go_through_poses", "behavior_tree", behavior_tree, optional=True)
        self._require_nav()
        goal = NavigateThroughPosesGoal([self._pose(*p) for p in checked], tree)
        self._task = self.bt_navigator.navigate_through_poses.send_goal(goal)
        return self._task

    def follow_waypoints(self, poses: list[tuple[float, float, float]]) -> GoalHandle:
        """Nav2's waypoint_follower: NavigateToPose to each pose in turn."""
        checked = validate.pose_list("follow_waypoints", "poses", poses)
        self._require_nav()
        follower = self.bt_navigator.waypoint_follower
        self._task = follower.send_goal([self._pose(*p) for p in checked])
        return self._task

    def spin(self, angle: float = 1.57, time_allowance: float = 10.0) -> GoalHandle:
        """The Spin behavior by ``angle`` radians (counter-clockwise positive).
        ``time_allowance`` 0 means no limit, as in Nav2."""
        target = validate.angle("spin", "angle", angle)
        allowance = validate.duration("spin", "time_allowance", time_allowance, "(0: no limit)")
        server = self._behavior("spin")
        self._task = server.send_goal(SpinGoal(target, Duration.from_seconds(allowance)))
        return self._task

    def backup(self, distance: float = 0.15, speed: float = 0.025,
               time_allowance: float = 10.0) -> GoalHandle:
        """The BackUp behavior: reverse ``distance`` metres at ``speed`` m/s (magnitudes, as
        Nav2 takes them). ``time_allowance`` 0 means no limit, as in Nav2."""
        dist = validate.coordinate("backup", "distance", distance)
        velocity = validate.speed("backup", "speed", speed)
        allowance = validate.duration("backup", "time_allowance", time_allowance, "(0: no limit)")
        server = self._behavior("backup")
        self._task = server.send_goal(DriveOnHeadingGoal(Point(dist, 0.0, 0.0), velocity,
                                                         Duration.from_seconds(allowance)))
        return self._task

    @property
    def current_task(self) -> GoalHandle | None:
        """The handle of the last task started (go_to_pose, spin, ...): status, feedback,
        result (error_code, error_msg)."""
        return self._task

    def cancel_task(self) -> None:
        if self._task is not None:
            self._task.cancel()

    def is_task_complete(self) -> bool:
        return self._task is None or not self._task.is_active

    def get_feedback(self):
        """The running task's latest feedback (NavigateToPose: current_pose, navigation_time,
        distance_remaining, number_of_recoveries, ...)."""
        return None if self._task is None else self._task.feedback

    def get_navigation_feedback(self) -> NavigateFeedback | None:
        """The latest NavigateToPose / NavigateThroughPoses feedback of the running task
        (distance remaining, ETA, recoveries), as the Nav2 RViz panel reads it from
        ``navigate_to_pose/_action/feedback``: during FollowWaypoints, the feedback of the
        waypoint_follower's current NavigateToPose leg. None for other tasks or none yet."""
        task = self._task
        if task is None:
            return None
        if isinstance(task.feedback, NavigateFeedback):
            return task.feedback
        if task.action == "follow_waypoints":
            leg = self.bt_navigator.navigate_to_pose.current
            if leg is not None and isinstance(leg.feedback, NavigateFeedback):
                return leg.feedback
        return None

    def get_result(self) -> TaskResult:
        return TaskResult.of(self._task)

    def clear_all_costmaps(self) -> None:
        self._require_nav().clear_all_costmaps()

    def run_until_complete(self, timeout: float = 300.0) -> TaskResult:
        """Step until the task ends or ``timeout`` simulated seconds pass (then cancel it)."""
        timeout = validate.duration("run_until_complete", "timeout", timeout)
        end = self.clock.now_ns + int(timeout * NANOS_PER_SEC)
        while not self.is_task_complete() and self.clock.now_ns < end:
            self.step()
        if not self.is_task_complete():
            self.cancel_task()
            self.step()
        return self.get_result()

