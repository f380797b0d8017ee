"""bt_navigator: NavigateToPose and NavigateThroughPoses run as behavior trees, plus free runs.

As Nav2's bt_navigator, each navigator is an action server that, on a goal, loads its tree
(the goal's ``behavior_tree`` or the default), seeds the blackboard (``node``,
``server_timeout``, ``bt_loop_duration``, ``wait_for_service_timeout``, ``goal`` or ``goals``,
``number_recoveries``), and ticks the tree every ``bt_loop_duration`` until it returns. A new goal
for the same tree preempts: the blackboard goal is replaced and the tree carries on (its
GoalUpdated conditions fire); a goal asking for another tree is rejected while one runs. The
result on FAILURE carries the lowest non-zero ``<prefix>_error_code`` found on the blackboard.

Beside the navigators, :class:`TreeRunner` ticks a tree with no goal (teaching trees). Both
share one :class:`BehaviorTreeFactory` with every node navlab provides.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any, Callable

import numpy as np

from core import paths
from core.bt import BehaviorTreeFactory, Blackboard, BTError, NodeStatus
from core.bt.errors import BTRuntimeError
from core.bt.xml_doc import read_tree_text
from core.bt.monitor import StatusChangeLog
from core.bt.tree import Tree
from core.component import Component
from core.messages import Duration, Goals, Header, Path, PoseStamped
from core.nav.actions import (ActionServer, GoalHandle, GoalStatus, NavigateThroughPosesError,
                              NavigateToPoseError, Result)
from core.nav.bt_actions import register_nav2_action_nodes
from core.nav.bt_context import NavContext
from core.nav.waypoint_follower import WaypointFollower
from core.tf import TransformException

DEFAULT_NAV_TO_POSE_TREE = paths.TREES / "navigate_w_replanning_and_recovery.xml"
DEFAULT_NAV_THROUGH_POSES_TREE = paths.TREES / "navigate_through_poses_w_replanning_and_recovery.xml"
# Nav2 main's bt_navigator error_code_name_prefixes.
FEEDBACK_EVERY = 10  # BT ticks between feedback updates (10 Hz at Nav2's 10 ms loop)
ERROR_CODE_PREFIXES = ("assisted_teleop", "backup", "compute_path", "dock_robot", "drive_on_heading",
                       "follow_path", "nav_thru_poses", "nav_to_pose", "route", "spin",
                       "undock_robot", "wait")


def make_factory(clock: Callable[[], int], robot: Any = None, nav2_distro: str = "main") -> BehaviorTreeFactory:
    """A factory with the BT.CPP built-ins, Nav2's node library and navlab's teaching nodes."""
    factory = BehaviorTreeFactory(clock=clock, nav2_distro=nav2_distro)
    register_nav2_action_nodes(factory)
    try:
        from core.nav.bt_utility_nodes import register_nav2_support_nodes
    except ImportError:  # pragma: no cover - while the support library is not installed
        pass
    else:
        register_nav2_support_nodes(factory)
    if robot is not None:
        from core.bt.robot_nodes import register_robot_nodes
        register_robot_nodes(factory, robot)
    return factory


@dataclass
class LoadedTree:
    """A tree with its source, ready to tick."""

    tree: Tree
    xml: str
    source: str
    log: StatusChangeLog
    error: str = ""  # the last tick-time error (a node raised), shown by viewers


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


def path_length_from(path: Path, x: float, y: float) -> float:
    """Length of ``path`` from its pose nearest (x, y) to its end."""
    return PathLength()(path, x, y)


class TreeHost:
    """Loads trees from XML with the shared factory and seeds Nav2's blackboard keys."""

    def __init__(self, factory: BehaviorTreeFactory, context: NavContext | None,
                 params: dict[str, Any]) -> None:
        self.factory = factory
        self.context = context
        self.params = params

    def load(self, xml: str, source: str) -> LoadedTree:
        """Parse and build in full (raises BTError with every diagnostic; nothing half-built)."""
        base_dir = FilePath(source).parent if source and not source.startswith("<") else paths.TREES
        blackboard = Blackboard.create()
        self.seed(blackboard)
        tree = self.factory.create_tree_from_text(xml, blackboard=blackboard, file_name=source,
                                                  base_dir=base_dir)
        return LoadedTree(tree, xml, source, StatusChangeLog(tree))

    def load_file(self, path: str | FilePath) -> LoadedTree:
        """``load`` from a file: unreadable, non-UTF-8 or oversized files raise BTError."""
        path = FilePath(path)
        return self.load(read_tree_text(path), str(path))

    def seed(self, bb: Blackboard) -> None:
        p = self.params
        if self.context is not None:
            bb.set("node", self.context)
        bb.set("server_timeout", float(p.get("default_server_timeout", 20)))
        bb.set("bt_loop_duration", float(p.get("bt_loop_duration", 10)))
        bb.set("wait_for_service_timeout", float(p.get("wait_for_service_timeout", 1000)))
        bb.set("number_recoveries", 0)


