"""Nav2's BT action and service nodes, talking to navlab's action servers (nav2_behavior_tree).

A :class:`BtActionNode` sends its goal to the server named by ``server_name`` on the first tick
and returns RUNNING until the server ends the goal: SUCCEEDED → SUCCESS, ABORTED → FAILURE
(``error_code_id`` / ``error_msg`` set from the result), CANCELED → SUCCESS, as Nav2's
BtActionNode. Halting the node cancels its goal. While waiting, ``on_wait_for_result`` may
update the goal (FollowPath resends when the blackboard path changed), which preempts the
server's running goal. Ports, defaults and outputs follow Nav2 main (a3a9704).
Service nodes (ClearEntireCostmap …) complete in the tick that calls them, as Nav2's service
nodes do when the server answers within the BT loop.
"""

from __future__ import annotations

from typing import Any

from core.bt.node import ActionNodeBase, NodeConfig, SyncActionNode
from core.bt.ports import PortInfo, input_port, output_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus
from core.messages import Duration, Goals, Path, Point, PoseStamped
from core.nav.actions import (ComputePathThroughPosesGoal, ComputePathToPoseGoal, DriveOnHeadingGoal,
                              FollowPathGoal, GoalHandle, GoalStatus, SpinGoal, WaitGoal)
from core.nav.bt_conditions import tracking_feedback_from_path
from core.nav.bt_context import NavContext, nav_context
from core.nav.smoother_server import SmoothPathGoal
from core.validate import MAX_DURATION_S, number


def seconds_input(node: ActionNodeBase, port: str) -> float:
    """A duration port in seconds. Negative values pass, as in Nav2 (a time_allowance <= 0 is
    no limit); NaN, inf or beyond ±MAX_DURATION_S raise a CommandError naming the node and
    port, so the tick fails with it and the loop runs on."""
    return number(f"{type(node).__name__} '{node.name}'", port, node.get_input(port),
                  -MAX_DURATION_S, MAX_DURATION_S, "s")


def seconds_port(node: ActionNodeBase, port: str) -> Duration:
    """:func:`seconds_input` as builtin_interfaces/Duration."""
    return Duration.from_seconds(seconds_input(node, port))


def basic_ports(server_name: str) -> list[PortInfo]:
    """Nav2's providedBasicPorts: server_name, server_timeout, error_code_id, error_msg."""
    return [input_port("server_name", server_name, "Action server name", str),
            input_port("server_timeout", None, "Action server timeout (ms)", float),
            output_port("error_code_id", None, "The action's error code"),
            output_port("error_msg", None, "The action's error message")]


class BtActionNode(ActionNodeBase):
    """Base of the Nav2 action nodes: subclasses build the goal in ``on_tick``.

    As in Nav2, an optional id port (planner_id, controller_id, ...) whose blackboard entry is
    still empty reads as "" (Nav2 ignores getInput's failure and keeps the goal's default)."""

    default_server = ""
    ports: list[PortInfo] = []

    def __init__(self, name: str, config: NodeConfig) -> None:
        super().__init__(name, config)
        self.goal: Any = None
        self.handle: GoalHandle | None = None
        self.goal_updated = False

    @classmethod
    def provided_ports(cls) -> list[PortInfo]:
        return basic_ports(cls.default_server) + list(cls.ports)

    # --- hooks -------------------------------------------------------------------------------
    def on_tick(self, ctx: NavContext) -> Any:  # pragma: no cover - interface
        """Return the goal to send."""
        raise NotImplementedError

    def on_wait_for_result(self, ctx: NavContext) -> None:
        """Called each tick while the goal runs; set ``goal_updated`` to resend ``self.goal``."""

    def on_success(self) -> NodeStatus:
        self._set_error(0, "")
        return SUCCESS

    def on_aborted(self) -> NodeStatus:
        result = self.handle.result
        self._set_error(result.error_code, result.error_msg)
        return FAILURE

    def on_cancelled(self) -> NodeStatus:
        self._set_error(0, "")
        return SUCCESS

    # --- the BtActionNode protocol -------------------------------------------------------------
    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        if self.handle is None:
            self.goal = self.on_tick(ctx)
            self._send(ctx)
            return RUNNING
        if self.handle.is_active:
            self.on_wait_for_result(ctx)
            if self.goal_updated:
                self.goal_updated = False
                self._send(ctx)
            return RUNNING
        status = self.handle.status
        if status == GoalStatus.STATUS_SUCCEEDED:
            result = self.on_success()
        elif status == GoalStatus.STATUS_CANCELED:
            result = self.on_cancelled()
        else:
            result = self.on_aborted()
        self.handle = None
        return result

    def halt(self) -> None:
        if self.handle is not None and self.handle.is_active:
            self.handle.cancel()
        self.handle = None

    def _send(self, ctx: NavContext) -> None:
        server = ctx.action_server(self.get_input("server_name"))
        self.handle = server.send_goal(self.goal)

    def _set_error(self, code: int, msg: str) -> None:
        self.set_output("error_code_id", int(code))
        self.set_output("error_msg", msg)

    def increment_recovery_count(self) -> None:
        """Nav2's number_recoveries on the blackboard (read by bt_navigator's feedback)."""
        bb = self.config.blackboard
        bb.set("number_recoveries", int(bb.get("number_recoveries", 0) or 0) + 1)


