"""waypoint_follower: the FollowWaypoints action, one NavigateToPose after another (Nav2)."""

from __future__ import annotations

from dataclasses import dataclass, field

from core.messages import PoseStamped
from core.nav.actions import ActionServer, GoalHandle, GoalStatus, Result

FOLLOW_WAYPOINTS_UNKNOWN = 600
FOLLOW_WAYPOINTS_TASK_EXECUTOR_FAILED = 601
FOLLOW_WAYPOINTS_NO_WAYPOINTS = 602
FOLLOW_WAYPOINTS_STOP_ON_FAILURE = 603


@dataclass
class FollowWaypointsFeedback:
    current_waypoint: int = 0
    missed_waypoints: list[int] = field(default_factory=list)


class WaypointFollower(ActionServer[list[PoseStamped]]):
    """Sends each waypoint to NavigateToPose; with ``stop_on_failure`` a miss ends the task."""

    action_name = "follow_waypoints"
    name = "waypoint_follower"

    def __init__(self, navigate_to_pose: ActionServer, stop_on_failure: bool = True,
                 loop_rate: float = 20.0) -> None:
        super().__init__()
        self.navigate_to_pose = navigate_to_pose
        self.stop_on_failure = stop_on_failure
        self.rate_hz = loop_rate
        self._leg: GoalHandle | None = None

    def start(self, handle: GoalHandle, now_ns: int) -> Result | None:
        if not handle.goal:
            return Result(FOLLOW_WAYPOINTS_NO_WAYPOINTS, "Empty vector of waypoints passed to waypoint following action server")
        handle.feedback = FollowWaypointsFeedback()
        self._send(handle)
        return None

    def _send(self, handle: GoalHandle) -> None:
        from core.nav.bt_navigator import NavigateToPoseGoal
        pose = handle.goal[handle.feedback.current_waypoint]
        self._leg = self.navigate_to_pose.send_goal(NavigateToPoseGoal(pose))

    def cycle(self, handle: GoalHandle, now_ns: int) -> Result | None:
        leg, fb = self._leg, handle.feedback
        if leg.is_active:
            return None
        if leg.status != GoalStatus.STATUS_SUCCEEDED:
            fb.missed_waypoints.append(fb.current_waypoint)
            if self.stop_on_failure:
                return Result(FOLLOW_WAYPOINTS_STOP_ON_FAILURE,
                              f"Failed to process waypoint {fb.current_waypoint} in waypoint list "
                              "and stop on failure is enabled", value=list(fb.missed_waypoints))
        if fb.current_waypoint + 1 >= len(handle.goal):
            return Result(value=list(fb.missed_waypoints))
        fb.current_waypoint += 1
        self._send(handle)
        return None

    def on_cancel(self, handle: GoalHandle) -> None:
        if self._leg is not None:
            self._leg.cancel()
