"""Nav2's BT node libraries, loaded by name as bt_navigator's ``plugin_lib_names`` loads them.

In Nav2 each node (or family of nodes) is a shared library (``nav2_spin_action_bt_node``) whose
``BT_RegisterNodesFromPlugin`` registers its node IDs on the BehaviorTree.CPP factory.
:data:`BT_NODE_LIBRARIES` is the same map here: library name → registration function, behind
the one plugin loader (:class:`core.plugins.ClassLoader`), so an unknown library is an error
naming file, line, the name and the known ones, and a Nav2 library navlab does not implement
(AssistedTeleop, NavigateToPose as a node, the docking and following nodes, ...) is left out
with a warning.

:data:`BUILTIN_PLUGIN_LIBS` is Nav2 main's ``BT_BUILTIN_PLUGINS`` (nav2_behavior_tree's
CMakeLists.txt, a3a9704), in its order, plus Jazzy's ``nav2_is_path_valid_condition_bt_node``
(IsPathValid, which Nav2 main replaced with ValidatePath and Jazzy/Humble trees use). As in
Nav2 since Iron, they always load and ``plugin_lib_names`` adds libraries to them; a built-in
listed again (every Humble parameter file lists them) is ignored with one warning, where Nav2
main would refuse the registration twice.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterable

from core.nav.behavior_tree.conversions import register_nav2_converters
from core.nav.behavior_tree.plugins.action.append_goal_pose_to_goals import AppendGoalPoseToGoals
from core.nav.behavior_tree.plugins.action.back_up import BackUp
from core.nav.behavior_tree.plugins.action.cancel_action import CANCEL_NODES, CancelAction
from core.nav.behavior_tree.plugins.action.clear_costmap_service import (ClearCostmapAroundRobot,
                                                                          ClearCostmapExceptRegion,
                                                                          ClearEntireCostmap)
from core.nav.behavior_tree.plugins.action.compute_path_through_poses import ComputePathThroughPoses
from core.nav.behavior_tree.plugins.action.compute_path_to_pose import ComputePathToPose
from core.nav.behavior_tree.plugins.action.concatenate_paths import ConcatenatePaths
from core.nav.behavior_tree.plugins.action.drive_on_heading import DriveOnHeading
from core.nav.behavior_tree.plugins.action.follow_path import FollowPath
from core.nav.behavior_tree.plugins.action.get_current_pose import GetCurrentPose
from core.nav.behavior_tree.plugins.action.get_next_few_goals import GetNextFewGoals
from core.nav.behavior_tree.plugins.action.get_pose_from_path import GetPoseFromPath
from core.nav.behavior_tree.plugins.action.remove_passed_goals import RemovePassedGoals
from core.nav.behavior_tree.plugins.action.route_server import RouteServerNode, route_ports
from core.nav.behavior_tree.plugins.action.selectors import SELECTORS
from core.nav.behavior_tree.plugins.action.smooth_path import SmoothPath
from core.nav.behavior_tree.plugins.action.spin import Spin
from core.nav.behavior_tree.plugins.action.truncate_path import TruncatePath
from core.nav.behavior_tree.plugins.action.truncate_path_local import TruncatePathLocal
from core.nav.behavior_tree.plugins.action.validate_path import ValidatePath
from core.nav.behavior_tree.plugins.action.wait import Wait
from core.nav.behavior_tree.plugins.action.explore import Explore
from core.nav.behavior_tree.plugins.condition import (are_error_codes_present as codes,
                                                      is_battery)
from core.nav.behavior_tree.plugins.condition.are_poses_near import ArePosesNear
from core.nav.behavior_tree.plugins.condition.distance_traveled import DistanceTraveled
from core.nav.behavior_tree.plugins.condition.goal_reached import GoalReached
from core.nav.behavior_tree.plugins.condition.goal_updated import GlobalUpdatedGoal, GoalUpdated
from core.nav.behavior_tree.plugins.condition.initial_pose_received import InitialPoseReceived
from core.nav.behavior_tree.plugins.condition.is_goal_nearby import IsGoalNearby
from core.nav.behavior_tree.plugins.condition.is_path_valid import IsPathValid
from core.nav.behavior_tree.plugins.condition.is_stuck import IsStuck
from core.nav.behavior_tree.plugins.condition.is_within_path_tracking_bounds import (
    IsWithinPathTrackingBounds)
from core.nav.behavior_tree.plugins.condition.path_expiring_timer import PathExpiringTimer
from core.nav.behavior_tree.plugins.condition.time_expired import TimeExpired
from core.nav.behavior_tree.plugins.condition.transform_available import TransformAvailable
from core.nav.behavior_tree.plugins.control.pipeline_sequence import PipelineSequence
from core.nav.behavior_tree.plugins.control.recovery_node import RecoveryNode
from core.nav.behavior_tree.plugins.control.round_robin import RoundRobin
from core.nav.behavior_tree.plugins.decorator.distance_controller import DistanceController
from core.nav.behavior_tree.plugins.decorator.goal_updated_controller import GoalUpdatedController
from core.nav.behavior_tree.plugins.decorator.goal_updater import GoalUpdater
from core.nav.behavior_tree.plugins.decorator.path_longer_on_approach import PathLongerOnApproach
from core.nav.behavior_tree.plugins.decorator.rate_controller import RateController
from core.nav.behavior_tree.plugins.decorator.single_trigger import SingleTrigger
from core.nav.behavior_tree.plugins.decorator.speed_controller import SpeedController
from core.plugins import ClassLoader, PluginError

if TYPE_CHECKING:
    from core.bt.factory import BehaviorTreeFactory

#: A library's registration function: ``register(factory, distro)`` (BT_RegisterNodesFromPlugin);
#: ``distro`` is the Nav2 branch whose semantics the nodes follow ("main", "jazzy", "humble").
Registration = Callable[["BehaviorTreeFactory", str], None]

#: Marks a node class whose constructor takes the Nav2 branch (``distro=``).
DISTRO = object()


@dataclass(frozen=True)
class NodeLibrary:
    """One Nav2 BT library: the node IDs it registers and how each is built."""

    name: str
    nodes: tuple[tuple[str, type, tuple[Any, ...], dict[str, Any]], ...] = ()

    @property
    def node_ids(self) -> list[str]:
        return [node_id for node_id, *_ in self.nodes]

    def __call__(self, factory: "BehaviorTreeFactory", distro: str = "main") -> None:
        """Register the library's nodes (BT.CPP refuses an ID registered twice)."""
        for node_id, cls, args, kwargs in self.nodes:
            args = tuple(distro if a is DISTRO else a for a in args)
            factory.register_node_type(node_id, cls, *args, **kwargs)


