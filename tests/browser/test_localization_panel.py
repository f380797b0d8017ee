"""The Localization tab in a real (headless) Chromium on scenarios/lab_amcl.yaml: a 2D Pose
Estimate dragged on the floor with the mouse reinitialises AMCL round it (the cloud drawn on
the page gathers there, and No-motion updates pull it together); Global localization spreads
the drawn cloud over the lab; the Likelihood field checkbox shows and hides AMCL's field on the
floor; Kidnap robot puts the real robot where it is dragged, and while it drives on (the
session's wanderer, on the simulated clock) AMCL's random injection finds it again."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import poll
from test_nav_panel import look_down_at, to_page

from app.localization_panel import MAX_DRAWN, TICK_LENGTH
from app.server import Workbench
from core import paths
from core.scenario import load_scenario
from core.session import Session

pytestmark = pytest.mark.browser

PARTICLES = "/localization/particles"
KIDNAP_TO = (10.0, 1.2, 2.0)  # bench/localization.py's: the lab's east end, facing north-west
WANDER = {"speed": 0.4, "react_at": 1.4, "stop_at": 0.9}
KIDNAP_AFTER_S = 5.0  # of driving before the kidnap
RECOVERED_WITHIN_S = 60.0  # simulated: the bench's bound
CHECK_EVERY_S = 1.0  # simulated seconds between two looks at the page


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


def page_ticks(page) -> np.ndarray:
    """The particle ticks the page's three.js line segments hold, (n, 2, 2): each tick's start
    (the particle) and end (along its yaw). LineSegments2 keeps start and end interleaved in
    its instanceStart attribute's buffer (6 floats a segment)."""
    flat = page.evaluate(f"""() => {{
        const node = window.__viserMutable.nodeRefFromName['{PARTICLES}'];
        let out = [];
        node?.traverse(o => {{ const p = o.geometry?.attributes?.instanceStart;
            if (p && node.visible && !out.length) out = Array.from(p.data.array); }});
        return out; }}""")
    if not flat:
        return np.zeros((0, 2, 2))
    return np.asarray(flat, dtype=float).reshape(-1, 2, 3)[:, :, :2]


def page_cloud(page) -> np.ndarray:
    """The drawn particles' positions (the ticks' starts), (n, 2)."""
    return page_ticks(page)[:, 0, :]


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
    assert len(drawn) == MAX_DRAWN  # max_particles (KLD: a wide cloud fills many bins), a stride drawn
    assert 0.3 < drawn.std(axis=0).mean() < 0.7
    ticks = page_ticks(page)  # oriented ticks, TICK_LENGTH long, about the dragged heading
    length = np.linalg.norm(ticks[:, 1] - ticks[:, 0], axis=1)
    assert np.allclose(length, TICK_LENGTH, atol=0.005)
    heading = np.arctan2(*(ticks[:, 1] - ticks[:, 0]).T[::-1])
    assert abs(math.atan2(np.sin(heading).mean(), np.cos(heading).mean())) < math.radians(5)
    assert 0.1 < np.std(heading) < 0.5  # RViz's yaw σ (π/12) spreads them
    page.screenshot(path="/tmp/navlab_localization_estimate.png")
    truth = np.array([robot.x, robot.y])
    for _ in range(6):  # standing still: only No-motion updates move the filter
        page.get_by_role("button", name="No-motion update").click()
        page.wait_for_timeout(600)

    def pulled_to_the_robot():
        """the drawn cloud shrunk by KLD and pulled from the estimate toward the robot"""
        cloud = page_cloud(page)
        with workbench.loop.lock:
            count = workbench.session.localization_status().particle_count
        return (len(cloud) and count < 4000 and np.linalg.norm(cloud.mean(axis=0) - truth)
                < np.linalg.norm(np.subtract(estimate, truth)) - 0.2)
    poll(pulled_to_the_robot, timeout=20)
    with workbench.loop.lock:
        status = workbench.session.localization_status()
    assert status.filter_updates >= 3
    poll(lambda: "effective sample size" in page.inner_text("body"))
    panel = workbench.localization_panel
    counts = poll(lambda: list(panel.count_plot.data[1]) if len(panel.count_plot.data[0]) > 5 else None)
    top = workbench.session.amcl.params.max_particles
    assert max(counts) == top and min(counts) < 4000  # the plot shows KLD shrinking the set
    page.screenshot(path="/tmp/navlab_localization_nomotion.png")


