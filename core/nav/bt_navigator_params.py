"""The bt_navigator's parameters (``/bt_navigator``), with Nav2 main's names and defaults.

:class:`BtNavigatorParams` is the node's own block (nav2_bt_navigator's bt_navigator.cpp and
nav2_behavior_tree's BtActionServer); :class:`NavigateToPoseParams` and
:class:`NavigateThroughPosesParams` are each navigator's, declared under its id
(``navigate_to_pose.goal_blackboard_id``). Where navlab's default differs from Nav2's, the
description says so; parameters navlab accepts from Nav2 files but has no use for say "no
effect in navlab".
"""

from __future__ import annotations

from dataclasses import dataclass

from core.parameters import param

#: Nav2 main's default ``error_code_name_prefixes`` (nav2_behavior_tree bt_action_server_impl).
DEFAULT_ERROR_CODE_NAME_PREFIXES = ("assisted_teleop", "backup", "compute_path", "dock_robot",
                                    "drive_on_heading", "follow_object", "follow_path",
                                    "nav_thru_poses", "nav_to_pose", "spin", "undock_robot",
                                    "wait")

NAVIGATE_TO_POSE = "navigate_to_pose"
NAVIGATE_THROUGH_POSES = "navigate_through_poses"
NAVIGATE_TO_POSE_TYPE = "nav2_bt_navigator::NavigateToPoseNavigator"
NAVIGATE_THROUGH_POSES_TYPE = "nav2_bt_navigator::NavigateThroughPosesNavigator"
#: Nav2's default navigator ids and the plugin type each gets when ``navigators`` is left alone.
DEFAULT_NAVIGATORS = {NAVIGATE_TO_POSE: NAVIGATE_TO_POSE_TYPE,
                      NAVIGATE_THROUGH_POSES: NAVIGATE_THROUGH_POSES_TYPE}

_NO_EFFECT = " (accepted from Nav2 files; no effect in navlab)"
_MS = (1, 3_600_000)


@dataclass
class BtNavigatorParams:
    """bt_navigator's own parameters."""

    global_frame: str = param("map", "Reference frame of the goals and of the BT nodes' poses")
    robot_base_frame: str = param("base_footprint", "The robot's base frame (Nav2's default is "
                                                    "base_link; the P3DX's is base_footprint)")
    transform_tolerance: float = param(0.1, "TF tolerance of the BT nodes (s)", range=(0.0, 10.0))
    odom_topic: str = param("/RosAria/pose", "Odometry topic for the robot's speed (Nav2's "
                                             "default is odom; the P3DX driver's is "
                                             "/RosAria/pose)")
    filter_duration: float = param(0.3, "Odometry smoothing window (s)" + _NO_EFFECT,
                                   range=(0.0, 10.0))
    bt_loop_duration: int = param(10, "Period of the BT loop (ms of simulated time): the tree is "
                                      "ticked once per period; a live change applies at the "
                                      "next tick", range=(1, 10_000))
    default_server_timeout: int = param(20, "Default server_timeout of the BT action nodes (ms), "
                                            "seeded on the blackboard at each goal", range=_MS)
    default_cancel_timeout: int = param(50, "Timeout of a cancel request (ms)" + _NO_EFFECT,
                                        range=_MS)
    wait_for_service_timeout: int = param(1000, "wait_for_service_timeout seeded on the "
                                                "blackboard (ms)", range=_MS)
    always_reload_bt_xml: bool = param(False, "Read the default tree file again for each goal")
    default_nav_to_pose_bt_xml: str = param(
        "", "NavigateToPose's default tree file; empty: navlab's trees/navigate_w_replanning_"
            "and_recovery.xml. A change is loaded and checked at once (refused with the tree's "
            "errors); it becomes the tree of the next goal, the running task keeps its tree",
        constraints="a readable BehaviorTree.CPP XML file that builds")
    default_nav_through_poses_bt_xml: str = param(
        "", "NavigateThroughPoses' default tree file; empty: navlab's trees/navigate_through_"
            "poses_w_replanning_and_recovery.xml. A change is loaded and checked at once",
        constraints="a readable BehaviorTree.CPP XML file that builds")
    bt_search_directories: list[str] = param([], "Folders searched, after navlab's trees/, for "
                                                 "a relative default tree file name",
                                             read_only=True)
    plugin_lib_names: list[str] = param([], "BT node libraries to load besides Nav2's built-in "
                                            "ones (Nav2 library names, e.g. "
                                            "nav2_spin_action_bt_node)", read_only=True)
    error_code_name_prefixes: list[str] = param(
        list(DEFAULT_ERROR_CODE_NAME_PREFIXES), "Blackboard <prefix>_error_code keys whose lowest "
                                                "non-zero value a failed task reports")
    goal_reached_tol: float = param(0.25, "GoalReached's tolerance (m)", range=(0.0, 100.0))
    introspection_mode: str = param("disabled", "Action introspection" + _NO_EFFECT,
                                    read_only=True)
    navigators: list[str] = param(list(DEFAULT_NAVIGATORS), "The navigators to run; each id's "
                                                            "type is <id>.plugin",
                                  read_only=True)


@dataclass
class NavigatorCommonParams:
    """What both navigators declare under their id."""

    path_blackboard_id: str = param("path", "Blackboard key of the path (for the feedback's "
                                            "distance remaining)", read_only=True)
    tracking_feedback_blackboard_id: str = param("tracking_feedback", "Blackboard key of "
                                                 "FollowPath's tracking feedback",
                                                 read_only=True)
    enable_groot_monitoring: bool = param(False, "Groot monitoring" + _NO_EFFECT, read_only=True)
    groot_server_port: int = param(1669, "Groot server port" + _NO_EFFECT, range=(1, 65535),
                                   read_only=True)
    search_window: float = param(2.0, "Path search window (m)" + _NO_EFFECT, range=(0.0, 1e6),
                                 read_only=True)


@dataclass
class NavigateToPoseParams(NavigatorCommonParams):
    """NavigateToPoseNavigator's parameters."""

    goal_blackboard_id: str = param("goal", "Blackboard key the goal pose is written to; a tree "
                                            "whose ports read it is a NavigateToPose tree",
                                    read_only=True)


@dataclass
class NavigateThroughPosesParams(NavigatorCommonParams):
    """NavigateThroughPosesNavigator's parameters."""

    goals_blackboard_id: str = param("goals", "Blackboard key the goal poses are written to; a "
                                              "tree whose ports read it is a NavigateThroughPoses "
                                              "tree", read_only=True)
    waypoint_statuses_blackboard_id: str = param("waypoint_statuses", "Blackboard key of the "
                                                 "waypoint statuses", read_only=True)