def _node(node_id: str, cls: type, *args: Any, **kwargs: Any) -> tuple:
    return node_id, cls, args, kwargs


def _route(node_id: str) -> tuple:
    return _node(node_id, RouteServerNode, ports=route_ports(node_id))


def _cancel(node_id: str) -> tuple:
    return _node(node_id, CancelAction, CANCEL_NODES[node_id])


_LIBRARIES: dict[str, tuple[tuple, ...]] = {
    "nav2_compute_path_to_pose_action_bt_node": (_node("ComputePathToPose", ComputePathToPose),),
    "nav2_compute_path_through_poses_action_bt_node": (
        _node("ComputePathThroughPoses", ComputePathThroughPoses),),
    "nav2_controller_cancel_bt_node": (_cancel("CancelControl"),),
    "nav2_wait_cancel_bt_node": (_cancel("CancelWait"),),
    "nav2_spin_cancel_bt_node": (_cancel("CancelSpin"),),
    "nav2_back_up_cancel_bt_node": (_cancel("CancelBackUp"),),
    "nav2_assisted_teleop_cancel_bt_node": (_cancel("CancelAssistedTeleop"),),
    "nav2_drive_on_heading_cancel_bt_node": (_cancel("CancelDriveOnHeading"),),
    "nav2_smooth_path_action_bt_node": (_node("SmoothPath", SmoothPath),),
    "nav2_follow_path_action_bt_node": (_node("FollowPath", FollowPath),),
    "nav2_back_up_action_bt_node": (_node("BackUp", BackUp),),
    "nav2_drive_on_heading_bt_node": (_node("DriveOnHeading", DriveOnHeading),),
    "nav2_spin_action_bt_node": (_node("Spin", Spin),),
    "nav2_wait_action_bt_node": (_node("Wait", Wait),),
    # navlab's own: frontier exploration (core.nav.explore), loaded after Nav2's built-ins
    "navlab_explore_action_bt_node": (_node("Explore", Explore),),
    # ClearCostmapAroundPose, the fourth node of Nav2's library, is not implemented
    "nav2_clear_costmap_service_bt_node": (
        _node("ClearEntireCostmap", ClearEntireCostmap),
        _node("ClearCostmapExceptRegion", ClearCostmapExceptRegion),
        _node("ClearCostmapAroundRobot", ClearCostmapAroundRobot)),
    "nav2_is_stuck_condition_bt_node": (_node("IsStuck", IsStuck),),
    "nav2_transform_available_condition_bt_node": (
        _node("TransformAvailable", TransformAvailable),),
    "nav2_goal_reached_condition_bt_node": (_node("GoalReached", GoalReached),),
    "nav2_are_poses_near_condition_bt_node": (_node("ArePosesNear", ArePosesNear),),
    "nav2_globally_updated_goal_condition_bt_node": (
        _node("GlobalUpdatedGoal", GlobalUpdatedGoal),),
    "nav2_goal_updated_condition_bt_node": (_node("GoalUpdated", GoalUpdated),),
    "nav2_time_expired_condition_bt_node": (_node("TimeExpired", TimeExpired),),
    "nav2_path_expiring_timer_condition_bt_node": (
        _node("PathExpiringTimer", PathExpiringTimer),),
    "nav2_distance_traveled_condition_bt_node": (_node("DistanceTraveled", DistanceTraveled),),
    "nav2_initial_pose_received_condition_bt_node": (
        _node("InitialPoseReceived", InitialPoseReceived),),
    "nav2_is_battery_charging_condition_bt_node": (
        _node("IsBatteryCharging", is_battery.IsBatteryCharging),),
    "nav2_is_battery_low_condition_bt_node": (_node("IsBatteryLow", is_battery.IsBatteryLow),),
    "nav2_are_error_codes_active_condition_bt_node": (
        _node("AreErrorCodesPresent", codes.AreErrorCodesPresent),),
    "nav2_would_a_controller_recovery_help_condition_bt_node": (
        _node("WouldAControllerRecoveryHelp", codes.WouldAControllerRecoveryHelp),),
    "nav2_would_a_planner_recovery_help_condition_bt_node": (
        _node("WouldAPlannerRecoveryHelp", codes.WouldAPlannerRecoveryHelp),),
    "nav2_would_a_smoother_recovery_help_condition_bt_node": (
        _node("WouldASmootherRecoveryHelp", codes.WouldASmootherRecoveryHelp),),
    "nav2_would_a_route_recovery_help_condition_bt_node": (
        _node("WouldARouteRecoveryHelp", codes.WouldARouteRecoveryHelp),),
    "nav2_is_goal_nearby_condition_bt_node": (_node("IsGoalNearby", IsGoalNearby),),
    "nav2_is_within_path_tracking_bounds_condition_bt_node": (
        _node("IsWithinPathTrackingBounds", IsWithinPathTrackingBounds),),
    "nav2_rate_controller_bt_node": (_node("RateController", RateController, DISTRO),),
    "nav2_distance_controller_bt_node": (_node("DistanceController", DistanceController),),
    "nav2_speed_controller_bt_node": (_node("SpeedController", SpeedController),),
    "nav2_truncate_path_action_bt_node": (_node("TruncatePath", TruncatePath),),
    "nav2_concatenate_paths_action_bt_node": (_node("ConcatenatePaths", ConcatenatePaths),),
    "nav2_truncate_path_local_action_bt_node": (_node("TruncatePathLocal", TruncatePathLocal),),
    "nav2_goal_updater_node_bt_node": (_node("GoalUpdater", GoalUpdater),),
    "nav2_path_longer_on_approach_bt_node": (
        _node("PathLongerOnApproach", PathLongerOnApproach),),
    "nav2_recovery_node_bt_node": (_node("RecoveryNode", RecoveryNode, DISTRO),),
    "nav2_remove_passed_goals_action_bt_node": (_node("RemovePassedGoals", RemovePassedGoals),),
    "nav2_append_goal_pose_to_goals_action_bt_node": (
        _node("AppendGoalPoseToGoals", AppendGoalPoseToGoals),),
    "nav2_get_pose_from_path_action_bt_node": (_node("GetPoseFromPath", GetPoseFromPath),),
    "nav2_extract_route_nodes_as_goals_action_bt_node": (_route("ExtractRouteNodesAsGoals"),),
    "nav2_get_next_few_goals_action_bt_node": (_node("GetNextFewGoals", GetNextFewGoals),),
    "nav2_get_current_pose_action_bt_node": (_node("GetCurrentPose", GetCurrentPose),),
    "nav2_pipeline_sequence_bt_node": (_node("PipelineSequence", PipelineSequence),),
    "nav2_round_robin_node_bt_node": (_node("RoundRobin", RoundRobin, DISTRO),),
    "nav2_single_trigger_bt_node": (_node("SingleTrigger", SingleTrigger),),
    "nav2_planner_selector_bt_node": (_node("PlannerSelector", SELECTORS["PlannerSelector"]),),
    "nav2_controller_selector_bt_node": (
        _node("ControllerSelector", SELECTORS["ControllerSelector"]),),
    "nav2_smoother_selector_bt_node": (_node("SmootherSelector", SELECTORS["SmootherSelector"]),),
    "nav2_goal_checker_selector_bt_node": (
        _node("GoalCheckerSelector", SELECTORS["GoalCheckerSelector"]),),
    "nav2_progress_checker_selector_bt_node": (
        _node("ProgressCheckerSelector", SELECTORS["ProgressCheckerSelector"]),),
    "nav2_path_handler_selector_bt_node": (
        _node("PathHandlerSelector", SELECTORS["PathHandlerSelector"]),),
    "nav2_goal_updated_controller_bt_node": (
        _node("GoalUpdatedController", GoalUpdatedController),),
    # the route server's nodes build to a clear "needs the Nav2 route server" error
    "nav2_compute_and_track_route_cancel_bt_node": (_route("CancelComputeAndTrackRoute"),),
    "nav2_compute_and_track_route_bt_node": (_route("ComputeAndTrackRoute"),),
    "nav2_compute_route_bt_node": (_route("ComputeRoute"),),
    "opennav_follow_cancel_bt_node": (_cancel("CancelFollowObject"),),
    "validate_path_action_bt_node": (_node("ValidatePath", ValidatePath),),
    # Nav2 Jazzy and Humble (main replaced IsPathValid with ValidatePath)
    "nav2_is_path_valid_condition_bt_node": (_node("IsPathValid", IsPathValid),),
}

