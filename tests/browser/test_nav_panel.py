"""The Nav tab in a real (headless) Chromium: a goal set with the mouse on the floor the way a
user does it (press, drag the heading, release), the plan the planner published on /plan is
drawn, the robot arrives and the panel says SUCCEEDED; the costmap checkboxes show and hide
the costmaps; an obstacle dropped with the obstacle tool shows in the 3D view."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import canvas_pixels, poll
from viser import transforms as vtf

from app.nav_overlays import OBSTACLE_HEIGHT, ray_floor_intersection
from app.server import Workbench
from core.nav.actions import TaskResult
from core.scenario import Scenario
from core.session import Session

pytestmark = pytest.mark.browser

GOAL = (3.1, 1.2)              # open floor south of the tables; the robot starts at (1.45, 1.0)
GOAL_HEADING_TO = (3.9, 1.2)   # drag east: the goal faces +x
OBSTACLE = (4.3, 0.9)
VIEW_CENTRE = (2.6, 1.4)
CAMERA_HEIGHT = 7.0


@pytest.fixture(scope="module")
def workbench():
    """The lab without its walking people (the visitor's round crosses the goal and the box),
    so the pixels checked are not hidden by someone passing; conftest's ``page`` uses it."""
    wb = Workbench(Session(Scenario(people=False)), port=0)
    wb.start()
    try:
        yield wb
    finally:
        wb.stop()


def project(camera, point) -> tuple[float, float]:
    """World point → (u, v) in the camera image (pixels), from the state the browser reports:
    OpenCV convention, +z forward, −y up; ``fov`` is vertical (viser.md §1.5, §2.2)."""
    rotation = vtf.SO3(np.asarray(camera.wxyz)).as_matrix()  # camera → world
    x, y, z = rotation.T @ (np.asarray(point, dtype=float) - np.asarray(camera.position))
    assert z > 0, "the point is behind the camera"
    width, height = camera.image_width, camera.image_height
    focal = (height / 2) / math.tan(camera.fov / 2)
    return width / 2 + focal * x / z, height / 2 + focal * y / z


def to_page(page, camera, point) -> tuple[float, float]:
    """A floor point as page coordinates for ``page.mouse``."""
    box = page.locator("canvas").first.bounding_box()
    u, v = project(camera, (point[0], point[1], 0.0))
    x, y = box["x"] + u * box["width"] / camera.image_width, box["y"] + v * box["height"] / camera.image_height
    assert box["x"] <= x <= box["x"] + box["width"] and box["y"] <= y <= box["y"] + box["height"]
    return x, y


def look_down_at(workbench, centre) -> object:
    """Point the (only) client's camera almost straight down at ``centre``; wait until the
    browser reports the new view back."""
    (client,) = workbench.server.get_clients().values()
    camera = client.camera
    target = np.array([centre[0], centre[1] - 1.5, CAMERA_HEIGHT])
    camera.position = tuple(target)
    camera.look_at = (centre[0], centre[1], 0.0)

    def settled():
        """the browser to report the top-down camera"""
        return np.allclose(camera.position, target, atol=1e-3)
    poll(settled)
    return camera


def tool_fill(page, name: str) -> str:
    """The computed background of the Nav tool button ``name``."""
    return page.get_by_role("button", name=name, exact=True).evaluate(
        "b => getComputedStyle(b).backgroundColor")


def node_shown(page, name: str) -> bool:
    """Whether the page's three.js scene has the node ``name`` and shows it."""
    return page.evaluate(f"""() => {{
        const node = window.__viserMutable.nodeRefFromName['{name}'];
        return node !== undefined && node.visible; }}""")


def node_points(page, name: str) -> int:
    """How many line-segment vertices the page's node ``name`` holds (0 if none)."""
    return page.evaluate(f"""() => {{
        let count = 0;
        window.__viserMutable.nodeRefFromName['{name}']?.traverse(o => {{
            const p = o.geometry?.attributes?.instanceStart ?? o.geometry?.attributes?.position;
            if (p) count = Math.max(count, p.count); }});
        return count; }}""")


def task(workbench):
    with workbench.loop.lock:
        return workbench.session.current_task


def test_projection_round_trip():
    """The pixel the helper gives, cast back as a ray, lands on the point (no browser)."""
    class Camera:
        position = np.array([1.0, -3.0, 6.0])
        wxyz = vtf.SO3.from_matrix(_look_at_matrix(position, np.array([1.0, 2.0, 0.0]))).wxyz
        fov, image_width, image_height = 1.0, 800, 600
    u, v = project(Camera, (2.0, 1.0, 0.0))
    focal = 300 / math.tan(0.5)
    ray = vtf.SO3(Camera.wxyz).as_matrix() @ np.array([(u - 400) / focal, (v - 300) / focal, 1.0])
    assert ray_floor_intersection(Camera.position, ray) == pytest.approx((2.0, 1.0))


def _look_at_matrix(eye, target):
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.stack([right, down, forward], axis=1)


def test_drag_a_goal_on_the_floor_and_the_robot_arrives(page, workbench):
    workbench.set_speed(2.0)
    page.get_by_role("tab", name="Nav").click()
    camera = look_down_at(workbench, VIEW_CENTRE)
    page.get_by_role("button", name="Goal", exact=True).click()
    poll(lambda: workbench.nav_panel.tool == "Goal")
    poll(lambda: page.evaluate(
        "() => window.__viserMutable.nodeRefFromName['/nav/tool_surface'] !== undefined"))
    # the selected tool shows on its button: filled, the others outlined
    poll(lambda: tool_fill(page, "Goal") != tool_fill(page, "Orbit"))
    assert tool_fill(page, "Orbit") == "rgba(0, 0, 0, 0)"
    page.wait_for_timeout(500)
    x0, y0 = to_page(page, camera, GOAL)
    x1, y1 = to_page(page, camera, GOAL_HEADING_TO)
    page.mouse.move(x0, y0)
    page.mouse.down()
    for i in range(1, 5):  # a user's drag: several pointer moves (each ~1 s on SwiftShader)
        page.mouse.move(x0 + (x1 - x0) * i / 4, y0 + (y1 - y0) * i / 4)
    page.mouse.up()
    handle = poll(lambda: task(workbench))
    goal = handle.goal.pose.pose
    assert math.hypot(goal.position.x - GOAL[0], goal.position.y - GOAL[1]) < 0.05
    assert abs(goal.orientation.yaw()) < math.radians(4)  # dragged east
    assert workbench.nav_panel.tool == "Orbit"  # the tool is one-shot, as in RViz
    poll(lambda: "distance remaining" in page.inner_text("body"))
    # Paused mid-way (SwiftShader may lag the server by seconds): the page draws the /plan
    # the planner published, the local costmap, and what the controller and the local
    # costmap publish while it drives
    workbench.set_speed(0.0)
    with workbench.loop.lock:
        plan = workbench.session.latest("/plan")
        driving = TaskResult.of(task(workbench)) is TaskResult.UNKNOWN
    assert plan is not None and len(plan.poses) > 10
    poll(lambda: node_shown(page, "/nav/tf/map/plan"))
    poll(lambda: node_points(page, "/nav/tf/map/plan") > 0)
    nodes = ["/nav/tf/odom/local_costmap", "/nav/tf/base_footprint/footprint"]
    if driving:  # (on a very slow machine the robot may have arrived already)
        nodes += ["/nav/tf/odom/local_plan", "/nav/tf/base_footprint/carrot"]
    for node in nodes:
        poll(lambda node=node: node_shown(page, node))
    page.screenshot(path="/tmp/navlab_nav_driving.png")  # plan, trajectory, footprint, costmap
    workbench.set_speed(2.0)
    poll(lambda: TaskResult.of(task(workbench)) is TaskResult.SUCCEEDED, timeout=30)
    with workbench.loop.lock:
        robot = workbench.session.ground_truth_pose()
    assert math.hypot(robot.x - GOAL[0], robot.y - GOAL[1]) < 0.3
    poll(lambda: "Result SUCCEEDED" in page.inner_text("body"))
    # the feedback of a finished task is not shown as if live: no distance left, no ETA
    poll(lambda: "final" in page.inner_text("body"))
    body = page.inner_text("body")
    assert "distance remaining" not in body and "ETA" not in body and "navigation time" in body
    assert tool_fill(page, "Orbit") != "rgba(0, 0, 0, 0)"   # back to Orbit, shown on its button
    page.screenshot(path="/tmp/navlab_nav_arrived.png")
    # arrived: the controller's empty /local_plan hides the local plan, the carrot goes stale
    poll(lambda: not node_shown(page, "/nav/tf/odom/local_plan"))
    poll(lambda: not node_shown(page, "/nav/tf/base_footprint/carrot"))
    # ... and the Nav2 tree in the BT tab has turned green: its root ended in SUCCESS
    page.get_by_role("tab", name="BT").click()
    root = """() => { const g = document.querySelector('.bt-diagram g.bt-node');
        return g ? [g.dataset.name, g.dataset.status, g.dataset.last] : null; }"""
    poll(lambda: (page.evaluate(root) or [None, None, None])[2] == "SUCCESS"
         or (page.evaluate(root) or [None, None])[1] == "SUCCESS")
    assert page.evaluate(root)[0] == "NavigateRecovery"
    page.screenshot(path="/tmp/navlab_nav_tree_green.png")


def test_costmap_checkboxes_show_and_hide_the_costmaps(page, workbench):
    page.get_by_role("tab", name="Nav").click()
    overlays = workbench.nav_overlays
    assert not overlays.show.global_costmap  # off by default, as in RViz's Nav2 config
    page.get_by_label("Global costmap").click()
    poll(lambda: overlays.show.global_costmap)
    # the global costmap is painted into the one floor plane: its pixels change there
    floor = workbench.scene.floor
    before = floor.image.copy()
    poll(lambda: floor.shows("global_costmap") and not floor.pending)
    changed = np.any(floor.image != before, axis=2)
    assert changed.mean() > 0.05, changed.mean()  # inflation around every wall and table
    page.get_by_label("Local costmap").click()
    poll(lambda: not overlays.show.local_costmap)
    poll(lambda: not node_shown(page, "/nav/tf/odom/local_costmap"))
    page.screenshot(path="/tmp/navlab_nav_global_costmap.png")
    page.get_by_label("Global costmap").click()
    page.get_by_label("Local costmap").click()
    poll(lambda: not overlays.show.global_costmap and overlays.show.local_costmap)
    poll(lambda: not floor.shows("global_costmap") and not floor.pending)
    assert np.array_equal(floor.image, before)  # the floor as it was
    poll(lambda: node_shown(page, "/nav/tf/odom/local_costmap"))


def test_obstacle_tool_drops_a_box_into_the_scene(page, workbench):
    page.get_by_role("tab", name="Nav").click()
    camera = look_down_at(workbench, VIEW_CENTRE)
    page.get_by_role("button", name="Obstacle", exact=True).click()
    poll(lambda: workbench.nav_panel.tool == "Obstacle")
    page.wait_for_timeout(300)
    page.mouse.click(*to_page(page, camera, OBSTACLE))

    def dropped():
        """one obstacle in the world"""
        with workbench.loop.lock:
            return workbench.session.obstacles()
    (box,) = poll(dropped)
    assert np.linalg.norm(box.mean(axis=0) - OBSTACLE) < 0.05
    poll(lambda: page.evaluate(
        "() => window.__viserMutable.nodeRefFromName['/nav/obstacles/0'] !== undefined"))
    page.wait_for_timeout(1500)  # let a few SwiftShader frames land
    after = canvas_pixels(page, "/tmp/navlab_nav_obstacle.png")

    def orange(px):
        """the lit orange of the box (235, 140, 20) as SwiftShader shades it from above"""
        r, g, b = px[..., 0], px[..., 1], px[..., 2]
        return (r > 200) & (g > 120) & (g < 215) & (b < 140) & (r - b > 100)
    u, v = project(camera, (*OBSTACLE, OBSTACLE_HEIGHT / 2))
    h, w = after.shape[:2]
    sy, sx = h / camera.image_height, w / camera.image_width
    near = (slice(max(0, int((v - 60) * sy)), int((v + 60) * sy)),
            slice(max(0, int((u - 60) * sx)), int((u + 60) * sx)))
    assert orange(after[near]).sum() > 400, "no orange box drawn where it was dropped"
    assert orange(after).sum() < 3 * orange(after[near]).sum()  # ... and mostly there
    page.get_by_role("button", name="Clear obstacles").click()
    poll(lambda: not dropped())
    page.get_by_role("button", name="Orbit", exact=True).click()
    poll(lambda: workbench.nav_panel.tool == "Orbit")


def test_a_goal_outside_the_map_is_warned_at_once_and_still_sent(page, workbench):
    """A click south of the south wall: the panel says at once that the goal lies outside the
    map; the goal still goes to Nav2, whose planner and recoveries then do what they do."""
    workbench.set_speed(1.0)
    page.get_by_role("tab", name="Nav").click()
    camera = look_down_at(workbench, VIEW_CENTRE)
    page.get_by_role("button", name="Goal", exact=True).click()
    poll(lambda: workbench.nav_panel.tool == "Goal")
    poll(lambda: page.evaluate(
        "() => window.__viserMutable.nodeRefFromName['/nav/tool_surface'] !== undefined"))
    page.wait_for_timeout(500)
    before = task(workbench)
    page.mouse.click(*to_page(page, camera, (2.6, -1.0)))
    try:
        handle = poll(lambda: (t := task(workbench)) is not before and t)
        assert abs(handle.goal.pose.pose.position.y + 1.0) < 0.1
        warning = page.locator(".nav-warning")
        warning.wait_for(timeout=5_000)
        assert "outside the map" in warning.inner_text()
        with workbench.loop.lock:
            assert handle.is_active       # Nav2 got it anyway: no refusal, no error
        warning.scroll_into_view_if_needed()
        page.screenshot(path="/tmp/m2shots/nav_goal_outside.png")
    finally:
        with workbench.loop.lock:
            workbench.session.cancel_task()
    poll(lambda: TaskResult.of(task(workbench)) is TaskResult.CANCELED)
    poll(lambda: page.locator(".nav-warning").count() == 1)   # kept with its task
