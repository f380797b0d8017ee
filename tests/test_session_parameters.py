"""The Session's ``ros2 param``: every node of the session listed with a descriptor for every
parameter; set / get / describe / dump / load round trips; a dump of every node loads back into
a new session with identical values; refusals change nothing (a refused session runs bit for
bit like one nobody touched); robot_state_publisher's and the wheel odometry's parameters act;
scenario overrides and parameter files, with errors naming the scenario's file and line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from core.io.params import ParamsError
from core.nav.actions import TaskResult
from core.parameters import ParameterError, ParameterType
from core.scenario import Scenario, ScenarioError, load_scenario
from core.session import Session
from core.validate import CommandError

ISSUE_NODES = ["/behavior_server", "/bt_navigator", "/controller_server", "/ekf_filter_node",
               "/explore",  # frontier exploration (core/nav/explore.py, issue 12)
               "/global_costmap/global_costmap", "/laser_scan_matcher", "/local_costmap/local_costmap", "/planner_server",
               "/robot_state_publisher", "/smoother_server", "/waypoint_follower", "/wheel_odometry"]
SPEED = "FollowPath.desired_linear_vel"


@pytest.fixture(scope="module")
def lab() -> Session:
    return Session(Scenario(people=False))


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# --- ros2 node list / param list / describe --------------------------------------------------

def test_every_node_of_the_issue_is_listed(lab):
    assert lab.list_nodes() == ISSUE_NODES
    assert Session(Scenario(navigation=False)).list_nodes() == [
        "/bt_navigator", "/ekf_filter_node", "/laser_scan_matcher", "/robot_state_publisher", "/waypoint_follower", "/wheel_odometry"]


def test_every_declared_parameter_of_every_node_has_a_descriptor(lab):
    total = 0
    for node in lab.list_nodes():
        names = lab.list_parameters(node)
        assert names == sorted(names) and names, node
        for name, d, value in zip(names, lab.describe_parameters(node, names),
                                  lab.get_parameters(node, names)):
            assert d.name == name and d.type is not ParameterType.PARAMETER_NOT_SET, (node, name)
            assert d.description, (node, name)
            for r in (*d.floating_point_range, *d.integer_range):  # the value is in its range
                for v in (value if isinstance(value, list) else [value]):
                    assert r.contains(v), (node, name, value, r)
        total += len(names)
    assert total > 250  # Nav2's nodes alone declare some 250


def test_the_non_nav2_nodes_declare_what_their_ros_nodes_do(lab):
    rsp = lab.describe_parameters("/robot_state_publisher",
                                  ["robot_description", "publish_frequency", "ignore_timestamp",
                                   "frame_prefix"])
    assert rsp[0].read_only and rsp[0].type is ParameterType.PARAMETER_STRING
    assert rsp[1].floating_point_range[0].from_value == 0.0
    assert rsp[1].floating_point_range[0].to_value == 1000.0
    assert lab.get_parameters("/robot_state_publisher", ["publish_frequency", "frame_prefix"]) == [20.0, ""]
    urdf = lab.get_parameters("/robot_state_publisher", "robot_description")[0]
    assert urdf == lab.scenario.robot.read_text() and "<robot" in urdf
    odom = lab.get_parameters("/wheel_odometry", ["wheel_radius", "wheel_separation", "odom_frame",
                                                  "base_link_frame", "publish_tf"])
    desc = lab.robot_description
    # odometry: ekf (the default): ekf_filter_node publishes odom → base_footprint, not the wheels
    assert odom == [desc.wheel_radius, desc.wheel_separation, "odom", "base_footprint", False]
    assert lab.list_parameters("/controller_server", ["FollowPath"])[:2] == [
        "FollowPath.allow_reversing", "FollowPath.approach_velocity_scaling_dist"]


def test_unknown_nodes_and_names_are_refused_with_the_closest(lab):
    with pytest.raises(CommandError, match=r"get_parameters: no node '/controler_server' "
                                           r"\(did you mean '/controller_server'\?\)"):
        lab.get_parameters("/controler_server", [SPEED])
    with pytest.raises(CommandError, match=r"describe_parameters: node '/controller_server' has no "
                                           r"parameter 'FollowPath.desired_speed'"):
        lab.describe_parameters("controller_server", ["FollowPath.desired_speed"])
    with pytest.raises(CommandError, match="set_parameters: values must be a mapping"):
        lab.set_parameters("/controller_server", [SPEED, 0.3])
    result = lab.set_parameters_atomically("/controller_server", {"FollowPath.desired_sped": 0.3})
    assert not result.successful and "did you mean 'FollowPath.desired_linear_vel'" in result.reason


# --- set / get / describe / dump / load -------------------------------------------------------

def test_set_get_describe_dump_load_round_trip(tmp_path):
    s = Session(Scenario(people=False))
    results = s.set_parameters("/controller_server", {SPEED: 0.3, "FollowPath.lookahead_dist": 0.5,
                                                      "FollowPath.min_lookahead_dist": "x"})
    assert [r.successful for r in results] == [True, True, False]  # each on its own
    assert s.get_parameters("/controller_server", [SPEED, "FollowPath.lookahead_dist"]) == [0.3, 0.5]
    assert s.nav.controller_server.controllers["FollowPath"].params.desired_linear_vel == 0.3
    assert s.set_parameters_atomically("/wheel_odometry", {"publish_tf": False, "wheel_radius": 0.1}).successful
    assert s.wheel_odometry.params.publish_tf is False and s.wheel_odometry.params.wheel_radius == 0.1
    dumped = s.dump_parameters("/controller_server")
    doc = yaml.safe_load(dumped)  # Nav2's layout: node, ros__parameters, nested plugin names
    assert doc["controller_server"]["ros__parameters"]["FollowPath"]["desired_linear_vel"] == 0.3
    fresh = Session(Scenario(people=False))
    path = write(tmp_path, "controller.yaml", dumped)
    results = fresh.load_parameters(path)
    assert [(r.node, r.result.successful, r.undeclared) for r in results] == [
        ("/controller_server", True, [])]
    assert fresh.parameters.node("/controller_server").values() == s.parameters.node("/controller_server").values()
    assert fresh.dump_parameters("/controller_server") == dumped


def test_a_dump_of_every_node_starts_an_identical_session(tmp_path):
    s = Session(Scenario(people=False))
    s.set_parameters_atomically("/controller_server", {SPEED: 0.35})
    s.set_parameters_atomically("/local_costmap/local_costmap", {"inflation_layer.inflation_radius": 0.4})
    s.set_parameters_atomically("/robot_state_publisher", {"publish_frequency": 50.0})
    s.set_parameters_atomically("/wheel_odometry", {"twist_covariance_diagonal": [1e-4] * 6})
    files = [write(tmp_path, node.strip("/").replace("/", "_") + ".yaml", s.dump_parameters(node))
             for node in s.list_nodes()]
    again = Session(Scenario(people=False, parameter_files=files))
    assert again.warnings == []
    for node in s.list_nodes():
        assert again.parameters.node(node).values() == s.parameters.node(node).values(), node


def test_load_reports_undeclared_names_with_file_line_and_the_closest(tmp_path, lab):
    path = write(tmp_path, "p.yaml", "robot_state_publisher:\n  ros__parameters:\n"
                                     "    publish_frequncy: 30.0\n    frame_prefix: ''\n")
    (result,) = lab.load_parameters(path)
    assert result.node == "/robot_state_publisher" and result.result.successful
    assert result.undeclared == [f"{path}:3: node '/robot_state_publisher' has no parameter "
                                 f"'publish_frequncy' (did you mean 'publish_frequency'?)"]
    bad = write(tmp_path, "bad.yaml", "wheel_odometry:\n  ros__parameters:\n    publish_tf: [\n")
    with pytest.raises(ParamsError, match=f"{bad}:"):
        lab.load_parameters(bad)
    refused = write(tmp_path, "r.yaml", "wheel_odometry:\n  ros__parameters:\n"
                                        "    wheel_radius: 0.2\n    odom_frame: 7\n")
    (result,) = lab.load_parameters(refused)  # one atomic set per node: nothing of it applies
    assert not result.result.successful and "odom_frame" in result.result.reason
    assert lab.get_parameters("/wheel_odometry", "wheel_radius") == [lab.robot_description.wheel_radius]


# --- refusals change nothing -----------------------------------------------------------------

REFUSALS = [
    ("/controller_server", {SPEED: "fast"}, "Wrong parameter type"),
    ("/controller_server", {SPEED: 11.0}, "doesn't comply with floating point range"),
    ("/controller_server", {SPEED: 0.4, "FollowPath.max_linear_vel": 0.3}, "max_linear_vel"),
    ("/robot_state_publisher", {"robot_description": "<robot/>"}, "read-only"),
    ("/robot_state_publisher", {"publish_frequency": -1.0}, "floating point range"),
    ("/wheel_odometry", {"wheel_radius": 0.09, "pose_covariance_diagonal": [0.1, 0.1]},
     "expected six variances, got 2"),
    ("/wheel_odometry", {"wheel_radius": math.nan}, "expected a number, got nan"),
    ("/wheel_odometry", {"odom_frame": "odom", "wheel_radius": 0.0}, "floating point range"),
    ("/global_costmap/global_costmap", {"inflation_layer.inflation_radius": 0.5, "resolution": 0.1},
     "cannot change to 0.1 while running"),
    ("/bt_navigator", {"bt_loop_duration": "abc"}, "Wrong parameter type"),
]


def drive_to_goal(s: Session, refuse: bool) -> list[tuple[float, float, float]]:
    s.go_to_pose(4.6, 1.2, 0.0)
    poses = []
    for k in range(60):
        if refuse and k < len(REFUSALS):
            node, values, reason = REFUSALS[k]
            before = s.parameters.node(node).values()
            result = s.set_parameters_atomically(node, values)
            assert not result.successful and reason in result.reason, (values, result.reason)
            assert s.parameters.node(node).values() == before
        s.step(0.25)
        pose = s.ground_truth_pose()
        poses.append((pose.x, pose.y, pose.yaw))
    return poses


def test_refused_sets_leave_a_running_navigation_exactly_as_it_was():
    untouched = Session(Scenario(people=False, seed=4))
    refused = Session(Scenario(people=False, seed=4))
    before = {n: refused.parameters.node(n).values() for n in refused.list_nodes()}
    assert drive_to_goal(refused, refuse=True) == drive_to_goal(untouched, refuse=False)  # bit for bit
    assert {n: refused.parameters.node(n).values() for n in refused.list_nodes()} == before
    assert refused.run_until_complete(60) is TaskResult.SUCCEEDED


# --- what the non-Nav2 nodes do with their parameters ----------------------------------------

def wheel_tf_stamps(s: Session, seconds: float) -> list[float]:
    stamps: list[float] = []
    s.topics.subscribe_with_info("/tf", lambda msg, info: stamps.extend(
        t.header.stamp.nanoseconds() * 1e-9 for t in msg.transforms
        if info.publisher == "robot_state_publisher" and t.child_frame_id.endswith("right_wheel")))
    s.run(seconds)
    return stamps


def test_publish_frequency_limits_the_wheel_transforms_as_rsp_does():
    s = Session(Scenario(people=False, navigation=False))
    assert len(wheel_tf_stamps(s, 2.0)) == 20  # joint states at 10 Hz, below the 20 Hz limit
    assert s.set_parameters_atomically("/robot_state_publisher", {"publish_frequency": 4.0}).successful
    stamps = wheel_tf_stamps(s, 2.0)
    assert len(stamps) == 7 and np.allclose(np.diff(stamps), 0.3)  # the first message 0.25 s on
    assert s.set_parameters_atomically("/robot_state_publisher", {"ignore_timestamp": True}).successful
    assert len(wheel_tf_stamps(s, 2.0)) == 20


def test_frame_prefix_republishes_the_robot_frames():
    s = Session(Scenario(people=False, navigation=False))
    assert s.set_parameters_atomically("/robot_state_publisher", {"frame_prefix": "p3dx/"}).successful
    s.run(0.2)
    assert s.tf.can_transform("p3dx/base_link", "p3dx/laser")
    assert s.tf.can_transform("base_link", "laser")  # as in ROS, the old static frames stay


def test_wheel_odometry_parameters_change_the_published_odometry():
    s = Session(Scenario(people=False, navigation=False, encoder_noise="ideal", start=(1.0, 1.0, 0.0)))
    s.send_cmd_vel(0.3, 0.0)
    s.run(1.0)
    x0 = s.latest("/RosAria/pose").pose.pose.position.x
    covariance = [1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 4e-3]
    radius = s.robot_description.wheel_radius
    assert s.set_parameters_atomically("/wheel_odometry", {"wheel_radius": 2 * radius,
                                                           "pose_covariance_diagonal": covariance,
                                                           "pose_covariance_per_metre": [0.0] * 6}).successful
    truth0 = s.ground_truth_pose().x
    for _ in range(5):
        s.send_cmd_vel(0.3, 0.0)
        s.run(0.5)
    odom = s.latest("/RosAria/pose")
    moved_odom, moved_true = odom.pose.pose.position.x - x0, s.ground_truth_pose().x - truth0
    assert moved_odom == pytest.approx(2 * moved_true, rel=0.1)  # twice the radius, twice the way
    assert [odom.pose.covariance[i * 7] for i in range(6)] == covariance


# --- scenario overrides and parameter files --------------------------------------------------

def test_scenario_overrides_and_parameter_files_apply_in_order(tmp_path):
    params = write(tmp_path, "params/slow.yaml",
                   "controller_server:\n  ros__parameters:\n    FollowPath:\n"
                   "      desired_linear_vel: 0.25\n      lookahead_dist: 0.5\n"
                   "/**:\n  ros__parameters:\n    use_sim_time: true\n")
    scenario = write(tmp_path, "s.yaml", (
        "people: false\nparameter_files: [params/slow.yaml]\nparameters:\n"
        "  controller_server:\n    FollowPath.desired_linear_vel: 0.3\n"
        "  /robot_state_publisher:\n    publish_frequency: 50\n"
        "  local_costmap/local_costmap:\n    inflation_layer: {inflation_radius: 0.4}\n"
        "    resolution: 0.1\n"))
    s = Session(scenario)
    assert s.get_parameters("/controller_server", [SPEED, "FollowPath.lookahead_dist"]) == [0.3, 0.5]
    assert s.get_parameters("/robot_state_publisher", "publish_frequency") == [50.0]
    local = s.parameters.node("/local_costmap/local_costmap")
    assert local.get_parameters(["inflation_layer.inflation_radius", "resolution"]) == [0.4, 0.1]
    assert s.nav.local_costmap.costmap.resolution == 0.1  # set before it was built
    assert s.warnings == []
    loaded = load_scenario(scenario)
    assert loaded.parameter_files == [params.resolve()]
    assert loaded.parameters["local_costmap/local_costmap"] == {
        "inflation_layer.inflation_radius": 0.4, "resolution": 0.1}


@pytest.mark.parametrize("text, error, message", [
    ("parameters:\n  controller_server:\n    FollowPath.desired_linear_vel: fast\n", ParameterError,
     "{path}:3: node '/controller_server': parameter 'FollowPath.desired_linear_vel' could not be "
     "set: Wrong parameter type"),
    ("parameters:\n  controller_server:\n    FollowPath.desired_linear_vel: 20.0\n", ParameterError,
     "{path}:3: node '/controller_server': parameter 'FollowPath.desired_linear_vel' could not be "
     "set: Parameter {{FollowPath.desired_linear_vel}} doesn't comply with floating point range"),
    ("seed: 1\nparameters:\n  controler_server:\n    x: 1\n", ScenarioError,
     "{path}:3: field 'parameters.controler_server': no node '/controler_server' in this session "
     "(did you mean '/controller_server'?)"),
    ("parameters:\n  controller_server:\n    FollowPath:\n      desired_linear_velocity: 0.3\n",
     ScenarioError, "{path}:4: field 'parameters.controller_server.FollowPath.desired_linear_velocity': "
     "node '/controller_server' has no parameter 'FollowPath.desired_linear_velocity' (did you mean "
     "'FollowPath.desired_linear_vel'?)"),
    ("parameters:\n  wheel_odometry:\n    pose_covariance_diagonal: [1, a]\n", ScenarioError,
     "{path}:3: field 'parameters.wheel_odometry.pose_covariance_diagonal': expected a parameter "
     "value: bool, integer, double, string, or a non-empty list of one of those, got [1, 'a']"),
    ("parameters:\n  wheel_odometry: 3\n", ScenarioError,
     "{path}:2: field 'parameters.wheel_odometry': expected a mapping of parameter names to values, got 3"),
    ("parameters: [1]\n", ScenarioError,
     "{path}:1: field 'parameters': expected a mapping of node names to their parameters"),
    ("parameter_files: [a.yaml, 3]\n", ScenarioError,
     "{path}:1: field 'parameter_files[1]': expected a file path, got 3"),
    ("parameter_files: [missing.yaml]\n", ParamsError, "missing.yaml: file not found"),
])
def test_scenario_parameter_errors_name_the_scenario_file_and_line(tmp_path, text, error, message):
    path = write(tmp_path, "s.yaml", text)
    with pytest.raises(error) as err:
        Session(path)
    assert message.format(path=path) in str(err.value), str(err.value)


def test_overrides_of_a_scenario_built_in_code():
    s = Session(Scenario(people=False, parameters={"wheel_odometry": {"publish_tf": False},
                                                   "/controller_server": {"FollowPath": {"desired_linear_vel": 0.2}}}))
    assert s.get_parameters("/wheel_odometry", "publish_tf") == [False]
    assert s.get_parameters("/controller_server", SPEED) == [0.2]
    with pytest.raises(ScenarioError, match=r"scenario: field 'parameters.wheel_odometry.publish_tf': "
                                            r"expected a parameter value"):
        Session(Scenario(parameters={"wheel_odometry": {"publish_tf": None}}))
    s.reset()  # a reset starts again from the scenario's values
    assert s.get_parameters("/controller_server", SPEED) == [0.2]
