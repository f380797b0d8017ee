"""``navlab sweep`` (core.sweep, app/cli_sweep.py): settings × seeds give the expected table in
parallel processes and on a local Ray instance, the settings really change the runs, an
interrupted sweep resumes without running anything twice, the same sweep gives the same
results.csv, and bad settings / seeds are refused before anything runs."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from app.cli import build_parser, main
from core import Session, paths
from core.sweep import (Setting, SweepError, SweepPlan, apply_settings, parse_seeds,
                        run_sweep, split_values, validate_plan)

Q = "ekf_filter_node.process_noise_covariance"


def _scenario(tmp_path: Path) -> Path:
    """A few simulated seconds: the EKF fusing noisy wheel odometry and lidar odometry on the
    way to a goal 1.5 m ahead."""
    path = tmp_path / "short.yaml"
    path.write_text(f"name: short\nworld: {paths.MAPS / 'lab_world.yaml'}\n"
                    f"map: {paths.MAPS / 'lab.yaml'}\npeople: false\nstart: [1.45, 1.0, 0]\n"
                    f"odometry: ekf\nekf: {paths.SCENARIOS / 'params' / 'ekf.yaml'}\n"
                    f"encoder_noise: high\nseed: 4\n"
                    f"task: {{kind: goal, pose: [3.0, 1.0, 0]}}\nduration: 4\nend: task\n")
    return path


def _q() -> list[Setting]:
    """Two values of Q's x variance (item 0 of the EKF's process_noise_covariance)."""
    return [Setting("ekf_filter_node", "process_noise_covariance", (0.05, 0.0001), index=0)]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _expected_table(rows, plan):
    """The table a 2 settings x 3 seeds sweep must give: one row per key, in key order, each
    the same as one run of the scenario with that seed and setting."""
    assert [(r[f"{Q}[0]"], r["seed"]) for r in rows] == \
        [("0.05", "0"), ("0.05", "1"), ("0.05", "2"), ("0.0001", "0"), ("0.0001", "1"),
         ("0.0001", "2")]
    for r in rows:
        assert r["outcome"] == "succeeded" and r["success"] == "True"
        assert 2.0 < float(r["sim_time_s"]) <= 4.0 and float(r["path_length_m"]) > 1.0
        for name in ("wheel_odometry", "lidar_odometry", "filtered"):
            assert 0.0 < float(r[f"ate_{name}_m"]) < 0.5
        assert r["ate_amcl_m"] == "" and r["ate_slam_m"] == ""  # the scenario has neither


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """2 settings x 3 seeds in two processes."""
    tmp = tmp_path_factory.mktemp("sweep")
    plan = SweepPlan(_scenario(tmp), _q(), seeds=[0, 1, 2])
    seen = []
    outcome = run_sweep(plan, tmp / "out", jobs=2, progress=lambda row, d, n: seen.append((d, n)))
    return plan, outcome, tmp, seen


def test_two_settings_by_three_seeds_give_the_expected_table(local_sweep):
    plan, outcome, tmp, seen = local_sweep
    assert (outcome.ran, outcome.skipped, outcome.interrupted) == (6, 0, False)
    assert seen == [(i, 6) for i in range(1, 7)]
    rows = _rows(tmp / "out" / "results.csv")
    _expected_table(rows, plan)
    assert rows == outcome.rows
    # each row is what one run of the scenario with that seed and setting gives
    session = Session(plan.scenario, seed=1)
    q = session.get_parameters("ekf_filter_node", ["process_noise_covariance"])[0]
    q[0] = 0.0001
    assert session.set_parameters_atomically("ekf_filter_node",
                                             {"process_noise_covariance": q}).successful
    alone = session.run_scenario()
    row = rows[4]
    assert float(row["ate_filtered_m"]) == alone.estimates["filtered"].ate_rmse_m
    assert float(row["path_length_m"]) == alone.path_length_m
    # the summary: one row per configuration, the statistics of its three runs
    summary = _rows(tmp / "out" / "summary.csv")
    assert [s[f"{Q}[0]"] for s in summary] == ["0.05", "0.0001"]
    for s, group in zip(summary, (rows[:3], rows[3:])):
        ates = [float(r["ate_filtered_m"]) for r in group]
        mean = sum(ates) / 3
        assert (s["runs"], s["successes"], float(s["success_rate"])) == ("3", "3", 1.0)
        assert math.isclose(float(s["ate_filtered_mean_m"]), mean, rel_tol=1e-12)
        assert float(s["ate_filtered_median_m"]) == sorted(ates)[1]
        std = math.sqrt(sum((a - mean) ** 2 for a in ates) / 2)
        assert math.isclose(float(s["ate_filtered_std_m"]), std, rel_tol=1e-9)
    for name in ("sweep_ate.png", "sweep_success.png", "sweep_time.png"):
        assert (tmp / "out" / name).stat().st_size > 5000


def test_the_setting_changes_the_ekf_and_only_the_ekf(local_sweep):
    _, outcome, _, _ = local_sweep
    rows = outcome.rows
    for seed in range(3):
        loose, tight = rows[seed], rows[3 + seed]
        assert loose["ate_filtered_m"] != tight["ate_filtered_m"]
        # Q is the EKF's: the wheel and lidar odometry of the same seed stay (nearly: the
        # controller follows the fused estimate, so the path shifts a hair) what they were
        for name in ("wheel_odometry", "lidar_odometry"):
            assert math.isclose(float(loose[f"ate_{name}_m"]), float(tight[f"ate_{name}_m"]),
                                rel_tol=0.05)
    # a much smaller variance of x trusts the prediction more: the fused estimate is worse here
    s_loose, s_tight = outcome.summaries
    assert s_tight.ate["filtered"].mean > 1.1 * s_loose.ate["filtered"].mean


def test_the_same_sweep_gives_the_same_file_one_process_or_several(local_sweep, tmp_path):
    plan, _, tmp, _ = local_sweep
    again = run_sweep(SweepPlan(plan.scenario, _q(), seeds=[0, 1, 2]), tmp_path / "again",
                      jobs=1, plots=False)
    assert again.ran == 6
    assert (tmp_path / "again" / "results.csv").read_bytes() == \
        (tmp / "out" / "results.csv").read_bytes()
    assert (tmp_path / "again" / "summary.csv").read_bytes() == \
        (tmp / "out" / "summary.csv").read_bytes()


def test_an_interrupted_sweep_resumes_and_runs_nothing_twice(local_sweep, tmp_path):
    plan, _, tmp, _ = local_sweep
    out = tmp_path / "resume"
    ran = []

    def stop_after_two(row, done, total):
        ran.append((row[f"{Q}[0]"], row["seed"]))
        if len(ran) == 2:
            raise KeyboardInterrupt

    first = run_sweep(plan, out, jobs=1, progress=stop_after_two, plots=False)
    assert first.interrupted and first.ran == 2 and len(_rows(out / "results.csv")) == 2
    # a row cut short by the interrupt does not count as done
    with (out / "results.csv").open("a") as f:
        f.write("0.0001,2,succeeded,Tr")
    second = run_sweep(plan, out, jobs=2, progress=lambda row, d, n: ran.append(
        (row[f"{Q}[0]"], row["seed"])), plots=False)
    assert (second.ran, second.skipped, second.interrupted) == (4, 2, False)
    assert sorted(ran) == sorted(set(ran)) and len(ran) == 6, "a run ran twice"
    assert (out / "results.csv").read_bytes() == (tmp / "out" / "results.csv").read_bytes()
    third = run_sweep(plan, out, jobs=2, plots=False)
    assert (third.ran, third.skipped) == (0, 6)
    # more seeds into the same folder: only the new ones run
    more = SweepPlan(plan.scenario, _q(), seeds=[0, 1, 2, 3])
    fourth = run_sweep(more, out, jobs=1, plots=False)
    assert (fourth.ran, fourth.skipped) == (2, 6)
    assert [r["seed"] for r in fourth.rows] == ["0", "1", "2", "3"] * 2


def test_a_folder_of_another_sweep_is_refused(local_sweep):
    plan, _, tmp, _ = local_sweep
    other = SweepPlan(plan.scenario, [Setting("ekf_filter_node", "sensor_timeout", (0.1, 0.2))],
                      seeds=[0])
    with pytest.raises(SweepError, match="another sweep"):
        run_sweep(other, tmp / "out", jobs=1)
    assert len(_rows(tmp / "out" / "results.csv")) == 6


def test_through_a_local_ray_instance(local_sweep, tmp_path):
    ray = pytest.importorskip("ray")
    plan, _, tmp, _ = local_sweep
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        outcome = run_sweep(plan, tmp_path / "ray", ray_address="local", plots=False)
    finally:
        ray.shutdown()
    assert outcome.ran == 6
    _expected_table(outcome.rows, plan)
    assert (tmp_path / "ray" / "results.csv").read_bytes() == \
        (tmp / "out" / "results.csv").read_bytes()


def test_cli_sweep_writes_the_table_and_resumes(local_sweep, tmp_path, capsys):
    plan, outcome, _, _ = local_sweep
    out = tmp_path / "cli"
    args = ["sweep", str(plan.scenario), "--set", f"{Q}[0]=0.05,0.0001", "--seeds", "1",
            "--jobs", "2", "--out", str(out), "--no-plots"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "ATE filtered" in printed and "0.0001" in printed and "100%" in printed
    assert "2 runs now, 0 found done" in printed
    assert _rows(out / "results.csv") == [r for r in outcome.rows if r["seed"] == "1"]
    assert (out / "summary.csv").is_file() and not (out / "sweep_ate.png").exists()
    assert main(args + ["--quiet"]) == 0  # all done: nothing runs, nothing printed
    assert capsys.readouterr().out == ""
    assert main(args) == 0
    assert "0 runs now, 2 found done" in capsys.readouterr().out


def test_two_sets_multiply_and_index_several_items(tmp_path):
    scenario = _scenario(tmp_path)
    settings = [Setting("ekf_filter_node", "process_noise_covariance", (0.05, 0.01), index=0),
                Setting("ekf_filter_node", "process_noise_covariance", (0.05, 0.01), index=1),
                Setting("ekf_filter_node", "sensor_timeout", (0.1,))]
    plan = SweepPlan(scenario, settings, seeds=[0])
    assert plan.run_count == 4 and plan.configurations()[1] == (0.05, 0.01, 0.1)
    session = Session(scenario)
    assert apply_settings(session, zip(settings, (0.01, 0.02, 0.25))) is None
    q = session.get_parameters("ekf_filter_node", ["process_noise_covariance"])[0]
    assert q[:3] == [0.01, 0.02, 0.06] and len(q) == 15
    assert session.get_parameters("ekf_filter_node", ["sensor_timeout"]) == [0.25]


@pytest.mark.parametrize("sets, message", [
    ([f"{Q}[0]=0.05,abc"], "process_noise_covariance"),
    (["ekf_filter_node.sensor_timeot=0.1,0.2"], "did you mean 'sensor_timeout'"),
    (["ekf_filer_node.sensor_timeout=0.1"], "did you mean '/ekf_filter_node'"),
    (["ekf_filter_node.frequency=10,20"], "'frequency' cannot be set because it is read-only"),
    ([f"{Q}[15]=0.1"], "index 15 out of range: process_noise_covariance has 15 items"),
    (["ekf_filter_node.sensor_timeout[0]=1"], "not an array"),
    (["ekf_filter_node.sensor_timeout=0.1,-5"], "value -5"),
    (["ekf_filter_node.sensor_timeout=0.1,0.1"], "listed twice"),
    (["sensor_timeout=0.1"], "expected NODE.PARAM=VALUE"),
    ([f"{Q}[0]=0.1", f"{Q}[0]=0.2"], "given twice"),
])
def test_bad_sets_are_refused_before_anything_runs(tmp_path, capsys, sets, message):
    scenario = _scenario(tmp_path)
    out = tmp_path / "out"
    argv = ["sweep", str(scenario), "--seeds", "0", "--jobs", "1", "--out", str(out)]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("navlab sweep: ") and message in err, err
    assert not out.exists(), "nothing may run (or be written) for a bad --set"


def test_bad_seeds_and_scenarios_are_refused(tmp_path, capsys):
    for text in ("5-2", "a", "0,0", "1-", ""):
        with pytest.raises(SweepError, match="--seeds"):
            parse_seeds(text)
    assert parse_seeds("0-3,7, 9") == [0, 1, 2, 3, 7, 9]
    assert main(["sweep", "no_such_scenario", "--seeds", "0"]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text(_scenario(tmp_path).read_text().replace("seed: 4", "seed: four"))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2  # the scenario's seed
    assert "bad.yaml:9" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sweep", "x", "--jobs", "2", "--ray", "local"])


def test_values_split_on_commas_outside_brackets():
    assert split_values("0.01, 0.05,0.1") == ["0.01", "0.05", "0.1"]
    assert split_values("[1, 2],[3, 4]") == ["[1, 2]", "[3, 4]"]
    assert split_values("'a,b',c") == ["'a,b'", "c"]


def test_a_run_the_session_refuses_is_a_row_not_a_crash(tmp_path):
    scenario = tmp_path / "tree.yaml"
    tree = paths.TREES / "navigate_w_replanning_and_recovery.xml"  # reads a goal: not a free tree
    scenario.write_text(_scenario(tmp_path).read_text().replace(
        "{kind: goal, pose: [3.0, 1.0, 0]}", f"{{kind: tree, tree: {tree}}}"))
    plan = SweepPlan(scenario, [], seeds=[0, 1])
    validate_plan(plan)  # the file is fine; the run is what fails
    outcome = run_sweep(plan, tmp_path / "out", jobs=1)
    assert [(r["seed"], r["outcome"], r["success"]) for r in outcome.rows] == \
        [("0", "error", "False"), ("1", "error", "False")]
    assert "tree.yaml:10: field 'task'" in outcome.rows[0]["error"]
    assert "navigation tree" in outcome.rows[0]["error"]
    assert all(set(r) == set(plan.columns()) for r in outcome.rows)
    (summary,) = outcome.summaries
    assert (summary.label, summary.runs, summary.success_rate) == ("default", 2, 0.0)
    assert run_sweep(plan, tmp_path / "out", jobs=1).ran == 0  # recorded: not run again


def test_ray_missing_gives_a_clear_message(tmp_path, monkeypatch, capsys):
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    out = tmp_path / "out"
    assert main(["sweep", str(_scenario(tmp_path)), "--seeds", "0", "--ray", "local",
                 "--out", str(out)]) == 2
    assert "pip install 'navlab[cluster]'" in capsys.readouterr().err
    assert not out.exists()


def test_the_readmes_sweep_commands_are_valid():
    """Every ``navlab sweep`` command in the README parses and validates (nothing runs)."""
    import shlex

    from app.cli import resolve_scenario
    from app.cli_sweep import parse_settings

    text = (paths.ROOT / "README.md").read_text()
    block = text.split("## Parameter sweeps", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    commands = [shlex.split(c.replace("\\\n", " ")) for c in block.split("\nnavlab ") if c.strip()]
    assert len(commands) == 2
    for words in commands:
        words = [w for w in words if w != "navlab"]
        words = words[:words.index("#")] if "#" in words else words
        args = build_parser().parse_args(words)
        plan = SweepPlan(resolve_scenario(args.scenario), parse_settings(args.sets),
                         parse_seeds(args.seeds))
        validate_plan(plan)
        assert plan.run_count >= 6


def test_an_unreachable_ray_head_is_refused_at_once(tmp_path, capsys):
    pytest.importorskip("ray")
    scenario = _scenario(tmp_path)
    for address, message in (("127.0.0.1:1", "no Ray head answers there"),
                             ("nohost", "expected local, auto or HOST:PORT")):
        out = tmp_path / "out"
        assert main(["sweep", str(scenario), "--seeds", "0", "--ray", address,
                     "--out", str(out)]) == 2
        assert message in capsys.readouterr().err
        assert not out.exists()
