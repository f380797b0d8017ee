"""smoother_server: the SmoothPath action with Nav2's SimpleSmoother over the global costmap.

SimpleSmoother moves each interior pose by gradient descent on two terms — stay near the
original path (``w_data``) and near the mid-point of its neighbours (``w_smooth``) — never into
an inscribed, lethal or unknown cell, until the change falls under ``tolerance`` or ``max_its``
(the descent itself is core.nav.planner.smooth_points). With ``check_for_collisions`` a
smoothed path whose poses touch lethal cells is refused, as Nav2 does.

The node ``/smoother_server`` declares each smoother's parameters under its id
(``simple_smoother.w_smooth``); smoothers are loaded through :data:`SMOOTHERS`
(ConstrainedSmoother and SavitzkyGolaySmoother are stood in for by SimpleSmoother).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from core.io.params import ParameterSet
from core.messages import Duration, Header, Path, PoseStamped, Quaternion
from core.nav.actions import ActionServer, GoalHandle, Result
from core.nav.costmap_2d import LETHAL_OBSTACLE
from core.nav.costmap_2d_ros import Costmap2DROS
from core.nav.node_utils import (NodeParameterGroups, declare_common, load_configured_plugins,
                                 parameter_set)
from core.nav.planner import smooth_points
from core.parameters import NodeParameters, param
from core.plugins import ClassLoader

# nav2_msgs/action/SmoothPath error codes.
UNKNOWN, INVALID_SMOOTHER, TIMEOUT, SMOOTHED_PATH_IN_COLLISION, FAILED_TO_SMOOTH_PATH, INVALID_PATH = \
    500, 501, 502, 503, 504, 505


@dataclass
class SmoothPathGoal:
    path: Path
    smoother_id: str = ""
    max_smoothing_duration: Duration = field(default_factory=lambda: Duration(3))
    check_for_collisions: bool = False


@dataclass
class SimpleSmootherParams:
    """SimpleSmoother's parameters (Nav2 names and defaults)."""

    tolerance: float = param(1e-10, "Stop when the path moves less than this in an iteration",
                             range=(0.0, 1.0))
    max_its: int = param(1000, "Iterations at most", range=(1, 1_000_000))
    w_data: float = param(0.2, "Weight of staying near the original path", range=(0.0, 1.0))
    w_smooth: float = param(0.3, "Weight of straightening", range=(0.0, 0.5))
    do_refinement: bool = param(True, "Smooth the smoothed path again")
    refinement_num: int = param(2, "How many times to smooth again", range=(1, 100))
    enforce_path_inversion: bool = param(True, "Do not smooth across direction reversals")


class SimpleSmoother:
    """nav2_smoother::SimpleSmoother: its parameters (the descent is smooth_points)."""

    Params = SimpleSmootherParams

    def __init__(self) -> None:
        self.params = SimpleSmootherParams()

    def set_params(self, params: SimpleSmootherParams) -> None:
        self.params = params


SIMPLE = "nav2_smoother::SimpleSmoother"
SMOOTHERS: ClassLoader = ClassLoader("nav2_core::Smoother", "smoother")
SMOOTHERS.register(SIMPLE, SimpleSmoother)
for _type in ("nav2_constrained_smoother::ConstrainedSmoother", "nav2_smoother::SavitzkyGolaySmoother"):
    SMOOTHERS.stand_in(_type, SIMPLE)


@dataclass
class SmootherServerParams:
    """smoother_server's own parameters."""

    smoother_plugins: list[str] = param(["simple_smoother"], "Smoother ids; each one's type is "
                                                             "<id>.plugin", read_only=True)


class SmootherServer(ActionServer[SmoothPathGoal]):
    """The ``smooth_path`` action; the result's ``value`` is (smoothed path, was_completed)."""

    action_name = "smooth_path"
    name = "smoother_server"
    rate_hz = 100.0

    def __init__(self, params: Mapping[str, Any] | ParameterSet | None, costmap: Costmap2DROS,
                 where: str = "smoother_server") -> None:
        super().__init__()
        self.parameters = NodeParameters("/smoother_server")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.params: SmootherServerParams = groups.declare(SmootherServerParams, block)
        self.costmap = costmap
        self.smoothers: dict[str, SimpleSmoother] = load_configured_plugins(
            groups, SMOOTHERS, block, self.params.smoother_plugins, SIMPLE, "smoother_plugins",
            self.warnings)

    def cycle(self, handle: GoalHandle[SmoothPathGoal], now_ns: int) -> Result:
        goal = handle.goal
        sid = goal.smoother_id or (next(iter(self.smoothers)) if len(self.smoothers) == 1 else "")
        smoother = self.smoothers.get(sid)
        if smoother is None:
            return Result(INVALID_SMOOTHER, f"smoother id '{goal.smoother_id}' is not one of "
                                            f"{sorted(self.smoothers)}")
        if len(goal.path.poses) < 2:
            return Result(INVALID_PATH, "Requested path to smooth is empty or has one pose")
        params = smoother.params
        grid = self.costmap.costmap
        pts = np.array([(p.pose.position.x, p.pose.position.y) for p in goal.path.poses])
        for _ in range(params.refinement_num if params.do_refinement else 1):
            pts = smooth_points(pts, grid, params.w_data, params.w_smooth, params.max_its, params.tolerance)
        if goal.check_for_collisions:
            mx, my, inside = grid.world_to_map_array(pts[:, 0], pts[:, 1])
            if not inside.all() or (grid.data[my, mx] >= LETHAL_OBSTACLE).any():
                return Result(SMOOTHED_PATH_IN_COLLISION, "Smoothed Path collided")
        return Result(value=(self._path(goal.path, pts), True))

    @staticmethod
    def _path(original: Path, pts: np.ndarray) -> Path:
        poses = []
        for i, (x, y) in enumerate(pts):
            j = min(i + 1, len(pts) - 1)
            k = j - 1 if j == i else i
            yaw = float(np.arctan2(pts[j, 1] - pts[k, 1], pts[j, 0] - pts[k, 0]))
            ps = PoseStamped(header=original.poses[i].header)
            ps.pose.position.x, ps.pose.position.y = float(x), float(y)
            ps.pose.orientation = Quaternion.from_yaw(yaw)
            poses.append(ps)
        poses[-1].pose.orientation = original.poses[-1].pose.orientation
        return Path(header=Header(stamp=original.header.stamp, frame_id=original.header.frame_id), poses=poses)
