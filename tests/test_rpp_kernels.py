"""RPP's compiled steps against the numpy code they replaced, on random cases: the footprint
collision check of a forward-simulated arc (first_collision) and the plan pruning window of
transformGlobalPlan. The oracles are the previous implementations, kept here only for this."""

from __future__ import annotations

import math

import numpy as np

from core.nav.controller import _first_at_least, _path_length, _plan_window, _to_robot_frame
from core.nav.costmap_2d import LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from core.nav.footprint import P3DX_FOOTPRINT, first_collision, footprint_from_radius, footprint_samples


def oracle_first_collision(costmap: Costmap2D, poses: np.ndarray, footprint: np.ndarray,
                           track_unknown_space: bool = False) -> int | None:
    if len(poses) == 0:
        return None
    pts = footprint_samples(footprint, costmap.resolution)
    x, y, yaw = poses[:, 0:1], poses[:, 1:2], poses[:, 2:3]
    c, s = np.cos(yaw), np.sin(yaw)
    wx = x + c * pts[:, 0] - s * pts[:, 1]
    wy = y + s * pts[:, 0] + c * pts[:, 1]
    mx, my, inside = costmap.world_to_map_array(wx, wy)
    costs = costmap.data[np.where(inside, my, 0), np.where(inside, mx, 0)]
    bad = costs == LETHAL_OBSTACLE
    if not track_unknown_space:
        bad |= costs == NO_INFORMATION
    hit = (bad & inside).any(axis=1) | ~inside.all(axis=1)
    cx, cy, _ = costmap.world_to_map_array(poses[:, 0], poses[:, 1])
    hit &= (cx >= 0) & (cy >= 0) & (cx < costmap.size_x) & (cy < costmap.size_y)
    found = np.flatnonzero(hit)
    return int(found[0]) if found.size else None


def oracle_window(plan: np.ndarray, rx: float, ry: float, search: float, extent: float) -> tuple[int, int]:
    xy = plan[:, :2]
    seg = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    upper = int(np.searchsorted(seg, search, side="right"))
    upper = max(1, min(upper, len(xy)))
    d = np.hypot(xy[:, 0] - rx, xy[:, 1] - ry)
    begin = int(np.argmin(d[:upper]))
    beyond = np.flatnonzero(d[begin:] > extent)
    end = begin + int(beyond[0]) if len(beyond) else len(xy)
    return begin, max(end, begin + 1)


def test_first_collision_equals_the_numpy_check():
    rng = np.random.default_rng(12)
    hits = misses = 0
    for _ in range(400):
        cm = Costmap2D(int(rng.integers(10, 70)), int(rng.integers(10, 70)), float(rng.choice([0.05, 0.025])),
                       float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)))
        cm.data[...] = rng.choice([0, 50, 253], size=cm.data.shape, p=[0.95, 0.03, 0.02])
        cm.data[rng.random(cm.data.shape) < rng.uniform(0, 0.02)] = LETHAL_OBSTACLE
        cm.data[rng.random(cm.data.shape) < rng.uniform(0, 0.01)] = NO_INFORMATION
        k = int(rng.integers(0, 40))
        start = np.array([cm.origin_x + rng.uniform(-0.2, 1.2) * cm.size_in_meters_x,
                          cm.origin_y + rng.uniform(-0.2, 1.2) * cm.size_in_meters_y, rng.uniform(-4, 4)])
        poses = start + np.cumsum(rng.normal(0, [0.03, 0.03, 0.1], (k, 3)), axis=0)
        footprint = P3DX_FOOTPRINT if rng.random() < 0.7 else footprint_from_radius(float(rng.uniform(0.05, 0.4)))
        track = bool(rng.random() < 0.5)
        got = first_collision(cm, poses, footprint, track)
        assert got == oracle_first_collision(cm, poses, footprint, track)
        hits += got is not None
        misses += got is None
    assert hits > 50 and misses > 50


def test_plan_window_equals_the_numpy_pruning():
    rng = np.random.default_rng(13)
    for _ in range(500):
        n = int(rng.integers(1, 300))
        plan = np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0)
        if rng.random() < 0.2:  # repeated poses: ties in the nearest one
            plan = np.repeat(plan, 2, axis=0)
        rx, ry = plan[int(rng.integers(len(plan))), :2] + rng.normal(0, 0.3, 2)
        search = float(rng.uniform(0.0, 3.0))
        extent = float(rng.uniform(0.1, 3.0))
        assert _plan_window(plan, float(rx), float(ry), search, extent) == \
            oracle_window(plan, float(rx), float(ry), search, extent)


def test_plan_helpers_equal_their_numpy_expressions():
    rng = np.random.default_rng(14)
    for _ in range(300):
        n = int(rng.integers(1, 300))
        plan = np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0) + rng.normal(0, 1.0, 3)
        rx, ry, ryaw = (float(v) for v in rng.normal(0, 1.0, 3))
        begin = int(rng.integers(0, n))
        end = int(rng.integers(begin + 1, n + 1))
        c, s = math.cos(ryaw), math.sin(ryaw)
        out = np.empty((end - begin, 3))
        _to_robot_frame(plan, begin, end, rx, ry, c, s, out)
        px, py = plan[begin:end, 0] - rx, plan[begin:end, 1] - ry
        assert np.array_equal(out[:, 0], c * px + s * py)
        assert np.array_equal(out[:, 1], -s * px + c * py)
        dist = float(rng.uniform(0.0, 3.0))
        idx = np.flatnonzero(np.hypot(plan[:, 0], plan[:, 1]) >= dist)
        assert _first_at_least(plan, dist) == (int(idx[0]) if len(idx) else -1)
        if n > 1:
            assert _path_length(plan) == float(np.hypot(*np.diff(plan[:, :2], axis=0).T).sum())
