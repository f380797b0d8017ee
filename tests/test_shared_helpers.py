"""The helpers every module shares: laser_geometry, nav2_util geometry_utils, angles, Buffer.transform."""

import math

import numpy as np
import pytest

from core.geometry import normalize_angle, shortest_angular_distance
from core.laser_geometry import beam_angles, project_laser
from core.messages import Header, LaserScan, Path, Pose, PoseStamped, Time, Transform, TransformStamped, Vector3, Quaternion, Point
from core.nav.geometry_utils import calculate_path_length, euclidean_distance
from core.tf import Buffer


def scan(ranges):
    return LaserScan(angle_min=-math.pi / 2, angle_max=math.pi / 2, angle_increment=math.pi / 2,
                     range_min=0.1, range_max=10.0, ranges=list(ranges))


def test_project_laser_keeps_finite_readings_in_range_in_beam_order():
    pts = project_laser(scan([1.0, math.inf, 2.0]))
    np.testing.assert_allclose(pts, [[0.0, -1.0], [0.0, 2.0]], atol=1e-12)
    assert project_laser(scan([0.05, math.nan, 11.0])).shape == (0, 2)
    np.testing.assert_allclose(project_laser(scan([1.0, 3.0, 2.0]), max_range=2.5), [[0, -1], [0, 2]], atol=1e-12)
    np.testing.assert_allclose(beam_angles(scan([1, 1, 1])), [-math.pi / 2, 0, math.pi / 2])


def pose(x, y, frame="map"):
    return PoseStamped(header=Header(frame_id=frame), pose=Pose(position=Point(x, y, 0.0)))


def test_path_length_and_distance_as_nav2_util():
    poses = [pose(0, 0), pose(3, 4), pose(3, 5)]
    assert euclidean_distance(poses[0], poses[1]) == 5.0
    assert calculate_path_length(Path(poses=poses)) == 6.0
    assert calculate_path_length(poses, 1) == 1.0
    assert calculate_path_length([]) == 0.0


def test_angles():
    assert normalize_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert shortest_angular_distance(math.radians(170), math.radians(-170)) == pytest.approx(math.radians(20))


def test_buffer_transform_pose_stamped():
    tf = Buffer()
    tf.set_transform_static(TransformStamped(header=Header(frame_id="map"), child_frame_id="odom",
                                             transform=Transform(translation=Vector3(1.0, 2.0, 0.0),
                                                                 rotation=Quaternion.from_yaw(math.pi / 2))),
                            "test")
    out = tf.transform(pose(1.0, 0.0, "odom"), "map")
    assert out.header.frame_id == "map"
    assert (out.pose.position.x, out.pose.position.y) == pytest.approx((1.0, 3.0))
    same = pose(1.0, 0.0, "map")
    assert tf.transform(same, "map") is same
