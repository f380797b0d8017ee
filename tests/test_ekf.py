"""robot_localization's EKF (core.estimation.robot_localization): its own test suite
(test_filter_base.cpp, test_ekf.cpp, test_se_node_interfaces.cpp, the diagnostics tests), the
parameters, and the motion model.

The ``scenario_*`` functions take the node class; tests/test_ukf.py runs them on the UKF.
"""

from __future__ import annotations

import heapq
import math
import time
from pathlib import Path

import numpy as np
import pytest

from core.estimation.robot_localization import EkfFilterNode, UkfFilterNode
from core.estimation.robot_localization.ekf import Ekf
from core.messages import Imu, TwistWithCovarianceStamped
from core.estimation.robot_localization.motion_model import (control_acceleration, propagate,
                                                             transfer_function, transfer_jacobian)
from core.estimation.robot_localization.state import STATE_SIZE, Measurement, matrix_parameter
from core.io.params import load_params, parameters_for
from core.messages import (Header, Odometry, Point, Pose, PoseWithCovarianceStamped, Quaternion,
                           Time, Transform, TransformStamped, Twist, Vector3)
from core.parameters import ParameterError
from core.tf import Buffer
from core.topics import TopicBus

REFERENCE = Path("/work/shared/reference/ros_params")
if not REFERENCE.exists():  # the copies in the project's shared folder, wherever it is mounted
    REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "ros_params"
SCENARIO_PARAMS = Path(__file__).resolve().parents[1] / "scenarios" / "params" / "ekf.yaml"
NS = 1_000_000_000


def config(*names: str) -> list[bool]:
    """A 15-bool config vector fusing the named state variables."""
    order = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "vroll", "vpitch", "vyaw",
             "ax", "ay", "az")
    return [n in names for n in order]


class Harness:
    """A node on its own bus and tf buffer, with a clock the test advances."""

    def __init__(self, node_cls=EkfFilterNode, **params) -> None:
        self.topics, self.tf, self.now = TopicBus(), Buffer(), 0
        base = {"frequency": 30.0, "sensor_timeout": 1000.0, "base_link_frame": "base_link"}
        self.node = node_cls(self.topics, self.tf, {**base, **params}, now_ns=lambda: self.now)
        self.period = int(round(NS / self.node.rate_hz))
        self.next_tick = self.period
        self.outputs: list[Odometry] = []
        self.topics.subscribe("/odometry/filtered", self.outputs.append)

    def run_until(self, t_ns: int) -> None:
        while self.next_tick <= t_ns:
            self.now = self.next_tick
            self.node.update(self.now)
            self.next_tick += self.period
        self.now = t_ns

    def feed(self, topic: str, make, rate_hz: float, count: int, start_s: float | None = None) -> None:
        """Publish ``make(i, stamp)`` ``count`` times at ``rate_hz``, running the node between."""
        t0 = self.now if start_s is None else int(start_s * NS)
        for i in range(count):
            t = t0 + int(round((i + 1) * NS / rate_hz))
            self.run_until(t)
            self.topics.publish(topic, make(i, Time.from_nanoseconds(t)))
        self.run_until(self.now + 2 * self.period)

    @property
    def state(self) -> np.ndarray:
        return self.node.filter.state

    @property
    def covariance(self) -> np.ndarray:
        return self.node.filter.covariance


def odom_pose(x: float, y: float, z: float, var: float, stamp: Time, yaw: float = 0.0) -> Odometry:
    msg = Odometry(header=Header(stamp=stamp, frame_id="odom"), child_frame_id="base_link")
    msg.pose.pose = Pose(position=Point(x, y, z), orientation=Quaternion.from_yaw(yaw))
    for i in range(3):
        msg.pose.covariance[i * 7] = var
    for i in range(3, 6):
        msg.pose.covariance[i * 7] = var
    return msg


def odom_twist(stamp: Time, linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0),
               var: float = 1e-6) -> Odometry:
    msg = Odometry(header=Header(stamp=stamp, frame_id="odom"), child_frame_id="base_link")
    msg.twist.twist = Twist(linear=Vector3(*linear), angular=Vector3(*angular))
    for i in range(6):
        msg.twist.covariance[i * 7] = var
    return msg


def imu_msg(stamp: Time, rpy=None, rates=None, accel=None, var: float = 1e-6) -> Imu:
    msg = Imu(header=Header(stamp=stamp, frame_id="base_link"))
    msg.orientation_covariance[0] = msg.angular_velocity_covariance[0] = -1.0
    msg.linear_acceleration_covariance[0] = -1.0
    if rpy is not None:
        msg.orientation = Quaternion.from_rpy(*rpy)
        msg.orientation_covariance = list(np.eye(3).ravel() * var)
    if rates is not None:
        msg.angular_velocity = Vector3(*rates)
        msg.angular_velocity_covariance = list(np.eye(3).ravel() * var)
    if accel is not None:
        msg.linear_acceleration = Vector3(*accel)
        msg.linear_acceleration_covariance = list(np.eye(3).ravel() * var)
    return msg


# --- scenarios (test_se_node_interfaces.cpp), shared with the UKF --------------------------------


def scenario_first_measurement_initialises(node_cls) -> None:
    """FilterBase MeasurementProcessing: the first measurement is copied in, no correction."""
    h = Harness(node_cls, odom0="/odom", odom0_config=config("x", "y", "yaw"),
                initial_estimate_covariance=[0.5] * 15)
    assert not h.node.filter.initialized and h.outputs == []
    h.feed("/odom", lambda i, t: odom_pose(3.0, -2.0, 7.0, 0.25, t, yaw=1.0), 10, 1)
    f = h.node.filter
    assert f.initialized
    np.testing.assert_allclose(h.state[[0, 1, 5]], [3.0, -2.0, 1.0], atol=1e-12)
    assert h.state[2] == 0.0  # z is not in the config: untouched
    assert h.covariance[0, 0] == 0.25 and h.covariance[2, 2] == 0.5  # copied / initial P
    assert len(h.outputs) == 1 and h.outputs[0].header.stamp == Time(0, 100_000_000)