#: Nav2 libraries navlab does not implement (the nodes they register, in words).
NOT_IMPLEMENTED: dict[str, str] = {
    "nav2_assisted_teleop_action_bt_node": "AssistedTeleop",
    "nav2_reinitialize_global_localization_service_bt_node": "ReinitializeGlobalLocalization",
    "nav2_navigate_to_pose_action_bt_node": "NavigateToPose",
    "nav2_navigate_through_poses_action_bt_node": "NavigateThroughPoses",
    "nav2_remove_in_collision_goals_action_bt_node": "RemoveInCollisionGoals",
    "nav2_nonblocking_sequence_bt_node": "NonblockingSequence",
    "nav2_pause_resume_controller_bt_node": "PauseResumeController",
    "nav2_persistent_sequence_bt_node": "PersistentSequence",
    "nav2_toggle_collision_monitor_service_bt_node": "ToggleCollisionMonitor",
    "opennav_follow_action_bt_node": "FollowObject",
    "check_stop_status_action_bt_node": "CheckStopStatus",
    "check_pose_occupancy_action_bt_node": "CheckPoseOccupancy",
    # nav2_docking/opennav_docking_bt (not built in: listed in plugin_lib_names to be used)
    "opennav_dock_action_bt_node": "DockRobot",
    "opennav_undock_action_bt_node": "UndockRobot",
}

