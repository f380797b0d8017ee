"""bt_navigator as a node: which navigator a tree belongs to (from its ports), Nav2's
plugin_lib_names, and the /bt_navigator parameters (file refusals with file:line, live sets)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from core.bt import ManualClock, NodeStatus
from core.io.params import load_params, parameters_for
from core.nav.actions import TaskResult
from core.nav.behavior_tree import BT_NODE_LIBRARIES, BUILTIN_PLUGIN_LIBS
from core.nav.behavior_tree.plugin_libraries import NOT_IMPLEMENTED
from core.nav.bt_navigator import BtNavigator
from core.parameters import ParameterError
from core.plugins import PluginError
from core.scenario import Scenario
from core.session import Session
from core.validate import CommandError

ROOT = Path(__file__).resolve().parents[1]
REF = Path("/work/shared/reference/nav2_trees")
ROUTE_TREES = {"navigate_on_route_graph_w_recovery.xml",
               "navigate_w_routing_global_planning_and_control_w_recovery.xml"}
NAV2_TREES = sorted(p for p in REF.glob("*/*.xml")
                    if p.name != "nav2_tree_nodes.xml" and p.name not in ROUTE_TREES) \
    if REF.exists() else []
needs_ref = pytest.mark.skipif(not REF.exists(), reason="reference trees not available")


class Robot:
    """The teaching leaves' RobotInterface, doing nothing."""

    def send_cmd_vel(self, v, w):
        pass

    def latest(self, topic):
        return None

    def now_ns(self):
        return 0


def navigator(params=None) -> BtNavigator:
    return BtNavigator(None, params or {}, robot=Robot(), clock=ManualClock())


def write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "nav2_params.yaml"
    path.write_text("bt_navigator:\n  ros__parameters:\n" + body)
    return path


def from_file(path: Path) -> BtNavigator:
    return BtNavigator(None, parameters_for(load_params(path), "/bt_navigator"), robot=Robot(),
                       clock=ManualClock())


def session(**overrides) -> Session:
    scenario = Scenario(people=False)
    for key, value in overrides.items():
        setattr(scenario, key, value)
    s = Session(scenario)
    s.run(0.5)
    return s


# --- which navigator a tree belongs to -------------------------------------------------------


def expected_navigator(path: Path) -> str | None:
    if "through_poses" in path.name:
        return "navigate_through_poses"
    if path.name == "odometry_calibration.xml":  # reads neither goal nor goals
        return None
    return "navigate_to_pose"


