"""The README's parameter example runs as printed and says what it prints."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_parameter_example_runs(monkeypatch, capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    code = next(b for b in blocks if "set_parameters_atomically" in b)
    monkeypatch.chdir(README.parent)
    namespace: dict = {}
    exec(compile(code, str(README), "exec"), namespace)  # our own README, not user input
    out = capsys.readouterr().out.splitlines()
    assert "/controller_server" in out[0] and "/bt_navigator" in out[0]
    assert out[1].strip()  # a description
    assert out[2].startswith("False") and "expected 0 < v <= 1.2" in out[2] and "got 2.0" in out[2]
    s = namespace["s"]
    assert s.get_parameters("/local_costmap/local_costmap", ["inflation_layer.inflation_radius"]) == [0.4]
    assert "FollowPath:" in namespace["yaml_text"] and "ros__parameters:" in namespace["yaml_text"]