#: Older names of the same libraries (Nav2 Humble/Jazzy spelling → Nav2 main's).
ALIASES: dict[str, str] = {
    "nav2_path_expiring_timer_condition": "nav2_path_expiring_timer_condition_bt_node",
}

#: Nav2 main's BT_BUILTIN_PLUGINS, in its order, and Jazzy's IsPathValid library.
BUILTIN_PLUGIN_LIBS: tuple[str, ...] = (
    "nav2_compute_path_to_pose_action_bt_node", "nav2_compute_path_through_poses_action_bt_node",
    "nav2_controller_cancel_bt_node", "nav2_wait_cancel_bt_node", "nav2_spin_cancel_bt_node",
    "nav2_back_up_cancel_bt_node", "nav2_assisted_teleop_cancel_bt_node",
    "nav2_drive_on_heading_cancel_bt_node", "nav2_smooth_path_action_bt_node",
    "nav2_follow_path_action_bt_node", "nav2_back_up_action_bt_node",
    "nav2_drive_on_heading_bt_node", "nav2_spin_action_bt_node", "nav2_wait_action_bt_node",
    "nav2_assisted_teleop_action_bt_node", "nav2_clear_costmap_service_bt_node",
    "nav2_is_stuck_condition_bt_node", "nav2_transform_available_condition_bt_node",
    "nav2_goal_reached_condition_bt_node", "nav2_are_poses_near_condition_bt_node",
    "nav2_globally_updated_goal_condition_bt_node", "nav2_goal_updated_condition_bt_node",
    "nav2_time_expired_condition_bt_node", "nav2_path_expiring_timer_condition_bt_node",
    "nav2_distance_traveled_condition_bt_node", "nav2_initial_pose_received_condition_bt_node",
    "nav2_is_battery_charging_condition_bt_node", "nav2_is_battery_low_condition_bt_node",
    "nav2_are_error_codes_active_condition_bt_node",
    "nav2_would_a_controller_recovery_help_condition_bt_node",
    "nav2_would_a_planner_recovery_help_condition_bt_node",
    "nav2_would_a_smoother_recovery_help_condition_bt_node",
    "nav2_would_a_route_recovery_help_condition_bt_node",
    "nav2_is_goal_nearby_condition_bt_node",
    "nav2_is_within_path_tracking_bounds_condition_bt_node",
    "nav2_reinitialize_global_localization_service_bt_node", "nav2_rate_controller_bt_node",
    "nav2_distance_controller_bt_node", "nav2_speed_controller_bt_node",
    "nav2_truncate_path_action_bt_node", "nav2_concatenate_paths_action_bt_node",
    "nav2_truncate_path_local_action_bt_node", "nav2_goal_updater_node_bt_node",
    "nav2_path_longer_on_approach_bt_node", "nav2_recovery_node_bt_node",
    "nav2_navigate_to_pose_action_bt_node", "nav2_navigate_through_poses_action_bt_node",
    "nav2_remove_passed_goals_action_bt_node", "nav2_remove_in_collision_goals_action_bt_node",
    "nav2_append_goal_pose_to_goals_action_bt_node", "nav2_get_pose_from_path_action_bt_node",
    "nav2_extract_route_nodes_as_goals_action_bt_node", "nav2_get_next_few_goals_action_bt_node",
    "nav2_get_current_pose_action_bt_node", "nav2_pipeline_sequence_bt_node",
    "nav2_nonblocking_sequence_bt_node", "nav2_round_robin_node_bt_node",
    "nav2_pause_resume_controller_bt_node", "nav2_persistent_sequence_bt_node",
    "nav2_single_trigger_bt_node", "nav2_planner_selector_bt_node",
    "nav2_controller_selector_bt_node", "nav2_smoother_selector_bt_node",
    "nav2_goal_checker_selector_bt_node", "nav2_progress_checker_selector_bt_node",
    "nav2_path_handler_selector_bt_node", "nav2_goal_updated_controller_bt_node",
    "nav2_compute_and_track_route_cancel_bt_node", "nav2_compute_and_track_route_bt_node",
    "nav2_compute_route_bt_node", "nav2_toggle_collision_monitor_service_bt_node",
    "opennav_follow_action_bt_node", "opennav_follow_cancel_bt_node",
    "check_stop_status_action_bt_node", "check_pose_occupancy_action_bt_node",
    "validate_path_action_bt_node",
    "nav2_is_path_valid_condition_bt_node",
)

