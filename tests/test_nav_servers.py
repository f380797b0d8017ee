"""The Nav2 servers in a running session: planner, controller, behaviors, costmap services."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from core.geometry import normalize_angle
from core.messages import Duration, Header, Point, Pose, PoseStamped, Quaternion
from core.nav.actions import (ComputePathToPoseError, ComputePathToPoseGoal, DriveOnHeadingGoal, TaskResult,
                              FollowPathGoal, GoalStatus, SpinError, SpinGoal, WaitGoal, BackUpError)
from core.nav.costmap_2d import LETHAL_OBSTACLE
from core.scenario import Scenario
from core.session import Session


def quiet_session(**overrides) -> Session:
    scenario = Scenario(people=False, encoder_noise="ideal")
    for key, value in overrides.items():
        setattr(scenario, key, value)
    s = Session(scenario)
    s.run(1.2)  # costmaps have seen the map and a scan
    return s


def goal_pose(x: float, y: float, yaw: float = 0.0) -> PoseStamped:
    return PoseStamped(header=Header(frame_id="map"),
                       pose=Pose(position=Point(x, y, 0.0), orientation=Quaternion.from_yaw(yaw)))


def run_until_done(s: Session, handle, seconds: float) -> None:
    for _ in range(int(seconds * 10)):
        if not handle.is_active:
            return
        s.step(0.1)


def plan(s: Session, x: float, y: float):
    handle = s.nav.planner_server.to_pose.send_goal(ComputePathToPoseGoal(goal=goal_pose(x, y)))
    run_until_done(s, handle, 1.0)
    return handle


def test_planner_finds_a_path_across_the_lab():
    s = quiet_session()
    h = plan(s, 10.5, 5.5)  # into the store room
    assert h.status == GoalStatus.STATUS_SUCCEEDED
    path = h.result.value
    assert path.header.frame_id == "map"
    end = path.poses[-1].pose.position
    assert math.hypot(end.x - 10.5, end.y - 5.5) < 0.1
    costmap = s.nav.global_costmap.costmap
    for pose in path.poses:
        assert costmap.cost_at_world(pose.pose.position.x, pose.pose.position.y) < LETHAL_OBSTACLE
    assert s.latest("/plan") is path


def test_planner_reports_no_path_to_an_enclosed_goal():
    s = quiet_session()
    s.nav.planner_server.planners["GridBased"].params.tolerance = 0.0
    h = plan(s, 9.7, 2.2)  # the centre of the column
    assert h.status == GoalStatus.STATUS_ABORTED
    assert h.result.error_code in (ComputePathToPoseError.GOAL_OCCUPIED, ComputePathToPoseError.NO_VALID_PATH)
    assert h.result.error_msg


def test_controller_follows_the_plan_to_the_goal_within_tolerance():
    s = quiet_session()
    h = plan(s, 4.6, 3.9)  # the aisle between the table rows
    follow = s.nav.controller_server.send_goal(FollowPathGoal(path=h.result.value))
    run_until_done(s, follow, 60.0)
    assert follow.status == GoalStatus.STATUS_SUCCEEDED, follow.result
    pose = s.ground_truth_pose()
    assert math.hypot(pose.x - 4.6, pose.y - 3.9) < 0.25 + 0.05
    assert abs(normalize_angle(pose.yaw - 0.0)) < 0.25 + 0.05
    assert s.sim.collisions.total == 0
    assert s.latest("/cmd_vel").linear.x == 0.0  # stopped at the end


def test_new_path_preempts_without_stopping():
    s = quiet_session()
    first = s.nav.controller_server.send_goal(FollowPathGoal(path=plan(s, 4.6, 3.9).result.value))
    s.run(3.0)
    assert first.is_active and s.sim.robot.linear > 0.1
    second = s.nav.controller_server.send_goal(FollowPathGoal(path=plan(s, 1.45, 3.9).result.value))
    s.step(0.1)
    assert first.status == GoalStatus.STATUS_ABORTED
    assert second.status == GoalStatus.STATUS_EXECUTING
    assert s.sim.robot.linear > 0.05
    run_until_done(s, second, 60.0)
    assert second.status == GoalStatus.STATUS_SUCCEEDED


def test_cancel_stops_the_robot():
    s = quiet_session()
    follow = s.nav.controller_server.send_goal(FollowPathGoal(path=plan(s, 4.6, 3.9).result.value))
    s.run(2.0)
    follow.cancel()
    s.step(0.1)
    assert follow.status == GoalStatus.STATUS_CANCELED
    assert s.latest("/cmd_vel").linear.x == 0.0


def test_spin_turns_by_the_target_angle():
    s = quiet_session()
    start = s.ground_truth_pose().yaw
    h = s.nav.behavior_server.behaviors["spin"].send_goal(SpinGoal(target_yaw=math.pi / 2))
    run_until_done(s, h, 15.0)
    assert h.status == GoalStatus.STATUS_SUCCEEDED
    s.run(2.0)  # the robot decelerates after the stop command
    turned = normalize_angle(s.ground_truth_pose().yaw - start)
    assert turned == pytest.approx(math.pi / 2, abs=0.2)


def test_backup_drives_backwards_the_distance():
    s = quiet_session(start=(4.6, 3.9, 0.0))
    s.run(1.0)
    h = s.nav.behavior_server.behaviors["backup"].send_goal(
        DriveOnHeadingGoal(target=Point(0.3, 0.0, 0.0), speed=0.1))
    run_until_done(s, h, 15.0)
    assert h.status == GoalStatus.STATUS_SUCCEEDED
    s.run(1.0)
    assert s.ground_truth_pose().x == pytest.approx(4.6 - 0.3, abs=0.05)


def test_backup_into_a_wall_is_a_collision_ahead():
    s = quiet_session(start=(3.0, 0.5, math.pi / 2))  # back 0.2 m from the south wall
    s.run(1.0)
    h = s.nav.behavior_server.behaviors["backup"].send_goal(
        DriveOnHeadingGoal(target=Point(1.0, 0.0, 0.0), speed=0.2))
    run_until_done(s, h, 15.0)
    assert h.status == GoalStatus.STATUS_ABORTED
    assert h.result.error_code == BackUpError.COLLISION_AHEAD
    assert h.result.error_msg == "Collision Ahead - Exiting BackUp"
    assert s.sim.collisions.total == 0


def test_drive_on_heading_rejects_mismatched_signs_and_times_out():
    s = quiet_session(start=(4.6, 3.9, 0.0))
    drive = s.nav.behavior_server.behaviors["drive_on_heading"]
    h = drive.send_goal(DriveOnHeadingGoal(target=Point(1.0, 0.0, 0.0), speed=-0.2))
    s.step(0.2)
    assert h.status == GoalStatus.STATUS_ABORTED and h.result.error_code == 724
    h = drive.send_goal(DriveOnHeadingGoal(target=Point(3.0, 0.0, 0.0), speed=0.1,
                                           time_allowance=Duration(1)))
    run_until_done(s, h, 5.0)
    assert h.result.error_code == 721
    assert "Exceeded time allowance" in h.result.error_msg


def test_spin_next_to_an_obstacle_reports_collision_ahead():
    s = quiet_session(start=(9.2, 2.2, 0.0))  # the rear corner sweeps through the column
    s.run(1.0)
    h = s.nav.behavior_server.behaviors["spin"].send_goal(SpinGoal(target_yaw=math.pi))
    run_until_done(s, h, 15.0)
    assert h.status == GoalStatus.STATUS_ABORTED
    assert h.result.error_code == SpinError.COLLISION_AHEAD
    assert h.result.error_msg == "Collision Ahead - Exiting Spin"
    assert s.sim.collisions.total == 0


def test_wait_takes_its_time():
    s = quiet_session()
    t0 = s.time
    h = s.nav.behavior_server.behaviors["wait"].send_goal(WaitGoal(time=Duration(2)))
    run_until_done(s, h, 5.0)
    assert h.status == GoalStatus.STATUS_SUCCEEDED
    assert s.time - t0 == pytest.approx(2.0, abs=0.25)


def test_clear_entire_costmap_forgets_obstacles_but_keeps_the_map():
    s = quiet_session()
    glob = s.nav.global_costmap
    wall_cell = glob.costmap.world_to_map(6.0, -0.05)
    obstacle = glob.layered.layer("obstacle_layer")
    obstacle.grid.data[50, 50] = LETHAL_OBSTACLE
    glob.clear_entirely()
    assert obstacle.grid.data[50, 50] != LETHAL_OBSTACLE
    assert glob.costmap.get_cost(*wall_cell) == LETHAL_OBSTACLE


REFERENCE_PARAMS = Path(__file__).resolve().parents[2] / "shared" / "reference" / "ros_params"


def test_nav2s_own_full_parameter_file_runs_with_stand_ins_named(tmp_path):
    full = REFERENCE_PARAMS / "nav2_params__full__main.yaml"
    if not full.is_file():
        pytest.skip("the shared reference folder is not beside this checkout")
    s = quiet_session(nav2_params=full)
    assert any("MPPIController is not available" in w for w in s.warnings)
    assert any("AssistedTeleop is not available" in w for w in s.warnings)
    s.go_to_pose(4.6, 3.9, 0.0)
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED


def test_smooth_path_node_smooths_a_zigzag_plan():
    s = quiet_session()
    s.load_tree("""<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence>
        <ComputePathToPose goal="{goal}" path="{path}"/>
        <SmoothPath unsmoothed_path="{path}" smoothed_path="{smooth}" check_for_collisions="true"
                    was_completed="{done}"/>
      </Sequence></BehaviorTree></root>""", "smooth.xml")
    s.go_to_pose(4.6, 3.9, 0.0)
    s.run_until_complete(10)
    bb = s.behavior_tree.root_blackboard()
    raw, smooth = bb.get("path"), bb.get("smooth")
    assert bb.get("done") is True
    assert len(smooth.poses) == len(raw.poses)
    assert smooth.poses[-1].pose.position == raw.poses[-1].pose.position

    def bending(path) -> float:  # sum of heading changes along the path
        yaws = [p.pose.orientation.yaw() for p in path.poses[:-1]]
        return sum(abs(normalize_angle(b - a)) for a, b in zip(yaws, yaws[1:]))
    assert bending(smooth) <= bending(raw) + 1e-9


def test_cancelling_a_preempting_goal_before_it_starts_stops_the_running_one():
    """nav2_util's SimpleActionServer: a cancel of the pending goal is a cancel for the server."""
    s = quiet_session()
    path = plan(s, 4.6, 3.9).result.value
    first = s.nav.controller_server.send_goal(FollowPathGoal(path=path))
    s.run(2.0)
    second = s.nav.controller_server.send_goal(FollowPathGoal(path=path))
    second.cancel()  # before the server's next cycle picks it up
    s.step(0.1)
    assert second.status == GoalStatus.STATUS_CANCELED
    s.step(0.1)
    assert first.status == GoalStatus.STATUS_CANCELED
    assert s.latest("/cmd_vel").linear.x == 0.0
