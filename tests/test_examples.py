"""The runnable examples in examples/ run (short versions) and print / write what they say."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _example(name: str, *argv: str, cwd: Path = ROOT) -> str:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, str(ROOT / "examples" / name), *argv], cwd=cwd,
                            capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def test_every_example_is_tested():
    tested = {"odometry_drift.py", "tune_ekf.py", "compare_trees.py", "map_the_lab.py"}
    assert {p.name for p in (ROOT / "examples").glob("*.py")} == tested


def test_odometry_drift_plots_the_three_odometries(tmp_path):
    out = tmp_path / "drift.png"
    text = _example("odometry_drift.py", "--laps", "1", "--noise", "high", "--out", str(out))
    drift = {m[0]: float(m[1]) for m in re.findall(r"^(\w+) .*?drift\s+([\d.]+) %", text, re.M)}
    assert set(drift) == {"wheel", "lidar", "EKF"}
    assert drift["lidar"] < drift["wheel"] and drift["EKF"] < drift["wheel"]
    assert out.stat().st_size > 10_000


def test_tune_ekf_compares_variants():
    text = _example("tune_ekf.py", "--duration", "10", "--variants", "seed report (file)",
                    "wheel only")
    ate = {m[0].strip(): float(m[1]) for m in
           re.findall(r"^(seed report \(file\)|wheel only)\s+\w+\s+([\d.]+)", text, re.M)}
    assert ate["seed report (file)"] < ate["wheel only"], text


def test_compare_trees_runs_each_tree():
    text = _example("compare_trees.py", "--duration", "12")
    rows = re.findall(r"^(\S+\.xml)\s+(\w+)\s+([\d.]+)", text, re.M)
    assert [r[0] for r in rows] == ["navigate_w_replanning_and_recovery.xml",
                                    "navigate_round_robin_recovery.xml"]
    assert all(float(r[2]) <= 12.0 for r in rows)


def test_map_the_lab_saves_and_scores_a_map(tmp_path):
    from core import Session

    if not hasattr(Session, "explore"):
        pytest.skip("this navlab has no frontier exploration (Session.explore)")
    text = _example("map_the_lab.py", "--seconds", "20", "--out", str(tmp_path / "lab_slam"))
    iou = float(re.search(r"free-space IoU against maps/lab.yaml: ([\d.]+)", text).group(1))
    assert 0.5 < iou <= 1.0  # 20 s from the door: most of the main room
    assert (tmp_path / "lab_slam.yaml").is_file() and (tmp_path / "lab_slam.pgm").is_file()
