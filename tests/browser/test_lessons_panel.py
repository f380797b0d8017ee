"""The Lessons tab in a real (headless) Chromium: open the tab, pick the costmaps lesson, read
it; a "Try this" step the controller refuses shows the refusal with the lesson's file and line
and changes nothing; a step with a scenario restarts the workbench on it, with its parameter
set and its goal sent, and the rebuilt tab still shows the lesson and what the step did."""

from __future__ import annotations

from pathlib import Path

import pytest
from support import poll

pytestmark = pytest.mark.browser

LESSON = "3. Costmaps, the planner and the controller"


def lessons_tab(page):
    page.get_by_role("tab", name="Lessons").click()
    page.get_by_text("Lesson text", exact=True).wait_for(timeout=10_000)


def notes(page) -> str:
    return "\n".join(page.locator(".lesson-result").all_inner_texts())


def test_pick_a_lesson_and_try_its_steps(page, workbench):
    lessons_tab(page)
    picker = page.locator(f"[id='{workbench.lessons_panel.picker._impl.uuid}']")
    picker.click()
    page.get_by_role("option", name=LESSON, exact=True).click()
    poll(lambda: workbench.lessons_panel.picker.value == LESSON)
    heading = page.get_by_role("heading", name="Costmaps, the planner and the controller")
    heading.wait_for(timeout=10_000)
    assert page.get_by_text("Regulated Pure Pursuit", exact=False).first.is_visible()
    image = page.get_by_role("img", name="Inflation cost against the distance to an obstacle",
                             exact=False)
    image.scroll_into_view_if_needed()
    poll(lambda: image.evaluate("i => i.complete && i.naturalWidth") > 100)  # it rendered
    page.screenshot(path="/tmp/navlab_lessons_image.png")

    # a step without a scenario, which the controller refuses: nothing changes
    with workbench.loop.lock:
        before = workbench.session.get_parameters("/controller_server",
                                                  ["FollowPath.desired_linear_vel"])
    page.get_by_role("button", name="Try this: Too fast for the P3DX").click()
    poll(lambda: "refused, as this step shows" in notes(page))
    step = workbench.lessons_panel.lesson.steps[2]
    assert step.where("/controller_server") in notes(page)  # the lesson's file:line
    assert step.where().startswith("static/lessons/03_costmaps_planner_controller.md:")
    assert "expected 0 < v <= 1.2" in notes(page)
    with workbench.loop.lock:
        assert workbench.session.get_parameters(
            "/controller_server", ["FollowPath.desired_linear_vel"]) == before

    # a step with a scenario: the workbench restarts on it and the page is rebuilt
    old_session = workbench.session
    page.get_by_role("button", name="Try this: Wide inflation (1.0 m)").click()
    poll(lambda: workbench.session is not old_session, timeout=30)
    with workbench.loop.lock:
        session = workbench.session
        assert Path(session.scenario.source).name == "lab_lms200_ideal.yaml"
        assert session.get_parameters("/global_costmap/global_costmap",
                                      ["inflation_layer.inflation_radius"]) == [1.0]
        assert not session.is_task_complete()  # the goal was sent
    lessons_tab(page)  # the rebuilt page opens on its first tab
    page.get_by_role("heading", name="Costmaps, the planner and the controller").wait_for(
        timeout=10_000)
    poll(lambda: "goal sent: (8, 5.5, 90°)" in notes(page))
    assert "restarted on scenarios/lab_lms200_ideal.yaml" in notes(page)
    assert "inflation_layer.inflation_radius = 1.0" in notes(page)
    page.locator(".lesson-result").first.scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_lessons_panel.png")
    poll(lambda: "lab (LMS200, ideal encoders)" in page.locator("body").inner_text(),
         timeout=10)  # the status line names the new scenario
