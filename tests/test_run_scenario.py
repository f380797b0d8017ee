"""Headless runs (core.run_scenario): the shipped scenarios reach their expected outcomes, the
same seed gives the same results.json, the scores are right on trajectories we know, and a
scenario's task / events / end condition are validated with file:line:field."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from core import Session, paths
from core.messages import MapMetaData, OccupancyGrid
from core.run_scenario import (RunError, Trajectories, estimate_errors, map_iou,
                               navlab_version)
from core.scenario import ScenarioError, load_scenario

SHIPPED = sorted(paths.SCENARIOS.glob("*.yaml"))
WITH_TASK = [p for p in SHIPPED if load_scenario(p).task is not None]


# --- the shipped scenarios ------------------------------------------------------------------


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_validates_and_builds(path):
    scenario = load_scenario(path)
    if scenario.task is not None:
        assert scenario.duration <= 60.0, "keep shipped runs short (tests run each)"
    Session(path)


def _expect_seed_report(r):
    assert r.outcome == "succeeded" and r.goals_reached == r.goals_total == 3
    assert r.error_codes == [0, 0, 0]
    assert r.collisions == 0
    assert set(r.estimates) == {"wheel_odometry", "lidar_odometry", "filtered", "amcl"}
    assert r.estimates["amcl"].frame == "map" and r.estimates["filtered"].frame == "odom"
    # the fused estimate beats wheel odometry alone; AMCL stays within a few decimetres
    assert r.estimates["filtered"].ate_rmse_m < r.estimates["wheel_odometry"].ate_rmse_m
    assert r.estimates["amcl"].ate_rmse_m < 0.3
    assert r.final_goal_error_m < 0.5
    assert r.path_length_m > 10.0


def _expect_blocked_corridor(r):
    assert r.outcome == "succeeded"
    assert r.recoveries >= 1, "the wall dropped ahead must make the controller fail once"
    assert r.collisions == 0
    assert r.events and "obstacle" in r.events[0] and len(r.obstacles) == 1
    assert r.final_goal_error_m < 0.5


def _expect_kidnapped_robot(r):
    assert r.events == ["6.00 s: kidnapped to (7, 6, 180°)"]
    # with Nav2's recovery alphas of 0 AMCL stays lost: the task fails, times out, or
    # "succeeds" where AMCL believes the goal is; either way the robot is not at its goal
    assert r.recoveries >= 1
    assert r.final_goal_error_m > 1.0
    if r.outcome == "succeeded":
        assert r.estimates["amcl"].final_error_m > r.final_goal_error_m - 1.0  # AMCL's belief
    assert r.estimates["amcl"].final_error_m > 2.0
    assert r.estimates["wheel_odometry"].final_error_m > 3.0


def _expect_busy_lab(r):
    assert r.task == "waypoints" and r.outcome == "succeeded"
    assert r.goals_reached == r.goals_total == 3


def _expect_explore_lab(r):
    assert r.task == "explore" and r.outcome == "completed" and r.sim_time_s == 60.0
    assert r.map_iou > 0.8, "a minute of exploring maps most of the lab's free space"
    assert r.estimates["slam"].frame == "map" and r.estimates["slam"].ate_rmse_m < 0.1
    assert r.collisions == 0


EXPECTED = {"seed_report": _expect_seed_report, "blocked_corridor": _expect_blocked_corridor,
            "kidnapped_robot": _expect_kidnapped_robot, "busy_lab": _expect_busy_lab,
            "explore_lab": _expect_explore_lab}


@pytest.mark.parametrize("path", WITH_TASK, ids=lambda p: p.stem)
def test_shipped_scenario_runs_to_its_expected_outcome(path):
    assert path.stem in EXPECTED, f"{path.name}: add its expected outcome to this test"
    session = Session(path)
    if session.scenario.task.kind == "explore" and not hasattr(session, "explore"):
        pytest.skip("this navlab has no frontier exploration (Session.explore)")
    results = session.run_scenario()
    assert results.scenario_file == str(path)
    assert results.navlab_version == navlab_version() != ""
    assert results.sim_time_s <= load_scenario(path).duration + 0.01
    EXPECTED[path.stem](results)


def test_same_seed_same_results_json_other_seed_differs():
    data = {"world": str(paths.MAPS / "lab_world.yaml"), "map": str(paths.MAPS / "lab.yaml"),
            "people": True, "encoder_noise": "high", "duration": 8.0,
            "task": {"kind": "goal", "pose": [3.1, 3.6, 0]}}
    texts = [Session(dict(data), seed=seed).run_scenario().to_json() for seed in (4, 4, 5)]
    assert texts[0] == texts[1]
    assert texts[0] != texts[2]
    assert json.loads(texts[0])["seed"] == 4


# --- the scores -----------------------------------------------------------------------------


def _straight(n: int = 51, dt: float = 0.1) -> np.ndarray:
    t = np.arange(n) * dt
    return t, np.column_stack([0.5 * t, np.zeros(n), np.zeros(n)])


def test_ate_and_rpe_of_a_constant_offset():
    t, truth = _straight()
    est = truth + [0.3, 0.4, 0.0]  # 0.5 m off, the same motion
    traj = Trajectories(t, truth, {"x": est})
    e = estimate_errors("/x", "map", traj, "x")
    assert e.samples == 51
    assert e.ate_rmse_m == pytest.approx(0.5) and e.ate_max_m == pytest.approx(0.5)
    assert e.rpe_trans_rmse_m == pytest.approx(0.0, abs=1e-12)
    assert e.rpe_rot_rmse_deg == pytest.approx(0.0, abs=1e-9)


def test_rpe_of_a_scale_drift_and_ate_of_it():
    t, truth = _straight()
    est = truth.copy()
    est[:, 0] *= 1.1  # 10 % too far: 0.05 m too much per second at 0.5 m/s
    traj = Trajectories(t, truth, {"x": est})
    e = estimate_errors("/x", "odom", traj, "x", delta_s=1.0)
    assert e.rpe_trans_rmse_m == pytest.approx(0.05)
    assert e.final_error_m == pytest.approx(0.25)
    expected_ate = math.sqrt(np.mean((0.05 * t) ** 2))
    assert e.ate_rmse_m == pytest.approx(expected_ate)


def test_rpe_sees_a_heading_error_that_ate_does_not_at_first():
    t, truth = _straight()
    est = truth.copy()
    est[:, 2] = math.radians(5.0)  # turned 5°, in the same place: its motion is rotated
    e = estimate_errors("/x", "map", Trajectories(t, truth, {"x": est}), "x")
    assert e.ate_rmse_m == pytest.approx(0.0)
    assert e.rpe_rot_rmse_deg == pytest.approx(0.0, abs=1e-9)
    assert e.rpe_trans_rmse_m == pytest.approx(2 * 0.5 * math.sin(math.radians(2.5)))


def test_an_estimate_that_never_came_has_no_score():
    t, truth = _straight()
    traj = Trajectories(t, truth, {"x": np.full_like(truth, np.nan)})
    assert estimate_errors("/x", "odom", traj, "x") is None


def _grid(cells: np.ndarray, resolution: float = 0.1, x0: float = 0.0) -> OccupancyGrid:
    info = MapMetaData(resolution=resolution, width=cells.shape[1], height=cells.shape[0])
    info.origin.position.x = x0
    return OccupancyGrid(info=info, data=cells.astype(np.int8).ravel().tolist())


def test_map_iou_of_free_space():
    truth = np.zeros((10, 10), dtype=int)
    truth[:, 0] = 100
    assert map_iou(_grid(truth), _grid(truth)) == pytest.approx(1.0)
    half = truth.copy()
    half[:, 5:] = -1  # a mapper that has seen half the room
    assert map_iou(_grid(half), _grid(truth)) == pytest.approx(40 / 90)
    # the same map at twice the resolution: each truth cell finds its free cell
    fine = np.kron(truth, np.ones((2, 2), dtype=int))
    assert map_iou(_grid(fine, 0.05), _grid(truth)) == pytest.approx(1.0)
    # shifted by one truth cell: one column fewer in common
    assert map_iou(_grid(truth, 0.1, 0.1), _grid(truth)) == pytest.approx(80 / 90)


# --- tasks, events, end conditions ------------------------------------------------------------


def _lab(**fields) -> dict:
    return {"world": str(paths.MAPS / "lab_world.yaml"), "map": str(paths.MAPS / "lab.yaml"),
            "people": False, **fields}


def test_a_task_not_done_by_the_duration_times_out_and_is_cancelled():
    s = Session(_lab(task={"kind": "goal", "pose": [8.0, 1.0, 0]}, duration=3.0))
    r = s.run_scenario()
    assert (r.outcome, r.success, r.sim_time_s) == ("timed_out", False, 3.0)
    assert s.current_task.cancel_requested  # the next step ends it, as Nav2 would
    assert "still running after the duration, 3 s" in r.error_messages


def test_no_task_runs_the_duration_and_completes():
    r = Session(_lab(duration=2.0)).run_scenario()
    assert (r.task, r.outcome, r.success, r.sim_time_s) == ("none", "completed", True, 2.0)
    assert r.path_length_m == pytest.approx(0.0, abs=1e-3)


def test_end_duration_keeps_running_after_the_task():
    r = Session(_lab(task={"kind": "goal", "pose": [2.5, 1.0, 0]}, duration=20.0,
                     end="duration", start=[1.45, 1.0, 0])).run_scenario()
    assert r.outcome == "succeeded" and r.sim_time_s == 20.0
    assert r.error_codes == [0]  # recorded once, not at every step after


def test_a_free_running_tree_task(tmp_path):
    tree = tmp_path / "drive.xml"
    tree.write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence>'
                    '<DriveFor speed="0.3" duration="2.0"/><Turn angle="1.0" angular_speed="0.6"/>'
                    '</Sequence></BehaviorTree></root>')
    r = Session(_lab(task={"kind": "tree", "tree": str(tree)}, duration=20.0,
                     start=[1.45, 1.0, 0])).run_scenario()
    assert r.outcome == "succeeded" and r.sim_time_s < 10.0
    assert r.path_length_m > 0.4


def test_a_navigation_tree_is_refused_as_a_free_run():
    nav_tree = paths.TREES / "navigate_w_replanning_and_recovery.xml"
    s = Session(_lab(task={"kind": "tree", "tree": str(nav_tree)}, duration=2.0))
    with pytest.raises(RunError, match="is a navigation tree"):
        s.run_scenario()


def test_explore_without_exploration_is_a_clear_error():
    s = Session(_lab(task={"kind": "explore"}, duration=2.0))
    if hasattr(s, "explore"):
        pytest.skip("this navlab explores (Session.explore)")
    with pytest.raises(RunError, match="task 'explore' is not available"):
        s.run_scenario()


def test_timed_obstacle_appears_at_its_time_and_a_bad_one_names_its_line(tmp_path):
    s = Session(_lab(events=[{"at": 1.5, "kind": "obstacle", "center": [6.0, 1.0],
                              "size": [0.4, 0.4]}], duration=3.0))
    seen = []
    run = __import__("core.run_scenario", fromlist=["ScenarioRun"]).ScenarioRun(s)
    while not run.done:
        run.advance(0.5)
        seen.append((round(s.time, 2), len(s.obstacles())))
    assert (1.0, 0) in seen and (1.5, 1) in seen
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"world: {paths.MAPS / 'lab_world.yaml'}\npeople: false\nduration: 2\n"
                   "start: [1.45, 1.0, 90]\nevents:\n  - {at: 0.5, kind: obstacle, center: [6, 6]}\n"
                   "  - {at: 1.0, kind: obstacle, center: [1.45, 1.0]}\n")
    with pytest.raises(RunError, match=rf"{bad}:7: field 'events\[1\]': at 1 s: add_obstacle"):
        Session(bad).run_scenario()


@pytest.mark.parametrize("text, message", [
    ("task: {kind: goal, pose: [1, 2]}\n", r":1: field 'task.pose': expected \[x, y, yaw_degrees\]"),
    ("task: {kind: fly}\n", r":1: field 'task.kind': expected a task with kind: goal \| goals"),
    ("task:\n  kind: goals\n  poses:\n    - [1, 2, 0]\n    - [1, .nan, 0]\n",
     r":5: field 'task.poses\[1\]\[1\]': expected a finite number"),
    ("task: {kind: tree}\n", r":1: field 'task.tree': expected the required field 'tree'"),
    ("duration: -5\n", r":1: field 'duration': expected a number in \[0, 86400\]"),
    ("end: never\n", r":1: field 'end': expected one of task, duration, got 'never'"),
    ("events:\n  - {at: 1, kind: obstacle, center: [1, 2], size: [0, 1]}\n",
     r":2: field 'events\[0\].size': expected \[size_x, size_y\]"),
    ("events:\n  - {at: 1, kind: teleport}\n", r":2: field 'events\[0\].kind': expected an event"),
    ("events:\n  - {at: 1, kind: kidnap, pose: [1, 2, 0], when: 3}\n",
     r":2: unknown field 'events\[0\].when' \(known: at, kind, pose\)"),
])
def test_scenario_run_fields_are_checked_with_file_line_field(tmp_path, text, message):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=re.escape(str(path)) + message):
        load_scenario(path)


def test_session_from_a_dict_and_subscribe():
    with pytest.raises(ScenarioError, match=r"^scenario: field 'task.pose'"):
        Session({"task": {"kind": "goal", "pose": "there"}})
    s = Session(_lab(), seed=2)
    assert s.scenario.seed == 2 and s.scenario.people is False
    scans = []
    s.subscribe("/scan", scans.append)
    s.run(1.0)
    assert len(scans) == 10 and len(scans[-1].ranges) > 100


def test_results_written_as_json_csv_and_plots(tmp_path):
    r = Session(_lab(task={"kind": "goal", "pose": [2.5, 1.0, 0]}, duration=15.0,
                     start=[1.45, 1.0, 0])).run_scenario()
    written = r.write(tmp_path / "out")
    names = sorted(p.name for p in written)
    assert names == ["errors.png", "map.png", "results.json", "trajectories.csv",
                     "trajectories.png"]
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    assert data["outcome"] == "succeeded" and "trajectories" not in data
    csv = np.genfromtxt(tmp_path / "out" / "trajectories.csv", delimiter=",", names=True)
    assert csv["t"][0] == 0.0 and abs(csv["truth_x"][-1] - 2.5) < 0.3
    from PIL import Image

    for name in ("trajectories.png", "errors.png", "map.png"):
        with Image.open(tmp_path / "out" / name) as image:
            assert image.size[0] > 400 and image.getextrema() != ((255, 255),) * 3


import re  # noqa: E402  (used by the parametrized field test)
