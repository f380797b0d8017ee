"""Time handling of the ``amcl`` node (issue 11's yaw decomposition): nav2_amcl reads
odom → base at the scan's stamp (tf2's lookup at that time, interpolated between the odometry's
samples), not the latest transform, and a scan whose transform has not arrived waits for it
(tf2's MessageFilter); /amcl_pose carries the scan's stamp and map → odom is built from the odom
pose at that stamp. A bare TopicBus and tf Buffer, so every stamp is the test's; and, in a
session, that a moving robot's /scan is cast from its pose at the scan's stamp (the truth the
localization bench compares /amcl_pose with), not from the pose one physics step before."""

from __future__ import annotations

import math

import numpy as np

from core.estimation.amcl import AmclNode
from core.geometry import Pose2D
from core.scenario import Scenario
from core.session import Session
from core.sim.lidar import cast_rays
from core.messages import (Header, LaserScan, MapMetaData, OccupancyGrid, Point, Pose,
                           Quaternion, TFMessage, Time)
from core.tf import Buffer
from core.topics import TopicBus


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


class Rig:
    """An amcl node on a 10 m × 10 m free map, with the test publishing odom → base_footprint
    and scans by hand (the Buffer is fed from /tf before amcl's own /tf callback runs)."""

    def __init__(self) -> None:
        self.topics, self.tf = TopicBus(), Buffer()
        self.topics.subscribe("/tf", lambda msg: [self.tf.set_transform(t, "test") for t in msg.transforms])
        laser = Pose2D(0.0, 0.0, 0.0).to_transform_stamped("base_footprint", "laser", Time())
        self.tf.set_transform_static(laser, "test")
        params = {"set_initial_pose": True, "initial_pose.x": 5.0, "initial_pose.y": 5.0,
                  "update_min_d": 0.1, "update_min_a": 0.1, "min_particles": 50,
                  "max_particles": 100}
        self.node = AmclNode(self.topics, self.tf, np.random.default_rng(0), params,
                             tf_topic="/amcl/tf")
        info = MapMetaData(resolution=0.1, width=100, height=100,
                           origin=Pose(Point(0.0, 0.0, 0.0), Quaternion.from_yaw(0.0)))
        cells = np.zeros((100, 100), dtype=np.int8)
        cells[:, 0] = cells[:, -1] = cells[0, :] = cells[-1, :] = 100
        self.topics.publish("/map", OccupancyGrid(header=Header(frame_id="map"), info=info,
                                                  data=cells.reshape(-1)), "test")
        self.poses: list = []
        self.topics.subscribe("/amcl_pose", self.poses.append)

    def odom(self, seconds: float, x: float, yaw: float) -> None:
        ts = Pose2D(x, 0.0, yaw).to_transform_stamped("odom", "base_footprint",
                                                      Time.from_nanoseconds(_ns(seconds)))
        self.topics.publish("/tf", TFMessage(transforms=[ts]), "odometry")

    def scan(self, seconds: float) -> None:
        n = 90
        self.topics.publish("/scan", LaserScan(
            header=Header(stamp=Time.from_nanoseconds(_ns(seconds)), frame_id="laser"),
            angle_min=-math.pi, angle_max=-math.pi + (n - 1) * 2 * math.pi / n,
            angle_increment=2 * math.pi / n, range_min=0.1, range_max=10.0,
            ranges=[4.0] * n), "lidar")


def test_odom_pose_is_read_at_the_scan_stamp_interpolated_not_the_latest():
    rig = Rig()
    rig.odom(1.0, 0.0, 0.0)
    rig.odom(1.2, 0.2, 0.4)  # the latest transform is newer than the scan
    rig.scan(1.1)
    assert np.allclose(rig.node._pf_odom_pose, [0.1, 0.0, 0.2], atol=1e-9)  # halfway: interpolated
    assert rig.poses and rig.poses[-1].header.stamp.nanoseconds() == _ns(1.1)
    # map → odom = the pose at the scan (the initial pose, all particles on it) ⊖ odom at the scan
    m2o = rig.node.map_to_odom
    at_scan = m2o.compose(Pose2D(0.1, 0.0, 0.2))
    assert math.isclose(at_scan.x, 5.0, abs_tol=1e-9) and math.isclose(at_scan.y, 5.0, abs_tol=1e-9)
    assert math.isclose(at_scan.yaw, 0.0, abs_tol=1e-9)


