"""Nav2 action nodes that need no action server (nav2_behavior_tree/plugins/action, Nav2 main
a3a9704): goal and path utilities, the *Selector nodes, the Cancel* nodes, ValidatePath; and
:func:`register_nav2_support_nodes`, which registers these with the conditions and decorators.

The route-server nodes (ComputeRoute, ComputeAndTrackRoute, CancelComputeAndTrackRoute,
ExtractRouteNodesAsGoals) are registered with Nav2's ports, but building a tree that uses one
fails with "node X needs the Nav2 route server, which navlab does not provide".
"""

from __future__ import annotations

import copy
import math

from core.bt.node import ActionNodeBase, NodeConfig, SyncActionNode
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus
from core.messages import Goals, Header, Path, PoseStamped, Quaternion
from core.nav.bt_conditions import (closest_index, current_pose, first_after_integrated_distance,
                                    frame_port, register_condition_nodes, same_path,
                                    xy_distance)
from core.nav.bt_context import nav_context
from core.nav.bt_conversions import (PoseList, WaypointStatus, WaypointStatusList, goal_list,
                                     register_nav2_converters, same_container)
from core.nav.bt_decorators import register_decorator_nodes
from core.nav.costmap_2d import INSCRIBED_INFLATED_OBSTACLE

# --- goals ---------------------------------------------------------------------------------------