class _PathResult:
    """ComputePath*: the path output on success, an empty path otherwise (Nav2)."""

    def on_success(self) -> NodeStatus:
        self.set_output("path", self.handle.result.value)
        return BtActionNode.on_success(self)

    def on_aborted(self) -> NodeStatus:
        self.set_output("path", Path())
        return BtActionNode.on_aborted(self)

    def on_cancelled(self) -> NodeStatus:
        self.set_output("path", Path())
        return BtActionNode.on_cancelled(self)


class ComputePathToPose(_PathResult, BtActionNode):
    default_server = "compute_path_to_pose"
    ports = [input_port("goal", None, "Destination to plan to", PoseStamped),
             input_port("start", None, "Start pose of the path if overriding current robot pose",
                        PoseStamped),
             input_port("use_start", None, "Use the start pose instead of the robot's", bool),
             input_port("planner_id", "", "Mapped name to the planner plugin type to use", str),
             input_port("viapoints", None, "Viapoints (not supported by NavFn)", list),
             output_port("path", None, "Path created by ComputePathToPose node")]

    def on_tick(self, ctx: NavContext) -> ComputePathToPoseGoal:
        goal = ComputePathToPoseGoal(goal=self.get_input("goal"), planner_id=self.get_input("planner_id", ""))
        start = self.get_input("start", None)
        use_start = self.get_input("use_start", None)
        if use_start is None:
            goal.use_start = start is not None  # Nav2's legacy rule: a given start is used
        else:
            goal.use_start = bool(use_start) and start is not None
        if start is not None:
            goal.start = start
        return goal


def goals_list(value: Any) -> list[PoseStamped]:
    """Accept nav_msgs/Goals (main) or a plain list of PoseStamped (Jazzy's goals port)."""
    if isinstance(value, Goals):
        return list(value.goals)
    return list(value or [])


class ComputePathThroughPoses(_PathResult, BtActionNode):
    default_server = "compute_path_through_poses"
    ports = [input_port("goals", None, "Destinations to plan through", Goals),
             input_port("start", None, "Start pose of the path if overriding current robot pose",
                        PoseStamped),
             input_port("use_start", None, "Use the start pose instead of the robot's", bool),
             input_port("planner_id", "", "Mapped name to the planner plugin type to use", str),
             output_port("path", None, "Path created by ComputePathThroughPoses node")]

    def on_tick(self, ctx: NavContext) -> ComputePathThroughPosesGoal:
        goal = ComputePathThroughPosesGoal(goals=goals_list(self.get_input("goals")),
                                           planner_id=self.get_input("planner_id", ""))
        start = self.get_input("start", None)
        if start is not None:
            goal.start, goal.use_start = start, bool(self.get_input("use_start", True))
        return goal


