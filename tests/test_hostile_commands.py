"""Hostile input at the command API (issue 7 §3): every number and string a script or the GUI
hands the Session is checked; a refused command raises CommandError with a precise message,
fast, and the running session steps on exactly as before."""

from __future__ import annotations

import itertools
import logging
import math
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core import validate
from core.messages import Duration, Point
from core.nav.actions import (BackUpError, DriveOnHeadingGoal, GoalStatus, SpinError, SpinGoal,
                              TaskResult)
from core.nav.bt_navigator import NavigateToPoseGoal
from core.session import Session
from core.validate import CommandError

NAN, INF = float("nan"), float("inf")
FAST_S = 2.0  # a refusal is a check, not a computation: generous for a slow CI machine
GOAL = (4.6, 3.9, 0.0)


def state(s: Session) -> tuple:
    """Everything a refused command must leave as it was."""
    task = s.current_task
    robot = s.sim.robot
    return (s.clock.now_ns, tuple(s.ground_truth_pose().__dict__.values()),
            (robot.cmd_linear, robot.cmd_angular, robot.linear, robot.angular),
            None if task is None else (task.goal_id, task.action, task.status, repr(task.goal)),
            len(s.sim.obstacles), len(s._commands), s.behavior_tree_xml,
            s.topics.latest("/initialpose"), s.topics.latest("/cmd_vel"))


@pytest.fixture(scope="module")
def busy() -> Session:
    """A session navigating to GOAL (the task every refused command must leave running)."""
    s = Session()
    s.go_to_pose(*GOAL)
    s.run(1.0)
    assert s.current_task.is_active
    return s


def refused(s: Session, command, message: str) -> None:
    """``command(s)`` raises CommandError(message) at once and changes nothing; steps go on."""
    before = state(s)
    task = s.current_task
    start = time.monotonic()
    with pytest.raises(CommandError) as err:
        command(s)
    assert time.monotonic() - start < FAST_S
    assert str(err.value) == message
    assert state(s) == before
    s.step()
    s.step(0.05)
    pose = s.ground_truth_pose()
    assert all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw))
    assert s.current_task is task
    if task is not None:
        assert task.is_active


XY = "must be a finite number within ±1e6 m"
YAW = "must be a finite number within ±1e6 rad"
SECONDS = "must be a finite number in [0, 86400] s"
ALLOWANCE = f"{SECONDS} (0: no limit)"

