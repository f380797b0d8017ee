"""The Lessons tab: pick a lesson of ``static/lessons/``, read it, and run its "Try this" steps.

The lesson is shown as Markdown, cut where each ``try`` block was; a button stands in for each
block. A step with a scenario restarts the workbench on a new Session built with the rest of
the step applied (``Workbench.switch_to``: the page is rebuilt, this tab with it, so what the
tab must remember lives in a :class:`LessonsState` the workbench keeps). A step without one is
posted to the running session and applied between two steps. Either way the line under the
button says what was done, or the error with the lesson's file and line; a refused step
changes nothing.

An exercise's page (``static/lessons/exercises/``, named by a ``scenarios/exercises/*.yaml``)
also has a "Check my solution" button and an upload button. The button grades what the session
runs now (the navigator's tree, or the parameters of the nodes the exercise takes, as
``ros2 param dump`` writes them); the upload grades the file sent instead. Either way the
submission is written under the exercise's own file name into a fresh temporary folder (no
name or path from the browser is used), bounded in size, and graded on the exercise's public
variants only by core.grading in a background process (one check at a time); the result
shows under the buttons.
"""

from __future__ import annotations

import concurrent.futures
import html
import logging
import json
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import viser

from core.lessons import (LESSONS_DIR, Lesson, LessonError, TryStep, apply_to_session,
                          build_session, list_lessons)
from core import paths
from core.grading import MAX_SUBMISSION_BYTES, SUFFIXES, Exercise, ExerciseError, list_exercises
from core.session import Session
from core.validate import CommandError

from app.sim_loop import SimLoop

log = logging.getLogger(__name__)

SwitchTo = Callable[[str, Callable[[], Session]], None]
OK_COLOUR, ERROR_COLOUR, EXPECTED_COLOUR = "#1e7d32", "#c0392b", "#b9770e"


@dataclass
class LessonsState:
    """What the tab shows, kept by the workbench across a scenario switch."""

    lesson: str = ""  # the lesson's file name
    result: tuple[str, int, str, bool] | None = None  # lesson, step index, text, ok
    check: tuple[str, str, bool] | None = None  # lesson, Check my solution's text, ok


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


EXERCISES_DIR = LESSONS_DIR / "exercises"
CHECK_TIMEOUT_S = 300.0  # a public check runs one variant: well under a minute
_POOL: concurrent.futures.ThreadPoolExecutor | None = None


def check_pool() -> concurrent.futures.ThreadPoolExecutor:
    """The one thread that waits for the page's checks (each runs in a process of its own)."""
    global _POOL
    if _POOL is None:
        _POOL = concurrent.futures.ThreadPoolExecutor(max_workers=1,
                                                      thread_name_prefix="check-solution")
    return _POOL


def run_check(exercise: Path, file: Path) -> tuple[float, float, str]:
    """``navlab grade EXERCISE FILE --public`` in a child process (the server's own process
    never runs the student's submission); (score, max_score, summary)."""
    out = file.parent / "grade"
    proc = subprocess.run([sys.executable, "-m", "app", "grade", str(exercise), str(file),
                           "--public", "--no-plots", "--out", str(out)],
                          capture_output=True, text=True, timeout=CHECK_TIMEOUT_S, cwd=paths.ROOT)
    folder = out / file.stem
    if proc.returncode != 0 or not (folder / "results.json").is_file():
        tail = "\n".join((proc.stderr or "").strip().splitlines()[-4:])
        raise RuntimeError(f"the grader stopped (status {proc.returncode}): {tail}")
    doc = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    return doc["score"], doc["max_score"], (folder / "summary.txt").read_text(encoding="utf-8")


def exercise_lessons() -> tuple[list[Lesson], dict[Path, Exercise]]:
    """The exercises' lessons, and each lesson's exercise (by the lesson's file)."""
    by_lesson = {e.lesson.resolve(): e for e in list_exercises()}
    lessons = [lesson for lesson in list_lessons(EXERCISES_DIR)
               if lesson.path.resolve() in by_lesson]
    return lessons, by_lesson


def _exercise_title(lesson: Lesson) -> str:
    """"Exercise: recover from ..." → "Recover from ..." (the picker numbers it)."""
    title = lesson.title.removeprefix("Exercise:").strip()
    return title[:1].upper() + title[1:]


def check_html(text: str, ok: bool) -> str:
    """The result of Check my solution: the grader's summary, line by line."""
    colour = OK_COLOUR if ok else ERROR_COLOUR
    lines = "<br>".join(html.escape(line) for line in text.splitlines())
    return (f'<div class="exercise-check" style="color:{colour}; font-size:0.8em; '
            f'font-family:monospace">{lines}</div>')


