"""core/grading and ``navlab grade``: Gradescope's results.json format, JUnit XML, the same
results run to run and in parallel processes, and bad submissions (broken XML, a raising,
hanging or memory-hungry function, the wrong file, nodes or sensors the exercise does not
allow) scored 0 with a clear message, never a crashed grader."""

from __future__ import annotations

import json
import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from app.cli import main
from core import paths
from core.grading import (EXERCISES_DIR, ExerciseError, Grade, check_public, grade,
                          load_exercise)

SOLUTIONS = paths.ROOT / "tests" / "exercise_solutions"
TF = EXERCISES_DIR / "01_tf_laser_pose.yaml"
TREE = EXERCISES_DIR / "02_blocked_corridor_recovery.yaml"
SPRINT = EXERCISES_DIR / "03_corridor_sprint.yaml"
EKF = EXERCISES_DIR / "04_ekf_slip.yaml"
AMCL = EXERCISES_DIR / "05_amcl_kidnap.yaml"

# Gradescope's autograder results format (gradescope-autograders.readthedocs.io, "Autograder
# Specifications", results.json): the keys it documents and their types.
TOP_KEYS = {"score": (int, float), "max_score": (int, float), "execution_time": (int, float),
            "output": str, "output_format": str, "test_output_format": str,
            "test_name_format": str, "visibility": str, "stdout_visibility": str,
            "extra_data": dict, "tests": list, "leaderboard": list}
TEST_KEYS = {"score": (int, float), "max_score": (int, float), "status": str, "name": str,
             "name_format": str, "number": str, "output": str, "output_format": str,
             "tags": list, "visibility": str, "extra_data": dict}
VISIBILITY = {"hidden", "after_due_date", "after_published", "visible"}
STATUS = {"passed", "failed"}


def gradescope_problems(doc: dict) -> list[str]:
    """What in ``doc`` does not fit Gradescope's results.json (empty: it fits)."""
    out = []
    if not isinstance(doc, dict):
        return ["not an object"]
    if "score" not in doc and not all("score" in t for t in doc.get("tests", [])):
        out.append("no score, and not every test has one")
    for key, value in doc.items():
        if key not in TOP_KEYS:
            out.append(f"unknown key {key}")
        elif isinstance(value, bool) or not isinstance(value, TOP_KEYS[key]):
            out.append(f"{key}: {type(value).__name__}")
    for key in ("visibility", "stdout_visibility"):
        if key in doc and doc[key] not in VISIBILITY:
            out.append(f"{key}: {doc[key]!r}")
    for i, test in enumerate(doc.get("tests", [])):
        for key, value in test.items():
            if key not in TEST_KEYS:
                out.append(f"tests[{i}]: unknown key {key}")
            elif isinstance(value, bool) or not isinstance(value, TEST_KEYS[key]):
                out.append(f"tests[{i}].{key}: {type(value).__name__}")
        if test.get("visibility", "visible") not in VISIBILITY:
            out.append(f"tests[{i}].visibility: {test['visibility']!r}")
        if test.get("status", "passed") not in STATUS:
            out.append(f"tests[{i}].status: {test['status']!r}")
        if "score" in test and "max_score" in test and not 0 <= test["score"] <= test["max_score"]:
            out.append(f"tests[{i}]: score outside [0, max_score]")
    if "tests" in doc and "score" in doc:
        total = sum(t.get("score", 0) for t in doc["tests"])
        if not math.isclose(total, doc["score"]):
            out.append(f"score {doc['score']} is not the tests' sum {total}")
    return out


def test_the_schema_check_itself_refuses_what_gradescope_would():
    assert gradescope_problems({"score": 1, "tests": [{"score": 1, "max_score": 1}]}) == []
    assert gradescope_problems({"score": "1"})
    assert gradescope_problems({"score": 1, "tests": [{"score": 2, "max_score": 1}]})
    assert gradescope_problems({"score": 1, "tests": [{"score": 1, "visibility": "secret"}]})
    assert gradescope_problems({"score": 1, "grade": 1})
    assert gradescope_problems({"score": 3, "tests": [{"score": 1, "max_score": 1}]})


