"""Self-grading exercises: an exercise file, a student's submission, and the score.

An exercise (``scenarios/exercises/*.yaml``) names a scenario, what the student hands in, the
metrics that decide and their thresholds, and the variants (seeds, start poses, goals) it is
run on; the hidden ones are marked ``visibility: hidden`` (Gradescope's word)::

    title: Recover from a blocked corridor
    lesson: ../../static/lessons/exercises/02_recovery.md
    scenario: ../blocked_corridor.yaml          # paths are relative to the exercise file
    submission:
      kind: tree                # tree | ekf | parameters | python
      file: recovery.xml        # the name the student hands in
      # parameters: nodes: [amcl]          the nodes the file may set (others are refused)
      # ekf: topics: [/RosAria/pose, ...]  the sensor topics it may fuse
      # python: function: laser_pose, timeout_s: 5, memory_mb: 768
    duration: 60                # simulated seconds at most (overrides the scenario's)
    checks:
      - {name: reached the goal, metric: success, equals: true, points: 4}
      - {name: goal error, metric: final_goal_error_m, max: 0.5, points: 3}
      - {name: filtered vs wheel ATE, ratio: [estimates.filtered.ate_rmse_m,
                                              estimates.wheel_odometry.ate_rmse_m], max: 0.5}
    variants:
      - {name: public, seed: 0}
      - {name: hidden 1, seed: 1, start: [1.45, 1.2, 0], visibility: hidden}

What a submission changes in the scenario: a ``tree`` becomes the goal task's ``tree``; an
``ekf`` file becomes the scenario's ``ekf`` (the odometry nodes' parameter file); a
``parameters`` file is appended to ``parameter_files`` (so the scenario's ``parameters`` still
have the last word: the exercise's fixed settings cannot be overridden); a ``python`` file's
function is called in a separate process (:mod:`core.grading_sandbox`, with a timeout and
``resource`` limits), never imported here.

Each variant is run headless by :class:`core.run_scenario.ScenarioRun`; a metric is a dotted
path into its results (``results.json``'s layout: ``map_iou``, ``estimates.amcl.ate_rmse_m``)
or a ratio of two. Each (variant, check) is one test worth ``points``. A submission that
cannot be loaded or run (bad XML, a raising or hanging function) scores 0 on the tests it
could not reach, with the reason in their output; grading itself does not fail.

Everything here is deterministic: the same exercise, submission and seeds give the same
:meth:`Grade.gradescope` (no wall-clock time in it).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from core import paths
from core.io.file_models import DocumentError, FileModel, check, expected, validate_document
from core.io.yaml_files import YamlFileError, YamlMap, load_yaml_with_lines, read_text_file

EXERCISES_DIR = paths.SCENARIOS / "exercises"
SANDBOX = Path(__file__).with_name("grading_sandbox.py")
SUBMISSION_KINDS = ("tree", "ekf", "parameters", "python")
SUFFIXES = {"tree": (".xml",), "ekf": (".yaml", ".yml"), "parameters": (".yaml", ".yml"),
            "python": (".py",)}
VISIBILITIES = ("visible", "hidden", "after_due_date", "after_published")  # Gradescope's
MAX_SUBMISSION_BYTES = 256 * 1024  # a tree or a parameter file is a few KB
MAX_VARIANTS = 32
MAX_CHECKS = 16
MAX_OUTPUT_CHARS = 4000  # of a function's stdout/stderr kept in a message
DEFAULT_TIMEOUT_S = 10.0
DEFAULT_MEMORY_MB = 768
SENSOR_KEYS = ("odom", "imu", "pose", "twist")  # robot_localization's sensor parameters


class ExerciseError(ValueError):
    """An exercise file that is wrong (names the file, line and field)."""


class SubmissionError(ValueError):
    """A submission that cannot be graded as handed in (the student's message)."""


# --- the exercise file ------------------------------------------------------------------------


def _text(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise expected("a non-empty text", value)
    return value


def _rel_path(value: Any, info: Any) -> Path:
    if not isinstance(value, str) or not value:
        raise expected("a file path", value)
    return ((info.context or {}).get("base", Path(".")) / value).resolve()


def _finite(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise expected("a finite number", value)
    return float(value)


def _points(value: Any) -> float:
    value = _finite(value)
    if not 0.0 < value <= 1000.0:
        raise expected("points in (0, 1000]", value)
    return value


def _metric_path(value: Any) -> str:
    if not isinstance(value, str) or not all(p.isidentifier() for p in value.split(".")):
        raise expected("a dotted metric name (e.g. estimates.amcl.ate_rmse_m)", value)
    return value


def _ratio(value: Any) -> tuple[str, str]:
    if not isinstance(value, list) or len(value) != 2:
        raise expected("[numerator metric, denominator metric]", value)
    return _metric_path(value[0]), _metric_path(value[1])


def _pose(value: Any) -> tuple[float, float, float]:
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) and abs(v) < 1e5 for v in value)):
        raise expected("[x, y, yaw_degrees] (three finite numbers)", value)
    return float(value[0]), float(value[1]), float(value[2])