def scenario_odom_pose_masks(node_cls) -> None:
    """(a) OdomPose: (20, 10, −40), variance 2, config x and z: x, z follow, y stays 0."""
    h = Harness(node_cls, odom0="/odom", odom0_config=config("x", "z"))
    h.feed("/odom", lambda i, t: odom_pose(20.0, 10.0, -40.0, 2.0, t), 50, 50)
    assert abs(h.state[0] - 20.0) < 0.01 and abs(h.state[2] + 40.0) < 0.01
    assert abs(h.state[1]) < 0.01
    assert h.covariance[0, 0] < 0.5 and h.covariance[2, 2] < 0.6
    out = h.outputs[-1]
    assert out.header.frame_id == "odom" and out.child_frame_id == "base_link"
    assert out.pose.pose.position.x == pytest.approx(h.state[0])


def scenario_odom_twist(node_cls, axis: int) -> None:
    """(b) OdomTwist: v = 5 m/s, variance 1e-6, 400 messages at 20 Hz: v within 0.1 and the
    position 100 ± 2 m along that axis (vx→x, vy→y, vz→z)."""
    names = ("vx", "vy", "vz")
    h = Harness(node_cls, odom0="/odom", odom0_config=config(names[axis]))
    linear = [0.0, 0.0, 0.0]
    linear[axis] = 5.0
    h.feed("/odom", lambda i, t: odom_twist(t, tuple(linear)), 20, 400)
    assert abs(h.state[6 + axis] - 5.0) < 0.1
    assert abs(h.state[axis] - 100.0) < 2.0


def scenario_quarter_circle(node_cls) -> None:
    """(c) vx = 1 with a yaw rate of (π/2)/5 for 100 messages at 20 Hz: a quarter circle of
    radius 10/π, so x ≈ y (within 0.5) and yaw ≈ π/2."""
    h = Harness(node_cls, odom0="/odom", odom0_config=config("vx", "vyaw"))
    h.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0), (0, 0, math.pi / 2 / 5)), 20, 100)
    x, y = h.state[0], h.state[1]
    assert abs(x - y) < 0.5
    radius = 10 / math.pi
    assert x == pytest.approx(radius, abs=0.3) and y == pytest.approx(radius, abs=0.3)
    assert h.state[5] == pytest.approx(math.pi / 2, abs=0.05)


def scenario_3d_rotation_then_drive(node_cls) -> None:
    """(d) roll −90°, then pitch +90° (body rates), then vx = 3 for 5 s: y ≈ −15 ± 1."""
    h = Harness(node_cls, odom0="/odom", odom0_config=config("vx", "vy", "vz", "vroll", "vpitch",
                                                             "vyaw"))
    h.feed("/odom", lambda i, t: odom_twist(t, angular=(-math.pi / 2, 0, 0)), 20, 20)
    h.feed("/odom", lambda i, t: odom_twist(t, angular=(0, math.pi / 2, 0)), 20, 20)
    h.feed("/odom", lambda i, t: odom_twist(t, (3.0, 0, 0)), 20, 100)
    assert h.state[1] == pytest.approx(-15.0, abs=1.0)


def scenario_imu_orientation(node_cls) -> None:
    """(f) ImuPose: RPY (π/4, −π/4, π/2), variance 1e-6, is reproduced within 0.1 and
    P_roll, P_yaw < 0.5; an orientation covariance[0] of −1 leaves the state untouched."""
    rpy = (math.pi / 4, -math.pi / 4, math.pi / 2)
    h = Harness(node_cls, imu0="/imu", imu0_config=config("roll", "pitch", "yaw"))
    h.feed("/imu", lambda i, t: imu_msg(t, rpy=rpy), 50, 50)
    np.testing.assert_allclose(h.state[3:6], rpy, atol=0.1)
    assert h.covariance[3, 3] < 0.5 and h.covariance[5, 5] < 0.5
    h2 = Harness(node_cls, imu0="/imu", imu0_config=config("roll", "pitch", "yaw"))

    def ignored(i, t):
        msg = imu_msg(t, rpy=rpy)
        msg.orientation_covariance[0] = -1.0
        return msg
    h2.feed("/imu", ignored, 50, 20)
    assert not h2.node.filter.initialized and np.all(h2.state == 0.0)


def scenario_imu_rates(node_cls, axis: int) -> None:
    """(g) ImuTwist: ω = π/2 rad/s about one axis for 1 s turns that angle by ≈ π/2 (±0.7)."""
    names = ("vroll", "vpitch", "vyaw")
    h = Harness(node_cls, imu0="/imu", imu0_config=config(names[axis]))
    rates = [0.0, 0.0, 0.0]
    rates[axis] = math.pi / 2
    h.feed("/imu", lambda i, t: imu_msg(t, rates=tuple(rates)), 50, 50)
    assert h.state[3 + axis] == pytest.approx(math.pi / 2, abs=0.7)


def scenario_imu_acceleration(node_cls) -> None:
    """(h) ImuAcc: a = (1, −1, 1) for 1 s gives v ≈ (1, −1, 1) ± 0.4; 1 s more at zero
    acceleration moves the robot to ≈ ±1.5 (±0.6, r_l's test says 1.8 ± 0.6). A linear
    acceleration covariance[0] of −1 is ignored."""
    h = Harness(node_cls, imu0="/imu", imu0_config=config("ax", "ay", "az"))
    h.feed("/imu", lambda i, t: imu_msg(t, accel=(1.0, -1.0, 1.0)), 50, 50)
    np.testing.assert_allclose(h.state[6:9], [1.0, -1.0, 1.0], atol=0.4)
    h.feed("/imu", lambda i, t: imu_msg(t, accel=(0.0, 0.0, 0.0)), 50, 50)
    np.testing.assert_allclose(h.state[0:3], [1.5, -1.5, 1.5], atol=0.6)
    h2 = Harness(node_cls, imu0="/imu", imu0_config=config("ax", "ay", "az"))

    def ignored(i, t):
        msg = imu_msg(t, accel=(1.0, -1.0, 1.0))
        msg.linear_acceleration_covariance[0] = -1.0
        return msg
    h2.feed("/imu", ignored, 50, 10)
    assert not h2.node.filter.initialized


