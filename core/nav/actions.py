"""ROS 2 actions, in one process: goal handles, a simple action server, and Nav2's action types.

A server is a component: ``send_goal`` queues a goal, the server's ``update`` (at its own rate
on the simulated clock) accepts it and advances it. As Nav2's ``SimpleActionServer``, a server
runs one goal at a time; a new goal preempts the running one, which ends ABORTED. A client (a
BT node, the scripting API) polls the handle: ``status``, ``feedback``, ``result``.
Error codes and messages are those of the nav2_msgs action definitions (Nav2 main a3a9704).
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from core.component import Component
from core.messages import Duration, Path, Point, PoseStamped

G = TypeVar("G")
log = logging.getLogger(__name__)


class GoalStatus(enum.IntEnum):
    """action_msgs/GoalStatus."""

    __str__ = enum.Enum.__str__

    STATUS_UNKNOWN = 0
    STATUS_ACCEPTED = 1
    STATUS_EXECUTING = 2
    STATUS_CANCELING = 3
    STATUS_SUCCEEDED = 4
    STATUS_CANCELED = 5
    STATUS_ABORTED = 6


ACTIVE = (GoalStatus.STATUS_ACCEPTED, GoalStatus.STATUS_EXECUTING, GoalStatus.STATUS_CANCELING)


@dataclass
class Result:
    """The common part of Nav2 action results."""

    error_code: int = 0
    error_msg: str = ""
    value: Any = None  # the action's payload (a Path for the planners, ...)
    total_elapsed_time: Duration = field(default_factory=Duration)


@dataclass(eq=False)
class GoalHandle(Generic[G]):
    """What a client holds for one goal."""

    action: str
    goal: G
    goal_id: int
    status: GoalStatus = GoalStatus.STATUS_ACCEPTED
    feedback: Any = None
    result: Result | None = None
    cancel_requested: bool = False
    started_ns: int | None = None

    @property
    def is_active(self) -> bool:
        return self.status in ACTIVE

    def cancel(self) -> None:
        """Ask the server to cancel (it ends CANCELED on its next cycle)."""
        if self.is_active:
            self.cancel_requested = True
            self.status = GoalStatus.STATUS_CANCELING


class ActionServer(Component, Generic[G]):
    """One-goal-at-a-time action server. Subclasses implement ``start`` and ``cycle``.

    ``start(handle, now_ns)`` runs once when the goal becomes current and may finish it at once
    (return a Result to end it); ``cycle(handle, now_ns)`` runs every period and returns None
    while running, or the final Result. ``succeed`` decides SUCCEEDED vs ABORTED by the code.
    """

    action_name = "action"

    def __init__(self) -> None:
        self._pending: GoalHandle | None = None
        self.current: GoalHandle | None = None
        self._next_id = 1

    def send_goal(self, goal: G) -> GoalHandle[G]:
        handle = GoalHandle(self.action_name, goal, self._next_id)
        self._next_id += 1
        if self._pending is not None and self._pending.is_active:
            self._finish(self._pending, Result(error_msg="preempted before it started"),
                         GoalStatus.STATUS_ABORTED)
        self._pending = handle
        return handle

    def update(self, now_ns: int) -> None:
        """Accept a pending goal, handle a cancel request, or advance the current goal.

        As nav2_util's SimpleActionServer, an exception from the server's own code does not
        escape: the goals are aborted with the exception's text (and the server cleans up as on
        a cancel), so the loop, and every other component, runs on."""
        try:
            self._update(now_ns)
        except Exception as exc:  # noqa: BLE001 - whatever broke, the loop must live
            self._terminate_all(exc)

    def _terminate_all(self, exc: Exception) -> None:
        log.error("%s: action server failed while executing action callback", self.action_name,
                  exc_info=exc)
        msg = f'Action server failed while executing action callback: "{type(exc).__name__}: {exc}"'
        pending, current = self._pending, self.current
        self._pending = self.current = None
        for handle in (pending, current):
            if handle is not None and handle.is_active:
                handle.result = Result(self.unknown_error_code, msg)
                handle.status = GoalStatus.STATUS_ABORTED
        if current is None:
            return
        try:
            self.on_cancel(current)  # stop the robot, halt the tree, cancel a leg
            self.on_end(current)
        except Exception:  # noqa: BLE001 - already failing; the goal has ended either way
            log.exception("%s: cleanup after the failure failed too", self.action_name)

    @property
    def unknown_error_code(self) -> int:
        """The action's UNKNOWN error code (nav2_msgs), given when the server itself fails."""
        return int(UNKNOWN_ERROR_CODES.get(self.action_name, 0))

    def _update(self, now_ns: int) -> None:
        if self._pending is not None:
            handle, self._pending = self._pending, None
            if handle.cancel_requested:
                # As nav2_util's SimpleActionServer: cancelling the goal that was to preempt
                # the running one is a cancel request for the server, so both end.
                self._finish(handle, Result(), GoalStatus.STATUS_CANCELED)
                if self.current is not None and self.current.is_active:
                    self.current.cancel()
            else:
                self._activate(handle, now_ns)
        handle = self.current
        if handle is None:
            return
        if handle.cancel_requested:
            self.on_cancel(handle)
            self._finish(handle, Result(), GoalStatus.STATUS_CANCELED)
            return
        result = self.cycle(handle, now_ns)
        if result is not None:
            self._end(handle, result, now_ns)

    def _activate(self, handle: GoalHandle, now_ns: int) -> None:
        previous = self.current
        if previous is not None and previous.is_active:
            if self.preempt(previous, handle, now_ns):
                return  # the running goal took the new request over (e.g. a new path)
            self._finish(previous, Result(error_msg="preempted by a new goal"),
                         GoalStatus.STATUS_ABORTED)
        self.current = handle
        handle.status = GoalStatus.STATUS_EXECUTING
        handle.started_ns = now_ns
        result = self.start(handle, now_ns)
        if result is not None:
            self._end(handle, result, now_ns)

    def _end(self, handle: GoalHandle, result: Result, now_ns: int) -> None:
        if handle.started_ns is not None:
            result.total_elapsed_time = Duration.from_seconds((now_ns - handle.started_ns) * 1e-9)
        status = GoalStatus.STATUS_SUCCEEDED if result.error_code == 0 else GoalStatus.STATUS_ABORTED
        self._finish(handle, result, status)

    def _finish(self, handle: GoalHandle, result: Result, status: GoalStatus) -> None:
        handle.result = result
        handle.status = status
        if self.current is handle:
            self.current = None
            self.on_end(handle)

    def preempt(self, running: GoalHandle, new: GoalHandle, now_ns: int) -> bool:
        """A new goal arrived while ``running`` runs. Return True if ``running`` absorbed it."""
        return False

    def start(self, handle: GoalHandle, now_ns: int) -> Result | None:
        return None

    def cycle(self, handle: GoalHandle, now_ns: int) -> Result | None:  # pragma: no cover
        raise NotImplementedError

    def on_cancel(self, handle: GoalHandle) -> None:
        """Clean up a cancelled goal (e.g. stop the robot)."""

    def on_end(self, handle: GoalHandle) -> None:
        """Called when the current goal ends in any way."""

    @property
    def is_busy(self) -> bool:
        return self.current is not None or self._pending is not None

    @property
    def idle(self) -> bool:
        """No goal pending or running: the loop need not call ``update``."""
        return self.current is None and self._pending is None