#: navlab's own libraries, registered after Nav2's built-ins as if built in.
NAVLAB_PLUGIN_LIBS: tuple[str, ...] = ("navlab_explore_action_bt_node",)

#: The libraries whose nodes call an action server or a service of the Nav2 stack.
SERVER_CLIENT_LIBS: frozenset[str] = frozenset({
    "nav2_compute_path_to_pose_action_bt_node", "nav2_compute_path_through_poses_action_bt_node",
    "nav2_smooth_path_action_bt_node", "nav2_follow_path_action_bt_node",
    "nav2_back_up_action_bt_node", "nav2_drive_on_heading_bt_node", "nav2_spin_action_bt_node",
    "nav2_wait_action_bt_node", "nav2_clear_costmap_service_bt_node",
    "navlab_explore_action_bt_node"})


def _make_loader() -> ClassLoader[NodeLibrary]:
    loader: ClassLoader[NodeLibrary] = ClassLoader("BT::NodeLibrary", "behavior-tree node library")
    for name, nodes in _LIBRARIES.items():
        loader.register(name, NodeLibrary(name, nodes))
    for old, new in ALIASES.items():
        loader.register(old, loader.load(new, "").factory)
    for name in NOT_IMPLEMENTED:
        loader.stand_in(name, None)
    return loader


