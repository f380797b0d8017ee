"""``navlab check``: each kind of file, good ones pass, each kind of bad one is caught with its
file and line; the exit status is non-zero on any problem."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from app.cli import main
from core import paths
from core.check import check_file, check_files

ROOT = paths.SCENARIOS.parent


def test_the_shipped_files_pass():
    files = ([*sorted(paths.SCENARIOS.glob("*.yaml")), paths.SCENARIOS / "params" / "nav2_params.yaml",
              paths.SCENARIOS / "params" / "ekf.yaml", paths.MAPS / "lab.yaml",
              paths.MAPS / "lab_world.yaml", paths.URDF / "p3dx.urdf",
              paths.TREES / "navigate_w_replanning_and_recovery.xml",
              paths.TREES / "teach_sequence_vs_reactive.xml"])
    reports = check_files(files)
    kinds = {r.path.name: r.kind for r in reports}
    assert kinds["nav2_params.yaml"] == kinds["ekf.yaml"] == "parameters"
    assert (kinds["lab.yaml"], kinds["lab_world.yaml"], kinds["p3dx.urdf"]) == ("map", "world", "urdf")
    assert kinds["teach_sequence_vs_reactive.xml"] == "tree"
    for report in reports:
        assert report.ok, [f.text for f in report.findings if f.problem]


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


BAD = {
    "tree": ("bad_tree.xml",
             '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
             '  <BehaviorTree ID="Main">\n    <Sequence>\n      <NoSuchNode/>\n'
             '      <Wait wait_duration="soon"/>\n    </Sequence>\n  </BehaviorTree>\n</root>\n',
             [":4:7: [NoSuchNode] unknown node", ":5:13: [Wait] bad value for port"]),
    "urdf": ("bad.urdf",
             '<robot name="x">\n  <link name="a"/>\n  <joint name="j" type="fixed">\n'
             '    <parent link="a"/><child link="b"/>\n  </joint>\n</robot>\n',
             [":4: joint 'j' names child link 'b', which is not defined"]),
    "map": ("bad_map.yaml",
            "image: nowhere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n",
            [":1: field 'image': file"]),
    "world": ("bad_world.yaml",
              "name: w\nstart_pose: {x: 1, y: 1, yaw_deg: 0}\nobjects:\n  - kind: wall\n"
              "    name: w1\n    points: [[0, 0]]\n    thickness: 0.1\n",
              [":6: objects[0] (wall 'w1'): field 'points'"]),
    "parameters": ("bad_params.yaml",
                   "controller_server:\n  ros__parameters:\n    FollowPath:\n"
                   "      desired_linear_vel: 5.0\n      lookahed_dist: 0.6\n"
                   "amcl:\n  ros__parameters:\n    max_particles: -3\n",
                   [":4: /controller_server: parameter 'FollowPath.desired_linear_vel': expected 0 < v <= 1.2",
                    ":5: node '/controller_server' has no parameter 'FollowPath.lookahed_dist' "
                    "(did you mean 'FollowPath.lookahead_dist'?)",
                    ":8: /amcl: parameter 'max_particles': expected an integer >= 0, got -3"]),
    "ekf": ("bad_ekf.yaml",
            "ekf_filter_node:\n  ros__parameters:\n    two_d_mode: true\n    frequency: -30.0\n",
            [":4: node '/ekf_filter_node': parameter 'frequency'"]),
    "scenario": ("bad_scenario.yaml", "name: s\nseed: 0\nlidar: velodyne\n",
                 [":3: field 'lidar': expected one of"]),
    "scenario_task": ("bad_task.yaml", "task:\n  kind: goal\n  pose: [1, 2, 0]\n  tree: broken.xml\n",
                      [":1: field 'task': tree: "]),
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_each_kind_of_bad_file_is_caught_with_its_line(tmp_path, kind):
    name, text, expected = BAD[kind]
    path = _write(tmp_path, name, text)
    if kind == "scenario_task":
        _write(tmp_path, "broken.xml", '<root BTCPP_format="4"><BehaviorTree ID="M">'
                                       '<Wait/></BehaviorTree>\n')
    report = check_file(path)
    assert not report.ok
    texts = [f.text for f in report.findings if f.problem]
    for part in expected:
        assert any(t.startswith(str(path)) and part in t for t in texts), (part, texts)


def test_the_command_prints_every_problem_and_exits_non_zero(tmp_path, capsys):
    name, text, _ = BAD["parameters"]
    bad = _write(tmp_path, name, text + "velocity_smoother:\n  ros__parameters:\n"
                                        "    smoothing_frequency: 20.0\n")
    good = paths.MAPS / "lab.yaml"
    assert main(["check", str(good), str(bad)]) == 1
    out, err = capsys.readouterr()
    assert out.count(str(bad)) == 3
    assert f"{good}: map: ok" in err and f"{bad}: parameters: 3 problems" in err
    # a node navlab does not run is a note, not a problem
    assert f"note: {bad}:11: node '/velocity_smoother' is not one navlab runs" in err
    assert "velocity_smoother" not in out
    assert main(["check", str(good)]) == 0
    assert main(["check", str(tmp_path / "missing.yaml")]) == 2
    assert "no such file" in capsys.readouterr().out


def test_an_unknown_kind_of_file_is_a_problem(tmp_path):
    report = check_file(_write(tmp_path, "notes.txt", "hello\n"))
    assert report.kind == "unknown" and not report.ok
    assert "not a file navlab checks" in report.findings[0].text


def test_a_yaml_syntax_error_names_its_line(tmp_path):
    report = check_file(_write(tmp_path, "broken.yaml", "seed: 0\nlidar: [unclosed\n"))
    assert not report.ok
    assert report.findings[0].text.startswith(f"{tmp_path / 'broken.yaml'}:")


REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "ros_params"


@pytest.mark.skipif(not REFERENCE.is_dir(), reason="needs the team's shared/reference files")
def test_ros_files_load_unmodified_and_strict_lists_what_navlab_does_not_declare():
    files = [REFERENCE / "nav2_params__full__main.yaml", REFERENCE / "robot_localization__params__ukf.yaml",
             REFERENCE / "nav2_params__amcl_section__jazzy.yaml",
             REFERENCE / "slam_toolbox__config__mapper_params_online_async.yaml"]
    for report in check_files(files):
        assert report.kind == "parameters" and report.ok, [f.text for f in report.findings if f.problem]
    nav2 = check_files(files[:1], strict=True)[0]
    assert not nav2.ok  # Nav2's full file names features navlab lacks: each with its line
    assert all(re.match(rf"{re.escape(str(files[0]))}:\d+: ", f.text) for f in nav2.findings
               if f.problem)


def test_a_typo_is_a_problem_an_unsupported_name_a_note(tmp_path):
    path = _write(tmp_path, "p.yaml", "slam_toolbox:\n  ros__parameters:\n    max_laser_rang: 12.0\n"
                  "    a_feature_navlab_lacks: 1\n")
    report = check_file(path)
    problems = [f.text for f in report.findings if f.problem]
    notes = [f.text for f in report.findings if not f.problem]
    assert problems == [f"{path}:3: node '/slam_toolbox' has no parameter 'max_laser_rang' "
                        f"(did you mean 'max_laser_range'?)"]
    assert any(n.startswith(f"{path}:4: node '/slam_toolbox' has no parameter "
                            f"'a_feature_navlab_lacks'") and "ignored" in n for n in notes)


def test_a_yaml_file_of_another_tool_is_not_taken_for_a_scenario(tmp_path):
    report = check_file(_write(tmp_path, "kiss.yaml", "out_dir: results\ndata:\n  deskew: true\n"))
    assert report.kind == "unknown" and not report.ok
    assert "not a file navlab checks" in report.findings[0].text