CASES = [
    # go_to_pose: the goal pose and the tree
    (lambda s: s.go_to_pose(NAN, 1.0, 0.0), f"go_to_pose: x {XY}, got nan"),
    (lambda s: s.go_to_pose(1.0, INF, 0.0), f"go_to_pose: y {XY}, got inf"),
    (lambda s: s.go_to_pose(1e308, 1.0, 0.0), f"go_to_pose: x {XY}, got 1e+308"),
    (lambda s: s.go_to_pose(-1e308, 1.0, 0.0), f"go_to_pose: x {XY}, got -1e+308"),
    (lambda s: s.go_to_pose(1.0, 1.0, NAN), f"go_to_pose: yaw {YAW}, got nan"),
    (lambda s: s.go_to_pose(1.0, 1.0, -INF), f"go_to_pose: yaw {YAW}, got -inf"),
    (lambda s: s.go_to_pose(10 ** 400, 1.0), f"go_to_pose: x {XY}, got a 401-digit integer"),
    (lambda s: s.go_to_pose("1.0", 1.0), f"go_to_pose: x {XY}, got '1.0'"),
    (lambda s: s.go_to_pose(None, 1.0), f"go_to_pose: x {XY}, got None"),
    (lambda s: s.go_to_pose(True, 1.0), f"go_to_pose: x {XY}, got True"),
    (lambda s: s.go_to_pose(1.0, 1.0, 0.0, behavior_tree=5),
     "go_to_pose: behavior_tree must be a string or None, got 5"),
    # go_through_poses / follow_waypoints: each pose of the list
    (lambda s: s.go_through_poses([(1.0, 1.0, 0.0), (NAN, 1.0, 0.0)]),
     f"go_through_poses: poses[1].x {XY}, got nan"),
    (lambda s: s.go_through_poses([(1.0, 1e300, 0.0)]), f"go_through_poses: poses[0].y {XY}, got 1e+300"),
    (lambda s: s.go_through_poses("abc"),
     "go_through_poses: poses must be a list of poses (x, y, yaw), got 'abc'"),
    (lambda s: s.go_through_poses(None),
     "go_through_poses: poses must be a list of poses (x, y, yaw), got None"),
    (lambda s: s.go_through_poses([(1.0, 2.0)]),
     "go_through_poses: poses[0] must be a pose (x, y, yaw), got (1.0, 2.0)"),
    (lambda s: s.go_through_poses([(1.0, 1.0, 0.0)], behavior_tree=b"<root/>"),
     "go_through_poses: behavior_tree must be a string or None, got b'<root/>'"),
    (lambda s: s.follow_waypoints([(1.0, 1.0, 0.0), (2.0, 2.0, INF)]),
     f"follow_waypoints: poses[1].yaw {YAW}, got inf"),
    (lambda s: s.follow_waypoints(itertools.repeat((1.0, 1.0, 0.0))),
     "follow_waypoints: poses must hold at most 10000 poses, got more"),
    (lambda s: s.follow_waypoints([0]),
     "follow_waypoints: poses[0] must be a pose (x, y, yaw), got 0"),
    # spin and backup: angles, distances, speeds, time allowances
    (lambda s: s.spin(NAN), f"spin: angle {YAW}, got nan"),
    (lambda s: s.spin(1e7), f"spin: angle {YAW}, got 10000000.0"),
    (lambda s: s.spin(1.0, NAN), f"spin: time_allowance {ALLOWANCE}, got nan"),
    (lambda s: s.spin(1.0, INF), f"spin: time_allowance {ALLOWANCE}, got inf"),
    (lambda s: s.spin(1.0, -1.0), f"spin: time_allowance {ALLOWANCE}, got -1.0"),
    (lambda s: s.spin(1.0, 1e308), f"spin: time_allowance {ALLOWANCE}, got 1e+308"),
    (lambda s: s.backup(NAN), f"backup: distance {XY}, got nan"),
    (lambda s: s.backup(0.3, NAN), "backup: speed must be a finite number within ±1000 m/s, got nan"),
    (lambda s: s.backup(0.3, 0.1, NAN), f"backup: time_allowance {ALLOWANCE}, got nan"),
    # the robot, its drive, AMCL's initial pose
    (lambda s: s.set_robot_pose(NAN, 1.0, 0.0), f"set_robot_pose: x {XY}, got nan"),
    (lambda s: s.set_robot_pose(1.0, 1.0, INF), f"set_robot_pose: yaw {YAW}, got inf"),
    (lambda s: s.set_robot_pose(50.0, 1.0, 0.0),
     "set_robot_pose: x must be a finite number in [-0.1, 12.1] m (the world's bounds), got 50.0"),
    (lambda s: s.set_robot_pose(3.0, -7.0, 0.0),
     "set_robot_pose: y must be a finite number in [-0.1, 8.1] m (the world's bounds), got -7.0"),
    (lambda s: s.set_robot_pose(0.0, 3.0, 0.0),
     "set_robot_pose: the robot at (0.00, 3.00, 0.00) would overlap a wall or an obstacle; "
     "pick a free pose"),
    (lambda s: s.send_cmd_vel(NAN, 0.0),
     "send_cmd_vel: linear_x must be a finite number within ±1000 m/s, got nan"),
    (lambda s: s.send_cmd_vel(0.0, -INF),
     "send_cmd_vel: angular_z must be a finite number within ±1000 rad/s, got -inf"),
    (lambda s: s.set_initial_pose(NAN, 0.0, 0.0), f"set_initial_pose: x {XY}, got nan"),
    # obstacles
    (lambda s: s.add_obstacle(NAN, 1.0), f"add_obstacle: x {XY}, got nan"),
    (lambda s: s.add_obstacle(8.0, 6.0, 1e9, 1.0),
     "add_obstacle: size_x must be a finite number in [0.01, 100] m, got 1000000000.0"),
    (lambda s: s.add_obstacle(8.0, 6.0, 0.5, 0.0),
     "add_obstacle: size_y must be a finite number in [0.01, 100] m, got 0.0"),
    (lambda s: s.add_obstacle(8.0, 6.0, 0.5, 0.5, NAN), f"add_obstacle: yaw {YAW}, got nan"),
    # the loop and the queue
    (lambda s: s.step(NAN), f"step: dt {SECONDS}, got nan"),
    (lambda s: s.step(-1.0), f"step: dt {SECONDS}, got -1.0"),
    (lambda s: s.step(1e308), f"step: dt {SECONDS}, got 1e+308"),
    (lambda s: s.run(INF), f"run: seconds {SECONDS}, got inf"),
    (lambda s: s.run_until_complete(NAN), f"run_until_complete: timeout {SECONDS}, got nan"),
    (lambda s: s.post(5), "post: command must be callable, got 5"),
    (lambda s: s.load_tree(None), "load_tree: xml must be a string, got None"),
    (lambda s: s.load_tree("<root/>", file_name=3), "load_tree: file_name must be a string, got 3"),
    (lambda s: s.load_tree_file(None), "load_tree_file: path must be a str or a path, got None"),
    (lambda s: s.latest(None), "latest: topic must be a string, got None"),
]