class RemovePassedGoals(ActionNodeBase):
    """Drops leading goals within ``radius`` of the robot (always keeping the last one) and
    marks them COMPLETED in the waypoint statuses."""

    @staticmethod
    def provided_ports():
        return [input_port("radius", 0.5, "radius (m) within which a goal counts as passed"),
                input_port("global_frame", None, "frame when the goals have none (Jazzy)",
                           type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str),
                input_port("input_goals", None, "goals", type=Goals),
                input_port("input_waypoint_statuses", None, "waypoint statuses",
                           type=WaypointStatusList),
                output_port("output_goals", None, "remaining goals", type=Goals),
                output_port("output_waypoint_statuses", None, "updated statuses",
                            type=WaypointStatusList)]

    def tick(self) -> NodeStatus:
        raw = self.get_input("input_goals", None)
        goals = goal_list(raw)
        if not goals:
            self.set_output("output_goals", same_container(raw, goals))
            return SUCCESS
        ctx = nav_context(self)
        frame = goals[0].header.frame_id or frame_port(self, ctx, "global_frame")
        pose = current_pose(ctx, frame, frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        statuses_in = self.get_input("input_waypoint_statuses", None)
        statuses = [copy.copy(s) for s in statuses_in] if statuses_in is not None else []
        radius = self.get_input("radius")
        while len(goals) > 1 and xy_distance(goals[0], pose) <= radius:
            if statuses_in is not None:
                i = next((k for k, s in enumerate(statuses) if s.waypoint_pose == goals[0]
                          and s.waypoint_status == WaypointStatus.PENDING), -1)
                if i < 0:
                    return FAILURE
                statuses[i].waypoint_status = WaypointStatus.COMPLETED
            goals.pop(0)
        self.set_output("output_goals", same_container(raw, goals))
        self.set_output("output_waypoint_statuses", statuses)
        return SUCCESS


class GetNextFewGoals(ActionNodeBase):
    """``output_goals`` = the first ``num_goals`` of ``input_goals``; FAILURE if none."""

    @staticmethod
    def provided_ports():
        return [input_port("num_goals", None, "how many goals to take", type=int),
                input_port("input_goals", None, "goals", type=Goals),
                output_port("output_goals", None, "the first goals", type=Goals)]

    def tick(self) -> NodeStatus:
        raw = self.get_input("input_goals", None)
        goals = goal_list(raw)
        if not goals:
            return FAILURE
        n = max(0, self.get_input("num_goals", 0))
        self.set_output("output_goals", same_container(raw, goals[:n]))
        return SUCCESS


class AppendGoalPoseToGoals(ActionNodeBase):
    """``output_goals`` = ``input_goals`` + [``goal_pose``]."""

    @staticmethod
    def provided_ports():
        return [input_port("goal_pose", None, "pose to append", type=PoseStamped),
                input_port("input_goals", None, "goals", type=Goals),
                output_port("output_goals", None, "goals with the pose appended", type=Goals)]

    def tick(self) -> NodeStatus:
        raw = self.get_input("input_goals", None)
        pose = self.get_input("goal_pose", None) or PoseStamped()
        self.set_output("output_goals", same_container(raw, goal_list(raw) + [pose]))
        return SUCCESS


class GetCurrentPose(ActionNodeBase):
    """``current_pose`` = the robot pose in ``global_frame``; FAILURE without TF."""

    @staticmethod
    def provided_ports():
        return [input_port("robot_base_frame", None, "robot base frame", type=str),
                input_port("global_frame", None, "global frame", type=str),
                output_port("current_pose", None, "robot pose", type=PoseStamped)]

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        pose = current_pose(ctx, frame_port(self, ctx, "global_frame"),
                            frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        self.set_output("current_pose", pose)
        return SUCCESS


# --- paths ---------------------------------------------------------------------------------------


class TruncatePath(ActionNodeBase):
    """Drops the final poses lying within ``distance`` (straight line) of the path's end
    (keeping at least 2) and points the new last pose at the old end."""

    @staticmethod
    def provided_ports():
        return [input_port("input_path", None, "path", type=Path),
                input_port("distance", 1.0, "distance to the goal to cut at (m)"),
                output_port("output_path", None, "truncated path", type=Path)]

    def tick(self) -> NodeStatus:
        path = self.get_input("input_path", None) or Path()
        if not path.poses:
            self.set_output("output_path", path)
            return SUCCESS
        final = path.poses[-1]
        distance = self.get_input("distance")
        n = len(path.poses)
        while n > 2 and xy_distance(path.poses[n - 1], final) < distance:
            n -= 1
        poses = list(path.poses[:n])
        last = copy.deepcopy(poses[-1])
        dx = final.pose.position.x - last.pose.position.x
        dy = final.pose.position.y - last.pose.position.y
        last.pose.orientation = Quaternion.from_yaw(math.atan2(dy, dx))
        poses[-1] = last
        self.set_output("output_path", Path(path.header, poses))
        return SUCCESS


def _angle_between(a: Quaternion, b: Quaternion) -> float:
    """tf2 angleShortestPath between two orientations."""
    dot = abs(a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w)
    na = math.sqrt(a.x ** 2 + a.y ** 2 + a.z ** 2 + a.w ** 2)
    nb = math.sqrt(b.x ** 2 + b.y ** 2 + b.z ** 2 + b.w ** 2)
    return 2.0 * math.acos(min(1.0, dot / (na * nb))) if na and nb else 0.0


class TruncatePathLocal(ActionNodeBase):
    """The part of ``input_path`` around the robot: from ``distance_backward`` behind the
    pose nearest the robot to ``distance_forward`` ahead (-1: to the end), measured along the
    path. ``max_robot_pose_search_dist`` (finite) bounds the nearest-pose search to that far
    ahead of the last one found (for looping paths)."""

    @staticmethod
    def provided_ports():
        return [input_port("input_path", None, "path", type=Path),
                input_port("distance_forward", 8.0, "distance ahead to keep (m); -1: all"),
                input_port("distance_backward", 4.0, "distance behind to keep (m)"),
                input_port("robot_base_frame", None, "robot base frame", type=str),
                input_port("robot_frame", None, "robot base frame (Jazzy name)", type=str),
                input_port("transform_tolerance", 0.2, "pose lookup tolerance (s)"),
                input_port("pose", None, "pose to use instead of the robot's", type=PoseStamped),
                input_port("angular_distance_weight", 0.0, "weight of the angular distance"),
                input_port("max_robot_pose_search_dist", math.inf, "search bound (m)"),
                output_port("output_path", None, "truncated path", type=Path)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._path: Path | None = None
        self._begin = 0

    def _robot_pose(self, frame: str) -> PoseStamped | None:
        pose = self.get_input("pose", None)
        if pose is not None:
            return pose
        ctx = nav_context(self)
        base = self.get_input("robot_frame", None) or frame_port(self, ctx, "robot_base_frame")
        return current_pose(ctx, frame or ctx.global_frame, base)

    def tick(self) -> NodeStatus:
        self.set_status(RUNNING)
        forward = self.get_input("distance_forward")
        backward = self.get_input("distance_backward")
        weight = self.get_input("angular_distance_weight")
        search = self.get_input("max_robot_pose_search_dist")
        pruning = math.isfinite(search)
        if forward < 0.0:
            forward = math.inf
        path = self.get_input("input_path", None) or Path()
        if not pruning or not same_path(path, self._path):
            self._path, self._begin = path, 0
        pose = self._robot_pose(path.header.frame_id)
        if pose is None:
            return FAILURE
        poses = path.poses
        if not poses:
            self.set_output("output_path", path)
            return SUCCESS
        end = first_after_integrated_distance(poses, self._begin, len(poses), search) \
            if pruning else len(poses)

        def distance(ps: PoseStamped) -> float:
            da = weight * _angle_between(pose.pose.orientation, ps.pose.orientation) \
                if weight else 0.0
            return math.sqrt(xy_distance(pose, ps) ** 2 + da * da)

        cur = closest_index(poses, self._begin, end, distance)
        if pruning:
            self._begin = cur
        stop = first_after_integrated_distance(poses, cur, len(poses), forward)
        first = first_after_integrated_distance(poses, cur, -1, backward, step=-1) + 1
        self.set_output("output_path", Path(path.header, list(poses[first:stop])))
        return SUCCESS


class GetPoseFromPath(ActionNodeBase):
    """``pose`` = ``path.poses[index]`` (negative counts from the end), with the path's
    frame when the pose has none; FAILURE when out of range."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "path", type=Path),
                input_port("index", 0, "index; -1 is the last pose"),
                output_port("pose", None, "the pose", type=PoseStamped)]

    def tick(self) -> NodeStatus:
        path = self.get_input("path", None) or Path()
        index = self.get_input("index")
        if not path.poses:
            return FAILURE
        if index < 0:
            index += len(path.poses)
        if not 0 <= index < len(path.poses):
            return FAILURE
        pose = path.poses[index]
        if not pose.header.frame_id:
            pose = PoseStamped(Header(pose.header.stamp, path.header.frame_id), pose.pose)
        self.set_output("pose", pose)
        return SUCCESS


class ConcatenatePaths(ActionNodeBase):
    """``output_path`` = ``input_path1`` + ``input_path2`` (header of the first non-empty
    header); FAILURE when both are empty."""

    @staticmethod
    def provided_ports():
        return [input_port("input_path1", None, "first path", type=Path),
                input_port("input_path2", None, "second path", type=Path),
                output_port("output_path", None, "concatenated path", type=Path)]

    def tick(self) -> NodeStatus:
        a = self.get_input("input_path1", None) or Path()
        b = self.get_input("input_path2", None) or Path()
        if not a.poses and not b.poses:
            return FAILURE
        header = a.header if a.header != Header() else b.header
        self.set_output("output_path", Path(header, list(a.poses) + list(b.poses)))
        return SUCCESS


class ValidatePath(ActionNodeBase):
    """Nav2 main's IsPathValid service call: SUCCESS when no pose of ``path`` from the one
    nearest the robot (up to ``max_lookahead_distance`` along the path, if > 0) lies on a cell
    of cost ≥ ``max_cost`` of the global costmap; the invalid poses go to
    ``collision_poses``. navlab checks the cell under each pose, which Nav2 does for robots
    with a radius, and there an inscribed cell (253) is invalid whatever ``max_cost`` says."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "path to check", type=Path),
                input_port("max_cost", 254, "cost at or above which a pose is invalid"),
                input_port("consider_unknown_as_obstacle", False, "unknown cells block"),
                input_port("layer_name", "", "costmap layer to check (unsupported)", type=str),
                input_port("footprint", "", "footprint to check (unsupported)", type=str),
                input_port("stop_at_first_collision", True, "stop at the first invalid pose"),
                input_port("max_lookahead_distance", -1.0, "how far along the path (m)"),
                input_port("service_name", None, "service name", type=str),
                input_port("server_timeout", None, "service timeout (ms)", type=int),
                output_port("collision_poses", None, "invalid poses", type=PoseList)]

    def tick(self) -> NodeStatus:
        for port in ("layer_name", "footprint"):
            if self.get_input(port, ""):
                raise ValueError(f"ValidatePath: '{port}' is not supported by navlab's "
                                 "is_path_valid (it checks the full global costmap under "
                                 "each pose)")
        path = self.get_input("path", None)
        if path is None or not path.poses:
            return FAILURE
        ctx = nav_context(self)
        max_cost = min(int(self.get_input("max_cost")), INSCRIBED_INFLATED_OBSTACLE)
        unknown = self.get_input("consider_unknown_as_obstacle")
        poses = self._checked_poses(ctx, path)
        if poses is None:  # the service fails without a robot pose
            return FAILURE
        checked = Path(path.header, poses)
        if ctx.is_path_valid(checked, max_cost, unknown):
            self.set_output("collision_poses", [])
            return SUCCESS
        bad = [p for p in poses if not ctx.is_path_valid(Path(path.header, [p]), max_cost,
                                                         unknown)]
        if self.get_input("stop_at_first_collision"):
            bad = bad[:1]
        self.set_output("collision_poses", bad)
        return FAILURE

    def _checked_poses(self, ctx, path: Path) -> list[PoseStamped] | None:
        """The poses the service checks: from the one nearest the robot (the first of equal
        minima) to ``max_lookahead_distance`` along the path; None without a robot pose."""
        poses = path.poses
        robot = ctx.try_robot_pose(path.header.frame_id or ctx.global_frame)
        if robot is None:
            return None
        start = min(range(len(poses)), key=lambda i: xy_distance(robot, poses[i]))
        end = len(poses)
        lookahead = self.get_input("max_lookahead_distance")
        if lookahead > 0.0:
            end = first_after_integrated_distance(poses, start, end, lookahead)
        return list(poses[start:end])


# --- selectors ---------------------------------------------------------------------------------


def _make_selector(what: str, topic: str):
    """A Nav2 *Selector: ``selected_<what>`` = the last std_msgs/String on ``topic_name``
    (a latched subscription), else ``default_<what>``; FAILURE when neither is set."""
    default_port, out_port = f"default_{what}", f"selected_{what}"

    class Selector(SyncActionNode):
        __doc__ = (f"Writes ``{out_port}`` from the latest message on /``topic_name`` (default "
                   f"'{topic}'), else ``{default_port}``.")

        @staticmethod
        def provided_ports():
            return [input_port("topic_name", topic, "selection topic", type=str),
                    input_port(default_port, None, f"default {what}", type=str),
                    output_port(out_port, None, f"selected {what}", type=str)]

        def tick(self) -> NodeStatus:
            name = self.get_input("topic_name")
            msg = nav_context(self).topics.latest(name if name.startswith("/") else "/" + name)
            value = getattr(msg, "data", "") if msg is not None else ""
            if not value:
                value = self.get_input(default_port, "")
                if not value:
                    return FAILURE
            self.set_output(out_port, value)
            return SUCCESS

    Selector.__name__ = Selector.__qualname__ = "".join(p.title() for p in what.split("_")) \
        + "Selector"
    return Selector


SELECTORS = {
    "PlannerSelector": _make_selector("planner", "planner_selector"),
    "ControllerSelector": _make_selector("controller", "controller_selector"),
    "SmootherSelector": _make_selector("smoother", "smoother_selector"),
    "GoalCheckerSelector": _make_selector("goal_checker", "goal_checker_selector"),
    "ProgressCheckerSelector": _make_selector("progress_checker", "progress_checker_selector"),
    "PathHandlerSelector": _make_selector("path_handler", "path_handler_selector"),
}


# --- cancel nodes -------------------------------------------------------------------------------


class CancelAction(SyncActionNode):
    """Nav2 BtCancelActionNode: cancel the goal of the action server ``server_name``
    (default given at registration) and return SUCCESS. An unknown server raises."""

    def __init__(self, name: str, config: NodeConfig, action_name: str):
        super().__init__(name, config)
        self.action_name = action_name

    @staticmethod
    def provided_ports():
        return [input_port("server_name", None, "action server name", type=str),
                input_port("server_timeout", None, "server timeout (ms)", type=int)]

    def tick(self) -> NodeStatus:
        server = nav_context(self).action_server(self.get_input("server_name", None)
                                                 or self.action_name)
        handle = server.current
        if handle is not None and handle.is_active:
            handle.cancel()
        return SUCCESS


CANCEL_NODES = {"CancelControl": "follow_path", "CancelBackUp": "backup", "CancelSpin": "spin",
                "CancelWait": "wait", "CancelDriveOnHeading": "drive_on_heading",
                "CancelAssistedTeleop": "assisted_teleop", "CancelFollowObject": "follow_object"}


# --- route server --------------------------------------------------------------------------------


class RouteServerNode(SyncActionNode):
    """A Nav2 route-server node: navlab has no route server, so building it fails."""

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        raise RuntimeError(f"node {config.registration_id or name} needs the Nav2 route "
                           "server, which navlab does not provide")

    def tick(self) -> NodeStatus:  # pragma: no cover - never built
        return FAILURE


def _route_ports(node_id: str):
    common = [input_port("server_name", None, "action server name", type=str),
              input_port("server_timeout", None, "server timeout (ms)", type=int)]
    goal = [input_port("start", None, "start pose", type=PoseStamped),
            input_port("goal", None, "goal pose", type=PoseStamped),
            input_port("start_id", None, "start node ID", type=int),
            input_port("goal_id", None, "goal node ID", type=int),
            input_port("use_start", False, "use the start pose"),
            input_port("use_poses", False, "use poses rather than node IDs")]
    out = [output_port("route"), output_port("path", type=Path),
           output_port("error_code_id", type=int), output_port("error_msg", type=str)]
    return {
        "ComputeRoute": goal + common + out + [output_port("planning_time")],
        "ComputeAndTrackRoute": goal + common + out + [
            output_port("execution_duration"), output_port("last_node_id", type=int),
            output_port("next_node_id", type=int), output_port("current_edge_id", type=int),
            output_port("rerouted", type=bool)],
        "CancelComputeAndTrackRoute": common,
        "ExtractRouteNodesAsGoals": [input_port("route", None, "route"),
                                     output_port("goals", None, "goals", type=Goals)],
    }[node_id]


ROUTE_NODES = ("ComputeRoute", "ComputeAndTrackRoute", "CancelComputeAndTrackRoute",
               "ExtractRouteNodesAsGoals")


UTILITY_NODES: dict[str, type] = {
    "RemovePassedGoals": RemovePassedGoals,
    "GetNextFewGoals": GetNextFewGoals,
    "AppendGoalPoseToGoals": AppendGoalPoseToGoals,
    "GetCurrentPose": GetCurrentPose,
    "TruncatePath": TruncatePath,
    "TruncatePathLocal": TruncatePathLocal,
    "GetPoseFromPath": GetPoseFromPath,
    "ConcatenatePaths": ConcatenatePaths,
    "ValidatePath": ValidatePath,
    **SELECTORS,
}


def register_nav2_support_nodes(factory) -> list[str]:
    """Register every Nav2 condition, decorator and server-less action of this package on
    ``factory`` (Nav2's IDs, ports and defaults), plus the BT string converters for Nav2's
    message types. IDs already registered are left alone. Returns the IDs registered."""
    register_nav2_converters()
    before = set(factory.manifests)
    register_condition_nodes(factory)
    register_decorator_nodes(factory)
    for node_id, cls in UTILITY_NODES.items():
        if not factory.is_registered(node_id):
            factory.register_node_type(node_id, cls)
    for node_id, action in CANCEL_NODES.items():
        if not factory.is_registered(node_id):
            factory.register_node_type(node_id, CancelAction, action)
    for node_id in ROUTE_NODES:
        if not factory.is_registered(node_id):
            factory.register_node_type(node_id, RouteServerNode, ports=_route_ports(node_id))
    return sorted(set(factory.manifests) - before)