def scenario_differential(node_cls) -> None:
    """(i) OdomDifferential: a constant absolute pose (20, 10, −40) leaves the state ≈ 0; 100
    increments of (+0.01, +0.02, −0.03) end at ≈ (1, 2, −3) within (0.2, 0.4, 0.6)."""
    h = Harness(node_cls, odom0="/odom", odom0_config=config("x", "y", "z"),
                odom0_differential=True)
    h.feed("/odom", lambda i, t: odom_pose(20.0, 10.0, -40.0, 1e-3, t), 20, 20)
    assert np.all(np.abs(h.state[0:3]) < 1e-6)
    h.feed("/odom", lambda i, t: odom_pose(20.0 + 0.01 * (i + 1), 10.0 + 0.02 * (i + 1),
                                           -40.0 - 0.03 * (i + 1), 1e-3, t), 20, 100)
    assert abs(h.state[0] - 1.0) < 0.2 and abs(h.state[1] - 2.0) < 0.4
    assert abs(h.state[2] + 3.0) < 0.6


def scenario_relative(node_cls) -> None:
    """Relative: the first pose is the origin; later poses are fused as T0⁻¹·T (absolute)."""
    h = Harness(node_cls, pose0="/pose", pose0_config=config("x", "y", "yaw"), pose0_relative=True)

    def pose(i, t):
        msg = PoseWithCovarianceStamped(header=Header(stamp=t, frame_id="odom"))
        msg.pose.pose = Pose(position=Point(5.0, 5.0 + 0.02 * i, 0.0),
                             orientation=Quaternion.from_yaw(math.pi / 2))
        for k in (0, 7, 35):
            msg.pose.covariance[k] = 1e-4
        return msg
    h.feed("/pose", pose, 20, 51)
    # 50 steps of 2 cm along the pose's own heading (north) are 1 m forward in T0's frame
    np.testing.assert_allclose(h.state[[0, 1, 5]], [1.0, 0.0, 0.0], atol=0.02)


def scenario_two_d_mode(node_cls) -> None:
    """two_d_mode: z, roll, pitch (and their rates) are measured as 0 on every measurement,
    so a z reading and a rolled orientation never leave the plane."""
    h = Harness(node_cls, two_d_mode=True, odom0="/odom",
                odom0_config=config("x", "y", "z", "roll", "pitch", "yaw"))

    def tilted(i, t):
        msg = odom_pose(1.0, 2.0, 3.0, 1e-3, t)
        msg.pose.pose.orientation = Quaternion.from_rpy(0.3, -0.2, 0.5)
        return msg
    h.feed("/odom", tilted, 20, 20)
    assert h.state[0] == pytest.approx(1.0, abs=1e-3) and h.state[5] == pytest.approx(0.5, abs=1e-3)
    assert np.all(np.abs(h.state[[2, 3, 4, 8, 9, 10, 14]]) < 1e-3)
    flat = Harness(node_cls, two_d_mode=False, odom0="/odom", odom0_config=config("x", "z"))
    flat.feed("/odom", tilted, 20, 20)
    assert flat.state[2] == pytest.approx(3.0, abs=1e-3)


def scenario_rejection_threshold(node_cls) -> None:
    """A measurement whose squared Mahalanobis distance reaches threshold² is refused."""
    h = Harness(node_cls, odom0="/odom", odom0_config=config("x"), odom0_pose_rejection_threshold=3.0)
    h.feed("/odom", lambda i, t: odom_pose(0.0, 0, 0, 0.01, t), 20, 20)
    before = h.state[0]
    h.feed("/odom", lambda i, t: odom_pose(5.0, 0, 0, 0.01, t), 20, 1)  # ~ 30 σ away
    assert h.node.filter.rejected == 1 and abs(h.state[0] - before) < 1e-9
    h.feed("/odom", lambda i, t: odom_pose(0.1, 0, 0, 0.01, t), 20, 1)  # ~ 0.7 σ: fused
    assert h.node.filter.rejected == 1 and h.state[0] > before + 0.01
    gate_off = Harness(node_cls, odom0="/odom", odom0_config=config("x"))
    gate_off.feed("/odom", lambda i, t: odom_pose(0.0, 0, 0, 0.01, t), 20, 20)
    gate_off.feed("/odom", lambda i, t: odom_pose(5.0, 0, 0, 0.01, t), 20, 1)
    assert gate_off.node.filter.rejected == 0 and gate_off.state[0] > 1.0


def scenario_sensor_timeout(node_cls) -> None:
    """With no measurement for sensor_timeout, the node predicts up to now and publishes."""
    h = Harness(node_cls, sensor_timeout=0.1, odom0="/odom", odom0_config=config("vx"))
    h.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0)), 20, 20)
    x_then, t_then = h.state[0], h.node.filter.last_measurement_time
    h.run_until(h.now + 2 * NS)  # the sensor stops for 2 s
    last_tick = h.next_tick - h.period  # it predicts each time sensor_timeout has passed
    assert 0 <= last_tick - h.node.filter.last_measurement_ns < NS // 10
    assert h.state[0] == pytest.approx(x_then + (h.node.filter.last_measurement_time - t_then),
                                       abs=0.05)
    stamps = [o.header.stamp.nanoseconds() for o in h.outputs]
    assert stamps == sorted(set(stamps))  # each output newer than the last
    quiet = Harness(node_cls, sensor_timeout=1000.0, odom0="/odom", odom0_config=config("vx"))
    quiet.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0)), 20, 20)
    count = len(quiet.outputs)
    quiet.run_until(quiet.now + 2 * NS)
    assert len(quiet.outputs) == count  # nothing newer to publish: nothing published


