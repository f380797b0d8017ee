"""``navlab grade EXERCISE SUBMISSION... [--out DIR] [--jobs N] [--public]``.

Each SUBMISSION is a file (a tree XML, a parameter file, a Python file, as the exercise asks)
or a folder of them: a folder's files of the right kind, and its sub-folders holding the
exercise's file name (one folder per student, as Gradescope's exports), are each one
submission. Each is graded by core.grading in a process of its own (a ProcessPoolExecutor of
``--jobs`` workers) and gets ``DIR/<name>/`` with ``results.json`` (Gradescope's format),
``junit.xml``, ``summary.txt`` and ``checks.png``; a one-line score per submission is printed
and ``DIR/scores.csv`` lists them all. Exit status: 0 graded (whatever the scores), 2 bad input.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import multiprocessing
import os
import re
import sys
from pathlib import Path

from app.cli import int_argument

EXIT_BAD_INPUT = 2
MAX_SUBMISSIONS = 2000


def add_grade_parser(sub) -> None:
    """Register ``navlab grade`` on the subcommands ``sub``."""
    grade = sub.add_parser(
        "grade", help="grade exercise submissions (Gradescope results.json, JUnit XML)",
        description="Grade each SUBMISSION of the exercise on its public and hidden variants, "
                    "headless; write a readable summary, a plot, Gradescope's results.json and "
                    "JUnit XML for each into DIR/<submission>/.",
        epilog="example: navlab grade 02_blocked_corridor_recovery submissions/ --jobs 2",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    grade.add_argument("exercise", metavar="EXERCISE",
                       help="exercise YAML file, or a name from scenarios/exercises/")
    grade.add_argument("submissions", nargs="+", metavar="SUBMISSION",
                       help="a submitted file, or a folder of submissions")
    grade.add_argument("--out", default="grades", metavar="DIR",
                       help="where the results go (default grades/)")
    grade.add_argument("--jobs", type=_jobs, default=1, metavar="N",
                       help="submissions graded in parallel processes (default 1)")
    grade.add_argument("--public", action="store_true",
                       help="the public (visible) variants only, as the page's Check my solution")
    grade.add_argument("--no-plots", action="store_true", help="write no PNG plot")


_jobs = int_argument(1, 64, "1 to 64 processes")


def collect(paths: list[str], suffixes: tuple[str, ...], file_name: str) -> list[tuple[str, Path]]:
    """(label, file) of each submission named by ``paths``; labels are unique and safe as
    folder names."""
    found: list[tuple[str, Path]] = []
    for text in paths:
        path = Path(text)
        if path.is_file():
            found.append((path.stem, path))
        elif path.is_dir():
            for entry in sorted(path.iterdir()):
                if entry.is_file() and entry.suffix.lower() in suffixes:
                    found.append((entry.stem, entry))
                elif entry.is_dir() and (entry / file_name).is_file():
                    found.append((entry.name, entry / file_name))
        else:
            raise FileNotFoundError(f"{text}: no such file or folder")
    out, seen = [], set()
    for label, file in found:
        base = re.sub(r"[^\w.-]+", "_", label)[:80] or "submission"
        name, n = base, 1
        while name in seen:
            n += 1
            name = f"{base}-{n}"
        seen.add(name)
        out.append((name, file))
    return out


def grade_one(exercise: str, label: str, submission: str, out_dir: str, public_only: bool,
              plots: bool) -> tuple[str, float, float, str]:
    """In a worker process: grade one submission and write its files."""
    from core.grading import grade

    result = grade(exercise, submission, public_only=public_only, label=label)
    result.write(Path(out_dir) / label, plot=plots)
    return label, result.score, result.max_score, result.summary()


def grade_command(args: argparse.Namespace) -> int:
    """``navlab grade``: every submission, a line each; the files under ``--out``."""
    from core.grading import SUFFIXES, ExerciseError, load_exercise

    try:
        exercise = load_exercise(args.exercise)
        items = collect(args.submissions, SUFFIXES[exercise.submission.kind],
                        exercise.submission.file)
    except (ExerciseError, FileNotFoundError) as exc:
        print(f"navlab grade: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not items:
        print(f"navlab grade: no submissions ({exercise.submission.kind} files, or folders "
              f"holding {exercise.submission.file})", file=sys.stderr)
        return EXIT_BAD_INPUT
    if len(items) > MAX_SUBMISSIONS:
        print(f"navlab grade: {len(items)} submissions; at most {MAX_SUBMISSIONS}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = min(args.jobs, len(items), os.cpu_count() or 1) if args.jobs > 1 else 1
    calls = [(str(exercise.path), label, str(file), str(out), args.public, not args.no_plots)
             for label, file in items]
    rows: dict[str, tuple[float, float]] = {}

    def report(label: str, score: float, max_score: float, summary: str) -> None:
        rows[label] = (score, max_score)
        print(summary, end="", flush=True)

    if jobs == 1:
        for call in calls:
            report(*grade_one(*call))
    else:
        # fork: this process has run no session (no numba, no threads of the engine), and a
        # spawned child would re-run ``python -m app``'s unguarded main module
        context = multiprocessing.get_context("fork")
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            futures = [pool.submit(grade_one, *call) for call in calls]
            for future in concurrent.futures.as_completed(futures):
                report(*future.result())
    lines = ["submission,score,max_score"] + [f"{label},{rows[label][0]:g},{rows[label][1]:g}"
                                               for label, _ in items]
    (out / "scores.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"navlab grade: {len(items)} submission{'s' if len(items) > 1 else ''} graded; "
          f"results in {out}/", file=sys.stderr)
    return 0
