"""A NavFn-like global planner (nav2_navfn_planner semantics) over a :class:`Costmap2D`.

Cells become graph nodes with NavFn's traversal cost ``neutral_cost + cost_factor * cost``
(NavFn's COST_NEUTRAL = 50, COST_FACTOR = 0.8); inscribed (253) and lethal (254) cells are
walls; unknown (255) cells cost as much as the dearest free cell when ``allow_unknown``.
Moves are 8-connected (no corner cutting), an edge costing its length in cells times the mean
of its two cells' costs. Dijkstra runs in scipy's compiled ``csgraph.dijkstra``; ``use_astar``
switches to a heapq A* with an admissible octile heuristic (same paths, but in pure Python it
is several times slower than the compiled Dijkstra on cost-weighted maps, so the default stays
Dijkstra as in Nav2). When the goal cannot be reached,
the reachable cell nearest the goal within ``tolerance`` is used, as NavFn does. The cell path is
then smoothed (Nav2 SimpleSmoother's data/smoothness gradient descent, never into an inscribed
cell) and returned as a nav_msgs/Path with orientations along the path and the goal's
orientation at the end.

Failures raise a :class:`PlanningError` subclass carrying the ComputePathToPose error code.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from core.nav.actions import ComputePathToPoseError
from core.messages import Header, Path, Point, Pose, PoseStamped, Quaternion, Time
from core.nav.costmap_2d import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from core.nav.node_utils import parameters_from
from core.parameters import param

# nav2_msgs/action/ComputePathToPose result error codes.
UNKNOWN = ComputePathToPoseError.UNKNOWN
START_OUTSIDE_MAP = ComputePathToPoseError.START_OUTSIDE_MAP
GOAL_OUTSIDE_MAP = ComputePathToPoseError.GOAL_OUTSIDE_MAP
START_OCCUPIED = ComputePathToPoseError.START_OCCUPIED
GOAL_OCCUPIED = ComputePathToPoseError.GOAL_OCCUPIED
NO_VALID_PATH = ComputePathToPoseError.NO_VALID_PATH


class PlanningError(Exception):
    """A plan could not be made; ``error_code`` is the ComputePathToPose code, ``reason`` text."""

    error_code = UNKNOWN

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class StartOutsideMapBounds(PlanningError):
    error_code = START_OUTSIDE_MAP


class GoalOutsideMapBounds(PlanningError):
    error_code = GOAL_OUTSIDE_MAP


class StartOccupied(PlanningError):
    error_code = START_OCCUPIED


class GoalOccupied(PlanningError):
    error_code = GOAL_OCCUPIED


class NoValidPathCouldBeFound(PlanningError):
    error_code = NO_VALID_PATH


@dataclass
class NavfnParams:
    """GridBased (NavfnPlanner) parameters: Nav2's four, then navlab's search and smoothing
    constants."""

    tolerance: float = param(0.5, "How far from an unreachable goal the plan may end (m)",
                             range=(0.0, 100.0))
    use_astar: bool = param(False, "Search with A* instead of Dijkstra")
    allow_unknown: bool = param(True, "Plan through unknown cells")
    use_final_approach_orientation: bool = param(False, "End with the heading of the path's last "
                                                        "segment instead of the goal's")
    neutral_cost: float = param(50.0, "navlab: cost of a free cell (NavFn's COST_NEUTRAL)",
                                range=(1.0, 1000.0))
    cost_factor: float = param(0.8, "navlab: weight of the costmap cost (NavFn's COST_FACTOR)",
                               range=(0.0, 100.0))
    smooth_path: bool = param(True, "navlab: smooth the cell path (SimpleSmoother's terms)")
    w_data: float = param(0.2, "navlab: smoothing weight of staying near the cell path",
                          range=(0.0, 1.0))
    w_smooth: float = param(0.3, "navlab: smoothing weight of straightening", range=(0.0, 0.5))
    max_its: int = param(200, "navlab: smoothing iterations at most", range=(0, 100_000))

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None, where: str = "GridBased") -> "NavfnParams":
        """Values from a dict, checked as the planner_server checks them."""
        return parameters_from(cls, params, None, where)


# A robot whose centre sits in an inscribed cell may still leave it: inscribed cells this close
# to the start are passable (NavFn clears only the start cell, which often strands the robot).
_START_ESCAPE_RADIUS = 0.3
_SQRT2 = math.sqrt(2.0)
_MOVES = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
          (1, 1, _SQRT2), (1, -1, _SQRT2), (-1, 1, _SQRT2), (-1, -1, _SQRT2)]


@dataclass
class _GridGraph:
    """The fixed 8-neighbour edge structure of a grid shape, sorted by source cell."""

    src: np.ndarray
    dst: np.ndarray
    length: np.ndarray
    diagonal_edges: np.ndarray  # indices of the diagonal edges
    corner_a: np.ndarray  # for each diagonal edge, the two side cells that must be free
    corner_b: np.ndarray
    matrix: csr_matrix  # the CSR structure, reused: each plan writes its weights into .data


_GRAPHS: dict[tuple[int, int], _GridGraph] = {}
# Dijkstra first searches up to this many times the neutral cost of the straight line.
_SEARCH_LIMIT_FACTOR = 4.0


def _grid_graph(size_x: int, size_y: int) -> _GridGraph:
    key = (size_x, size_y)
    if key in _GRAPHS:
        return _GRAPHS[key]
    mx, my = np.meshgrid(np.arange(size_x), np.arange(size_y))
    mx, my = mx.ravel(), my.ravel()
    parts = []
    for dx, dy, length in _MOVES:
        ok = (mx + dx >= 0) & (mx + dx < size_x) & (my + dy >= 0) & (my + dy < size_y)
        s = my[ok] * size_x + mx[ok]
        d = s + dy * size_x + dx
        diag = dx != 0 and dy != 0
        ca = s + dx if diag else np.full_like(s, -1)
        cb = s + dy * size_x if diag else np.full_like(s, -1)
        parts.append((s, d, np.full(len(s), length), ca, cb))
    src, dst, length, ca, cb = (np.concatenate(p) for p in zip(*parts))
    order = np.argsort(src, kind="stable")
    src, dst, length, ca, cb = src[order], dst[order], length[order], ca[order], cb[order]
    n = size_x * size_y
    indptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n))])
    matrix = csr_matrix((np.ones(len(dst)), dst, indptr), shape=(n, n))
    diagonal = np.flatnonzero(ca >= 0)
    graph = _GridGraph(src.astype(np.int32), dst.astype(np.int32), length, diagonal,
                       ca[diagonal], cb[diagonal], matrix)
    _GRAPHS[key] = graph
    return graph


def _yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion.from_yaw(yaw)


class NavfnPlanner:
    """``create_plan(costmap, start, goal) -> Path``, as Nav2's GridBased planner plugin."""

    Params = NavfnParams

    def __init__(self, params: NavfnParams | None = None) -> None:
        self.params = params or NavfnParams()

    def set_params(self, params: NavfnParams) -> None:
        """New parameters, used from the next plan."""
        self.params = params

    # --- costs ------------------------------------------------------------------------------

    def _cell_costs(self, costmap: Costmap2D, start: int) -> tuple[np.ndarray, np.ndarray]:
        """Per-cell traversal cost (flat) and passable mask."""
        raw = costmap.data.ravel()
        p = self.params
        cost = p.neutral_cost + p.cost_factor * raw.astype(float)
        passable = raw < INSCRIBED_INFLATED_OBSTACLE
        if p.allow_unknown:
            unknown = raw == NO_INFORMATION
            passable |= unknown
            cost[unknown] = p.neutral_cost + p.cost_factor * (INSCRIBED_INFLATED_OBSTACLE - 1)
        # Let the robot out of an inscribed area around its own start.
        sx, sy = start % costmap.size_x, start // costmap.size_x
        r = int(_START_ESCAPE_RADIUS / costmap.resolution)
        x0, x1 = max(0, sx - r), min(costmap.size_x, sx + r + 1)
        y0, y1 = max(0, sy - r), min(costmap.size_y, sy + r + 1)
        win = costmap.data[y0:y1, x0:x1]
        yy, xx = np.mgrid[y0:y1, x0:x1]
        near = (np.hypot(xx - sx, yy - sy) <= r) & (win == INSCRIBED_INFLATED_OBSTACLE)
        passable[(yy[near] * costmap.size_x + xx[near])] = True
        passable[start] = True
        cost = np.minimum(cost, p.neutral_cost + p.cost_factor * (INSCRIBED_INFLATED_OBSTACLE - 1))
        return cost, passable

    # --- search -----------------------------------------------------------------------------

    def _dijkstra(self, costmap: Costmap2D, cost: np.ndarray, passable: np.ndarray,
                  start: int, limit: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
        g = _grid_graph(costmap.size_x, costmap.size_y)
        # The edge structure is fixed; an edge into or out of a wall, or a diagonal that cuts
        # a wall's corner, weighs +inf (never relaxed), so no per-plan graph is built.
        blocked = np.where(passable, 0.0, np.inf)
        half = 0.5 * cost + blocked  # length × (half[src] + half[dst]) is the edge's weight
        weight = g.length * (half[g.src] + half[g.dst])
        d = g.diagonal_edges
        weight[d] += blocked[g.corner_a] + blocked[g.corner_b]
        graph = g.matrix
        graph.data = weight
        dist, pred = dijkstra(graph, directed=True, indices=start, return_predecessors=True,
                              limit=limit)
        return dist, pred

    def _astar(self, costmap: Costmap2D, cost: np.ndarray, passable: np.ndarray,
               start: int, goal: int) -> list[int] | None:
        w = costmap.size_x
        cost_l = cost.tolist()
        pass_l = passable.tolist()
        h_scale = self.params.neutral_cost
        gx, gy = goal % w, goal // w
        n = costmap.size_x * costmap.size_y
        best = [math.inf] * n
        parent = [-1] * n
        best[start] = 0.0
        heap = [(0.0, start)]
        size_x, size_y = costmap.size_x, costmap.size_y
        while heap:
            f, u = heapq.heappop(heap)
            if u == goal:
                break
            gu = best[u]
            ux, uy = u % w, u // w
            # Stale entry check: f was gu + h when pushed.
            dxg, dyg = abs(ux - gx), abs(uy - gy)
            if f > gu + h_scale * (max(dxg, dyg) + (_SQRT2 - 1.0) * min(dxg, dyg)) + 1e-9:
                continue
            cu = cost_l[u]
            for dx, dy, length in _MOVES:
                vx, vy = ux + dx, uy + dy
                if vx < 0 or vy < 0 or vx >= size_x or vy >= size_y:
                    continue
                v = vy * w + vx
                if not pass_l[v]:
                    continue
                if dx and dy and not (pass_l[uy * w + vx] and pass_l[vy * w + ux]):
                    continue
                nd = gu + length * 0.5 * (cu + cost_l[v])
                if nd < best[v]:
                    best[v] = nd
                    parent[v] = u
                    ddx, ddy = abs(vx - gx), abs(vy - gy)
                    heapq.heappush(heap, (nd + h_scale * (max(ddx, ddy) + (_SQRT2 - 1.0) * min(ddx, ddy)), v))
        if parent[goal] < 0 and goal != start:
            return None
        path = [goal]
        while path[-1] != start:
            path.append(parent[path[-1]])
        return path[::-1]

    # --- plan -------------------------------------------------------------------------------

    def create_plan(self, costmap: Costmap2D, start: PoseStamped, goal: PoseStamped,
                    stamp: Time | None = None) -> Path:
        """Plan from ``start`` to ``goal`` (both in the costmap's frame). Raises PlanningError."""
        sx, sy = start.pose.position.x, start.pose.position.y
        gx, gy = goal.pose.position.x, goal.pose.position.y
        s_cell = costmap.world_to_map(sx, sy)
        if s_cell is None:
            raise StartOutsideMapBounds(f"start ({sx:.2f}, {sy:.2f}) is outside the map")
        g_cell = costmap.world_to_map(gx, gy)
        if g_cell is None:
            raise GoalOutsideMapBounds(f"goal ({gx:.2f}, {gy:.2f}) is outside the map")
        if costmap.get_cost(*s_cell) == LETHAL_OBSTACLE:
            raise StartOccupied(f"start ({sx:.2f}, {sy:.2f}) is in a lethal cell")
        goal_cost = costmap.get_cost(*g_cell)
        if self.params.tolerance <= 0.0 and goal_cost == LETHAL_OBSTACLE:
            raise GoalOccupied(f"goal ({gx:.2f}, {gy:.2f}) is in a lethal cell")

        w = costmap.size_x
        s_idx = s_cell[1] * w + s_cell[0]
        g_idx = g_cell[1] * w + g_cell[0]
        cost, passable = self._cell_costs(costmap, s_idx)
        cells: list[int] | None = None
        if self.params.use_astar and passable[g_idx]:
            cells = self._astar(costmap, cost, passable, s_idx, g_idx)
        if cells is None:
            # Search only as far as a path to the goal could plausibly cost; every cell settled
            # within the limit has its exact distance. If the goal is not among them (a long
            # detour, or a goal in an obstacle needing the tolerance), search everything.
            straight = math.hypot(g_cell[0] - s_cell[0], g_cell[1] - s_cell[1])
            limit = _SEARCH_LIMIT_FACTOR * self.params.neutral_cost * (straight + 10.0)
            dist, pred = self._dijkstra(costmap, cost, passable, s_idx, limit)
            if not np.isfinite(dist[g_idx]):
                dist, pred = self._dijkstra(costmap, cost, passable, s_idx)
            target = self._pick_target(costmap, dist, passable, g_idx, gx, gy)
            if target is None:
                raise NoValidPathCouldBeFound(
                    f"goal ({gx:.2f}, {gy:.2f}) is enclosed / no valid path from "
                    f"({sx:.2f}, {sy:.2f}) (tolerance {self.params.tolerance:.2f} m)")
            cells = [target]
            while cells[-1] != s_idx:
                cells.append(int(pred[cells[-1]]))
            cells.reverse()
        reached_goal = cells[-1] == g_idx
        pts = self._cells_to_points(costmap, cells, (sx, sy), (gx, gy) if reached_goal else None)
        if self.params.smooth_path:
            pts = smooth_points(pts, costmap, self.params.w_data, self.params.w_smooth, self.params.max_its)
        return self._to_path(pts, goal, costmap.frame_id, stamp or goal.header.stamp)

    def _pick_target(self, costmap: Costmap2D, dist: np.ndarray, passable: np.ndarray,
                     g_idx: int, gx: float, gy: float) -> int | None:
        if np.isfinite(dist[g_idx]) and passable[g_idx]:
            return g_idx
        tol = self.params.tolerance
        if tol <= 0.0:
            return None
        # Reachable cell nearest the goal within tolerance (NavFn's tolerance search).
        r = int(math.ceil(tol / costmap.resolution))
        gmx, gmy = g_idx % costmap.size_x, g_idx // costmap.size_x
        x0, x1 = max(0, gmx - r), min(costmap.size_x, gmx + r + 1)
        y0, y1 = max(0, gmy - r), min(costmap.size_y, gmy + r + 1)
        yy, xx = np.mgrid[y0:y1, x0:x1]
        idx = (yy * costmap.size_x + xx).ravel()
        cx = costmap.origin_x + (xx.ravel() + 0.5) * costmap.resolution
        cy = costmap.origin_y + (yy.ravel() + 0.5) * costmap.resolution
        d = np.hypot(cx - gx, cy - gy)
        ok = (d <= tol) & np.isfinite(dist[idx])
        if not ok.any():
            return None
        cand = np.flatnonzero(ok)
        best = cand[np.lexsort((dist[idx[cand]], d[cand]))[0]]
        return int(idx[best])

    @staticmethod
    def _cells_to_points(costmap: Costmap2D, cells: list[int], start: tuple[float, float],
                         goal: tuple[float, float] | None) -> np.ndarray:
        arr = np.asarray(cells)
        pts = np.column_stack([costmap.origin_x + (arr % costmap.size_x + 0.5) * costmap.resolution,
                               costmap.origin_y + (arr // costmap.size_x + 0.5) * costmap.resolution])
        pts[0] = start
        if goal is not None:
            pts[-1] = goal
        if len(pts) == 1:
            pts = np.vstack([pts, pts[-1]])
        return pts

    def _to_path(self, pts: np.ndarray, goal: PoseStamped, frame_id: str, stamp: Time) -> Path:
        d = np.diff(pts, axis=0)
        yaws = np.arctan2(d[:, 1], d[:, 0]).tolist()
        goal_yaw = goal.pose.orientation.yaw()
        final = yaws[-1] if (self.params.use_final_approach_orientation and len(yaws)) else goal_yaw
        yaws.append(final)
        header = Header(stamp=stamp, frame_id=frame_id)
        poses = [PoseStamped(header=Header(stamp=stamp, frame_id=frame_id),
                             pose=Pose(position=Point(x=float(x), y=float(y)), orientation=_yaw_quaternion(yaw)))
                 for (x, y), yaw in zip(pts.tolist(), yaws)]
        return Path(header=header, poses=poses)


def smooth_points(pts: np.ndarray, costmap: Costmap2D, w_data: float = 0.2, w_smooth: float = 0.3,
                  max_its: int = 200, tolerance: float = 1e-10) -> np.ndarray:
    """Gradient-descent smoothing of a polyline (Nav2 SimpleSmoother's terms), ends fixed.
    A point that would move into an inscribed, lethal or unknown cell keeps its previous place."""
    if len(pts) < 3:
        return pts
    orig = pts.copy()
    y = pts.copy()
    for _ in range(max_its):
        step = w_data * (orig[1:-1] - y[1:-1]) + w_smooth * (y[:-2] + y[2:] - 2.0 * y[1:-1])
        new = y[1:-1] + step
        mx, my, inside = costmap.world_to_map_array(new[:, 0], new[:, 1])
        ok = inside.copy()
        ok[inside] = costmap.data[my[inside], mx[inside]] < INSCRIBED_INFLATED_OBSTACLE
        new[~ok] = y[1:-1][~ok]
        change = float(np.abs(new - y[1:-1]).sum())
        y[1:-1] = new
        if change < tolerance:
            break
    return y