SCENARIOS = [scenario_first_measurement_initialises, scenario_odom_pose_masks,
             scenario_quarter_circle, scenario_3d_rotation_then_drive, scenario_imu_orientation,
             scenario_imu_acceleration, scenario_differential, scenario_relative,
             scenario_two_d_mode, scenario_rejection_threshold, scenario_sensor_timeout]


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: s.__name__[9:])
def test_scenario(scenario):
    scenario(EkfFilterNode)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_odom_twist_integration(axis):
    scenario_odom_twist(EkfFilterNode, axis)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_imu_rates(axis):
    scenario_imu_rates(EkfFilterNode, axis)


# --- filter-level tests (test_filter_base.cpp, test_ekf.cpp) -------------------------------------


def measurement(t_ns: int, values, variance: float, mask=None, seq: int = 0) -> Measurement:
    return Measurement(t_ns, seq, "m", np.asarray(values, dtype=float),
                       np.eye(STATE_SIZE) * variance,
                       np.ones(STATE_SIZE, bool) if mask is None else np.asarray(mask, bool))


def test_measurements_pop_oldest_first_and_equal_stamps_in_arrival_order():
    """MeasurementStruct: the queue is ordered by stamp (the comparator says 'later')."""
    queue = []
    for seq, t in enumerate([30, 10, 20, 10]):
        heapq.heappush(queue, measurement(t, np.zeros(15), 1.0, seq=seq))
    assert [(m.time_ns, m.sequence) for m in (heapq.heappop(queue) for _ in range(4))] == \
        [(10, 1), (10, 3), (20, 2), (30, 0)]


def check_measurements(filter_cls) -> None:
    """test_ekf.cpp Measurements: P0 = 0.5·I; z_i = 0.15·i with R = 1e-9·I at 1000 ns gives
    state == z and P == R exactly; with P reset to 0.5·I, 2z at 1002 ns is reached within 1e-3."""
    f = filter_cls()
    assert not f.initialized
    f.initial_covariance = 0.5 * np.eye(15)
    f.reset()
    z = 0.15 * np.arange(15)
    f.process_measurement(measurement(1000, z, 1e-9))
    assert f.initialized and f.last_measurement_ns == 1000
    assert np.array_equal(f.state, z) and np.array_equal(f.covariance, 1e-9 * np.eye(15))
    f.covariance = 0.5 * np.eye(15)
    f.process_measurement(measurement(1002, 2 * z, 1e-9))
    assert np.all(np.abs(f.state - 2 * z) < 1e-3)
    assert f.last_measurement_ns == 1002


def test_ekf_measurements():
    check_measurements(Ekf)


