"""A NavFn-like global planner (nav2_navfn_planner semantics) over a :class:`Costmap2D`.

Cells become graph nodes with NavFn's traversal cost ``neutral_cost + cost_factor * cost``
(NavFn's COST_NEUTRAL = 50, COST_FACTOR = 0.8); inscribed (253) and lethal (254) cells are
walls; unknown (255) cells cost as much as the dearest free cell when ``allow_unknown``.
Moves are 8-connected (no corner cutting), an edge costing its length in cells times the mean
of its two cells' costs. Dijkstra runs in a numba-compiled kernel (:func:`_dijkstra_kernel`: a
binary heap with decrease-key, edge weights computed from the cell costs as it goes) from the
start and stops once the goal is settled, as NavFn stops once its propagation reaches the
start; the full search is run only when the goal is not reached (for the tolerance search).
``use_astar`` switches to a heapq A* with an admissible octile heuristic (same path costs, but
in pure Python, so the default stays Dijkstra as in Nav2). When the goal cannot be reached,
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
from numba import njit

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


# The 8 moves as (dx, dy); the first four are straight, the last four diagonal.
_DX = (1, -1, 0, 0, 1, 1, -1, -1)
_DY = (0, 0, 1, -1, 1, -1, 1, -1)


@njit(cache=True)
def _sift_up(heap_key: np.ndarray, heap_node: np.ndarray, pos: np.ndarray, i: int,
             k: float, v: int) -> None:
    """Place node ``v`` with key ``k`` at heap slot ``i`` or above."""
    while i > 0:
        parent = (i - 1) >> 1
        if heap_key[parent] <= k:
            break
        u = heap_node[parent]
        heap_key[i] = heap_key[parent]
        heap_node[i] = u
        pos[u] = i
        i = parent
    heap_key[i] = k
    heap_node[i] = v
    pos[v] = i


@njit(cache=True)
def _pop_root(heap_key: np.ndarray, heap_node: np.ndarray, pos: np.ndarray, size: int) -> int:
    """Remove the root (read it first); returns the new size."""
    pos[heap_node[0]] = -2  # settled
    size -= 1
    if size == 0:
        return 0
    k = heap_key[size]
    v = heap_node[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and heap_key[child + 1] < heap_key[child]:
            child += 1
        if heap_key[child] >= k:
            break
        heap_key[i] = heap_key[child]
        heap_node[i] = heap_node[child]
        pos[heap_node[i]] = i
        i = child
    heap_key[i] = k
    heap_node[i] = v
    pos[v] = i
    return size


@njit(cache=True)
def _dijkstra_kernel(half: np.ndarray, passable: np.ndarray, size_x: int, size_y: int,
                     start: int, stop_at: int, dist: np.ndarray, pred: np.ndarray) -> bool:
    """Dijkstra over the 8-connected grid from ``start``: ``half`` is half of each cell's
    traversal cost, ``passable`` (uint8) the cells a path may use. An edge u → v weighs its
    length in cells times ``half[u] + half[v]``; a diagonal needs both side cells passable (no
    corner cutting). Fills ``dist`` (inf where not reached) and ``pred`` (-1: none); stops once
    ``stop_at`` is settled (-1: search everything). True when ``stop_at`` was settled.
    The queue is a binary heap with decrease-key (``pos``: a cell's heap slot, -1 never
    queued, -2 settled)."""
    n = size_x * size_y
    heap_key = np.empty(n, dtype=np.float64)
    heap_node = np.empty(n, dtype=np.int32)
    pos = np.full(n, -1, dtype=np.int32)
    dist[:] = np.inf
    pred[:] = -1
    dist[start] = 0.0
    _sift_up(heap_key, heap_node, pos, 0, 0.0, start)
    size = 1
    sqrt2 = math.sqrt(2.0)
    while size > 0:
        u = heap_node[0]
        du = heap_key[0]
        size = _pop_root(heap_key, heap_node, pos, size)
        if u == stop_at:
            return True
        ux = u % size_x
        uy = u // size_x
        hu = half[u]
        for k in range(8):
            vx = ux + _DX[k]
            vy = uy + _DY[k]
            if vx < 0 or vy < 0 or vx >= size_x or vy >= size_y:
                continue
            v = vy * size_x + vx
            if pos[v] == -2 or not passable[v]:
                continue
            if k >= 4:
                if not passable[uy * size_x + vx] or not passable[vy * size_x + ux]:
                    continue
                nd = du + sqrt2 * (hu + half[v])
            else:
                nd = du + 1.0 * (hu + half[v])
            if nd < dist[v]:
                dist[v] = nd
                pred[v] = u
                i = pos[v]
                if i < 0:
                    i = size
                    size += 1
                _sift_up(heap_key, heap_node, pos, i, nd, v)
    return stop_at < 0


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
        """Per-cell traversal cost (flat) and passable mask: ``neutral_cost + cost_factor *
        cost``, capped at an inscribed cell's (an unknown cell costs that much), through one
        table of the 256 cost values."""
        raw = costmap.data.ravel()
        p = self.params
        cap = p.neutral_cost + p.cost_factor * (INSCRIBED_INFLATED_OBSTACLE - 1)
        table = np.minimum(p.neutral_cost + p.cost_factor * np.arange(256, dtype=float), cap)
        cost = table[raw]
        open_table = np.arange(256) < INSCRIBED_INFLATED_OBSTACLE
        open_table[NO_INFORMATION] = p.allow_unknown
        passable = open_table[raw]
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
        return cost, passable

    # --- search -----------------------------------------------------------------------------

    def _dijkstra(self, costmap: Costmap2D, cost: np.ndarray, passable: np.ndarray,
                  start: int, stop_at: int = -1) -> tuple[np.ndarray, np.ndarray]:
        """Distances and predecessors from ``start`` (see :func:`_dijkstra_kernel`); with
        ``stop_at`` only that cell's predecessor chain is final."""
        n = costmap.size_x * costmap.size_y
        dist = np.empty(n, dtype=np.float64)
        pred = np.empty(n, dtype=np.int32)
        _dijkstra_kernel(0.5 * cost, passable.view(np.uint8), costmap.size_x, costmap.size_y,
                         start, stop_at, dist, pred)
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
            # Stop once the goal is settled; when it is not reached (enclosed, or in an
            # obstacle and needing the tolerance), every reachable cell's distance is needed.
            # (A goal that is never settled leaves the search exhausted: dist is complete.)
            dist, pred = self._dijkstra(costmap, cost, passable, s_idx,
                                        g_idx if passable[g_idx] else -1)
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
        poses = [PoseStamped(Header(stamp, frame_id), Pose(Point(x, y), _yaw_quaternion(yaw)))
                 for (x, y), yaw in zip(pts.tolist(), yaws)]  # tolist(): Python floats
        return Path(header=header, poses=poses)


