"""controller_server: the FollowPath action, as Nav2's controller server runs it.

At ``controller_frequency`` it takes the robot pose in the local costmap's frame (``odom``)
from TF and its velocity from the odometry topic, checks progress, asks the controller plugin
for a command, publishes it on ``/cmd_vel`` and stops when the goal checker says the path's end
is reached. A new FollowPath goal while one runs replaces the path without a stop (Nav2's
preemption). Controller exceptions are tolerated for ``failure_tolerance`` seconds (zero
velocity meanwhile), as Nav2 does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from core.messages import Header, Path, PoseStamped, Time, Twist, TwistStamped
from core.nav.actions import (ActionServer, FollowPathError, FollowPathGoal, GoalHandle, GoalStatus,
                              Result)
from core.nav.checkers import SimpleGoalChecker, SimpleProgressChecker, StoppedGoalChecker
from core.nav.controller import ControllerError, RegulatedPurePursuitController, RPPParams
from core.nav.costmap_2d import flatten_params, read_params, sub_params
from core.nav.costmap_2d_ros import Costmap2DROS
from core.tf import Buffer, TransformException
from core.tf.transforms import do_transform_pose_stamped
from core.topics import TopicBus

CONTROLLER_TYPES = ("nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController",
                    "nav2_regulated_pure_pursuit_controller/RegulatedPurePursuitController")
GOAL_CHECKERS = {"nav2_controller::SimpleGoalChecker": SimpleGoalChecker,
                 "nav2_controller::StoppedGoalChecker": StoppedGoalChecker}
PROGRESS_CHECKERS = {"nav2_controller::SimpleProgressChecker": SimpleProgressChecker}


@dataclass
class ControllerServerParams:
    controller_frequency: float = 20.0
    failure_tolerance: float = 0.0
    odom_topic: str = "/RosAria/pose"
    min_x_velocity_threshold: float = 0.0001
    min_theta_velocity_threshold: float = 0.0001


@dataclass
class FollowPathFeedback:
    distance_to_goal: float = 0.0
    speed: float = 0.0


def make_transform_pose(tf: Buffer):
    """A ``(pose, target_frame) -> PoseStamped`` function over the TF buffer (latest data)."""

    def transform_pose(pose: PoseStamped, target_frame: str) -> PoseStamped:
        if pose.header.frame_id == target_frame:
            return pose
        ts = tf.lookup_transform(target_frame, pose.header.frame_id, Time())
        return do_transform_pose_stamped(pose, ts)

    return transform_pose


class ControllerServer(ActionServer[FollowPathGoal]):
    """The ``follow_path`` action server (one component, at ``controller_frequency``)."""

    action_name = "follow_path"
    name = "controller_server"

    def __init__(self, params: Mapping[str, Any], costmap: Costmap2DROS, topics: TopicBus, tf: Buffer,
                 where: str = "controller_server") -> None:
        super().__init__()
        flat = flatten_params(params)
        self.params = read_params(ControllerServerParams,
                                  {k: v for k, v in flat.items() if "." not in k and k in
                                   ControllerServerParams.__dataclass_fields__}, where)
        self.rate_hz = self.params.controller_frequency
        self.costmap, self.topics, self.tf = costmap, topics, tf
        self.warnings: list[str] = []
        self.transform_pose = make_transform_pose(tf)
        self.controllers = {cid: self._controller(flat, cid, where)
                            for cid in flat.get("controller_plugins", ["FollowPath"])}
        self.goal_checkers = {gid: self._plugin(flat, gid, GOAL_CHECKERS, where)
                              for gid in flat.get("goal_checker_plugins", ["general_goal_checker"])}
        self.progress_checkers = {pid: self._plugin(flat, pid, PROGRESS_CHECKERS, where)
                                  for pid in flat.get("progress_checker_plugins", ["progress_checker"])}
        self._active: tuple[RegulatedPurePursuitController, Any, Any] | None = None
        self._end_pose: PoseStamped | None = None
        self._failing_since_ns: int | None = None
        self.last_cmd = Twist()

    def _controller(self, flat: dict, cid: str, where: str) -> RegulatedPurePursuitController:
        sub = sub_params(flat, cid)
        kind = str(sub.pop("plugin", CONTROLLER_TYPES[0]))
        if kind not in CONTROLLER_TYPES:
            # A user's Nav2 file (e.g. Nav2's own defaults with MPPI) still runs: RPP stands in,
            # with its defaults, and the user is told so.
            self.warnings.append(f"{where}.{cid}.plugin: {kind} is not available in navlab; "
                                 f"{CONTROLLER_TYPES[0]} runs in its place with its defaults")
            sub = {}
        sub.setdefault("controller_frequency", self.params.controller_frequency)
        params = RPPParams.from_params(sub, f"{where}.{cid}")
        return RegulatedPurePursuitController(self.costmap.layered, params, self.transform_pose)

    @staticmethod
    def _plugin(flat: dict, pid: str, kinds: dict, where: str) -> Any:
        sub = sub_params(flat, pid)
        kind = str(sub.pop("plugin", next(iter(kinds))))
        cls = kinds.get(kind.replace("/", "::"))
        if cls is None:
            raise ValueError(f"{where}.{pid}.plugin: expected one of {sorted(kinds)}, got {kind!r}")
        return cls.from_params(sub, f"{where}.{pid}")

    @staticmethod
    def _pick(plugins: dict, wanted: str, what: str) -> Any:
        if not wanted and len(plugins) == 1:
            return next(iter(plugins.values()))
        if wanted not in plugins:
            raise KeyError(f"{what} '{wanted}' is not one of {sorted(plugins)}")
        return plugins[wanted]

    # --- the action ---------------------------------------------------------------------------

    def start(self, handle: GoalHandle[FollowPathGoal], now_ns: int) -> Result | None:
        goal = handle.goal
        try:
            controller = self._pick(self.controllers, goal.controller_id, "controller")
            goal_checker = self._pick(self.goal_checkers, goal.goal_checker_id, "goal checker")
            progress = self._pick(self.progress_checkers, goal.progress_checker_id, "progress checker")
        except KeyError as exc:
            return Result(FollowPathError.INVALID_CONTROLLER, str(exc.args[0]))
        self._active = (controller, goal_checker, progress)
        goal_checker.reset()
        progress.reset()
        controller.reset()
        return self._set_path(goal.path)

    def preempt(self, running: GoalHandle, new: GoalHandle, now_ns: int) -> bool:
        """A new path while following one: the old goal ends ABORTED (as Nav2's
        accept_pending_goal does) and the new one carries on without stopping the robot."""
        if new.goal.controller_id != running.goal.controller_id:
            return False
        self._finish(running, Result(error_msg="preempted by a new path"), GoalStatus.STATUS_ABORTED)
        self.current = new
        new.status = GoalStatus.STATUS_EXECUTING
        new.started_ns = running.started_ns
        error = self._set_path(new.goal.path)
        if error is not None:
            self._end(new, self._stop(error), now_ns)
        return True

    def _set_path(self, path: Path) -> Result | None:
        if not path.poses:
            return Result(FollowPathError.INVALID_PATH, "Path is empty.")
        controller = self._active[0]
        try:
            controller.set_plan(path)
        except ControllerError as exc:
            return Result(exc.error_code, str(exc))
        self._end_pose = path.poses[-1]
        return None

    def cycle(self, handle: GoalHandle[FollowPathGoal], now_ns: int) -> Result | None:
        controller, goal_checker, progress = self._active
        try:
            pose = self._robot_pose()
        except TransformException as exc:
            return self._stop(Result(FollowPathError.TF_ERROR, f"Failed to obtain robot pose: {exc}"))
        if not progress.check(pose, now_ns):
            return self._stop(Result(FollowPathError.FAILED_TO_MAKE_PROGRESS, "Failed to make progress"))
        velocity = self._robot_velocity()
        try:
            end = self.transform_pose(self._end_pose, self.costmap.global_frame)
        except TransformException as exc:
            return self._stop(Result(FollowPathError.TF_ERROR, str(exc)))
        if goal_checker.is_goal_reached(pose, end, velocity):
            return self._stop(Result())
        try:
            cmd = controller.compute_velocity_commands(pose, velocity, goal_checker)
            self._failing_since_ns = None
        except ControllerError as exc:
            tolerance = self.params.failure_tolerance
            if self._failing_since_ns is None:
                self._failing_since_ns = now_ns
            if tolerance == 0.0 or (tolerance > 0.0 and now_ns - self._failing_since_ns > tolerance * 1e9):
                return self._stop(Result(exc.error_code, str(exc)))
            cmd = TwistStamped()
        self._publish(cmd.twist)
        dx = end.pose.position.x - pose.pose.position.x
        dy = end.pose.position.y - pose.pose.position.y
        handle.feedback = FollowPathFeedback((dx * dx + dy * dy) ** 0.5, velocity.linear.x)
        return None

    def on_cancel(self, handle: GoalHandle) -> None:
        self._publish(Twist())

    def _stop(self, result: Result) -> Result:
        self._publish(Twist())
        return result

    def _publish(self, twist: Twist) -> None:
        self.last_cmd = twist
        self.topics.publish("/cmd_vel", twist, self.name)

    def _robot_pose(self) -> PoseStamped:
        pose = self.costmap.robot_pose()
        return PoseStamped(header=Header(frame_id=self.costmap.global_frame), pose=pose.to_pose())

    def _robot_velocity(self) -> Twist:
        odom = self.topics.latest(self.params.odom_topic)
        return odom.twist.twist if odom is not None else Twist()