def test_out_of_sequence_measurement_is_corrected_without_prediction():
    """processMeasurement: an older stamp corrects only; the last measurement time stays."""
    f = Ekf()
    f.process_measurement(measurement(NS, np.zeros(15), 1e-2, config("x")))
    f.process_measurement(measurement(2 * NS, np.full(15, 1.0), 1e-2, config("x")))
    p_before = f.covariance[0, 0]
    f.process_measurement(measurement(NS // 2, np.full(15, 1.0), 1e-2, config("x")))
    assert f.last_measurement_ns == 2 * NS
    assert f.covariance[0, 0] < p_before  # corrected, and not predicted (no Q·dt added)


def test_nan_entries_are_skipped_and_tiny_variances_clamped():
    f = Ekf()
    f.process_measurement(measurement(NS, np.zeros(15), 1e-2, config("x", "y")))
    values = np.full(15, 1.0)
    values[1] = math.nan
    m = measurement(NS, values, -0.0, config("x", "y"))
    m.covariance[0, 0] = -1e-3  # a negative variance is made positive
    f.correct(m)
    assert np.all(np.isfinite(f.state)) and f.state[1] == 0.0
    assert f.state[0] == pytest.approx(1e-2 / (1e-2 + 1e-3), rel=1e-9)


def test_process_noise_is_scaled_by_dt_and_dynamic_noise_by_speed():
    """P ← J P Jᵀ + Δ·Q; with dynamic_process_noise_covariance the pose block of Q is scaled by
    ‖twist‖² (so a robot at rest gains no pose uncertainty)."""
    f = Ekf()
    f.process_noise = np.eye(15)
    f.covariance = np.zeros((15, 15))
    f.predict(0.0, 0.25)
    assert f.covariance[0, 0] == pytest.approx(0.25) and f.covariance[14, 14] == pytest.approx(0.25)
    f.use_dynamic_process_noise = True
    f.covariance = np.zeros((15, 15))
    f.predict(0.0, 0.25)
    assert f.covariance[0, 0] == 0.0 and f.covariance[6, 6] == pytest.approx(0.25)
    f.state = np.zeros(15)
    f.state[6], f.state[11] = 2.0, 1.0
    f.covariance = np.zeros((15, 15))
    f.predict(0.0, 0.25)
    assert f.covariance[3, 3] == pytest.approx(0.25 * 5.0)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.normal(size=15)
        x[4] = rng.uniform(-1.2, 1.2)  # pitch away from ±90°
        dt = 0.05
        j = transfer_jacobian(x, dt)
        numeric = np.zeros((15, 15))
        for k in range(15):
            e = np.zeros(15)
            e[k] = 1e-6
            numeric[:, k] = (transfer_function(x + e, dt) @ (x + e)
                             - transfer_function(x - e, dt) @ (x - e)) / 2e-6
        np.testing.assert_allclose(j, numeric, atol=1e-6)


def test_planar_motion_model():
    """In 2D the model is x += (vx cos ψ − vy sin ψ)Δ + ½(ax cos ψ − ay sin ψ)Δ², ψ += vyaw Δ."""
    x = np.zeros(15)
    x[5], x[6], x[7], x[11], x[12], x[13] = 0.7, 1.0, 0.5, 0.3, 0.2, -0.1
    out, dt, c, s = propagate(x, 0.1), 0.1, math.cos(0.7), math.sin(0.7)
    assert out[0] == pytest.approx((c - 0.5 * s) * dt + 0.5 * (0.2 * c + 0.1 * s) * dt * dt)
    assert out[1] == pytest.approx((s + 0.5 * c) * dt + 0.5 * (0.2 * s - 0.1 * c) * dt * dt)
    assert out[5] == pytest.approx(0.7 + 0.03) and out[6] == pytest.approx(1.02)


def test_control_acceleration_follows_robot_localization():
    """computeControlAcceleration: gain·error clamped; the deceleration pair when slowing."""
    assert control_acceleration(0.0, 1.0, 1.3, 0.8, 2.0, 1.0) == pytest.approx(0.8)
    assert control_acceleration(0.0, 5.0, 1.3, 0.8, 2.0, 1.0) == pytest.approx(1.3)
    assert control_acceleration(1.0, 0.0, 1.3, 0.8, 2.0, 1.0) == pytest.approx(-1.0)
    assert control_acceleration(1.0, -1.0, 1.3, 0.8, 0.5, 1.0) == pytest.approx(-0.5)


def test_control_timeout_zero_brakes_the_filter():
    """Quirk: with control_timeout at its code default 0.0 every command counts as timed out,
    so use_control decelerates the estimate towards 0 instead of following /cmd_vel."""
    for timeout, expected in ((0.0, 0.0), (1.0, 1.0)):
        h = Harness(use_control=True, control_config=[True] + [False] * 5, control_timeout=timeout,
                    deceleration_limits=[10.0] * 6, deceleration_gains=[10.0] * 6,
                    odom0="/odom", odom0_config=config("vx"))
        h.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0), var=1.0), 20, 1)
        for _ in range(20):  # commands at 20 Hz, the odometry sees no correction worth a thing
            h.topics.publish("/cmd_vel", Twist(linear=Vector3(1.0, 0, 0)))
            h.node.filter.predict_to(h.now + NS // 20)
            h.now += NS // 20
        assert h.state[6] == pytest.approx(expected, abs=0.1)


def test_matrix_parameters_take_15_or_225_values_only():
    assert np.array_equal(matrix_parameter([2.0] * 15, "q"), 2.0 * np.eye(15))
    assert matrix_parameter(list(np.eye(15).ravel() * 3), "q")[4, 4] == 3.0
    with pytest.raises(ValueError, match="expected 15 values .* got 16"):
        matrix_parameter([1.0] * 16, "q")  # r_l would read this as 225 values


# --- the node: parameters and files ---------------------------------------------------------------


@pytest.mark.parametrize("name, node_cls", [("ekf", EkfFilterNode), ("ukf", UkfFilterNode)])
def test_robot_localization_yaml_loads_unmodified(name, node_cls):
    """r_l's params/ekf.yaml and ukf.yaml load as they are: inputs, frames, matrices; the
    ignored ``stamped_control`` is reported with its line; unknown topics just get no data."""
    path = REFERENCE / f"robot_localization__params__{name}.yaml"
    bus, tf = TopicBus(), Buffer()
    node = node_cls.from_file(path, bus, tf, now_ns=lambda: 0)
    assert node.name == f"{name}_filter_node" and node.rate_hz == 30.0
    assert [c.name for c in node.config.inputs] == ["odom0", "odom1", "pose0", "twist0", "imu0"]
    assert node.config.inputs[0].topic == "/example/odom"
    assert node.config.inputs[1].relative and node.config.inputs[2].differential
    assert node.config.process_noise[2, 2] == 0.06 and node.config.sensor_timeout == 0.1
    assert node.parameters.get_parameter("odom0_queue_size") == 2
    assert node.parameters.get_parameter("pose0_rejection_threshold") == 2.0
    assert node.config.control is not None and node.config.control.timeout == 0.2
    assert node.config.control.update_vector == (False,) * 5 + (True,)  # imu0 fuses ax
    assert len(node.warnings) == 1 and "stamped_control" in node.warnings[0]
    assert f"{path}:195" in node.warnings[0]
    node.update(NS // 30)
    assert bus.latest("/odometry/filtered") is None  # no data, no output
    if name == "ukf":
        assert (node.parameters.get_parameter("alpha"), node.parameters.get_parameter("beta")) \
            == (0.001, 2.0)


def test_code_defaults_not_yaml_comments():
    node = EkfFilterNode(TopicBus(), Buffer(), {"odom0": "odom", "frequency": 20.0}, now_ns=lambda: 0)
    p = node.parameters
    assert p.get_parameter("print_diagnostics") is False
    assert p.get_parameter("odom0_queue_size") == 10
    assert p.get_parameter("control_timeout") == 0.0
    assert p.get_parameter("sensor_timeout") == pytest.approx(0.05)  # 1 / frequency
    assert p.get_parameter("world_frame") == "odom"
    assert p.get_parameter("base_link_frame_output") == "base_link"
    assert node.config.process_noise[0, 0] == 0.05 and node.config.initial_covariance[0, 0] == 1e-9


def test_inputs_stop_at_the_first_gap():
    node = EkfFilterNode(TopicBus(), Buffer(), {"odom0": "a", "odom2": "c", "imu0": "i"},
                         now_ns=lambda: 0)
    assert [c.name for c in node.config.inputs] == ["odom0", "imu0"]
    assert any("odom2" in w for w in node.warnings)


CONFIG_15 = "[true, true, false, false, false, false, false, false, false, false, false, true, false, false, false]"
BAD_PARAMETERS = [
    ({"frequency": "-5.0"}, "frequency", "doesn't comply with floating point range"),
    ({"two_d_mode": "3"}, "two_d_mode", "Wrong parameter type"),
    ({"odom0_config": "[true, true]"}, "odom0_config", "expected 15 booleans in the order x, y, z"),
    ({"process_noise_covariance": "[0.1, 0.1]"}, "process_noise_covariance",
     "expected 15 values (the diagonal) or 225"),
    ({"initial_estimate_covariance": "[-1.0" + ", 1.0" * 14 + "]"},
     "initial_estimate_covariance", "expected variances >= 0 on the diagonal"),
    ({"world_frame": "base_link"}, "world_frame", "expected map_frame ('map') or odom_frame ('odom')"),
    ({"odom_frame": "base_link"}, "odom_frame", "three different frames"),
    ({"odom0": "'bad topic!'"}, "odom0", "expected a topic name"),
    ({"odom0_queue_size": "0"}, "odom0_queue_size", "doesn't comply with integer range"),
    ({"odom0_pose_rejection_threshold": "-1.0"}, "odom0_pose_rejection_threshold",
     "doesn't comply with floating point range"),
    ({"sensor_timeout": ".nan"}, "sensor_timeout", "expected a number, got nan"),
    ({"initial_state": "[1.0, 2.0]"}, "initial_state", "expected 15 finite numbers"),
    ({"use_control": "true", "control_config": "[true, false]"}, "control_config",
     "expected 6 booleans"),
    ({"use_control": "true", "control_config": "[true, false, false, false, false, true]",
      "acceleration_limits": "[1.0]"}, "acceleration_limits", "expected 6 values"),
]


@pytest.mark.parametrize("lines, parameter, expected", BAD_PARAMETERS, ids=[b[1] for b in BAD_PARAMETERS])
def test_every_bad_parameter_names_file_line_and_what_was_expected(tmp_path, lines, parameter, expected):
    values = {"odom0": "/odom", "odom0_config": CONFIG_15, **lines}
    path = tmp_path / "ekf.yaml"
    path.write_text("ekf_filter_node:\n  ros__parameters:\n"
                    + "".join(f"    {k}: {v}\n" for k, v in values.items()))
    block = parameters_for(load_params(path), "ekf_filter_node")
    bus = TopicBus()
    start = time.monotonic()
    with pytest.raises(ParameterError) as err:
        EkfFilterNode(bus, Buffer(), block, now_ns=lambda: 0)
    assert time.monotonic() - start < 2.0
    message = str(err.value)
    assert f"{path}:{block.lines[parameter]}" in message and f"'{parameter}'" in message, message
    assert expected in message, message
    assert bus.names() == []  # nothing was subscribed: the failed node changed nothing


def test_live_parameter_sets_are_checked_and_a_refusal_changes_nothing():
    h = Harness(odom0="/odom", odom0_config=config("x"))
    node = h.node
    before = node.parameters.values()
    result = node.parameters.set_parameters_atomically(
        {"two_d_mode": True, "odom0_config": [True, False]})
    assert not result.successful and "'odom0_config': expected 15 booleans" in result.reason
    assert node.parameters.values() == before and node.config.two_d_mode is False
    result = node.parameters.set_parameters_atomically({"process_noise_covariance": [1.0] * 16})
    assert not result.successful and "expected 15 values (the diagonal) or 225" in result.reason
    assert node.parameters.set_parameters_atomically({"frequency": 10.0}).reason \
        == "parameter 'frequency' cannot be set because it is read-only"
    ok = node.parameters.set_parameters_atomically(
        {"two_d_mode": True, "odom0_pose_rejection_threshold": 2.0, "process_noise_covariance": [0.2] * 15})
    assert ok.successful and node.config.two_d_mode and node.queue.frames.two_d_mode
    assert node.inputs["odom0"].pose_threshold == 2.0 and node.filter.process_noise[3, 3] == 0.2


# --- timestamps, set_pose, queues, frames, outputs ------------------------------------------------


def test_timestamp_diagnostics():
    """test_filter_base_diagnostics_timestamps: zero stamps warn (odom, pose, twist, imu);
    messages before set_pose and older than the topic's previous one are dropped and warn."""
    h = Harness(odom0="/odom", odom0_config=config("x", "vx"), pose0="/pose", pose0_config=config("y"),
                twist0="/twist", twist0_config=config("vy"), imu0="/imu",
                imu0_config=config("yaw", "vyaw", "ax"))
    zero = Time()
    h.topics.publish("/odom", odom_pose(1, 0, 0, 0.1, zero))
    h.topics.publish("/pose", PoseWithCovarianceStamped(header=Header(stamp=zero, frame_id="odom")))
    h.topics.publish("/twist", TwistWithCovarianceStamped(header=Header(stamp=zero, frame_id="base_link")))
    h.topics.publish("/imu", imu_msg(zero, rpy=(0, 0, 0.1), rates=(0, 0, 0), accel=(0, 0, 0)))
    h.run_until(NS)
    d = h.node.diagnostics
    assert d.count("timestamp") == 7  # odom pose+twist, pose, twist, imu orientation/rate/accel
    h.topics.publish("/odom", odom_pose(1, 0, 0, 0.1, Time(5)))
    h.topics.publish("/odom", odom_pose(1, 0, 0, 0.1, Time(4)))  # older than the previous one
    h.run_until(2 * NS)
    assert d.count("older") == 2  # its pose part and its twist part
    h.node.set_pose(PoseWithCovarianceStamped(header=Header(stamp=Time(10), frame_id="odom")))
    h.topics.publish("/pose", PoseWithCovarianceStamped(header=Header(stamp=Time(9), frame_id="odom")))
    h.run_until(3 * NS)
    assert d.count("before_set_pose") == 1


def test_set_pose_resets_the_pose_and_keeps_the_filter_uninitialised():
    """setPoseCallback sets the state (twist zero, P = 1e-6 outside the pose block) but, as in
    robot_localization, does not initialise the filter: the first measurement still does."""
    h = Harness(odom0="/odom", odom0_config=config("x", "vx"))
    msg = PoseWithCovarianceStamped(header=Header(stamp=Time(0, 1), frame_id="odom"))
    msg.pose.pose = Pose(position=Point(4.0, -3.0, 0.0), orientation=Quaternion.from_yaw(1.2))
    msg.pose.covariance[0] = 0.5
    h.topics.publish("/set_pose", msg)
    np.testing.assert_allclose(h.state[[0, 1, 5]], [4.0, -3.0, 1.2], atol=1e-12)
    assert h.covariance[0, 0] == 0.5 and h.covariance[8, 8] == 1e-6
    assert not h.node.filter.initialized
    h.feed("/odom", lambda i, t: odom_pose(10.0, 0, 0, 0.1, t), 20, 1)
    assert h.state[0] == 10.0 and h.state[1] == -3.0  # x measured: copied; y: set_pose's


def test_queue_size_keeps_the_last_messages_between_two_ticks():
    """KeepLast(queue_size): messages wait in their input's queue until the node's timer."""
    h = Harness(odom0="/odom", odom0_config=config("x"), odom0_queue_size=2,
                initial_estimate_covariance=[1.0] * 15)
    for i, x in enumerate([1.0, 2.0, 3.0, 4.0]):
        h.topics.publish("/odom", odom_pose(x, 0, 0, 1e-9, Time(0, 1000 + i)))
    h.run_until(NS)
    # 1 and 2 were lost; 3 initialises, 4 is fused with it at equal weights
    assert h.node.updates == 2 and h.state[0] == pytest.approx(3.5, abs=0.02)


def test_twist_from_a_rotated_offset_frame_is_brought_to_base_link():
    """prepareTwist: R·v + t × ω_state for a sensor mounted at t, turned by R; the mask turns
    with it (an x-only twist in a 90°-turned frame measures vy)."""
    h = Harness(twist0="/twist", twist0_config=config("vx", "vyaw"))
    mount = TransformStamped(header=Header(frame_id="base_link"), child_frame_id="sensor",
                             transform=Transform(translation=Vector3(0.5, 0.0, 0.0),
                                                 rotation=Quaternion.from_yaw(math.pi / 2)))
    h.tf.set_transform_static(mount, "test")

    def twist(i, t):
        msg = TwistWithCovarianceStamped(header=Header(stamp=t, frame_id="sensor"))
        msg.twist.twist = Twist(linear=Vector3(1.0, 0.0, 0.0))
        for k in range(6):
            msg.twist.covariance[k * 7] = 1e-6
        return msg
    h.feed("/twist", twist, 20, 20)
    assert h.state[7] == pytest.approx(1.0, abs=1e-3) and abs(h.state[6]) < 1e-3
    assert h.node.queue.diagnostics.count("transform") == 0


def test_missing_transform_drops_the_measurement_with_a_diagnostic():
    h = Harness(twist0="/twist", twist0_config=config("vx"))
    msg = TwistWithCovarianceStamped(header=Header(stamp=Time(1), frame_id="nowhere"))
    h.topics.publish("/twist", msg)
    h.run_until(NS)
    assert not h.node.filter.initialized and h.node.diagnostics.count("transform") == 1


def test_outputs_tf_and_acceleration():
    """odometry/filtered (pose and twist covariance blocks), odom→base_link on /tf stamped with
    transform_time_offset added, accel/filtered in base_link_frame_output."""
    h = Harness(odom0="/odom", odom0_config=config("vx", "vyaw"), publish_acceleration=True,
                transform_time_offset=0.25, base_link_frame="base_footprint")
    tfs, accels = [], []
    h.topics.subscribe("/tf", tfs.append)
    h.topics.subscribe("/accel/filtered", accels.append)

    def msg(i, t):
        m = odom_twist(t, (0.5 + 0.05 * i, 0, 0), (0, 0, 0.2))
        m.child_frame_id = "base_footprint"
        return m
    h.feed("/odom", msg, 20, 20)
    out = h.outputs[-1]
    assert out.child_frame_id == "base_footprint"
    assert out.twist.covariance[0] == pytest.approx(h.covariance[6, 6])
    assert out.pose.covariance[35] == pytest.approx(h.covariance[5, 5])
    ts = tfs[-1].transforms[0]
    assert (ts.header.frame_id, ts.child_frame_id) == ("odom", "base_footprint")
    assert ts.header.stamp.nanoseconds() == out.header.stamp.nanoseconds() + NS // 4
    assert ts.transform.translation.x == pytest.approx(out.pose.pose.position.x)
    assert accels[-1].header.frame_id == "base_footprint"


def test_world_frame_map_publishes_map_to_odom():
    """REP 105: with world_frame = map the node publishes map→odom = T(map→base)·T(base←odom)."""
    h = Harness(world_frame="map", pose0="/pose", pose0_config=config("x", "y", "yaw"))
    h.tf.set_transform(TransformStamped(header=Header(stamp=Time(0, 1), frame_id="odom"),
                                        child_frame_id="base_link",
                                        transform=Transform(translation=Vector3(1.0, 0.0, 0.0))),
                       "wheel_odometry")
    tfs = []
    h.topics.subscribe("/tf", tfs.append)

    def pose(i, t):
        m = PoseWithCovarianceStamped(header=Header(stamp=t, frame_id="map"))
        m.pose.pose = Pose(position=Point(3.0, 2.0, 0.0))
        for k in (0, 7, 35):
            m.pose.covariance[k] = 1e-6
        return m
    h.feed("/pose", pose, 10, 3)
    ts = tfs[-1].transforms[0]
    assert (ts.header.frame_id, ts.child_frame_id) == ("map", "odom")
    assert ts.transform.translation.x == pytest.approx(2.0, abs=1e-6)
    assert ts.transform.translation.y == pytest.approx(2.0, abs=1e-6)


def test_scenario_params_file_loads():
    """scenarios/params/ekf.yaml: the seed report's ekf.yaml (wheel + scan-matcher odometry)."""
    sets = load_params(SCENARIO_PARAMS)
    node = EkfFilterNode(TopicBus(), Buffer(), parameters_for(sets, "ekf_filter_node"),
                         now_ns=lambda: 0)
    assert node.config.two_d_mode and node.config.world_frame == "odom"
    assert [c.topic for c in node.config.inputs] == ["/RosAria/pose", "/laser_odom"]
    for c in node.config.inputs:
        assert [i for i, v in enumerate(c.update_vector) if v] == [0, 1, 2, 11]
    assert node.warnings == []


def test_differential_twist_covariance_is_multiplied_by_dt():
    """Quirk (preparePose): a differential measurement's twist covariance is
    (C_prev + C_cur)·dt — multiplied by the time step, not divided."""
    h = Harness(odom0="/odom", odom0_config=config("x", "y", "yaw"), odom0_differential=True)
    queue = h.node.queue
    config_ = h.node.inputs["odom0"]
    for k, var in enumerate((0.04, 0.06)):
        queue.odometry(config_, odom_pose(0.1 * k, 0, 0, var, Time(0, 200_000_000 * (k + 1))))
    (m,) = queue.queue
    assert m.update_vector[[6, 7, 11]].all() and not m.update_vector[:6].any()
    assert m.values[6] == pytest.approx(0.1 / 0.2)
    assert m.covariance[6, 6] == pytest.approx((0.04 + 0.06) * 0.2)
    assert m.covariance[11, 11] == pytest.approx((0.04 + 0.06) * 0.2)


def test_differential_wins_over_relative_with_a_warning():
    node = EkfFilterNode(TopicBus(), Buffer(), {"pose0": "/p", "pose0_config": config("x"),
                                                "pose0_differential": True, "pose0_relative": True},
                         now_ns=lambda: 0)
    c = node.config.inputs[0]
    assert c.differential and not c.relative
    assert any("differential wins" in w for w in node.warnings)


def test_absurd_time_steps_are_replaced_by_a_hundredth_of_a_second():
    """FilterBase::validateDelta: a step over 100000 s (a sim-time artefact) counts as 0.01 s."""
    f = Ekf()
    f.process_measurement(measurement(1, np.zeros(15), 1e-2, config("vx")))
    values = np.zeros(15)
    values[6] = 1.0
    f.process_measurement(measurement(1 + 200_000 * NS, values, 1e-9, config("vx")))
    assert abs(f.state[0]) < 0.02  # a step of 0.01 s at ≤ 1 m/s, not of 200000 s


def test_imu_gravity_removal():
    """imuN_remove_gravitational_acceleration: an IMU at rest reads +g on z; with removal the
    fused acceleration is 0, using the IMU's own orientation (here tilted by 30° of roll)."""
    tilt = math.radians(30)
    g = 9.80665
    reading = (0.0, g * math.sin(tilt), g * math.cos(tilt))  # gravity seen by a rolled sensor
    for remove, expected_az in ((True, 0.0), (False, g * math.cos(tilt))):
        h = Harness(imu0="/imu", imu0_config=config("ax", "ay", "az"),
                    imu0_remove_gravitational_acceleration=remove)
        h.feed("/imu", lambda i, t: imu_msg(t, rpy=(tilt, 0, 0), accel=reading), 50, 10)
        assert h.state[14] == pytest.approx(expected_az, abs=1e-3)
        assert h.state[13] == pytest.approx(0.0 if remove else g * math.sin(tilt), abs=1e-3)


def test_predict_to_current_time_and_enable_toggle_reset():
    h = Harness(predict_to_current_time=True, odom0="/odom", odom0_config=config("vx"))
    h.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0)), 10, 5)
    assert h.node.filter.last_measurement_ns == h.next_tick - h.period  # predicted to the tick
    h.node.toggle(False)
    count = len(h.outputs)
    h.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0)), 10, 5)
    assert len(h.outputs) == count  # disabled: nothing taken, nothing published
    h.node.enable()
    h.node.reset()
    assert not h.node.filter.initialized and np.all(h.state == 0.0)
    disabled = Harness(disabled_at_startup=True, odom0="/odom", odom0_config=config("vx"))
    disabled.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0)), 10, 5)
    assert disabled.outputs == [] and not disabled.node.filter.initialized