def session_submission(session: Session, exercise: Exercise) -> str:
    """What the session runs now, as the exercise's submission text (loop thread). Raises
    ValueError saying what to do when there is nothing to grade."""
    spec = exercise.submission
    if spec.kind == "python":
        raise ValueError(f"this exercise grades a Python file: upload your {spec.file}")
    if spec.kind == "tree":
        xml = session.behavior_tree_xml
        if not xml:
            raise ValueError("no tree loaded: load or edit one in the BT tab, or upload a file")
        return xml
    nodes = (spec.nodes if spec.kind == "parameters"
             else ["ekf_filter_node", "laser_scan_matcher", "wheel_odometry"])
    texts = []
    for node in nodes:
        try:
            texts.append(session.dump_parameters(node))
        except CommandError:
            raise ValueError(f"this session runs no {node}: start the exercise's scene "
                             f"({exercise.scenario.name}), or upload a file") from None
    return "\n".join(texts)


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
        self.exercises: dict[Path, Exercise] = {}
        self._checking = False
        self.check_button = self.upload = self.check_result = None
        exercises: list[Lesson] = []
        try:
            self.lessons = list_lessons()
            exercises, self.exercises = exercise_lessons()
        except (LessonError, ExerciseError) as exc:  # a broken file: say which
            self.lessons = getattr(self, "lessons", [])
            gui.add_markdown(result_html(str(exc), ok=False))
        self.by_title = {f"{i + 1}. {lesson.title}": lesson
                         for i, lesson in enumerate(self.lessons)}
        self.by_title.update({f"Exercise {i + 1}. {_exercise_title(lesson)}": lesson
                              for i, lesson in enumerate(exercises)})
        self.lessons = self.lessons + exercises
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
        self.check_button = self.upload = self.check_result = None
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
            exercise = self.exercises.get(lesson.path.resolve())
            if exercise is not None:
                self._add_check(lesson, exercise)
        result = self.state.result
        if result is not None and result[0] == lesson.path.name and result[1] < len(self._notes):
            self._show_result(lesson, result[1], result[2], result[3])

    # --- Check my solution -------------------------------------------------------------------

    def _add_check(self, lesson: Lesson, exercise: Exercise) -> None:
        """The exercise's buttons and result line, under its text."""
        spec = exercise.submission
        self.check_button = self.gui.add_button(
            "Check my solution", icon=viser.Icon.CHECKLIST, disabled=spec.kind == "python",
            hint="grade what the session runs now on the exercise's public variant")
        self.upload = self.gui.add_upload_button(
            f"Upload {spec.file} to check", icon=viser.Icon.UPLOAD,
            mime_type=",".join(SUFFIXES[spec.kind]))
        shown = self.state.check
        text = (check_html(shown[1], shown[2]) if shown is not None and shown[0] == lesson.path.name
                else '<div class="exercise-check"></div>')
        self.check_result = self.gui.add_markdown(text)
        self.check_button.on_click(lambda _: self.check_session())
        self.upload.on_upload(lambda _: self.check_upload())
        self._content += [self.check_button, self.upload, self.check_result]

    def _exercise(self) -> tuple[Lesson, Exercise] | None:
        lesson = self.lesson
        exercise = self.exercises.get(lesson.path.resolve()) if lesson is not None else None
        return (lesson, exercise) if exercise is not None else None

    def check_session(self) -> None:
        """Grade what the running session has (read on the loop thread)."""
        shown = self._exercise()
        if shown is not None:
            self.loop.session.post(self._check_from_session, *shown)

    def _check_from_session(self, lesson: Lesson, exercise: Exercise) -> None:
        try:
            text = session_submission(self.loop.session, exercise)
        except ValueError as exc:
            self._show_check(lesson, str(exc), ok=False)
            return
        self._start_check(lesson, exercise, text.encode("utf-8"), "the session's")

    def check_upload(self) -> None:
        """Grade the uploaded file (its content only; the name the browser sends is unused)."""
        shown = self._exercise()
        if shown is None or self.upload is None:
            return
        uploaded = self.upload.value
        content = bytes(uploaded.content) if uploaded is not None else b""
        self._start_check(*shown, content, "the uploaded")

    def _start_check(self, lesson: Lesson, exercise: Exercise, content: bytes, what: str) -> None:
        spec = exercise.submission
        if len(content) > MAX_SUBMISSION_BYTES:
            self._show_check(lesson, f"refused: {what} {spec.file} is {len(content)} bytes; at most "
                             f"{MAX_SUBMISSION_BYTES}", ok=False)
            return
        if self._checking:
            self._show_check(lesson, "a check is already running; wait for its result", ok=False)
            return
        folder = Path(tempfile.mkdtemp(prefix="navlab-check-"))
        file = folder / spec.file  # the exercise's name, never the browser's
        file.write_bytes(content)
        self._checking = True
        self._show_check(lesson, f"checking {what} {spec.file} on the public variant…", ok=True)
        try:
            future = check_pool().submit(run_check, exercise.path, file)
        except Exception as exc:  # noqa: BLE001 - a pool that cannot start
            self._checking = False
            shutil.rmtree(folder, ignore_errors=True)
            self._show_check(lesson, f"cannot start the check: {exc}", ok=False)
            return
        future.add_done_callback(lambda f: self._check_done(lesson, folder, f))

    def _check_done(self, lesson: Lesson, folder: Path, future: concurrent.futures.Future) -> None:
        self._checking = False
        shutil.rmtree(folder, ignore_errors=True)
        try:
            score, max_score, summary = future.result(timeout=0)
        except Exception as exc:  # noqa: BLE001 - the grader's process died
            log.exception("Check my solution failed")
            self._show_check(lesson, f"the check failed: {type(exc).__name__}: {exc}", ok=False)
            return
        self._show_check(lesson, summary, ok=score >= max_score)

    def _show_check(self, lesson: Lesson, text: str, ok: bool) -> None:
        self.state.check = (lesson.path.name, text, ok)
        shown = self.lesson
        if self.check_result is not None and shown is not None and shown.path == lesson.path:
            self.check_result.content = check_html(text, ok)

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
