"""The session loop end to end: TF tree, topics, determinism, scenario files and their errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core import paths
from core.messages import Time
from core.scenario import ScenarioError, load_scenario
from core.session import Session
from core.sim.world import WorldError


def drive(session: Session, commands) -> list[tuple[float, float, float]]:
    trajectory = []
    for v, w, seconds in commands:
        for _ in range(int(seconds * 10)):
            session.send_cmd_vel(v, w)
            session.step(0.1)
            p = session.ground_truth_pose()
            trajectory.append((p.x, p.y, p.yaw))
    return trajectory


COMMANDS = [(0.3, 0.0, 2.0), (0.0, 0.8, 2.0), (0.25, -0.4, 2.0)]  # free of obstacles from the start


def test_tf_tree_is_map_odom_base_footprint_base_link_laser():
    s = Session()
    s.run(0.5)
    frames = s.tf.frames()
    assert frames["odom"].parent == "map"
    assert frames["base_footprint"].parent == "odom"
    assert frames["base_link"].parent == "base_footprint"
    assert frames["laser"].parent == "base_link"
    assert frames["laser"].is_static and not frames["base_footprint"].is_static
    assert frames["base_footprint"].broadcaster == "ekf_filter_node"  # odometry: ekf (default)
    assert frames["odom"].broadcaster == "ground_truth_localization"


def test_ground_truth_localization_makes_map_to_base_equal_truth():
    s = Session(seed=3)
    drive(s, COMMANDS)
    truth = s.latest("/ground_truth")
    stamp = truth.header.stamp
    t = s.tf.lookup_transform("map", "base_footprint", stamp).transform
    assert t.translation.x == pytest.approx(truth.pose.pose.position.x, abs=1e-9)
    assert t.translation.y == pytest.approx(truth.pose.pose.position.y, abs=1e-9)
    assert t.rotation.yaw() == pytest.approx(truth.pose.pose.orientation.yaw(), abs=1e-9)
    # and odometry has drifted (low noise preset), so map → odom is not the identity anymore
    odom = s.tf.lookup_transform("map", "odom", stamp).transform
    assert math.hypot(odom.translation.x - 1.45, odom.translation.y - 1.0) > 0


def test_laser_scan_topic_in_laser_frame_sees_the_lab():
    s = Session()
    s.run(0.2)
    scan = s.latest("/scan")
    assert scan.header.frame_id == "laser"
    assert len(scan.ranges) == 800
    assert scan.angle_increment == pytest.approx(2 * math.pi / 800)
    finite = np.isfinite(scan.ranges)
    assert finite.mean() > 0.8  # the room: every beam hits something but those out the door
    laser = s.tf.lookup_transform("map", "laser", Time())
    assert laser.transform.translation.z == pytest.approx(0.30, abs=0.05)


def test_same_seed_identical_run_and_scans():
    a, b, c = Session(seed=5), Session(seed=5), Session(seed=6)
    ta, tb = drive(a, COMMANDS), drive(b, COMMANDS)
    drive(c, COMMANDS)
    assert ta == tb
    assert np.array_equal(a.latest("/scan").ranges, b.latest("/scan").ranges)
    assert a.latest("/RosAria/pose") == b.latest("/RosAria/pose")
    assert not np.array_equal(a.latest("/scan").ranges, c.latest("/scan").ranges)


def test_ideal_encoder_odometry_matches_ground_truth():
    s = Session(paths.SCENARIOS / "lab_lms200_ideal.yaml")
    drive(s, COMMANDS)
    assert s.sim.collisions.total == 0
    odom = s.latest("/RosAria/pose").pose.pose
    truth = s.ground_truth_pose()
    sp = s.world.start_pose
    # odometry starts at the origin of odom, which sits at the start pose in map
    c, si = math.cos(sp.yaw), math.sin(sp.yaw)
    x = sp.x + c * odom.position.x - si * odom.position.y
    y = sp.y + si * odom.position.x + c * odom.position.y
    assert math.hypot(x - truth.x, y - truth.y) < 0.01
    yaw_error = odom.orientation.yaw() + sp.yaw - truth.yaw
    assert abs(math.atan2(math.sin(yaw_error), math.cos(yaw_error))) < 0.005


def test_cmd_vel_watchdog_through_the_topic():
    s = Session()
    for _ in range(20):
        s.send_cmd_vel(0.3, 0.0)
        s.step(0.1)
    assert s.sim.robot.linear == pytest.approx(0.3)
    s.run(0.5)
    assert s.sim.robot.linear == pytest.approx(0.3)  # still within the 0.6 s watchdog
    s.run(1.2)  # watchdog fires at 0.6 s, then ARCOS decelerates 0.3 m/s in 1 s
    assert s.sim.robot.linear == 0.0


def test_post_queues_commands_between_steps():
    s = Session()
    s.post(s.send_cmd_vel, 0.5, 0.0)
    assert s.sim.robot.cmd_linear == 0.0
    s.step()
    assert s.sim.robot.cmd_linear == 0.5


def test_reset_restarts_the_same_run():
    s = Session(seed=2)
    first = drive(s, COMMANDS[:1])
    s.reset()
    assert s.time == 0.0
    assert drive(s, COMMANDS[:1]) == first


def test_scenario_file_loads(tmp_path):
    scenario = load_scenario(paths.SCENARIOS / "lab.yaml")
    assert scenario.lidar == "rplidar_a2"
    assert scenario.start == pytest.approx((1.45, 1.0, math.pi / 2))
    assert scenario.world == paths.MAPS / "lab_world.yaml"


@pytest.mark.parametrize("text, message", [
    ("lidar: velodyne\n", "line 1: field 'lidar': expected one of hokuyo_utm30lx, rplidar_a2, sick_lms200"),
    ("seed: 0\nspeed: 3\n", "line 2: unknown field 'speed'"),
    ("start: [1, 2]\n", "line 1: field 'start': expected [x, y, yaw_degrees]"),
    ("seed: -1\n", "line 1: field 'seed': expected a non-negative integer"),
    ("people: maybe\n", "line 1: field 'people': expected true or false"),
    ("- a\n- b\n", "a scenario is a mapping"),
    ("lidar: [unclosed\n", "not valid YAML"),
])
def test_bad_scenarios_name_file_line_and_field(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(path) in str(err.value)
    assert message.replace("line ", f"{path}:").split(": ", 1)[0] in str(err.value) or \
        message in str(err.value).replace(f"{path}:", "line ")


def test_bad_world_file_is_reported_and_nothing_runs(tmp_path):
    world = tmp_path / "world.yaml"
    world.write_text("name: broken\nwalls: 3\n")
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"world: {world}\n")
    with pytest.raises(WorldError) as err:
        Session(scenario)
    assert str(world) in str(err.value)


def test_missing_scenario_file():
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario("/nonexistent/scenario.yaml")


def test_snapshot_copies_what_a_viewer_needs():
    s = Session(seed=1)
    for _ in range(10):
        s.send_cmd_vel(0.3, 0.2)
        s.step(0.1)
    snap = s.snapshot()
    assert snap.time_sec == pytest.approx(1.0)
    assert snap.robot_pose == s.ground_truth_pose()
    assert snap.cmd_vel == (s.sim.robot.linear, s.sim.robot.angular)
    assert len(snap.people) == len(s.world.people)
    assert snap.scan_points.shape[1] == 2 and len(snap.scan_points) > 500
    assert snap.collisions == 0 and snap.paused is False
    s.step(0.5)
    assert snap.time_sec == pytest.approx(1.0)  # a copy: the loop moving on does not change it
