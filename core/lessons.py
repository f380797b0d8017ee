"""Lessons: the Markdown texts in ``static/lessons/`` and their one-click "Try this" steps.

A lesson is a Markdown file (at most :data:`MAX_LESSON_BYTES`). Its first ``# heading`` is its
title. A fenced block whose info string is ``try`` is a step the page runs with one click. The
block is YAML (read by :mod:`core.io.yaml_files`, never evaluated) with these keys, all
optional but at least one of scenario / tree / set / goal:

```
title: Watch AMCL converge          # the button's label
scenario: lab_amcl                  # restart on scenarios/lab_amcl.yaml (time 0)
tree: trees/teach_fallback.xml      # load this behavior tree (a file under trees/)
set:                                # parameters, node by node, one atomic set per node
  amcl: {max_particles: 500}
goal: [8.0, 1.0, 0]                 # NavigateToPose to x, y (m) and yaw (degrees, as scenarios)
expect: refused                     # a step that shows a refusal (default: applied)
```

A step is applied in that order: the scenario (a new Session), then the parameters, then the
tree, then the goal. Applied to a running Session (no scenario), a step is a transaction as far
as the public API allows: parameter names are checked before anything changes, and if a later
part is refused the parameters already set get their old values back.

``python`` blocks are examples to read; the tests run them headless.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from core import paths
from core.io.yaml_files import YamlFileError, YamlList, YamlMap, parse_yaml, read_text_file

LESSONS_DIR = paths.STATIC / "lessons"
MAX_LESSON_BYTES = 256 * 1024  # a lesson is read in ten minutes: about 10 KB
MAX_LESSONS = 64
MAX_STEPS = 16  # "Try this" blocks in one lesson
MAX_SET_VALUES = 64  # parameter values in one step

TRY_KEYS = ("title", "scenario", "tree", "set", "goal", "expect")
EXPECTS = ("applied", "refused")
_FENCE = re.compile(r"^(```+|~~~+)\s*([\w+-]*)\s*$")
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_CODE = re.compile(r"`([^`\n]+)`")
_PROJECT_PATH = re.compile(r"^(?:core|app|trees|scenarios|maps|urdf|static|bench|tests)/[\w./-]+$")
_PARAM_MENTION = re.compile(r"^(/[A-Za-z_][\w/]*) ([A-Za-z_][\w.]*)$")


class LessonError(ValueError):
    """A lesson that cannot be read, or a step that cannot be applied; the message names the
    lesson file and line."""


@dataclass(frozen=True)
class CodeBlock:
    """A fenced block: its info string (``python``, ``try``, ...), text and first line."""

    language: str
    text: str
    line: int  # the line of the opening fence (1-based)


@dataclass(frozen=True)
class TryStep:
    """One "Try this" step, validated against the project's files (not yet against a Session).

    ``parameters`` maps a fully qualified node name ("/amcl") to its values; ``lines`` gives the
    lesson line of each part ("scenario", "tree", "goal", "/amcl", "/amcl max_particles")."""

    lesson: str  # the lesson's file, relative to the project (for messages)
    line: int  # the opening fence's line
    title: str
    scenario: str | None = None  # a file name in scenarios/
    tree: Path | None = None
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    goal: tuple[float, float, float] | None = None  # x, y (m), yaw (rad)
    expect: str = "applied"  # "refused": the step is there to show its error message
    lines: dict[str, int] = field(default_factory=dict)

    def where(self, part: str = "") -> str:
        """``lesson:line`` of ``part`` (or of the block)."""
        return f"{self.lesson}:{self.lines.get(part, self.line)}"

    def summary(self) -> str:
        """What the step does, in one line."""
        parts = []
        if self.scenario:
            parts.append(f"scenario {self.scenario}")
        for node, values in self.parameters.items():
            parts.append(f"{node}: " + ", ".join(f"{k}={_short(v)}" for k, v in values.items()))
        if self.tree is not None:
            parts.append(f"tree {_relative(self.tree)}")
        if self.goal is not None:
            x, y, yaw = self.goal
            parts.append(f"goal ({x:g}, {y:g}, {math.degrees(yaw):.0f}°)")
        return "; ".join(parts)


@dataclass(frozen=True)
class Lesson:
    """A lesson file, parsed: title, text, its fenced blocks and its steps."""

    path: Path
    title: str
    text: str
    blocks: list[CodeBlock]
    steps: list[TryStep]

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def python_blocks(self) -> list[CodeBlock]:
        return [b for b in self.blocks if b.language == "python"]

    def links(self) -> list[tuple[str, int]]:
        """(target, line) of every Markdown link and image outside code blocks."""
        return [(m.group(1), n) for n, line in _prose_lines(self.text)
                for m in _LINK.finditer(line)]

    def project_paths(self) -> list[tuple[str, int]]:
        """(path, line) of every inline-code path into the project (`core/tf/buffer.py`)."""
        return [(m.group(1), n) for n, line in _prose_lines(self.text)
                for m in _CODE.finditer(line) if _PROJECT_PATH.match(m.group(1))]

    def parameter_mentions(self) -> list[tuple[str, str, int]]:
        """(node, parameter, line) of each inline-code mention written as ``ros2 param get``
        takes them: `/amcl max_particles`."""
        out = []
        for n, line in _prose_lines(self.text):
            for m in _CODE.finditer(line):
                p = _PARAM_MENTION.match(m.group(1))
                if p:
                    out.append((p.group(1), p.group(2), n))
        return out

    def sections(self) -> list[tuple[str, TryStep | None]]:
        """The text cut at each "Try this" block: (markdown before it, the step); the last
        piece has no step. The page puts a button where each block was."""
        lines = self.text.splitlines()
        out: list[tuple[str, TryStep | None]] = []
        start = 0
        for step in self.steps:
            fence = step.line - 1
            end = fence + 1
            while end < len(lines) and not _FENCE.match(lines[end]):
                end += 1
            out.append(("\n".join(lines[start:fence]), step))
            start = end + 1
        out.append(("\n".join(lines[start:]), None))
        return out


def _relative(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(paths.ROOT))
    except ValueError:
        return str(path)


def _short(value: Any) -> str:
    text = str(value).replace("True", "true").replace("False", "false")
    return text if len(text) <= 40 else text[:37] + "..."


def _prose_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line) of the lines outside fenced blocks."""
    out, fence = [], None
    for n, line in enumerate(text.splitlines(), 1):
        m = _FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)[0] * 3
            continue
        if fence is not None:
            if line.strip().startswith(fence) and m and not m.group(2):
                fence = None
            continue
        out.append((n, line))
    return out