def kidnap_by_drag(page, workbench, camera, target, end, tries: int = 3):
    """Pick Kidnap robot and press-drag from ``target`` toward ``end``; return the robot's new
    true pose once it stands at ``target``. Under a loaded machine Chromium now and then drops
    a synthetic drag before the page's floor surface takes it (the tool is still armed, nothing
    moved): the gesture is then made again, as a person would, up to ``tries`` times."""
    def moved():
        """the robot put down at the dragged place"""
        assert not workbench.localization_panel.last_error, workbench.localization_panel.last_error
        with workbench.loop.lock:
            now = workbench.session.ground_truth_pose()
        return math.hypot(now.x - target[0], now.y - target[1]) < 0.1 and now
    for attempt in range(tries):
        if workbench.localization_panel.tool != "Kidnap robot":
            page.get_by_role("button", name="Kidnap robot", exact=True).click()
            poll(lambda: workbench.localization_panel.tool == "Kidnap robot")
        surface_shown_in(page)
        page.wait_for_timeout(500)
        drag(page, camera, target, end)
        try:
            return poll(moved, timeout=8 if attempt < tries - 1 else 15)
        except pytest.fail.Exception:
            if attempt == tries - 1:
                raise


def test_global_localization_spreads_the_cloud_and_kidnap_moves_only_the_robot(page, workbench):
    page.get_by_role("tab", name="Localization").click()
    page.get_by_role("button", name="Global localization").click()

    def spread():
        """the page's cloud all over the lab"""
        cloud = page_cloud(page)
        return len(cloud) > 1000 and np.ptp(cloud, axis=0).min() > 5.0
    poll(spread, timeout=20)
    # the particle plot's y axis holds its widest value, 60,000 particles, in uPlot's font
    # (values are right-aligned before the 10 px ticks and the 5 px gap; wider ones run off)
    room, label = page.evaluate("""() => {
        const plot = [...document.querySelectorAll('.uplot')]
            .find(u => u.querySelector('.u-title')?.textContent.includes('particles'));
        const axes = [...plot.querySelectorAll('.u-axis')];
        const y = axes.reduce((a, b) => b.offsetHeight > a.offsetHeight ? b : a);
        // the font uPlot last drew with on the plot's own canvas: its axis values' font
        const canvas = plot.querySelector('canvas');
        const ctx = document.createElement('canvas').getContext('2d');
        ctx.font = canvas.getContext('2d').font;
        const ratio = canvas.width / canvas.clientWidth;  // uPlot scales its font by the DPR
        return [y.offsetWidth - 15, ctx.measureText('60,000').width / ratio]; }""")
    assert label <= room, f"'60,000' is {label:.0f} px, the y axis has {room} px"
    camera = look_down_at(workbench, (5.0, 4.0))
    page.screenshot(path="/tmp/navlab_localization_global.png")
    page.get_by_label("Likelihood field").click()
    poll(lambda: workbench.localization_panel.field_shown and not workbench.scene.floor.pending)
    page.wait_for_timeout(1500)
    page.screenshot(path="/tmp/navlab_localization_field.png")
    page.get_by_label("Likelihood field").click()
    poll(lambda: not workbench.localization_panel.field_shown and not workbench.scene.floor.pending)
    with workbench.loop.lock:
        before = workbench.session.ground_truth_pose()
    target = (before.x + 1.2, before.y)
    camera = look_down_at(workbench, (before.x + 0.6, before.y + 0.3))
    now = kidnap_by_drag(page, workbench, camera, target, (target[0], target[1] + 0.8))  # north
    assert abs(math.remainder(now.yaw - math.pi / 2, 2 * math.pi)) < math.radians(6)
    assert workbench.localization_panel.last_error == ""
    page.screenshot(path="/tmp/navlab_localization_kidnap.png")


