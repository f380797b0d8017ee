"""behavior_server: Spin, BackUp, DriveOnHeading and Wait, as nav2_behaviors runs them.

Each behavior is an action server cycling at ``cycle_frequency``: it reads the robot pose in
``local_frame`` (odom) from TF, publishes ``/cmd_vel``, and checks the motion it is about to make
for collisions by forward-simulating it over ``simulate_ahead_time`` on the local costmap with
the robot footprint (Nav2's CostmapTopicCollisionChecker: a footprint cell at lethal or unknown
cost is a collision). Nav2's loop quirks are kept: Spin's look-ahead stops once it has
simulated as far as the robot has already turned, so the first cycle of a spin is not checked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from core.geometry import Pose2D, normalize_angle
from core.io.params import ParameterSet
from core.messages import Time, Twist, Vector3
from core.nav.actions import (ActionServer, BackUpError, DriveOnHeadingError, DriveOnHeadingGoal,
                              GoalHandle, Result, SpinError, SpinGoal, WaitError, WaitGoal)
from core.nav.costmap_2d_ros import Costmap2DROS
from core.nav.footprint import in_collision
from core.nav.node_utils import (NodeParameterGroups, at_most, declare_common, declare_plugin,
                                 finish, load_plugin, parameter_set, stand_in_prefixes)
from core.parameters import NodeParameters, param
from core.plugins import ClassLoader
from core.tf import Buffer, TransformException
from core.topics import TopicBus
from core.validate import CommandError, angle, coordinate, speed


@dataclass
class BehaviorServerParams:
    """behavior_server's parameters (Nav2 names; the rotation limits are Spin's, declared on the
    node as Nav2 does)."""

    cycle_frequency: float = param(10.0, "Rate of every behavior's loop (Hz)", range=(0.1, 100.0))
    local_frame: str = param("odom", "Frame the behaviors move in", read_only=True)
    global_frame: str = param("map", "Global frame", read_only=True)
    robot_base_frame: str = param("base_link", "The robot's base frame", read_only=True)
    transform_tolerance: float = param(0.1, "TF tolerance (s)", range=(0.0, 100.0))
    simulate_ahead_time: float = param(2.0, "How far ahead a motion is checked for collisions (s)",
                                       range=(0.0, 100.0))
    max_rotational_vel: float = param(1.0, "Spin: top turn rate (rad/s)", range=(0.0, 100.0))
    min_rotational_vel: float = param(0.4, "Spin: lowest turn rate (rad/s)", range=(0.0, 100.0),
                                      constraints="min_rotational_vel <= max_rotational_vel")
    rotational_acc_lim: float = param(3.2, "Spin: angular acceleration limit (rad/s²)",
                                      range=(0.001, 100.0))
    local_costmap_topic: str = param("local_costmap/costmap_raw", "Nav2's costmap topic for the "
                                     "collision checks; navlab's behaviors read the local costmap "
                                     "node directly", read_only=True)
    global_costmap_topic: str = param("global_costmap/costmap_raw", "Nav2's global costmap topic "
                                      "(not used by navlab's behaviors)", read_only=True)
    local_footprint_topic: str = param("local_costmap/published_footprint", "Nav2's footprint "
                                       "topic; navlab's behaviors read the local costmap's "
                                       "footprint directly", read_only=True)
    global_footprint_topic: str = param("global_costmap/published_footprint", "Nav2's global "
                                        "footprint topic (not used by navlab's behaviors)",
                                        read_only=True)
    behavior_plugins: list[str] = param(["spin", "backup", "drive_on_heading", "wait"],
                                        "Behavior ids; each one's type is <id>.plugin, each is its "
                                        "own action server", read_only=True)

    def problem(self) -> tuple[str, str] | None:
        return at_most("min_rotational_vel", self.min_rotational_vel, "max_rotational_vel",
                       self.max_rotational_vel)


@dataclass
class DriveParams:
    """Per-behavior parameters of DriveOnHeading and BackUp (Nav2 names and defaults)."""

    acceleration_limit: float = param(2.5, "Speed-up limit (m/s²)", range=(0.001, 100.0))
    deceleration_limit: float = param(-2.5, "Slow-down limit (m/s², negative)",
                                      range=(-100.0, -0.001))
    minimum_speed: float = param(0.10, "Lowest commanded speed (m/s)", range=(0.0, 10.0))


class _Behavior(ActionServer):
    """Shared plumbing: pose lookup, cmd_vel, collision checks, time allowance."""

    error_codes: Any = SpinError

    def __init__(self, name: str, server: "BehaviorServer") -> None:
        super().__init__()
        self.name = f"behavior_server/{name}"
        self.action_name = name
        self.server = server
        self.rate_hz = server.params.cycle_frequency
        self._end_ns = 0
        self._allowance_ns = 0

    @property
    def unknown_error_code(self) -> int:
        return int(self.error_codes.UNKNOWN)

    def pose(self) -> Pose2D:
        p = self.server.params
        t = self.server.tf.lookup_transform(p.local_frame, p.robot_base_frame, Time())
        return Pose2D.from_transform(t.transform)

    def publish(self, linear: float, angular: float) -> None:
        self.server.topics.publish("/cmd_vel", Twist(linear=Vector3(linear, 0.0, 0.0),
                                                     angular=Vector3(0.0, 0.0, angular)), "behavior_server")

    def stop(self, result: Result) -> Result:
        self.publish(0.0, 0.0)
        return result

    def on_cancel(self, handle: GoalHandle) -> None:
        self.publish(0.0, 0.0)

    def collision_free(self, pose: Pose2D) -> bool:
        costmap = self.server.costmap
        return not in_collision(costmap.costmap, pose.x, pose.y, pose.yaw, costmap.footprint, True)

    def set_allowance(self, seconds: float, now_ns: int) -> None:
        self._allowance_ns = int(seconds * 1e9)
        self._end_ns = now_ns + self._allowance_ns

    def timed_out(self, now_ns: int) -> bool:
        return self._allowance_ns > 0 and now_ns > self._end_ns


class Spin(_Behavior):
    error_codes = SpinError

    def start(self, handle: GoalHandle[SpinGoal], now_ns: int) -> Result | None:
        try:  # Nav2 takes any target; a NaN one would spin on with every check false
            angle(self.action_name, "target_yaw", handle.goal.target_yaw)
        except CommandError as exc:
            return Result(SpinError.UNKNOWN, str(exc))
        try:
            self._prev_yaw = self.pose().yaw
        except TransformException:
            return Result(SpinError.TF_ERROR, "Current robot pose is not available.")
        self._relative_yaw = 0.0
        self.set_allowance(handle.goal.time_allowance.seconds(), now_ns)
        return None

    def cycle(self, handle: GoalHandle[SpinGoal], now_ns: int) -> Result | None:
        goal, p = handle.goal, self.server.params
        if self.timed_out(now_ns):
            return self.stop(Result(SpinError.TIMEOUT,
                                    "Exceeded time allowance before reaching the Spin goal - Exiting Spin"))
        try:
            pose = self.pose()
        except TransformException:
            return self.stop(Result(SpinError.TF_ERROR, "Current robot pose is not available."))
        self._relative_yaw += normalize_angle(pose.yaw - self._prev_yaw)
        self._prev_yaw = pose.yaw
        handle.feedback = self._relative_yaw  # angular_distance_traveled
        remaining = abs(goal.target_yaw) - abs(self._relative_yaw)
        if remaining < 1e-6:
            return self.stop(Result())
        vel = math.sqrt(2.0 * p.rotational_acc_lim * remaining)
        vel = math.copysign(min(max(vel, p.min_rotational_vel), p.max_rotational_vel), goal.target_yaw)
        if not goal.disable_collision_checks and not self._spin_free(pose, vel):
            return self.stop(Result(SpinError.COLLISION_AHEAD, "Collision Ahead - Exiting Spin"))
        self.publish(0.0, vel)
        return None

    def _spin_free(self, pose: Pose2D, vel: float) -> bool:
        p = self.server.params
        for k in range(int(p.cycle_frequency * p.simulate_ahead_time)):
            change = vel * (k / p.cycle_frequency)
            if abs(self._relative_yaw) - abs(change) <= 0.0:  # Nav2's loop bound, kept as is
                break
            if not self.collision_free(Pose2D(pose.x, pose.y, pose.yaw + change)):
                return False
        return True


class DriveOnHeading(_Behavior):
    """Drive straight for ``target.x`` metres at ``speed`` (both signed alike)."""

    error_codes = DriveOnHeadingError
    behavior_label = "DriveOnHeading"

    def __init__(self, name: str, server: "BehaviorServer", params: DriveParams) -> None:
        super().__init__(name, server)
        self.drive = params

    def finite_goal(self, goal: DriveOnHeadingGoal) -> Result | None:
        """INVALID_INPUT unless target.x and speed are finite and sane (NaN drove 1 m)."""
        try:
            coordinate(self.action_name, "target.x", goal.target.x)
            speed(self.action_name, "speed", goal.speed)
        except CommandError as exc:
            return Result(self.error_codes.INVALID_INPUT, str(exc))
        return None

    def check_goal(self, goal: DriveOnHeadingGoal) -> tuple[float, float] | Result:
        if goal.target.y != 0.0 or goal.target.z != 0.0:
            return Result(self.error_codes.INVALID_INPUT,
                          "DrivingOnHeading in Y and Z not supported, will only move in X.")
        invalid = self.finite_goal(goal)
        if invalid is not None:
            return invalid
        if (goal.target.x > 0.0) != (goal.speed > 0.0):
            return Result(self.error_codes.INVALID_INPUT, "Speed and command sign did not match")
        return goal.target.x, goal.speed

    def start(self, handle: GoalHandle[DriveOnHeadingGoal], now_ns: int) -> Result | None:
        checked = self.check_goal(handle.goal)
        if isinstance(checked, Result):
            return checked
        self._x, self._speed = checked
        self._last_vel: float | None = None
        self.set_allowance(handle.goal.time_allowance.seconds(), now_ns)
        try:
            self._initial = self.pose()
        except TransformException:
            return Result(self.error_codes.TF_ERROR, "Initial robot pose is not available.")
        return None

    def cycle(self, handle: GoalHandle[DriveOnHeadingGoal], now_ns: int) -> Result | None:
        d, f = self.drive, self.server.params.cycle_frequency
        if self.timed_out(now_ns):
            return self.stop(Result(self.error_codes.TIMEOUT,
                                    f"Exceeded time allowance before reaching the {self.behavior_label} "
                                    f"goal - Exiting {self.behavior_label}"))
        try:
            pose = self.pose()
        except TransformException:
            return self.stop(Result(self.error_codes.TF_ERROR, "Current robot pose is not available."))
        distance = math.hypot(self._initial.x - pose.x, self._initial.y - pose.y)
        handle.feedback = distance  # distance_traveled
        if distance >= abs(self._x):
            return self.stop(Result())
        current = self._last_vel or 0.0
        forward = self._speed > 0.0
        if forward:
            lo, hi = current + d.deceleration_limit / f, current + d.acceleration_limit / f
        else:
            lo, hi = current - d.acceleration_limit / f, current - d.deceleration_limit / f
        v = min(max(self._speed, lo), hi)
        stop_vel = math.sqrt(-2.0 * d.deceleration_limit * (abs(self._x) - distance))
        if stop_vel < abs(v):
            v = stop_vel if forward else -stop_vel
        if abs(v) < d.minimum_speed:
            v = d.minimum_speed if forward else -d.minimum_speed
        if not handle.goal.disable_collision_checks and not self._drive_free(pose, v, distance):
            return self.stop(Result(self.error_codes.COLLISION_AHEAD,
                                    f"Collision Ahead - Exiting {self.behavior_label}"))
        self._last_vel = v
        self.publish(v, 0.0)
        return None

    def _drive_free(self, pose: Pose2D, v: float, distance: float) -> bool:
        p = self.server.params
        remaining = abs(self._x) - distance
        for k in range(int(p.cycle_frequency * p.simulate_ahead_time)):
            change = v * (k / p.cycle_frequency)
            if remaining - abs(change) <= 0.0:
                break
            probe = Pose2D(pose.x + change * math.cos(pose.yaw), pose.y + change * math.sin(pose.yaw), pose.yaw)
            if not self.collision_free(probe):
                return False
        return True


class BackUp(DriveOnHeading):
    """DriveOnHeading backwards: the target and speed are taken as magnitudes, reversed."""

    error_codes = BackUpError
    behavior_label = "BackUp"

    def check_goal(self, goal: DriveOnHeadingGoal) -> tuple[float, float] | Result:
        if goal.target.y != 0.0 or goal.target.z != 0.0:
            return Result(BackUpError.INVALID_INPUT, "Backing up in Y and Z not supported, will only move in X.")
        invalid = self.finite_goal(goal)
        if invalid is not None:
            return invalid
        return -abs(goal.target.x), -abs(goal.speed)


class Wait(_Behavior):
    error_codes = WaitError

    def start(self, handle: GoalHandle[WaitGoal], now_ns: int) -> Result | None:
        self._until_ns = now_ns + handle.goal.time.nanoseconds()
        return None

    def cycle(self, handle: GoalHandle[WaitGoal], now_ns: int) -> Result | None:
        left = self._until_ns - now_ns
        handle.feedback = max(0.0, left * 1e-9)  # time_left
        return Result() if left <= 0 else None


BEHAVIORS: ClassLoader = ClassLoader("nav2_core::Behavior", "behavior")
BEHAVIORS.register("nav2_behaviors::Spin", Spin)
BEHAVIORS.register("nav2_behaviors::BackUp", BackUp)
BEHAVIORS.register("nav2_behaviors::DriveOnHeading", DriveOnHeading)
BEHAVIORS.register("nav2_behaviors::Wait", Wait)
BEHAVIORS.stand_in("nav2_behaviors::AssistedTeleop", None)

DEFAULT_BEHAVIOR_TYPES = {"spin": "nav2_behaviors::Spin", "backup": "nav2_behaviors::BackUp",
                          "drive_on_heading": "nav2_behaviors::DriveOnHeading",
                          "wait": "nav2_behaviors::Wait",
                          "assisted_teleop": "nav2_behaviors::AssistedTeleop"}


class BehaviorServer:
    """Holds the behaviors named in ``behavior_plugins``, each its own action server; the node
    ``/behavior_server`` declares their parameters (``backup.acceleration_limit``)."""

    name = "behavior_server"

    def __init__(self, params: Mapping[str, Any] | ParameterSet | None, costmap: Costmap2DROS,
                 topics: TopicBus, tf: Buffer, where: str = "behavior_server") -> None:
        self.parameters = NodeParameters("/behavior_server")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.params: BehaviorServerParams = groups.declare(
            BehaviorServerParams, block, check=BehaviorServerParams.problem, apply=self._apply)
        self.costmap, self.topics, self.tf = costmap, topics, tf
        self.behaviors: dict[str, _Behavior] = {}
        loaded = []
        for name in self.params.behavior_plugins:
            plugin = load_plugin(self.parameters, BEHAVIORS, block, name,
                                 DEFAULT_BEHAVIOR_TYPES.get(name, ""), "behavior_plugins", self.warnings)
            loaded.append((name, plugin))
            if plugin.factory is None:
                continue
            self.behaviors[name] = self._make(groups, block, plugin, name)
        finish(self.parameters, block, stand_in_prefixes(loaded), self.warnings)

    def _make(self, groups: NodeParameterGroups, block: ParameterSet, plugin: Any, name: str) -> _Behavior:
        cls = plugin.factory
        if not issubclass(cls, DriveOnHeading):
            return cls(name, self)
        behavior = cls(name, self, DriveParams())
        behavior.drive = declare_plugin(groups, plugin, block, name, DriveParams, self.warnings,
                                        apply=lambda old, new: setattr(behavior, "drive", new))
        return behavior

    def _apply(self, old: BehaviorServerParams, new: BehaviorServerParams) -> None:
        """New limits apply from the next cycle; a new ``cycle_frequency`` changes every
        behavior's rate (picked up at its next cycle)."""
        self.params = new
        for behavior in self.behaviors.values():
            behavior.rate_hz = new.cycle_frequency

    def components(self) -> list[_Behavior]:
        return list(self.behaviors.values())
