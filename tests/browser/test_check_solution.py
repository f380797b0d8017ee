"""Check my solution in a real (headless) Chromium: on an exercise's page of the Lessons tab,
the tree the session runs now is graded on the public variant in a background process and the
score shows in the tab (navlab grade --public in a child process); an uploaded wrong tree fails with what failed and by how much (under
the exercise's file name, never the browser's); an upload over the size bound is refused."""

from __future__ import annotations

from pathlib import Path

import pytest
from support import poll

from core.grading import MAX_SUBMISSION_BYTES

pytestmark = pytest.mark.browser

EXERCISE = "Exercise 2. Recover from a blocked corridor"
WRONG = Path(__file__).parents[1] / "exercise_solutions" / "02_blocked_corridor_recovery" / "wrong.xml"


def check_text(page) -> str:
    return "\n".join(page.locator(".exercise-check").all_inner_texts())


def wait_for_result(page, panel, want: str) -> None:
    """Until the tab shows ``want`` (a check runs one simulated variant in a child process:
    tens of seconds on a loaded machine)."""
    try:
        poll(lambda: want in check_text(page), timeout=400)
    except BaseException:
        raise AssertionError(f"waiting for {want!r}; the panel has {panel.state.check!r}, "
                             f"the page shows {check_text(page)!r}") from None


def test_check_my_solution_grades_the_session_tree_and_an_upload(page, workbench):
    page.set_default_timeout(120_000)  # a loaded 2-core machine takes 40 s for a tab click
    page.get_by_role("tab", name="Lessons").click()
    page.get_by_text("Lesson text", exact=True).wait_for(timeout=120_000)
    panel = workbench.lessons_panel
    page.locator(f"[id='{panel.picker._impl.uuid}']").click()
    page.get_by_role("option", name=EXERCISE, exact=True).click()
    poll(lambda: panel.picker.value == EXERCISE)
    page.get_by_role("heading", name="Exercise: recover from a blocked corridor").wait_for(
        timeout=10_000)

    # the session's tree: load Nav2's recovery tree with the lesson's step, then check it
    page.get_by_role("button", name="Try this: Load Nav2's recovery tree and send the goal").click()
    poll(lambda: "goal sent" in "\n".join(page.locator(".lesson-result").all_inner_texts()))
    page.get_by_role("button", name="Check my solution").click()
    poll(lambda: "checking the session's recovery.xml" in check_text(page), timeout=10)
    wait_for_result(page, panel, "recovery: 10 / 10")
    shown = check_text(page)
    assert "[PASS] public seed 0: reached the goal" in shown
    assert "hidden" not in shown  # the public variant only

    # an upload: graded under the exercise's file name; the browser's name is never used
    upload = page.locator(f"[id='file_upload_{panel.upload._impl.uuid}']")
    upload.set_input_files(files=[{"name": "..%2F..%2Fevil.xml", "mimeType": "text/xml",
                                   "buffer": WRONG.read_bytes()}])
    poll(lambda: "checking the uploaded recovery.xml" in check_text(page), timeout=10)
    wait_for_result(page, panel, "recovery: 3 / 10")
    shown = check_text(page)
    assert "[FAIL] public seed 0: reached the goal (0/4)" in shown
    assert "over the maximum 0.5" in shown and "Hint:" in shown
    assert "evil" not in shown
    page.locator(".exercise-check").scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_check_solution.png")

    # too big: refused at once, nothing run
    upload.set_input_files(files=[{"name": "big.xml", "mimeType": "text/xml",
                                   "buffer": b"<!--" + b"x" * (MAX_SUBMISSION_BYTES + 10) + b"-->"}])
    poll(lambda: "refused: the uploaded recovery.xml is" in check_text(page), timeout=20)