@pytest.mark.parametrize("command,message", CASES, ids=[m.split(",")[0] for _, m in CASES])
def test_refused_command_changes_nothing(busy: Session, command, message: str) -> None:
    refused(busy, command, message)


def test_long_values_are_quoted_short(busy: Session) -> None:
    refused(busy, lambda s: s.go_to_pose("x" * 5_000_000, 0.0),
            f"go_to_pose: x {XY}, got '{'x' * 39}...")


def test_obstacles_on_the_robot_or_beyond_the_limit_are_refused(monkeypatch) -> None:
    s = Session()
    refused(s, lambda s: s.add_obstacle(1.45, 1.0),
            "add_obstacle: the obstacle would land on the robot at (1.45, 1.00); drop it somewhere free")
    monkeypatch.setattr(validate, "MAX_OBSTACLES", 2)
    s.add_obstacle(8.0, 6.0, 0.2, 0.2)
    s.add_obstacle(8.5, 6.0, 0.2, 0.2)
    refused(s, lambda s: s.add_obstacle(9.0, 6.0, 0.2, 0.2),
            "add_obstacle: the world holds 2 obstacles already, the most there may be "
            "(clear_obstacles to start over)")
    s.clear_obstacles()
    assert s.add_obstacle(9.0, 6.0, 0.2, 0.2) == 0


def test_the_robot_is_not_put_down_on_a_person() -> None:
    s = Session()
    person = s.sim.people[0]
    x, y = person.body.position
    refused(s, lambda s: s.set_robot_pose(x, y, 0.0),
            f"set_robot_pose: the robot at ({x:.2f}, {y:.2f}, 0.00) would overlap a person "
            f"({person.name}); pick a free pose")


def test_a_free_pose_is_accepted_and_the_robot_stays_there() -> None:
    s = Session()
    s.set_robot_pose(3.0, 2.0, -0.0)
    s.run(0.5)
    pose = s.ground_truth_pose()
    assert (round(pose.x, 6), round(pose.y, 6)) == (3.0, 2.0)


def test_seed_must_be_a_non_negative_integer() -> None:
    for seed, got in ((NAN, "nan"), (-1, "-1"), (True, "True"), ("0", "'0'")):
        start = time.monotonic()
        with pytest.raises(CommandError) as err:
            Session(seed=seed)
        assert time.monotonic() - start < FAST_S
        assert str(err.value) == f"Session: seed must be a non-negative integer, got {got}"


