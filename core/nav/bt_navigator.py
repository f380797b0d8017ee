"""bt_navigator: NavigateToPose and NavigateThroughPoses run as behavior trees, plus free runs.

As Nav2's bt_navigator, each navigator is an action server that, on a goal, loads its tree
(the goal's ``behavior_tree`` or the default), seeds the blackboard (``node``,
``server_timeout``, ``bt_loop_duration``, ``wait_for_service_timeout``, the goal under
``goal_blackboard_id`` / ``goals_blackboard_id``, ``number_recoveries``), and ticks the tree
every ``bt_loop_duration`` ms until it returns. A new goal for the same tree preempts: the
blackboard goal is replaced and the tree carries on (its GoalUpdated conditions fire); a goal
asking for another tree is rejected while one runs. The result on FAILURE carries the lowest
non-zero ``<prefix>_error_code`` found on the blackboard (``error_code_name_prefixes``).

The node's factory holds BehaviorTree.CPP's built-ins, Nav2's node libraries loaded the way
``plugin_lib_names`` loads them (core.nav.behavior_tree), and navlab's teaching leaves.
:meth:`BtNavigator.navigator_for` says which navigator a tree belongs to, from the blackboard
keys its ports read; :class:`TreeRunner` ticks a tree that belongs to neither (teaching trees).
The node's parameters are ``BtNavigator.parameters`` (``/bt_navigator``, see
core.nav.bt_navigator_params), live where that makes sense.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any, Callable, Mapping

import numpy as np

from core import paths
from core.bt import BehaviorTreeFactory, Blackboard, BTError, NodeStatus
from core.bt.errors import BTRuntimeError
from core.bt.monitor import StatusChangeLog
from core.bt.tree import Tree
from core.bt.xml_doc import read_tree_text
from core.component import Component
from core.io.params import ParameterSet
from core.messages import Duration, Goals, Header, Path, PoseStamped
from core.nav.actions import (ActionServer, GoalHandle, GoalStatus, NavigateThroughPosesError,
                              NavigateToPoseError, Result)
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugin_libraries import load_plugin_libraries
from core.nav.behavior_tree.teaching import RobotInterface, register_teaching_nodes
from core.nav.bt_navigator_params import (DEFAULT_NAVIGATORS, NAVIGATE_THROUGH_POSES_TYPE,
                                          NAVIGATE_TO_POSE_TYPE, BtNavigatorParams,
                                          NavigateThroughPosesParams, NavigateToPoseParams)
from core.nav.node_utils import (NodeParameterGroups, declare_common, finish, load_plugin,
                                 parameter_set)
from core.nav.waypoint_follower import WaypointFollower
from core.parameters import NodeParameters, ParameterError, SetParametersResult
from core.plugins import ClassLoader
from core.tf import TransformException
from core.validate import CommandError

DEFAULT_NAV_TO_POSE_TREE = paths.TREES / "navigate_w_replanning_and_recovery.xml"
DEFAULT_NAV_THROUGH_POSES_TREE = paths.TREES / "navigate_through_poses_w_replanning_and_recovery.xml"
FEEDBACK_EVERY = 10  # BT ticks between feedback updates (10 Hz at Nav2's 10 ms loop)
#: The navigators and the free runner are called at every physics step (the scheduler cannot
#: call them more often) and tick when ``bt_loop_duration`` has elapsed, so the period can
#: change while they run.
SCHEDULED_RATE_HZ = 1000.0
NS_PER_MS = 1_000_000


def make_factory(clock: Callable[[], int], robot: RobotInterface | None = None,
                 nav2_distro: str = "main", plugin_lib_names: list[str] | tuple = (),
                 where: str = "", warnings: list[str] | None = None) -> BehaviorTreeFactory:
    """A factory with the BT.CPP built-ins, Nav2's node libraries (the built-in ones and
    ``plugin_lib_names``, whose ``file:line`` is ``where``) and, with a ``robot``, navlab's
    teaching leaves. Raises core.plugins.PluginError for an unknown library."""
    factory = BehaviorTreeFactory(clock=clock)
    loaded = load_plugin_libraries(factory, plugin_lib_names, where, nav2_distro)
    if warnings is not None:
        warnings.extend(loaded.warnings)
    if robot is not None:
        register_teaching_nodes(factory, robot)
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


class LoopTimer:
    """Nav2's BT loop rate on the simulated clock: ``due(now_ns)`` is True once per
    ``period_ns``; the period may change between calls."""

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self._next_ns: int | None = None

    def due(self, now_ns: int) -> bool:
        if self._next_ns is not None and now_ns < self._next_ns:
            return False
        self._next_ns = (now_ns if self._next_ns is None else self._next_ns) + self.period_ns
        if self._next_ns <= now_ns:  # fell behind (a period shorter than the physics step)
            self._next_ns = now_ns + self.period_ns
        return True


class TreeHost:
    """Loads trees from XML with the shared factory and seeds Nav2's blackboard keys."""

    def __init__(self, factory: BehaviorTreeFactory, context: NavContext | None,
                 params: Callable[[], BtNavigatorParams]) -> None:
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
        """Nav2's seeded keys: node, server_timeout, bt_loop_duration,
        wait_for_service_timeout, number_recoveries."""
        p = self.params()
        if self.context is not None:
            bb.set("node", self.context)
        bb.set("server_timeout", float(p.default_server_timeout))
        bb.set("bt_loop_duration", float(p.bt_loop_duration))
        bb.set("wait_for_service_timeout", float(p.wait_for_service_timeout))
        bb.set("number_recoveries", 0)


