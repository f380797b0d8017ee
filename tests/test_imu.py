"""The simulated IMU (core/sim/imu.py, scenario field ``imu``): what it measures at rest, driving
and turning; its noise as the preset says; off by default; and robot_localization with it:
wheel odometry + the IMU's yaw rate beats the wheels alone in yaw under high slip, and
``imu0_remove_gravitational_acceleration`` takes g out of the fused acceleration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.estimation.robot_localization import EkfFilterNode
from core.geometry import Pose2D, normalize_angle
from core.scenario import Scenario, ScenarioError, load_scenario
from core.session import Session
from core.sim.imu import GRAVITY, IMU_NOISE_PRESETS, IMU_RATE_HZ, IMU_TOPIC

START = (1.0, 1.0, 0.0)


def quiet(**kw) -> Scenario:
    return Scenario(**{"navigation": False, "people": False, "start": START,
                       "odometry": "wheel", **kw})


def collect(s: Session, seconds: float) -> list:
    out: list = []
    s.topics.subscribe(IMU_TOPIC, out.append)
    s.run(seconds)
    s.topics.unsubscribe(IMU_TOPIC, out.append)
    return out


def test_off_by_default_and_the_scenario_field_is_checked(tmp_path):
    s = Session(quiet())
    s.run(0.5)
    assert s.imu is None and s.latest(IMU_TOPIC) is None
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nimu: mpu6050\n")
    with pytest.raises(ScenarioError, match=r"bad.yaml:2: field 'imu': expected one of off, ideal"):
        load_scenario(bad)
    off = tmp_path / "off.yaml"
    off.write_text("imu: off\n")  # YAML 1.1 reads off as false: still off
    assert load_scenario(off).imu == "off"
    on = tmp_path / "on.yaml"
    on.write_text("imu: medium\n")
    assert load_scenario(on).imu == "medium"


def test_ideal_imu_at_rest_driving_and_turning():
    s = Session(quiet(imu="ideal", encoder_noise="ideal"))
    rest = collect(s, 1.0)
    assert len(rest) == pytest.approx(IMU_RATE_HZ, abs=1)
    m = rest[-1]
    assert m.header.frame_id == "base_link"
    assert m.linear_acceleration.z == pytest.approx(GRAVITY)  # REP 145: +g at rest
    assert abs(m.linear_acceleration.x) < 1e-6 and abs(m.angular_velocity.z) < 1e-6
    assert m.orientation_covariance[0] > 0 and m.angular_velocity_covariance[8] > 0  # never zero
    # speeding up: the P3DX ramps at 0.3 m/s² (core.sim.p3dx), the accelerometer feels it
    s.send_cmd_vel(0.5, 0.0)
    ramp = collect(s, 0.5)
    assert np.median([r.linear_acceleration.x for r in ramp[5:]]) == pytest.approx(0.3, abs=0.03)
    # a steady turn: yaw rate as the body's, centripetal acceleration v·ω toward the centre (+y)
    for _ in range(40):
        s.send_cmd_vel(0.3, 0.5)
        turn = collect(s, 0.1)
    truth = s.sim.robot.body.angular_velocity
    m = turn[-1]
    assert m.angular_velocity.z == pytest.approx(truth, abs=1e-6)
    assert m.linear_acceleration.y == pytest.approx(0.3 * 0.5, abs=0.02)
    # the on-board heading is the integrated gyro: the true heading change since power-on
    yaw_true = normalize_angle(s.ground_truth_pose().yaw - START[2])
    assert normalize_angle(m.orientation.yaw() - yaw_true) == pytest.approx(0.0, abs=0.02)


@pytest.mark.parametrize("preset", ["low", "medium", "high"])
def test_noise_is_what_the_preset_says(preset):
    noise = IMU_NOISE_PRESETS[preset]
    s = Session(quiet(imu=preset))
    msgs = collect(s, 20.0)
    gz = np.array([m.angular_velocity.z for m in msgs])
    ax = np.array([m.linear_acceleration.x for m in msgs])
    per_sample = math.sqrt(IMU_RATE_HZ)
    # white noise about the bias (the bias hardly moves in 20 s: correlation time 100 s)
    assert np.std(np.diff(gz)) / math.sqrt(2) == pytest.approx(noise.gyro_noise_density * per_sample,
                                                               rel=0.15)
    assert np.std(np.diff(ax)) / math.sqrt(2) == pytest.approx(noise.accel_noise_density * per_sample,
                                                               rel=0.15)
    assert msgs[-1].angular_velocity_covariance[8] == pytest.approx(
        (noise.gyro_noise_density * per_sample) ** 2)
    # the at-rest mean is the bias the model holds, and the heading drifts by it
    assert np.mean(gz) == pytest.approx(s.imu.gyro_bias[2], abs=4 * np.std(gz) / math.sqrt(len(gz)) + 2e-5)
    # the heading's variance grows with time (angle random walk + integrated bias)
    assert msgs[-1].orientation_covariance[8] > msgs[10].orientation_covariance[8]


def test_same_seed_same_measurements():
    a = collect(Session(quiet(imu="high"), seed=3), 2.0)
    b = collect(Session(quiet(imu="high"), seed=3), 2.0)
    assert [m.angular_velocity.z for m in a] == [m.angular_velocity.z for m in b]


WHEEL = [True, True, False, False, False, False, False, False, False,
         False, False, True, False, False, False]


def filter_node(s: Session, name: str, extra: dict) -> EkfFilterNode:
    params = {"frequency": 30.0, "two_d_mode": True, "publish_tf": False,
              "base_link_frame": "base_footprint", "odom0": "/RosAria/pose",
              "odom0_config": WHEEL, "odom0_differential": True, "odom0_queue_size": 10, **extra}
    node = EkfFilterNode(s.topics, s.tf, params, now_ns=s.now_ns, name=name,
                         remappings={"/odometry/filtered": f"/odometry/{name}"})
    s.scheduler.add(node)
    return node


def yaw_error(s: Session, topic: str) -> float:
    est = Pose2D(*START).compose(Pose2D.from_pose(s.latest(topic).pose.pose))
    return math.degrees(abs(normalize_angle(est.yaw - s.ground_truth_pose().yaw)))


def test_wheel_plus_imu_yaw_rate_beats_wheel_alone_under_high_slip():
    s = Session(quiet(imu="low", encoder_noise="high"), seed=1)
    rate = [False] * 11 + [True] + [False] * 3  # imu0: vyaw only
    filter_node(s, "wheel_only", {})
    filter_node(s, "wheel_imu", {"imu0": IMU_TOPIC, "imu0_config": rate, "imu0_queue_size": 10})
    for _ in range(3):  # turns in place, where a P3DX's wheels skid
        s.drive(0.0, 0.8, 4.0)
        s.drive(0.3, 0.0, 2.0)
        s.drive(0.0, -0.6, 3.0)
    wheel, fused = yaw_error(s, "/odometry/wheel_only"), yaw_error(s, "/odometry/wheel_imu")
    assert wheel > 5.0  # the high slip preset loses degrees of heading on these turns
    assert fused < 1.5 and fused < wheel / 5


def test_remove_gravitational_acceleration():
    s = Session(quiet(imu="ideal", encoder_noise="ideal"))
    accel = [False] * 3 + [True] * 3 + [False] * 6 + [True] * 3  # imu0: roll pitch yaw ax ay az
    common = {"two_d_mode": False, "imu0": IMU_TOPIC, "imu0_config": accel, "imu0_queue_size": 10}
    kept = filter_node(s, "with_g", {**common})
    removed = filter_node(s, "without_g", {**common,
                                           "imu0_remove_gravitational_acceleration": True})
    s.run(3.0)
    assert kept.filter.state[14] == pytest.approx(GRAVITY, abs=0.2)  # r_l fuses g as is
    assert abs(removed.filter.state[14]) < 0.05
    assert abs(removed.filter.state[8]) < 0.05  # and so vz does not run away
