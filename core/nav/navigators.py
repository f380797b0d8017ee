"""The two navigators of nav2_bt_navigator (navigators/navigate_to_pose.cpp,
navigate_through_poses.cpp): action servers that run a behavior tree per goal.

On a goal, a navigator loads its tree (the goal's ``behavior_tree`` or its default), seeds the
blackboard (``node``, ``server_timeout``, ``bt_loop_duration``, ``wait_for_service_timeout``,
the goal under ``goal_blackboard_id`` / ``goals_blackboard_id``, ``number_recoveries``), and
ticks the tree every ``bt_loop_duration`` until it returns. A new goal for the same tree
preempts: the blackboard goal is replaced and the tree carries on (its GoalUpdated conditions
fire); a goal asking for another tree is rejected while one runs. The result on FAILURE carries
the lowest non-zero ``<prefix>_error_code`` found on the blackboard
(``error_code_name_prefixes``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any, Callable

import numpy as np

from core.bt import Blackboard, BTError, NodeStatus
from core.bt.errors import BTRuntimeError
from core.messages import Duration, Goals, Header, Path, PoseStamped
from core.nav.actions import (ActionServer, GoalHandle, GoalStatus, NavigateThroughPosesError,
                              NavigateToPoseError, Result)
from core.nav.bt_action_server import SCHEDULED_RATE_HZ, LoadedTree, LoopTimer, TreeHost
from core.nav.bt_navigator_params import (NAVIGATE_THROUGH_POSES_TYPE, NAVIGATE_TO_POSE_TYPE,
                                          NavigateThroughPosesParams, NavigateToPoseParams)
from core.plugins import ClassLoader
from core.tf import TransformException

FEEDBACK_EVERY = 10  # BT ticks between feedback updates (10 Hz at Nav2's 10 ms loop)


@dataclass
class NavigateFeedback:
    """nav2_msgs NavigateToPose / NavigateThroughPoses feedback."""

    current_pose: PoseStamped = field(default_factory=PoseStamped)
    navigation_time: Duration = field(default_factory=Duration)
    estimated_time_remaining: Duration = field(default_factory=Duration)
    number_of_recoveries: int = 0
    distance_remaining: float = 0.0
    number_of_poses_remaining: int = 0


@dataclass
class NavigateToPoseGoal:
    pose: PoseStamped
    behavior_tree: str = ""


@dataclass
class NavigateThroughPosesGoal:
    poses: list[PoseStamped]
    behavior_tree: str = ""


class PathLength:
    """Length of a path from the pose nearest a point to its end, cached per path object
    (the feedback asks every BT tick; the path changes about once a second)."""

    def __init__(self) -> None:
        self._path: Path | None = None
        self._pts = np.zeros((0, 2))
        self._suffix = np.zeros(0)

    def __call__(self, path: Path, x: float, y: float) -> float:
        if path is not self._path:
            self._path = path
            self._pts = np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses],
                                 dtype=float).reshape(-1, 2)
            steps = np.hypot(*np.diff(self._pts, axis=0).T) if len(self._pts) > 1 else np.zeros(0)
            self._suffix = np.concatenate([np.cumsum(steps[::-1])[::-1], [0.0]])
        if len(self._pts) == 0:
            return 0.0
        d = np.hypot(self._pts[:, 0] - x, self._pts[:, 1] - y)
        i = int(np.argmin(d))
        return float(d[i] + self._suffix[i])


class Navigator(ActionServer):
    """Shared NavigateToPose / NavigateThroughPoses logic."""

    errors: Any = NavigateToPoseError
    Params: type = NavigateToPoseParams

    def __init__(self, host: TreeHost, default_tree: FilePath, timer: LoopTimer,
                 error_prefixes: Callable[[], list[str]]) -> None:
        super().__init__()
        self.host = host
        self.rate_hz = SCHEDULED_RATE_HZ
        self.timer = timer
        self.error_prefixes = error_prefixes
        self.params = self.Params()
        self.enabled = True  # False when bt_navigator's ``navigators`` leaves it out
        self.always_reload = False
        self.default_tree_file = default_tree
        self.default_tree: LoadedTree | None = None
        self.loaded: LoadedTree | None = None
        self._tree_name = ""
        self._ticks = 0
        self._remaining = PathLength()

    @property
    def goal_key(self) -> str:
        """The blackboard key this navigator writes its goal to."""
        raise NotImplementedError

    def update(self, now_ns: int) -> None:
        if self.timer.due(now_ns):
            super().update(now_ns)

    # --- trees ---------------------------------------------------------------------------------
    def tree_for(self, behavior_tree: str) -> LoadedTree:
        if behavior_tree:
            if behavior_tree.lstrip().startswith("<"):
                return self.host.load(behavior_tree, "<goal>")
            return self.host.load_file(behavior_tree)
        if self.default_tree is None or self.always_reload:
            self.default_tree = self.host.load_file(self.default_tree_file)
        return self.default_tree

    def replace_tree(self, loaded: LoadedTree) -> None:
        """Live swap: the new tree becomes the default and, mid-task, takes over between ticks
        with the task's goal and recovery count."""
        self.default_tree = loaded
        if self.current is not None and self.loaded is not None and self.loaded is not loaded:
            old = self.loaded
            old.tree.halt_tree()
            bb_old, bb_new = old.tree.root_blackboard(), loaded.tree.root_blackboard()
            for key in (self.goal_key, "number_recoveries"):
                if bb_old.contains(key):
                    bb_new.set(key, bb_old.get(key))
            self.loaded = loaded

    # --- the action ----------------------------------------------------------------------------
    def start(self, handle: GoalHandle, now_ns: int) -> Result | None:
        if not self.enabled:
            return Result(self.errors.UNKNOWN, f"bt_navigator: the navigator '{self.action_name}'"
                                               f" is not in the parameter 'navigators'")
        try:
            loaded = self.tree_for(handle.goal.behavior_tree)
        except BTError as exc:
            return Result(self.errors.FAILED_TO_LOAD_BEHAVIOR_TREE, f"Error loading XML file: {exc}")
        loaded.tree.halt_tree()
        loaded.error = ""
        self.loaded = loaded
        self._tree_name = handle.goal.behavior_tree
        bb = loaded.tree.root_blackboard()
        self.host.seed(bb)
        try:
            self.set_goal(bb, handle.goal)
        except TransformException as exc:
            return Result(self.errors.TF_ERROR, str(exc))
        handle.feedback = NavigateFeedback()
        return None

    def preempt(self, running: GoalHandle, new: GoalHandle, now_ns: int) -> bool:
        if new.goal.behavior_tree not in ("", self._tree_name):
            self._finish(new, Result(self.errors.UNKNOWN,
                                     "a preemption asking for a different behavior tree is rejected "
                                     "while navigating"), GoalStatus.STATUS_ABORTED)
            return True
        self._finish(running, Result(error_msg="preempted by a new goal"), GoalStatus.STATUS_ABORTED)
        self.current = new
        new.status = GoalStatus.STATUS_EXECUTING
        new.started_ns = running.started_ns
        new.feedback = running.feedback
        try:
            self.set_goal(self.loaded.tree.root_blackboard(), new.goal)
        except TransformException as exc:
            self._end(new, Result(self.errors.TF_ERROR, str(exc)), now_ns)
        return True

    def cycle(self, handle: GoalHandle, now_ns: int) -> Result | None:
        tree = self.loaded.tree
        try:
            status = tree.tick_once()
        except BTRuntimeError as exc:  # a node failed at tick time: the task fails, the loop lives
            tree.halt_tree()
            self.loaded.error = str(exc)
            return Result(self.errors.UNKNOWN, f"behavior tree error: {exc}")
        if status is NodeStatus.RUNNING:
            self._ticks += 1
            if self._ticks % FEEDBACK_EVERY == 1:
                self.update_feedback(handle, now_ns)
            return None
        self.update_feedback(handle, now_ns)
        tree.halt_tree()
        if status is NodeStatus.SUCCESS:
            return Result()
        return self.failure_result(tree.root_blackboard())

    def on_cancel(self, handle: GoalHandle) -> None:
        if self.loaded is not None:
            self.loaded.tree.halt_tree()

    def failure_result(self, bb: Blackboard) -> Result:
        """The lowest non-zero ``<prefix>_error_code`` on the blackboard, with its message."""
        best: tuple[int, str] | None = None
        for prefix in self.error_prefixes():
            key = f"{prefix}_error_code"
            code = bb.get(key, None) if bb.contains(key) else None
            if isinstance(code, (int, float)) and code and (best is None or code < best[0]):
                msg = bb.get(f"{prefix}_error_msg", "") if bb.contains(f"{prefix}_error_msg") else ""
                best = (int(code), str(msg or f"{prefix} failed with error code {int(code)}"))
        if best is None:
            return Result(self.errors.UNKNOWN, "the behavior tree returned FAILURE")
        return Result(best[0], best[1])

    def update_feedback(self, handle: GoalHandle, now_ns: int) -> None:
        fb: NavigateFeedback = handle.feedback
        ctx = self.host.context
        bb = self.loaded.tree.root_blackboard()
        fb.navigation_time = Duration.from_seconds((now_ns - handle.started_ns) * 1e-9)
        fb.number_of_recoveries = int(bb.get("number_recoveries", 0) or 0)
        pose = ctx.try_robot_pose()
        if pose is None:
            return
        fb.current_pose = pose
        key = self.params.path_blackboard_id
        path = bb.get(key, None) if bb.contains(key) else None
        if isinstance(path, Path) and path.poses:
            fb.distance_remaining = self._remaining(path, pose.pose.position.x, pose.pose.position.y)
            speed, _ = ctx.robot_speed()
            if speed > 0.01:
                fb.estimated_time_remaining = Duration.from_seconds(fb.distance_remaining / speed)

    def set_goal(self, bb: Blackboard, goal: Any) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class NavigateToPose(Navigator):
    """nav2_bt_navigator::NavigateToPoseNavigator."""

    action_name = "navigate_to_pose"
    name = "bt_navigator/navigate_to_pose"
    Params = NavigateToPoseParams

    @property
    def goal_key(self) -> str:
        return self.params.goal_blackboard_id

    def set_goal(self, bb: Blackboard, goal: NavigateToPoseGoal) -> None:
        ctx = self.host.context
        bb.set("number_recoveries", 0)
        bb.set(self.goal_key, ctx.transform_pose(goal.pose, ctx.global_frame))