class FollowPath(BtActionNode):
    default_server = "follow_path"
    ports = [input_port("path", None, "Path to follow", Path),
             input_port("controller_id", "", "", str),
             input_port("goal_checker_id", "", "", str),
             input_port("progress_checker_id", "", "", str),
             input_port("path_handler_id", "", "", str),
             output_port("tracking_feedback", None, "Tracking feedback from controller server")]

    def _read(self) -> FollowPathGoal:
        return FollowPathGoal(path=self.get_input("path"),
                              controller_id=self.get_input("controller_id", ""),
                              goal_checker_id=self.get_input("goal_checker_id", ""),
                              progress_checker_id=self.get_input("progress_checker_id", ""))

    def on_tick(self, ctx: NavContext) -> FollowPathGoal:
        return self._read()

    def on_wait_for_result(self, ctx: NavContext) -> None:
        new = self._read()
        old = self.goal
        if new.path is not old.path and new.path != old.path and new.path.poses:
            old.path = new.path
            self.goal_updated = True
        for field_name in ("controller_id", "goal_checker_id", "progress_checker_id"):
            if getattr(new, field_name) != getattr(old, field_name):
                setattr(old, field_name, getattr(new, field_name))
                self.goal_updated = True
        if self.goal_updated:
            self.goal = FollowPathGoal(old.path, old.controller_id, old.goal_checker_id,
                                       old.progress_checker_id)
        if "tracking_feedback" in self._out:  # only when the tree reads it
            robot = ctx.try_robot_pose(old.path.header.frame_id or ctx.global_frame)
            if robot is not None:
                speed, _ = ctx.robot_speed()
                self.set_output("tracking_feedback", tracking_feedback_from_path(old.path, robot, speed))


class SmoothPath(BtActionNode):
    default_server = "smooth_path"
    ports = [input_port("unsmoothed_path", None, "Path to be smoothed", Path),
             input_port("max_smoothing_duration", 3.0, "Maximum smoothing duration", float),
             input_port("check_for_collisions", False,
                        "If true collision check will be performed after smoothing", bool),
             input_port("smoother_id", "", "", str),
             output_port("smoothed_path", None, "Path smoothed by SmootherServer node"),
             output_port("smoothing_duration", None, "Time taken to smooth path"),
             output_port("was_completed", None, "True if smoothing was not interrupted by time limit")]

    def on_tick(self, ctx: NavContext) -> SmoothPathGoal:
        return SmoothPathGoal(path=self.get_input("unsmoothed_path"),
                              smoother_id=self.get_input("smoother_id", ""),
                              max_smoothing_duration=seconds_port(self, "max_smoothing_duration"),
                              check_for_collisions=self.get_input("check_for_collisions"))

    def on_success(self) -> NodeStatus:
        path, completed = self.handle.result.value
        self.set_output("smoothed_path", path)
        self.set_output("smoothing_duration", self.handle.result.total_elapsed_time.seconds())
        self.set_output("was_completed", completed)
        return super().on_success()


class Spin(BtActionNode):
    default_server = "spin"
    ports = [input_port("spin_dist", 1.57, "Spin distance", float),
             input_port("time_allowance", 10.0, "Allowed time for spinning", float),
             input_port("is_recovery", True, "True if recovery", bool),
             input_port("disable_collision_checks", False, "Disable collision checking", bool)]

    def on_tick(self, ctx: NavContext) -> SpinGoal:
        if self.get_input("is_recovery"):
            self.increment_recovery_count()
        return SpinGoal(target_yaw=self.get_input("spin_dist"),
                        time_allowance=seconds_port(self, "time_allowance"),
                        disable_collision_checks=self.get_input("disable_collision_checks"))


def drive_goal(node: BtActionNode, distance_port: str, speed_port: str) -> DriveOnHeadingGoal:
    """The DriveOnHeading / BackUp goal from the node's ports."""
    return DriveOnHeadingGoal(target=Point(node.get_input(distance_port), 0.0, 0.0),
                              speed=node.get_input(speed_port),
                              time_allowance=seconds_port(node, "time_allowance"),
                              disable_collision_checks=node.get_input("disable_collision_checks"))