def test_nav_tab_button_picks_the_pose_estimate_tool(page, workbench):
    page.get_by_role("tab", name="Nav").click()
    page.get_by_role("button", name="2D Pose Estimate", exact=True).click()
    poll(lambda: workbench.localization_panel.tool == "2D Pose Estimate")
    assert workbench.nav_panel.tool == "Orbit"
    surface_shown_in(page)
    with workbench.loop.lock:
        robot = workbench.session.ground_truth_pose()
    camera = look_down_at(workbench, (robot.x + 0.3, robot.y + 0.5))
    estimate = (robot.x + 0.3, robot.y + 0.4)

    def sent():
        with workbench.loop.lock:
            msg = workbench.session.latest("/initialpose")
        p = msg.pose.pose.position if msg is not None else None
        return p is not None and math.hypot(p.x - estimate[0], p.y - estimate[1]) < 0.08 and msg
    for attempt in range(3):  # a drag Chromium dropped under load leaves the tool armed: again
        if workbench.localization_panel.tool != "2D Pose Estimate":
            page.get_by_role("button", name="2D Pose Estimate", exact=True).click()
            poll(lambda: workbench.localization_panel.tool == "2D Pose Estimate")
        surface_shown_in(page)
        page.wait_for_timeout(500)
        drag(page, camera, estimate, (estimate[0], estimate[1] + 0.8))  # heading north
        try:
            msg = poll(sent, timeout=8 if attempt < 2 else 15)
            break
        except pytest.fail.Exception:
            if attempt == 2:
                raise
    assert abs(math.remainder(msg.pose.pose.orientation.yaw() - math.pi / 2, 2 * math.pi)) < math.radians(6)
    assert workbench.localization_panel.tool == "Orbit"