@needs_ref
@pytest.mark.parametrize("path", NAV2_TREES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_nav2_trees_go_to_the_navigator_their_ports_read(path):
    nav = navigator()
    owner = nav.navigator_for(nav.host.load_file(path).tree)
    assert (owner.action_name if owner else None) == expected_navigator(path)


@pytest.mark.parametrize("name,owner", [
    ("navigate_w_replanning_and_recovery.xml", "navigate_to_pose"),
    ("navigate_round_robin_recovery.xml", "navigate_to_pose"),
    ("navigate_through_poses_w_replanning_and_recovery.xml", "navigate_through_poses"),
    ("patrol_waypoints.xml", "navigate_through_poses"),  # RemovePassedGoals reads {goals}
    ("teach_fallback.xml", None), ("teach_nav2_controls.xml", None),
    ("teach_parallel.xml", None), ("teach_sequence_vs_reactive.xml", None)])
def test_project_trees_go_to_their_navigator(name, owner):
    nav = navigator()
    found = nav.navigator_for(nav.host.load_file(ROOT / "trees" / name).tree)
    assert (found.action_name if found else None) == owner


def test_the_choice_reads_ports_not_text():
    """"{goals}" in a comment or a literal is not a port reading the key; a SubTree remapping
    its own key to the root's goals is."""
    nav = navigator()
    head = '<root BTCPP_format="4" main_tree_to_execute="M">'
    text = (head + '<!-- {goals} {goal} --><BehaviorTree ID="M"><Sequence>'
            '<SetBlackboard output_key="note" value="{goals} are set later"/>'
            '<AlwaysSuccess name="{goal}"/></Sequence></BehaviorTree></root>')
    assert nav.navigator_for(nav.host.load(text, "<t>").tree) is None
    remapped = (head + '<BehaviorTree ID="M"><SubTree ID="Plan" poses="{goals}"/></BehaviorTree>'
                '<BehaviorTree ID="Plan"><ComputePathThroughPoses goals="{poses}" path="{p}"/>'
                '</BehaviorTree></root>')
    assert nav.navigator_for(nav.host.load(remapped, "<t>").tree) is nav.navigate_through_poses
    local = (head + '<BehaviorTree ID="M"><SubTree ID="Plan"/></BehaviorTree>'
             '<BehaviorTree ID="Plan"><ComputePathToPose goal="{goal}" path="{p}"/>'
             '</BehaviorTree></root>')  # no remapping: the subtree's own goal, not the root's
    assert nav.navigator_for(nav.host.load(local, "<t>").tree) is None


def test_the_goal_keys_are_the_navigators_parameters():
    nav = navigator({"navigate_to_pose": {"goal_blackboard_id": "target"}})
    tree = nav.host.load('<root BTCPP_format="4"><BehaviorTree ID="T"><ComputePathToPose '
                         'goal="{target}" path="{path}"/></BehaviorTree></root>', "<t>").tree
    assert nav.navigator_for(tree) is nav.navigate_to_pose
    tree = nav.host.load('<root BTCPP_format="4"><BehaviorTree ID="T"><ComputePathToPose '
                         'goal="{goal}" path="{path}"/></BehaviorTree></root>', "<t>").tree
    assert nav.navigator_for(tree) is None


@needs_ref
def test_session_loads_a_nav2_through_poses_tree_into_navigate_through_poses():
    """The old "{goal}" sniffing made this tree NavigateToPose's default."""
    s = session()
    to_pose_default = s.bt_navigator.navigate_to_pose.default_tree
    s.load_tree_file(REF / "main" / "navigate_through_poses_w_replanning_and_recovery.xml")
    nav = s.bt_navigator
    assert nav.navigate_to_pose.default_tree is to_pose_default
    assert nav.navigate_through_poses.default_tree.source.endswith(
        "main/navigate_through_poses_w_replanning_and_recovery.xml")
    assert not nav.runner.running
    s.go_through_poses([(1.45, 3.9, 0.0), (3.0, 3.9, 0.0)])
    s.step(0.2)
    assert s.behavior_tree is nav.navigate_through_poses.default_tree.tree
    assert s.behavior_tree.root_blackboard().get("goals").goals[-1].pose.position.x == 3.0
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED


def test_session_runs_a_teaching_tree_free_and_refuses_one_mid_navigation():
    s = session()
    s.load_tree_file(ROOT / "trees" / "teach_parallel.xml")
    assert s.bt_navigator.runner.running
    s.halt_tree()
    s.go_to_pose(4.6, 3.9, 0.0)
    s.step(0.2)
    running = s.behavior_tree
    with pytest.raises(CommandError, match="reads neither 'goal' nor 'goals'.*navigate_to_pose "
                                           "task is running"):
        s.load_tree_file(ROOT / "trees" / "teach_parallel.xml")
    assert s.behavior_tree is running and not s.bt_navigator.runner.running
    s.step(0.2)
    assert s.behavior_tree.root_node.status is NodeStatus.RUNNING


def test_teaching_leaves_publish_cmd_vel_as_the_bt_navigator():
    s = session()
    s.load_tree('<root BTCPP_format="4"><BehaviorTree ID="T"><DriveFor speed="0.25" '
                'duration="1.0"/></BehaviorTree></root>')
    seen = []
    s.topics.subscribe_with_info("/cmd_vel", lambda msg, info: seen.append((msg, info.publisher)))
    s.step(0.3)
    assert seen and all(pub == "bt_navigator" for _, pub in seen)
    assert seen[-1][0].linear.x == 0.25
    s.load_tree('<root BTCPP_format="4"><BehaviorTree ID="T"><DriveFor speed="nan" '
                'duration="1.0"/></BehaviorTree></root>')
    s.step(0.1)
    assert "linear.x must be a finite number" in s.behavior_tree_error


# --- plugin_lib_names --------------------------------------------------------------------------


def test_default_plugin_libraries_are_nav2_main_builtins():
    nav = navigator()
    assert len(BUILTIN_PLUGIN_LIBS) == 77 and BUILTIN_PLUGIN_LIBS[0] == \
        "nav2_compute_path_to_pose_action_bt_node"
    ids = set(nav.factory.manifests)
    for name in BUILTIN_PLUGIN_LIBS:
        library = BT_NODE_LIBRARIES.load(name, "").factory
        if name in NOT_IMPLEMENTED:
            assert library is None
            assert NOT_IMPLEMENTED[name] not in ids
        else:
            assert set(library.node_ids) <= ids, name
    for node_id in ("Spin", "PipelineSequence", "RecoveryNode", "IsPathValid", "ValidatePath",
                    "CancelFollowObject", "DriveFor"):
        assert node_id in ids
    assert nav.warnings == []


def test_unknown_plugin_library_is_an_error_with_file_and_line(tmp_path):
    path = write(tmp_path, "    bt_loop_duration: 10\n"
                           "    plugin_lib_names: [nav2_spin_action_bt_node,\n"
                           "                       nav2_spinn_action_bt_node]\n")
    with pytest.raises(PluginError) as err:
        from_file(path)
    text = str(err.value)
    assert text.startswith(f"{path}:4: plugin_lib_names: unknown behavior-tree node library")
    assert "'nav2_spinn_action_bt_node' (did you mean 'nav2_spin_action_bt_node'?)" in text


def test_a_humble_plugin_list_loads_with_one_warning(tmp_path):
    humble = ["nav2_compute_path_to_pose_action_bt_node", "nav2_follow_path_action_bt_node",
              "nav2_is_path_valid_condition_bt_node", "nav2_path_expiring_timer_condition",
              "nav2_assisted_teleop_action_bt_node", "nav2_recovery_node_bt_node"]
    path = write(tmp_path, "    plugin_lib_names:\n" + "".join(f"      - {n}\n" for n in humble))
    nav = from_file(path)
    assert nav.warnings == [f"{path}:3: plugin_lib_names: 6 libraries are built in and loaded "
                            f"already (Nav2 loads its built-in libraries itself since Iron): "
                            f"{', '.join(humble)}; ignored"]
    assert nav.factory.is_registered("PathExpiringTimer")


def test_a_nav2_library_navlab_lacks_is_left_out_with_a_warning(tmp_path):
    path = write(tmp_path, "    plugin_lib_names: [opennav_dock_action_bt_node]\n")
    nav = from_file(path)
    assert nav.warnings == [f"{path}:3: plugin_lib_names: opennav_dock_action_bt_node is not "
                            f"available in navlab; this behavior-tree node library is left out"]
    assert not nav.factory.is_registered("DockRobot")


def test_teaching_leaves_need_a_robot():
    bare = BtNavigator(None, {}, clock=ManualClock())
    assert navigator().factory.manifests.keys() - bare.factory.manifests.keys() == \
        {"DriveFor", "Turn", "WaitFor", "IsPathBlocked"}


# --- parameters from files ---------------------------------------------------------------------


@pytest.mark.parametrize("line,expected", [
    ("bt_loop_duration: abc", "parameter 'bt_loop_duration' could not be set: Wrong parameter "
                              "type, parameter {bt_loop_duration} is of type {integer}, setting it "
                              "to {string} is not allowed."),
    ("bt_loop_duration: 0", "parameter 'bt_loop_duration' could not be set: Parameter "
                            "{bt_loop_duration} doesn't comply with integer range. (expected 1 to "
                            "10000, got 0)"),
    ("default_server_timeout: -5", "parameter 'default_server_timeout' could not be set: "
                                   "Parameter {default_server_timeout} doesn't comply with "
                                   "integer range."),
    ("plugin_lib_names: nav2_spin_action_bt_node", "parameter 'plugin_lib_names' could not be "
                                                   "set: Wrong parameter type"),
    ("global_frame: ''", "parameter 'global_frame': expected a non-empty name"),
    ("error_code_names: [compute_path]", "parameter 'error_code_names': expected a list of "
                                         "blackboard keys ending in '_error_code' (Nav2 Jazzy's "
                                         "form), got ['compute_path']"),
    ("navigators: [navigate_to_pose, navigate_to_pose]", "plugin id 'navigate_to_pose' is given "
                                                         "twice"),
])
def test_bad_file_values_are_refused_with_file_line_parameter_expected(tmp_path, line, expected):
    path = write(tmp_path, "    use_sim_time: true\n    " + line + "\n")
    with pytest.raises(ParameterError) as err:
        from_file(path)
    assert str(err.value).startswith(f"{path}:4: node '/bt_navigator': ")
    assert expected in str(err.value)


def test_a_navigator_of_an_unknown_type_names_file_line_and_types(tmp_path):
    path = write(tmp_path, "    navigators: [nav_a]\n"
                           "    nav_a:\n      plugin: nav2_bt_navigator::NavigateToPoze\n")
    with pytest.raises(PluginError) as err:
        from_file(path)
    assert str(err.value).startswith(f"{path}:5: bt_navigator.nav_a.plugin: unknown navigator "
                                     f"plugin type 'nav2_bt_navigator::NavigateToPoze' (did you "
                                     f"mean 'nav2_bt_navigator::NavigateToPoseNavigator'?)")


def test_undeclared_names_are_warnings_with_the_closest_name(tmp_path):
    path = write(tmp_path, "    bt_loop_duraton: 20\n    navigate_to_pose:\n"
                           "      goal_blackboard_idd: target\n")
    nav = from_file(path)
    assert nav.warnings == [
        f"{path}:3: node '/bt_navigator' has no parameter 'bt_loop_duraton' (did you mean "
        f"'bt_loop_duration'?); ignored",
        f"{path}:5: node '/bt_navigator' has no parameter 'navigate_to_pose.goal_blackboard_idd' "
        f"(did you mean 'navigate_to_pose.goal_blackboard_id'?); ignored"]
    assert nav.parameters.get_parameter("bt_loop_duration") == 10


@needs_ref
def test_nav2_mains_own_bt_navigator_block_loads_with_no_warning():
    path = Path("/work/shared/reference/ros_params/nav2_params__full__main.yaml")
    nav = BtNavigator(None, parameters_for(load_params(path), "/bt_navigator"), clock=ManualClock())
    assert nav.warnings == []
    assert nav.parameters.get_parameter("robot_base_frame") == "base_link"
    assert nav._error_prefixes()[-2:] == ["undock_robot", "wait"]
    assert "smoother" in nav._error_prefixes()


def test_jazzy_error_code_names_stand_for_the_prefixes(tmp_path):
    path = write(tmp_path, "    bt_loop_duration: 10\n"
                           "    error_code_names: [compute_path_error_code, follow_path_error_code]\n")
    nav = from_file(path)
    assert nav.parameters.get_parameter("error_code_name_prefixes") == ["compute_path",
                                                                        "follow_path"]
    assert nav.warnings == [f"{path}:4: 'error_code_names' is Nav2 Jazzy's parameter (Nav2 main "
                            f"refuses it); read as error_code_name_prefixes: ['compute_path', "
                            f"'follow_path']"]
    assert not nav.parameters.has_parameter("error_code_names")  # a dump Nav2 main accepts


def test_a_navigator_left_out_of_navigators_refuses_its_goals():
    s = session()
    nav = BtNavigator(s.bt_navigator.context, {"navigators": ["navigate_to_pose"]},
                      clock=s.now_ns)
    assert not nav.parameters.has_parameter("navigate_through_poses.goals_blackboard_id")
    handle = nav.navigate_through_poses.send_goal(None)
    nav.navigate_through_poses.update(0)
    assert handle.status == 6 and "not in the parameter 'navigators'" in handle.result.error_msg


# --- live sets ---------------------------------------------------------------------------------


def test_bt_loop_duration_changes_the_tick_rate_live():
    s = session()
    s.go_to_pose(4.6, 3.9, 0.0)
    s.step(0.5)
    tree = s.behavior_tree
    before = tree.tick_count
    s.run(1.0)
    at_10ms = tree.tick_count - before
    result = s.bt_navigator.parameters.set_parameters_atomically({"bt_loop_duration": 50})
    assert result.successful
    before = tree.tick_count
    s.run(1.0)
    at_50ms = tree.tick_count - before
    assert at_10ms >= 100 and 20 <= at_50ms <= 21
    s.cancel_task()
    s.step(0.1)
    s.go_to_pose(4.6, 3.9, 0.0)  # the next task seeds the new value (a preemption does not)
    s.step(0.1)
    assert s.behavior_tree.root_blackboard().get("bt_loop_duration") == 50.0


def test_refused_live_sets_change_nothing():
    s = session()
    params = s.bt_navigator.parameters
    for change, reason in [({"bt_loop_duration": 0}, "doesn't comply with integer range"),
                           ({"bt_loop_duration": 2.5}, "Wrong parameter type"),
                           ({"plugin_lib_names": []}, "cannot be set because it is read-only"),
                           ({"odom_topic": " "}, "parameter 'odom_topic': expected a non-empty"),
                           ({"goal_reached_tol": math.nan}, "expected a number, got nan")]:
        result = params.set_parameters_atomically({"global_frame": "odom", **change})
        assert not result.successful and reason in result.reason
        assert params.get_parameter("global_frame") == "map"
        assert s.bt_navigator.context.global_frame == "map"
    assert s.bt_navigator.navigate_to_pose.timer.period_ns == 10_000_000


def test_frames_and_tolerances_reach_the_nodes_context():
    s = session()
    assert params_ok(s, {"goal_reached_tol": 0.6, "transform_tolerance": 0.3})
    assert s.bt_navigator.context.goal_reached_tol == 0.6
    assert s.bt_navigator.context.transform_tolerance == 0.3


def params_ok(s, values) -> bool:
    return s.bt_navigator.parameters.set_parameters_atomically(values).successful


def test_a_default_tree_change_is_checked_then_used_by_the_next_goal(tmp_path):
    s = session()
    nav = s.bt_navigator.navigate_to_pose
    bad = tmp_path / "bad.xml"
    bad.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequencee/></BehaviorTree></root>')
    result = s.bt_navigator.parameters.set_parameters({"default_nav_to_pose_bt_xml": str(bad)})[0]
    assert not result.successful
    assert result.reason.startswith(f"parameter 'default_nav_to_pose_bt_xml': the tree {bad} "
                                    f"does not load: {bad}:1:")
    assert "Sequencee" in result.reason
    assert s.bt_navigator.parameters.get_parameter("default_nav_to_pose_bt_xml") == ""
    s.go_to_pose(4.6, 3.9, 0.0)
    s.step(0.2)
    running = s.behavior_tree
    assert params_ok(s, {"default_nav_to_pose_bt_xml": "navigate_round_robin_recovery.xml"})
    assert s.behavior_tree is running  # the running task keeps its tree
    assert nav.default_tree_file == ROOT / "trees" / "navigate_round_robin_recovery.xml"
    s.cancel_task()
    s.step(0.1)
    s.go_to_pose(4.6, 3.9, 0.0)
    s.step(0.2)
    assert s.behavior_tree_source.endswith("navigate_round_robin_recovery.xml")
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED


def test_always_reload_bt_xml_reads_the_file_for_each_goal(tmp_path):
    tree = tmp_path / "t.xml"
    tree.write_text((ROOT / "trees" / "navigate_w_replanning_and_recovery.xml").read_text())
    s = session()
    assert params_ok(s, {"default_nav_to_pose_bt_xml": str(tree), "always_reload_bt_xml": True})
    s.go_to_pose(4.6, 3.9, 0.0)
    s.step(0.1)
    first = s.behavior_tree
    s.cancel_task()
    s.step(0.1)
    tree.write_text("<root/>")
    s.go_to_pose(4.6, 3.9, 0.0)
    s.step(0.1)
    assert s.get_result() is TaskResult.FAILED and s.behavior_tree is first
    assert "Error loading XML file" in s.current_task.result.error_msg
