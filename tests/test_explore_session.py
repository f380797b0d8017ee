"""Session.explore() and the Explore BT node in the lab: on a growing map (bench/explore.py's
IdealScanMapper: each /scan ray-cast at the true pose into the ground-truth map's cells) the
robot maps ≥ 95 % of the reachable floor on its own; on the static lab map (whose doors open
onto unknown space) unreachable or persisting frontiers are blacklisted and the task ends;
cancel, the BT node, return_to_init and a missing map."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from core.nav.actions import GoalStatus, TaskResult
from core.nav.explore import EXPLORE_NO_MAP, explored_fraction
from core.scenario import Scenario
from core.session import Session

ROOT = Path(__file__).resolve().parent.parent


def _bench():
    spec = importlib.util.spec_from_file_location("bench_explore", ROOT / "bench" / "explore.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def explored():
    """One exploration run of the lab from an empty map (shared by the assertions below)."""
    s, mapper, truth = _bench().ideal_session(seed=0)
    start = s.ground_truth_pose()
    assert explored_fraction(s.latest("/map"), truth, start.x, start.y) == 0.0
    handle = s.explore()
    result = s.run_until_complete(600)
    return s, handle, result, truth, start


def test_exploration_maps_the_reachable_lab(explored):
    s, handle, result, truth, start = explored
    assert result == TaskResult.SUCCEEDED, handle.result
    assert "no frontiers left" in handle.result.error_msg
    coverage = explored_fraction(s.latest("/map"), truth, start.x, start.y)
    assert coverage >= 0.95, f"explored {coverage:.1%} of the reachable floor"
    fb = handle.feedback
    assert fb.goals_sent >= 3 and fb.frontiers >= 0
    assert s.time < 600


def test_exploration_keeps_off_walls(explored):
    s = explored[0]
    assert s.latest("/sim/collision_count") is None or s.latest("/sim/collision_count").data == 0


def test_cancel_stops_exploring_and_its_navigation_goal():
    s, _, _ = _bench().ideal_session(seed=1, people=False)
    handle = s.explore()
    s.run(8.0)
    assert handle.is_active and handle.feedback.goals_sent >= 1
    leg = s.bt_navigator.navigate_to_pose.current
    assert leg is not None and leg.is_active
    s.cancel_task()
    s.run(1.0)
    assert handle.status == GoalStatus.STATUS_CANCELED
    assert not leg.is_active
    assert s.bt_navigator.navigate_to_pose.current is None


def test_a_second_explore_preempts_the_first():
    s = Session(Scenario(people=False))
    first = s.explore()
    s.run(3.0)
    first_leg = s.explorer._leg
    assert first_leg is not None and first_leg.is_active
    second = s.explore()
    s.run(1.0)
    assert first.status == GoalStatus.STATUS_ABORTED and "preempted" in first.result.error_msg
    assert second.is_active and not first_leg.is_active
    s.cancel_task()
    s.run(0.5)
    assert second.status == GoalStatus.STATUS_CANCELED


def test_static_map_doors_are_blacklisted_and_the_task_ends():
    """The lab map's doors lead to unknown space no scan can map (the map is static): each
    door's frontier is reached or refused, blacklisted, and exploring ends."""
    s = Session(Scenario(people=False))
    handle = s.explore()
    result = s.run_until_complete(300)
    assert result == TaskResult.SUCCEEDED, handle.result
    fb = handle.feedback
    assert len(fb.blacklist) >= 2 and fb.goals_sent >= 2
    assert s.explorer.frontiers  # still there, all blacklisted


def test_return_to_init_drives_back_to_the_start():
    s = Session(Scenario(people=False))
    start = s.ground_truth_pose()
    assert s.set_parameters("/explore", {"return_to_init": True})[0].successful
    handle = s.explore()
    result = s.run_until_complete(400)
    assert result == TaskResult.SUCCEEDED, handle.result
    assert handle.feedback.returning and "back at the start" in handle.result.error_msg
    end = s.ground_truth_pose()
    assert math.hypot(end.x - start.x, end.y - start.y) < 0.5


def test_no_map_aborts_after_progress_timeout():
    s = Session(Scenario(map=None, people=False))
    assert s.latest("/map") is None
    s.set_parameters("/explore", {"progress_timeout": 2.0})
    handle = s.explore()
    result = s.run_until_complete(10)
    assert result == TaskResult.FAILED
    assert handle.result.error_code == EXPLORE_NO_MAP and "no map" in handle.result.error_msg


def test_explore_bt_node_explores_within_a_tree():
    s, _, _ = _bench().ideal_session(seed=2, people=False)
    s.load_tree_file(ROOT / "trees" / "explore.xml")
    s.run(6.0)
    explore = s.explorer.current
    assert explore is not None and explore.is_active and explore.feedback.goals_sent >= 1
    moved = s.ground_truth_pose()
    s.halt_tree()
    s.run(1.0)
    assert explore.status == GoalStatus.STATUS_CANCELED
    assert s.bt_navigator.navigate_to_pose.current is None
    assert moved is not None


def test_explore_parameters_in_the_session():
    s = Session(Scenario(people=False))
    assert "/explore" in s.list_nodes()
    assert s.get_parameters("/explore", ["potential_scale"])[0] == pytest.approx(1e-3)
    refused = s.set_parameters("/explore", {"min_frontier_size": -1.0})[0]
    assert not refused.successful
    assert s.explorer.search.min_frontier_size == 0.5


def test_explored_map_saved_then_amcl_localizes_and_navigates_on_it(explored, tmp_path):
    """The seed report's workflow: map by exploring, save with map_saver, restart with AMCL
    on the saved file (as the Map tab's "Switch to AMCL on this map"), navigate."""
    from app.map_panel import amcl_scenario

    s = explored[0]
    saved = s.save_map(tmp_path / "explored")
    amcl = Session(amcl_scenario(s, saved.yaml_path))
    assert amcl.amcl is not None and amcl.scenario.map == saved.yaml_path
    amcl.go_to_pose(4.6, 3.9, 0.0)
    assert amcl.run_until_complete(120) == TaskResult.SUCCEEDED
    # where the robot is now by AMCL's map -> odom and the odometry since (/amcl_pose is only
    # published on a filter update, up to update_min_d = 0.25 m before the goal)
    truth = amcl.ground_truth_pose()
    estimate = amcl.tf.lookup_transform("map", "base_footprint", 0).transform.translation
    assert math.hypot(truth.x - estimate.x, truth.y - estimate.y) < 0.1


def _slam_session():
    if not hasattr(Session, "serialize_map"):
        pytest.skip("this navlab has no slam_toolbox node (localization: slam)")
    return Session(Scenario(localization="slam", map=None, seed=0))


def test_exploration_with_slam_toolbox_maps_the_lab():
    """With slam_toolbox's node building /map from the scans (no map given): the reachable
    floor of the ground-truth map is observed (bench/explore.py --mapper slam measures it;
    95.8 % on seed 0 when written)."""
    s = _slam_session()
    truth = Session(Scenario(people=False)).map
    start = s.ground_truth_pose()
    handle = s.explore()
    result = s.run_until_complete(600)
    assert result == TaskResult.SUCCEEDED, handle.result
    coverage = explored_fraction(s.latest("/map"), truth, start.x, start.y)
    assert coverage >= 0.90, f"explored {coverage:.1%} of the reachable floor"
