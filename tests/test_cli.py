"""The navlab command line: argument parsing, scenario lookup, and that --help works."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import build_parser, main, resolve_scenario, speed_value
from core import paths

ROOT = Path(__file__).resolve().parent.parent


def test_serve_defaults_are_local_only():
    args = build_parser().parse_args(["serve"])
    assert (args.command, args.host, args.port, args.scenario, args.seed, args.speed) == \
        ("serve", "127.0.0.1", 8080, None, None, "1")


def test_serve_options():
    args = build_parser().parse_args(
        ["serve", "--host", "0.0.0.0", "--port", "9000", "--seed", "7", "--speed", "max", "lab"])
    assert (args.host, args.port, args.seed, args.speed, args.scenario) == \
        ("0.0.0.0", 9000, 7, "max", "lab")


@pytest.mark.parametrize("argv, message", [
    (["serve", "--port", "http"], "expected a port number 0-65535, got 'http'"),
    (["serve", "--port", "70000"], "expected a port number 0-65535, got 70000"),
    (["serve", "--seed", "-1"], "expected a non-negative integer, got -1"),
    (["serve", "--speed", "3"], "invalid choice: '3'"),
])
def test_bad_arguments_are_refused_with_a_reason(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_speed_values():
    assert speed_value("pause") == 0.0
    assert speed_value("1") == 1.0 and speed_value("5") == 5.0
    assert math.isinf(speed_value("max"))


def test_resolve_scenario_by_name_and_by_path(tmp_path):
    assert resolve_scenario(None) is None
    assert resolve_scenario("lab") == paths.SCENARIOS / "lab.yaml"
    own = tmp_path / "mine.yaml"
    own.write_text("seed: 3\n")
    assert resolve_scenario(str(own)) == own
    with pytest.raises(FileNotFoundError, match=r"scenario 'nowhere'.*known scenarios: .*lab"):
        resolve_scenario("nowhere")


def test_serve_with_unknown_scenario_fails_before_serving(capsys):
    assert main(["serve", "--port", "0", "no_such_scenario"]) == 2
    assert "no such file" in capsys.readouterr().err


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "serve" in capsys.readouterr().out


def _run(*argv: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=ROOT, env=env)


def test_navlab_serve_help_runs():
    result = _run(sys.executable, "-c", "import sys; from app.cli import main; "
                  "sys.exit(main(['serve', '--help']))")
    assert result.returncode == 0, result.stderr
    for option in ("--host", "--port", "--seed", "--speed", "SCENARIO", "127.0.0.1"):
        assert option in result.stdout


def test_console_script_and_python_m_app_help():
    script = Path(sys.executable).parent / "navlab"
    if script.exists():  # installed with pip install -e .
        result = _run(str(script), "serve", "--help")
        assert result.returncode == 0, result.stderr
        assert "--port" in result.stdout
    # python -m app is navlab serve
    result = _run(sys.executable, "-m", "app", "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: navlab serve" in result.stdout


def test_serve_reports_a_bad_scenario_file_and_exits_2(tmp_path, capsys):
    from app.cli import main

    bad = tmp_path / "bad.yaml"
    bad.write_text("lidar: velodyne\n")
    assert main(["serve", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:1: field 'lidar'" in err
