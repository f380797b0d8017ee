"""The exercises of scenarios/exercises: each is complete (lesson, scenario, public and hidden
variants, a reference and a wrong solution), its lesson's links and files exist and a lesson
names it, its reference solution scores full marks on the public variant and its wrong one
fails with a message that says which check failed and by how much.

The hidden variants are not run here (CPU budget): ``navlab grade EXERCISE
tests/exercise_solutions/EXERCISE`` runs them all (README, "Exercises and grading")."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from core import paths
from core.grading import EXERCISES_DIR, SUFFIXES, grade, list_exercises
from core.lessons import LESSONS_DIR, list_lessons, load_lesson

EXERCISES = list_exercises()
SOLUTIONS = paths.ROOT / "tests" / "exercise_solutions"
SUBJECTS = ("tf", "blocked_corridor", "sprint", "ekf", "amcl", "slam")


def _solution(exercise, which: str) -> Path:
    found = [p for p in (SOLUTIONS / exercise.name).glob(f"{which}.*")
             if p.suffix in SUFFIXES[exercise.submission.kind]]
    assert len(found) == 1, f"{exercise.name}: one {which} solution expected, found {found}"
    return found[0]


def test_six_exercises_one_per_subject():
    assert len(EXERCISES) >= 6
    for subject in SUBJECTS:
        assert any(subject in e.name for e in EXERCISES), subject
    assert {e.submission.kind for e in EXERCISES} == {"python", "tree", "parameters", "ekf"}


@pytest.mark.parametrize("exercise", EXERCISES, ids=lambda e: e.name)
def test_an_exercise_names_its_submission_metrics_thresholds_and_variants(exercise):
    assert exercise.submission.file and exercise.checks
    for check in exercise.checks:
        assert (check.metric or check.ratio) and (check.max is not None or check.min is not None
                                                  or check.equals is not None)
    public = [v for v in exercise.variants if v.public]
    hidden = [v for v in exercise.variants if v.visibility == "hidden"]
    assert public and hidden
    seeds = {v.seed for v in exercise.variants}
    assert len(seeds) == len(exercise.variants), "each variant its own seed"
    assert exercise.scenario.is_file() and exercise.lesson.is_file()
    assert exercise.lesson.parent == LESSONS_DIR / "exercises"


@pytest.mark.parametrize("exercise", EXERCISES, ids=lambda e: e.name)
def test_an_exercise_lesson_links_exist_and_a_lesson_names_it(exercise):
    lesson = load_lesson(exercise.lesson)
    for target, line in lesson.links():
        assert (lesson.path.parent / target.split("#")[0]).resolve().exists(), \
            f"{lesson.path}:{line}: {target}"
    for path, line in lesson.project_paths():
        assert (paths.ROOT / path).exists(), f"{lesson.path}:{line}: `{path}` not found"
    assert exercise.submission.file in lesson.text
    assert f"navlab grade scenarios/exercises/{exercise.path.name}" in lesson.text
    rel = f"static/lessons/exercises/{exercise.lesson.name}"
    assert any(rel in main.text for main in list_lessons()), f"no lesson names {rel}"


def test_the_exercise_lessons_are_the_exercises():
    named = {e.lesson.resolve() for e in EXERCISES}
    assert {p.resolve() for p in (LESSONS_DIR / "exercises").glob("*.md")} == named
    assert all(p.parent == EXERCISES_DIR for p in (e.path for e in EXERCISES))


@pytest.mark.parametrize("exercise", EXERCISES, ids=lambda e: e.name)
def test_the_reference_passes_and_the_wrong_one_fails_with_a_useful_message(exercise):
    good = grade(exercise, _solution(exercise, "reference"), public_only=True)
    assert good.tests and good.score == good.max_score, good.summary()
    assert all(t.visibility == "visible" for t in good.tests)
    bad = grade(exercise, _solution(exercise, "wrong"), public_only=True)
    assert bad.score < bad.max_score, bad.summary()
    failed = [t for t in bad.tests if not t.passed]
    assert failed and not bad.messages, bad.summary()  # it ran: the checks decide, not a crash
    for t in failed:
        assert t.score == 0 and t.value is not None
        # the check, the value measured, the threshold, and by how much it missed
        assert re.search(r"\(needs (≤ |≥ |in |True|False)", t.output), t.output
        assert "over the maximum" in t.output or "under the minimum" in t.output \
            or "needs True" in t.output, t.output
    assert "FAIL" in bad.summary() and "PASS" in good.summary()
