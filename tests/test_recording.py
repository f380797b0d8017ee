"""Recording to MCAP in ROS 2 types: written with rosbags + mcap (core.recording), decoded back
here with a second library, mcap-ros2-support, which parses the stored .msg schemas itself."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory

from core.messages import Time
from core.recording import DEFAULT_TOPICS, Recorder, Ros2Codec
from core.session import Session
from core.validate import CommandError

ROOT = Path(__file__).resolve().parents[1]
AMCL = ROOT / "scenarios" / "lab_amcl.yaml"


def _decoded(path: Path) -> dict[str, list]:
    """topic -> [(log_time, schema name, decoded message)] with mcap-ros2-support."""
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            out.setdefault(channel.topic, []).append((message.log_time, schema.name, decoded))
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """10 s of the AMCL lab on its way to a goal, recorded; the originals kept beside it."""
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    session = Session(AMCL)
    originals: dict[str, list] = {}
    for topic in ("/scan", "/ground_truth", "/tf", "/amcl_pose", "/particle_cloud", "/map",
                  "/plan", "/joint_states", "/cmd_vel", "/odometry/filtered", "/laser_odom"):
        session.topics.subscribe(topic, lambda m, t=topic: originals.setdefault(t, []).append(
            (session.clock.now_ns, m)))
    session.record(path)
    session.go_to_pose(4.6, 3.9, 0.0)
    session.run(10.0)
    stats = session.stop_recording()
    return path, originals, stats, _decoded(path), session


def test_every_default_topic_is_recorded_in_its_ros2_type(recorded):
    path, _, stats, decoded, _ = recorded
    types = {topic: entries[0][1] for topic, entries in decoded.items()}
    assert types == {
        "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
        "/scan": "sensor_msgs/msg/LaserScan", "/joint_states": "sensor_msgs/msg/JointState",
        "/RosAria/pose": "nav_msgs/msg/Odometry", "/laser_odom": "nav_msgs/msg/Odometry",
        "/odometry/filtered": "nav_msgs/msg/Odometry", "/amcl_pose":
        "geometry_msgs/msg/PoseWithCovarianceStamped", "/particle_cloud":
        "nav2_msgs/msg/ParticleCloud", "/map": "nav_msgs/msg/OccupancyGrid",
        "/plan": "nav_msgs/msg/Path", "/local_plan": "nav_msgs/msg/Path",
        "/cmd_vel": "geometry_msgs/msg/Twist", "/ground_truth": "nav_msgs/msg/Odometry",
        "/behavior_tree_log": "nav2_msgs/msg/BehaviorTreeLog",
        "/behavior_tree_xml": "std_msgs/msg/String"}
    assert stats.skipped == 0
    assert {t: len(v) for t, v in decoded.items()} == stats.messages
    assert len(DEFAULT_TOPICS) == len(types)


def test_file_is_ros2_profile_with_run_metadata(recorded):
    path, *_ = recorded
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
    assert meta["navlab"]["seed"] == "0"
    assert meta["navlab"]["scenario"] == "lab_amcl"
    assert meta["navlab"]["scenario_file"].endswith("lab_amcl.yaml")
    assert meta["navlab"]["version"]
    assert summary.statistics.message_count > 1000
    assert summary.statistics.message_end_time <= 10_000_000_000  # simulated time, not the wall


def test_scan_decodes_to_the_published_message_at_sim_time(recorded):
    _, originals, _, decoded, _ = recorded
    assert len(decoded["/scan"]) == len(originals["/scan"]) > 50
    for (log_time, _, got), (now_ns, want) in zip(decoded["/scan"], originals["/scan"]):
        assert log_time == now_ns == want.header.stamp.nanoseconds()
        assert (got.header.stamp.sec, got.header.stamp.nanosec) == (want.header.stamp.sec,
                                                                    want.header.stamp.nanosec)
        assert got.header.frame_id == want.header.frame_id == "laser"
        assert got.angle_increment == pytest.approx(want.angle_increment, rel=1e-6)
        np.testing.assert_array_equal(np.asarray(got.ranges, np.float32),
                                      np.asarray(want.ranges, np.float32))


def test_odometry_tf_and_pose_decode_field_by_field(recorded):
    _, originals, _, decoded, _ = recorded
    for topic in ("/ground_truth", "/odometry/filtered", "/laser_odom"):
        assert len(decoded[topic]) == len(originals[topic])
        for (_, _, got), (_, want) in zip(decoded[topic], originals[topic]):
            assert got.child_frame_id == want.child_frame_id
            p, q = got.pose.pose.position, want.pose.pose.position
            assert (p.x, p.y, p.z) == (q.x, q.y, q.z)
            assert list(got.pose.covariance) == list(map(float, want.pose.covariance))
            assert got.twist.twist.angular.z == want.twist.twist.angular.z
    tf_got = [(t.header.frame_id, t.child_frame_id, t.transform.rotation.w)
              for _, _, m in decoded["/tf"] for t in m.transforms]
    tf_want = [(t.header.frame_id, t.child_frame_id, t.transform.rotation.w)
               for _, m in originals["/tf"] for t in m.transforms]
    assert tf_got == tf_want and ("map", "odom") in {(a, b) for a, b, _ in tf_got}
    for (_, _, got), (_, want) in zip(decoded["/amcl_pose"], originals["/amcl_pose"]):
        assert got.pose.pose.orientation.z == want.pose.pose.orientation.z
        assert list(got.pose.covariance) == list(want.pose.covariance)


def test_particle_cloud_map_and_plan_decode(recorded):
    _, originals, _, decoded, _ = recorded
    assert len(decoded["/particle_cloud"]) == len(originals["/particle_cloud"]) > 0
    (_, _, got), (_, want) = decoded["/particle_cloud"][-1], originals["/particle_cloud"][-1]
    poses, weights = want.poses_array(), want.weights_array()
    assert len(got.particles) == len(poses) > 100
    for i in (0, len(poses) // 2, len(poses) - 1):
        particle = got.particles[i]
        assert particle.pose.position.x == poses[i, 0] and particle.pose.position.y == poses[i, 1]
        yaw = 2 * math.atan2(particle.pose.orientation.z, particle.pose.orientation.w)
        assert math.remainder(yaw - poses[i, 2], 2 * math.pi) == pytest.approx(0, abs=1e-9)
        assert particle.weight == weights[i]
    assert got.header.frame_id == "map"
    (_, _, grid), = decoded["/map"]
    want_map = originals["/map"][0][1]
    assert (grid.info.width, grid.info.height) == (want_map.info.width, want_map.info.height)
    assert grid.info.resolution == pytest.approx(want_map.info.resolution)
    np.testing.assert_array_equal(np.asarray(grid.data, np.int8), np.asarray(want_map.data, np.int8))
    got_plan, want_plan = decoded["/plan"][-1][2], originals["/plan"][-1][1]
    assert len(got_plan.poses) == len(want_plan.poses) > 2
    assert got_plan.poses[-1].pose.position.x == want_plan.poses[-1].pose.position.x


def test_behavior_tree_log_and_xml(recorded):
    *_, decoded, session = recorded
    (_, _, xml), = decoded["/behavior_tree_xml"]
    assert xml.data == session.behavior_tree_xml and "<root" in xml.data
    names = {node.name for node in session.behavior_tree.nodes}
    events = [e for _, _, m in decoded["/behavior_tree_log"] for e in m.event_log]
    assert len(events) > 10
    assert {e.node_name for e in events} <= names
    assert {e.current_status for e in events} <= {"IDLE", "RUNNING", "SUCCESS", "FAILURE"}
    assert any(e.node_name == "ComputePathToPose" and e.current_status == "SUCCESS" for e in events)
    stamps = [Time(e.timestamp.sec, e.timestamp.nanosec).nanoseconds() for e in events]
    assert stamps == sorted(stamps)
    for log_time, _, msg in decoded["/behavior_tree_log"]:
        assert Time(msg.timestamp.sec, msg.timestamp.nanosec).nanoseconds() == log_time


def test_codec_round_trips_with_rosbags_too():
    """The same bytes read back by rosbags (the writing side) as by mcap-ros2 above."""
    session = Session()
    session.run(0.5)
    codec = Ros2Codec()
    scan = session.latest("/scan")
    back = codec.decode(codec.encode(scan, "sensor_msgs/msg/LaserScan"), "sensor_msgs/msg/LaserScan")
    np.testing.assert_array_equal(back.ranges, np.asarray(scan.ranges, np.float32))
    assert codec.type_name(scan) == "sensor_msgs/msg/LaserScan"
    assert "MSG: std_msgs/Header" in codec.schema_text("sensor_msgs/msg/LaserScan")
    assert "uint16 uid" in codec.schema_text("nav2_msgs/msg/BehaviorTreeLog")


def test_recording_goes_on_over_a_reset_with_rising_log_times(tmp_path):
    path = tmp_path / "reset.mcap"
    session = Session(seed=3)
    session.record(path)
    session.run(1.0)
    session.reset()
    session.run(1.0)
    session.stop_recording()
    decoded = _decoded(path)
    times = [t for t, _, _ in decoded["/scan"]]
    # 0.1 .. 1.0 s before the reset (t = 0 was published before recording), then 0 .. 1.0 s
    assert len(times) == 21 and times == sorted(times)
    assert times[10] - times[9] == 1  # the second run's t = 0 right after the first's end
    assert len(decoded["/tf_static"]) == 2  # latched again by the new topics


def test_bad_requests_are_refused(tmp_path):
    session = Session()
    with pytest.raises(CommandError, match="cannot write .*nowhere"):
        session.record(tmp_path / "nowhere" / "x.mcap")
    with pytest.raises(CommandError, match="compression"):
        Recorder(session, tmp_path / "a.mcap", compression="bz2")
    with pytest.raises(CommandError, match="topic names"):
        Recorder(session, tmp_path / "b.mcap", topics=["scan"])
    session.record(tmp_path / "c.mcap")
    with pytest.raises(CommandError, match="already recording"):
        session.record(tmp_path / "d.mcap")
    assert session.stop_recording().total > 0
    assert session.stop_recording() is None


def test_unknown_message_type_is_skipped_with_a_warning(tmp_path):
    session = Session()
    rec = session.record(tmp_path / "w.mcap", topics=["/RosAria/bumper_state", "/scan"])
    session.run(0.3)
    session.stop_recording()
    assert rec.stats.skipped > 0 and "bumper_state" in rec.warnings[0]
    assert rec.stats.messages["/scan"] == 3  # 0.1, 0.2, 0.3 s


def test_killed_run_leaves_a_readable_file(tmp_path):
    """SIGKILL mid-run (no summary, no footer): every flushed chunk still decodes."""
    path = tmp_path / "killed.mcap"
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from core.session import Session
        s = Session(seed=1)
        s.record({str(path)!r})
        s.drive(0.3, 0.2, 3.0)
        print("3s", flush=True)
        while True:
            s.run(1.0)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            cwd=ROOT)
    try:
        assert proc.stdout.readline().strip() == "3s"
        time.sleep(0.5)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    with open(path, "rb") as f:
        with pytest.raises(McapError):  # no footer: the summary was never written
            make_reader(f).get_summary().statistics  # noqa: B018
    scans = []
    with open(path, "rb") as f:
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                if channel.topic == "/scan":
                    scans.append((message.log_time, decoded))
        except (McapError, EOFError):
            pass  # the chunk being written when it died
    assert scans and scans[-1][0] >= 2_000_000_000  # at most a second lost
    assert all(len(d.ranges) == len(scans[0][1].ranges) for _, d in scans)


def test_replay_reads_the_killed_file_as_far_as_it_goes(tmp_path):
    """What `navlab replay` does with a file cut short: every whole chunk, and says so."""
    from app.replay import Recording

    session = Session(seed=2)
    session.record(tmp_path / "full.mcap")
    session.drive(0.3, 0.0, 2.0)
    session.stop_recording()
    data = (tmp_path / "full.mcap").read_bytes()
    full = Recording(tmp_path / "full.mcap")
    assert not full.truncated and full.metadata["navlab"]["seed"] == "2"
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    partial = Recording(cut)
    assert partial.truncated and 0 < partial.message_count() < full.message_count()
    scan = partial.message_at("/scan", partial.end_ns)
    assert scan.header.frame_id == "laser" and len(scan.ranges) > 100
    tf = full.tf_at(full.end_ns).lookup_transform("odom", "base_footprint")
    assert tf.transform.translation.x > 0.3  # it drove forward 2 s


def test_replay_refuses_what_is_not_a_recording(tmp_path, capsys):
    from app.replay import serve_replay

    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    assert serve_replay(bad, port=0) == 2
    assert "not a readable MCAP file" in capsys.readouterr().err
    assert serve_replay(tmp_path / "missing.mcap", port=0) == 2


def test_cli_flags(tmp_path, capsys):
    from app.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["replay", str(tmp_path / "a.mcap"), "--port", "9000"])
    assert args.command == "replay" and args.port == 9000 and args.host == "127.0.0.1"
    args = parser.parse_args(["serve", "--foxglove", "--record", str(tmp_path / "b.mcap")])
    assert args.foxglove == 8765 and args.record.endswith("b.mcap")
    assert parser.parse_args(["serve", "--foxglove", "9001"]).foxglove == 9001
    assert parser.parse_args(["serve"]).foxglove is None
    assert parser.parse_args(["run", "lab", "--record", str(tmp_path / "c.mcap")]).record
    for bad in (["run", "lab", "--record", str(tmp_path / "c.bag")],
                ["run", "lab", "--record", str(tmp_path / "nowhere" / "c.mcap")],
                ["serve", "--foxglove", "99999"]):
        with pytest.raises(SystemExit) as exc:
            parser.parse_args(bad)
        assert exc.value.code == 2
    assert ".mcap" in capsys.readouterr().err


def test_replay_page_draws_plans_particles_and_statuses_at_each_instant(recorded):
    """The replay page (no browser): at 2 s AMCL's particles but no plan yet; at the end the
    plan as the recorded /plan in map coordinates, the robot where TF put it."""
    from app.replay import Recording, ReplayPage

    path, originals, *_ = recorded
    page = ReplayPage(Recording(path), port=0)
    try:
        page.show(2.0)
        assert page.particles.visible and not page.plan.visible
        assert "RUNNING" in page.bt_html.content
        page.show(page.duration_s)
        assert page.plan.visible and page.local_plan.visible
        want = originals["/plan"][-1][1]
        segments = np.asarray(page.plan.points)
        assert segments[-1, 1, :2] == pytest.approx(
            (want.poses[-1].pose.position.x, want.poses[-1].pose.position.y), abs=1e-5)
        truth = originals["/ground_truth"][-1][1].pose.pose.position
        assert (page.scene.robot_pose.x, page.scene.robot_pose.y) == pytest.approx(
            (truth.x, truth.y), abs=0.3)  # AMCL + EKF's map -> base_footprint, near the truth
        assert "ComputePathToPose" in page.bt_html.content
    finally:
        page.stop()
