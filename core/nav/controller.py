"""Regulated Pure Pursuit, after nav2_regulated_pure_pursuit_controller (Nav2 names, defaults
and semantics; navlab adds the robot's hard velocity limits).

Per control cycle (:meth:`RegulatedPurePursuitController.compute_velocity_commands`):

1. the global plan is pruned to the pose nearest the robot and the part within the local
   costmap's reach is expressed in the robot frame (Nav2's path handler);
2. a carrot is taken on it at the lookahead distance (optionally scaled by speed, cut at a cusp
   when reversing), interpolated on the segment that crosses the lookahead circle;
3. near the goal (carrot within the goal checker's xy tolerance) or when the path is more than
   ``rotate_to_heading_min_angle`` off the heading, the robot turns on the spot with bounded
   angular acceleration; otherwise it follows the pure-pursuit arc ``w = v * 2y / L^2`` with ``v``
   regulated by curvature, by proximity to obstacles (the inflation cost at the robot) and on
   approach to the goal;
4. the commanded arc is forward-simulated up to the carrot (at most
   ``max_allowed_time_to_collision_up_to_carrot``) and every pose's footprint is checked
   against the costmap: a lethal cell raises :class:`NoValidControl` ("collision ahead").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol

import numpy as np
from numba import njit

from core.geometry import normalize_angle
from core.messages import Header, Path, Pose, PoseStamped, Twist, TwistStamped
from core.nav.actions import FollowPathError
from core.nav.costmap_2d import FREE_SPACE, INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION
from core.nav.footprint import first_collision
from core.nav.layers import LayeredCostmap
from core.nav.planner import _pairwise_sum
from core.nav.node_utils import at_most, parameters_from
from core.parameters import param

# nav2_msgs/action/FollowPath result error codes.
UNKNOWN = FollowPathError.UNKNOWN
TF_ERROR = FollowPathError.TF_ERROR
INVALID_PATH = FollowPathError.INVALID_PATH
NO_VALID_CONTROL = FollowPathError.NO_VALID_CONTROL

# P3DX limits (shared/reference/p3dx.md: Webots table / ImHyunsoo README).
P3DX_MAX_LINEAR_VEL = 1.2
P3DX_MAX_ANGULAR_VEL = math.radians(300.0)


class ControllerError(Exception):
    """The controller cannot produce a command; ``error_code`` is the FollowPath code."""

    error_code = UNKNOWN


class ControllerTFError(ControllerError):
    error_code = TF_ERROR


class InvalidPath(ControllerError):
    error_code = INVALID_PATH


class NoValidControl(ControllerError):
    error_code = NO_VALID_CONTROL


class GoalCheckerLike(Protocol):
    def get_tolerances(self) -> tuple[Pose, Twist]: ...


# (pose, target_frame) -> pose in target_frame; raise on failure. The lead wires the TF buffer.
TransformPose = Callable[[PoseStamped, str], PoseStamped]


@dataclass
class RPPParams:
    """FollowPath (RegulatedPurePursuitController) parameters with Nav2's names and defaults,
    plus navlab's ``max_linear_vel`` / ``max_angular_vel`` (the robot's hard limits)."""

    desired_linear_vel: float = param(0.5, "Cruise speed (m/s)", range=(0.0, 10.0),
                                      constraints="0 < desired_linear_vel <= max_linear_vel")
    lookahead_dist: float = param(0.6, "Distance to the carrot on the path (m), without "
                                       "velocity scaling", range=(0.0, 100.0))
    min_lookahead_dist: float = param(0.3, "Shortest velocity-scaled lookahead (m)",
                                      range=(0.0, 100.0),
                                      constraints="min_lookahead_dist <= max_lookahead_dist")
    max_lookahead_dist: float = param(0.9, "Longest velocity-scaled lookahead (m)",
                                      range=(0.0, 100.0))
    lookahead_time: float = param(1.5, "Lookahead as time at the current speed (s), with "
                                       "velocity scaling", range=(0.0, 100.0))
    rotate_to_heading_angular_vel: float = param(1.8, "Turn rate when rotating to a heading "
                                                      "(rad/s)", range=(0.0, 100.0),
                                                 constraints="0 < value <= max_angular_vel")
    transform_tolerance: float = param(0.1, "TF tolerance (s)", range=(0.0, 100.0))
    use_velocity_scaled_lookahead_dist: bool = param(False, "Scale the lookahead with speed "
                                                            "(lookahead_time)")
    min_approach_linear_velocity: float = param(0.05, "Lowest speed when approaching the goal "
                                                      "(m/s)", range=(0.0, 10.0))
    approach_velocity_scaling_dist: float = param(0.6, "Distance to the goal over which the "
                                                       "robot slows down (m)", range=(0.0, 100.0),
                                                  constraints="> 0")
    use_collision_detection: bool = param(True, "Check the commanded arc for collisions up to "
                                                "the carrot")
    max_allowed_time_to_collision_up_to_carrot: float = param(
        1.0, "How far ahead the arc is checked, in time (s)", range=(0.0, 100.0))
    use_regulated_linear_velocity_scaling: bool = param(True, "Slow down on tight curves")
    use_fixed_curvature_lookahead: bool = param(False, "Take the curvature at "
                                                       "curvature_lookahead_dist")
    curvature_lookahead_dist: float = param(0.6, "Where the curvature is taken with a fixed "
                                                 "curvature lookahead (m)", range=(0.0, 100.0))
    use_cost_regulated_linear_velocity_scaling: bool = param(True, "Slow down near obstacles "
                                                                   "(inflation cost at the robot)")
    regulated_linear_scaling_min_radius: float = param(0.90, "Turning radius under which the "
                                                             "robot slows down (m)",
                                                       range=(0.0, 100.0), constraints="> 0")
    regulated_linear_scaling_min_speed: float = param(0.25, "Lowest regulated speed (m/s)",
                                                      range=(0.0, 10.0))
    cost_scaling_dist: float = param(0.6, "Obstacle distance under which the robot slows down "
                                          "(m)", range=(0.0, 100.0), constraints="> 0")
    cost_scaling_gain: float = param(1.0, "Gain of the obstacle slow-down", range=(0.0, 100.0))
    inflation_cost_scaling_factor: float = param(3.0, "The local costmap's cost_scaling_factor, "
                                                      "to recover obstacle distances",
                                                 range=(0.0, 100.0), constraints="> 0")
    use_rotate_to_heading: bool = param(True, "Turn on the spot to the path's heading and to the "
                                              "goal's", constraints="not with allow_reversing")
    allow_reversing: bool = param(False, "Drive backwards along reversing path segments",
                                  constraints="not with use_rotate_to_heading")
    rotate_to_heading_min_angle: float = param(0.785, "Heading error above which the robot "
                                                      "turns on the spot (rad)",
                                               range=(0.0, math.pi))
    max_angular_accel: float = param(3.2, "Angular acceleration limit when turning on the spot "
                                          "(rad/s²)", range=(0.0, 100.0))
    max_robot_pose_search_dist: float = param(-1.0, "How far along the plan the robot's nearest "
                                                    "pose is searched (m); <= 0: half the local "
                                                    "costmap's largest side",
                                              range=(-1.0, 10_000.0))
    interpolate_curvature_after_goal: bool = param(False, "Extrapolate past the goal for the "
                                                          "fixed curvature lookahead")
    stateful: bool = param(True, "Once within the goal's xy tolerance, only rotate")
    use_cancel_deceleration: bool = param(False, "Decelerate to a stop on cancel")
    cancel_deceleration: float = param(3.2, "Deceleration on cancel (m/s²)", range=(0.0, 100.0))
    min_distance_to_obstacle: float = param(0.0, "Check the arc at least this far ahead (m); 0: "
                                                 "off", range=(0.0, 100.0))
    max_linear_vel: float = param(P3DX_MAX_LINEAR_VEL, "navlab: the robot's hard speed limit "
                                                       "(m/s); commands are scaled within it",
                                  range=(0.01, P3DX_MAX_LINEAR_VEL))
    max_angular_vel: float = param(P3DX_MAX_ANGULAR_VEL, "navlab: the robot's hard turn-rate "
                                                         "limit (rad/s)",
                                   range=(0.01, P3DX_MAX_ANGULAR_VEL))

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None, where: str = "FollowPath") -> "RPPParams":
        """Values from a dict, checked as the controller_server checks them."""
        return parameters_from(cls, params, cls.problem, where)

    def problem(self) -> tuple[str, str] | None:
        """``(parameter, reason)`` for a combination Nav2 or the robot cannot take."""
        if self.use_rotate_to_heading and self.allow_reversing:
            return "allow_reversing", ("use_rotate_to_heading and allow_reversing cannot both be "
                                       "true (as in Nav2)")
        if not 0.0 < self.desired_linear_vel <= self.max_linear_vel:
            return "desired_linear_vel", (f"expected 0 < v <= {self.max_linear_vel} (max_linear_vel, "
                                          f"the robot limit), got {self.desired_linear_vel}")
        if not 0.0 < self.rotate_to_heading_angular_vel <= self.max_angular_vel:
            return "rotate_to_heading_angular_vel", (
                f"expected 0 < w <= {self.max_angular_vel:.3f} (max_angular_vel, the robot limit), "
                f"got {self.rotate_to_heading_angular_vel}")
        for name in ("approach_velocity_scaling_dist", "regulated_linear_scaling_min_radius",
                     "cost_scaling_dist", "inflation_cost_scaling_factor"):
            if not getattr(self, name) > 0.0:
                return name, f"expected > 0, got {getattr(self, name)}"
        return at_most("min_lookahead_dist", self.min_lookahead_dist, "max_lookahead_dist",
                       self.max_lookahead_dist)

    def validate(self, where: str = "FollowPath") -> None:
        """Raise ValueError naming the parameter when the set is inconsistent."""
        problem = self.problem()
        if problem is not None:
            raise ValueError(f"{where}: parameter '{problem[0]}': {problem[1]}")


def _pose_xyyaw(p: Pose) -> tuple[float, float, float]:
    return p.position.x, p.position.y, p.orientation.yaw()


def circle_segment_intersection(p1: tuple[float, float], p2: tuple[float, float], r: float) -> tuple[float, float]:
    """Where the segment p1 -> p2 (p1 inside, p2 outside the circle of radius r about the
    origin) crosses the circle."""
    (x1, y1), (x2, y2) = p1, p2
    dx, dy = x2 - x1, y2 - y1
    a = dx * dx + dy * dy
    b = 2.0 * (x1 * dx + y1 * dy)
    c = x1 * x1 + y1 * y1 - r * r
    if a <= 0.0:
        return x2, y2
    t = (-b + math.sqrt(max(0.0, b * b - 4.0 * a * c))) / (2.0 * a)
    t = min(1.0, max(0.0, t))
    return x1 + t * dx, y1 + t * dy


class RegulatedPurePursuitController:
    """Nav2's FollowPath plugin: ``set_plan(path)`` then ``compute_velocity_commands(...)``."""

    Params = RPPParams

    def __init__(self, costmap: LayeredCostmap, params: RPPParams | None = None,
                 transform_pose: TransformPose | None = None, controller_frequency: float = 20.0) -> None:
        self.costmap = costmap
        self.transform_pose = transform_pose
        self.controller_frequency = controller_frequency  # controller_server's, for dt
        self.set_params(params or RPPParams())
        self.global_plan = Path()
        self._plan_xyyaw = np.zeros((0, 3))  # global_plan's poses as rows of x, y, yaw
        self.goal_dist_tol = 0.25
        self.has_reached_xy_tolerance = False
        self.cancelling = False
        self.finished_cancelling = False
        # For display: the carrot (robot frame) and the last collision-checked poses (costmap frame).
        self.carrot: tuple[float, float] | None = None
        self.local_trajectory: list[tuple[float, float, float]] = []
        self.transformed_plan: np.ndarray = np.zeros((0, 3))

    # --- plugin API -------------------------------------------------------------------------

    def set_params(self, params: RPPParams) -> None:
        """New parameters (checked), in effect from the next cycle; the speed limit is lifted
        (Nav2's dynamic parameter callback sets the base speed too)."""
        params.validate()
        self.params = dataclasses.replace(params)  # set_speed_limit changes its own copy
        self.base_desired_linear_vel = params.desired_linear_vel

    def set_plan(self, path: Path) -> None:
        """A new global plan (Nav2 ``setPlan``); resets the rotate-to-goal latch."""
        if not path.poses:
            raise InvalidPath("Received plan with zero length")
        self.global_plan = Path(header=path.header, poses=list(path.poses))
        self._plan_xyyaw = _path_xyyaw(self.global_plan)
        self.has_reached_xy_tolerance = False

    def reset(self) -> None:
        self.cancelling = False
        self.finished_cancelling = False
        self.has_reached_xy_tolerance = False

    def cancel(self) -> bool:
        """True when the robot may stop now (immediately unless ``use_cancel_deceleration``)."""
        if not self.params.use_cancel_deceleration:
            return True
        self.cancelling = True
        return self.finished_cancelling

    def set_speed_limit(self, speed_limit: float, percentage: bool) -> None:
        """Nav2 ``setSpeedLimit``; 0 restores the configured speed."""
        if speed_limit == 0.0:
            self.params.desired_linear_vel = self.base_desired_linear_vel
        elif percentage:
            self.params.desired_linear_vel = self.base_desired_linear_vel * speed_limit / 100.0
        else:
            self.params.desired_linear_vel = min(speed_limit, self.params.max_linear_vel)

    # --- path handling ----------------------------------------------------------------------

    def _costmap_extent(self) -> float:
        c = self.costmap.costmap
        return max(c.size_in_meters_x, c.size_in_meters_y) / 2.0

    def _robot_in_plan_frame(self, pose: PoseStamped) -> tuple[float, float, float]:
        frame = self.global_plan.header.frame_id
        if not frame or pose.header.frame_id == frame or not pose.header.frame_id:
            return _pose_xyyaw(pose.pose)
        if self.transform_pose is None:
            raise ControllerTFError(f"cannot transform the robot pose from '{pose.header.frame_id}' "
                                    f"to the plan frame '{frame}': no transform function given")
        try:
            return _pose_xyyaw(self.transform_pose(pose, frame).pose)
        except Exception as exc:  # the TF buffer's own exception types
            raise ControllerTFError(f"cannot transform the robot pose to '{frame}': {exc}") from exc

    def transform_global_plan(self, pose: PoseStamped) -> np.ndarray:
        """Prune passed poses and return the plan ahead, within the costmap's reach, in the
        robot frame as (N, 3) rows of x, y, yaw (Nav2 ``transformGlobalPlan``)."""
        if not self.global_plan.poses:
            raise InvalidPath("Received plan with zero length")
        rx, ry, ryaw = self._robot_in_plan_frame(pose)
        if len(self._plan_xyyaw) != len(self.global_plan.poses):  # poses set from outside
            self._plan_xyyaw = _path_xyyaw(self.global_plan)
        xy, yaw = self._plan_xyyaw[:, :2], self._plan_xyyaw[:, 2]
        search = self.params.max_robot_pose_search_dist
        if search <= 0.0:
            search = self._costmap_extent()
        extent = self._costmap_extent()
        begin, end = _plan_window(self._plan_xyyaw, rx, ry, search, extent)
        local = np.empty((end - begin, 3))
        _to_robot_frame(self._plan_xyyaw, begin, end, rx, ry, math.cos(ryaw), math.sin(ryaw), local)
        dyaw = yaw[begin:end] - ryaw
        local[:, 2] = np.arctan2(np.sin(dyaw), np.cos(dyaw))
        self.global_plan.poses = self.global_plan.poses[begin:]
        self._plan_xyyaw = self._plan_xyyaw[begin:]
        if len(local) == 0:
            raise InvalidPath("Resulting plan has 0 poses in it.")
        return local

    # --- geometry helpers -------------------------------------------------------------------

    def lookahead_distance(self, speed: Twist) -> float:
        p = self.params
        if not p.use_velocity_scaled_lookahead_dist:
            return p.lookahead_dist
        return min(max(abs(speed.linear.x) * p.lookahead_time, p.min_lookahead_dist), p.max_lookahead_dist)

    @staticmethod
    def lookahead_point(dist: float, plan: np.ndarray, interpolate_after_goal: bool = False) -> tuple[float, float, float]:
        """The plan point at ``dist`` from the robot (robot frame): the first pose at least
        ``dist`` away, moved back onto the circle along its segment; the last pose if none."""
        i = _first_at_least(plan, dist)
        if i < 0:
            last = plan[-1]
            if interpolate_after_goal and len(plan) > 1:
                prev = plan[-2]
                heading = math.atan2(last[1] - prev[1], last[0] - prev[0])
                far = (last[0] + 2 * dist * math.cos(heading), last[1] + 2 * dist * math.sin(heading))
                x, y = circle_segment_intersection((last[0], last[1]), far, dist)
                return x, y, float(last[2])
            return float(last[0]), float(last[1]), float(last[2])
        if i == 0:
            return float(plan[0, 0]), float(plan[0, 1]), float(plan[0, 2])
        x, y = circle_segment_intersection((plan[i - 1, 0], plan[i - 1, 1]), (plan[i, 0], plan[i, 1]), dist)
        return x, y, float(plan[i, 2])

    @staticmethod
    def cusp_distance(plan: np.ndarray) -> float:
        """Distance to the first direction reversal on the plan (inf if none)."""
        if len(plan) < 3:
            return math.inf
        a = plan[1:-1, :2] - plan[:-2, :2]
        b = plan[2:, :2] - plan[1:-1, :2]
        dots = (a * b).sum(axis=1)
        idx = np.flatnonzero(dots < 0.0)
        if len(idx) == 0:
            return math.inf
        i = int(idx[0]) + 1
        return float(math.hypot(plan[i, 0], plan[i, 1]))

    @staticmethod
    def curvature(x: float, y: float) -> float:
        d2 = x * x + y * y
        return 2.0 * y / d2 if d2 > 0.001 else 0.0

    # --- regulation ---------------------------------------------------------------------------

    def _rotate_to_heading(self, angle: float, speed: Twist) -> tuple[float, float]:
        p = self.params
        sign = 1.0 if angle > 0.0 else -1.0
        w = sign * p.rotate_to_heading_angular_vel
        dt = 1.0 / self.controller_frequency
        w = min(max(w, speed.angular.z - p.max_angular_accel * dt), speed.angular.z + p.max_angular_accel * dt)
        stop = math.sqrt(2.0 * p.max_angular_accel * abs(angle))  # do not overshoot the heading
        if abs(w) > stop:
            w = sign * stop
        return 0.0, w

    def _cost_velocity(self, v: float, pose_cost: float) -> float:
        p = self.params
        if pose_cost in (NO_INFORMATION, FREE_SPACE):
            return v
        # Distance to the obstacle recovered from the inflation formula.
        ratio = max(pose_cost, 1e-9) / (INSCRIBED_INFLATED_OBSTACLE - 1)
        dist = (-1.0 / p.inflation_cost_scaling_factor) * math.log(ratio) + self.costmap.inscribed_radius
        if dist < p.cost_scaling_dist:
            return v * (p.cost_scaling_gain * dist / p.cost_scaling_dist)
        return v

    def _apply_constraints(self, curvature: float, pose_cost: float, plan: np.ndarray, sign: float) -> float:
        p = self.params
        v = p.desired_linear_vel
        curvature_vel = cost_vel = v
        if p.use_regulated_linear_velocity_scaling and curvature != 0.0:
            radius = abs(1.0 / curvature)
            if radius < p.regulated_linear_scaling_min_radius:
                curvature_vel = v * (1.0 - abs(radius - p.regulated_linear_scaling_min_radius)
                                     / p.regulated_linear_scaling_min_radius)
        if p.use_cost_regulated_linear_velocity_scaling:
            cost_vel = self._cost_velocity(v, pose_cost)
        v = max(min(cost_vel, curvature_vel), p.regulated_linear_scaling_min_speed)
        # Approach: slow down over the last approach_velocity_scaling_dist of the path.
        remaining = _path_length(plan) if len(plan) > 1 else 0.0
        if remaining < p.approach_velocity_scaling_dist:
            to_last = math.hypot(plan[-1, 0], plan[-1, 1])
            approach = v * to_last / p.approach_velocity_scaling_dist
            v = min(v, max(approach, p.min_approach_linear_velocity))
        return sign * min(abs(v), p.desired_linear_vel)

    def _limit(self, v: float, w: float) -> tuple[float, float]:
        """Hard robot limits; an arc keeps its curvature when the angular limit binds."""
        p = self.params
        scale = 1.0
        if abs(v) > p.max_linear_vel:
            scale = p.max_linear_vel / abs(v)
        if abs(w) * scale > p.max_angular_vel:
            scale = p.max_angular_vel / abs(w)
        return v * scale, w * scale

    # --- collision ------------------------------------------------------------------------------

    def is_collision_imminent(self, pose: PoseStamped, v: float, w: float, carrot_dist: float) -> bool:
        """Forward-simulate (v, w) from ``pose`` (costmap frame) up to the carrot distance or the
        time limit, checking the footprint at each step (Nav2 ``isCollisionImminent``)."""
        x, y, yaw = _pose_xyyaw(pose.pose)
        steps = [(x, y, yaw)]  # the robot's own pose first
        res = self.costmap.costmap.resolution
        dt = 0.0
        if abs(v) < 0.01 and abs(w) > 0.01:
            # Time for the footprint's farthest point to sweep about one cell.
            dt = 2.0 * math.sin((res / 2.0) / self.costmap.circumscribed_radius) / abs(w)
        elif abs(v) >= 0.01:
            dt = res / abs(v)
        limit = self.params.max_allowed_time_to_collision_up_to_carrot if dt > 0.0 else 0.0
        if dt > 0.0 and self.params.min_distance_to_obstacle > 0.0 and abs(v) > 0.0:
            limit = max(limit, self.params.min_distance_to_obstacle / abs(v))
        cx, cy, cyaw = x, y, yaw
        i = 1
        while i * dt < limit:
            i += 1
            cx += dt * v * math.cos(cyaw)
            cy += dt * v * math.sin(cyaw)
            cyaw += dt * w
            if math.hypot(cx - x, cy - y) > carrot_dist:
                break
            steps.append((cx, cy, cyaw))
        hit = first_collision(self.costmap.costmap, np.asarray(steps, dtype=float),
                              self.costmap.footprint, self.costmap.params.track_unknown_space)
        self.local_trajectory = steps if hit is None else steps[:hit + 1]
        return hit is not None

    # --- the cycle ------------------------------------------------------------------------------

    def compute_velocity_commands(self, pose: PoseStamped, velocity: Twist,
                                  goal_checker: GoalCheckerLike | None = None) -> TwistStamped:
        """One control cycle: ``pose`` of the robot in the costmap frame, its current
        ``velocity``; the goal checker supplies the xy tolerance used for the final rotation.
        Raises InvalidPath, ControllerTFError or NoValidControl."""
        p = self.params
        if goal_checker is not None:
            tol_pose, _ = goal_checker.get_tolerances()
            self.goal_dist_tol = tol_pose.position.x
        self.local_trajectory, self.carrot = [], None
        plan = self.transform_global_plan(pose)
        self.transformed_plan = plan
        lookahead = self.lookahead_distance(velocity)
        if p.allow_reversing:
            lookahead = min(lookahead, self.cusp_distance(plan))
        cx, cy, _ = self.lookahead_point(lookahead, plan)
        self.carrot = (cx, cy)
        curvature = self.curvature(cx, cy)
        rot_x, rot_y = cx, cy
        if p.use_fixed_curvature_lookahead:
            rot_x, rot_y, _ = self.lookahead_point(p.curvature_lookahead_dist, plan,
                                                   p.interpolate_curvature_after_goal)
            curvature = self.curvature(rot_x, rot_y)
        sign = (1.0 if cx >= 0.0 else -1.0) if p.allow_reversing else 1.0
        angle_to_path = math.atan2(rot_y, rot_x)
        if sign < 0.0:
            angle_to_path = normalize_angle(angle_to_path + math.pi)
        if self._should_rotate_to_goal(cx, cy):
            v, w = self._rotate_to_heading(float(plan[-1, 2]), velocity)
        elif p.use_rotate_to_heading and abs(angle_to_path) > p.rotate_to_heading_min_angle:
            v, w = self._rotate_to_heading(angle_to_path, velocity)
        else:
            robot_cost = self.costmap.costmap.cost_at_world(pose.pose.position.x, pose.pose.position.y)
            v = self._apply_constraints(curvature, robot_cost, plan, sign)
            if self.cancelling:
                v = velocity.linear.x - sign * p.cancel_deceleration / self.controller_frequency
                if v * sign <= 0.0:
                    v = 0.0
                    self.finished_cancelling = True
            w = v * curvature
        v, w = self._limit(v, w)
        carrot_dist = math.hypot(cx, cy)
        if p.use_collision_detection and self.is_collision_imminent(pose, v, w, carrot_dist):
            raise NoValidControl("RegulatedPurePursuitController detected collision ahead!")
        cmd = TwistStamped(header=Header(stamp=pose.header.stamp, frame_id=pose.header.frame_id))
        cmd.twist.linear.x = v
        cmd.twist.angular.z = w
        return cmd

    def _should_rotate_to_goal(self, cx: float, cy: float) -> bool:
        if not self.params.use_rotate_to_heading:
            return False
        close = math.hypot(cx, cy) < self.goal_dist_tol
        if self.params.stateful:
            self.has_reached_xy_tolerance = self.has_reached_xy_tolerance or close
            return self.has_reached_xy_tolerance
        return close


