"""The lessons of static/lessons: every link, file, scenario, tree and parameter they name
exists, every "Try this" step validates and applies headless, every python block runs; broken
steps are refused with the lesson's file and line, and a refused step changes nothing."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

from core import paths
from core.lessons import (LESSONS_DIR, MAX_LESSON_BYTES, LessonError, apply_to_session,
                          build_session, list_lessons, load_lesson, parse_step)
from core.session import Session

LESSONS = list_lessons()
STEPS = [(lesson, step) for lesson in LESSONS for step in lesson.steps]
PYTHON = [(lesson, block) for lesson in LESSONS for block in lesson.python_blocks]
TOPICS = {  # the seven subjects, each by a word its file name carries
    "tf": "TF and REP 105", "behavior_trees": "behavior trees", "costmaps": "costmaps",
    "odometry": "wheel and lidar odometry", "ekf": "the EKF", "amcl": "AMCL", "slam": "SLAM"}


def _id(item) -> str:
    lesson, part = item
    return f"{lesson.name}:{part.line}"


def test_the_seven_lessons_are_there_with_a_title_and_2_to_4_steps():
    names = [lesson.name for lesson in LESSONS]
    for word in TOPICS:
        assert any(word in n for n in names), f"no lesson on {TOPICS[word]} in {names}"
    for lesson in LESSONS:
        assert lesson.title != lesson.name, f"{lesson.path}: no '# title'"
        assert 2 <= len(lesson.steps) <= 4, f"{lesson.path}: {len(lesson.steps)} Try this steps"
        assert lesson.python_blocks, f"{lesson.path}: no python example"
        assert len(lesson.text.split()) < 1500, f"{lesson.path}: more than ten minutes' reading"


def test_links_point_at_files_that_exist():
    for lesson in LESSONS:
        for target, line in lesson.links():
            if re.match(r"https?://", target):
                assert re.match(r"https?://[\w.-]+\.[a-z]{2,}(/\S*)?$", target), \
                    f"{lesson.path}:{line}: {target}"
                continue
            path = (lesson.path.parent / target.split("#")[0]).resolve()
            assert path.exists(), f"{lesson.path}:{line}: link {target} not found"


def test_every_project_path_named_in_the_text_exists():
    named = 0
    for lesson in LESSONS:
        for path, line in lesson.project_paths():
            assert (paths.ROOT / path).exists(), f"{lesson.path}:{line}: `{path}` not found"
            named += 1
    assert named >= 30  # each lesson points at its code and files


def test_every_parameter_named_in_the_text_is_declared():
    declared: dict[str, set[str]] = {}
    for scenario in ("lab.yaml", "lab_amcl.yaml", "lab_slam.yaml"):
        s = Session(paths.SCENARIOS / scenario)
        for node in s.list_nodes():
            declared.setdefault(node, set()).update(s.list_parameters(node))
    mentions = [(lesson, m) for lesson in LESSONS for m in lesson.parameter_mentions()]
    assert len(mentions) >= 20
    for lesson, (node, name, line) in mentions:
        assert node in declared, f"{lesson.path}:{line}: no node {node}"
        assert name in declared[node], f"{lesson.path}:{line}: {node} has no parameter {name}"


def test_sections_put_a_button_where_each_block_was():
    for lesson in LESSONS:
        sections = lesson.sections()
        assert len(sections) == len(lesson.steps) + 1
        assert [s for _, s in sections[:-1]] == lesson.steps
        text = "\n".join(md for md, _ in sections)
        assert "```try" not in text
        assert text.count("```") % 2 == 0  # other code blocks stay whole


@pytest.mark.parametrize("item", STEPS, ids=_id)
def test_every_try_step_applies_headless(item):
    lesson, step = item
    if step.expect == "refused":
        s = Session(paths.SCENARIOS / (step.scenario or "lab_lms200_ideal.yaml"))
        before = {n: s.dump_parameters(n) for n in step.parameters}
        with pytest.raises(LessonError, match=rf"^static/lessons/{lesson.path.name}:\d+: "):
            apply_to_session(s, step)
        assert {n: s.dump_parameters(n) for n in step.parameters} == before
        return
    if step.scenario is not None:
        s, done = build_session(step)
        assert done[0] == f"restarted on scenarios/{step.scenario}"
        assert s.scenario.source is not None and Path(s.scenario.source).name == step.scenario
    else:
        s = Session(paths.SCENARIOS / "lab_lms200_ideal.yaml")
        done = apply_to_session(s, step)
    assert done, step
    for node, values in step.parameters.items():
        got = s.get_parameters(node, list(values))
        assert got == list(values.values()), (node, got)
    if step.tree is not None:
        assert Path(s.behavior_tree_source).resolve() == step.tree
    if step.goal is not None:
        assert s.get_feedback() is not None or not s.is_task_complete()
    s.run(0.5)  # and the session runs on


@pytest.mark.parametrize("item", PYTHON, ids=_id)
def test_every_python_block_runs(item, monkeypatch):
    lesson, block = item
    monkeypatch.chdir(paths.ROOT)
    code = compile(block.text, f"{lesson.path}:{block.line}", "exec")
    with contextlib.redirect_stdout(io.StringIO()) as out:
        exec(code, {"__name__": "__lesson__"})  # our own file, in the tests only
    assert out.getvalue().strip(), f"{lesson.path}:{block.line} printed nothing"


# --- broken lessons ---------------------------------------------------------------------------

def _lesson(tmp_path: Path, block: str, before: str = "# A lesson\n\nSome text.\n\n") -> Path:
    path = tmp_path / "broken.md"
    path.write_text(f"{before}```try\n{block}\n```\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("block, line, message", [
    ("title: x\ngoals: [1, 2, 0]", 7, r"unknown key 'goals'.*did you mean 'goal'"),
    ("tree: trees/no_such_tree.xml", 6, r"tree file 'trees/no_such_tree.xml' not found"),
    ("tree: ../pyproject.toml", 6, r"must be the path of an .xml file under trees/"),
    ("tree: trees/../tests/x.xml", 6, r"not under trees/"),
    ("scenario: lab_nowhere", 6, r"no scenario 'lab_nowhere.yaml'"),
    ("scenario: ../maps/lab", 6, r"scenario must be the name of a file in scenarios/"),
    ("goal: [1.0, two, 0]", 6, r"goal must be \[x, y, yaw\]"),
    ("set: {amcl: 5}", 6, r"set: amcl must map parameter names to values"),
    ("title: only a title", 5, r"needs one of scenario, tree, set, goal"),
    ("scenario: lab\nexpect: maybe", 7, r"expect must be one of applied, refused"),
    ("set: {amcl: [1, 2", 7, r"not valid YAML"),
    ("- just\n- a list", 5, r"must be a mapping"),
])
def test_a_broken_try_block_names_the_lesson_file_and_line(tmp_path, block, line, message):
    path = _lesson(tmp_path, block)
    with pytest.raises(LessonError, match=message) as info:
        load_lesson(path)
    assert str(info.value).startswith(f"{path}:{line}:"), str(info.value)


def test_an_unknown_parameter_is_refused_with_its_line_and_the_closest_name(tmp_path):
    path = _lesson(tmp_path,
                   "set:\n  controller_server:\n    FollowPath.desired_linear_velocity: 0.3")
    step = load_lesson(path).steps[0]
    s = Session(paths.SCENARIOS / "lab_lms200_ideal.yaml")
    with pytest.raises(LessonError, match="did you mean 'FollowPath.desired_linear_vel'") as info:
        apply_to_session(s, step)
    assert str(info.value).startswith(f"{path}:8: node /controller_server has no parameter")
    with pytest.raises(LessonError, match=rf"^{re.escape(str(path))}:7: this scenario has no "
                                          r"node /amcl"):
        apply_to_session(s, load_lesson(_lesson(tmp_path, "set:\n  amcl: {alpha1: 0.3}"))
                         .steps[0])


def test_a_refused_step_gives_back_the_parameters_it_had_set(tmp_path):
    path = _lesson(tmp_path, "set:\n  planner_server: {GridBased.tolerance: 0.25}\n"
                             "  controller_server: {FollowPath.desired_linear_vel: 5.0}")
    step = load_lesson(path).steps[0]
    s = Session(paths.SCENARIOS / "lab_lms200_ideal.yaml")
    old = s.get_parameters("/planner_server", ["GridBased.tolerance"])
    with pytest.raises(LessonError, match=rf"^{re.escape(str(path))}:8: /controller_server "
                                          r"refused the parameters"):
        apply_to_session(s, step)
    assert s.get_parameters("/planner_server", ["GridBased.tolerance"]) == old != [0.25]


def test_a_step_lands_on_its_lesson_lines(tmp_path):
    path = _lesson(tmp_path, "title: Go\nscenario: lab_amcl\nset:\n  amcl:\n    alpha1: 0.3\n"
                             "goal: [8.0, 1.0, 90]")
    step = parse_step(path.read_text().split("```try\n")[1].split("```")[0], "x.md", 5)
    assert (step.where(), step.where("scenario"), step.where("/amcl"),
            step.where("/amcl alpha1"), step.where("goal")) == (
        "x.md:5", "x.md:7", "x.md:9", "x.md:10", "x.md:11")
    assert step.goal == pytest.approx((8.0, 1.0, 1.5707963))
    assert step.summary() == "scenario lab_amcl.yaml; /amcl: alpha1=0.3; goal (8, 1, 90°)"


def test_lessons_are_bounded(tmp_path):
    big = tmp_path / "big.md"
    big.write_text("# Big\n" + "x" * MAX_LESSON_BYTES, encoding="utf-8")
    with pytest.raises(LessonError, match="larger than"):
        load_lesson(big)
    unclosed = tmp_path / "unclosed.md"
    unclosed.write_text("# U\n\n```python\nprint(1)\n", encoding="utf-8")
    with pytest.raises(LessonError, match=r"unclosed.md:3: code block opened here is never "
                                          r"closed"):
        load_lesson(unclosed)
    many = tmp_path / "many.md"
    many.write_text("# M\n" + "```try\nscenario: lab\n```\n" * 17, encoding="utf-8")
    with pytest.raises(LessonError, match=r"many.md:\d+: more than 16"):
        load_lesson(many)


def test_the_images_are_drawn_by_make_images_from_navlab_itself(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_images", LESSONS_DIR / "make_images.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    drawn = module.main(tmp_path)
    linked = {Path(t).name for lesson in LESSONS for t, _ in lesson.links() if t.startswith("img/")}
    assert linked == {p.name for p in drawn}  # every image linked, every linked one drawn
    for path in drawn:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
        assert (LESSONS_DIR / "img" / path.name).is_file()  # and committed


def test_the_lessons_folder_is_static_lessons():
    assert LESSONS_DIR == paths.ROOT / "static" / "lessons"
    assert [lesson.path for lesson in LESSONS] == sorted(LESSONS_DIR.glob("*.md"))


def test_the_page_gives_each_image_a_markdown_element_of_its_own():
    from app.lessons_panel import markdown_chunks, plan_html, result_html

    text = ("Intro (see this).\n\n![A plot](img/x.png)\nMore (text) here.\n"
            "```\n![not](img/y.png)\n```")
    assert markdown_chunks(text) == ["Intro (see this).\n", "![A plot](img/x.png)",
                                     "More (text) here.\n```\n![not](img/y.png)\n```"]
    assert "&lt;b&gt;" in result_html("<b>", ok=False)  # messages are escaped, never markup
    assert "refused, as this step shows" in result_html("x", ok=False, expected_refusal=True)
    step = LESSONS[0].steps[-1]
    assert "scenario lab_amcl.yaml; goal (8, 1, 0°)" in plan_html(step)
