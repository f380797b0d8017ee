"""The EKF tab's newer tools without a browser: raw YAML (dump / load semantics, refusals as
``line N: field 'name': reason``), the A/B editor, the encoder-noise picker, the zero-covariance
explanation, and the scene's trails and 3σ ellipse (app/ekf_overlays.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.ekf_overlays import (ELLIPSE_SIGMAS, TRAIL_POINTS, ellipse_segments, trail_segments)
from app.ekf_panel import named_parameter, yaml_problem, zero_covariance_note
from core.messages import Odometry
from core.scenario import Scenario
from core.session import Session

START = (1.0, 1.0, 0.0)
A = "/ekf_filter_node"


@pytest.fixture
def workbench():
    from app.server import Workbench

    wb = Workbench(Session(Scenario(navigation=False, people=False, start=START)), port=0)
    yield wb
    wb.stop()


def test_ellipse_is_the_covariance_at_three_sigma_turned_into_the_map():
    cov = np.array([[0.04, 0.0], [0.0, 0.01]])  # σx 0.2 m, σy 0.1 m in odom
    seg = ellipse_segments(2.0, 3.0, cov, yaw=math.pi / 2)
    pts = seg[:, 0, :2] - (2.0, 3.0)
    # odom's x is map's y after a quarter turn: the long axis (3σ = 0.6 m) lies along map y
    assert np.max(np.abs(pts[:, 1])) == pytest.approx(ELLIPSE_SIGMAS * 0.2, rel=1e-3)
    assert np.max(np.abs(pts[:, 0])) == pytest.approx(ELLIPSE_SIGMAS * 0.1, rel=1e-3)
    assert trail_segments(np.array([[0, 0], [1, 0], [1, 1]])).shape == (2, 2, 3)
    assert trail_segments(np.zeros((1, 2))).shape == (1, 2, 3)


def test_zero_covariance_note_says_why_fusion_breaks():
    msg = Odometry()
    config = [True, True, False, False, False, False, False, False, False, False, False, True,
              False, False, False]
    note = zero_covariance_note("odom0", config, msg)
    assert "odom0's pose and twist covariance is all zeros" in note and "1e-9" in note
    msg.pose.covariance[0] = msg.pose.covariance[7] = 0.01
    msg.twist.covariance[35] = 0.01
    assert zero_covariance_note("odom0", config, msg) == ""
    assert zero_covariance_note("odom0", [False] * 15, Odometry()) == ""  # nothing fused


def test_yaml_messages_name_lines_not_temporary_files():
    assert yaml_problem("/tmp/x/ekf.yaml:12: bad", "/tmp/x/ekf.yaml") == "line 12: bad"
    assert named_parameter("Parameter {odom0_config} is wrong", ["odom0", "odom0_config"]) == "odom0_config"


def test_raw_yaml_applies_as_ros2_param_load_and_a_refusal_names_line_and_field(workbench):
    panel, s = workbench.ekf_panel, workbench.session
    text = panel.yaml.value
    assert text == s.dump_parameters(A)  # ros2 param dump
    line = next(i for i, l in enumerate(text.splitlines(), 1) if "odom1_pose_rejection_threshold" in l)
    bad = text.replace("odom1_pose_rejection_threshold: 1.7976931348623157e+308",
                       "odom1_pose_rejection_threshold: -2.0")
    assert bad != text
    assert panel.apply_yaml(bad) is False
    assert (f"line {line}: field 'odom1_pose_rejection_threshold': Parameter "
            f"{{odom1_pose_rejection_threshold}} doesn't comply") in panel.yaml_result.content
    assert "/tmp" not in panel.yaml_result.content
    count = s.topics.message_count("/odometry/filtered")
    s.run(0.5)
    assert s.topics.message_count("/odometry/filtered") > count  # the filter runs on
    assert panel.apply_yaml("ekf_filter_node:\n  ros__parameters:\n    two_d_mode: [1, 2\n") is False
    assert panel.yaml_result.content.startswith("refused, nothing changed: line ")
    assert panel.apply_yaml(text.replace("two_d_mode: true", "two_d_mode: false")) is True
    assert s.get_parameters(A, ["two_d_mode"])[0] is False and panel.two_d_mode.value is False


def test_ab_editor_starts_b_with_its_changes_and_plots_it(workbench):
    panel, s = workbench.ekf_panel, workbench.session
    panel.b_editor.inputs["odom1"].boxes[11].value = False  # B: no lidar yaw rate
    panel.ab_enabled.value = True
    s.apply_pending()
    assert s.odometry.ab_enabled and "runs with odom1_config" in panel.b_result.content
    assert s.get_parameters("/ekf_filter_node_b", ["odom1_config"])[0][11] is False
    assert s.get_parameters(A, ["odom1_config"])[0][11] is True
    assert "/ekf_filter_node_b" in panel.yaml_node.options
    s.drive(0.3, 0.4, 3.0)
    for _ in range(30):
        panel.refresh(s)
        s.step(0.05)
    assert math.isfinite(panel.samples[-1][10])  # B's position error is sampled
    assert len(panel.overlays.trails["B"]) > 3 and len(panel.overlays.trails["fused"]) > 3
    assert all(len(t) <= TRAIL_POINTS for t in panel.overlays.trails.values())
    assert all(r > 0 for r in panel.overlays.ellipse_radii)
    # a bad value for B is refused beside its input, B runs on unchanged
    panel.b_editor.inputs["odom1"].thresholds["pose_rejection_threshold"].value = "-1"
    panel._apply_b(panel.b_editor.shown())
    assert "refused" in panel.b_editor.inputs["odom1"].note.content
    assert s.get_parameters("/ekf_filter_node_b", ["odom1_pose_rejection_threshold"])[0] > 1e300
    panel.ab_enabled.value = False
    s.apply_pending()
    assert not s.odometry.ab_enabled


def test_encoder_picker_and_zero_covariance_in_the_panel(workbench):
    panel, s = workbench.ekf_panel, workbench.session
    assert panel.encoder_noise.value == s.encoder_noise == "low"
    panel.encoder_noise.value = "high"
    s.apply_pending()
    assert s.encoder_noise == "high" and "high" in panel.encoder_note.content
    s.run(0.5)
    panel._check_zeros(s)
    assert panel.inputs["odom0"].zeros.content == ""  # navlab's wheel odometry has covariances
    s.set_parameters("/wheel_odometry", {"pose_covariance_diagonal": [0.0] * 6,
                                         "pose_covariance_per_metre": [0.0] * 6})  # RosAria's
    s.run(0.5)
    panel._check_zeros(s)
    assert "odom0's pose covariance is all zeros" in panel.inputs["odom0"].zeros.content


def test_ab_editor_can_run_a_ukf_beside_the_ekf(workbench):
    panel, s = workbench.ekf_panel, workbench.session
    assert panel.b_kind.value == "ekf"
    panel.b_kind.value = "ukf"
    panel.ab_enabled.value = True
    s.apply_pending()
    assert s.odometry.filter_b.name == "ukf_filter_node_b", panel.b_result.content
    assert panel.b_name == "/ukf_filter_node_b" and panel.b_kind.disabled
    assert "/ukf_filter_node_b" in panel.yaml_node.options
    s.run(1.0)
    panel.refresh(s)
    assert math.isfinite(panel.samples[-1][10])
