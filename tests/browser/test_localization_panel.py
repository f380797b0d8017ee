"""The Localization tab in a real (headless) Chromium on scenarios/lab_amcl.yaml: a 2D Pose
Estimate dragged on the floor with the mouse reinitialises AMCL round it (the cloud drawn on
the page gathers there, and No-motion updates pull it together); Global localization spreads
the drawn cloud over the lab; the Likelihood field checkbox shows and hides AMCL's field on the
floor; Kidnap robot puts the real robot where it is dragged."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import poll
from test_nav_panel import look_down_at, to_page

from app.server import Workbench
from core import paths
from core.scenario import load_scenario
from core.session import Session

pytestmark = pytest.mark.browser

PARTICLES = "/localization/particles"


@pytest.fixture(scope="module")
def workbench():
    """lab_amcl without its walking people; conftest's ``page`` uses it."""
    scenario = load_scenario(paths.SCENARIOS / "lab_amcl.yaml")
    scenario.people = False
    wb = Workbench(Session(scenario), port=0)
    wb.start()
    try:
        yield wb
    finally:
        wb.stop()


def page_cloud(page) -> np.ndarray:
    """The particle positions the page's three.js point cloud holds, (n, 2) (float16 on the
    wire: three.js holds the raw half floats in a Uint16Array)."""
    flat = page.evaluate(f"""() => {{
        const node = window.__viserMutable.nodeRefFromName['{PARTICLES}'];
        let out = [[], false];
        node?.traverse(o => {{ const p = o.geometry?.attributes?.position;
            if (p && node.visible) out = [Array.from(p.array), p.array instanceof Uint16Array]; }});
        return out; }}""")
    values, half = flat
    if not values:
        return np.zeros((0, 2))
    xyz = np.asarray(values, dtype=np.uint16).view(np.float16) if half else np.asarray(values)
    return xyz.astype(float).reshape(-1, 3)[:, :2]


def surface_shown_in(page) -> None:
    poll(lambda: page.evaluate(
        "() => window.__viserMutable.nodeRefFromName['/localization/tool_surface'] !== undefined"))


def drag(page, camera, start, end) -> None:
    x0, y0 = to_page(page, camera, start)
    x1, y1 = to_page(page, camera, end)
    page.mouse.move(x0, y0)
    page.mouse.down()
    for i in range(1, 5):
        page.mouse.move(x0 + (x1 - x0) * i / 4, y0 + (y1 - y0) * i / 4)
    page.mouse.up()


def test_drag_a_pose_estimate_and_the_cloud_gathers_round_it(page, workbench):
    page.get_by_role("tab", name="Localization").click()
    with workbench.loop.lock:
        robot = workbench.session.ground_truth_pose()
    estimate = (robot.x + 0.6, robot.y + 0.5)
    camera = look_down_at(workbench, (robot.x + 0.5, robot.y + 0.8))
    page.get_by_role("button", name="2D Pose Estimate", exact=True).click()
    poll(lambda: workbench.localization_panel.tool == "2D Pose Estimate")
    surface_shown_in(page)
    page.wait_for_timeout(500)
    drag(page, camera, estimate, (estimate[0] + 0.8, estimate[1]))  # heading east

    def initial_pose():
        """/initialpose from the dragged estimate"""
        with workbench.loop.lock:
            msg = workbench.session.latest("/initialpose")
        return msg if msg is not None and msg.header.stamp.nanoseconds() > 0 else None
    msg = poll(initial_pose)
    p = msg.pose.pose
    assert math.hypot(p.position.x - estimate[0], p.position.y - estimate[1]) < 0.08
    assert abs(p.orientation.yaw()) < math.radians(6)
    assert (msg.pose.covariance[0], msg.pose.covariance[7]) == (0.25, 0.25)
    assert workbench.localization_panel.tool == "Orbit"

    def gathered_at_estimate():
        """the page's cloud round the dragged estimate (0.5 m σ, RViz's covariance)"""
        cloud = page_cloud(page)
        return len(cloud) > 1000 and np.linalg.norm(cloud.mean(axis=0) - estimate) < 0.15
    poll(gathered_at_estimate, timeout=20)
    drawn = page_cloud(page)
    assert len(drawn) == 5000  # 20000 particles (KLD: a wide cloud fills many bins), 5000 drawn
    assert 0.3 < drawn.std(axis=0).mean() < 0.7
    page.screenshot(path="/tmp/navlab_localization_estimate.png")
    truth = np.array([robot.x, robot.y])
    for _ in range(6):  # standing still: only No-motion updates move the filter
        page.get_by_role("button", name="No-motion update").click()
        page.wait_for_timeout(600)

    def pulled_to_the_robot():
        """the drawn cloud shrunk by KLD and pulled from the estimate toward the robot"""
        cloud = page_cloud(page)
        return (0 < len(cloud) < 4000 and np.linalg.norm(cloud.mean(axis=0) - truth)
                < np.linalg.norm(np.subtract(estimate, truth)) - 0.2)
    poll(pulled_to_the_robot, timeout=20)
    with workbench.loop.lock:
        status = workbench.session.localization_status()
    assert status.filter_updates >= 3
    poll(lambda: "effective sample size" in page.inner_text("body"))
    panel = workbench.localization_panel
    counts = poll(lambda: list(panel.count_plot.data[1]) if len(panel.count_plot.data[0]) > 5 else None)
    assert max(counts) == 20000 and min(counts) < 4000  # the plot shows KLD shrinking the set
    page.screenshot(path="/tmp/navlab_localization_nomotion.png")


def test_global_localization_spreads_the_cloud_and_kidnap_moves_only_the_robot(page, workbench):
    page.get_by_role("tab", name="Localization").click()
    page.get_by_role("button", name="Global localization").click()

    def spread():
        """the page's cloud all over the lab"""
        cloud = page_cloud(page)
        return len(cloud) > 1000 and np.ptp(cloud, axis=0).min() > 5.0
    poll(spread, timeout=20)
    camera = look_down_at(workbench, (5.0, 4.0))
    page.screenshot(path="/tmp/navlab_localization_global.png")
    page.get_by_label("Likelihood field").click()
    poll(lambda: page.evaluate("""() => window.__viserMutable.nodeRefFromName[
        '/localization/likelihood_field']?.visible === true"""))
    page.wait_for_timeout(1500)
    page.screenshot(path="/tmp/navlab_localization_field.png")
    page.get_by_label("Likelihood field").click()
    poll(lambda: page.evaluate("""() => window.__viserMutable.nodeRefFromName[
        '/localization/likelihood_field']?.visible === false"""))
    with workbench.loop.lock:
        before = workbench.session.ground_truth_pose()
    target = (before.x + 1.2, before.y)
    camera = look_down_at(workbench, (before.x + 0.6, before.y + 0.3))
    page.get_by_role("button", name="Kidnap robot", exact=True).click()
    poll(lambda: workbench.localization_panel.tool == "Kidnap robot")
    surface_shown_in(page)
    page.wait_for_timeout(500)
    drag(page, camera, target, (target[0], target[1] + 0.8))  # heading north

    def moved():
        """the robot put down at the dragged place"""
        with workbench.loop.lock:
            now = workbench.session.ground_truth_pose()
        return math.hypot(now.x - target[0], now.y - target[1]) < 0.1 and now
    now = poll(moved)
    assert abs(math.remainder(now.yaw - math.pi / 2, 2 * math.pi)) < math.radians(6)
    assert workbench.localization_panel.last_error == ""
    page.screenshot(path="/tmp/navlab_localization_kidnap.png")
