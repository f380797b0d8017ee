"""The Lessons tab: pick a lesson of ``static/lessons/``, read it, and run its "Try this" steps.

The lesson is shown as Markdown, cut where each ``try`` block was; a button stands in for each
block. A step with a scenario restarts the workbench on a new Session built with the rest of
the step applied (``Workbench.switch_to``: the page is rebuilt, this tab with it, so what the
tab must remember lives in a :class:`LessonsState` the workbench keeps). A step without one is
posted to the running session and applied between two steps. Either way the line under the
button says what was done, or the error with the lesson's file and line; a refused step
changes nothing.
"""

from __future__ import annotations

import html
import logging
import re
from dataclasses import dataclass
from typing import Any, Callable

import viser

from core.lessons import (LESSONS_DIR, Lesson, LessonError, TryStep, apply_to_session,
                          build_session, list_lessons)
from core.session import Session

from app.sim_loop import SimLoop

log = logging.getLogger(__name__)

SwitchTo = Callable[[str, Callable[[], Session]], None]
OK_COLOUR, ERROR_COLOUR, EXPECTED_COLOUR = "#1e7d32", "#c0392b", "#b9770e"


@dataclass
class LessonsState:
    """What the tab shows, kept by the workbench across a scenario switch."""

    lesson: str = ""  # the lesson's file name
    result: tuple[str, int, str, bool] | None = None  # lesson, step index, text, ok


def result_html(text: str, ok: bool, expected_refusal: bool = False) -> str:
    """The line under a step's button: what it did (green) or why not (red; orange when the
    step is there to show a refusal)."""
    colour = OK_COLOUR if ok else EXPECTED_COLOUR if expected_refusal else ERROR_COLOUR
    head = "" if ok else "refused, as this step shows: " if expected_refusal else "not applied: "
    lines = "<br>".join(html.escape(line) for line in text.splitlines())
    return (f'<div class="lesson-result" style="color:{colour}; font-size:0.85em">'
            f'{html.escape(head)}{lines}</div>')


_IMAGE_LINE = re.compile(r"^!\[[^\]]*\]\([^)\s]+\)\s*$")


def markdown_chunks(text: str) -> list[str]:
    """``text`` cut so each image line is a Markdown element of its own: viser inlines images
    with a pattern that, given more text after the image, reads up to the last ")" before the
    next "]" as the image's path."""
    chunks: list[str] = []
    current: list[str] = []
    in_code = False
    for line in text.splitlines():
        if line.lstrip().startswith(("```", "~~~")):
            in_code = not in_code
        if not in_code and _IMAGE_LINE.match(line):
            chunks += ["\n".join(current), line.strip()]
            current = []
        else:
            current.append(line)
    chunks.append("\n".join(current))
    return [c for c in chunks if c.strip()]


def plan_html(step: TryStep) -> str:
    """What the button will do, in grey under it until it is pressed."""
    return (f'<div class="lesson-plan" style="color:#666; font-size:0.8em">'
            f'{html.escape(step.summary())}</div>')


class LessonsPanel:
    """The Lessons tab's widgets; build it inside a tab while holding the loop lock."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop, switch_to: SwitchTo,
                 state: LessonsState) -> None:
        self.gui, self.loop, self.switch_to, self.state = gui, loop, switch_to, state
        self._content: list[Any] = []
        self._notes: list[Any] = []
        self.buttons: list[Any] = []
        try:
            self.lessons = list_lessons()
        except LessonError as exc:  # a broken lesson file: say which, show nothing else
            self.lessons = []
            gui.add_markdown(result_html(str(exc), ok=False))
        self.by_title = {f"{i + 1}. {lesson.title}": lesson
                         for i, lesson in enumerate(self.lessons)}
        if not self.lessons:
            self.picker = None
            return
        titles = tuple(self.by_title)
        current = next((t for t, lesson in self.by_title.items()
                        if lesson.path.name == state.lesson), titles[0])
        self.picker = gui.add_dropdown("Lesson", titles, initial_value=current)
        self.picker.on_update(lambda _: self._show(self.by_title[self.picker.value]))
        self.folder = gui.add_folder("Lesson text", expand_by_default=True)
        self._show(self.by_title[current])

    @property
    def lesson(self) -> Lesson | None:
        return self.by_title[self.picker.value] if self.picker is not None else None

    def _show(self, lesson: Lesson) -> None:
        """Replace the shown text and buttons with ``lesson``'s."""
        for handle in self._content:
            handle.remove()
        self._content, self._notes, self.buttons = [], [], []
        if self.state.lesson != lesson.path.name:
            self.state.lesson, self.state.result = lesson.path.name, None
        with self.folder:
            for index, (text, step) in enumerate(lesson.sections()):
                for chunk in markdown_chunks(text):
                    self._content.append(self.gui.add_markdown(chunk, image_root=LESSONS_DIR))
                if step is None:
                    continue
                button = self.gui.add_button(f"Try this: {step.title}",
                                             icon=viser.Icon.PLAYER_PLAY,
                                             hint=step.summary())
                button.on_click(lambda _, i=len(self.buttons): self.request(i))
                note = self.gui.add_markdown(plan_html(step))
                self._content += [button, note]
                self.buttons.append(button)
                self._notes.append(note)
        result = self.state.result
        if result is not None and result[0] == lesson.path.name and result[1] < len(self._notes):
            self._show_result(lesson, result[1], result[2], result[3])

    def _show_result(self, lesson: Lesson, index: int, text: str, ok: bool) -> None:
        """Remember the result and show it under the step's button if ``lesson`` is shown."""
        self.state.result = (lesson.path.name, index, text, ok)
        shown = self.lesson
        if shown is None or shown.path != lesson.path or index >= len(self._notes):
            return
        expected = lesson.steps[index].expect == "refused"
        self._notes[index].content = result_html(text, ok, expected_refusal=expected)

    # --- applying a step (button threads request, the loop thread applies) -----------------

    def request(self, index: int) -> None:
        """Apply step ``index`` of the shown lesson: a restart on its scenario, or a posted
        command to the running session."""
        lesson = self.lesson
        if lesson is None or not 0 <= index < len(lesson.steps):
            return
        step = lesson.steps[index]
        self._notes[index].content = '<div class="lesson-result"><small>applying…</small></div>'
        if step.scenario is not None:
            self.switch_to(f"{step.scenario} (lesson {lesson.path.stem})",
                           lambda: self._build(lesson, index, step))
        else:
            self.loop.session.post(self._apply_here, lesson, index, step)

    def _build(self, lesson: Lesson, index: int, step: TryStep) -> Session:
        """On the loop thread: the new session, or the error shown here (then re-raised, so
        the running session goes on)."""
        try:
            session, done = build_session(step)
        except LessonError as exc:
            self._show_result(lesson, index, str(exc), ok=False)
            raise
        self.state.lesson = lesson.path.name
        self.state.result = (lesson.path.name, index, "\n".join(done), True)
        return session  # the workbench rebuilds the page; the new tab shows the result

    def _apply_here(self, lesson: Lesson, index: int, step: TryStep) -> None:
        """On the loop thread, between two steps: apply to the running session."""
        try:
            done = apply_to_session(self.loop.session, step)
        except LessonError as exc:
            self._show_result(lesson, index, str(exc), ok=False)
        except Exception as exc:  # a failed command must not stop the simulation
            log.exception("Lessons tab step failed")
            self._show_result(lesson, index, f"{step.where()}: {type(exc).__name__}: {exc}",
                              ok=False)
        else:
            self._show_result(lesson, index, "\n".join(done), ok=True)