class BackUp(BtActionNode):
    default_server = "backup"
    ports = [input_port("backup_dist", 0.15, "Distance to backup", float),
             input_port("backup_speed", 0.025, "Speed at which to backup", float),
             input_port("time_allowance", 10.0, "Allowed time for reversing", float),
             input_port("disable_collision_checks", False, "Disable collision checking", bool)]

    def on_tick(self, ctx: NavContext) -> DriveOnHeadingGoal:
        self.increment_recovery_count()
        return drive_goal(self, "backup_dist", "backup_speed")


class DriveOnHeading(BtActionNode):
    default_server = "drive_on_heading"
    ports = [input_port("dist_to_travel", 0.15, "Distance to travel", float),
             input_port("speed", 0.025, "Speed at which to travel", float),
             input_port("time_allowance", 10.0, "Allowed time for driving on heading", float),
             input_port("disable_collision_checks", False, "Disable collision checking", bool)]

    def on_tick(self, ctx: NavContext) -> DriveOnHeadingGoal:
        return drive_goal(self, "dist_to_travel", "speed")


class Wait(BtActionNode):
    default_server = "wait"
    ports = [input_port("wait_duration", 1.0, "Wait time", float)]

    def on_tick(self, ctx: NavContext) -> WaitGoal:
        self.increment_recovery_count()
        # Nav2's Wait node: "Wait duration is negative or zero. Setting to positive."
        return WaitGoal(time=Duration.from_seconds(abs(seconds_input(self, "wait_duration"))))


# --- service nodes -------------------------------------------------------------------------


class _ClearCostmapService(SyncActionNode):
    """nav2_msgs/srv/Clear*Costmap* called on the costmap named by the service."""

    default_service = ""
    extra_ports: list[PortInfo] = []

    @classmethod
    def provided_ports(cls) -> list[PortInfo]:
        return [input_port("service_name", cls.default_service, "Service name", str),
                input_port("server_timeout", None, "Service timeout (ms)", float),
                output_port("error_code_id", None, ""), output_port("error_msg", None, "")] \
            + list(cls.extra_ports)

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        costmap = ctx.costmap_for_service(self.get_input("service_name"))
        self.clear(costmap)
        return SUCCESS

    def clear(self, costmap) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class ClearEntireCostmap(_ClearCostmapService):
    default_service = "local_costmap/clear_entirely_local_costmap"

    def clear(self, costmap) -> None:
        costmap.clear_entirely()


class ClearCostmapAroundRobot(_ClearCostmapService):
    default_service = "local_costmap/clear_around_local_costmap"
    extra_ports = [input_port("reset_distance", 1.0, "Distance from the robot to clear", float)]

    def clear(self, costmap) -> None:
        costmap.clear_around_robot(self.get_input("reset_distance"))


class ClearCostmapExceptRegion(_ClearCostmapService):
    default_service = "local_costmap/clear_except_local_costmap"
    extra_ports = [input_port("reset_distance", 1.0, "Distance from the robot to keep", float)]

    def clear(self, costmap) -> None:
        costmap.clear_except_region(self.get_input("reset_distance"))


ACTION_NODES: dict[str, type] = {
    "ComputePathToPose": ComputePathToPose,
    "ComputePathThroughPoses": ComputePathThroughPoses,
    "FollowPath": FollowPath,
    "SmoothPath": SmoothPath,
    "Spin": Spin,
    "BackUp": BackUp,
    "DriveOnHeading": DriveOnHeading,
    "Wait": Wait,
    "ClearEntireCostmap": ClearEntireCostmap,
    "ClearCostmapAroundRobot": ClearCostmapAroundRobot,
    "ClearCostmapExceptRegion": ClearCostmapExceptRegion,
}


def register_nav2_action_nodes(factory) -> None:
    """Register the Nav2 action and service nodes on a BehaviorTreeFactory."""
    for node_id, cls in ACTION_NODES.items():
        if factory.is_registered(node_id):
            factory.unregister_builder(node_id)
        factory.register_node_type(node_id, cls)