# --- the servers guard themselves (goals that bypass the API, from trees or scripts) -------------


def test_behavior_servers_refuse_non_finite_goals() -> None:
    s = Session()
    s.run(0.2)
    behaviors = s.nav.behavior_server.behaviors
    spin = behaviors["spin"].send_goal(SpinGoal(NAN, Duration(5)))
    back = behaviors["backup"].send_goal(DriveOnHeadingGoal(Point(NAN, 0.0, 0.0), 0.1, Duration(5)))
    before = s.ground_truth_pose()
    s.run(0.5)
    assert spin.status == GoalStatus.STATUS_ABORTED
    assert spin.result.error_code == SpinError.UNKNOWN  # was COLLISION_AHEAD
    assert spin.result.error_msg == f"spin: target_yaw {YAW}, got nan"
    assert back.status == GoalStatus.STATUS_ABORTED
    assert back.result.error_code == BackUpError.INVALID_INPUT
    assert back.result.error_msg == f"backup: target.x {XY}, got nan"
    after = s.ground_truth_pose()
    assert math.hypot(after.x - before.x, after.y - before.y) < 1e-3  # it drove back 1 m


def test_a_tree_with_a_nan_time_allowance_fails_with_the_node_and_port() -> None:
    s = Session()
    s.load_tree('<root BTCPP_format="4"><BehaviorTree ID="T">'
                '<Spin name="turn" spin_dist="1.0" time_allowance="nan"/></BehaviorTree></root>')
    start = time.monotonic()
    s.run(0.2)
    assert time.monotonic() - start < FAST_S
    assert ("CommandError: Spin 'turn': time_allowance must be a finite number within ±86400 s, "
            "got nan") in s.behavior_tree_error
    s.run(0.2)  # the loop lives


def test_a_server_that_raises_aborts_its_goal_and_the_loop_lives(caplog) -> None:
    """A NaN goal that bypasses the API (the planner raised "cannot convert float NaN to
    integer" on every step, for ever): the planner's goal is aborted with the exception's text,
    the task fails, and the next goal navigates."""
    s = Session()
    s.step(0.1)
    handle = s.bt_navigator.navigate_to_pose.send_goal(NavigateToPoseGoal(s._pose(NAN, 1.0, 0.0)))
    s._task = handle
    start = time.monotonic()
    with caplog.at_level(logging.CRITICAL, logger="core.nav.actions"):
        assert s.run_until_complete(120.0) is TaskResult.FAILED
    assert time.monotonic() - start < 30.0
    assert handle.result.error_code == 200  # ComputePathToPose UNKNOWN, the lowest code
    assert handle.result.error_msg == ('Action server failed while executing action callback: '
                                       '"ValueError: cannot convert float NaN to integer"')
    s.go_to_pose(2.5, 1.0, 0.0)
    assert s.run_until_complete(60.0) is TaskResult.SUCCEEDED


def test_cancel_recovers_a_task_whose_server_keeps_raising(monkeypatch, caplog) -> None:
    s = Session()
    s.go_to_pose(*GOAL)
    s.run(1.0)
    planner = s.nav.planner_server.planners["GridBased"]

    def broken(*args, **kwargs):
        raise OverflowError("cannot convert float infinity to integer")

    monkeypatch.setattr(planner, "create_plan", broken)
    with caplog.at_level(logging.ERROR, logger="core.nav.actions"):
        s.run(2.0)  # replanning raises in the planner: the steps go on
        assert s.current_task.is_active  # the tree retries, as it would on a planner error
        s.cancel_task()
        s.step(0.1)
    assert [r.getMessage() for r in caplog.records][:1] == [
        "compute_path_to_pose: action server failed while executing action callback"]
    assert s.get_result() is TaskResult.CANCELED
    s.run(1.0)
    assert abs(s.sim.robot.linear) < 1e-6


