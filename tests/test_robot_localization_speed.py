"""The EKF's differential pose preparation in scalar arithmetic (measurement.relative_motion)
against the numpy 4×4 formula it replaced, kept here as the reference: within 1e-12 on planar
drives like the lab's lidar odometry and on arbitrary 3-D poses, with and without a rotated
sensor frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.estimation.robot_localization.measurement import (FrameSettings, MeasurementQueue,
                                                            _rigid_inverse, relative_motion)
from core.estimation.robot_localization.rotations import (block_rotation, matrix_to_rpy,
                                                          rotate_mask, rpy_to_matrix)
from core.messages import Header, Quaternion, Transform, TransformStamped, Vector3
from core.tf import Buffer
from core.estimation.robot_localization.state import STATE_SIZE


def pose_matrix(x, y, z, roll, pitch, yaw) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rpy_to_matrix(roll, pitch, yaw)
    m[:3, 3] = (x, y, z)
    return m


def reference_differential(prev_pose, prev_cov, measured, cov, dt, to_base, mask):
    """The old _differential's arithmetic: values[6:12], covariance[6:12, 6:12], mask[6:12]."""
    delta = _rigid_inverse(prev_pose) @ measured
    if to_base is None:
        return (np.concatenate([delta[:3, 3] / dt, np.array(matrix_to_rpy(delta[:3, :3])) / dt]),
                (cov + prev_cov) * dt, mask[0:6])
    rotation = to_base[:3, :3]
    r6 = block_rotation(rotation)
    values = np.concatenate([rotation @ delta[:3, 3] / dt,
                             rotation @ np.array(matrix_to_rpy(delta[:3, :3])) / dt])
    return (values, (r6 @ cov @ r6.T + r6 @ prev_cov @ r6.T) * dt,
            np.concatenate([rotate_mask(rotation, mask[0:3]), rotate_mask(rotation, mask[3:6])]))


def trajectories(rng):
    """Poses in sequence: a planar drive at 10 Hz (the lab's /laser_odom), far from the origin,
    and arbitrary 3-D poses (gimbal lock included)."""
    x = y = yaw = 0.0
    planar = []
    for _ in range(400):
        yaw += rng.normal(0.0, 0.05)
        x, y = x + 0.05 * math.cos(yaw), y + 0.05 * math.sin(yaw)
        planar.append(pose_matrix(x, y, 0.0, 0.0, 0.0, yaw))
    yield planar
    yield [pose_matrix(1e3 + rng.normal(), -2e3 + rng.normal(), 0.0, 0.0, 0.0,
                       rng.uniform(-math.pi, math.pi)) for _ in range(100)]
    yield [pose_matrix(*rng.uniform(-10, 10, 3), *rng.uniform(-math.pi, math.pi, 3))
           for _ in range(300)]
    yield [pose_matrix(0.0, 0.0, 0.0, 0.3, math.pi / 2, 0.1),
           pose_matrix(0.1, 0.0, 0.0, 0.3, math.pi / 2, 0.2),
           pose_matrix(0.1, 0.0, 0.0, 0.0, -math.pi / 2, 0.0)]


def test_relative_motion_matches_the_4x4_product():
    rng = np.random.default_rng(5)
    for poses in trajectories(rng):
        for prev, cur in zip(poses, poses[1:]):
            delta = _rigid_inverse(prev) @ cur
            ref = np.concatenate([delta[:3, 3], matrix_to_rpy(delta[:3, :3])])
            np.testing.assert_allclose(relative_motion(prev, cur), ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("sensor_yaw", [None, 0.7])
def test_differential_matches_the_old_formula(sensor_yaw):
    tf = Buffer()
    child = "base_link"
    to_base = None
    if sensor_yaw is not None:
        child = "lidar_odom"
        q = (0.0, 0.0, math.sin(sensor_yaw / 2), math.cos(sensor_yaw / 2))
        tf.set_transform(TransformStamped(Header(frame_id="base_link"), child, Transform(
            Vector3(0.2, -0.1, 0.3), Quaternion(*q))), is_static=True)
        to_base = pose_matrix(0.2, -0.1, 0.3, 0.0, 0.0, sensor_yaw)
    queue = MeasurementQueue(tf, FrameSettings(), lambda: np.zeros(STATE_SIZE))
    rng = np.random.default_rng(9)
    mask = np.zeros(STATE_SIZE, dtype=bool)
    mask[[0, 1, 5]] = True
    stamp, checked = 10**9, 0
    for poses in trajectories(rng):
        queue.previous.clear()
        prev = None
        for measured in poses:
            a = rng.normal(size=(6, 6))
            cov = a @ a.T * 1e-3
            stamp += int(rng.integers(5e7, 2e8))
            out = queue._differential("odom0", measured, cov, stamp, child, mask)
            if prev is not None:
                dt = (stamp - prev[2]) * 1e-9
                values, covariance, m = reference_differential(prev[0], prev[1], measured, cov,
                                                               dt, to_base, mask)
                # the motion within 1e-12 (m, rad): the rates within 1e-12 / dt
                np.testing.assert_allclose(out.values[6:12], values, rtol=0, atol=1e-12 / dt)
                np.testing.assert_allclose(out.covariance[6:12, 6:12], covariance, rtol=0,
                                           atol=1e-12)
                assert out.mask[6:12].tolist() == m.tolist()
                assert not out.values[:6].any() and not out.values[12:].any()
                checked += 1
            prev = (measured, cov, stamp)
    assert checked > 700
