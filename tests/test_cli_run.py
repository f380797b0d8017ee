"""``navlab run`` and ``navlab --version`` / ``--help``: exit codes (0 success, 1 task failure,
2 bad input), results and plots in --out, --set through the parameter system, the summary."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import build_parser, main
from core import paths
from core.run_scenario import navlab_version

ROOT = Path(__file__).resolve().parent.parent


def _scenario(tmp_path: Path, body: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(f"world: {paths.MAPS / 'lab_world.yaml'}\nmap: {paths.MAPS / 'lab.yaml'}\n"
                    f"people: false\nstart: [1.45, 1.0, 0]\n" + body)
    return path


def test_run_succeeds_writes_results_and_plots_and_exits_0(tmp_path, capsys):
    scenario = _scenario(tmp_path, "task: {kind: goal, pose: [2.5, 1.0, 0]}\nduration: 20\n")
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--seed", "3"]) == 0
    printed = capsys.readouterr().out
    assert "succeeded" in printed and "real-time factor" in printed and "/RosAria/pose" in printed
    results = json.loads((out / "results.json").read_text())
    assert (results["outcome"], results["seed"], results["navlab_version"]) == \
        ("succeeded", 3, navlab_version())
    for name in ("trajectories.png", "errors.png", "map.png", "trajectories.csv"):
        assert (out / name).stat().st_size > 1000


def test_a_failed_task_exits_1(tmp_path):
    scenario = _scenario(tmp_path, "task: {kind: goal, pose: [8.0, 1.0, 0]}\n")
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--duration", "2", "--out", str(out), "--quiet",
                 "--no-plots"]) == 1
    results = json.loads((out / "results.json").read_text())
    assert results["outcome"] == "timed_out" and results["sim_time_s"] == 2.0
    assert not (out / "trajectories.png").exists()


def test_set_goes_through_the_parameter_system(tmp_path, capsys):
    scenario = _scenario(tmp_path, "task: {kind: goal, pose: [3.5, 1.0, 0]}\nduration: 30\n")
    slow, fast = tmp_path / "slow", tmp_path / "fast"
    assert main(["run", str(scenario), "--quiet", "--no-plots", "--out", str(fast)]) == 0
    assert main(["run", str(scenario), "--quiet", "--no-plots", "--out", str(slow), "--set",
                 "controller_server.FollowPath.desired_linear_vel=0.2"]) == 0
    t_fast = json.loads((fast / "results.json").read_text())["sim_time_s"]
    t_slow = json.loads((slow / "results.json").read_text())["sim_time_s"]
    assert t_slow > 1.5 * t_fast
    assert main(["run", str(scenario), "--quiet", "--set",
                 "controller_server.FollowPath.desired_linear_vel=3"]) == 2
    assert "expected 0 < v <= 1.2" in capsys.readouterr().err
    assert main(["run", str(scenario), "--quiet", "--set", "no_node.x=1"]) == 2
    assert "no node '/no_node'" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["run", "nowhere"], "no such file, and no scenarios/nowhere.yaml"),
])
def test_bad_scenario_name_exits_2(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_bad_scenario_file_and_bad_event_exit_2_with_the_line(tmp_path, capsys):
    bad = _scenario(tmp_path, "task: {kind: goal, pose: [1, 2]}\n")
    assert main(["run", str(bad)]) == 2
    assert f"{bad}:5: field 'task.pose'" in capsys.readouterr().err
    on_robot = _scenario(tmp_path, "duration: 2\nevents:\n  - {at: 0.5, kind: obstacle, "
                                   "center: [1.45, 1.0]}\n", "robot.yaml")
    assert main(["run", str(on_robot), "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert f"{on_robot}:7: field 'events[0]': at 0.5 s: add_obstacle" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["run", "lab", "--duration", "0"], "expected seconds in (0, 86400]"),
    (["run", "lab", "--set", "novalue"], "expected NODE.PARAM=VALUE"),
    (["run", "lab", "--set", "=3"], "expected NODE.PARAM=VALUE"),
    (["run"], "the following arguments are required: SCENARIO"),
])
def test_bad_arguments_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_set_values_are_read_as_yaml_never_evaluated():
    args = build_parser().parse_args(
        ["run", "lab", "--set", "amcl.max_particles=500", "--set",
         "local_costmap/local_costmap.inflation_layer.inflation_radius=0.4",
         "--set", "bt_navigator.default_nav_to_pose_bt_xml=__import__('os')",
         "--set", "controller_server.FollowPath.use_rotate_to_heading=true"])
    assert args.sets == [("amcl", "max_particles", 500),
                         ("local_costmap/local_costmap", "inflation_layer.inflation_radius", 0.4),
                         ("bt_navigator", "default_nav_to_pose_bt_xml", "__import__('os')"),
                         ("controller_server", "FollowPath.use_rotate_to_heading", True)]


def _navlab(*argv: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "app.cli", *argv], capture_output=True,
                          text=True, timeout=120, cwd=ROOT, env=env)


def test_version_and_every_help_has_an_example():
    result = _navlab("--version")
    assert result.returncode == 0 and result.stdout.strip() == f"navlab {navlab_version()}"
    commands = ["serve", "run", "check"]
    if (ROOT / "app" / "cli_recording.py").exists():
        commands.append("replay")
    for command in [None, *commands]:
        result = _navlab(*([command] if command else []), "--help")
        assert result.returncode == 0, result.stderr
        assert "example: navlab" in result.stdout, command


def test_run_in_a_subprocess_shows_progress_and_exit_code(tmp_path):
    scenario = _scenario(tmp_path, "task: {kind: goal, pose: [2.5, 1.0, 0]}\nduration: 20\n")
    result = _navlab("run", str(scenario), "--out", str(tmp_path / "o"), "--no-plots")
    assert result.returncode == 0, result.stderr
    assert "real time" in result.stderr  # the progress bar, on stderr
    assert "succeeded" in result.stdout


def test_readme_headless_runs_example(tmp_path, monkeypatch, capsys):
    import re

    text = (ROOT / "README.md").read_text()
    section = text.split("## Headless runs", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    code = code.replace('"runs/goal"', repr(str(tmp_path / "goal")))
    monkeypatch.chdir(ROOT)
    exec(compile(code, "README.md", "exec"), {})  # our own README, not user input
    assert re.search(r"^succeeded \d\.\d{3} m$", capsys.readouterr().out, re.M)
    assert (tmp_path / "goal" / "results.json").is_file()
    for command in re.findall(r"^navlab (\w+)", section, re.M):
        assert command in ("run", "check")
