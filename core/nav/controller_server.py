"""controller_server: the FollowPath action, as Nav2's controller server runs it.

At ``controller_frequency`` it takes the robot pose in the local costmap's frame (``odom``)
from TF and its velocity from the odometry topic, checks progress, asks the controller plugin
for a command, publishes it on ``/cmd_vel`` and stops when the goal checker says the path's end
is reached. A new FollowPath goal while one runs replaces the path without a stop (Nav2's
preemption). Controller exceptions are tolerated for ``failure_tolerance`` seconds (zero
velocity meanwhile), as Nav2 does.

Every cycle while following it publishes what RViz shows of Nav2's RPP: ``/local_plan``
(nav_msgs/Path: the arc the controller checked for collisions, in the local costmap's frame)
and ``/lookahead_point`` (geometry_msgs/PointStamped: the carrot, in the robot's base frame).

The node ``/controller_server`` declares its parameters and its plugins' (``FollowPath.*``,
``general_goal_checker.*``, ``progress_checker.*``); controllers, goal checkers, progress
checkers and path handlers are loaded through :data:`CONTROLLERS`, :data:`GOAL_CHECKERS`,
:data:`PROGRESS_CHECKERS` and :data:`PATH_HANDLERS`. Live sets take effect on the next cycle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from core.io.params import ParameterSet
from core.messages import (Header, Path, Point, PointStamped, Pose, PoseStamped, Quaternion, Time,
                           Twist, TwistStamped)
from core.nav.actions import (ActionServer, FollowPathError, FollowPathGoal, GoalHandle, GoalStatus,
                              Result)
from core.nav.checkers import SimpleGoalChecker, SimpleProgressChecker, StoppedGoalChecker
from core.nav.controller import ControllerError, RegulatedPurePursuitController
from core.nav.costmap_2d_ros import Costmap2DROS
from core.nav.node_utils import (NodeParameterGroups, declare_common, declare_plugin, finish,
                                 load_plugin, parameter_set, stand_in_prefixes)
from core.parameters import NodeParameters, param
from core.plugins import ClassLoader, LoadedPlugin
from core.tf import Buffer, TransformException
from core.topics import TopicBus

RPP = "nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController"

CONTROLLERS: ClassLoader = ClassLoader("nav2_core::Controller", "controller")
CONTROLLERS.register(RPP, RegulatedPurePursuitController)
for _type in ("nav2_mppi_controller::MPPIController", "dwb_core::DWBLocalPlanner",
              "nav2_rotation_shim_controller::RotationShimController",
              "nav2_graceful_controller::GracefulController"):
    CONTROLLERS.stand_in(_type, RPP)

GOAL_CHECKERS: ClassLoader = ClassLoader("nav2_core::GoalChecker", "goal checker")
GOAL_CHECKERS.register("nav2_controller::SimpleGoalChecker", SimpleGoalChecker)
GOAL_CHECKERS.register("nav2_controller::StoppedGoalChecker", StoppedGoalChecker)

PROGRESS_CHECKERS: ClassLoader = ClassLoader("nav2_core::ProgressChecker", "progress checker")
PROGRESS_CHECKERS.register("nav2_controller::SimpleProgressChecker", SimpleProgressChecker)
PROGRESS_CHECKERS.stand_in("nav2_controller::PoseProgressChecker", "nav2_controller::SimpleProgressChecker")

# Nav2 main's path handlers prune and check the plan before the controller; navlab's RPP
# prunes the plan itself, so a FeasiblePathHandler is left out (with a warning).
PATH_HANDLERS: ClassLoader = ClassLoader("nav2_core::PathHandler", "path handler")
PATH_HANDLERS.stand_in("nav2_controller::FeasiblePathHandler", None)

DEFAULT_TYPES = {"controller_plugins": RPP,
                 "goal_checker_plugins": "nav2_controller::SimpleGoalChecker",
                 "progress_checker_plugins": "nav2_controller::SimpleProgressChecker",
                 "path_handler_plugins": "nav2_controller::FeasiblePathHandler"}


@dataclass
class ControllerServerParams:
    """controller_server's own parameters (Nav2 names; navlab's default odometry topic)."""

    controller_frequency: float = param(20.0, "Rate of the control loop (Hz)", range=(0.1, 100.0))
    failure_tolerance: float = param(0.0, "How long the controller may fail before the goal is "
                                          "aborted (s); 0: at once, -1: never",
                                     range=(-1.0, 3600.0))
    odom_topic: str = param("/RosAria/pose", "Odometry topic the robot's velocity is read from",
                            read_only=True)
    min_x_velocity_threshold: float = param(0.0001, "Odometry x speeds below this count as 0 (m/s)",
                                            range=(0.0, 10.0))
    min_y_velocity_threshold: float = param(0.0001, "Odometry y speeds below this count as 0 (m/s)",
                                            range=(0.0, 10.0))
    min_theta_velocity_threshold: float = param(0.0001, "Odometry turn rates below this count as "
                                                        "0 (rad/s)", range=(0.0, 10.0))
    controller_plugins: list[str] = param(["FollowPath"], "Controller ids; each one's type is "
                                                          "<id>.plugin", read_only=True)
    goal_checker_plugins: list[str] = param(["general_goal_checker"], "Goal checker ids",
                                            read_only=True)
    progress_checker_plugins: list[str] = param(["progress_checker"], "Progress checker ids",
                                                read_only=True)
    path_handler_plugins: list[str] = param([], "Path handler ids (Nav2 main); navlab's "
                                                "controller prunes the plan itself and leaves "
                                                "them out", read_only=True)


@dataclass
class FollowPathFeedback:
    distance_to_goal: float = 0.0
    speed: float = 0.0


def _threshold(value: float, threshold: float) -> float:
    return 0.0 if abs(value) < threshold else value


class ControllerServer(ActionServer[FollowPathGoal]):
    """The ``follow_path`` action server (one component, at ``controller_frequency``)."""

    action_name = "follow_path"
    name = "controller_server"

    def __init__(self, params: Mapping[str, Any] | ParameterSet | None, costmap: Costmap2DROS,
                 topics: TopicBus, tf: Buffer, where: str = "controller_server") -> None:
        super().__init__()
        self.parameters = NodeParameters("/controller_server")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.params: ControllerServerParams = groups.declare(ControllerServerParams, block,
                                                             apply=self._apply)
        self.rate_hz = self.params.controller_frequency
        self.costmap, self.topics, self.tf = costmap, topics, tf
        loaded: list[tuple[str, LoadedPlugin]] = []
        self.controllers = {cid: self._controller(groups, block, cid, loaded)
                            for cid in self.params.controller_plugins}
        self.goal_checkers = {gid: self._checker(groups, block, gid, GOAL_CHECKERS,
                                                 "goal_checker_plugins", loaded)
                              for gid in self.params.goal_checker_plugins}
        self.progress_checkers = {pid: self._checker(groups, block, pid, PROGRESS_CHECKERS,
                                                     "progress_checker_plugins", loaded)
                                  for pid in self.params.progress_checker_plugins}
        for hid in self.params.path_handler_plugins:
            loaded.append((hid, self._load(block, hid, PATH_HANDLERS, "path_handler_plugins")))
        finish(self.parameters, block, stand_in_prefixes(loaded), self.warnings)
        self._active: tuple[RegulatedPurePursuitController, Any, Any] | None = None
        self._end_pose: PoseStamped | None = None
        self._failing_since_ns: int | None = None
        self.last_cmd = Twist()

    def transform_pose(self, pose: PoseStamped, target_frame: str) -> PoseStamped:
        """``pose`` in ``target_frame`` at the latest transform (tf2 ``Buffer.transform``)."""
        return self.tf.transform(pose, target_frame, Time())

    def _load(self, block: ParameterSet, pid: str, loader: ClassLoader, list_name: str) -> LoadedPlugin:
        return load_plugin(self.parameters, loader, block, pid, DEFAULT_TYPES[list_name], list_name,
                           self.warnings)

    def _controller(self, groups: NodeParameterGroups, block: ParameterSet, cid: str,
                    loaded: list) -> RegulatedPurePursuitController:
        plugin = self._load(block, cid, CONTROLLERS, "controller_plugins")
        loaded.append((cid, plugin))
        cls = plugin.factory
        controller = cls(self.costmap.layered, None, self.transform_pose, self.params.controller_frequency)
        controller.set_params(declare_plugin(groups, plugin, block, cid, cls.Params, self.warnings,
                                             check=cls.Params.problem,
                                             apply=lambda old, new: controller.set_params(new)))
        return controller

    def _checker(self, groups: NodeParameterGroups, block: ParameterSet, pid: str,
                 loader: ClassLoader, list_name: str, loaded: list) -> Any:
        plugin = self._load(block, pid, loader, list_name)
        loaded.append((pid, plugin))
        checker = plugin.factory()
        checker.set_params(declare_plugin(groups, plugin, block, pid, checker.Params, self.warnings,
                                          apply=lambda old, new: checker.set_params(new)))
        return checker

    def _apply(self, old: ControllerServerParams, new: ControllerServerParams) -> None:
        """The loop's rate (the scheduler picks up ``rate_hz`` at the next cycle) and the
        controllers' time step follow ``controller_frequency``."""
        self.params = new
        self.rate_hz = new.controller_frequency
        for controller in self.controllers.values():
            controller.controller_frequency = new.controller_frequency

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
            self._publish_local_plan(controller, Time.from_nanoseconds(now_ns))
        except ControllerError as exc:
            self._publish_local_plan(controller, Time.from_nanoseconds(now_ns))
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
        self.topics.publish("/local_plan", Path(header=Header(frame_id=self.costmap.global_frame)),
                            self.name)
        return result

    def _publish_local_plan(self, controller: RegulatedPurePursuitController, stamp: Time) -> None:
        """``/local_plan`` (the checked arc, local costmap frame) and ``/lookahead_point`` (the
        carrot, robot base frame), as Nav2's RPP publishes them every cycle."""
        frame = self.costmap.global_frame
        poses = [PoseStamped(Header(stamp, frame), Pose(Point(x, y, 0.0), Quaternion.from_yaw(yaw)))
                 for x, y, yaw in controller.local_trajectory]  # positional: 20 Hz, ~10 poses
        self.topics.publish("/local_plan", Path(header=Header(stamp=stamp, frame_id=frame), poses=poses),
                            self.name)
        if controller.carrot is not None:
            carrot = PointStamped(header=Header(stamp=stamp, frame_id=self.costmap.robot_base_frame),
                                  point=Point(controller.carrot[0], controller.carrot[1], 0.0))
            self.topics.publish("/lookahead_point", carrot, self.name)

    def _publish(self, twist: Twist) -> None:
        self.last_cmd = twist
        self.topics.publish("/cmd_vel", twist, self.name)

    def _robot_pose(self) -> PoseStamped:
        pose = self.costmap.robot_pose()
        return PoseStamped(header=Header(frame_id=self.costmap.global_frame), pose=pose.to_pose())

    def _robot_velocity(self) -> Twist:
        """The odometry's twist, speeds under the ``min_*_velocity_threshold`` set to 0 (Nav2
        ``getThresholdedTwist``)."""
        odom = self.topics.latest(self.params.odom_topic)
        if odom is None:
            return Twist()
        p, t = self.params, odom.twist.twist
        out = Twist()
        out.linear.x = _threshold(t.linear.x, p.min_x_velocity_threshold)
        out.linear.y = _threshold(t.linear.y, p.min_y_velocity_threshold)
        out.angular.z = _threshold(t.angular.z, p.min_theta_velocity_threshold)
        return out
