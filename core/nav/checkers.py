"""Goal and progress checkers with nav2_controller's semantics and parameter names.

Each checker type has its parameters as a dataclass (declared by the controller_server under
the checker's id, ``general_goal_checker.xy_goal_tolerance``). Time is never read from a clock:
:meth:`SimpleProgressChecker.check` takes the simulated time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.geometry import shortest_angular_distance
from core.messages import Path, Pose, PoseStamped, Quaternion, Time, Twist
from core.nav.geometry_utils import calculate_path_length
from core.parameters import param


def _as_pose(p: Pose | PoseStamped) -> Pose:
    return p.pose if isinstance(p, PoseStamped) else p


@dataclass
class GoalCheckerParams:
    """SimpleGoalChecker's parameters (Nav2 names and defaults)."""

    xy_goal_tolerance: float = param(0.25, "Distance to the goal within which it is reached (m)",
                                     range=(0.0, 100.0))
    yaw_goal_tolerance: float = param(0.25, "Heading error within which the goal is reached "
                                            "(rad)", range=(0.0, 2 * math.pi))
    stateful: bool = param(True, "Once within xy_goal_tolerance, check only the heading")
    path_length_tolerance: float = param(1.0, "The goal is not reached while more than this "
                                              "much path is left (m); 0: off", range=(0.0, 1e6))


@dataclass
class StoppedGoalCheckerParams(GoalCheckerParams):
    """StoppedGoalChecker's: SimpleGoalChecker's plus the stopped velocities."""

    trans_stopped_velocity: float = param(0.25, "Speed under which the robot counts as stopped "
                                                "(m/s)", range=(0.0, 100.0))
    rot_stopped_velocity: float = param(0.25, "Turn rate under which the robot counts as "
                                              "stopped (rad/s)", range=(0.0, 100.0))


class SimpleGoalChecker:
    """Goal reached when within ``xy_goal_tolerance`` and ``yaw_goal_tolerance``.

    With ``stateful``, once the position has been within tolerance only the yaw is checked
    until :meth:`reset` (so the robot may drift while turning on the spot, as in Nav2). With a
    plan given, the goal is not reached while the remaining plan is longer than
    ``path_length_tolerance`` (Nav2 main: a path looping back near its start is not done)."""

    Params = GoalCheckerParams

    def __init__(self, params: GoalCheckerParams | None = None) -> None:
        self.params = params or self.Params()
        self._check_xy = True

    def set_params(self, params: GoalCheckerParams) -> None:
        """New tolerances, used from the next check (the stateful latch is kept)."""
        self.params = params

    def reset(self) -> None:
        self._check_xy = True

    def is_goal_reached(self, query_pose: Pose | PoseStamped, goal_pose: Pose | PoseStamped,
                        velocity: Twist | None = None, transformed_global_plan: Path | None = None) -> bool:
        q, g = _as_pose(query_pose), _as_pose(goal_pose)
        if self._check_xy:
            if (transformed_global_plan is not None and self.params.path_length_tolerance > 0.0
                    and calculate_path_length(transformed_global_plan) > self.params.path_length_tolerance):
                return False
            dx = q.position.x - g.position.x
            dy = q.position.y - g.position.y
            if dx * dx + dy * dy > self.params.xy_goal_tolerance ** 2:
                return False
            if self.params.stateful:
                self._check_xy = False
        dyaw = shortest_angular_distance(q.orientation.yaw(), g.orientation.yaw())
        return abs(dyaw) < self.params.yaw_goal_tolerance  # strict, as Nav2

    def get_tolerances(self) -> tuple[Pose, Twist]:
        """(pose tolerance, velocity tolerance) as Nav2's ``getTolerances``: position.x/y carry
        the xy tolerance, orientation the yaw tolerance; velocities are unset (0 here)."""
        pose = Pose()
        pose.position.x = pose.position.y = self.params.xy_goal_tolerance
        pose.orientation = Quaternion.from_yaw(self.params.yaw_goal_tolerance)
        return pose, Twist()


class StoppedGoalChecker(SimpleGoalChecker):
    """SimpleGoalChecker that also requires the robot to have (nearly) stopped."""

    Params = StoppedGoalCheckerParams

    def is_goal_reached(self, query_pose: Pose | PoseStamped, goal_pose: Pose | PoseStamped,
                        velocity: Twist | None = None, transformed_global_plan: Path | None = None) -> bool:
        if not super().is_goal_reached(query_pose, goal_pose, velocity, transformed_global_plan):
            return False
        v = velocity or Twist()
        return (abs(v.angular.z) <= self.params.rot_stopped_velocity
                and math.hypot(v.linear.x, v.linear.y) <= self.params.trans_stopped_velocity)

    def get_tolerances(self) -> tuple[Pose, Twist]:
        pose, vel = super().get_tolerances()
        vel.linear.x = vel.linear.y = self.params.trans_stopped_velocity
        vel.angular.z = self.params.rot_stopped_velocity
        return pose, vel


@dataclass
class ProgressCheckerParams:
    """SimpleProgressChecker's parameters (Nav2 names and defaults)."""

    required_movement_radius: float = param(0.5, "Distance the robot must move within "
                                                 "movement_time_allowance (m)", range=(0.0, 100.0))
    movement_time_allowance: float = param(10.0, "Time allowed to move required_movement_radius "
                                                 "(s)", range=(0.0, 3600.0))


class SimpleProgressChecker:
    """Fails when the robot has not moved ``required_movement_radius`` from its baseline pose
    within ``movement_time_allowance`` seconds of simulated time (Nav2 SimpleProgressChecker)."""

    Params = ProgressCheckerParams

    def __init__(self, params: ProgressCheckerParams | None = None) -> None:
        self.params = params or ProgressCheckerParams()
        self._baseline: tuple[float, float] | None = None
        self._baseline_ns = 0

    def set_params(self, params: ProgressCheckerParams) -> None:
        self.params = params

    def reset(self) -> None:
        self._baseline = None

    def check(self, current_pose: Pose | PoseStamped, now: Time | int) -> bool:
        """True while progress is fine; ``now`` is simulated time (Time or nanoseconds)."""
        now_ns = now.nanoseconds() if isinstance(now, Time) else int(now)
        p = _as_pose(current_pose).position
        if self._baseline is None or self._moved_enough(p.x, p.y):
            self._baseline = (p.x, p.y)
            self._baseline_ns = now_ns
            return True
        return (now_ns - self._baseline_ns) <= self.params.movement_time_allowance * 1e9

    def _moved_enough(self, x: float, y: float) -> bool:
        assert self._baseline is not None
        return math.hypot(x - self._baseline[0], y - self._baseline[1]) > self.params.required_movement_radius