def _blocks(text: str, where: str) -> list[CodeBlock]:
    blocks, lines = [], text.splitlines()
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start, body = i, []
        i += 1
        while i < len(lines) and not (_FENCE.match(lines[i]) and not _FENCE.match(lines[i]).group(2)
                                      and lines[i].strip()[0] == m.group(1)[0]):
            body.append(lines[i])
            i += 1
        if i >= len(lines):
            raise LessonError(f"{where}:{start + 1}: code block opened here is never closed")
        blocks.append(CodeBlock(m.group(2).lower(), "\n".join(body), start + 1))
        i += 1
    return blocks


def load_lesson(path: str | Path) -> Lesson:
    """Read and parse one lesson; raises LessonError (file:line) for a bad file or step."""
    path = Path(path)
    where = _relative(path)
    try:
        text = read_text_file(path, MAX_LESSON_BYTES, "lesson")
    except YamlFileError as exc:
        raise LessonError(str(exc)) from None
    blocks = _blocks(text, where)
    tries = [b for b in blocks if b.language == "try"]
    if len(tries) > MAX_STEPS:
        raise LessonError(f"{where}:{tries[MAX_STEPS].line}: more than {MAX_STEPS} "
                          f"\"Try this\" blocks in one lesson")
    steps = [parse_step(b.text, where, b.line) for b in tries]
    title = next((line[2:].strip() for _, line in _prose_lines(text) if line.startswith("# ")),
                 path.stem)
    return Lesson(path, title, text, blocks, steps)


def list_lessons(folder: str | Path = LESSONS_DIR) -> list[Lesson]:
    """Every ``*.md`` lesson in ``folder``, sorted by file name (which starts with its order)."""
    files = sorted(Path(folder).glob("*.md"))
    if len(files) > MAX_LESSONS:
        raise LessonError(f"{folder}: more than {MAX_LESSONS} lessons")
    return [load_lesson(f) for f in files]


# --- "Try this" blocks ------------------------------------------------------------------------