class TaskResult(enum.IntEnum):
    """nav2_simple_commander's TaskResult."""

    __str__ = enum.Enum.__str__  # print "TaskResult.SUCCEEDED", not "1"

    UNKNOWN = 0
    SUCCEEDED = 1
    CANCELED = 2
    FAILED = 3

    @classmethod
    def of(cls, handle: "GoalHandle | None") -> "TaskResult":
        if handle is None or handle.is_active:
            return cls.UNKNOWN
        return {GoalStatus.STATUS_SUCCEEDED: cls.SUCCEEDED,
                GoalStatus.STATUS_CANCELED: cls.CANCELED}.get(handle.status, cls.FAILED)


# --- nav2_msgs action goals ------------------------------------------------------------------


@dataclass
class ComputePathToPoseGoal:
    goal: PoseStamped
    start: PoseStamped = field(default_factory=PoseStamped)
    planner_id: str = ""
    use_start: bool = False


@dataclass
class ComputePathThroughPosesGoal:
    goals: list[PoseStamped]
    start: PoseStamped = field(default_factory=PoseStamped)
    planner_id: str = ""
    use_start: bool = False


@dataclass
class FollowPathGoal:
    path: Path
    controller_id: str = ""
    goal_checker_id: str = ""
    progress_checker_id: str = ""