class _Navigator(ActionServer):
    """Shared NavigateToPose / NavigateThroughPoses logic."""

    goal_key = "goal"
    errors: Any = NavigateToPoseError

    def __init__(self, host: TreeHost, default_tree: FilePath, rate_hz: float) -> None:
        super().__init__()
        self.host = host
        self.rate_hz = rate_hz
        self.default_tree_file = default_tree
        self.default_tree: LoadedTree | None = None
        self.loaded: LoadedTree | None = None
        self._tree_name = ""
        self._ticks = 0
        self._remaining = PathLength()

    # --- trees ---------------------------------------------------------------------------------
    def tree_for(self, behavior_tree: str) -> LoadedTree:
        if behavior_tree:
            if behavior_tree.lstrip().startswith("<"):
                return self.host.load(behavior_tree, "<goal>")
            return self.host.load_file(behavior_tree)
        if self.default_tree is None:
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
        best: tuple[int, str] | None = None
        for prefix in ERROR_CODE_PREFIXES:
            code = bb.get(f"{prefix}_error_code", None) if bb.contains(f"{prefix}_error_code") else None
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
        path = bb.get("path", None) if bb.contains("path") else None
        if isinstance(path, Path) and path.poses:
            fb.distance_remaining = self._remaining(path, pose.pose.position.x, pose.pose.position.y)
            speed, _ = ctx.robot_speed()
            if speed > 0.01:
                fb.estimated_time_remaining = Duration.from_seconds(fb.distance_remaining / speed)

    def set_goal(self, bb: Blackboard, goal: Any) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class NavigateToPose(_Navigator):
    action_name = "navigate_to_pose"
    name = "bt_navigator/navigate_to_pose"

    def set_goal(self, bb: Blackboard, goal: NavigateToPoseGoal) -> None:
        ctx = self.host.context
        bb.set("number_recoveries", 0)
        bb.set("goal", ctx.transform_pose(goal.pose, ctx.global_frame))


class NavigateThroughPoses(_Navigator):
    action_name = "navigate_through_poses"
    name = "bt_navigator/navigate_through_poses"
    goal_key = "goals"
    errors = NavigateThroughPosesError

    def set_goal(self, bb: Blackboard, goal: NavigateThroughPosesGoal) -> None:
        ctx = self.host.context
        bb.set("number_recoveries", 0)
        poses = [ctx.transform_pose(p, ctx.global_frame) for p in goal.poses]
        bb.set("goals", Goals(header=Header(frame_id=ctx.global_frame), goals=poses))

    def update_feedback(self, handle: GoalHandle, now_ns: int) -> None:
        super().update_feedback(handle, now_ns)
        bb = self.loaded.tree.root_blackboard()
        goals = bb.get("goals", None) if bb.contains("goals") else None
        if isinstance(goals, Goals):
            handle.feedback.number_of_poses_remaining = len(goals.goals)


class TreeRunner(Component):
    """Ticks a loaded tree with no navigation goal until it returns (teaching trees)."""

    name = "bt_runner"

    def __init__(self, rate_hz: float = 100.0) -> None:
        self.rate_hz = rate_hz
        self.loaded: LoadedTree | None = None
        self.running = False
        self.last_status = NodeStatus.IDLE

    def start(self, loaded: LoadedTree) -> None:
        if self.loaded is not None and self.loaded is not loaded:
            self.loaded.tree.halt_tree()
        self.loaded = loaded
        loaded.tree.halt_tree()
        loaded.error = ""
        self.running = True

    def halt(self) -> None:
        if self.loaded is not None:
            self.loaded.tree.halt_tree()
        self.running = False

    @property
    def idle(self) -> bool:
        return not self.running

    def tick(self) -> NodeStatus:
        try:
            status = self.loaded.tree.tick_once()
        except BTRuntimeError as exc:  # stop this tree, keep the error for the viewer
            self.loaded.tree.halt_tree()
            self.loaded.error = str(exc)
            status = NodeStatus.FAILURE
        self.last_status = status
        if status is not NodeStatus.RUNNING:
            self.running = False
        return status

    def update(self, now_ns: int) -> None:
        if self.running and self.loaded is not None:
            self.tick()


class BtNavigator:
    """The navigators and the free-running tree, over one factory and one NavContext."""

    name = "bt_navigator"

    def __init__(self, context: NavContext | None, params: dict[str, Any], robot: Any = None,
                 clock: Callable[[], int] | None = None) -> None:
        """``context`` is None when navigation is off: only free-running trees work then."""
        self.context = context
        self.params = params
        self.factory = make_factory(context.clock if context is not None else clock, robot)
        self.host = TreeHost(self.factory, context, params)
        rate = 1000.0 / float(params.get("bt_loop_duration", 10))
        to_pose = params.get("default_nav_to_pose_bt_xml") or DEFAULT_NAV_TO_POSE_TREE
        through = params.get("default_nav_through_poses_bt_xml") or DEFAULT_NAV_THROUGH_POSES_TREE
        self.navigate_to_pose = NavigateToPose(self.host, FilePath(to_pose), rate)
        self.navigate_through_poses = NavigateThroughPoses(self.host, FilePath(through), rate)
        if context is not None:  # as Nav2's bt_navigator loads its default tree at configure
            self.navigate_to_pose.default_tree = self.host.load_file(self.navigate_to_pose.default_tree_file)
        self.runner = TreeRunner(rate)
        self.waypoint_follower = WaypointFollower(self.navigate_to_pose)

    def components(self) -> list:
        return [self.navigate_to_pose, self.navigate_through_poses, self.runner,
                self.waypoint_follower]

    def active_navigator(self) -> _Navigator | None:
        for nav in (self.navigate_to_pose, self.navigate_through_poses):
            if nav.current is not None:
                return nav
        return None

    def shown_tree(self) -> LoadedTree | None:
        """The tree a viewer should show: the navigating one, else the free-run one, else the
        default NavigateToPose tree."""
        nav = self.active_navigator()
        if nav is not None and nav.loaded is not None:
            return nav.loaded
        if self.runner.loaded is not None:
            return self.runner.loaded
        return self.navigate_to_pose.default_tree
