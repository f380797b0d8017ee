"""The EKF tab in a real (headless) Chromium: untick an input's vyaw, Apply, and the running
ekf_filter_node fuses without it; a rejection threshold the node refuses shows its reason beside
the input and the filter runs on; the error plots fill from the running session."""

from __future__ import annotations

import pytest
from support import poll

pytestmark = pytest.mark.browser

NODE = "/ekf_filter_node"


def running(workbench, name: str):
    with workbench.loop.lock:
        return workbench.session.get_parameters(NODE, [name])[0]


@pytest.fixture(scope="module")
def ekf_tab(page):
    page.get_by_role("tab", name="EKF").click()
    page.get_by_role("button", name="Reset filter", exact=True).wait_for()
    return page


def test_untick_vyaw_and_apply_changes_the_running_filter(ekf_tab, workbench):
    page, panel = ekf_tab, workbench.ekf_panel
    assert running(workbench, "odom0_config")[11] is True
    box = page.locator(f"[id='{panel.inputs['odom0'].boxes[11]._impl.uuid}']")
    box.scroll_into_view_if_needed()
    box.click()
    poll(lambda: panel.inputs["odom0"].boxes[11].value is False)  # the click reached us
    assert running(workbench, "odom0_config")[11] is True  # nothing changes before Apply
    page.get_by_role("button", name="Apply", exact=True).click()
    poll(lambda: running(workbench, "odom0_config")[11] is False)
    with workbench.loop.lock:
        assert not workbench.session.odometry.filter.inputs["odom0"].update_vector[11]
    poll(lambda: "applied odom0_config" in page.get_by_text("applied odom0_config").inner_text())
    page.screenshot(path="/tmp/navlab_ekf_applied.png")


def test_a_refused_threshold_shows_its_reason_and_the_filter_runs_on(ekf_tab, workbench):
    page, panel = ekf_tab, workbench.ekf_panel
    uuid = panel.inputs["odom1"].thresholds["pose_rejection_threshold"]._impl.uuid
    # viser's text input has no id; its label points at the uuid: the input is in the label's row
    field = page.locator(f"label[for='{uuid}']").locator("xpath=ancestor::div[2]").locator("input")
    field.scroll_into_view_if_needed()
    field.fill("-2")
    field.press("Enter")
    poll(lambda: panel.inputs["odom1"].thresholds["pose_rejection_threshold"].value == "-2")
    page.get_by_role("button", name="Apply", exact=True).click()
    note = page.get_by_text("refused: Parameter {odom1_pose_rejection_threshold}").first
    note.wait_for(timeout=10_000)
    assert "floating point range" in note.inner_text()
    assert running(workbench, "odom1_pose_rejection_threshold") > 1e300  # unchanged
    with workbench.loop.lock:
        stamp = workbench.session.latest("/odometry/filtered").header.stamp.nanoseconds()
    poll(lambda: workbench.session.latest("/odometry/filtered").header.stamp.nanoseconds() > stamp)
    poll(lambda: len(panel.samples) > 10)  # the plots fill: wheel, lidar, fused errors, σ
    assert all(s[9] > 0 for s in panel.samples[-5:])  # σyaw
    page.get_by_text("position error (m)").first.scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_ekf_refused.png")