@njit(cache=True)
def _pairwise_leaf(a: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise summation of at most 128 values: 8 running sums, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    m = n - n % 8
    while i < m:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def _pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` added in numpy's order (pairwise: halves cut at multiples of 8
    down to blocks of 128), so the smoother stops at the very iteration the numpy version
    did. The recursion runs on an explicit stack."""
    if n <= 128:
        return _pairwise_leaf(a, lo, n)
    los = np.empty(64, dtype=np.int64)
    ns = np.empty(64, dtype=np.int64)
    phase = np.zeros(64, dtype=np.int64)  # 1: left half pending, 2: right half pending
    left = np.empty(64)
    d = 0
    los[0] = lo
    ns[0] = n
    while True:
        if ns[d] <= 128:
            ret = _pairwise_leaf(a, los[d], ns[d])
            d -= 1
            while d >= 0 and phase[d] == 2:
                ret = left[d] + ret
                d -= 1
            if d < 0:
                return ret
            left[d] = ret
            phase[d] = 2
            n2 = ns[d] // 2
            n2 -= n2 % 8
            los[d + 1] = los[d] + n2
            ns[d + 1] = ns[d] - n2
        else:
            phase[d] = 1
            n2 = ns[d] // 2
            n2 -= n2 % 8
            los[d + 1] = los[d]
            ns[d + 1] = n2
        phase[d + 1] = 0
        d += 1


@njit(cache=True)
def _smooth_kernel(y: np.ndarray, orig: np.ndarray, data: np.ndarray, origin_x: float,
                   origin_y: float, resolution: float, w_data: float, w_smooth: float,
                   max_its: int, tolerance: float) -> None:
    """:func:`smooth_points`' descent in place on ``y`` ((N, 2), N >= 3): the same arithmetic,
    in the same order, as the numpy expression it replaces."""
    m = y.shape[0] - 2
    size_y, size_x = data.shape
    new = np.empty((m, 2))
    diff = np.empty(2 * m)
    for _ in range(max_its):
        for i in range(m):
            j = i + 1
            for k in range(2):
                step = (w_data * (orig[j, k] - y[j, k])
                        + w_smooth * (y[j - 1, k] + y[j + 1, k] - 2.0 * y[j, k]))
                new[i, k] = y[j, k] + step
            fx = np.floor((new[i, 0] - origin_x) / resolution)
            fy = np.floor((new[i, 1] - origin_y) / resolution)
            ok = fx >= 0 and fy >= 0 and fx < size_x and fy < size_y
            if ok:
                ok = data[int(fy), int(fx)] < INSCRIBED_INFLATED_OBSTACLE
            if not ok:
                new[i, 0] = y[j, 0]
                new[i, 1] = y[j, 1]
        for i in range(m):
            diff[2 * i] = abs(new[i, 0] - y[i + 1, 0])
            diff[2 * i + 1] = abs(new[i, 1] - y[i + 1, 1])
        change = 0.0 + _pairwise_sum(diff, 0, 2 * m)
        for i in range(m):
            y[i + 1, 0] = new[i, 0]
            y[i + 1, 1] = new[i, 1]
        if change < tolerance:
            break


def smooth_points(pts: np.ndarray, costmap: Costmap2D, w_data: float = 0.2, w_smooth: float = 0.3,
                  max_its: int = 200, tolerance: float = 1e-10) -> np.ndarray:
    """Gradient-descent smoothing of a polyline (Nav2 SimpleSmoother's terms), ends fixed.
    A point that would move into an inscribed, lethal or unknown cell keeps its previous place."""
    if len(pts) < 3:
        return pts
    y = np.array(pts, dtype=np.float64, order="C")
    _smooth_kernel(y, y.copy(), np.ascontiguousarray(costmap.data), float(costmap.origin_x),
                   float(costmap.origin_y), float(costmap.resolution), float(w_data),
                   float(w_smooth), int(max_its), float(tolerance))
    return y
