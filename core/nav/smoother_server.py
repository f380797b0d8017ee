"""smoother_server: the SmoothPath action with Nav2's SimpleSmoother over the global costmap.

SimpleSmoother moves each interior pose by gradient descent on two terms — stay near the
original path (``w_data``) and near the mid-point of its neighbours (``w_smooth``) — never into
an inscribed, lethal or unknown cell, until the change falls under ``tolerance`` or ``max_its``
(the descent itself is core.nav.planner.smooth_points). With ``check_for_collisions`` a
smoothed path whose poses touch lethal cells is refused, as Nav2 does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from core.messages import Duration, Header, Path, PoseStamped, Quaternion
from core.nav.actions import ActionServer, GoalHandle, Result
from core.nav.costmap_2d import LETHAL_OBSTACLE, flatten_params, read_params, sub_params
from core.nav.costmap_2d_ros import Costmap2DROS
from core.nav.planner import smooth_points

SMOOTHER_TYPES = ("nav2_smoother::SimpleSmoother",)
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
    tolerance: float = 1e-10
    max_its: int = 1000
    w_data: float = 0.2
    w_smooth: float = 0.3
    do_refinement: bool = True
    refinement_num: int = 2
    enforce_path_inversion: bool = True


class SmootherServer(ActionServer[SmoothPathGoal]):
    """The ``smooth_path`` action; the result's ``value`` is (smoothed path, was_completed)."""

    action_name = "smooth_path"
    name = "smoother_server"
    rate_hz = 100.0

    def __init__(self, params: Mapping[str, Any], costmap: Costmap2DROS, where: str = "smoother_server") -> None:
        super().__init__()
        flat = flatten_params(params)
        self.costmap = costmap
        self.smoothers: dict[str, SimpleSmootherParams] = {}
        for sid in flat.get("smoother_plugins", ["simple_smoother"]):
            sub = sub_params(flat, sid)
            kind = str(sub.pop("plugin", SMOOTHER_TYPES[0])).replace("/", "::")
            if kind not in SMOOTHER_TYPES:
                raise ValueError(f"{where}.{sid}.plugin: navlab provides {SMOOTHER_TYPES[0]}, got {kind!r}")
            self.smoothers[sid] = read_params(SimpleSmootherParams, sub, f"{where}.{sid}")

    def cycle(self, handle: GoalHandle[SmoothPathGoal], now_ns: int) -> Result:
        goal = handle.goal
        sid = goal.smoother_id or (next(iter(self.smoothers)) if len(self.smoothers) == 1 else "")
        params = self.smoothers.get(sid)
        if params is None:
            return Result(INVALID_SMOOTHER, f"smoother id '{goal.smoother_id}' is not one of "
                                            f"{sorted(self.smoothers)}")
        if len(goal.path.poses) < 2:
            return Result(INVALID_PATH, "Requested path to smooth is empty or has one pose")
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