@njit(cache=True)
def _plan_window(plan: np.ndarray, rx: float, ry: float, search: float,
                 extent: float) -> tuple[int, int]:
    """Nav2 ``transformGlobalPlan``'s pruning on (N, 3) plan rows: ``begin`` is the pose nearest
    the robot (first of equals) among those within ``search`` of path length from the plan's
    start (at least the first), ``end`` the first pose after it farther than ``extent`` from
    the robot (at least ``begin + 1``; N when none)."""
    n = plan.shape[0]
    upper = 1  # poses whose path length from the start is <= search (seg[0] = 0 counts)
    acc = 0.0
    if not 0.0 <= search:
        upper = 0
    for i in range(1, n):
        acc += math.hypot(plan[i, 0] - plan[i - 1, 0], plan[i, 1] - plan[i - 1, 1])
        if acc <= search:
            upper = i + 1
        else:
            break
    upper = max(1, min(upper, n))
    begin = 0
    best = math.inf
    for i in range(upper):
        d = math.hypot(plan[i, 0] - rx, plan[i, 1] - ry)
        if d < best or i == 0:
            best = d
            begin = i
    end = n
    for i in range(begin, n):
        if math.hypot(plan[i, 0] - rx, plan[i, 1] - ry) > extent:
            end = i
            break
    return begin, max(end, begin + 1)


