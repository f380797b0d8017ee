"""The session's odometry (scenario field ``odometry``): by default ekf_filter_node fuses the
wheel odometry and the laser scan matcher and publishes odom → base_footprint; every mode; the
``ekf`` file refused with file:line; live sets of the filter's inputs."""

from __future__ import annotations

import math

import pytest

from core.geometry import Pose2D, normalize_angle
from core.io.params import ParamsError
from core.messages import Time
from core.parameters import ParameterError
from core.scenario import Scenario, ScenarioError, load_scenario
from core.session import Session
from core.validate import CommandError

START = (1.0, 1.0, 0.0)


def quiet(**kw) -> Scenario:
    return Scenario(**{"navigation": False, "people": False, "start": START, **kw})


def error_of(s: Session, topic: str, start: Pose2D) -> tuple[float, float]:
    """Position and yaw error of ``topic``'s pose (odom frame, anchored at the true start)."""
    est = start.compose(Pose2D.from_pose(s.latest(topic).pose.pose))
    truth = s.ground_truth_pose()
    return math.hypot(est.x - truth.x, est.y - truth.y), abs(normalize_angle(est.yaw - truth.yaw))


def test_default_session_fuses_and_the_ekf_publishes_odom_to_base():
    s = Session(quiet())
    assert s.scenario.odometry == "ekf"
    s.drive(0.4, 0.0, 2.0)
    frames = s.tf.frames()
    assert frames["base_footprint"].parent == "odom"
    assert frames["base_footprint"].broadcaster == "ekf_filter_node"
    # published when a newer measurement was fused (r_l does not republish an older stamp):
    # every wheel and every scan message, 10 Hz each
    assert s.topics.message_count("/odometry/filtered") >= 19
    assert s.topics.message_count("/laser_odom") >= 19  # each scan at 10 Hz
    assert s.latest("/accel/filtered") is not None
    assert s.get_parameters("/wheel_odometry", ["publish_tf"]) == [False]
    assert {"/ekf_filter_node", "/laser_scan_matcher"} <= set(s.list_nodes())
    odom = s.latest("/odometry/filtered")
    assert odom.header.frame_id == "odom" and odom.child_frame_id == "base_footprint"
    tf = s.tf.lookup_transform("odom", "base_footprint", Time())
    assert tf.transform.translation.x == pytest.approx(odom.pose.pose.position.x)
    assert s.warnings == []


def test_fused_error_is_below_the_wheel_odometry_after_a_drive_with_medium_slip():
    s = Session(quiet(encoder_noise="medium", seed=3))
    start = s.ground_truth_pose()
    for v, w, t in ((0.5, 0.0, 6.0), (0.0, 0.8, 2.0), (0.5, 0.1, 6.0), (0.0, -0.8, 2.0),
                    (0.5, 0.0, 4.0)):
        s.drive(v, w, t)
    s.run(1.0)
    wheel, fused = error_of(s, "/RosAria/pose", start), error_of(s, "/odometry/filtered", start)
    assert wheel[0] > 0.1  # medium slip drifts (tests/test_encoder_slip.py)
    assert fused[0] < 0.5 * wheel[0] and fused[0] < 0.1


@pytest.mark.parametrize("mode, broadcaster, topic", [
    ("ekf", "ekf_filter_node", "/odometry/filtered"),
    ("ukf", "ukf_filter_node", "/odometry/filtered"),
    ("wheel", "wheel_odometry", "/RosAria/pose"),
    ("lidar", "laser_scan_matcher", "/laser_odom"),
    ("ground_truth", "ground_truth_odometry", "/odom/ground_truth"),
])
def test_each_odometry_mode_has_one_publisher_of_odom_to_base(mode, broadcaster, topic):
    s = Session(quiet(odometry=mode, encoder_noise="ideal"))
    s.drive(0.4, 0.3, 2.0)
    assert s.tf.frames()["base_footprint"].broadcaster == broadcaster
    assert s.odometry.odom_topic == topic
    # localization: ground_truth corrects whatever the odometry says: map → base is the truth
    base = Pose2D.from_transform(s.tf.lookup_transform("map", "base_footprint", Time()).transform)
    truth = s.ground_truth_pose()
    assert math.hypot(base.x - truth.x, base.y - truth.y) < 0.03
    filters = {"ekf": "/ekf_filter_node", "ukf": "/ukf_filter_node"}
    assert (filters.get(mode) in s.list_nodes()) if mode in filters else (
        "/ekf_filter_node" not in s.list_nodes())
    assert ("/laser_scan_matcher" in s.list_nodes()) == (mode in ("ekf", "ukf", "lidar"))