@dataclass
class SpinGoal:
    target_yaw: float
    time_allowance: Duration = field(default_factory=lambda: Duration(10))
    disable_collision_checks: bool = False


@dataclass
class DriveOnHeadingGoal:
    """Also the BackUp goal (same fields)."""

    target: Point
    speed: float
    time_allowance: Duration = field(default_factory=lambda: Duration(10))
    disable_collision_checks: bool = False


@dataclass
class WaitGoal:
    time: Duration


# Error codes (nav2_msgs/action/*.action, Nav2 main).
class ComputePathToPoseError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 200
    INVALID_PLANNER = 201
    TF_ERROR = 202
    START_OUTSIDE_MAP = 203
    GOAL_OUTSIDE_MAP = 204
    START_OCCUPIED = 205
    GOAL_OCCUPIED = 206
    TIMEOUT = 207
    NO_VALID_PATH = 208


class ComputePathThroughPosesError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 300
    INVALID_PLANNER = 301
    TF_ERROR = 302
    START_OUTSIDE_MAP = 303
    GOAL_OUTSIDE_MAP = 304
    START_OCCUPIED = 305
    GOAL_OCCUPIED = 306
    TIMEOUT = 307
    NO_VALID_PATH = 308
    NO_VIAPOINTS_GIVEN = 309


class FollowPathError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 100
    INVALID_CONTROLLER = 101
    TF_ERROR = 102
    INVALID_PATH = 103
    PATIENCE_EXCEEDED = 104
    FAILED_TO_MAKE_PROGRESS = 105
    NO_VALID_CONTROL = 106
    CONTROLLER_TIMED_OUT = 107


class SpinError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 700
    TIMEOUT = 701
    TF_ERROR = 702
    COLLISION_AHEAD = 703


class BackUpError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 710
    TIMEOUT = 711
    TF_ERROR = 712
    INVALID_INPUT = 713
    COLLISION_AHEAD = 714


class DriveOnHeadingError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 720
    TIMEOUT = 721
    TF_ERROR = 722
    COLLISION_AHEAD = 723
    INVALID_INPUT = 724


class WaitError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 740
    TIMEOUT = 741


class NavigateToPoseError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 9000
    FAILED_TO_LOAD_BEHAVIOR_TREE = 9001
    TF_ERROR = 9002
    TIMEOUT = 9003


class NavigateThroughPosesError(enum.IntEnum):
    NONE = 0
    UNKNOWN = 9100
    FAILED_TO_LOAD_BEHAVIOR_TREE = 9101
    TF_ERROR = 9102
    TIMEOUT = 9103


# The UNKNOWN code of each Nav2 action, by its default action name.
UNKNOWN_ERROR_CODES = {
    "compute_path_to_pose": ComputePathToPoseError.UNKNOWN,
    "compute_path_through_poses": ComputePathThroughPosesError.UNKNOWN,
    "follow_path": FollowPathError.UNKNOWN,
    "smooth_path": 500,
    "spin": SpinError.UNKNOWN,
    "backup": BackUpError.UNKNOWN,
    "drive_on_heading": DriveOnHeadingError.UNKNOWN,
    "wait": WaitError.UNKNOWN,
    "follow_waypoints": 600,
    "navigate_to_pose": NavigateToPoseError.UNKNOWN,
    "navigate_through_poses": NavigateThroughPosesError.UNKNOWN,
}
