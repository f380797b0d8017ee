"""Nav2 condition nodes (nav2_behavior_tree/plugins/condition, Nav2 main a3a9704), plus the
small nav2_util helpers (path length, integrated-distance search, robot pose) the other node
modules share.

Each node reaches TF, topics and the costmaps through the :class:`NavContext` on the
blackboard (``nav_context(self)``), looked up at tick time so a tree can be built and
validated without navigation. Where Nav2 runs a subscription on its own executor, the node
here polls the session's topics at tick time; the message seen is the same, since the BT
ticks at least as fast as those topics publish.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Sequence

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.geometry import Pose2D
from core.messages import Header, Path, PoseStamped, Time
from core.nav.actions import (ComputePathThroughPosesError, ComputePathToPoseError,
                              FollowPathError)
from core.nav.bt_context import NavContext, nav_context
from core.nav.bt_conversions import IntList, TrackingFeedback
from core.tf import TransformException

# --- nav2_util helpers -------------------------------------------------------------------------


def xy_distance(a: PoseStamped, b: PoseStamped) -> float:
    """nav2_util euclidean_distance (2D) between two poses."""
    pa, pb = a.pose.position, b.pose.position
    return math.hypot(pa.x - pb.x, pa.y - pb.y)


def path_length(poses: Sequence[PoseStamped], start: int = 0) -> float:
    """nav2_util calculate_path_length from index ``start``."""
    return sum(xy_distance(poses[i], poses[i + 1]) for i in range(start, len(poses) - 1))


def first_after_integrated_distance(poses: Sequence[PoseStamped], begin: int, end: int,
                                    distance: float, step: int = 1) -> int:
    """Index of the first pose (walking from ``begin`` towards ``end``, ``step`` ±1) whose
    integrated distance from ``begin`` exceeds ``distance``; ``end`` if none does."""
    if begin == end:
        return end
    total = 0.0
    i = begin
    while i + step != end:
        total += xy_distance(poses[i], poses[i + step])
        if total > distance:
            return i + step
        i += step
    return end


def closest_index(poses: Sequence[PoseStamped], begin: int, end: int, key) -> int:
    """nav2_util min_by: the index in [begin, end) with the smallest ``key`` (the last of
    equal minima, as Nav2's ``<=``); ``end`` when the range is empty."""
    best, best_i = math.inf, end
    for i in range(begin, end):
        d = key(poses[i])
        if d <= best:
            best, best_i = d, i
    return best_i


def frame_port(node, ctx: NavContext, port: str) -> str:
    """BT::deconflictPortAndParamFrame: the port if set and non-empty, else the navigator's
    parameter (``global_frame`` / ``robot_base_frame``)."""
    value = node.get_input(port, None) if node.has_input(port) else None
    if value:
        return value
    return getattr(ctx, port)


def current_pose(ctx: NavContext, global_frame: str, base_frame: str) -> PoseStamped | None:
    """nav2_util::getCurrentPose: the ``base_frame`` origin in ``global_frame`` from the latest
    TF, or None when the transform is not available."""
    try:
        t = ctx.tf.lookup_transform(global_frame, base_frame, Time())
    except TransformException:
        return None
    return PoseStamped(Header(stamp=t.header.stamp, frame_id=global_frame),
                       Pose2D.from_transform(t.transform).to_pose())


def _input_or_blackboard(node, key: str) -> Any:
    if node.has_input(key):
        return node.get_input(key, None)
    return node.config.blackboard.get(key, None)


def same_path(a: Path | None, b: Path | None) -> bool:
    return a is b or a == b


# --- conditions --------------------------------------------------------------------------------


class GoalReached(ConditionNode):
    """SUCCESS when the robot is within ``goal_reached_tol`` (0.25 m, a bt_navigator
    parameter) of ``goal`` in the goal's frame; FAILURE when TF is unavailable."""

    goal_reached_tol = 0.25

    @staticmethod
    def provided_ports():
        return [input_port("goal", None, "destination", type=PoseStamped),
                input_port("global_frame", None, "reference frame (Jazzy/Humble)", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        goal = self.get_input("goal", None)
        if goal is None:
            return FAILURE
        frame = goal.header.frame_id or ctx.global_frame
        pose = current_pose(ctx, frame, frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        tol = getattr(ctx, "goal_reached_tol", self.goal_reached_tol)
        return SUCCESS if xy_distance(goal, pose) ** 2 <= tol * tol else FAILURE


class IsStuck(ConditionNode):
    """SUCCESS when the robot decelerates harder than ``brake_accel_limit`` (-10 m/s², as
    Nav2) between the last two odometry messages (of a 10-message history)."""

    brake_accel_limit = -10.0
    history_size = 10

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._history: deque = deque(maxlen=self.history_size)
        self._seen = 0
        self._accel = 0.0

    def _poll(self, ctx: NavContext) -> None:
        count = ctx.topics.message_count(ctx.odom_topic)
        if count == self._seen:
            return
        self._seen = count
        self._history.append(ctx.topics.latest(ctx.odom_topic))
        if len(self._history) > 2:
            cur, prev = self._history[-1], self._history[-2]
            dt = cur.header.stamp.seconds() - prev.header.stamp.seconds()
            if dt > 0:
                self._accel = (cur.twist.twist.linear.x - prev.twist.twist.linear.x) / dt

    def tick(self) -> NodeStatus:
        self._poll(nav_context(self))
        return SUCCESS if self._accel < self.brake_accel_limit else FAILURE


class TransformAvailable(ConditionNode):
    """SUCCESS once TF can transform ``parent`` → ``child``; latched after the first success.
    Empty frames raise at activation, as Nav2."""

    @staticmethod
    def provided_ports():
        return [input_port("child", "", "child frame", type=str),
                input_port("parent", "", "parent frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._found = False

    def tick(self) -> NodeStatus:
        child, parent = self.get_input("child", ""), self.get_input("parent", "")
        if not self.status.is_active() and (not child or not parent):
            raise ValueError(f"TransformAvailable: child frame ('{child}') or parent frame "
                             f"('{parent}') not provided")
        if self._found:
            return SUCCESS
        if nav_context(self).tf.can_transform(child, parent):
            self._found = True
            return SUCCESS
        return FAILURE


class DistanceTraveled(ConditionNode):
    """FAILURE on activation (stores the pose); then SUCCESS each time the robot has moved
    ``distance`` from the stored pose (which then moves to the current pose)."""

    @staticmethod
    def provided_ports():
        return [input_port("distance", 1.0, "distance to travel (m)"),
                input_port("global_frame", None, "reference frame", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._start = PoseStamped()  # kept when TF fails at activation, as Nav2

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        frames = frame_port(self, ctx, "global_frame"), frame_port(self, ctx, "robot_base_frame")
        pose = current_pose(ctx, *frames)
        if not self.status.is_active():
            if pose is not None:
                self._start = pose
            return FAILURE
        if pose is None or xy_distance(self._start, pose) < self.get_input("distance"):
            return FAILURE
        self._start = pose
        return SUCCESS


class TimeExpired(ConditionNode):
    """FAILURE on activation (starts the timer); then SUCCESS each time ``seconds`` of
    simulated time have passed (the timer restarts)."""

    @staticmethod
    def provided_ports():
        return [input_port("seconds", 1.0, "period (s)")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._start = 0

    def tick(self) -> NodeStatus:
        now = self.now_ns()
        if not self.status.is_active():
            self._start = now
            return FAILURE
        if (now - self._start) * 1e-9 < self.get_input("seconds"):
            return FAILURE
        self._start = now
        return SUCCESS


class PathExpiringTimer(ConditionNode):
    """Like TimeExpired, but a new ``path`` restarts the timer. The first tick ever (a member
    flag, not the status) returns FAILURE."""

    @staticmethod
    def provided_ports():
        return [input_port("seconds", 1.0, "period (s)"),
                input_port("path", None, "path whose update restarts the timer", type=Path)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._first = True
        self._start = 0
        self._period = 1.0
        self._path = None

    def tick(self) -> NodeStatus:
        now = self.now_ns()
        if self._first:
            self._period = self.get_input("seconds")
            self._path = self.get_input("path", None)
            self._first = False
            self._start = now
            return FAILURE
        path = self.get_input("path", None)
        if not same_path(path, self._path):
            self._path = path
            self._start = now
        if (now - self._start) * 1e-9 < self._period:
            return FAILURE
        self._start = now
        return SUCCESS


class InitialPoseReceived(ConditionNode):
    """``initial_pose_received`` (port or blackboard) true → SUCCESS."""

    @staticmethod
    def provided_ports():
        return [input_port("initial_pose_received", None, "whether an initial pose was set",
                           type=bool)]

    def tick(self) -> NodeStatus:
        return SUCCESS if _input_or_blackboard(self, "initial_pose_received") is True else FAILURE


class IsBatteryLow(ConditionNode):
    """SUCCESS when the last sensor_msgs/BatteryState on ``battery_topic`` has ``percentage``
    (0..1; or ``voltage`` with ``is_voltage``) ≤ ``min_battery``. No message yet → FAILURE.
    Reads the topic's latest message, i.e. as a subscriber that also got the message sent
    before the tree was built."""

    @staticmethod
    def provided_ports():
        return [input_port("min_battery", None, "minimum percentage (0..1) or voltage",
                           type=float),
                input_port("battery_topic", "/battery_status", "battery topic", type=str),
                input_port("is_voltage", False, "compare the voltage instead of the percentage")]

    def tick(self) -> NodeStatus:
        msg = nav_context(self).topics.latest(self.get_input("battery_topic"))
        if msg is None:
            return FAILURE
        min_battery = self.get_input("min_battery", 0.0)
        value = msg.voltage if self.get_input("is_voltage") else msg.percentage
        return SUCCESS if value <= min_battery else FAILURE


POWER_SUPPLY_STATUS_CHARGING = 1  # sensor_msgs/BatteryState


class IsBatteryCharging(ConditionNode):
    """SUCCESS when the last BatteryState says POWER_SUPPLY_STATUS_CHARGING."""

    @staticmethod
    def provided_ports():
        return [input_port("battery_topic", "/battery_status", "battery topic", type=str)]

    def tick(self) -> NodeStatus:
        msg = nav_context(self).topics.latest(self.get_input("battery_topic"))
        ok = msg is not None and msg.power_supply_status == POWER_SUPPLY_STATUS_CHARGING
        return SUCCESS if ok else FAILURE


class IsPathValid(ConditionNode):
    """Jazzy/Humble: SUCCESS when planner_server's IsPathValid says the path is free (no pose
    from the robot's on lies on a lethal cell of the global costmap)."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "path to check", type=Path),
                input_port("server_timeout", None, "service timeout (ms)", type=int),
                input_port("max_cost", 253, "cost at or above which a pose is invalid (Jazzy: "
                                            "lethal or inscribed)"),
                input_port("consider_unknown_as_obstacle", False, "unknown cells block")]

    def tick(self) -> NodeStatus:
        path = self.get_input("path", None)
        if path is None:
            return FAILURE
        ok = nav_context(self).is_path_valid(path, self.get_input("max_cost"),
                                             self.get_input("consider_unknown_as_obstacle"))
        return SUCCESS if ok else FAILURE


class ArePosesNear(ConditionNode):
    """SUCCESS when ``ref_pose`` and ``target_pose`` are within ``tolerance`` in XY (both
    re-expressed in ``global_frame`` when their frames differ)."""

    @staticmethod
    def provided_ports():
        return [input_port("ref_pose", None, "first pose", type=PoseStamped),
                input_port("target_pose", None, "second pose", type=PoseStamped),
                input_port("global_frame", None, "common frame", type=str),
                input_port("tolerance", 0.5, "distance (m)")]

    def tick(self) -> NodeStatus:
        a, b = self.get_input("ref_pose", None), self.get_input("target_pose", None)
        if a is None or b is None:
            return FAILURE
        if a.header.frame_id != b.header.frame_id:
            ctx = nav_context(self)
            frame = frame_port(self, ctx, "global_frame")
            try:
                a, b = ctx.transform_pose(a, frame), ctx.transform_pose(b, frame)
            except TransformException:
                return FAILURE
        tol = self.get_input("tolerance")
        return SUCCESS if xy_distance(a, b) ** 2 <= tol * tol else FAILURE


class IsGoalNearby(ConditionNode):
    """SUCCESS when the path length from the pose nearest the robot to the end is below
    ``proximity_threshold``. With ``max_robot_pose_search_dist`` ≥ 0 the nearest-pose search
    starts where it ended last time and looks that far ahead along the path."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "planned path", type=Path),
                input_port("proximity_threshold", 1.0, "remaining length (m) that is nearby"),
                input_port("max_robot_pose_search_dist", -1.0, "search bound (m); < 0: all"),
                input_port("global_frame", None, "global frame", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._path: Path | None = None
        self._begin = 0

    def tick(self) -> NodeStatus:
        path = self.get_input("path", None)
        if path is None or not path.poses:
            return FAILURE
        search = self.get_input("max_robot_pose_search_dist")
        pruning = search >= 0.0
        if not pruning or not same_path(path, self._path):
            self._path, self._begin = path, 0
        ctx = nav_context(self)
        pose = current_pose(ctx, frame_port(self, ctx, "global_frame"),
                            frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        try:
            robot = ctx.transform_pose(pose, path.header.frame_id or pose.header.frame_id)
        except TransformException:
            return FAILURE
        poses = path.poses
        end = len(poses)
        if pruning:
            end = first_after_integrated_distance(poses, self._begin, end, search)
        idx = closest_index(poses, self._begin, end, lambda ps: xy_distance(robot, ps))
        self._begin = idx
        return SUCCESS if path_length(poses, idx) < self.get_input("proximity_threshold") \
            else FAILURE


class IsWithinPathTrackingBounds(ConditionNode):
    """SUCCESS while FollowPath's ``tracking_feedback`` (nav2_msgs/TrackingFeedback) has its
    cross-track error within ``max_error_left`` (error > 0) / ``max_error_right`` (error < 0)
    and its heading error within ``max_error_heading``. As Nav2, SUCCESS while no feedback is
    on the blackboard yet (FollowPath has not run). Feedback without tracking errors (the
    controller does not compute them) is an error: compute them with
    :func:`tracking_feedback_from_path`."""

    @staticmethod
    def provided_ports():
        return [input_port("max_error_left", 0.5, "max error left of the path (m)"),
                input_port("max_error_right", 0.5, "max error right of the path (m)"),
                input_port("max_error_heading", 3.14, "max heading error (rad)"),
                input_port("tracking_feedback", None, "nav2_msgs/TrackingFeedback")]

    def tick(self) -> NodeStatus:
        fb = self.get_input("tracking_feedback", None)
        if fb is None:
            return SUCCESS
        try:
            pos, head = fb.position_tracking_error, fb.heading_tracking_error
        except AttributeError:
            raise TypeError(f"IsWithinPathTrackingBounds: tracking_feedback is a "
                            f"{type(fb).__name__} without position_tracking_error/"
                            f"heading_tracking_error; FollowPath must write a "
                            f"nav2_msgs/TrackingFeedback (core.nav.bt_conversions."
                            f"TrackingFeedback, see tracking_feedback_from_path)") from None
        left, right = abs(self.get_input("max_error_left")), abs(self.get_input("max_error_right"))
        heading = abs(self.get_input("max_error_heading"))
        within = pos <= left if pos >= 0.0 else -pos <= right
        return SUCCESS if within and abs(head) <= heading else FAILURE


def tracking_feedback_from_path(path: Path, robot: PoseStamped, speed: float = 0.0,
                                start_index: int = 0) -> TrackingFeedback:
    """A TrackingFeedback for ``robot`` on ``path`` (same frame), as Nav2 main's controller
    server computes it: the nearest segment from ``start_index``, the signed distance to it
    (> 0 left), the heading error (path direction minus robot yaw, > 0 when the robot points
    right of the path), the remaining length and the distance to the goal."""
    poses = path.poses
    fb = TrackingFeedback(header=path.header, robot_pose=robot, speed=speed)
    if not poses:
        return fb
    p = robot.pose.position
    best, best_i, best_t = math.inf, start_index, 0.0
    for i in range(start_index, max(start_index + 1, len(poses) - 1)):
        a = poses[i].pose.position
        b = poses[min(i + 1, len(poses) - 1)].pose.position
        dx, dy = b.x - a.x, b.y - a.y
        seg = dx * dx + dy * dy
        t = 0.0 if seg <= 1e-9 else min(1.0, max(0.0, ((p.x - a.x) * dx + (p.y - a.y) * dy) / seg))
        d = math.hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy))
        if d < best:
            best, best_i, best_t = d, i, t
    a = poses[best_i].pose.position
    b = poses[min(best_i + 1, len(poses) - 1)].pose.position
    cross = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
    fb.position_tracking_error = math.copysign(best, cross) if cross else 0.0
    path_yaw = math.atan2(b.y - a.y, b.x - a.x) if (a.x, a.y) != (b.x, b.y) \
        else poses[best_i].pose.orientation.yaw()
    err = path_yaw - robot.pose.orientation.yaw()
    fb.heading_tracking_error = math.atan2(math.sin(err), math.cos(err))
    fb.current_path_index = best_i
    seg_len = math.hypot(b.x - a.x, b.y - a.y)
    fb.remaining_path_length = (1.0 - best_t) * seg_len + path_length(poses, best_i + 1)
    fb.distance_to_goal = xy_distance(robot, poses[-1])
    return fb


class AreErrorCodesPresent(ConditionNode):
    """SUCCESS when ``error_code`` is one of ``error_codes_to_check`` (read at construction,
    as Nav2)."""

    error_codes: frozenset[int] | None = None  # fixed sets in the WouldA… subclasses

    @staticmethod
    def provided_ports():
        return [input_port("error_code", None, "the active error code", type=int),
                input_port("error_codes_to_check", None, "codes to compare against",
                           type=IntList)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        if self.error_codes is not None:
            self._codes = self.error_codes
        else:
            self._codes = frozenset(self.get_input("error_codes_to_check", None) or ())

    def tick(self) -> NodeStatus:
        code = self.get_input("error_code", None)
        return SUCCESS if code is not None and int(code) in self._codes else FAILURE


class WouldAControllerRecoveryHelp(AreErrorCodesPresent):
    """FollowPath UNKNOWN, PATIENCE_EXCEEDED, FAILED_TO_MAKE_PROGRESS, NO_VALID_CONTROL."""

    error_codes = frozenset({FollowPathError.UNKNOWN, FollowPathError.PATIENCE_EXCEEDED,
                             FollowPathError.FAILED_TO_MAKE_PROGRESS,
                             FollowPathError.NO_VALID_CONTROL})


class WouldAPlannerRecoveryHelp(AreErrorCodesPresent):
    """ComputePathToPose / ComputePathThroughPoses UNKNOWN, NO_VALID_PATH, TIMEOUT."""

    error_codes = frozenset({ComputePathToPoseError.UNKNOWN, ComputePathToPoseError.NO_VALID_PATH,
                             ComputePathToPoseError.TIMEOUT, ComputePathThroughPosesError.UNKNOWN,
                             ComputePathThroughPosesError.TIMEOUT,
                             ComputePathThroughPosesError.NO_VALID_PATH})


# nav2_msgs/action/SmoothPath.action and ComputeRoute / ComputeAndTrackRoute.action (main)
SMOOTH_PATH_UNKNOWN, SMOOTH_PATH_TIMEOUT = 500, 502
SMOOTHED_PATH_IN_COLLISION, FAILED_TO_SMOOTH_PATH = 503, 504
ROUTE_UNKNOWN, ROUTE_TIMEOUT, NO_VALID_ROUTE = 400, 404, 405


class WouldASmootherRecoveryHelp(AreErrorCodesPresent):
    """SmoothPath UNKNOWN, TIMEOUT, FAILED_TO_SMOOTH_PATH, SMOOTHED_PATH_IN_COLLISION."""

    error_codes = frozenset({SMOOTH_PATH_UNKNOWN, SMOOTH_PATH_TIMEOUT, FAILED_TO_SMOOTH_PATH,
                             SMOOTHED_PATH_IN_COLLISION})


class WouldARouteRecoveryHelp(AreErrorCodesPresent):
    """ComputeRoute / ComputeAndTrackRoute UNKNOWN, NO_VALID_ROUTE, TIMEOUT (same codes)."""

    error_codes = frozenset({ROUTE_UNKNOWN, NO_VALID_ROUTE, ROUTE_TIMEOUT})


CONDITION_NODES: dict[str, type] = {
    "GoalReached": GoalReached,
    "IsStuck": IsStuck,
    "TransformAvailable": TransformAvailable,
    "DistanceTraveled": DistanceTraveled,
    "TimeExpired": TimeExpired,
    "PathExpiringTimer": PathExpiringTimer,
    "InitialPoseReceived": InitialPoseReceived,
    "IsBatteryLow": IsBatteryLow,
    "IsBatteryCharging": IsBatteryCharging,
    "IsPathValid": IsPathValid,
    "ArePosesNear": ArePosesNear,
    "IsGoalNearby": IsGoalNearby,
    "IsWithinPathTrackingBounds": IsWithinPathTrackingBounds,
    "AreErrorCodesPresent": AreErrorCodesPresent,
    "WouldAControllerRecoveryHelp": WouldAControllerRecoveryHelp,
    "WouldAPlannerRecoveryHelp": WouldAPlannerRecoveryHelp,
    "WouldASmootherRecoveryHelp": WouldASmootherRecoveryHelp,
    "WouldARouteRecoveryHelp": WouldARouteRecoveryHelp,
}


def register_condition_nodes(factory) -> None:
    """Register the conditions above (skipping IDs already registered)."""
    for node_id, cls in CONDITION_NODES.items():
        if not factory.is_registered(node_id):
            factory.register_node_type(node_id, cls)