def test_scenario_fields_are_checked_with_file_and_line(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("name: x\nodometry: kalman\n")
    with pytest.raises(ScenarioError, match=r"s\.yaml:2: field 'odometry': expected one of ekf, "
                                            r"ukf, wheel, lidar, ground_truth, got 'kalman'"):
        load_scenario(path)
    path.write_text("name: x\nekf: missing.yaml\n")
    with pytest.raises(ScenarioError, match=r"s\.yaml:2: field 'ekf': expected a ROS 2 parameter "
                                            r"file, got '.*missing\.yaml' \(no such file\)"):
        Session(load_scenario(path))


def test_a_bad_ekf_file_is_refused_with_its_line(tmp_path):
    bad = tmp_path / "ekf.yaml"
    bad.write_text("ekf_filter_node:\n  ros__parameters:\n    frequency: 30.0\n"
                   "    odom0: /RosAria/pose\n    odom0_config: [true, true]\n")
    with pytest.raises(ParameterError, match=r"ekf\.yaml:5.*odom0_config.*15"):
        Session(quiet(ekf=bad))
    bad.write_text("ekf_filter_node:\n  ros__parameters:\n    frequency: [1\n")
    with pytest.raises(ParamsError, match=r"ekf\.yaml:\d"):
        Session(quiet(ekf=bad))


def test_live_set_of_an_input_changes_what_is_fused_and_a_refusal_changes_nothing():
    s = Session(quiet(encoder_noise="ideal"))
    s.drive(0.0, 0.8, 1.0)
    bad = s.set_parameters_atomically("/ekf_filter_node", {"odom1_config": [True] * 3})
    assert not bad.successful and "odom1_config" in bad.reason and "15" in bad.reason
    assert s.get_parameters("/ekf_filter_node", ["odom1_config"])[0][11] is True  # unchanged
    s.drive(0.0, 0.8, 1.0)  # the filter runs on
    assert s.latest("/odometry/filtered").header.stamp.nanoseconds() > 1.5e9
    s.run(1.0)  # stopped: the filter's yaw rate is back to zero
    # nothing fuses yaw or its rate any more: the filter's yaw rate stays at zero
    none = [True, True, True] + [False] * 12
    assert s.set_parameters_atomically("/ekf_filter_node", {"odom0_config": none,
                                                            "odom1_config": none}).successful
    assert not s.odometry.filter.inputs["odom0"].update_vector[11]
    before = s.odometry.filter.filter.state[5]
    s.drive(0.0, 0.8, 2.0)
    turned_true = 1.6
    assert abs(normalize_angle(s.odometry.filter.filter.state[5] - before)) < 0.5 * turned_true


def test_set_filter_pose_and_reset_filter():
    s = Session(quiet())
    s.drive(0.4, 0.0, 1.0)
    s.set_filter_pose(2.0, -1.0, 0.5)
    state = s.odometry.filter.filter.state
    assert list(state[[0, 1, 5]]) == pytest.approx([2.0, -1.0, 0.5])
    # the scan matcher's absolute x, y (odom1, not differential) pull the estimate back at
    # once, as in robot_localization; the yaw, fused only as a rate, keeps the new value
    s.run(0.3)
    odom = s.latest("/odometry/filtered")
    lidar_x = s.latest("/laser_odom").pose.pose.position.x
    assert odom.pose.pose.position.x == pytest.approx(lidar_x, abs=0.05)
    assert odom.pose.pose.orientation.yaw() == pytest.approx(0.5, abs=0.02)
    s.reset_filter()
    assert not s.odometry.filter.filter.initialized
    s.run(0.3)
    assert s.odometry.filter.filter.initialized  # the next measurement initialises again
    with pytest.raises(CommandError, match="set_filter_pose: odometry 'wheel' runs no filter"):
        Session(quiet(odometry="wheel")).set_filter_pose(0.0, 0.0, 0.0)


def test_ekf_panel_applies_the_process_noise_diagonal_and_refuses_a_bad_one():
    from app.server import Workbench

    wb = Workbench(Session(quiet()), port=0)
    try:
        panel, s = wb.ekf_panel, wb.session
        assert panel.process_noise.value.startswith("0.05, 0.05, 0.06")
        panel.process_noise.value = ", ".join(["0.1"] * 14)
        panel.request_apply()
        s.apply_pending()
        assert "expected 15 numbers" in panel.note.content  # beside the field; nothing sent
        assert s.get_parameters("/ekf_filter_node", ["process_noise_covariance"])[0][0] == 0.05
        panel.process_noise.value = ", ".join(["0.1"] * 15)
        panel.inputs["odom1"].boxes[11].value = False
        panel.request_apply()
        s.apply_pending()
        assert "applied odom1_config, process_noise_covariance" in panel.result.content
        assert s.odometry.filter.filter.process_noise[0, 0] == 0.1
        assert not s.odometry.filter.inputs["odom1"].update_vector[11]
        s.run(0.5)
        wb.ekf_panel.refresh(s)
        assert panel.samples and panel.samples[-1][3] < 0.05  # fused position error, m
    finally:
        wb.stop()
