"""A/B: a second robot_localization filter on the same inputs (Session.set_ab_filter,
core.estimation.odometry_stack), and the live encoder-noise switch (Session.set_encoder_noise)."""

from __future__ import annotations

import math

import pytest

from core.geometry import Pose2D
from core.scenario import Scenario
from core.session import Session
from core.sim.encoders import ENCODER_NOISE_PRESETS
from core.validate import CommandError

START = (1.0, 1.0, 0.0)
A, B = "/ekf_filter_node", "/ekf_filter_node_b"


def quiet(**kw) -> Scenario:
    return Scenario(**{"navigation": False, "people": False, "start": START, **kw})


def position(msg) -> tuple[float, float]:
    p = msg.pose.pose.position
    return p.x, p.y


def test_b_with_no_overrides_tracks_a_and_publishes_no_tf():
    s = Session(quiet())
    assert B not in s.list_nodes() and s.latest("/odometry/filtered_b") is None  # off by default
    node = s.set_ab_filter(True)
    assert node.name == "ekf_filter_node_b" and B in s.list_nodes()
    assert s.get_parameters(B, ["publish_tf"])[0] is False
    s.drive(0.4, 0.3, 3.0)
    a, b = position(s.latest("/odometry/filtered")), position(s.latest("/odometry/filtered_b"))
    assert math.dist(a, b) < 1e-3  # same inputs, same configuration: the same estimate
    assert s.tf.frames()["base_footprint"].broadcaster == "ekf_filter_node"  # A's TF only


def test_b_with_its_own_configuration_differs_on_identical_data():
    s = Session(quiet(encoder_noise="high"), seed=2)
    config = list(s.get_parameters(A, ["odom1_config"])[0])
    config[0] = config[1] = False  # B ignores the scan matcher's position: wheels decide x, y
    s.set_ab_filter(True, {"odom1_config": config})
    assert s.get_parameters(B, ["odom1_config"])[0] == config
    assert s.get_parameters(A, ["odom1_config"])[0] != config  # A untouched
    s.drive(0.4, 0.6, 8.0)
    truth = s.ground_truth_pose()
    errors = {}
    for topic in ("/odometry/filtered", "/odometry/filtered_b"):
        est = Pose2D(*START).compose(Pose2D.from_pose(s.latest(topic).pose.pose))
        errors[topic] = math.hypot(est.x - truth.x, est.y - truth.y)
    assert errors["/odometry/filtered_b"] > errors["/odometry/filtered"] + 0.005, errors


@pytest.mark.parametrize("overrides, reason", [
    ({"odom0_pose_rejection_threshold": -2.0}, "odom0_pose_rejection_threshold"),
    ({"no_such_parameter": 1}, "has no parameter 'no_such_parameter'"),
    ({"publish_tf": True}, "never publishes TF"),
    ({"process_noise_covariance": [1.0, 2.0]}, "process_noise_covariance"),
])
def test_a_bad_override_is_refused_and_changes_nothing(overrides, reason):
    s = Session(quiet())
    with pytest.raises(CommandError, match=reason):
        s.set_ab_filter(True, overrides)
    assert B not in s.list_nodes()  # nothing built
    s.set_ab_filter(True)
    s.run(0.5)
    before = s.get_parameters(B, ["odom0_pose_rejection_threshold"])[0]
    with pytest.raises(CommandError, match=reason):
        s.set_ab_filter(True, overrides)
    assert s.get_parameters(B, ["odom0_pose_rejection_threshold"])[0] == before
    count = s.topics.message_count("/odometry/filtered_b")
    s.run(0.5)
    assert s.topics.message_count("/odometry/filtered_b") > count  # B runs on


def test_disable_stops_b_and_enable_applies_new_overrides_through_the_parameter_system():
    s = Session(quiet())
    s.set_ab_filter(True)
    s.run(0.5)
    s.set_ab_filter(False)
    count = s.topics.message_count("/odometry/filtered_b")
    s.run(1.0)
    assert s.topics.message_count("/odometry/filtered_b") == count
    assert s.scheduler.get("ekf_filter_node_b") is None
    s.set_ab_filter(True, {"odom0_twist_rejection_threshold": 5.0})
    assert s.get_parameters(B, ["odom0_twist_rejection_threshold"])[0] == 5.0
    s.run(1.0)
    assert s.topics.message_count("/odometry/filtered_b") > count
    # B is a node like any other: ros2 param set / dump reach it
    assert s.set_parameters(B, {"two_d_mode": False})[0].successful
    assert "ekf_filter_node_b:" in s.dump_parameters(B)
    assert s.get_parameters(A, ["two_d_mode"])[0] is True
    with pytest.raises(CommandError, match="enabled must be true or false"):
        s.set_ab_filter("yes")


def test_ab_needs_a_filter():
    s = Session(quiet(odometry="wheel"))
    with pytest.raises(CommandError, match="runs no filter"):
        s.set_ab_filter(True)


def test_set_encoder_noise_switches_the_preset_live():
    s = Session(quiet(encoder_noise="ideal"))
    assert s.encoder_noise == "ideal"
    s.set_encoder_noise("high")
    assert s.sim.encoders.noise is ENCODER_NOISE_PRESETS["high"] and s.encoder_noise == "high"
    s.drive(0.3, 0.5, 2.0)  # runs on with the new errors
    with pytest.raises(CommandError, match="one of ideal, low, medium, high"):
        s.set_encoder_noise("extreme")
    assert s.encoder_noise == "high"


def test_b_can_be_a_ukf_beside_the_ekf():
    s = Session(quiet())
    with pytest.raises(CommandError, match="kind must be one of ekf, ukf"):
        s.set_ab_filter(True, kind="particle")
    node = s.set_ab_filter(True, kind="ukf")
    assert node.name == "ukf_filter_node_b" and "/ukf_filter_node_b" in s.list_nodes()
    assert s.get_parameters("/ukf_filter_node_b", ["alpha"])[0] > 0  # the UKF's own parameters
    s.drive(0.4, 0.3, 3.0)
    a, b = position(s.latest("/odometry/filtered")), position(s.latest("/odometry/filtered_b"))
    assert 0 < math.dist(a, b) < 0.05  # two filters, one answer within centimetres
    with pytest.raises(CommandError, match="kind is fixed"):
        s.set_ab_filter(True, kind="ekf")
    assert s.set_ab_filter(True) is node  # None: the kind it has
