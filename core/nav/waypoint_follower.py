"""waypoint_follower: the FollowWaypoints action, one NavigateToPose after another (Nav2).

The node ``/waypoint_follower`` declares Nav2's parameters: ``loop_rate``, ``stop_on_failure``
and the waypoint task executor (``waypoint_task_executor_plugin``), loaded through
:data:`TASK_EXECUTORS`: WaitAtWaypoint pauses ``waypoint_pause_duration`` ms at each reached
waypoint; PhotoAtWaypoint and InputAtWaypoint are left out (with a warning).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from core.io.params import ParameterSet
from core.messages import PoseStamped
from core.nav.actions import ActionServer, GoalHandle, GoalStatus, Result
from core.nav.node_utils import (NodeParameterGroups, declare_common, declare_plugin, finish,
                                 load_plugin, parameter_set, stand_in_prefixes)
from core.parameters import NodeParameters, param
from core.plugins import ClassLoader

FOLLOW_WAYPOINTS_UNKNOWN = 600
FOLLOW_WAYPOINTS_TASK_EXECUTOR_FAILED = 601
FOLLOW_WAYPOINTS_NO_WAYPOINTS = 602
FOLLOW_WAYPOINTS_STOP_ON_FAILURE = 603


@dataclass
class WaypointFollowerParams:
    """waypoint_follower's own parameters (Nav2 names and defaults)."""

    loop_rate: int = param(20, "Rate of the action's loop (Hz)", range=(1, 100))
    stop_on_failure: bool = param(True, "End the task at the first waypoint that fails")
    waypoint_task_executor_plugin: str = param("wait_at_waypoint", "Id of the task run at each "
                                                                   "reached waypoint; its type is "
                                                                   "<id>.plugin", read_only=True)


@dataclass
class WaitAtWaypointParams:
    """nav2_waypoint_follower::WaitAtWaypoint's parameters."""

    enabled: bool = param(True, "Pause at each waypoint")
    waypoint_pause_duration: int = param(0, "How long to pause (ms)", range=(0, 3_600_000))


class WaitAtWaypoint:
    """Pause at a reached waypoint (Nav2's WaitAtWaypoint): ``busy`` is True while the pause
    lasts, on the simulated clock."""

    Params = WaitAtWaypointParams

    def __init__(self) -> None:
        self.params = WaitAtWaypointParams()
        self._until_ns: int | None = None

    def set_params(self, params: WaitAtWaypointParams) -> None:
        self.params = params

    def busy(self, now_ns: int) -> bool:
        """Start (first call) or go on pausing; False once the pause is over."""
        if not self.params.enabled or self.params.waypoint_pause_duration <= 0:
            return False
        if self._until_ns is None:
            self._until_ns = now_ns + self.params.waypoint_pause_duration * 1_000_000
        if now_ns < self._until_ns:
            return True
        self._until_ns = None
        return False

    def reset(self) -> None:
        self._until_ns = None


WAIT_AT_WAYPOINT = "nav2_waypoint_follower::WaitAtWaypoint"
TASK_EXECUTORS: ClassLoader = ClassLoader("nav2_core::WaypointTaskExecutor", "waypoint task executor")
TASK_EXECUTORS.register(WAIT_AT_WAYPOINT, WaitAtWaypoint)
TASK_EXECUTORS.stand_in("nav2_waypoint_follower::PhotoAtWaypoint", None)
TASK_EXECUTORS.stand_in("nav2_waypoint_follower::InputAtWaypoint", None)


@dataclass
class FollowWaypointsFeedback:
    current_waypoint: int = 0
    missed_waypoints: list[int] = field(default_factory=list)


class WaypointFollower(ActionServer[list[PoseStamped]]):
    """Sends each waypoint to NavigateToPose; with ``stop_on_failure`` a miss ends the task.

    ``navigate_to_pose`` may be given later (the bt_navigator is built after the Nav2 servers);
    ``params`` is the node's file block (``parameters_for(sets, "/waypoint_follower")``)."""

    action_name = "follow_waypoints"
    name = "waypoint_follower"

    def __init__(self, navigate_to_pose: ActionServer | None = None,
                 params: Mapping[str, Any] | ParameterSet | None = None,
                 where: str = "waypoint_follower") -> None:
        super().__init__()
        self.navigate_to_pose = navigate_to_pose
        self.parameters = NodeParameters("/waypoint_follower")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.params: WaypointFollowerParams = groups.declare(WaypointFollowerParams, block,
                                                             apply=self._apply)
        self.rate_hz = float(self.params.loop_rate)
        tid = self.params.waypoint_task_executor_plugin
        plugin = load_plugin(self.parameters, TASK_EXECUTORS, block, tid,
                             WAIT_AT_WAYPOINT if tid == "wait_at_waypoint" else "",
                             "waypoint_task_executor_plugin", self.warnings)
        self.task_executor: WaitAtWaypoint | None = None
        if plugin.factory is not None:
            executor = plugin.factory()
            executor.set_params(declare_plugin(groups, plugin, block, tid, executor.Params, self.warnings,
                                               apply=lambda old, new: executor.set_params(new)))
            self.task_executor = executor
        finish(self.parameters, block, stand_in_prefixes([(tid, plugin)]), self.warnings)
        self._leg: GoalHandle | None = None

    @property
    def stop_on_failure(self) -> bool:
        return self.params.stop_on_failure

    def _apply(self, old: WaypointFollowerParams, new: WaypointFollowerParams) -> None:
        self.params = new
        self.rate_hz = float(new.loop_rate)

    def start(self, handle: GoalHandle, now_ns: int) -> Result | None:
        if not handle.goal:
            return Result(FOLLOW_WAYPOINTS_NO_WAYPOINTS, "Empty vector of waypoints passed to waypoint following action server")
        if self.navigate_to_pose is None:
            return Result(FOLLOW_WAYPOINTS_UNKNOWN, "waypoint_follower has no NavigateToPose server")
        handle.feedback = FollowWaypointsFeedback()
        if self.task_executor is not None:
            self.task_executor.reset()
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
        elif self.task_executor is not None and self.task_executor.busy(now_ns):
            return None  # the task at the reached waypoint (WaitAtWaypoint's pause)
        if fb.current_waypoint + 1 >= len(handle.goal):
            return Result(value=list(fb.missed_waypoints))
        fb.current_waypoint += 1
        self._send(handle)
        return None

    def on_cancel(self, handle: GoalHandle) -> None:
        if self._leg is not None:
            self._leg.cancel()