@njit(cache=True)
def _to_robot_frame(plan: np.ndarray, begin: int, end: int, rx: float, ry: float, c: float,
                    s: float, out: np.ndarray) -> None:
    """Rows ``begin:end`` of the plan's x, y rotated into the robot frame (``c``, ``s``: cos and
    sin of the robot's yaw) into ``out[:, :2]``."""
    for i in range(begin, end):
        px = plan[i, 0] - rx
        py = plan[i, 1] - ry
        out[i - begin, 0] = c * px + s * py
        out[i - begin, 1] = -s * px + c * py


@njit(cache=True)
def _first_at_least(plan: np.ndarray, dist: float) -> int:
    """The first plan row at least ``dist`` from the origin (-1: none)."""
    for i in range(plan.shape[0]):
        if math.hypot(plan[i, 0], plan[i, 1]) >= dist:
            return i
    return -1


@njit(cache=True)
def _path_length(plan: np.ndarray) -> float:
    """The length of the plan's polyline, summed in numpy's (pairwise) order."""
    n = plan.shape[0]
    seg = np.empty(n - 1)
    for i in range(n - 1):
        seg[i] = math.hypot(plan[i + 1, 0] - plan[i, 0], plan[i + 1, 1] - plan[i, 1])
    return 0.0 + _pairwise_sum(seg, 0, n - 1)


def _path_xyyaw(path: Path) -> np.ndarray:
    """A path's poses as (N, 3) rows of x, y, yaw."""
    return np.array([(p.pose.position.x, p.pose.position.y, p.pose.orientation.yaw())
                     for p in path.poses], dtype=float).reshape(-1, 3)
