"""The page in a real (headless) Chromium: it loads, the 3D view renders the lab, the robot,
the scan and the people, the TF tab lists the frames and looks them up, and the drive and sim
controls act on the session."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import canvas_pixels, poll

from core.messages import Time

pytestmark = pytest.mark.browser

ROBOT_JS = "() => window.__viserMutable.nodeRefFromName['/robot'].position.toArray()"


def colour_counts(pixels: np.ndarray) -> dict[str, float]:
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return {
        "drawn": float((pixels.max(axis=-1) < 235).mean()),  # fraction not white background
        "scan_green": int(((g > 150) & (r < 120) & (b < 120)).sum()),
        "person_blue": int(((b > 120) & (r < 100) & (g < 150)).sum()),
        "robot_red": int(((r > 120) & (g < 70) & (b < 70)).sum()),
    }


def robot_pose(workbench):
    with workbench.loop.lock:
        return workbench.session.ground_truth_pose()


def test_page_loads_with_panels(page, workbench):
    assert "Connecting..." not in page.inner_text("body")
    assert workbench.server.get_clients(), "the server sees no client"
    for tab in ("TF", "Drive", "Sim"):
        assert page.get_by_role("tab", name=tab).is_visible()
    status = page.get_by_text("RTF")
    status.wait_for()
    # the status line is live: sim time advances while we watch
    first = workbench.session.time
    poll(lambda: workbench.session.time > first + 0.3)
    assert "collisions" in page.inner_text("body")


def test_canvas_shows_the_lab_scan_and_people(page, workbench):
    page.wait_for_timeout(2500)  # SwiftShader draws ~4 fps: let the first frames land
    counts = colour_counts(canvas_pixels(page, "/tmp/navlab_page_overview.png"))
    assert counts["drawn"] > 0.10, counts       # walls, furniture, floor grid
    assert counts["scan_green"] > 100, counts   # /scan points
    assert counts["person_blue"] > 300, counts  # walking people
    # the occupancy map is painted into the one floor plane (app.floor_composite)
    assert page.evaluate("() => '/floor' in window.__viserMutable.nodeRefFromName")
    floor = workbench.scene.floor
    assert floor.shows("map") or floor.shows("map_panel")
    assert not page.evaluate("() => '/occupancy_map' in window.__viserMutable.nodeRefFromName")


def test_people_walk_in_the_page(page, workbench):
    """The people come from /people_markers: their cylinders move in the browser's scene."""
    js = "() => window.__viserMutable.nodeRefFromName['/people/people_0']?.position.toArray()"
    first = poll(lambda: page.evaluate(js))
    poll(lambda: math.dist(page.evaluate(js)[:2], first[:2]) > 0.3)
    with workbench.loop.lock:
        marker = workbench.session.latest("/people_markers").markers[0]
    assert (marker.ns, marker.id) == ("people", 0)
    assert len(workbench.scene.people_positions) == len(workbench.session.world.people)


def test_robot_model_renders_red_body(page, workbench):
    pose = robot_pose(workbench)
    (client,) = workbench.server.get_clients().values()
    camera = client.camera
    old = (camera.position, camera.look_at)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    # from in front and to the side of the robot, 1.5 m away
    camera.position = (pose.x + 1.2 * c - 0.6 * s, pose.y + 1.2 * s + 0.6 * c, 0.9)
    camera.look_at = (pose.x, pose.y, 0.15)
    try:
        page.wait_for_timeout(2500)
        counts = colour_counts(canvas_pixels(page, "/tmp/navlab_page_robot.png"))
        assert counts["robot_red"] > 1500, counts  # the P3DX's red body fills part of the view
    finally:
        camera.position, camera.look_at = old


def test_tf_panel_lists_frames_and_looks_up(page, workbench):
    page.get_by_role("tab", name="TF").click()
    expected = ["map", "odom", "base_footprint", "base_link", "laser"]

    def table_lists_frames():
        """the frames table to list map, odom, base_footprint, base_link, laser"""
        text = page.inner_text("body")
        return "authority" in text and all(f in text for f in expected)

    poll(table_lists_frames)
    table = page.locator("table", has_text="authority").inner_text()
    for frame in expected:
        assert frame in table
    assert "ekf_filter_node" in table and "robot_state_publisher" in table and "static" in table
    lookup = page.locator("table", has_text="translation").inner_text()
    assert "translation" in lookup
    with workbench.loop.lock:
        t = workbench.session.tf.lookup_transform("map", "base_link", Time())
    # the page shows the same x as the buffer gives (the robot is standing still here)
    assert f"{t.transform.translation.x:.3f}" in lookup


def test_picking_a_frame_highlights_it(page, workbench):
    page.get_by_role("tab", name="TF").click()
    page.get_by_label("Source frame").click()
    page.get_by_role("option", name="laser", exact=True).click()
    poll(lambda: workbench.tf_panel.source.value == "laser")
    poll(lambda: "laser" in workbench.scene.highlighted)
    node = workbench.scene.tf_node_names()["laser"]
    poll(lambda: page.evaluate(
        "() => document.body.innerText.includes(\"lookup_transform('map', 'laser'\")"))
    assert workbench.scene.tf_nodes_highlighted() >= {"laser", "map"}
    assert page.evaluate(f"() => window.__viserMutable.nodeRefFromName['{node}'] !== undefined")


def test_sim_pause_and_step(page, workbench):
    page.get_by_role("tab", name="Sim").click()
    page.get_by_role("button", name="Pause", exact=True).click()
    poll(lambda: workbench.loop.speed == 0.0)
    t0 = workbench.session.time
    page.wait_for_timeout(500)
    assert workbench.session.time == t0
    page.get_by_role("button", name="Step 0.1 s", exact=True).click()
    poll(lambda: workbench.session.time >= t0 + 0.1 - 1e-9)
    assert workbench.session.time == pytest.approx(t0 + 0.1, abs=1e-6)
    page.get_by_role("button", name="1×", exact=True).click()
    poll(lambda: workbench.loop.speed == 1.0)
    poll(lambda: workbench.session.time > t0 + 0.3)
