"""With ideal encoders, wheel odometry (/joint_states → /RosAria/pose) is the ground truth at the
time of each message: at rest, spinning in place at any rate, and on arcs, ramps included.

The encoders count the wheel travel of the physics step that moved the body (the previous tick's
wheel speeds, core.sim.simulator.Simulator.step), so there is no lead or lag between the two
beyond quantisation. What a reader that samples /RosAria/pose faster than its 10 Hz sees is the
last message, on average 45 ms old: that age (≈ 18 mm at 0.4 m/s, ≈ 13° at 300°/s) is the
publishing rate, not an error of the odometry, and the last test pins it down.
"""

from __future__ import annotations

import math

import pytest

from core.geometry import Pose2D, normalize_angle
from core.scenario import Scenario
from core.session import Session

START = (1.0, 1.0, 0.0)  # free space in the lab: nothing within reach of these drives


def session() -> Session:
    return Session(Scenario(navigation=False, people=False, start=START, odometry="wheel",
                            encoder_noise="ideal"))


def paired_errors(s: Session, drives: list[tuple[float, float, float]],
                  rest: float = 1.0) -> tuple[float, float, float]:
    """Drive, then rest; compare every /RosAria/pose with the /ground_truth of the same stamp.
    Returns (largest position error m, largest yaw error rad, how much the truth turned, rad,
    either way)."""
    start = s.ground_truth_pose()
    truth: dict[int, Pose2D] = {}
    pairs: list[tuple[int, Pose2D]] = []
    s.topics.subscribe("/ground_truth", lambda m: truth.__setitem__(
        m.header.stamp.nanoseconds(), Pose2D.from_pose(m.pose.pose)))
    s.topics.subscribe("/RosAria/pose", lambda m: pairs.append(
        (m.header.stamp.nanoseconds(), start.compose(Pose2D.from_pose(m.pose.pose)))))
    turned, last_yaw = 0.0, start.yaw
    for v, w, seconds in drives:
        for _ in range(int(round(seconds * 10))):
            s.drive(v, w, 0.1)
            yaw = s.ground_truth_pose().yaw
            turned += abs(normalize_angle(yaw - last_yaw))
            last_yaw = yaw
    s.run(rest)
    matched = [(truth[t], est) for t, est in pairs if t in truth]
    assert len(matched) >= 0.9 * len(pairs) > 10  # both publish on the 100 ms grid
    assert s.sim.collisions.total == 0
    pos = max(math.hypot(g.x - e.x, g.y - e.y) for g, e in matched)
    yaw = max(abs(normalize_angle(g.yaw - e.yaw)) for g, e in matched)
    return pos, yaw, turned


def test_at_rest_the_robot_and_its_odometry_stay_put():
    s = session()
    start = s.ground_truth_pose()
    pos, yaw, _ = paired_errors(s, [], rest=2.0)
    end = s.ground_truth_pose()
    assert (end.x, end.y, end.yaw) == (start.x, start.y, start.yaw)  # not a hair, not a degree
    assert pos == 0.0 and yaw == 0.0


@pytest.mark.parametrize("w", [1.0, -1.0, math.radians(300.0)])
def test_spinning_in_place_odometry_is_the_truth_at_every_message(w):
    s = session()
    pos, yaw, turned = paired_errors(s, [(0.0, w, 4.0)])
    assert turned > 3.0  # it really spun (ramp at 100°/s² included), then braked
    assert pos < 1e-4
    assert yaw < math.radians(0.02)  # quantisation: 1 tick is 8e-6 m of wheel travel


@pytest.mark.parametrize("drives", [
    [(0.4, 0.3, 5.0)],
    [(0.6, 0.8, 2.0), (0.3, -1.2, 2.0)],  # a reversal of the turn while moving
    [(-0.3, 0.5, 3.0)],  # backwards
])
def test_on_arcs_odometry_is_the_truth_at_every_message(drives):
    s = session()
    pos, yaw, turned = paired_errors(s, drives)
    assert turned > 0.5
    # One exact arc per 100 ms reading: while the speed changes under a constant turn rate the
    # path's curvature changes inside the reading, a·ω·T³/12 ≈ 2e-5 m a reading at 0.3 m/s²,
    # 0.8 rad/s (≈ 1 mm over the ramps of the second drive). Counting the wrong tick's wheel
    # speeds would lead or lag by v·dt = 4-6 mm.
    assert pos < 1.5e-3
    assert yaw < math.radians(0.02)


def test_a_faster_reader_sees_the_last_10_hz_message_at_most_90_ms_old():
    s = session()
    start = s.ground_truth_pose()
    ages, errors = [], []
    for _ in range(30):
        s.send_cmd_vel(0.4, 0.3)
        for _ in range(10):
            s.step()
            odom = s.latest("/RosAria/pose")
            age = s.clock.now_ns - odom.header.stamp.nanoseconds()
            ages.append(age)
            est = start.compose(Pose2D.from_pose(odom.pose.pose))
            truth = s.ground_truth_pose()
            errors.append((age, math.hypot(est.x - truth.x, est.y - truth.y)))
    assert max(ages) == 90_000_000 and min(ages) == 0
    assert sum(ages) / len(ages) == pytest.approx(45e6)
    # a fresh message is the truth; an old one is as far behind as the robot went meanwhile
    assert max(e for a, e in errors if a == 0) < 5e-4
    assert max(e for a, e in errors[100:] if a == 90_000_000) > 0.03


def test_braking_after_a_turn_keeps_turning_as_the_decel_limit_says_and_odometry_sees_it():
    # "It turns at rest": after drive() returns the robot still brakes at RotDecel 100°/s², so
    # a 0.5 rad/s turn goes on for ω²/(2·α) ≈ 4.1° with the motors still running, not at rest.
    s = session()
    s.drive(0.0, 0.5, 2.0)
    before = s.ground_truth_pose()
    odom_before = Pose2D.from_pose(s.latest("/RosAria/pose").pose.pose)
    s.run(1.0)
    after = s.ground_truth_pose()
    odom_after = Pose2D.from_pose(s.latest("/RosAria/pose").pose.pose)
    braked = normalize_angle(after.yaw - before.yaw)
    alpha = s.sim.robot.params.rot_decel
    assert braked == pytest.approx(0.5 ** 2 / (2 * alpha), abs=math.radians(0.3))
    assert math.degrees(braked) == pytest.approx(4.1, abs=0.3)
    assert normalize_angle(odom_after.yaw - odom_before.yaw) == pytest.approx(braked, abs=1e-4)
    assert s.sim.robot.angular == 0.0