def scenario_reference_yaml_runs_with_every_input(node_cls, name: str) -> None:
    """r_l's own ekf.yaml / ukf.yaml with data on all five inputs (odometry, relative odometry,
    differential pose, twist, relative IMU with gravity removed, and control): every message
    type goes through, and the estimate stays finite and planar-sane."""
    path = REFERENCE / f"robot_localization__params__{name}.yaml"
    h = Harness.__new__(Harness)
    h.topics, h.tf, h.now = TopicBus(), Buffer(), 0
    h.node = node_cls.from_file(path, h.topics, h.tf, now_ns=lambda: h.now)
    h.period, h.next_tick, h.outputs = int(round(NS / 30)), int(round(NS / 30)), []
    h.topics.subscribe("/odometry/filtered", h.outputs.append)
    second = "/example/odom2" if name == "ekf" else "/example/another_odom"
    for i in range(60):
        t = Time.from_nanoseconds((i + 1) * NS // 20)
        h.run_until(t.nanoseconds())
        x = 0.05 * i
        h.topics.publish("/cmd_vel", Twist(linear=Vector3(1.0, 0, 0)))
        h.topics.publish("/example/odom", odom_pose(x, 0.0, 0.0, 0.01, t))
        h.topics.publish(second, odom_pose(x, 0.0, 0.0, 0.01, t))
        pose = PoseWithCovarianceStamped(header=Header(stamp=t, frame_id="odom"))
        pose.pose.pose.position.x = x
        pose.pose.covariance = list(np.eye(6).ravel() * 0.01)
        h.topics.publish("/example/pose", pose)
        twist = TwistWithCovarianceStamped(header=Header(stamp=t, frame_id="base_link"))
        twist.twist.twist.linear.x = 1.0
        twist.twist.covariance = list(np.eye(6).ravel() * 0.01)
        h.topics.publish("/example/twist", twist)
        h.topics.publish("/example/imu", imu_msg(t, rpy=(0, 0, 0), rates=(0, 0, 0),
                                                 accel=(0, 0, 9.80665), var=0.01))
    h.run_until(h.now + NS // 10)
    assert h.outputs and np.all(np.isfinite(h.state))
    assert h.state[0] == pytest.approx(3.0, abs=0.3) and abs(h.state[1]) < 0.2
    assert h.node.diagnostics.count("transform") == 0


def test_reference_yaml_runs_with_every_input():
    scenario_reference_yaml_runs_with_every_input(EkfFilterNode, "ekf")


def test_unimplemented_smoothing_is_reported():
    node = EkfFilterNode(TopicBus(), Buffer(), {"smooth_lagged_data": True, "history_length": 1.0},
                         now_ns=lambda: 0)
    assert any("smooth_lagged_data is not implemented" in w for w in node.warnings)
