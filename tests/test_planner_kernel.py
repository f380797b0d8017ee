"""The planner's compiled Dijkstra and smoother against the scipy / numpy code they replaced.

The oracle below is the previous implementation (scipy.sparse.csgraph.dijkstra over the fixed
8-neighbour edge structure, walls and cut corners weighing +inf; the numpy smoothing descent),
kept here only to check the kernels: distances bit for bit, the same plan targets and path
costs, the same smoothed points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from core.messages import MapMetaData, OccupancyGrid, Point, Pose, PoseStamped, Quaternion
from core.nav.costmap_2d import INSCRIBED_INFLATED_OBSTACLE, Costmap2D
from core.nav.layers import LayeredCostmap
from core.nav.planner import NavfnParams, NavfnPlanner, PlanningError, smooth_points

SQRT2 = math.sqrt(2.0)
MOVES = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
         (1, 1, SQRT2), (1, -1, SQRT2), (-1, 1, SQRT2), (-1, -1, SQRT2)]


def oracle_dijkstra(size_x: int, size_y: int, cost: np.ndarray, passable: np.ndarray,
                    start: int) -> np.ndarray:
    """The old planner's search: scipy's Dijkstra, edge weight length * (c_u + c_v) / 2."""
    mx, my = np.meshgrid(np.arange(size_x), np.arange(size_y))
    mx, my = mx.ravel(), my.ravel()
    blocked = np.where(passable, 0.0, np.inf)
    half = 0.5 * cost + blocked
    src, dst, weight = [], [], []
    for dx, dy, length in MOVES:
        ok = (mx + dx >= 0) & (mx + dx < size_x) & (my + dy >= 0) & (my + dy < size_y)
        s = my[ok] * size_x + mx[ok]
        d = s + dy * size_x + dx
        w = length * (half[s] + half[d])
        if dx and dy:
            w = w + blocked[s + dx] + blocked[s + dy * size_x]
        src.append(s)
        dst.append(d)
        weight.append(w)
    src, dst, weight = np.concatenate(src), np.concatenate(dst), np.concatenate(weight)
    order = np.argsort(src, kind="stable")
    n = size_x * size_y
    indptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n))])
    graph = csr_matrix((weight[order], dst[order], indptr), shape=(n, n))
    return dijkstra(graph, directed=True, indices=start)


def oracle_smooth(pts: np.ndarray, costmap: Costmap2D, w_data: float, w_smooth: float,
                  max_its: int, tolerance: float = 1e-10) -> np.ndarray:
    """The old numpy smoothing descent."""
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


def random_costmap(rng: np.random.Generator, w: int, h: int) -> Costmap2D:
    """Walls, random boxes, an unknown patch, inflated by the inflation layer."""
    v = np.zeros((h, w))
    v[0, :] = v[-1, :] = v[:, 0] = v[:, -1] = 100
    for _ in range(int(rng.integers(3, 12))):
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        v[y:y + int(rng.integers(1, 15)), x:x + int(rng.integers(1, 15))] = 100
    if rng.random() < 0.5:
        x, y = int(rng.integers(0, w - 5)), int(rng.integers(0, h - 5))
        v[y:y + 6, x:x + 6] = -1
    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info = MapMetaData(resolution=0.05, width=w, height=h, origin=Pose(position=Point()))
    grid.data = v.astype(np.int8).ravel()
    cm = LayeredCostmap.from_params({"robot_radius": 0.12, "resolution": 0.05, "track_unknown_space": True,
                                     "plugins": ["static_layer", "inflation_layer"],
                                     "inflation_layer": {"cost_scaling_factor": 3.0,
                                                         "inflation_radius": 0.4}},
                                    "global_costmap")
    cm.set_map(grid)
    return cm.update_map(0.0, 0.0, 0.0)


def pose(x: float, y: float, yaw: float = 0.0) -> PoseStamped:
    p = PoseStamped()
    p.header.frame_id = "map"
    p.pose.position = Point(x=x, y=y)
    p.pose.orientation = Quaternion.from_yaw(yaw)
    return p


def test_full_search_distances_equal_scipys_bit_for_bit():
    rng = np.random.default_rng(3)
    planner = NavfnPlanner()
    for _ in range(25):
        w, h = int(rng.integers(8, 60)), int(rng.integers(8, 60))
        cm = random_costmap(rng, w, h)
        start = int(rng.integers(0, w * h))
        cost, passable = planner._cell_costs(cm, start)
        dist, pred = planner._dijkstra(cm, cost, passable, start)
        expected = oracle_dijkstra(w, h, cost, passable, start)
        assert np.array_equal(dist, expected)
        # Every predecessor is a real edge of the distance it gave.
        reached = np.flatnonzero(np.isfinite(dist) & (pred >= 0))
        for v in reached[:50]:
            u = int(pred[v])
            ux, uy, vx, vy = u % w, u // w, v % w, v // w
            assert max(abs(ux - vx), abs(uy - vy)) == 1
            length = SQRT2 if ux != vx and uy != vy else 1.0
            assert dist[v] == dist[u] + length * (0.5 * cost[u] + 0.5 * cost[v])


def cell_path(path, cm: Costmap2D) -> list[int]:
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
    mx, my, _ = cm.world_to_map_array(xy[:, 0], xy[:, 1])
    return (my * cm.size_x + mx).tolist()


def test_plans_cost_what_scipys_search_says_and_break_no_path_rule():
    """Unsmoothed plans on random maps: the path is a chain of passable 8-neighbours without cut
    corners, ends at the cell the old search would pick (goal, or the tolerance target) and
    costs exactly the old distance to it; failures are the same failures."""
    rng = np.random.default_rng(11)
    planner = NavfnPlanner(NavfnParams(smooth_path=False, tolerance=0.3))
    checked = failed = 0
    for _ in range(120):
        w, h = int(rng.integers(10, 80)), int(rng.integers(10, 80))
        cm = random_costmap(rng, w, h)
        sx, sy = rng.uniform(0.0, w * 0.05), rng.uniform(0.0, h * 0.05)
        gx, gy = rng.uniform(0.0, w * 0.05), rng.uniform(0.0, h * 0.05)
        s_cell, g_cell = cm.world_to_map(sx, sy), cm.world_to_map(gx, gy)
        s_idx = s_cell[1] * w + s_cell[0]
        g_idx = g_cell[1] * w + g_cell[0]
        cost, passable = planner._cell_costs(cm, s_idx)
        expected = oracle_dijkstra(w, h, cost, passable, s_idx)
        target = planner._pick_target(cm, expected, passable, g_idx, gx, gy)
        try:
            path = planner.create_plan(cm, pose(sx, sy), pose(gx, gy))
        except PlanningError:
            failed += 1
            assert target is None or cm.get_cost(*s_cell) == 254
            continue
        assert target is not None
        cells = cell_path(path, cm)
        if len(cells) == 2 and cells[0] == cells[1]:
            cells = cells[:1]
        assert cells[0] == s_idx and cells[-1] == target
        total = 0.0
        for u, v in zip(cells, cells[1:]):
            ux, uy, vx, vy = u % w, u // w, v % w, v // w
            assert max(abs(ux - vx), abs(uy - vy)) == 1 and passable[v]
            diagonal = ux != vx and uy != vy
            if diagonal:
                assert passable[uy * w + vx] and passable[vy * w + ux]
            total += (SQRT2 if diagonal else 1.0) * (0.5 * cost[u] + 0.5 * cost[v])
        assert total == expected[target]
        checked += 1
    assert checked > 60 and failed > 0


def test_compiled_smoother_equals_the_numpy_descent():
    rng = np.random.default_rng(5)
    for _ in range(40):
        w, h = int(rng.integers(20, 80)), int(rng.integers(20, 80))
        cm = random_costmap(rng, w, h)
        n = int(rng.integers(3, 300))
        pts = np.column_stack([rng.uniform(-0.1, w * 0.05 + 0.1, n), rng.uniform(-0.1, h * 0.05 + 0.1, n)])
        pts = np.cumsum(rng.normal(0.0, 0.05, (n, 2)), axis=0) + pts[0]
        w_data, w_smooth = float(rng.uniform(0.0, 1.0)), float(rng.uniform(0.0, 0.5))
        its = int(rng.integers(0, 400))
        got = smooth_points(pts.copy(), cm, w_data, w_smooth, its)
        assert np.array_equal(got, oracle_smooth(pts.copy(), cm, w_data, w_smooth, its))


def test_a_plan_on_random_maps_smoothed_is_free_of_inscribed_cells():
    rng = np.random.default_rng(8)
    planner = NavfnPlanner()
    for _ in range(30):
        cm = random_costmap(rng, 60, 50)
        free = np.argwhere(cm.data < 100)
        (sy, sx), (gy, gx) = free[rng.integers(len(free), size=2)]
        try:
            path = planner.create_plan(cm, pose((sx + 0.5) * 0.05, (sy + 0.5) * 0.05),
                                       pose((gx + 0.5) * 0.05, (gy + 0.5) * 0.05))
        except PlanningError:
            continue
        cells = cell_path(path, cm)
        assert all(cm.data.ravel()[c] < INSCRIBED_INFLATED_OBSTACLE for c in cells[1:-1])


@pytest.mark.parametrize("stop", [True, False])
def test_search_that_stops_at_the_goal_settles_it_with_its_full_distance(stop):
    rng = np.random.default_rng(2)
    planner = NavfnPlanner()
    cm = random_costmap(rng, 70, 40)
    cost, passable = planner._cell_costs(cm, 41 * 1 + 5)
    full, _ = planner._dijkstra(cm, cost, passable, 46)
    goal = int(np.flatnonzero(np.isfinite(full))[-1])
    dist, pred = planner._dijkstra(cm, cost, passable, 46, goal if stop else -1)
    assert dist[goal] == full[goal]
    if stop:  # cells farther than the goal were never settled
        assert np.count_nonzero(np.isfinite(dist)) <= np.count_nonzero(np.isfinite(full))