class _Navigator(ActionServer):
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


class NavigateToPose(_Navigator):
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


class NavigateThroughPoses(_Navigator):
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


class TreeRunner(Component):
    """Ticks a loaded tree with no navigation goal until it returns (teaching trees)."""

    name = "bt_runner"

    def __init__(self, timer: LoopTimer | None = None) -> None:
        self.rate_hz = SCHEDULED_RATE_HZ
        self.timer = timer if timer is not None else LoopTimer(10 * NS_PER_MS)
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
        if self.timer.due(now_ns) and self.running and self.loaded is not None:
            self.tick()


def tree_file(value: str, default: FilePath, search: list[str]) -> FilePath:
    """The tree file a ``default_*_bt_xml`` value names: ``default`` when empty; a relative
    name is looked for in navlab's trees/ and then in ``search`` (bt_search_directories)."""
    if not value:
        return default
    path = FilePath(value).expanduser()
    if path.is_absolute():
        return path
    for folder in [paths.TREES, *map(FilePath, search)]:
        if (folder / path).is_file():
            return folder / path
    return path


class BtNavigator:
    """The navigators and the free-running tree, over one factory and one NavContext.

    ``params`` is the node's file block (``parameters_for(sets, "/bt_navigator")``, or a dict);
    bad values raise ParameterError (file:line, node, parameter, expected), an unknown BT node
    library or navigator type core.plugins.PluginError. Names the node does not declare end up
    in ``warnings``."""

    name = "bt_navigator"

    def __init__(self, context: NavContext | None, params: ParameterSet | Mapping | None = None,
                 robot: RobotInterface | None = None, clock: Callable[[], int] | None = None,
                 waypoint_follower_params: ParameterSet | Mapping | None = None,
                 nav2_distro: str = "main", where: str = "bt_navigator") -> None:
        """``context`` is None when navigation is off: only free-running trees work then."""
        self.context = context
        self.parameters = NodeParameters("/bt_navigator")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.params: BtNavigatorParams = groups.declare(BtNavigatorParams, block,
                                                        check=_check_params, apply=self._apply)
        self.factory = make_factory(context.clock if context is not None else clock, robot,
                                    nav2_distro, self.params.plugin_lib_names,
                                    block.where("plugin_lib_names"), self.warnings)
        self.host = TreeHost(self.factory, context, lambda: self.params)
        self.navigate_to_pose = NavigateToPose(self.host, DEFAULT_NAV_TO_POSE_TREE,
                                               self._timer(), self._error_prefixes)
        self.navigate_through_poses = NavigateThroughPoses(self.host, DEFAULT_NAV_THROUGH_POSES_TREE,
                                                           self._timer(), self._error_prefixes)
        self._declare_navigators(groups, block)
        self.runner = TreeRunner(self._timer())
        self._pending_trees: dict[str, LoadedTree] = {}
        self.parameters.add_on_set_parameters_callback(self._check_default_trees)
        self.parameters.add_post_set_parameters_callback(self._install_default_trees)
        finish(self.parameters, block, (), self.warnings)
        self._apply(None, self.params)
        if context is not None:  # as Nav2's bt_navigator loads its default tree at configure
            nav = self.navigate_to_pose
            nav.default_tree = self.host.load_file(nav.default_tree_file)
        self.waypoint_follower = WaypointFollower(self.navigate_to_pose, waypoint_follower_params)
        self.warnings += self.waypoint_follower.warnings

    # --- parameters -----------------------------------------------------------------------------
    def _timer(self) -> LoopTimer:
        return LoopTimer(self.params.bt_loop_duration * NS_PER_MS)

    def _error_prefixes(self) -> list[str]:
        """error_code_name_prefixes, or Jazzy's error_code_names when a file sets them."""
        if self.params.error_code_names:
            return [n[:-len("_error_code")] for n in self.params.error_code_names]
        return list(self.params.error_code_name_prefixes)

    def _declare_navigators(self, groups: NodeParameterGroups, block: ParameterSet) -> None:
        """Each id of ``navigators``: its ``<id>.plugin`` type and its parameters under ``<id>.``;
        a navigator type the list leaves out refuses its goals."""
        by_type = {NavigateToPose: self.navigate_to_pose,
                   NavigateThroughPoses: self.navigate_through_poses}
        taken: dict[type, str] = {}
        for nid in self.params.navigators:
            loaded = load_plugin(self.parameters, NAVIGATORS, block, nid,
                                 DEFAULT_NAVIGATORS.get(nid, ""), "navigators", self.warnings)
            cls = loaded.factory
            if cls in taken:
                raise ParameterError(f"{block.where('navigators')}: node '/bt_navigator': parameter "
                                     f"'navigators': '{taken[cls]}' and '{nid}' are both "
                                     f"{loaded.provided}; expected one navigator of each type")
            taken[cls] = nid
            by_type[cls].params = groups.declare(cls.Params, block, prefix=f"{nid}.")
        for cls, nav in by_type.items():
            nav.enabled = cls in taken

    def _apply(self, old: BtNavigatorParams | None, new: BtNavigatorParams) -> None:
        """Hand accepted values to what uses them: the NavContext the BT nodes read, the loop
        timers, the navigators."""
        self.params = new
        ctx = self.context
        if ctx is not None:
            ctx.global_frame, ctx.robot_base_frame = new.global_frame, new.robot_base_frame
            ctx.odom_topic, ctx.transform_tolerance = new.odom_topic, new.transform_tolerance
            ctx.goal_reached_tol = new.goal_reached_tol
        for loop in (self.navigate_to_pose, self.navigate_through_poses, self.runner):
            loop.timer.period_ns = new.bt_loop_duration * NS_PER_MS
        search = list(new.bt_search_directories)
        for nav, value, default in self._default_trees(new):
            nav.always_reload = new.always_reload_bt_xml
            if old is None:
                nav.default_tree_file = tree_file(value, default, search)

    def _default_trees(self, p: BtNavigatorParams) -> list[tuple[_Navigator, str, FilePath]]:
        return [(self.navigate_to_pose, p.default_nav_to_pose_bt_xml, DEFAULT_NAV_TO_POSE_TREE),
                (self.navigate_through_poses, p.default_nav_through_poses_bt_xml,
                 DEFAULT_NAV_THROUGH_POSES_TREE)]

    def _check_default_trees(self, changes: dict[str, Any]) -> SetParametersResult:
        """On-set: a new default tree file must load and build (kept for the post-set)."""
        self._pending_trees = {}
        search = list(self.params.bt_search_directories)
        for name, default in (("default_nav_to_pose_bt_xml", DEFAULT_NAV_TO_POSE_TREE),
                              ("default_nav_through_poses_bt_xml", DEFAULT_NAV_THROUGH_POSES_TREE)):
            if name not in changes:
                continue
            path = tree_file(changes[name], default, search)
            try:
                self._pending_trees[name] = self.host.load_file(path)
            except BTError as exc:
                return SetParametersResult(False, f"parameter '{name}': the tree {path} does not "
                                                  f"load: {exc}")
        return SetParametersResult(True)

    def _install_default_trees(self, changes: dict[str, Any]) -> None:
        """Post-set: the checked trees become the defaults of the next goals."""
        navs = {"default_nav_to_pose_bt_xml": self.navigate_to_pose,
                "default_nav_through_poses_bt_xml": self.navigate_through_poses}
        for name, loaded in self._pending_trees.items():
            navs[name].default_tree_file = FilePath(loaded.source)
            navs[name].default_tree = loaded
        self._pending_trees = {}

    # --- trees -----------------------------------------------------------------------------------
    def components(self) -> list:
        return [self.navigate_to_pose, self.navigate_through_poses, self.runner,
                self.waypoint_follower]

    def navigator_for(self, tree: Tree) -> _Navigator | None:
        """The navigator a tree belongs to, from the root-blackboard keys its ports read: the
        NavigateThroughPoses goals key (``goals``, e.g. ComputePathThroughPoses' ``goals``
        port), else the NavigateToPose goal key (``goal``); None for a tree that reads neither
        (a teaching tree, run on its own)."""
        keys = tree.root_keys_read()
        for nav in (self.navigate_through_poses, self.navigate_to_pose):
            if nav.goal_key in keys:
                return nav
        return None

    def install(self, loaded: LoadedTree) -> _Navigator | None:
        """Make a loaded tree the one that runs, as its kind asks: a navigation tree becomes its
        navigator's tree (taking over a running task of that navigator between two ticks, else
        run by the next goal); a tree that belongs to no navigator runs on its own at once.
        Refuses (CommandError, nothing changed) to start a free run during a navigation task.
        Returns the navigator, or None for a free run."""
        target = self.navigator_for(loaded.tree)
        active = self.active_navigator()
        if target is None:
            if active is not None:
                raise CommandError(
                    f"load_tree: this tree reads neither '{self.navigate_to_pose.goal_key}' nor "
                    f"'{self.navigate_through_poses.goal_key}', so it runs on its own, and a "
                    f"{active.action_name} task is running; cancel the task first")
            self.runner.start(loaded)
            return None
        self.runner.halt()
        self.runner.loaded = None
        target.replace_tree(loaded)
        return target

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


def _check_params(p: BtNavigatorParams) -> tuple[str, str] | None:
    """bt_navigator's own validation of its values (file or live set)."""
    for name in ("global_frame", "robot_base_frame", "odom_topic"):
        if not getattr(p, name).strip():
            return name, "expected a non-empty name"
    bad = [n for n in p.error_code_names if not n.endswith("_error_code") or n == "_error_code"]
    if bad:
        return "error_code_names", (f"expected blackboard keys ending in '_error_code' (Jazzy's "
                                    f"form), got {bad[0]!r}")
    if any(not n.strip() for n in p.error_code_name_prefixes):
        return "error_code_name_prefixes", "expected non-empty prefixes"
    if not p.navigators:
        return "navigators", "expected at least one navigator id"
    return None