def test_a_scan_newer_than_its_odometry_waits_for_it_then_uses_the_pose_at_its_stamp():
    rig = Rig()
    rig.odom(1.0, 0.0, 0.0)
    rig.scan(1.0)  # the first scan: stores the odom pose
    updates = rig.node.filter_updates
    rig.scan(1.3)  # odom → base is known only up to 1.0: the scan waits (no extrapolation)
    assert rig.node.filter_updates == updates and len(rig.node._pending) == 1
    rig.odom(1.2, 0.2, 0.0)
    assert len(rig.node._pending) == 1  # still older than the scan
    rig.odom(1.4, 0.4, 0.0)  # now the scan's stamp lies between two samples
    assert not rig.node._pending
    assert rig.node.filter_updates == updates + 1  # 0.3 m > update_min_d 0.1
    assert np.allclose(rig.node._pf_odom_pose, [0.3, 0.0, 0.0], atol=1e-9)


def test_a_moving_robots_scan_is_cast_from_its_pose_at_the_scan_stamp():
    """The ranges of /scan against noise-free casts from the true laser pose at the stamp and
    from that pose moved one physics step (10 ms of travel) back or ahead along the heading: the
    stamp's pose fits best. A scan a step old would be a lag along the heading growing with the
    speed (issue 11's 1.3 cm lag is not that: bench/localization.py's docstring)."""
    session = Session(Scenario(navigation=False, seed=0, people=False))
    session.set_robot_pose(3.0, 3.4, 0.0)  # 6 m free ahead, east along y = 3.4
    offset = session.laser_frame_offset
    lidar = session.sim.lidar
    seen: list[tuple[Pose2D, np.ndarray]] = []
    session.topics.subscribe("/scan", lambda msg: seen.append(
        (session.ground_truth_pose(), np.asarray(msg.ranges, dtype=float))))
    for _ in range(30):  # 3 s: the ARCOS ramp reaches 0.5 m/s after 1.7 s
        session.send_cmd_vel(0.5, 0.0)
        session.step(0.1)
    residual = np.zeros(3)
    scans = 0
    for (before, _), (truth, ranges) in zip(seen, seen[1:]):
        speed = math.hypot(truth.x - before.x, truth.y - before.y) / 0.1
        if speed < 0.3:
            continue
        scans += 1
        step = speed * 0.01  # one physics step's travel
        laser = truth.compose(Pose2D(offset.x, offset.y, offset.yaw))
        for k, shift in enumerate((-step, 0.0, step)):
            cast = cast_rays(session.sim.lidar_segments(), laser.x + shift * math.cos(truth.yaw),
                             laser.y + shift * math.sin(truth.yaw), laser.yaw, lidar.angles,
                             lidar.preset.range_max, oriented=True)
            both = np.isfinite(ranges) & np.isfinite(cast)
            residual[k] += np.mean((ranges[both] - cast[both]) ** 2)
    assert scans >= 10
    residual /= scans
    # the noise alone (σ 1 cm: 1e-4 m²) at the stamp's pose; a step off (5 mm) moves every range
    # and, above all, the beams that graze an edge hit or miss it (measured: 1.0e-4 against
    # 0.11 m²; with the lidar casting from the pose before the physics step, 0.12 at the stamp)
    assert residual[1] < 1.3e-4
    assert residual[1] < 0.9 * residual[0] and residual[1] < 0.9 * residual[2]
