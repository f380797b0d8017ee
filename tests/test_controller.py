"""Regulated Pure Pursuit (core.nav.controller) and the goal / progress checkers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.messages import MapMetaData, OccupancyGrid, Path, Point, Pose, PoseStamped, Quaternion, Time, Twist
from core.nav.checkers import (
    GoalCheckerParams,
    ProgressCheckerParams,
    SimpleGoalChecker,
    SimpleProgressChecker,
    StoppedGoalChecker,
)
from core.nav.controller import (
    NO_VALID_CONTROL,
    ControllerTFError,
    NoValidControl,
    RegulatedPurePursuitController,
    RPPParams,
)
from core.nav.costmap_2d import LETHAL_OBSTACLE
from core.nav.footprint import footprint_cost, p3dx_footprint
from core.nav.layers import LayeredCostmap
from core.nav.planner import NavfnPlanner


def pose(x: float, y: float, yaw: float = 0.0, frame: str = "map") -> PoseStamped:
    p = PoseStamped()
    p.header.frame_id = frame
    p.pose.position = Point(x=x, y=y)
    p.pose.orientation = Quaternion.from_yaw(yaw)
    return p


def room(block: bool = True) -> OccupancyGrid:
    """6 x 4 m room; optionally a 1 x 2.4 m block in the middle from the bottom wall."""
    v = np.zeros((80, 120))
    v[0, :] = v[-1, :] = v[:, 0] = v[:, -1] = 100
    if block:
        v[0:48, 50:70] = 100
    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info = MapMetaData(resolution=0.05, width=120, height=80, origin=Pose(position=Point()))
    grid.data = v.astype(np.int8).ravel()
    return grid


COSTMAP = {"resolution": 0.05, "track_unknown_space": False,
           "plugins": ["static_layer", "obstacle_layer", "inflation_layer"],
           "obstacle_layer": {"observation_sources": "scan", "scan": {"clearing": True}},
           "inflation_layer": {"cost_scaling_factor": 3.0, "inflation_radius": 0.7}}


def costmaps(grid: OccupancyGrid) -> tuple[LayeredCostmap, LayeredCostmap]:
    """(global, local): the local one rolls 3 x 3 m over the same map (one frame for the test)."""
    glob = LayeredCostmap.from_params(COSTMAP, "global_costmap", footprint=p3dx_footprint())
    glob.set_map(grid)
    loc = LayeredCostmap.from_params({**COSTMAP, "rolling_window": True, "width": 3, "height": 3},
                                     "local_costmap", footprint=p3dx_footprint())
    loc.set_map(grid)
    return glob, loc


def straight_path(x0: float, x1: float, y: float, n: int = 60) -> Path:
    path = Path()
    path.header.frame_id = "map"
    path.poses = [pose(x, y) for x in np.linspace(x0, x1, n)]
    return path


def drive(ctl, loc, goal, x, y, yaw, checker, dt=0.05, steps=1200, truth=None):
    """Unicycle integration of the controller's commands; returns the final state and the worst
    footprint cost met on the ground-truth costmap."""
    vel = Twist()
    worst = 0
    for k in range(steps):
        loc.update_map(x, y, yaw)
        if checker.is_goal_reached(pose(x, y, yaw).pose, goal.pose, vel):
            return x, y, yaw, worst, k * dt
        cmd = ctl.compute_velocity_commands(pose(x, y, yaw), vel, checker)
        v, w = cmd.twist.linear.x, cmd.twist.angular.z
        assert abs(v) <= 1.2 + 1e-9 and abs(w) <= math.radians(300) + 1e-9
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += w * dt
        vel = cmd.twist
        if truth is not None:
            worst = max(worst, footprint_cost(truth, x, y, yaw, p3dx_footprint()))
    raise AssertionError(f"goal not reached in {steps * dt:.0f} s; robot at ({x:.2f}, {y:.2f}, {yaw:.2f})")


# --- following ------------------------------------------------------------------------------


def test_follows_a_planned_path_around_the_block_to_the_goal():
    glob, loc = costmaps(room())
    truth = glob.update_map(1.0, 1.0, 0.0)
    goal = pose(5.0, 1.0, -math.pi / 2)
    path = NavfnPlanner().create_plan(truth, pose(1.0, 1.0, math.pi / 2), goal)
    ctl = RegulatedPurePursuitController(loc, RPPParams(desired_linear_vel=0.6))
    ctl.set_plan(path)
    checker = SimpleGoalChecker()
    x, y, yaw, worst, t = drive(ctl, loc, goal, 1.0, 1.0, math.pi / 2, checker, truth=truth)
    assert math.hypot(x - 5.0, y - 1.0) <= 0.25
    assert abs(math.atan2(math.sin(yaw + math.pi / 2), math.cos(yaw + math.pi / 2))) <= 0.25
    assert worst < LETHAL_OBSTACLE             # the footprint never touched a lethal cell
    assert t < 40.0                            # ~7 m of path at <= 0.6 m/s, plus turning


def test_rotates_to_path_heading_before_driving():
    _, loc = costmaps(room(block=False))
    ctl = RegulatedPurePursuitController(loc, RPPParams())
    ctl.set_plan(straight_path(1.0, 4.0, 2.0))
    vel = Twist()
    loc.update_map(1.0, 2.0, math.pi)
    cmd = ctl.compute_velocity_commands(pose(1.0, 2.0, math.pi), vel, SimpleGoalChecker())
    assert cmd.twist.linear.x == 0.0
    # Path straight behind: |angle| = pi > 0.785; first step limited by max_angular_accel * dt.
    assert abs(cmd.twist.angular.z) == pytest.approx(3.2 / 20.0)
    vel.angular.z = cmd.twist.angular.z
    for _ in range(20):
        vel.angular.z = ctl.compute_velocity_commands(pose(1.0, 2.0, math.pi), vel, None).twist.angular.z
    assert abs(vel.angular.z) == pytest.approx(1.8)       # rotate_to_heading_angular_vel
    # Once aligned within rotate_to_heading_min_angle it drives forward.
    cmd = ctl.compute_velocity_commands(pose(1.0, 2.0, 0.5), Twist(), None)
    assert cmd.twist.linear.x > 0.0


def test_rotates_to_goal_heading_at_the_goal():
    _, loc = costmaps(room(block=False))
    ctl = RegulatedPurePursuitController(loc, RPPParams())
    path = straight_path(1.0, 3.0, 2.0)
    path.poses[-1].pose.orientation = Quaternion.from_yaw(1.2)
    ctl.set_plan(path)
    loc.update_map(2.9, 2.0, 0.0)
    vel = Twist(angular=Twist().angular)
    vel.angular.z = 1.0
    cmd = ctl.compute_velocity_commands(pose(2.9, 2.0, 0.0), vel, SimpleGoalChecker())
    assert cmd.twist.linear.x == 0.0 and cmd.twist.angular.z > 0.0
    assert cmd.twist.angular.z == pytest.approx(min(1.8, 1.0 + 3.2 / 20.0))
    # Close to the goal heading it slows down so as not to overshoot: w <= sqrt(2 a |angle|).
    cmd = ctl.compute_velocity_commands(pose(2.9, 2.0, 1.15), vel, SimpleGoalChecker())
    assert cmd.twist.angular.z == pytest.approx(math.sqrt(2 * 3.2 * 0.05), rel=1e-6)


def test_collision_ahead_raises_no_valid_control():
    _, loc = costmaps(room(block=False))
    ctl = RegulatedPurePursuitController(loc, RPPParams())
    ctl.set_plan(straight_path(1.0, 5.0, 2.0))
    loc.update_map(1.0, 2.0, 0.0)
    ctl.compute_velocity_commands(pose(1.0, 2.0, 0.0), Twist(), None)   # free: fine
    loc.add_observation((1.0, 2.0), np.array([[1.45, 2.0], [1.45, 2.05], [1.45, 1.95]]))  # a person steps in
    loc.update_map(1.0, 2.0, 0.0)
    with pytest.raises(NoValidControl, match="collision ahead") as err:
        ctl.compute_velocity_commands(pose(1.0, 2.0, 0.0), Twist(), None)
    assert err.value.error_code == NO_VALID_CONTROL


def test_velocity_regulation_by_curvature_cost_and_approach():
    _, loc = costmaps(room(block=False))
    p = RPPParams(desired_linear_vel=1.0)
    ctl = RegulatedPurePursuitController(loc, p)
    ctl.set_plan(straight_path(1.0, 5.0, 2.0))
    loc.update_map(1.5, 2.0, 0.0)
    free = ctl.compute_velocity_commands(pose(1.5, 2.0, 0.0), Twist(), None).twist.linear.x
    assert free == pytest.approx(1.0)
    # Near the goal: v = max(v * d / 0.6, min_approach_linear_velocity).
    ctl.set_plan(straight_path(4.0, 5.0, 2.0, n=21))
    loc.update_map(4.7, 2.0, 0.0)
    near = ctl.compute_velocity_commands(pose(4.7, 2.0, 0.0), Twist(), None).twist.linear.x
    assert near == pytest.approx(1.0 * 0.3 / 0.6, rel=0.02)
    # Curvature: carrot 0.6 m away at 0.3 m lateral -> R = 0.75 < 0.9 -> v * (1 - 0.15 / 0.9).
    ctl.set_plan(straight_path(1.0, 5.0, 2.3))
    loc.update_map(1.5, 2.0, 0.0)
    cmd = ctl.compute_velocity_commands(pose(1.5, 2.0, 0.0), Twist(), None)
    k = 2 * ctl.carrot[1] / (ctl.carrot[0] ** 2 + ctl.carrot[1] ** 2)
    assert cmd.twist.linear.x == pytest.approx(1.0 * (1 - abs(1 / k - 0.9) / 0.9), rel=1e-6)
    assert cmd.twist.angular.z == pytest.approx(cmd.twist.linear.x * k)
    # Cost: 0.45 m from the wall the inflation cost means ~0.45 m < cost_scaling_dist 0.6.
    ctl.set_plan(straight_path(1.0, 5.0, 0.5))
    loc.update_map(1.5, 0.5, 0.0)
    slow = ctl.compute_velocity_commands(pose(1.5, 0.5, 0.0), Twist(), None).twist.linear.x
    assert 0.25 <= slow < 0.9


def test_parameters_keep_to_the_p3dx_and_nav2_rules():
    with pytest.raises(ValueError, match="desired_linear_vel.*robot limit"):
        RPPParams.from_params({"desired_linear_vel": 1.5})
    with pytest.raises(ValueError, match="allow_reversing"):
        RPPParams.from_params({"allow_reversing": True})
    with pytest.raises(ValueError, match=r"parameter 'lookahead_dist' could not be set: Wrong parameter type, "
                                         r"parameter \{lookahead_dist\} is of type \{double\}"):
        RPPParams.from_params({"lookahead_dist": "far"})
    p = RPPParams.from_params({"desired_linear_vel": 0.8, "plugin": "nav2_regulated_pure_pursuit_controller::X"})
    assert p.desired_linear_vel == 0.8 and p.lookahead_dist == 0.6


def test_velocity_scaled_lookahead_and_frame_errors():
    _, loc = costmaps(room(block=False))
    ctl = RegulatedPurePursuitController(loc, RPPParams(use_velocity_scaled_lookahead_dist=True))
    fast = Twist()
    fast.linear.x = 0.5
    assert ctl.lookahead_distance(fast) == pytest.approx(0.75)
    fast.linear.x = 2.0
    assert ctl.lookahead_distance(fast) == pytest.approx(0.9)
    ctl.set_plan(straight_path(1.0, 5.0, 2.0))
    with pytest.raises(ControllerTFError, match="'odom' to the plan frame 'map'"):
        ctl.compute_velocity_commands(pose(1.0, 2.0, 0.0, frame="odom"), Twist(), None)


def test_plan_is_pruned_as_the_robot_advances():
    _, loc = costmaps(room(block=False))
    ctl = RegulatedPurePursuitController(loc, RPPParams())
    ctl.set_plan(straight_path(1.0, 5.0, 2.0, n=81))    # 5 cm spacing
    loc.update_map(2.0, 2.0, 0.0)
    ctl.compute_velocity_commands(pose(2.0, 2.0, 0.0), Twist(), None)
    assert len(ctl.global_plan.poses) == 61               # poses behind x = 2.0 dropped
    assert ctl.carrot == pytest.approx((0.6, 0.0))
    # The nearest pose is searched only max_robot_pose_search_dist (default: half the local
    # costmap, 1.5 m) along the plan, as Nav2 does: a robot far ahead matches the window's end.
    loc.update_map(3.2, 2.0, 0.0)
    ctl.compute_velocity_commands(pose(3.2, 2.0, 0.0), Twist(), None)
    assert ctl.global_plan.poses[0].pose.position.x == pytest.approx(3.2)
    loc.update_map(4.9, 2.0, 0.0)
    ctl.compute_velocity_commands(pose(4.9, 2.0, 0.0), Twist(), None)
    assert ctl.global_plan.poses[0].pose.position.x == pytest.approx(4.7)


# --- checkers -------------------------------------------------------------------------------


def test_simple_goal_checker_is_stateful():
    checker = SimpleGoalChecker(GoalCheckerParams(xy_goal_tolerance=0.25, yaw_goal_tolerance=0.25))
    goal = pose(2.0, 1.0, 0.0).pose
    assert not checker.is_goal_reached(pose(2.3, 1.0, 0.0).pose, goal)       # 0.30 m away
    assert not checker.is_goal_reached(pose(2.2, 1.0, 0.5).pose, goal)       # xy ok, yaw off
    # Stateful: drifting out of the xy window while turning still counts.
    assert checker.is_goal_reached(pose(2.3, 1.0, 0.1).pose, goal)
    checker.reset()
    assert not checker.is_goal_reached(pose(2.3, 1.0, 0.1).pose, goal)
    plain = SimpleGoalChecker(GoalCheckerParams(stateful=False))
    assert not plain.is_goal_reached(pose(2.2, 1.0, 0.5).pose, goal)
    assert not plain.is_goal_reached(pose(2.3, 1.0, 0.1).pose, goal)
    tol, _ = checker.get_tolerances()
    assert tol.position.x == 0.25


def test_goal_checker_path_length_and_stopped_variant():
    checker = SimpleGoalChecker()
    goal = pose(2.0, 1.0).pose
    loop = straight_path(2.0, 3.0, 1.0)
    loop.poses += list(reversed(straight_path(2.0, 3.0, 1.0).poses))       # 2 m left to drive
    assert not checker.is_goal_reached(pose(2.0, 1.0).pose, goal, Twist(), loop)
    assert checker.is_goal_reached(pose(2.0, 1.0).pose, goal, Twist(), straight_path(2.0, 2.1, 1.0))
    stopped = StoppedGoalChecker()
    moving = Twist()
    moving.linear.x = 0.4
    assert not stopped.is_goal_reached(pose(2.0, 1.0).pose, goal, moving)
    assert stopped.is_goal_reached(pose(2.0, 1.0).pose, goal, Twist())


def test_progress_checker_uses_simulated_time():
    checker = SimpleProgressChecker(ProgressCheckerParams(required_movement_radius=0.5, movement_time_allowance=10.0))
    s = 1_000_000_000
    assert checker.check(pose(0.0, 0.0), 0)
    assert checker.check(pose(0.3, 0.0), 9 * s)            # within 10 s
    assert checker.check(pose(0.4, 0.0), 10 * s)           # exactly 10 s: still fine
    assert not checker.check(pose(0.45, 0.0), 10 * s + 1)  # not 0.5 m in over 10 s: stuck
    assert checker.check(pose(0.6, 0.0), Time(sec=11))     # moved 0.6 m: new baseline
    assert checker.check(pose(0.6, 0.0), Time(sec=20))
    assert not checker.check(pose(0.6, 0.0), Time(sec=21, nanosec=1))
    checker.reset()
    assert checker.check(pose(0.6, 0.0), Time(sec=100))
