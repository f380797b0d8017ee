"""The page's machinery without a browser: the paced loop, the teleop republisher, the
panels' text, the occupancy image, and a workbench driven through its own widgets' handlers."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from app.scene import occupancy_rgb
from app.server import Workbench
from app.sim_loop import SimLoop
from app.tf_panel import frame_tree_order, frames_table
from core.geometry import Pose2D
from core.messages import MapMetaData, OccupancyGrid, Time
from core.session import Session
from core.tf import Buffer


@pytest.fixture(scope="module")
def lab_session() -> Session:
    return Session()


def moved(a: Pose2D, b: Pose2D) -> float:
    return math.hypot(b.x - a.x, b.y - a.y)


def test_teleop_republishes_so_the_watchdog_never_fires():
    session = Session()
    loop = SimLoop(session, speed=0.0)
    sent = []
    session.topics.subscribe("/cmd_vel", sent.append)
    start = session.ground_truth_pose()
    session.post(loop.teleop.activate, session, 0.5, 0.0, "Forward")
    loop.request_step(3.0)
    loop.iterate(0.0)
    assert session.time == pytest.approx(3.0)
    assert 29 <= len(sent) <= 31  # 10 Hz for 3 s
    # 3 s at 0.5 m/s less ARIA's 0.3 m/s² ramp ≈ 1.08 m; a lone command stops within 0.45 m
    assert moved(start, session.ground_truth_pose()) > 0.9
    session.post(loop.teleop.stop, session)
    loop.request_step(1.0)
    loop.iterate(0.0)
    assert sent[-1].linear.x == 0.0 and len(sent) <= 33


def test_single_command_stops_after_the_rosaria_watchdog():
    session = Session()
    start = session.ground_truth_pose()
    session.send_cmd_vel(0.5, 0.0)
    session.run(3.0)
    assert moved(start, session.ground_truth_pose()) < 0.45  # stopped after ~0.6 s


def test_pacing_follows_the_speed_factor(monkeypatch):
    # The pacing logic under test, not this machine's speed: lift the per-pass wall budget.
    monkeypatch.setattr("app.sim_loop.STEP_BUDGET_S", 10.0)
    session = Session()
    loop = SimLoop(session, speed=1.0)
    for k in range(6):
        loop.iterate(100.0 + 0.2 * k)
    assert session.time == pytest.approx(1.0, abs=0.011)
    loop.set_speed(2.0)
    t = session.time
    for k in range(6):
        loop.iterate(200.0 + 0.2 * k)
    assert session.time - t == pytest.approx(2.0, abs=0.011)


def test_pause_holds_time_and_step_advances_exactly():
    session = Session()
    loop = SimLoop(session, speed=0.0)
    assert session.paused
    for k in range(5):
        loop.iterate(float(k))
    assert session.time == 0.0
    loop.request_step()
    loop.iterate(10.0)
    assert session.time == pytest.approx(0.1)
    session.post(session.set_robot_pose, 3.0, 2.0, 0.0)  # commands still apply while paused
    loop.iterate(11.0)
    assert session.ground_truth_pose().x == pytest.approx(3.0)


def test_max_speed_runs_ahead_of_the_wall_clock(monkeypatch):
    monkeypatch.setattr("app.sim_loop.STEP_BUDGET_S", 0.5)  # robust on a busy machine
    session = Session()
    longest = [0.0]
    step = session.step

    def timed_step() -> None:
        t = time.monotonic()
        step()
        longest[0] = max(longest[0], time.monotonic() - t)

    monkeypatch.setattr(session, "step", timed_step)
    loop = SimLoop(session, speed=math.inf)
    t0 = time.monotonic()
    loop.iterate(0.0)  # one pass spends the whole stepping budget
    wall = time.monotonic() - t0
    # it stops at the first step that ends past the budget (a loaded machine makes one step slow)
    assert 0.5 <= wall <= 0.5 + longest[0] + 0.1
    assert session.time > wall  # faster than real time


def test_occupancy_image_values_and_layout():
    grid = OccupancyGrid(info=MapMetaData(resolution=0.1, width=3, height=2),
                         data=[-1, 0, 100, 50, 0, 0])
    img = occupancy_rgb(grid, upsample=2)
    assert img.shape == (4, 6, 3) and img.dtype == np.uint8
    grey = img[::2, ::2, 0]
    # row 0 = the data's first row (at the map origin, drawn at −y)
    assert grey.tolist() == [[205, 254, 0], [127, 254, 254]]


def _tf(parent: str, child: str, x: float, stamp_s: float):
    return Pose2D(x, 0.0, 0.0).to_transform_stamped(parent, child, Time.from_seconds(stamp_s))


def test_frames_table_is_a_tree_with_authority_rate_and_kind():
    buffer = Buffer()
    buffer.set_transform(_tf("base_link", "laser", 0.1, 0.0), "robot_state_publisher", True)
    for k in range(11):
        buffer.set_transform(_tf("map", "odom", 0.0, k * 0.1), "amcl")
        buffer.set_transform(_tf("odom", "base_link", 0.01 * k, k * 0.1), "ekf")
    order = frame_tree_order(buffer.frames(), buffer.all_frame_names())
    assert order == [("map", 0), ("odom", 1), ("base_link", 2), ("laser", 3)]
    table = frames_table(buffer.frames(), buffer.all_frame_names())
    rows = [r for r in table.splitlines() if r.startswith("|")][2:]
    assert "**map**" in rows[0] and "root" in rows[0]
    assert "odom | map | amcl | 11.0&nbsp;Hz, 1.00&nbsp;s" in rows[1]
    assert "laser | base_link | robot_state_publisher | static" in rows[3]


def test_workbench_without_a_browser(lab_session):
    wb = Workbench(lab_session, port=0, speed=0.0)
    try:
        loop = wb.loop
        loop.request_step(1.0)
        loop.iterate(0.0)
        assert loop.last_error is None and loop.refresh_count == 1
        # the scene follows TF: the robot frame sits at map → base_footprint
        t = lab_session.tf.lookup_transform("map", "base_footprint", Time())
        assert np.allclose(wb.scene.robot_frame.position,
                           (t.transform.translation.x, t.transform.translation.y, 0.0))
        assert wb.scene.robot_pose_source == "tf"
        assert len(wb.scene.scan.points) > 100
        assert set(wb.scene.tf_node_names()) >= {"map", "odom", "base_footprint", "base_link",
                                                  "laser"}
        assert wb.scene.tf_nodes_highlighted() == {"map", "base_link"}
        assert "ekf_filter_node" in wb.tf_panel.table.content  # odom → base_footprint (odometry: ekf)
        assert "translation" in wb.tf_panel.lookup.content
        # drive through the panel's own handler, then the emergency stop
        start = lab_session.ground_truth_pose()
        wb.drive_panel.drive("Forward")
        loop.request_step(2.0)
        loop.iterate(1.0)
        assert "Forward" in wb.drive_panel.state.content
        assert moved(start, lab_session.ground_truth_pose()) > 0.4
        # the wheels turned in the model: ~0.45 m of travel / 0.0975 m radius ≈ 4.6 rad
        wheels = wb.scene.joint_positions
        assert wheels["left_wheel_joint"] > 3.0 and wheels["right_wheel_joint"] > 3.0
        wb.drive_panel.emergency_stop()
        loop.iterate(2.0)
        assert lab_session.sim.robot.linear == 0.0 and loop.teleop.command is None
        # reset goes back to time zero
        wb.sim_panel.request_reset()
        loop.iterate(3.0)
        assert lab_session.time == 0.0
        assert moved(start, lab_session.ground_truth_pose()) < 1e-6
    finally:
        wb.stop()


def test_scan_points_in_the_scene_lie_on_the_world_while_turning(lab_session):
    """The scan goes to the browser already in map coordinates: every point sits on an
    obstacle edge (or a person) even while the robot spins."""
    wb = Workbench(lab_session, port=0, speed=0.0)
    try:
        for _ in range(20):
            lab_session.send_cmd_vel(0.0, 1.5)
            wb.loop.request_step(0.1)
            wb.loop.iterate(0.0)
        assert abs(lab_session.sim.robot.angular) > 1.0
        points = np.asarray(wb.scene.scan.points)[:, :2]
        segments = lab_session.sim.lidar_segments()
        a, b = segments[:, :2], segments[:, 2:]
        ab = b - a
        rel = points[:, None, :] - a[None, :, :]
        t = np.clip((rel * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
        nearest = np.linalg.norm(rel - t[..., None] * ab, axis=-1).min(axis=1)
        assert np.median(nearest) < 0.03  # lidar noise is σ = 1 cm
        assert (nearest < 0.1).mean() > 0.9
    finally:
        wb.stop()


def test_an_error_in_the_loop_pauses_the_sim_and_shows_on_the_status_line():
    session = Session()
    wb = Workbench(session, port=0, speed=1.0)
    try:
        def broken() -> None:
            raise RuntimeError("<b>boom</b>")
        session.post(broken)
        wb.loop.iterate(0.0)
        wb.loop.iterate(0.1)
        assert wb.loop.speed == 0.0 and session.paused
        text = wb.status.text(session)
        assert "simulation paused after an error" in text and "&lt;b&gt;boom" in text
    finally:
        wb.stop()