def parse_step(text: str, lesson: str, fence_line: int) -> TryStep:
    """Parse and check one ``try`` block whose opening fence is on ``fence_line`` of
    ``lesson``. Every error names the lesson file and the line of the faulty key."""
    head = f"{lesson}:{fence_line}"
    try:  # padded so the YAML's lines are the lesson's lines
        data = parse_yaml("\n" * fence_line + text, lesson)
    except YamlFileError as exc:
        raise LessonError(f"{exc} (in the \"Try this\" block of line {fence_line})") from None
    if not isinstance(data, YamlMap):
        raise LessonError(f"{head}: a \"Try this\" block must be a mapping with some of "
                          f"{', '.join(TRY_KEYS)}")

    def at(key: Any) -> str:
        return f"{lesson}:{data.line_of(key)}"

    for key in data:
        if key not in TRY_KEYS:
            close = difflib.get_close_matches(str(key), TRY_KEYS, 1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise LessonError(f"{at(key)}: unknown key {key!r} in a \"Try this\" block{hint}; "
                              f"known keys: {', '.join(TRY_KEYS)}")
    if not any(k in data for k in ("scenario", "tree", "set", "goal")):
        raise LessonError(f"{head}: a \"Try this\" block needs one of scenario, tree, set, goal")
    lines = {str(k): data.line_of(k) for k in data}
    expect = data.get("expect", "applied")
    if expect not in EXPECTS:
        raise LessonError(f"{at('expect')}: expect must be one of {', '.join(EXPECTS)}, "
                          f"got {expect!r}")
    title = data.get("title", "Try this")
    if not isinstance(title, str) or not title.strip() or len(title) > 80:
        raise LessonError(f"{at('title')}: title must be a text of 1 to 80 characters")
    return TryStep(lesson, fence_line, title.strip(),
                   scenario=_scenario(data, at) if "scenario" in data else None,
                   tree=_tree(data, at) if "tree" in data else None,
                   parameters=_parameters(data, at, lesson, lines) if "set" in data else {},
                   goal=_goal(data, at) if "goal" in data else None,
                   expect=expect, lines=lines)


def _scenario(data: YamlMap, at) -> str:
    value = data["scenario"]
    if not isinstance(value, str) or not re.fullmatch(r"[\w-]+(\.yaml)?", value):
        raise LessonError(f"{at('scenario')}: scenario must be the name of a file in "
                          f"scenarios/ (lab_amcl or lab_amcl.yaml), got {value!r}")
    name = value if value.endswith(".yaml") else value + ".yaml"
    if not (paths.SCENARIOS / name).is_file():
        known = sorted(p.stem for p in paths.SCENARIOS.glob("*.yaml"))
        raise LessonError(f"{at('scenario')}: no scenario {name!r} in scenarios/; one of "
                          f"{', '.join(known)}")
    return name


def _tree(data: YamlMap, at) -> Path:
    value = data["tree"]
    if not isinstance(value, str) or not value.endswith(".xml"):
        raise LessonError(f"{at('tree')}: tree must be the path of an .xml file under trees/, "
                          f"got {value!r}")
    path = (paths.ROOT / value).resolve()
    if not path.is_relative_to(paths.TREES.resolve()):
        raise LessonError(f"{at('tree')}: tree {value!r} is not under trees/")
    if not path.is_file():
        raise LessonError(f"{at('tree')}: tree file {value!r} not found")
    return path


def _plain(value: Any) -> Any:
    if isinstance(value, (YamlList, list)):
        return [_plain(v) for v in value]
    return value


def _parameters(data: YamlMap, at, lesson: str, lines: dict[str, int]) -> dict[str, dict]:
    block = data["set"]
    if not isinstance(block, YamlMap) or not block:
        raise LessonError(f"{at('set')}: set must map node names to their parameters, e.g. "
                          f"set: {{amcl: {{max_particles: 500}}}}")
    out: dict[str, dict[str, Any]] = {}
    count = 0
    for node, values in block.items():
        if not isinstance(node, str) or not re.fullmatch(r"/?[A-Za-z_][\w/]*", node):
            raise LessonError(f"{lesson}:{block.line_of(node)}: {node!r} is not a node name")
        name = node if node.startswith("/") else "/" + node
        lines[name] = block.line_of(node)
        if not isinstance(values, YamlMap) or not values:
            raise LessonError(f"{lesson}:{block.line_of(node)}: set: {node} must map parameter "
                              f"names to values")
        for key, value in values.items():
            if not isinstance(key, str):
                raise LessonError(f"{lesson}:{values.line_of(key)}: parameter name {key!r} is "
                                  f"not a text")
            if isinstance(value, YamlMap) or value is None:
                raise LessonError(f"{lesson}:{values.line_of(key)}: {name} {key}: a parameter "
                                  f"value is a bool, number, text or list, got {value!r}")
            lines[f"{name} {key}"] = values.line_of(key)
            count += 1
        if count > MAX_SET_VALUES:
            raise LessonError(f"{lesson}:{block.line_of(node)}: more than {MAX_SET_VALUES} "
                              f"parameter values in one step")
        out[name] = {k: _plain(v) for k, v in values.items()}
    return out


def _goal(data: YamlMap, at) -> tuple[float, float, float]:
    value = data["goal"]
    ok = (isinstance(value, list) and len(value) == 3
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                  for v in value))
    if not ok:
        raise LessonError(f"{at('goal')}: goal must be [x, y, yaw] (metres, metres, degrees), "
                          f"got {value!r}")
    return float(value[0]), float(value[1]), math.radians(float(value[2]))