@pytest.fixture(scope="module")
def tf_grades() -> tuple[Grade, Grade]:
    ref = grade(TF, SOLUTIONS / "01_tf_laser_pose" / "reference.py")  # all three variants
    wrong = grade(TF, SOLUTIONS / "01_tf_laser_pose" / "wrong.py", public_only=True)
    return ref, wrong


def test_results_json_fits_gradescope_and_hides_the_hidden_variants(tf_grades):
    ref, wrong = tf_grades
    for g in (ref, wrong):
        doc = json.loads(g.results_json())
        assert gradescope_problems(doc) == [], doc
    doc = json.loads(ref.results_json())
    assert doc["score"] == doc["max_score"] == 18
    visibility = [t["visibility"] for t in doc["tests"]]
    assert visibility.count("visible") == 4 and visibility.count("hidden") == 8
    doc = json.loads(wrong.results_json())
    assert doc["score"] == 3 and doc["max_score"] == 6
    failed = [t for t in doc["tests"] if t["status"] == "failed"]
    assert [t["name"] for t in failed] == ["public start: laser in map (position)",
                                           "public start: laser in map (yaw)"]
    assert "over the maximum 0.001" in failed[0]["output"] and "Hint:" in failed[0]["output"]


def test_junit_xml_has_a_testcase_per_test_and_a_failure_per_failed_one(tf_grades):
    _, wrong = tf_grades
    root = ET.fromstring(wrong.junit_xml())
    suite = root.find("testsuite")
    assert suite.get("tests") == "4" and suite.get("failures") == "2"
    cases = suite.findall("testcase")
    assert len(cases) == 4 and sum(c.find("failure") is not None for c in cases) == 2


def test_grading_is_the_same_run_to_run(tf_grades, tmp_path):
    ref, _ = tf_grades
    again = grade(TF, SOLUTIONS / "01_tf_laser_pose" / "reference.py")
    assert again.results_json() == ref.results_json()
    one = grade(SPRINT, SOLUTIONS / "03_corridor_sprint" / "wrong.yaml", public_only=True)
    two = grade(SPRINT, SOLUTIONS / "03_corridor_sprint" / "wrong.yaml", public_only=True)
    assert one.results_json() == two.results_json() and one.score < one.max_score


def test_navlab_grade_grades_a_folder_in_parallel_processes_as_in_one(tmp_path, capsys):
    folder = tmp_path / "subs"
    folder.mkdir()
    shutil.copy(SOLUTIONS / "03_corridor_sprint" / "reference.yaml", folder / "alice.yaml")
    (folder / "bob").mkdir()  # a folder per student, holding the exercise's file name
    shutil.copy(SOLUTIONS / "03_corridor_sprint" / "wrong.yaml", folder / "bob" / "nav2_sprint.yaml")
    (folder / "notes.txt").write_text("not a submission")
    out = tmp_path / "out"
    assert main(["grade", str(SPRINT), str(folder), "--out", str(out), "--jobs", "2",
                 "--public"]) == 0
    printed = capsys.readouterr().out
    assert "alice: 10 / 10" in printed and "bob: 6 / 10" in printed
    for name in ("alice", "bob"):
        for f in ("results.json", "junit.xml", "summary.txt", "checks.png"):
            assert (out / name / f).stat().st_size > 0, f"{name}/{f}"
    assert (out / "scores.csv").read_text() == "submission,score,max_score\nalice,10,10\nbob,6,10\n"
    alone = grade(SPRINT, folder / "bob" / "nav2_sprint.yaml", public_only=True, label="bob")
    assert (out / "bob" / "results.json").read_text() == alone.results_json()
    assert "time to the goal (s) = " in (out / "bob" / "summary.txt").read_text()