class NavigateThroughPoses(Navigator):
    """nav2_bt_navigator::NavigateThroughPosesNavigator."""

    action_name = "navigate_through_poses"
    name = "bt_navigator/navigate_through_poses"
    errors = NavigateThroughPosesError
    Params = NavigateThroughPosesParams

    @property
    def goal_key(self) -> str:
        return self.params.goals_blackboard_id

    def set_goal(self, bb: Blackboard, goal: NavigateThroughPosesGoal) -> None:
        ctx = self.host.context
        bb.set("number_recoveries", 0)
        poses = [ctx.transform_pose(p, ctx.global_frame) for p in goal.poses]
        bb.set(self.goal_key, Goals(header=Header(frame_id=ctx.global_frame), goals=poses))

    def update_feedback(self, handle: GoalHandle, now_ns: int) -> None:
        super().update_feedback(handle, now_ns)
        bb = self.loaded.tree.root_blackboard()
        goals = bb.get(self.goal_key, None) if bb.contains(self.goal_key) else None
        if isinstance(goals, Goals):
            handle.feedback.number_of_poses_remaining = len(goals.goals)



#: Navigator plugin types (nav2_core::NavigatorBase), as bt_navigator's ``<id>.plugin`` names them.
NAVIGATORS: ClassLoader[type] = ClassLoader("nav2_core::NavigatorBase", "navigator")
NAVIGATORS.register(NAVIGATE_TO_POSE_TYPE, NavigateToPose)
NAVIGATORS.register(NAVIGATE_THROUGH_POSES_TYPE, NavigateThroughPoses)
