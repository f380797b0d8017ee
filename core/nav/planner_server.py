"""planner_server: the ComputePathToPose and ComputePathThroughPoses actions over the global costmap.

The node ``/planner_server`` declares its parameters and each planner's under its id
(``GridBased.tolerance``); planners are loaded through :data:`PLANNERS` (NavFn; Smac and
Theta* are stood in for by NavFn). A changed planner parameter applies to the next plan.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from core.io.params import ParameterSet
from core.messages import Header, Path, PoseStamped, Time
from core.nav.actions import (ActionServer, ComputePathThroughPosesError, ComputePathThroughPosesGoal,
                              ComputePathToPoseError, ComputePathToPoseGoal, GoalHandle, Result)
from core.nav.costmap_2d_ros import Costmap2DROS
from core.nav.node_utils import (NodeParameterGroups, declare_common, load_configured_plugins,
                                 parameter_set)
from core.nav.planner import NavfnPlanner, PlanningError
from core.parameters import NodeParameters, param
from core.plugins import ClassLoader
from core.tf import TransformException
from core.topics import TopicBus

NAVFN = "nav2_navfn_planner::NavfnPlanner"

PLANNERS: ClassLoader = ClassLoader("nav2_core::GlobalPlanner", "planner")
PLANNERS.register(NAVFN, NavfnPlanner)
for _type in ("nav2_smac_planner::SmacPlanner2D", "nav2_smac_planner::SmacPlannerHybrid",
              "nav2_smac_planner::SmacPlannerLattice", "nav2_theta_star_planner::ThetaStarPlanner"):
    PLANNERS.stand_in(_type, NAVFN)


@dataclass
class PlannerServerParams:
    """planner_server's own parameters (Nav2 names and defaults)."""

    expected_planner_frequency: float = param(1.0, "Rate the planners are expected to keep (Hz); "
                                                   "navlab plans on request and does not warn",
                                              range=(0.0, 1000.0))
    planner_plugins: list[str] = param(["GridBased"], "Planner ids; each one's type is <id>.plugin",
                                       read_only=True)


class PlannerServer:
    """Owns the planners (``planner_plugins``) and the global costmap; serves two actions.

    Plans are published on ``/plan`` (nav_msgs/Path) as Nav2 does.
    """

    name = "planner_server"

    def __init__(self, params: Mapping[str, Any] | ParameterSet | None, costmap: Costmap2DROS,
                 topics: TopicBus, where: str = "planner_server") -> None:
        self.parameters = NodeParameters("/planner_server")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.params: PlannerServerParams = groups.declare(PlannerServerParams, block)
        self.costmap = costmap
        self.topics = topics
        self.planners: dict[str, NavfnPlanner] = load_configured_plugins(
            groups, PLANNERS, block, self.params.planner_plugins, NAVFN, "planner_plugins", self.warnings)
        self.to_pose = _ComputePathToPose(self)
        self.through_poses = _ComputePathThroughPoses(self)

    def components(self) -> list[ActionServer]:
        return [self.to_pose, self.through_poses]

    def planner(self, planner_id: str) -> NavfnPlanner | None:
        if not planner_id and len(self.planners) == 1:
            return next(iter(self.planners.values()))
        return self.planners.get(planner_id)

    def unknown_planner(self, planner_id: str, code: int) -> Result:
        return Result(code, f"planner id '{planner_id}' is not one of {sorted(self.planners)}")

    def start_pose(self, goal_start: PoseStamped, use_start: bool) -> PoseStamped:
        if use_start:
            return goal_start
        pose = self.costmap.robot_pose()
        return PoseStamped(header=Header(frame_id=self.costmap.global_frame), pose=pose.to_pose())

    def plan(self, planner: NavfnPlanner, start: PoseStamped, goal: PoseStamped, now_ns: int) -> Path:
        return planner.create_plan(self.costmap.costmap, start, goal, Time.from_nanoseconds(now_ns))

    def publish(self, path: Path) -> None:
        self.topics.publish("/plan", path, self.name)


class _ComputePathToPose(ActionServer[ComputePathToPoseGoal]):
    action_name = "compute_path_to_pose"
    name = "planner_server/compute_path_to_pose"
    rate_hz = 100.0

    def __init__(self, server: PlannerServer) -> None:
        super().__init__()
        self.server = server

    def cycle(self, handle: GoalHandle, now_ns: int) -> Result:
        s, goal = self.server, handle.goal
        planner = s.planner(goal.planner_id)
        if planner is None:
            return s.unknown_planner(goal.planner_id, ComputePathToPoseError.INVALID_PLANNER)
        try:
            start = s.start_pose(goal.start, goal.use_start)
            path = s.plan(planner, start, goal.goal, now_ns)
        except TransformException as exc:
            return Result(ComputePathToPoseError.TF_ERROR, str(exc))
        except PlanningError as exc:
            return Result(exc.error_code, exc.reason)
        s.publish(path)
        return Result(value=path)


class _ComputePathThroughPoses(ActionServer[ComputePathThroughPosesGoal]):
    action_name = "compute_path_through_poses"
    name = "planner_server/compute_path_through_poses"
    rate_hz = 100.0

    def __init__(self, server: PlannerServer) -> None:
        super().__init__()
        self.server = server

    def cycle(self, handle: GoalHandle, now_ns: int) -> Result:
        s, goal = self.server, handle.goal
        if not goal.goals:
            return Result(ComputePathThroughPosesError.NO_VIAPOINTS_GIVEN, "no goals given")
        planner = s.planner(goal.planner_id)
        if planner is None:
            return s.unknown_planner(goal.planner_id, ComputePathThroughPosesError.INVALID_PLANNER)
        try:
            start = s.start_pose(goal.start, goal.use_start)
            poses: list[PoseStamped] = []
            for target in goal.goals:
                leg = s.plan(planner, start, target, now_ns)
                poses.extend(leg.poses if not poses else leg.poses[1:])
                start = target
        except TransformException as exc:
            return Result(ComputePathThroughPosesError.TF_ERROR, str(exc))
        except PlanningError as exc:  # the through-poses codes are the to-pose codes + 100
            return Result(exc.error_code + 100, exc.reason)
        path = Path(header=Header(stamp=Time.from_nanoseconds(now_ns), frame_id=s.costmap.global_frame),
                    poses=poses)
        s.publish(path)
        return Result(value=path)

