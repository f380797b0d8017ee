"""The 3D view as a newcomer meets it, in a real Chromium: the robot is in sight at once (its
red pixels where it stands), the view buttons move the camera, the TF tab draws the tree of
frames, and the scenario picker restarts the session on another shipped scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import canvas_pixels, poll

pytestmark = pytest.mark.browser


def red_pixels(pixels: np.ndarray) -> np.ndarray:
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return (r > 140) & (g < 80) & (b < 80)


def the_client(workbench):
    return poll(lambda: next(iter(workbench.server.get_clients().values()), None))


def test_robot_in_sight_in_the_start_view(page, workbench):
    page.wait_for_timeout(2000)
    with_robot = red_pixels(canvas_pixels(page, "/tmp/navlab_view_start.png"))
    workbench.scene.robot_frame.visible = False
    page.wait_for_timeout(1500)
    without = red_pixels(canvas_pixels(page, "/tmp/navlab_view_start_no_robot.png"))
    workbench.scene.robot_frame.visible = True
    robot = with_robot & ~without
    assert robot.sum() > 150, robot.sum()  # the red P3DX, not hidden behind the south wall
    ys, xs = np.nonzero(robot)
    # most in one blob, the robot (the costmap's palette may change a little between shots)
    near = (abs(xs - np.median(xs)) < 60) & (abs(ys - np.median(ys)) < 60)
    assert near.sum() > 0.5 * robot.sum() and near.sum() > 300


def test_view_buttons_move_the_camera(page, workbench):
    client = the_client(workbench)
    x0, y0, x1, y1 = workbench.session.world.bounds
    page.get_by_role("button", name="Top view").click()
    def above_the_middle():
        """the camera high above the world's middle, looking at it"""
        p, look = client.camera.position, client.camera.look_at
        return (p[2] > 0.9 * max(x1 - x0, y1 - y0)
                and math.dist(look[:2], ((x0 + x1) / 2, (y0 + y1) / 2)) < 0.1
                and math.dist(p[:2], look[:2]) < 0.5)
    poll(above_the_middle)
    page.wait_for_timeout(1500)
    canvas_pixels(page, "/tmp/navlab_view_top.png")

    page.get_by_role("button", name="Follow: chase").click()
    with workbench.loop.lock:
        pose = workbench.session.ground_truth_pose()
    def behind():
        """the camera 2.6 m behind the robot, 1.9 m up"""
        p = client.camera.position
        return (math.hypot(p[0] - pose.x, p[1] - pose.y) == pytest.approx(2.6, abs=0.1)
                and p[2] == pytest.approx(1.9, abs=0.05))
    poll(behind)
    p = client.camera.position
    heading = (math.cos(pose.yaw), math.sin(pose.yaw))
    assert (p[0] - pose.x) * heading[0] + (p[1] - pose.y) * heading[1] < -2.5  # behind it
    page.wait_for_timeout(1500)
    assert red_pixels(canvas_pixels(page, "/tmp/navlab_view_chase.png")).sum() > 800

    with workbench.loop.lock:  # the robot moves: the followed camera goes with it
        workbench.session.set_robot_pose(pose.x + 1.0, pose.y + 0.5, 0.0)
    poll(lambda: client.camera.position[0] == pytest.approx(pose.x + 1.0 - 2.6, abs=0.1))

    page.get_by_role("button", name="Reset view").click()
    poll(lambda: workbench.camera.follow is None and client.camera.position[2] > 5.0)
    with workbench.loop.lock:
        workbench.session.set_robot_pose(pose.x, pose.y, pose.yaw)


def test_tf_tab_draws_the_tree_of_frames(page, workbench):
    page.get_by_role("tab", name="TF").click()
    nodes = page.locator("svg.tf-tree g.tf-node")
    poll(lambda: nodes.count() >= 11)
    with workbench.loop.lock:
        frames = workbench.session.tf.frames()
        names = set(workbench.session.tf.all_frame_names())
    drawn = set(nodes.evaluate_all("gs => gs.map(g => g.dataset.frame)"))
    assert drawn == names
    boxes = {f: page.locator(f"svg.tf-tree g.tf-node[data-frame='{f}']").bounding_box()
             for f in ("map", "odom", "base_footprint", "base_link", "laser")}
    # parent above child, as view_frames draws it
    for parent, child in (("map", "odom"), ("odom", "base_footprint"),
                          ("base_footprint", "base_link"), ("base_link", "laser")):
        assert boxes[parent]["y"] + boxes[parent]["height"] < boxes[child]["y"]
        assert boxes[child]["height"] > 15 and boxes[child]["width"] > 60  # readable boxes
    edges = page.locator("svg.tf-tree text.tf-edge").evaluate_all(
        "ts => ts.map(t => t.textContent)")
    assert len(edges) == len(frames)
    assert sum("static" in e for e in edges) == sum(i.is_static for i in frames.values())
    assert any(frames["odom"].broadcaster in e for e in edges)
    text = page.inner_text("body")
    assert "Who decides map → odom?" in text and "simulator's truth" in text
    page.locator("svg.tf-tree").screenshot(path="/tmp/navlab_view_tf_tree.png")


def test_scenario_picker_restarts_on_another_shipped_scenario(page, workbench, tmp_path,
                                                              monkeypatch):
    old = workbench.session
    page.get_by_role("tab", name="Sim").click()
    page.get_by_label("Scenario file").click()
    page.get_by_role("option", name="lab_lms200_ideal.yaml").click()
    poll(lambda: workbench.sim_panel.scenario.value == "lab_lms200_ideal.yaml")
    page.get_by_role("button", name="Restart on this scenario").click()
    poll(lambda: workbench.session is not old, timeout=40)  # a busy 2-core machine
    new = workbench.session
    assert workbench.loop.session is new and new.scenario.lidar == "sick_lms200"
    assert not new.world.people or not new.scenario.people
    poll(lambda: "lab (LMS200, ideal encoders) (lab_lms200_ideal.yaml)" in page.inner_text("body"),
         timeout=40)
    poll(lambda: new.time > 0.5)  # the loop runs the new session
    assert old.time < 60  # and no longer the old one
    stopped = old.time
    page.wait_for_timeout(300)
    assert old.time == stopped
    # the rebuilt page works: the robot in the scene, the picker shows the running file
    poll(lambda: page.evaluate(
        "() => window.__viserMutable.nodeRefFromName['/robot'] !== undefined"))
    assert workbench.sim_panel.scenario.value == "lab_lms200_ideal.yaml"
    page.wait_for_timeout(1500)
    canvas_pixels(page, "/tmp/navlab_view_after_switch.png")

    # a scenario that fails to load: its error shows, the running session goes on
    bad = tmp_path / "broken.yaml"
    bad.write_text("name: broken\nlidar: no_such_lidar\n")
    monkeypatch.setattr("app.server.shipped_scenarios", lambda: {"broken.yaml": bad})
    workbench.switch_scenario("broken.yaml")
    page.get_by_role("tab", name="Sim").click()  # the rebuilt page opened on its first tab
    poll(lambda: "did not load" in page.inner_text("body"), timeout=40)
    assert "no_such_lidar" in page.inner_text("body")
    assert workbench.session is new and "broken.yaml" in page.inner_text("body")
    t = new.time
    poll(lambda: new.time > t + 0.3)
    with pytest.raises(ValueError, match="not a shipped scenario"):
        workbench.switch_scenario("../../etc/passwd")