#: Library name → registration function (a :class:`NodeLibrary`), behind the plugin loader.
BT_NODE_LIBRARIES: ClassLoader[NodeLibrary] = _make_loader()


@dataclass
class LoadedLibraries:
    """What :func:`load_plugin_libraries` did: the libraries loaded and the warnings."""

    loaded: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _builtin_libraries() -> list[tuple[str, NodeLibrary]]:
    """The built-in libraries navlab implements, in Nav2's order, each once."""
    out: list[tuple[str, NodeLibrary]] = []
    for name in BUILTIN_PLUGIN_LIBS + NAVLAB_PLUGIN_LIBS:
        library = BT_NODE_LIBRARIES.load(name, "").factory
        if library is not None and all(library is not other for _, other in out):
            out.append((name, library))
    return out


def _user_libraries(names: Iterable[str], place: str, out: LoadedLibraries
                    ) -> list[tuple[str, NodeLibrary]]:
    """The libraries ``plugin_lib_names`` adds: built-ins listed again are gathered into one
    warning, left-out ones warn, unknown ones raise PluginError naming ``place``."""
    plan: list[tuple[str, NodeLibrary]] = []
    builtin_again = []
    for name in names:
        if ALIASES.get(name, name) in BUILTIN_PLUGIN_LIBS + NAVLAB_PLUGIN_LIBS:
            builtin_again.append(name)
            continue
        loaded = BT_NODE_LIBRARIES.load(name, place)
        if loaded.warning:
            out.warnings.append(loaded.warning)
        if loaded.factory is not None and all(loaded.factory is not lib for _, lib in plan):
            plan.append((name, loaded.factory))
    if builtin_again:
        n = len(builtin_again)
        out.warnings.append(f"{place}: {n} {'library is' if n == 1 else 'libraries are'} built "
                            f"in and loaded already (Nav2 loads its built-in libraries itself "
                            f"since Iron): {', '.join(builtin_again)}; ignored")
    return plan


def load_plugin_libraries(factory: "BehaviorTreeFactory", plugin_lib_names: Iterable[str] = (),
                          where: str = "", distro: str = "main") -> LoadedLibraries:
    """Register the built-in libraries, then those of ``plugin_lib_names`` (bt_navigator's
    parameter; ``where`` is its ``file:line``), on ``factory``, as Nav2's BehaviorTreeEngine
    calls ``registerFromPlugin`` for each. Raises :class:`core.plugins.PluginError` for an
    unknown library name; nothing is registered then."""
    out = LoadedLibraries()
    place = f"{where}: plugin_lib_names" if where else "plugin_lib_names"
    plan = _builtin_libraries() + _user_libraries(plugin_lib_names, place, out)
    register_nav2_converters()
    for name, library in plan:
        library(factory, distro)
        out.loaded.append(name)
    return out


def register_libraries(factory: "BehaviorTreeFactory", names: Iterable[str],
                       distro: str = "main") -> list[str]:
    """Exactly the libraries ``names`` (no built-ins besides), for tests and tools that want a
    few Nav2 nodes; returns the node IDs registered. Unknown names raise PluginError."""
    before = set(factory.manifests)
    register_nav2_converters()
    for name in names:
        library = BT_NODE_LIBRARIES.load(name, "register_libraries").factory
        if library is not None:
            library(factory, distro)
    return sorted(set(factory.manifests) - before)


def register_nav2_nodes(factory: "BehaviorTreeFactory", distro: str = "main",
                        server_clients: bool = True) -> list[str]:
    """Every Nav2 node navlab implements, on ``factory`` (the built-in libraries), with the
    semantics of Nav2 branch ``distro``; ``server_clients=False`` leaves out the nodes that call
    the Nav2 servers (ComputePathToPose, FollowPath, Spin, the costmap services, ...), for
    trees ticked without a Nav2 stack. Returns the node IDs registered."""
    names = [name for name, _ in _builtin_libraries()
             if server_clients or name not in SERVER_CLIENT_LIBS]
    return register_libraries(factory, names, distro)


__all__ = ["ALIASES", "BT_NODE_LIBRARIES", "BUILTIN_PLUGIN_LIBS", "LoadedLibraries",
           "NOT_IMPLEMENTED", "NodeLibrary", "PluginError", "Registration",
           "SERVER_CLIENT_LIBS", "load_plugin_libraries", "register_libraries",
           "register_nav2_nodes"]
