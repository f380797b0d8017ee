"""laser_scan_matcher (KISS-ICP lidar odometry) against the simulator's ground truth, its
covariance in the degenerate cases, and the fused odometry (EKF) of scenarios/params/ekf.yaml."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from core.estimation.laser_scan_matcher import (LaserScanMatcher, information_matrix,
                                                scan_normals)
from core.estimation.robot_localization import EkfFilterNode
from core.geometry import Pose2D, normalize_angle
from core.io.params import load_params, parameters_for
from core.parameters import ParameterError
from core.scenario import Scenario
from core.session import Session
from core.tf import Buffer
from core.topics import TopicBus

EKF_YAML = Path(__file__).resolve().parents[1] / "scenarios" / "params" / "ekf.yaml"
LSM = {"publish_odom": "/laser_odom", "base_frame": "base_footprint"}

CORRIDOR = """name: corridor
start_pose: {x: 15.0, y: 1.0, yaw_deg: 0.0}
objects:
  - {kind: wall, name: south, points: [[-0.05, -0.05], [40.05, -0.05]], thickness: 0.1}
  - {kind: wall, name: north, points: [[-0.05, 2.05], [40.05, 2.05]], thickness: 0.1}
people: []
"""


class Run:
    """A Session with a laser_scan_matcher, recording each odometry message with the truth."""

    def __init__(self, scenario: Scenario, **params) -> None:
        self.session = Session(scenario)
        self.matcher = LaserScanMatcher(self.session.topics, self.session.tf, {**LSM, **params})
        self.records: list[tuple] = []
        self.session.topics.subscribe("/laser_odom", self._record)

    def _record(self, msg) -> None:
        self.records.append((msg, self.session.ground_truth_pose(), self.matcher.quality))

    def drive(self, v: float, w: float, seconds: float, each=None) -> None:
        for _ in range(int(round(seconds * 10))):
            if each is not None:
                each(self.session)
            self.session.send_cmd_vel(v, w)
            self.session.step(0.1)

    def error(self) -> tuple[float, float, float]:
        """(x, y, yaw) error of the last estimate in the frame of the true start."""
        first_truth, last_truth = self.records[0][1], self.records[-1][1]
        truth = first_truth.inverse().compose(last_truth)
        est = Pose2D.from_pose(self.records[-1][0].pose.pose)
        return truth.x - est.x, truth.y - est.y, normalize_angle(truth.yaw - est.yaw)


def lab(**kw) -> Scenario:
    """The lab without Nav2, and without the session's own odometry stack (odometry: wheel):
    each test builds the matcher it studies."""
    return Scenario(navigation=False, **{"odometry": "wheel", **kw})


def test_straight_run_follows_ground_truth():
    """5 m along the lab's centre aisle: within 2 cm and 0.3° of the truth; the pose covariance
    grows as it drives; the lidar keeps up with 10 Hz many times over."""
    run = Run(lab(people=False, start=(0.5, 3.55, 0.0)))
    run.drive(0.5, 0.0, 10.0)
    dx, dy, dyaw = run.error()
    assert math.hypot(dx, dy) < 0.02 and abs(math.degrees(dyaw)) < 0.3
    last = run.records[-1][0]
    assert last.header.frame_id == "odom" and last.child_frame_id == "base_footprint"
    assert last.twist.twist.linear.x == pytest.approx(0.5, abs=0.05)
    xx = [r[0].pose.covariance[0] for r in run.records]
    assert xx[-1] > xx[10] > 0.0
    cov = np.asarray(last.pose.covariance).reshape(6, 6)
    assert np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)
    assert run.matcher.flag_counts.get("degenerate", 0) == 0
    assert run.matcher.scans / run.matcher.seconds > 50  # the bench measures the real rate


def test_spin_in_place_follows_ground_truth_and_is_flagged():
    """A full turn and more on the spot: within 3 cm and 1°; the scans are flagged as rotation in
    place and their covariance is larger than for the same turn while driving."""
    run = Run(lab(people=False))
    run.drive(0.0, 0.8, 9.0)
    dx, dy, dyaw = run.error()
    turned = sum(abs(normalize_angle(b[1].yaw - a[1].yaw)) for a, b in zip(run.records, run.records[1:]))
    assert turned > 2 * math.pi
    assert math.hypot(dx, dy) < 0.03 and abs(math.degrees(dyaw)) < 1.0
    assert run.matcher.flag_counts.get("rotation", 0) > 0.7 * len(run.records)
    spin = run.records[40][2].covariance
    arc = Run(lab(people=False, start=(0.5, 3.55, 0.0)))
    arc.drive(0.3, 0.8, 5.0)
    turning = arc.records[40][2].covariance
    assert "rotation" not in arc.records[40][2].flags
    assert spin[2, 2] > 4 * turning[2, 2] and spin[0, 0] > 2 * turning[0, 0]


def test_long_featureless_corridor_is_degenerate_and_inflates_the_covariance(tmp_path):
    """Between two long walls with no end in range, translation along them is unobserved: the
    matcher reports (almost) no motion, and says so: every scan is flagged, the weak direction
    is x, and the covariance along x grows to cover the real error."""
    world = tmp_path / "corridor.yaml"
    world.write_text(CORRIDOR)
    run = Run(lab(world=world, map=None, people=False))
    run.drive(0.5, 0.0, 5.0)
    dx, dy, _ = run.error()
    assert dx > 1.0  # KISS-ICP loses the translation along the corridor, as §5.2 measured
    assert abs(dy) < 0.02
    quality = run.records[-1][2]
    assert "degenerate" in quality.flags and quality.translation_ratio < 0.02
    assert abs(quality.weak_direction[0]) > 0.99
    assert quality.covariance[0, 0] > 100 * quality.covariance[1, 1]
    cov = np.asarray(run.records[-1][0].pose.covariance).reshape(6, 6)
    assert abs(dx) < 3 * math.sqrt(cov[0, 0])  # the truth lies within 3 σ
    assert abs(dy) < 3 * math.sqrt(cov[1, 1])


def test_a_person_walking_up_inflates_the_covariance():
    """Dynamic points: a person-sized box walking towards the standing robot moves against the
    previous scan; the share of moved points rises and the covariance with it."""

    def approaching(session: Session, state={"x": 4.0}) -> None:
        session.clear_obstacles()
        state["x"] -= 0.1  # 1 m/s towards the robot
        if state["x"] > 1.2:
            session.add_obstacle(state["x"], 3.55, 0.4, 0.4)

    results = []
    for person in (False, True):
        run = Run(lab(people=False, start=(0.5, 3.55, 0.0)))
        run.drive(0.0, 0.0, 2.5, each=approaching if person else None)
        results.append(run.records)
    quiet = max(r[2].dynamic_ratio for r in results[0])
    busy = max(r[2].dynamic_ratio for r in results[1])
    assert quiet < 0.01 and busy > 0.03
    assert any("dynamic" in r[2].flags for r in results[1])
    trace = lambda records: max(np.trace(r[2].covariance) for r in records[2:])  # noqa: E731
    assert trace(results[1]) > 2 * trace(results[0])


def test_normals_and_information_of_a_wall():
    """A straight wall ahead: normals point along x, and only x and yaw are observed."""
    y = np.linspace(-2, 2, 81)
    wall = np.stack([np.full_like(y, 3.0), y], axis=1)
    normals, valid = scan_normals(wall)
    assert valid[3:-3].all() and not valid[:3].any()
    assert np.allclose(np.abs(normals[valid, 0]), 1.0)
    info = information_matrix(wall[valid], normals[valid])
    assert info[1, 1] == pytest.approx(0.0, abs=1e-9) and info[0, 0] == pytest.approx(valid.sum())


def test_parameters_and_publish_tf(tmp_path):
    """ros2_laser_scan_matcher's frame parameters; a bad one names file, line and expectation
    and nothing is subscribed; CSM-only parameters are reported, not silently taken."""
    path = tmp_path / "lsm.yaml"
    path.write_text("laser_scan_matcher:\n  ros__parameters:\n    base_frame: base_footprint\n"
                    "    publish_odom: laser_odom\n")
    bus = TopicBus()
    with pytest.raises(ParameterError) as err:
        LaserScanMatcher(bus, Buffer(), parameters_for(load_params(path), "laser_scan_matcher"))
    assert f"{path}:4" in str(err.value) and "'publish_odom'" in str(err.value)
    assert "expected '' or an absolute topic name" in str(err.value) and bus.names() == []
    path.write_text("laser_scan_matcher:\n  ros__parameters:\n    base_frame: base_footprint\n"
                    "    publish_tf: true\n    kf_dist_linear: 0.1\n")
    s = Session(lab(people=False))
    matcher = LaserScanMatcher(s.topics, s.tf, parameters_for(load_params(path), "laser_scan_matcher"))
    assert len(matcher.warnings) == 1 and "kf_dist_linear" in matcher.warnings[0]
    seen = []
    s.topics.subscribe("/tf", lambda m: seen.extend(t for t in m.transforms
                                                     if t.header.frame_id == "odom"
                                                     and t.child_frame_id == "base_footprint"))
    s.run(1.0)
    assert any(True for _ in seen) and matcher.scans >= 9
    refused = matcher.parameters.set_parameters_atomically({"publish_tf": "yes"})
    assert not refused.successful and matcher.params.publish_tf is True


def test_fused_odometry_beats_the_wheel_odometry():
    """scenarios/params/ekf.yaml in a short drive with medium wheel slip: the fused estimate
    (/odometry/filtered) stays far closer to the truth than the wheel odometry."""
    s = Session(lab(encoder_noise="medium", people=False, start=(0.5, 1.0, 0.0), seed=3))
    wheel = s.wheel_odometry.params
    wheel.publish_tf = False
    wheel.twist_covariance_diagonal = (1e-4, 1e-4, 1e-6, 1e-6, 1e-6, 9e-4)
    wheel.pose_covariance_diagonal = (2.5e-3, 2.5e-3, 1e-6, 1e-6, 1e-6, 2.5e-3)
    sets = load_params(EKF_YAML)
    LaserScanMatcher(s.topics, s.tf, parameters_for(sets, "laser_scan_matcher"))
    ekf = EkfFilterNode(s.topics, s.tf, parameters_for(sets, "ekf_filter_node"), now_ns=s.now_ns)
    s.scheduler.add(ekf)
    messages = {"/RosAria/pose": [], "/odometry/filtered": []}
    for topic, out in messages.items():
        s.topics.subscribe(topic, out.append)
    truth = {s.now_ns(): s.ground_truth_pose()}
    started = time.monotonic()
    for v, w, seconds in ((0.5, 0.0, 10.0), (0.0, 0.8, 2.0), (0.5, 0.0, 3.0), (0.0, -0.8, 2.0),
                          (0.5, 0.1, 6.0)):
        for _ in range(int(seconds * 10)):
            s.send_cmd_vel(v, w)
            for _ in range(10):
                s.step()
                truth[s.now_ns()] = s.ground_truth_pose()
    assert time.monotonic() - started < 30
    start = truth[0]

    def ate(topic: str) -> float:  # each estimate against the truth at its stamp
        errors = [_error(start, truth[m.header.stamp.nanoseconds()], m) for m in messages[topic]]
        return float(np.sqrt(np.mean(np.square(errors))))
    wheel_ate, fused_ate = ate("/RosAria/pose"), ate("/odometry/filtered")
    assert fused_ate < 0.5 * wheel_ate and fused_ate < 0.05, (fused_ate, wheel_ate)
    assert ekf.updates > 300


def _error(start: Pose2D, truth: Pose2D, msg) -> float:
    est = start.compose(Pose2D.from_pose(msg.pose.pose))
    return math.hypot(est.x - truth.x, est.y - truth.y)


def _kidnapped(min_agreement: float) -> tuple[Run, list[float], float]:
    """Drive 3 s east along the aisle, stop, pick the robot up to the lab's east end (facing
    north-west, bench/localization.py's kidnap) and drive 3 s more. Returns the run, the
    agreement of each scan, and how far the lidar pose moved over the scan after the kidnap."""
    run = Run(lab(people=False, start=(0.5, 3.55, 0.0)), min_agreement=min_agreement)
    run.drive(0.4, 0.0, 3.0)
    run.drive(0.0, 0.0, 2.0)  # at rest: KISS-ICP's constant-velocity guess is no motion
    before = len(run.records)
    run.session.teleport_robot(10.0, 1.2, 2.0)
    run.drive(0.0, 0.0, 0.2)
    first = run.records[before]
    was, now = (Pose2D.from_pose(r[0].pose.pose) for r in (run.records[before - 1], first))
    run.drive(0.3, 0.2, 3.0)
    return run, [r[2].agreement for r in run.records], math.hypot(now.x - was.x, now.y - was.y)


def test_a_kidnap_is_rejected_and_the_map_reseeded():
    """Picked up and put down 8 m away, the first scan does not agree with the previous one
    (KISS-ICP would fit it to the old local map): it is refused, the step is the motion
    prediction (none, at rest), and the map starts again from it, so the motion after the
    kidnap is tracked as well as before it. Every other scan agrees (>= 0.8)."""
    run, agreement, jump = _kidnapped(0.5)
    rejected = [k for k, r in enumerate(run.records) if r[2].rejected]
    assert run.matcher.flag_counts.get("rejected", 0) == 1 and len(rejected) == 1
    k = rejected[0]
    assert agreement[k] < 0.1 and min(agreement[:k] + agreement[k + 1:]) > 0.8
    assert "rejected" in run.records[k][2].flags
    assert jump < 0.01  # the guess at rest (KISS-ICP's jitter): odometry does not notice it
    cov = np.asarray(run.records[k][0].twist.covariance).reshape(6, 6)
    assert cov[0, 0] > 0.5  # (0.1 m)² over (0.1 s)²: the EKF leans on the wheels for it
    # after it, the lidar odometry follows the robot's motion from the new place
    base_truth, base_est = run.records[k][1], Pose2D.from_pose(run.records[k][0].pose.pose)
    truth = base_truth.inverse().compose(run.records[-1][1])
    est = base_est.inverse().compose(Pose2D.from_pose(run.records[-1][0].pose.pose))
    assert math.hypot(truth.x, truth.y) > 0.7  # it drove
    assert math.hypot(truth.x - est.x, truth.y - est.y) < 0.02
    assert abs(math.degrees(normalize_angle(truth.yaw - est.yaw))) < 0.5


def test_without_the_check_kiss_icp_takes_the_kidnap_as_motion():
    """``min_agreement`` 0 takes every registration, as KISS-ICP does: the same kidnap then
    shows up as a motion of the lidar odometry that never happened, and nothing is flagged."""
    run, _, jump = _kidnapped(0.0)
    assert run.matcher.flag_counts.get("rejected", 0) == 0
    assert jump > 0.1, jump
