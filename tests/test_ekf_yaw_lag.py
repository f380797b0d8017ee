"""The EKF's yaw lag while turning (issue 10; AMCL's note: odom → base lags the truth by about
73 ms), measured against the simulator's ground truth.

Why it lags: scenarios/params/ekf.yaml fuses yaw only as vyaw (the seed report's x, y, z, vyaw).
Both inputs' yaw rates are pose differences over the last 0.1 s (RosAria's and
ros2_laser_scan_matcher's twist), and robot_localization's constant-velocity prediction moves
the yaw from t to t + 0.1 s with the rate known at t, so the yaw increments come one
measurement period late. That is the filter's semantics for this configuration, as in
robot_localization, not a stamp bug: the transform the filter publishes is stamped with the
time it estimates (the last measurement's, which with fresh inputs is now), the lidar odometry
on its own does not lag, the filter lags as much on the lidar's vyaw alone, and fusing the scan
matcher's yaw as well takes the lag away.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.geometry import Pose2D
from core.scenario import Scenario
from core.session import Session

LIDAR_YAW = {"odom1_config": [True, True, True, False, False, True, False, False, False,
                              False, False, True, False, False, False]}
PERIOD = 0.1  # s: the wheel odometry's and the lidar's rate


def measure(odometry: str, overrides: dict | None = None) -> tuple[float, float]:
    """(lag in s, the latest odom → base_footprint's age in s at the checks) while driving
    arcs of changing curvature: the delay d that best lines up the estimate's yaw increments
    with the truth's, found on a 10 ms grid."""
    s = Session(Scenario(navigation=False, seed=1, encoder_noise="ideal", odometry=odometry,
                         start=(4.0, 2.2, 0.0)))
    if overrides:
        result = s.set_parameters_atomically("/ekf_filter_node", overrides)
        assert result.successful, result.reason
    s.run(1.0)
    truth, estimate, ages = [], [], []
    for i in range(80):  # 8 s: the turn rate swings between -0.9 and 0.9 rad/s
        s.send_cmd_vel(0.3, 0.9 * math.sin(2 * math.pi * i / 40))
        s.step(PERIOD)
        ts = s.tf.lookup_transform("odom", "base_footprint")
        ages.append(s.time - ts.header.stamp.nanoseconds() * 1e-9)
        truth.append(s.ground_truth_pose().yaw)
        estimate.append(Pose2D.from_transform(ts.transform).yaw)
    truth, estimate = np.unwrap(truth), np.unwrap(estimate)
    t = PERIOD * np.arange(len(truth))
    delays = np.arange(-0.05, 0.3, 0.01)
    cost = [np.mean((np.diff(estimate) - np.diff(np.interp(t - d, t, truth)))[5:] ** 2)
            for d in delays]
    return float(delays[int(np.argmin(cost))]), max(ages)


def test_the_scan_matcher_alone_does_not_lag():
    lag, age = measure("lidar")
    assert abs(lag) <= 0.02 and age < 1e-9


@pytest.mark.parametrize("inputs", ["both", "lidar only"])
def test_fused_yaw_lags_one_measurement_period_with_the_seed_config(inputs):
    """vyaw-only yaw: about one period late, with both inputs or the scan matcher's alone (so
    the lag is the rate integration's, not the wheels'), and the transform is not stale."""
    lag, age = measure("ekf", {"odom0_config": [False] * 15} if inputs == "lidar only" else None)
    assert 0.6 * PERIOD <= lag <= 1.4 * PERIOD
    assert age < 1e-9  # stamped at the filter's time, which is now: no missing prediction


def test_fusing_the_scan_matchers_yaw_removes_the_lag():
    lag, age = measure("ekf", LIDAR_YAW)
    assert abs(lag) <= 0.03 and age < 1e-9