def test_kidnap_then_the_filter_recovers_on_screen(page, workbench):
    """Localized at the truth and driving, the robot is kidnapped with the page's tool to the
    lab's east end (bench/localization.py's kidnap); while it drives on, recovery's random
    particles find it and the drawn cloud gathers round the new place (the lab profile's
    recovery_alpha_slow / fast).

    Reproducible: the run starts from the Sim tab's Reset (time 0, the scenario's seed; the
    earlier tests moved the robot), the loop is paused for every step the test takes, and the
    robot drives with ``Session.wander``, a 10 Hz node on the simulated clock, not at the
    page's refresh rate: how fast the loop thread runs changes nothing but the wall time.
    Headless, this sequence recovers in 19 of 20 scenario seeds (seed 0: 5.8 s; issue 11);
    the previous version kidnapped a robot standing by the south wall (where the test before
    left it), whose lost cloud went on explaining the wall seen from the new place: 10 of 20.
    The page is looked at paused, every CHECK_EVERY_S (see below)."""
    loop = workbench.loop
    loop.set_speed(0.0)  # paused: from here on only the test's own steps move the simulation
    page.get_by_role("tab", name="Sim").click()
    with loop.lock:
        before = workbench.session.time
    page.get_by_role("button", name="Reset", exact=True).click()
    poll(lambda: workbench.session.time < min(before, 0.5), timeout=20)
    page.get_by_role("tab", name="Localization").click()
    with loop.lock:
        session = workbench.session
        session.add_obstacle(1.45, -0.05, 1.0, 0.1)  # boxes in the two outer doorways keep
        session.add_obstacle(-0.05, 6.45, 0.1, 1.0)  # the wanderer in the lab
        robot = session.ground_truth_pose()
        session.set_initial_pose(robot.x, robot.y, robot.yaw)
        for _ in range(15):  # standing: No-motion updates pull the cloud to the robot
            session.request_nomotion_update()
            session.step(0.5)
        session.wander(**WANDER)
        session.step(KIDNAP_AFTER_S)  # driving north along the west aisle
        robot = session.ground_truth_pose()

    def localized():
        """the drawn cloud gathered round the robot (KLD shrank it)"""
        cloud = page_cloud(page)
        with loop.lock:
            count = workbench.session.localization_status().particle_count
        return len(cloud) and count < 2000 and np.linalg.norm(cloud.mean(axis=0) - (robot.x, robot.y)) < 0.15
    poll(localized, timeout=20)
    target, heading = KIDNAP_TO[:2], KIDNAP_TO[2]
    camera = look_down_at(workbench, (target[0] - 0.3, target[1] + 0.5))
    now = kidnap_by_drag(page, workbench, camera, target,
                         (target[0] + 0.8 * math.cos(heading), target[1] + 0.8 * math.sin(heading)))
    assert abs(math.remainder(now.yaw - heading, 2 * math.pi)) < math.radians(6)
    poll(lambda: len(page_cloud(page)))
    assert np.linalg.norm(page_cloud(page).mean(axis=0) - target) > 2.0  # AMCL did not notice
    page.screenshot(path="/tmp/navlab_localization_kidnapped.png")
    with loop.lock:
        kidnapped_at = workbench.session.time
        poses = workbench.session.latest("/particle_cloud").poses_array()
    print(f"kidnapped at t = {kidnapped_at:.2f} s to ({now.x:.6f}, {now.y:.6f}, {now.yaw:.6f}), "
          f"driven from ({robot.x:.6f}, {robot.y:.6f}); particle sum {poses.sum():.9f}")
    seen: list = []

    def recovered():
        """the drawn cloud gathered round the robot's new place"""
        cloud = page_cloud(page)
        with loop.lock:
            session = workbench.session
            now = session.ground_truth_pose()
            status = session.localization_status()
            amcl = session.latest("/amcl_pose").pose.pose
            seen.append((round(session.time - kidnapped_at, 1), status.particle_count, len(cloud),
                         np.round(cloud.mean(axis=0) - (now.x, now.y), 2) if len(cloud) else None))
        if not (len(cloud) and np.linalg.norm(cloud.mean(axis=0) - (now.x, now.y)) < 0.3
                and cloud.std(axis=0).max() < 0.3):
            return False
        # and facing the robot's way, not the lab's mirror image: the drawn ticks' mean
        # heading and /amcl_pose both within 15° (and /amcl_pose within 0.3 m) of the truth
        ticks = page_ticks(page)
        yaw = np.arctan2(*(ticks[:, 1] - ticks[:, 0])[:, ::-1].T)
        drawn_yaw = math.atan2(np.sin(yaw).mean(), np.cos(yaw).mean())
        return (abs(math.remainder(drawn_yaw - now.yaw, 2 * math.pi)) < math.radians(15)
                and math.hypot(amcl.position.x - now.x, amcl.position.y - now.y) < 0.3
                and abs(math.remainder(amcl.orientation.yaw() - now.yaw, 2 * math.pi))
                < math.radians(15))

    def shown():
        """the page draws the latest /particle_cloud (the loop is paused: the truth holds)"""
        with loop.lock:
            msg = workbench.session.latest("/particle_cloud")
        poses = msg.poses_array()
        if len(poses) > MAX_DRAWN:
            poses = poses[np.linspace(0, len(poses) - 1, MAX_DRAWN).astype(np.int64)]
        cloud = page_cloud(page)
        return len(cloud) == len(poses) and np.allclose(cloud, poses[:, :2], atol=1e-3)
    # In steps of CHECK_EVERY_S, paused between them: the page redraws the cloud a few times
    # a second of wall time, so while the loop runs fast the drawn cloud lags the moving robot
    # by a metre or more (0.86 m 18 s after the kidnap in a run at max speed, which read as
    # not recovered for 80 s); paused, the picture and the truth are of one instant.
    try:
        for _ in range(int(RECOVERED_WITHIN_S / CHECK_EVERY_S)):
            with loop.lock:
                due = workbench.session.time + CHECK_EVERY_S - 0.005
            loop.request_step(CHECK_EVERY_S)
            poll(lambda: workbench.session.time >= due, timeout=60)
            poll(shown, timeout=20)
            if recovered():
                break
        else:
            pytest.fail(f"not recovered within {RECOVERED_WITHIN_S} s of simulated time")
        with loop.lock:
            took = workbench.session.time - kidnapped_at
        print(f"recovered on the page {took:.1f} s (simulated) after the kidnap")
    finally:
        print("recovery on the page (t after the kidnap, particles, drawn, offset):", seen[::5])
        with loop.lock:
            workbench.session.wander(False)
        loop.set_speed(1.0)
    page.screenshot(path="/tmp/navlab_localization_recovered.png")
