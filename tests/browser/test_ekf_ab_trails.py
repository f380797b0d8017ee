"""The EKF tab's A/B, raw YAML and scene drawings in a real (headless) Chromium: B started from
its own editor draws its own trail beside the fused one (screenshot /tmp/navlab_ekf_ab.png);
unticking every input's vyaw and pressing Apply makes the σyaw plot climb; a refused value in
the raw YAML shows ``line N: field 'name': reason`` and the filter runs on."""

from __future__ import annotations

import math
import threading
import time

import pytest
from support import poll

from app.server import Workbench
from core.scenario import Scenario
from core.session import Session

pytestmark = pytest.mark.browser

A = "/ekf_filter_node"


@pytest.fixture(scope="module")
def workbench():
    """The lab without people, high slip (the estimates part visibly), as fast as it goes."""
    # on a circle of 0.5 m round (6.0, 3.5), clear of the lab's furniture
    wb = Workbench(Session(Scenario(people=False, encoder_noise="high",
                                    start=(6.5, 3.5, math.pi / 2))), port=0, speed=4.0)
    wb.start()
    try:
        yield wb
    finally:
        wb.stop()


@pytest.fixture(scope="module")
def ekf_tab(page):
    page.get_by_role("tab", name="EKF").click()
    page.get_by_role("button", name="Reset filter", exact=True).wait_for()
    return page


def click_box(page, handle) -> None:
    box = page.locator(f"[id='{handle._impl.uuid}']")
    box.scroll_into_view_if_needed()
    box.click()


def text_field(page, handle, tag: str = "input"):
    # viser's text input has no id; its label points at the uuid: the field is in the label's row
    return page.locator(f"label[for='{handle._impl.uuid}']").locator("xpath=ancestor::div[2]").locator(tag)


class Driver:
    """Re-sends /cmd_vel through the loop every 0.1 s of wall time, as the Drive tab does."""

    def __init__(self, wb: Workbench, v: float, w: float) -> None:
        self.wb, self.v, self.w = wb, v, w
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self.stop.is_set():
            self.wb.session.post(self.wb.session.send_cmd_vel, self.v, self.w)
            time.sleep(0.1)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.thread.join()
        self.wb.session.post(self.wb.session.send_cmd_vel, 0.0, 0.0)


def test_ab_shows_two_trails(ekf_tab, workbench):
    page, panel = ekf_tab, workbench.ekf_panel
    page.get_by_text("A/B: a second filter on the same inputs", exact=True).click()
    # B without the scan matcher: the wheels alone (high slip) decide its x, y and heading
    for axis in (0, 1, 11):
        handle = panel.b_editor.inputs["odom1"].boxes[axis]
        click_box(page, handle)
        poll(lambda h=handle: h.value is False)
    click_box(page, panel.ab_enabled)
    poll(lambda: workbench.session.odometry.ab_enabled)
    page.get_by_text("/ekf_filter_node_b runs with odom1_config").first.wait_for(timeout=10_000)
    with workbench.loop.lock:
        config = workbench.session.get_parameters("/ekf_filter_node_b", ["odom1_config"])[0]
        assert not (config[0] or config[1] or config[11])
    workbench.camera.choose("Follow: top")

    def apart() -> bool:
        """B's trail ends 15 cm away from the fused one's"""
        with workbench.loop.lock:
            fused, b = panel.overlays.trails["fused"], panel.overlays.trails["B"]
            return len(b) > 25 and math.dist(fused[-1], b[-1]) > 0.15

    with Driver(workbench, 0.3, 0.6):
        poll(apart, timeout=300)
    for name in ("/ekf/trail/B", "/ekf/trail/fused", "/ekf/covariance"):
        poll(lambda n=name: page.evaluate(
            f"() => window.__viserMutable?.nodeRefFromName?.['{n}'] !== undefined"), timeout=20)
    poll(lambda: page.evaluate(
        "() => window.__viserMutable.nodeRefFromName['/ekf/trail/B']?.visible === true"),
        timeout=20)
    page.wait_for_timeout(1500)  # let the camera settle on the robot
    workbench.set_speed(0)  # paused: a busy machine still renders the frame in time
    page.screenshot(path="/tmp/navlab_ekf_ab.png", timeout=120_000)
    workbench.set_speed(4.0)
    workbench.camera.choose("Reset view")


def test_untick_every_vyaw_apply_and_the_sigma_plot_reacts(ekf_tab, workbench):
    page, panel = ekf_tab, workbench.ekf_panel
    before = poll(lambda: len(panel.sigma_plot.data[0]) > 5 and float(panel.sigma_plot.data[3][-1]))
    for name in ("odom0", "odom1"):
        handle = panel.inputs[name].boxes[11]
        click_box(page, handle)
        poll(lambda h=handle: h.value is False)
    page.get_by_role("button", name="Apply", exact=True).click()
    poll(lambda: workbench.session.get_parameters(A, ["odom1_config"])[0][11] is False)
    # nothing measures the heading's rate any more: σyaw, as the plot shows it, climbs
    poll(lambda: float(panel.sigma_plot.data[3][-1]) > 2 * before + 0.05, timeout=60)
    page.get_by_text("filter σ").first.scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_ekf_sigma.png", timeout=120_000)


def test_raw_yaml_refusal_shows_line_and_field_and_the_filter_runs_on(ekf_tab, workbench):
    page, panel = ekf_tab, workbench.ekf_panel
    page.get_by_text("Raw YAML (ros2 param dump / load)", exact=True).click()
    page.get_by_role("button", name="Show running YAML", exact=True).click()
    text = poll(lambda: "two_d_mode: true" in panel.yaml.value and panel.yaml.value)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if "two_d_mode:" in l)
    field = text_field(page, panel.yaml, "textarea")
    field.scroll_into_view_if_needed()
    field.fill(text.replace("two_d_mode: true", "two_d_mode: 3"))
    poll(lambda: "two_d_mode: 3" in panel.yaml.value)
    page.get_by_role("button", name="Apply YAML", exact=True).click()
    poll(lambda: f"line {line}: field 'two_d_mode'" in panel.yaml_result.content, timeout=45)
    note = page.get_by_text(f"line {line}: field 'two_d_mode'").first
    note.wait_for(timeout=45_000)
    assert "Wrong parameter type" in note.inner_text()
    with workbench.loop.lock:
        assert workbench.session.get_parameters(A, ["two_d_mode"])[0] is True
        stamp = workbench.session.latest("/odometry/filtered").header.stamp.nanoseconds()
    with Driver(workbench, 0.2, 0.0):
        poll(lambda: workbench.session.latest("/odometry/filtered").header.stamp.nanoseconds() > stamp)
    page.screenshot(path="/tmp/navlab_ekf_yaml.png", timeout=120_000)
