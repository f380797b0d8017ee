"""bt_navigator (nav2_bt_navigator): NavigateToPose and NavigateThroughPoses run as behavior
trees, plus free runs.

The node's factory holds BehaviorTree.CPP's built-ins, Nav2's node libraries loaded the way
``plugin_lib_names`` loads them (core.nav.behavior_tree), and navlab's teaching leaves. The
navigators are in core.nav.navigators; :meth:`BtNavigator.navigator_for` says which one a tree
belongs to, from the blackboard keys its ports read; :class:`TreeRunner` ticks a tree that
belongs to neither (teaching trees). The node's parameters are ``BtNavigator.parameters``
(``/bt_navigator``, see core.nav.bt_navigator_params), live where that makes sense:
``bt_loop_duration`` changes the tick rate at the next tick; a new default tree file is loaded
and checked at once and runs from the next goal on (the running task keeps its tree).
"""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any, Callable, Mapping

from core import paths
from core.bt import BTError, NodeStatus
from core.bt.errors import BTRuntimeError
from core.bt.tree import Tree
from core.component import Component
from core.io.params import ParameterSet
from core.nav.behavior_tree.behavior_tree_engine import make_factory
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.teaching import RobotInterface
from core.nav.bt_action_server import (NS_PER_MS, SCHEDULED_RATE_HZ, LoadedTree, LoopTimer,
                                       TreeHost)
from core.nav.bt_navigator_params import DEFAULT_NAVIGATORS, BtNavigatorParams
from core.nav.navigators import (NAVIGATORS, NavigateFeedback, NavigateThroughPoses,
                                 NavigateThroughPosesGoal, NavigateToPose, NavigateToPoseGoal,
                                 Navigator)
from core.nav.node_utils import (NodeParameterGroups, declare_common, finish, load_plugin,
                                 parameter_set)
from core.nav.waypoint_follower import WaypointFollower
from core.parameters import NodeParameters, ParameterError, SetParametersResult
from core.validate import CommandError

DEFAULT_NAV_TO_POSE_TREE = paths.TREES / "navigate_w_replanning_and_recovery.xml"
DEFAULT_NAV_THROUGH_POSES_TREE = paths.TREES / "navigate_through_poses_w_replanning_and_recovery.xml"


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
        block = jazzy_error_code_names(parameter_set(params, self.parameters.node_name, where),
                                       self.warnings)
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
        self.navigate_through_poses = NavigateThroughPoses(
            self.host, DEFAULT_NAV_THROUGH_POSES_TREE, self._timer(), self._error_prefixes)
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
                raise ParameterError(f"{block.where('navigators')}: node '/bt_navigator': "
                                     f"parameter 'navigators': '{taken[cls]}' and '{nid}' are both "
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

    def _default_trees(self, p: BtNavigatorParams) -> list[tuple[Navigator, str, FilePath]]:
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

    def navigator_for(self, tree: Tree) -> Navigator | None:
        """The navigator a tree belongs to, from the root-blackboard keys its ports read: the
        NavigateThroughPoses goals key (``goals``, e.g. ComputePathThroughPoses' ``goals``
        port), else the NavigateToPose goal key (``goal``); None for a tree that reads neither
        (a teaching tree, run on its own)."""
        keys = tree.root_keys_read()
        for nav in (self.navigate_through_poses, self.navigate_to_pose):
            if nav.goal_key in keys:
                return nav
        return None

    def install(self, loaded: LoadedTree) -> Navigator | None:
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

    def active_navigator(self) -> Navigator | None:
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


JAZZY_ERROR_CODE_NAMES = "error_code_names"


def jazzy_error_code_names(block: ParameterSet, warnings: list[str]) -> ParameterSet:
    """Nav2 Jazzy's ``error_code_names`` (full keys, ``compute_path_error_code``), which Nav2
    main refuses, read as main's ``error_code_name_prefixes`` (unless the file also sets those),
    with a warning; the node does not declare it, so a dump is one Nav2 main accepts."""
    name = JAZZY_ERROR_CODE_NAMES
    if name not in block:
        return block
    names, where = block[name], block.where(name)
    suffix = "_error_code"
    if (not isinstance(names, list) or not all(isinstance(n, str) and n.endswith(suffix)
                                               and n != suffix for n in names)):
        raise ParameterError(f"{where}: node '/bt_navigator': parameter '{name}': expected a list "
                             f"of blackboard keys ending in '{suffix}' (Nav2 Jazzy's form), "
                             f"got {names!r}")
    values, lines = dict(block.values), dict(block.lines)
    values.pop(name)
    line = lines.pop(name, None)
    prefixes = "error_code_name_prefixes"
    if prefixes in values:
        warnings.append(f"{where}: '{name}' is Nav2 Jazzy's parameter (Nav2 main refuses it); "
                        f"'{prefixes}' is set too and is used; ignored")
    else:
        values[prefixes] = [n[:-len(suffix)] for n in names]
        if line is not None:
            lines[prefixes] = line
        warnings.append(f"{where}: '{name}' is Nav2 Jazzy's parameter (Nav2 main refuses it); "
                        f"read as {prefixes}: {values[prefixes]}")
    return ParameterSet(block.node, values, lines, block.source)


def _check_params(p: BtNavigatorParams) -> tuple[str, str] | None:
    """bt_navigator's own validation of its values (file or live set)."""
    for name in ("global_frame", "robot_base_frame", "odom_topic"):
        if not getattr(p, name).strip():
            return name, "expected a non-empty name"
    if any(not n.strip() for n in p.error_code_name_prefixes):
        return "error_code_name_prefixes", "expected non-empty prefixes"
    if not p.navigators:
        return "navigators", "expected at least one navigator id"
    return None



__all__ = ["BtNavigator", "LoadedTree", "NavigateFeedback", "NavigateThroughPoses",
           "NavigateThroughPosesGoal", "NavigateToPose", "NavigateToPoseGoal", "TreeRunner",
           "make_factory"]