# --- obstacles: linear in their number --------------------------------------------------------


def test_two_thousand_obstacles_are_added_in_linear_time() -> None:
    s = Session()
    start = time.monotonic()  # 46.8 s before (every box rebuilt every lidar edge), 0.8 s after
    for i in range(2000):
        s.add_obstacle(3.0 + (i % 50) * 0.15, 5.0 + (i // 50) * 0.05, 0.04, 0.02)
    assert time.monotonic() - start < 8.0
    assert len(s.sim.static_segments) == len(s.sim._world_edges) + 4 * 2000
    s.run(0.2)
    assert len(s.obstacles()) == 2000


# --- the property: any sequence of commands, any values ----------------------------------------

HOSTILE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([NAN, INF, -INF, -0.0, 0.0, 1e308, -1e308, 1e6, 1e6 + 1, 5e-324]),
    st.integers(min_value=-(10 ** 400), max_value=10 ** 400),
    st.floats(min_value=-2.0, max_value=12.0),
    st.text(max_size=4), st.none(), st.booleans(),
)
SANE = st.floats(min_value=-1.0, max_value=12.0)  # inside the lab: goals, poses, sizes
# three values in four sane (one_of would weigh HOSTILE's seven branches against SANE's one),
# so a good share of the calls succeed and the rest carry one bad value among good ones
VALUE = st.integers(0, 3).flatmap(lambda k: HOSTILE if k == 0 else SANE)
SHORT = st.one_of(VALUE, st.floats(min_value=0.0, max_value=0.3))
POSES = st.sampled_from([HOSTILE, st.lists(st.lists(VALUE, max_size=4), max_size=2)]
                        + [st.lists(st.tuples(VALUE, VALUE, VALUE), max_size=3)] * 3).flatmap(
                            lambda strategy: strategy)
COMMANDS = {
    "go_to_pose": st.tuples(VALUE, VALUE, VALUE),
    "go_through_poses": st.tuples(POSES),
    "follow_waypoints": st.tuples(POSES),
    "spin": st.tuples(VALUE, VALUE),
    "backup": st.tuples(VALUE, VALUE, VALUE),
    "set_robot_pose": st.tuples(VALUE, VALUE, VALUE),
    "set_initial_pose": st.tuples(VALUE, VALUE, VALUE),
    "send_cmd_vel": st.tuples(VALUE, VALUE),
    "add_obstacle": st.tuples(VALUE, VALUE, VALUE, VALUE, VALUE),
    "step": st.tuples(SHORT),
    "run_until_complete": st.tuples(SHORT),
    "cancel_task": st.tuples(),
    "clear_obstacles": st.tuples(),
    "emergency_stop": st.tuples(),
}
CALLS = st.lists(st.sampled_from(sorted(COMMANDS)).flatmap(
    lambda name: COMMANDS[name].map(lambda args: (name, args))), min_size=1, max_size=8)


@pytest.fixture(scope="module")
def fuzzed() -> Session:
    return Session()


def _short(args: tuple) -> tuple:
    """Valid long durations would run for simulated hours: step and run_until_complete get
    0.3 s instead (invalid ones, 1e308 or inf, still go through)."""
    return tuple(0.3 if isinstance(a, (int, float)) and not isinstance(a, bool) and
                 0.3 < a <= validate.MAX_DURATION_S else a for a in args)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(calls=CALLS)
def test_any_command_sequence_succeeds_or_raises_command_error(fuzzed: Session, calls) -> None:
    s = fuzzed
    s.reset()
    for name, args in calls:
        if name in ("step", "run_until_complete"):
            args = _short(args)
        start = time.monotonic()
        try:
            getattr(s, name)(*args)
        except CommandError:
            pass
        assert time.monotonic() - start < FAST_S
        s.step()
        s.step(0.05)
        pose = s.ground_truth_pose()
        assert all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)), (name, args, pose)