def _seed(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**32:
        raise expected("a seed (an integer in [0, 2^32))", value)
    return value


def _choice(options: tuple[str, ...]):
    def parse(value: Any) -> str:
        if value not in options:
            raise expected("one of " + ", ".join(options), value)
        return value
    return parse


def _names(value: Any) -> list[str]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise expected("a non-empty list of names", value)
    return list(value)


def _duration(value: Any) -> float:
    value = _finite(value)
    if not 0.0 < value <= 3600.0:
        raise expected("simulated seconds in (0, 3600]", value)
    return value


def _limit(lo: float, hi: float):
    def parse(value: Any) -> float:
        value = _finite(value)
        if not lo <= value <= hi:
            raise expected(f"a number in [{lo:g}, {hi:g}]", value)
        return value
    return parse


class SubmissionSpec(FileModel):
    """What the student hands in."""

    kind: Annotated[str, check(_choice(SUBMISSION_KINDS))]
    file: Annotated[str, check(_text)]
    nodes: Annotated[list[str], check(_names)] | None = None  # parameters: nodes it may set
    topics: Annotated[list[str], check(_names)] | None = None  # ekf: topics it may fuse
    function: Annotated[str, check(_text)] | None = None  # python
    timeout_s: Annotated[float, check(_limit(0.1, 120.0))] = DEFAULT_TIMEOUT_S
    memory_mb: Annotated[float, check(_limit(64.0, 8192.0))] = DEFAULT_MEMORY_MB


class Check(FileModel):
    """One metric and its threshold: ``max`` (≤), ``min`` (≥) or ``equals``."""

    name: Annotated[str, check(_text)]
    metric: Annotated[str, check(_metric_path)] | None = None
    ratio: Annotated[tuple[str, str], check(_ratio)] | None = None
    max: Annotated[float, check(_finite)] | None = None
    min: Annotated[float, check(_finite)] | None = None
    equals: Any = None
    points: Annotated[float, check(_points)] = 1.0
    hint: str | None = None  # what to look at when it fails

    def threshold_text(self) -> str:
        if self.max is not None and self.min is not None:
            return f"in [{self.min:g}, {self.max:g}]"
        if self.max is not None:
            return f"≤ {self.max:g}"
        if self.min is not None:
            return f"≥ {self.min:g}"
        return f"= {self.equals!r}"


class Variant(FileModel):
    """One run of the exercise: a seed, and optionally another start pose or goal."""

    name: Annotated[str, check(_text)]
    seed: Annotated[int, check(_seed)]
    start: Annotated[tuple[float, float, float], check(_pose)] | None = None  # yaw in degrees
    goal: Annotated[tuple[float, float, float], check(_pose)] | None = None
    visibility: Annotated[str, check(_choice(VISIBILITIES))] = "visible"

    @property
    def public(self) -> bool:
        return self.visibility == "visible"


class ExerciseFile(FileModel):
    """The fields of an exercise file."""

    title: Annotated[str, check(_text)]
    lesson: Annotated[Path, check(_rel_path)]
    scenario: Annotated[Path, check(_rel_path)]
    submission: SubmissionSpec
    duration: Annotated[float, check(_duration)] | None = None
    checks: list[Check]
    variants: list[Variant]


@dataclass
class Exercise:
    """A loaded exercise (``path`` its file; the rest as :class:`ExerciseFile`)."""

    path: Path
    title: str
    lesson: Path
    scenario: Path
    submission: SubmissionSpec
    duration: float | None
    checks: list[Check]
    variants: list[Variant]

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def max_score(self) -> float:
        return sum(c.points for c in self.checks) * len(self.variants)

    def selected(self, public_only: bool) -> list[Variant]:
        return [v for v in self.variants if v.public or not public_only]


def load_exercise(path: str | Path) -> Exercise:
    """Read and check an exercise file; :class:`ExerciseError` names file, line and field."""
    path = Path(path)
    if not path.is_file() and (EXERCISES_DIR / f"{path}.yaml").is_file():
        path = EXERCISES_DIR / f"{path}.yaml"  # a bare name: scenarios/exercises/<name>.yaml
    try:
        data = load_yaml_with_lines(path, [], "exercise file")
    except YamlFileError as exc:
        raise ExerciseError(str(exc)) from None
    if not isinstance(data, YamlMap):
        raise ExerciseError(f"{path}:1: an exercise is a mapping of fields")
    try:
        model = validate_document(ExerciseFile, data, context={"base": path.parent})
    except DocumentError as exc:
        p = exc.problem
        got = "" if p.kind == "unknown" else f", got {p.got!r}"[:120]
        what = "unknown field" if p.kind == "unknown" else f"expected {p.expected}{got}"
        raise ExerciseError(f"{path}:{p.line}: field '{p.field}': {what}") from None
    where = lambda key: f"{path}:{data.line_of(key) if key in data else 1}"  # noqa: E731
    for key in ("lesson", "scenario"):
        if not getattr(model, key).is_file():
            raise ExerciseError(f"{where(key)}: field '{key}': no such file {getattr(model, key)}")
    if not model.checks or len(model.checks) > MAX_CHECKS:
        raise ExerciseError(f"{where('checks')}: field 'checks': 1 to {MAX_CHECKS} checks")
    for i, c in enumerate(model.checks):
        if (c.metric is None) == (c.ratio is None):
            raise ExerciseError(f"{where('checks')}: checks[{i}] ({c.name}): give metric or ratio")
        if c.max is None and c.min is None and c.equals is None:
            raise ExerciseError(f"{where('checks')}: checks[{i}] ({c.name}): give max, min or equals")
    if not model.variants or len(model.variants) > MAX_VARIANTS:
        raise ExerciseError(f"{where('variants')}: field 'variants': 1 to {MAX_VARIANTS} variants")
    if not any(v.public for v in model.variants):
        raise ExerciseError(f"{where('variants')}: field 'variants': no visible (public) variant")
    spec = model.submission
    if spec.kind == "python" and not spec.function:
        raise ExerciseError(f"{where('submission')}: field 'submission.function': a python "
                            f"submission names the function to call")
    if spec.kind == "parameters" and not spec.nodes:
        raise ExerciseError(f"{where('submission')}: field 'submission.nodes': a parameters "
                            f"submission names the nodes it may set")
    return Exercise(path=path, title=model.title, lesson=model.lesson, scenario=model.scenario,
                    submission=spec, duration=model.duration, checks=list(model.checks),
                    variants=list(model.variants))


def list_exercises(folder: str | Path = EXERCISES_DIR) -> list[Exercise]:
    """Every exercise in ``folder``, by file name."""
    return [load_exercise(p) for p in sorted(Path(folder).glob("*.yaml"))]


# --- results ----------------------------------------------------------------------------------


@dataclass
class TestResult:
    """One Gradescope test: a check on one variant."""

    name: str
    score: float
    max_score: float
    output: str
    visibility: str
    value: float | None = None  # the metric measured (None: not measured)
    passed: bool = False
    threshold: str = ""


@dataclass
class Grade:
    """A graded submission."""

    exercise: str
    submission: str  # the file name graded (no directories: results are shared with students)
    tests: list[TestResult] = field(default_factory=list)
    messages: list[str] = field(default_factory=list)  # what went wrong, submission-wide

    @property
    def score(self) -> float:
        return round(sum(t.score for t in self.tests), 6)

    @property
    def max_score(self) -> float:
        return round(sum(t.max_score for t in self.tests), 6)

    def gradescope(self) -> dict[str, Any]:
        """Gradescope's autograder ``results.json`` (its documented top-level and test keys)."""
        head = f"{self.exercise}: {self.score:g} / {self.max_score:g}"
        return {"score": self.score, "max_score": self.max_score,
                "output": "\n".join([head] + self.messages),
                "visibility": "visible", "stdout_visibility": "hidden",
                "tests": [{"name": t.name, "score": t.score, "max_score": t.max_score,
                           "status": "passed" if t.passed else "failed",
                           "output": t.output, "visibility": t.visibility}
                          for t in self.tests]}

    def results_json(self) -> str:
        return json.dumps(self.gradescope(), indent=2, sort_keys=True, allow_nan=False) + "\n"

    def junit_xml(self) -> str:
        """JUnit XML: one testsuite, a testcase per test, ``<failure>`` for each failed one."""
        failures = sum(not t.passed for t in self.tests)
        suite = ET.Element("testsuite", name=self.exercise, tests=str(len(self.tests)),
                           failures=str(failures), errors="0")
        for t in self.tests:
            case = ET.SubElement(suite, "testcase", classname=f"{self.exercise}.{self.submission}",
                                 name=t.name)
            if not t.passed:
                ET.SubElement(case, "failure", message=t.output.splitlines()[0] if t.output
                              else "failed").text = t.output
            ET.SubElement(case, "system-out").text = t.output
        root = ET.Element("testsuites")
        root.append(suite)
        ET.indent(root)
        return ET.tostring(root, encoding="unicode") + "\n"

    def summary(self) -> str:
        """What a student reads: each test, passed or by how much it failed."""
        lines = [f"{self.exercise} — {self.submission}: {self.score:g} / {self.max_score:g}"]
        lines += [f"  ! {m}" for m in self.messages]
        for t in self.tests:
            mark = "PASS" if t.passed else "FAIL"
            lines.append(f"  [{mark}] {t.name} ({t.score:g}/{t.max_score:g}): {t.output}")
        return "\n".join(lines) + "\n"

    def write(self, out_dir: str | Path, plot: bool = True) -> list[Path]:
        """``results.json``, ``junit.xml``, ``summary.txt`` and (``plot``) ``checks.png``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files = [out / "results.json", out / "junit.xml", out / "summary.txt"]
        files[0].write_text(self.results_json(), encoding="utf-8")
        files[1].write_text(self.junit_xml(), encoding="utf-8")
        files[2].write_text(self.summary(), encoding="utf-8")
        if plot:
            files.append(write_plot(self, out / "checks.png"))
        return files


def write_plot(grade: Grade, path: Path) -> Path:
    """Each test's measured value against its threshold, green passed, red failed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tests = grade.tests
    fig, ax = plt.subplots(figsize=(8, 0.45 * max(len(tests), 2) + 1.2))
    for i, t in enumerate(tests):
        colour = "#1e7d32" if t.passed else "#c0392b"
        ax.barh(i, 1.0, color=colour, alpha=0.85)
        value = "not measured" if t.value is None else f"{t.value:.4g}"
        ax.text(0.02, i, f"{t.name}: {value} (needs {t.threshold})", va="center",
                color="white", fontsize=8)
    ax.set_yticks([])
    ax.set_xticks([])
    ax.set_xlim(0, 1)
    ax.invert_yaxis()
    ax.set_title(f"{grade.exercise} — {grade.submission}: {grade.score:g} / {grade.max_score:g}",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# --- grading ----------------------------------------------------------------------------------


def _lookup(data: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def measure(check_: Check, metrics: dict[str, Any]) -> Any:
    """The check's value in ``metrics`` (a results dict), None when absent."""
    if check_.metric is not None:
        return _lookup(metrics, check_.metric)
    num, den = (_lookup(metrics, m) for m in check_.ratio)
    if not isinstance(num, (int, float)) or not isinstance(den, (int, float)) or den == 0:
        return None
    return float(num) / float(den)


def judge(check_: Check, value: Any) -> tuple[bool, str]:
    """(passed, the sentence saying by how much)."""
    if value is None:
        return False, f"{check_.name}: not measured (needs {check_.threshold_text()})"
    if check_.equals is not None:
        ok = value == check_.equals
        return ok, f"{check_.name} = {value!r} (needs {check_.equals!r})"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return False, f"{check_.name} = {value!r}: not a number (needs {check_.threshold_text()})"
    v = float(value)
    misses = []
    if check_.max is not None and v > check_.max:
        misses.append(f"{v - check_.max:.4g} over the maximum {check_.max:g}")
    if check_.min is not None and v < check_.min:
        misses.append(f"{check_.min - v:.4g} under the minimum {check_.min:g}")
    text = f"{check_.name} = {v:.4g} (needs {check_.threshold_text()})"
    return not misses, text + ("" if not misses else ": " + "; ".join(misses))


def _score_variant(exercise: Exercise, variant: Variant, metrics: dict[str, Any] | None,
                   failure: str | None) -> list[TestResult]:
    out = []
    for c in exercise.checks:
        name = f"{variant.name}: {c.name}"
        if metrics is None:
            out.append(TestResult(name, 0.0, c.points, f"not run: {failure}", variant.visibility,
                                  threshold=c.threshold_text()))
            continue
        value = measure(c, metrics)
        ok, text = judge(c, value)
        if not ok and c.hint:
            text += f". Hint: {c.hint}"
        shown = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
            and math.isfinite(value) else (float(value) if isinstance(value, bool) else None)
        out.append(TestResult(name, c.points if ok else 0.0, c.points, text, variant.visibility,
                              value=shown, passed=ok, threshold=c.threshold_text()))
    return out


def check_submission(exercise: Exercise, submission: Path) -> None:
    """Refuse a submission that is not the kind of file asked for, too big, or (parameter
    files) sets nodes or fuses topics the exercise does not allow."""
    spec = exercise.submission
    if not submission.is_file():
        raise SubmissionError(f"{submission.name}: no such file")
    if submission.suffix.lower() not in SUFFIXES[spec.kind]:
        raise SubmissionError(f"{submission.name}: expected a {spec.kind} file "
                              f"({', '.join(SUFFIXES[spec.kind])}) named like {spec.file}")
    size = submission.stat().st_size
    if size > MAX_SUBMISSION_BYTES:
        raise SubmissionError(f"{submission.name}: {size} bytes; at most {MAX_SUBMISSION_BYTES}")
    try:
        read_text_file(submission, MAX_SUBMISSION_BYTES, "submission")
    except (YamlFileError, OSError, ValueError) as exc:
        raise SubmissionError(str(exc)) from None
    if spec.kind == "tree":  # as navlab check reads it: XML, node names, ports
        from core.check import check_files

        problems = [f.text.replace(str(submission), submission.name)
                    for report in check_files([str(submission)]) for f in report.findings
                    if f.problem]
        if problems:
            raise SubmissionError(_short("\n".join(problems[:5])))
    if spec.kind in ("ekf", "parameters"):
        from core.io.params import ParamsError, load_params

        try:
            sets = load_params(submission)
        except (ParamsError, YamlFileError, ValueError) as exc:
            raise SubmissionError(str(exc)) from None
        if spec.nodes is not None:
            allowed = {"/" + n.strip("/") for n in spec.nodes}
            extra = sorted(n for n in sets if n not in allowed)
            if extra:
                raise SubmissionError(f"{submission.name}: sets {', '.join(extra)}; this exercise "
                                      f"takes parameters for {', '.join(spec.nodes)} only")
        if spec.topics is not None:
            for node, block in sets.items():
                for name, value in block.values.items():
                    if (name.rstrip("0123456789") in SENSOR_KEYS and name[-1:].isdigit()
                            and value not in spec.topics):
                        line = block.lines.get(name, 0)
                        raise SubmissionError(f"{submission.name}:{line}: {node} {name}: {value!r} "
                                              f"is not a sensor this exercise allows (use "
                                              f"{', '.join(spec.topics)})")


def build_scenario(exercise: Exercise, variant: Variant, submission: Path | None):
    """The exercise's scenario for ``variant`` with ``submission`` put in its place."""
    from core.scenario import load_scenario

    sc = load_scenario(exercise.scenario)
    sc.seed = variant.seed
    if exercise.duration is not None:
        sc.duration = exercise.duration
    if variant.start is not None:
        x, y, yaw = variant.start
        sc.start = (x, y, math.radians(yaw))
        amcl = sc.parameters.get("amcl")
        if amcl is not None and "initial_pose.x" in amcl:  # the robot is told where it starts
            amcl.update({"initial_pose.x": x, "initial_pose.y": y,
                         "initial_pose.yaw": math.radians(yaw)})
    if variant.goal is not None:
        if sc.task is None or sc.task.kind != "goal":
            raise ExerciseError(f"{exercise.path}: variant {variant.name}: a goal needs the "
                                f"scenario's task to be kind: goal")
        x, y, yaw = variant.goal
        sc.task = sc.task.model_copy(update={"pose": (x, y, math.radians(yaw))})
    if submission is not None:
        kind = exercise.submission.kind
        if kind == "tree":
            if sc.task is None or sc.task.kind not in ("goal", "goals", "waypoints", "through_poses"):
                raise ExerciseError(f"{exercise.scenario}: a tree exercise needs a navigation task")
            sc.task = sc.task.model_copy(update={"tree": submission.resolve()})
        elif kind == "ekf":
            sc.ekf = submission.resolve()
        elif kind == "parameters":
            sc.parameter_files = list(sc.parameter_files) + [submission.resolve()]
    return sc


def run_variant(exercise: Exercise, variant: Variant, submission: Path | None) -> dict[str, Any]:
    """Run one variant headless (core.run_scenario) and return its metrics (results.json's
    layout; for a python exercise the sandbox's metrics beside them)."""
    from core.session import Session

    session = Session(build_scenario(exercise, variant, submission))
    results = session.run_scenario()
    metrics = results.to_dict()
    if exercise.submission.kind == "python" and submission is not None:
        metrics.update(python_metrics(exercise, session, submission, variant))
    return metrics


def grade(exercise: Exercise | str | Path, submission: str | Path, public_only: bool = False,
          label: str | None = None) -> Grade:
    """Grade one submission on the exercise's variants (``public_only``: the visible ones);
    ``label`` names it in the results (default: its file name). Never raises for a bad
    submission: its tests score 0 with the reason."""
    if not isinstance(exercise, Exercise):
        exercise = load_exercise(exercise)
    submission = Path(submission)
    result = Grade(exercise=exercise.name, submission=label or submission.name)
    variants = exercise.selected(public_only)
    try:
        check_submission(exercise, submission)
    except SubmissionError as exc:
        result.messages.append(str(exc))
        for v in variants:
            result.tests += _score_variant(exercise, v, None, str(exc))
        return result
    for v in variants:
        try:
            metrics, failure = run_variant(exercise, v, submission), None
        except ExerciseError:
            raise  # the teacher's file is wrong: not the student's score
        except SubmissionError as exc:
            metrics, failure = None, str(exc)
        except Exception as exc:  # noqa: BLE001 - a submission the session refuses (bad XML...)
            metrics, failure = None, _short(f"{type(exc).__name__}: {exc}" if not
                                            isinstance(exc, ValueError) else str(exc))
        if failure is not None and failure not in result.messages:
            result.messages.append(failure)
        result.tests += _score_variant(exercise, v, metrics, failure)
    return result


def _short(text: str, limit: int = MAX_OUTPUT_CHARS) -> str:
    text = str(text)
    return text if len(text) <= limit else text[:limit] + " …"


# --- python submissions -----------------------------------------------------------------------


def tf_static_transforms(session: Any) -> list[dict[str, Any]]:
    """Every transform the session's TF tree holds now (static and dynamic, one per child),
    as plain data: parent, child, translation [x, y, z], rotation [x, y, z, w]."""
    from core.messages import Time

    buffer = session.tf
    out = []
    for child, parent in sorted(_parents(session).items()):
        t = buffer.lookup_transform(parent, child, Time()).transform
        out.append({"parent": parent, "child": child,
                    "translation": [t.translation.x, t.translation.y, t.translation.z],
                    "rotation": [t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]})
    return out


def _parents(session: Any) -> dict[str, str]:
    """child frame -> parent frame, as the session's TF buffer holds them."""
    return {name: info.parent for name, info in session.tf.frames().items()}


def call_in_sandbox(file: Path, function: str, args: list[Any], timeout_s: float,
                    memory_mb: float) -> Any:
    """``function(*args)`` from the student's ``file``, in a fresh Python process under
    ``resource`` limits (address space, CPU seconds, no files written, no child processes)
    and a wall-clock ``timeout_s``. Arguments and result travel as JSON. Raises
    :class:`SubmissionError` with what went wrong (the traceback's last lines)."""
    payload = json.dumps({"file": str(file.resolve()), "function": function, "args": args})
    limits = [str(int(memory_mb * 1024 * 1024)), str(max(1, math.ceil(timeout_s)))]
    with tempfile.TemporaryDirectory(prefix="navlab-grade-") as cwd:
        env = {"PATH": "/usr/bin:/bin", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
               "PYTHONDONTWRITEBYTECODE": "1", "PYTHONHASHSEED": "0"}
        try:
            proc = subprocess.run([sys.executable, "-I", str(SANDBOX), *limits], input=payload,
                                  capture_output=True, text=True, timeout=timeout_s, cwd=cwd,
                                  env=env)
        except subprocess.TimeoutExpired:
            raise SubmissionError(f"{file.name}: {function}() did not return within "
                                  f"{timeout_s:g} s (an endless loop?)") from None
    if proc.returncode != 0:
        tail = "\n".join((proc.stderr or "").strip().splitlines()[-6:])
        if proc.returncode < 0:
            import signal

            if -proc.returncode == signal.SIGXCPU:  # the CPU limit is the same timeout_s
                raise SubmissionError(f"{file.name}: {function}() did not return within "
                                      f"{timeout_s:g} s of CPU time (an endless loop?)")
            sig = signal.Signals(-proc.returncode).name
            tail = tail or f"killed by {sig} (over the {timeout_s:g} s CPU or " \
                           f"{memory_mb:g} MB memory limit?)"
        raise SubmissionError(_short(f"{file.name}: {function}() failed: {tail}"))
    try:
        reply = json.loads(proc.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        raise SubmissionError(f"{file.name}: {function}() gave no answer") from None
    return reply.get("result")


def _yaw_of(q: list[float]) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def python_metrics(exercise: Exercise, session: Any, submission: Path, variant: Variant
                   ) -> dict[str, Any]:
    """The TF exercise's metrics: the student's ``function(transforms, target, source)``
    against the session's own TF lookups, for the laser in base_link and in map. The list
    is shuffled with the variant's seed (so an answer cannot rely on its order)."""
    import numpy as np

    from core.messages import Time

    transforms = tf_static_transforms(session)
    order = np.random.default_rng(variant.seed).permutation(len(transforms))
    transforms = [transforms[i] for i in order]
    spec = exercise.submission
    out: dict[str, Any] = {}
    for target in ("base_link", "map"):
        truth = session.tf.lookup_transform(target, "laser", Time()).transform
        answer = call_in_sandbox(submission, spec.function, [transforms, target, "laser"],
                                 spec.timeout_s, spec.memory_mb)
        if (not isinstance(answer, list) or len(answer) != 4
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in answer)):
            raise SubmissionError(f"{submission.name}: {spec.function}() returned "
                                  f"{_short(repr(answer), 200)}; expected [x, y, z, yaw]")
        t = truth.translation
        out[f"{target}_position_error_m"] = float(math.dist(answer[:3], (t.x, t.y, t.z)))
        dyaw = answer[3] - _yaw_of([truth.rotation.x, truth.rotation.y, truth.rotation.z,
                                    truth.rotation.w])
        out[f"{target}_yaw_error_deg"] = abs(math.degrees(math.atan2(math.sin(dyaw),
                                                                     math.cos(dyaw))))
    return out


def check_public(exercise: str | Path, submission: str | Path, label: str | None = None
                 ) -> tuple[float, float, str]:
    """The page's "Check my solution": grade on the public variants only; (score, max_score,
    the summary a student reads)."""
    result = grade(exercise, submission, public_only=True, label=label)
    return result.score, result.max_score, result.summary()