# --- applying a step --------------------------------------------------------------------------

def scenario_path(step: TryStep) -> Path:
    """The scenario file a step restarts on (it must have one)."""
    assert step.scenario is not None
    return paths.SCENARIOS / step.scenario


def check_parameters(session: Any, step: TryStep) -> None:
    """Every node and parameter the step sets is declared in ``session`` (else LessonError
    with the lesson line and the closest declared name)."""
    nodes = session.list_nodes()
    for node, values in step.parameters.items():
        if node not in nodes:
            close = difflib.get_close_matches(node, nodes, 1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise LessonError(f"{step.where(node)}: this scenario has no node {node}{hint}")
        declared = session.list_parameters(node)
        for name in values:
            if name not in declared:
                close = difflib.get_close_matches(name, declared, 1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise LessonError(f"{step.where(f'{node} {name}')}: node {node} has no "
                                  f"parameter {name!r}{hint}")


def apply_to_session(session: Any, step: TryStep) -> list[str]:
    """Apply the step's parameters, tree and goal to a running ``session`` (its scenario
    part is the caller's: see :func:`build_session`). Returns what was done, one line each.

    Raises LessonError naming the lesson line; the parameters set before a refusal get their
    old values back, so the session keeps its last good state (a goal refused at the end
    leaves the new tree and parameters in place: they were accepted)."""
    check_parameters(session, step)
    done: list[str] = []
    restore: list[tuple[str, dict[str, Any]]] = []

    def roll_back() -> None:
        for node, old in reversed(restore):
            session.set_parameters_atomically(node, old)

    for node, values in step.parameters.items():
        old = dict(zip(values, session.get_parameters(node, list(values))))
        result = session.set_parameters_atomically(node, values)
        if not result.successful:
            roll_back()
            raise LessonError(f"{step.where(node)}: {node} refused the parameters: "
                              f"{result.reason}")
        restore.append((node, old))
        done.append(f"set {node}: " + ", ".join(f"{k} = {_short(v)}" for k, v in values.items()))
    if step.tree is not None:
        try:
            session.load_tree_file(step.tree)
        except Exception as exc:  # BTError, CommandError: the running tree stays
            roll_back()
            raise LessonError(f"{step.where('tree')}: tree {_relative(step.tree)} refused: "
                              f"{exc}") from None
        done.append(f"loaded {_relative(step.tree)}")
    if step.goal is not None:
        try:
            session.go_to_pose(*step.goal)
        except Exception as exc:
            raise LessonError(f"{step.where('goal')}: goal refused: {exc}") from None
        x, y, yaw = step.goal
        done.append(f"goal sent: ({x:g}, {y:g}, {math.degrees(yaw):.0f}°)")
    return done


def build_session(step: TryStep) -> tuple[Any, list[str]]:
    """A new Session on the step's scenario with the rest of the step applied, and what was
    done. Raises LessonError (lesson line) for a scenario that does not load."""
    from core.session import Session  # core.session imports much; lessons load without it

    try:
        session = Session(scenario_path(step))
    except Exception as exc:
        raise LessonError(f"{step.where('scenario')}: scenario {step.scenario} did not load: "
                          f"{exc}") from None
    return session, [f"restarted on scenarios/{step.scenario}"] + apply_to_session(session, step)