def _python(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "laser_pose.py"
    path.write_text(body)
    return path


@pytest.mark.parametrize("body, message", [
    ("def laser_pose(transforms, target, source):\n    raise ValueError('no idea')\n",
     "ValueError: no idea"),
    ("import sys\nsys.exit(3)\n", "laser_pose() failed"),
    ("def other():\n    pass\n", "defines no function laser_pose()"),
    ("def laser_pose(t, a, b):\n    return 'left'\n", "expected [x, y, z, yaw]"),
    ("def laser_pose(t, a, b:\n", "SyntaxError"),
    ("def laser_pose(t, a, b):\n    x = bytearray(4 * 1024 ** 3)\n", "MemoryError"),
    ("def laser_pose(t, a, b):\n    with open('evil.txt', 'w') as f:\n        f.write('x' * 10)\n"
     "    return [0, 0, 0, 0]\n", "File too large"),
    ("def laser_pose(t, a, b):\n    print('{\"result\": [0.12, 0, 0.3, 0]}')\n    return None\n",
     "expected [x, y, z, yaw]"),
])
def test_a_bad_python_submission_scores_0_with_the_reason(tmp_path, body, message):
    g = grade(TF, _python(tmp_path, body), public_only=True)
    assert g.score == 0 and g.max_score == 6
    assert any(message in m for m in g.messages), g.messages
    assert all(t.output.startswith("not run: ") for t in g.tests)
    assert gradescope_problems(json.loads(g.results_json())) == []


def test_a_hanging_function_is_stopped_at_the_exercise_timeout(tmp_path):
    text = TF.read_text().replace("timeout_s: 10", "timeout_s: 1")
    exercise = tmp_path / "tf_quick.yaml"
    exercise.write_text(text.replace("../../static", str(paths.STATIC)).replace(
        "scenes/tf_lab.yaml", str(EXERCISES_DIR / "scenes" / "tf_lab.yaml")))
    g = grade(exercise, _python(tmp_path, "def laser_pose(t, a, b):\n    while True:\n        pass\n"),
              public_only=True)
    assert g.score == 0
    assert "did not return within 1 s" in g.messages[0]


def test_a_broken_tree_scores_0_with_its_file_and_line(tmp_path):
    tree = tmp_path / "recovery.xml"
    tree.write_text('<root BTCPP_format="4">\n  <BehaviorTree ID="T">\n    <Sequence>\n'
                    '  </BehaviorTree>\n</root>\n')
    g = grade(TREE, tree, public_only=True)
    assert g.score == 0 and len(g.tests) == 3
    assert "recovery.xml:4" in g.messages[0], g.messages
    unknown = tmp_path / "unknown.xml"
    unknown.write_text('<root BTCPP_format="4" main_tree_to_execute="T">\n  <BehaviorTree ID="T">'
                       '\n    <FlyToGoal goal="{goal}"/>\n  </BehaviorTree>\n</root>\n')
    g = grade(TREE, unknown, public_only=True)
    assert g.score == 0 and "FlyToGoal" in g.messages[0], g.messages


def test_the_wrong_file_kind_or_a_file_too_big_is_refused(tmp_path):
    g = grade(TREE, SOLUTIONS / "05_amcl_kidnap" / "reference.yaml", public_only=True)
    assert g.score == 0 and "expected a tree file (.xml)" in g.messages[0]
    big = tmp_path / "big.xml"
    big.write_text("<!--" + "x" * 300_000 + "-->")
    assert "at most 262144" in grade(TREE, big, public_only=True).messages[0]
    assert "no such file" in grade(TREE, tmp_path / "none.xml", public_only=True).messages[0]


def test_a_parameter_file_may_set_only_the_exercise_nodes_and_sensors(tmp_path):
    cheat = tmp_path / "amcl.yaml"
    cheat.write_text("amcl:\n  ros__parameters:\n    recovery_alpha_slow: 0.05\n"
                     "bt_navigator:\n  ros__parameters:\n    default_server_timeout: 50\n")
    g = grade(AMCL, cheat, public_only=True)
    assert g.score == 0 and "sets /bt_navigator" in g.messages[0] and "amcl only" in g.messages[0]
    truth = tmp_path / "ekf.yaml"
    truth.write_text((SOLUTIONS / "04_ekf_slip" / "reference.yaml").read_text().replace(
        "odom1: /laser_odom", "odom1: /ground_truth"))
    g = grade(EKF, truth, public_only=True)
    assert g.score == 0 and "'/ground_truth' is not a sensor this exercise allows" in g.messages[0]
    assert "ekf.yaml:" in g.messages[0]
    broken = tmp_path / "broken.yaml"
    broken.write_text("amcl:\n  ros__parameters:\n    max_particles: [1, 2\n")
    g = grade(AMCL, broken, public_only=True)
    assert g.score == 0 and "broken.yaml:" in g.messages[0]


def test_check_public_grades_the_visible_variant_only():
    score, max_score, summary = check_public(TF, SOLUTIONS / "01_tf_laser_pose" / "reference.py")
    assert (score, max_score) == (6, 6) and "hidden" not in summary


@pytest.mark.parametrize("text, message", [
    ("title: x\n", "field 'lesson'"),
    ("title: x\nlesson: ../../static/lessons/exercises/01_tf_laser_pose.md\nscenario: "
     "../lab.yaml\nsubmission: {kind: map, file: m.yaml}\nchecks: []\nvariants: []\n",
     ":4: field 'submission.kind': expected one of tree, ekf, parameters, python"),
    ("title: x\nlesson: ../../static/lessons/exercises/01_tf_laser_pose.md\nscenario: "
     "../lab.yaml\nsubmission: {kind: tree, file: t.xml}\nchecks:\n  - {name: a, metric: "
     "success, equals: true}\nvariants:\n  - {name: v, seed: 0, visibility: hidden}\n",
     "no visible (public) variant"),
    ("title: x\nlesson: nowhere.md\nscenario: ../lab.yaml\nsubmission: {kind: tree, file: t.xml}"
     "\nchecks:\n  - {name: a, metric: success, equals: true}\nvariants:\n  - {name: v, seed: 0}\n",
     ":2: field 'lesson': no such file"),
    ("title: x\nlesson: ../../static/lessons/exercises/01_tf_laser_pose.md\nscenario: "
     "../lab.yaml\nsubmission: {kind: tree, file: t.xml}\nchecks:\n  - {name: a, metric: "
     "success}\nvariants:\n  - {name: v, seed: 0}\n", "give max, min or equals"),
    ("title: x\nlesson: ../../static/lessons/exercises/01_tf_laser_pose.md\nscenario: "
     "../lab.yaml\nsubmission: {kind: tree, file: t.xml}\nchecks:\n  - {name: a, metric: "
     "success, equals: true}\nvariants:\n  - {name: v, seed: -1}\n", ":8: field 'variants[0].seed'"),
])
def test_a_wrong_exercise_file_names_its_line_and_field(text, message):
    path = EXERCISES_DIR / "_test_bad_exercise.yaml"
    try:
        path.write_text(text)
        with pytest.raises(ExerciseError, match=None) as err:
            load_exercise(path)
    finally:
        path.unlink(missing_ok=True)
    assert message in str(err.value) and "_test_bad_exercise.yaml" in str(err.value)


def test_navlab_grade_bad_input_exits_2(tmp_path, capsys):
    assert main(["grade", "no_such_exercise", str(tmp_path)]) == 2
    assert "no_such_exercise" in capsys.readouterr().err
    assert main(["grade", str(TF), str(tmp_path)]) == 2  # an empty folder
    assert "no submissions" in capsys.readouterr().err


def test_the_session_parameters_are_a_submission_the_grader_takes(tmp_path):
    """Check my solution's "what the session runs now": ros2 param dump of the exercise's
    nodes, which the grader's own checks accept."""
    from app.lessons_panel import session_submission
    from core.grading import check_submission
    from core.session import Session

    session = Session(EXERCISES_DIR / "scenes" / "kidnap.yaml")
    assert session.set_parameters_atomically(
        "amcl", {"recovery_alpha_slow": 0.05, "recovery_alpha_fast": 0.5}).successful
    exercise = load_exercise(AMCL)
    text = session_submission(session, exercise)
    assert "recovery_alpha_fast: 0.5" in text
    (tmp_path / "amcl.yaml").write_text(text)
    check_submission(exercise, tmp_path / "amcl.yaml")  # raises if refused
    assert session_submission(session, load_exercise(TREE)) == session.behavior_tree_xml
    with pytest.raises(ValueError, match="upload your laser_pose.py"):
        session_submission(session, load_exercise(TF))
    with pytest.raises(ValueError, match="runs no slam_toolbox"):
        session_submission(session, load_exercise(EXERCISES_DIR / "06_slam_map_iou.yaml"))
