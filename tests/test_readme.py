"""The README's promises: its first two commands, and its Python example runs as printed."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_opens_with_the_two_commands():
    text = README.read_text()
    first_block = re.search(r"```bash\n(.*?)```", text, re.S).group(1)
    commands = [line.split("#")[0].strip() for line in first_block.splitlines() if line.strip()]
    assert commands == ["make run", "make test"]
    makefile = (README.parent / "Makefile").read_text()
    assert "\nrun:" in makefile and "\ntest:" in makefile
    assert "make test" in (README.parent / ".ci" / "run").read_text()


def test_readme_python_example_runs(monkeypatch, capsys):
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    monkeypatch.chdir(README.parent)
    namespace: dict = {}
    exec(compile(code, str(README), "exec"), namespace)  # our own README, not user input
    out = capsys.readouterr().out
    assert "TaskResult.SUCCEEDED" in out


def test_readme_drive_example_moves_the_distance_it_promises(monkeypatch, capsys):
    """The example's comment promises a distance; the run prints it (within 1 cm)."""
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    promised = float(re.search(r'm"\)\s+# (\d+\.\d+) m', code).group(1))
    head = code.split("s.go_to_pose")[0]          # the drive part only
    monkeypatch.chdir(README.parent)
    exec(compile(head, str(README), "exec"), {})  # our own README, not user input
    printed = float(re.search(r"^(\d+\.\d+) m$", capsys.readouterr().out, re.M).group(1))
    assert promised == pytest.approx(1.0, abs=0.01)   # 0.58 m driving + 0.42 m braking
    assert printed == pytest.approx(promised, abs=0.01)


def test_one_cmd_vel_moves_the_robot_only_as_far_as_the_readme_says():
    """The README's watchdog sentence: one send_cmd_vel + run(2.0) moves the P3DX 0.11 m."""
    from core.session import Session

    said = float(re.search(r"run\(2\.0\)` moves it only (\d+\.\d+) m", README.read_text()).group(1))
    s = Session()
    a = s.ground_truth_pose()
    s.send_cmd_vel(0.5, 0.0)
    s.run(2.0)
    b = s.ground_truth_pose()
    assert math.hypot(b.x - a.x, b.y - a.y) == pytest.approx(said, abs=0.01)


def test_drive_checks_its_arguments_and_a_refusal_changes_nothing():
    from core.session import Session
    from core.validate import CommandError

    s = Session()
    for args, word in (((float("nan"), 0.0, 1.0), "linear_x"), ((0.5, 0.0, -1.0), "seconds"),
                       ((0.5, "x", 1.0), "angular_z")):
        with pytest.raises(CommandError, match=rf"drive: {word}"):
            s.drive(*args)
    assert s.time == 0.0 and s.latest("/cmd_vel") is None
