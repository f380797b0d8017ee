"""The costmap's fast paths against the code they replaced: the compiled ray walk (raytrace_cells,
the obstacle layer's clearing) and the inflation layer's partial re-inflation, cell for cell on
random cases. The oracles are the previous numpy implementations, kept here only for this."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.ndimage import distance_transform_edt

from core.nav.costmap_2d import (FREE_SPACE, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE,
                                 NO_INFORMATION, Costmap2D)
from core.nav.layers import (InflationLayer, InflationLayerParams, ObservationSourceParams,
                             ObstacleLayer, _clip_to_grid, inflation_cost, raytrace_cells)


def oracle_raytrace(grid: Costmap2D, ox: float, oy: float, ends: np.ndarray, max_range: float,
                    min_range: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The previous vectorised ray walk."""
    o = grid.world_to_map(ox, oy)
    if o is None or len(ends) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    ends = _clip_to_grid(grid, ox, oy, ends)
    emx, emy, inside = grid.world_to_map_array(ends[:, 0], ends[:, 1])
    emx, emy = np.clip(emx, 0, grid.size_x - 1), np.clip(emy, 0, grid.size_y - 1)
    dx, dy = emx - o[0], emy - o[1]
    n = np.maximum(np.abs(dx), np.abs(dy))
    dist = np.hypot(dx, dy)
    max_cells = grid.cell_distance(max_range)
    min_cells = grid.cell_distance(min_range) if min_range > 0 else 0
    scale = np.where(dist > 0, np.minimum(1.0, max_cells / np.maximum(dist, 1e-12)), 1.0)
    length = np.floor(scale * n).astype(np.int64)
    if min_cells > 0:
        keep = dist >= min_cells
        dx, dy, n, dist, length = dx[keep], dy[keep], n[keep], dist[keep], length[keep]
    counts = length + 1
    ray = np.repeat(np.arange(len(counts)), counts)
    k = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    nn = np.maximum(n, 1)[ray]
    cx = o[0] + np.sign(dx)[ray] * np.floor(k * np.abs(dx)[ray] / nn + 0.5).astype(np.int64)
    cy = o[1] + np.sign(dy)[ray] * np.floor(k * np.abs(dy)[ray] / nn + 0.5).astype(np.int64)
    if min_cells > 0:
        near = (k * dist[ray] / nn) >= min_cells
        cx, cy = cx[near], cy[near]
    return cx, cy


def oracle_inflate(layer: InflationLayer, data: np.ndarray, resolution: float) -> np.ndarray:
    """The previous update_costs: the whole grid every time."""
    data = data.copy()
    seeds = data == LETHAL_OBSTACLE
    if layer.params.inflate_around_unknown:
        seeds |= data == NO_INFORMATION
    if not seeds.any():
        return data
    dist = distance_transform_edt(~seeds)
    cost = inflation_cost(dist, resolution, layer.inscribed_radius,
                          layer.params.cost_scaling_factor, layer.params.inflation_radius)
    unknown = data == NO_INFORMATION
    out = np.maximum(data, cost)
    threshold = 1 if layer.params.inflate_unknown else INSCRIBED_INFLATED_OBSTACLE
    out[unknown] = np.where(cost[unknown] >= threshold, cost[unknown], NO_INFORMATION)
    return out


def random_grid(rng: np.random.Generator) -> Costmap2D:
    g = Costmap2D(int(rng.integers(1, 90)), int(rng.integers(1, 90)), float(rng.choice([0.05, 0.1, 0.025])),
                  float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
    return g


def test_ray_walk_equals_the_vectorised_one():
    rng = np.random.default_rng(4)
    for _ in range(300):
        g = random_grid(rng)
        w, h = g.size_in_meters_x, g.size_in_meters_y
        ox = g.origin_x + rng.uniform(-0.2, 1.2) * w
        oy = g.origin_y + rng.uniform(-0.2, 1.2) * h
        ends = np.column_stack([g.origin_x + rng.uniform(-1, 2, 50) * w, g.origin_y + rng.uniform(-1, 2, 50) * h])
        max_range = float(rng.uniform(0.0, 6.0))
        min_range = float(rng.choice([0.0, rng.uniform(0.0, 2.0)]))
        got = raytrace_cells(g, ox, oy, ends, max_range, min_range)
        want = oracle_raytrace(g, ox, oy, ends, max_range, min_range)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_obstacle_layer_clears_the_cells_the_old_walk_cleared():
    rng = np.random.default_rng(9)
    for _ in range(300):
        master = Costmap2D(int(rng.integers(1, 80)), int(rng.integers(1, 80)), float(rng.choice([0.05, 0.1])),
                           float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)))
        src = ObservationSourceParams(clearing=True, marking=bool(rng.random() < 0.7),
                                      raytrace_max_range=float(rng.uniform(0.5, 4.0)),
                                      raytrace_min_range=float(rng.choice([0.0, 0.3])),
                                      obstacle_max_range=float(rng.uniform(0.5, 3.0)),
                                      obstacle_min_range=float(rng.choice([0.0, 0.2])))
        layer = ObstacleLayer("obstacle_layer", None, {"scan": src})
        layer.match_size(master)
        layer.grid.data[...] = rng.choice([FREE_SPACE, LETHAL_OBSTACLE], size=layer.grid.data.shape)
        expected = layer.grid.data.copy()
        origin = (master.origin_x + float(rng.uniform(-0.1, 1.0)) * master.size_in_meters_x,
                  master.origin_y + float(rng.uniform(-0.1, 1.0)) * master.size_in_meters_y)
        pts = np.asarray(origin) + rng.normal(0.0, 1.5, (200, 2))
        pts[:10] = origin  # zero-length rays
        pts[10:20, 0] = origin[0]  # vertical and horizontal rays
        pts[20:30, 1] = origin[1]
        hits = rng.random(200) < 0.8
        layer.add_observation(origin, pts, hits, "scan")
        cx, cy = oracle_raytrace(layer.grid, *origin, pts, src.raytrace_max_range, src.raytrace_min_range)
        expected[cy, cx] = FREE_SPACE
        if src.marking:
            d2 = ((pts - origin) ** 2).sum(axis=1)
            mark = hits & (d2 < src.obstacle_max_range ** 2) & (d2 >= src.obstacle_min_range ** 2)
            mx, my, inside = layer.grid.world_to_map_array(pts[mark, 0], pts[mark, 1])
            expected[my[inside], mx[inside]] = LETHAL_OBSTACLE
        assert np.array_equal(layer.grid.data, expected)


def test_partial_reinflation_equals_inflating_everything():
    rng = np.random.default_rng(7)
    windows = 0
    for case in range(30):
        res = float(rng.choice([0.05, 0.1]))
        params = InflationLayerParams(inflation_radius=float(rng.uniform(0.0, 0.8)),
                                      cost_scaling_factor=float(rng.uniform(0.5, 12.0)),
                                      inflate_unknown=bool(rng.random() < 0.3),
                                      inflate_around_unknown=bool(rng.random() < 0.3))
        layer = InflationLayer("inflation_layer", params, float(rng.uniform(0.0, 0.5)))
        h, w = int(rng.integers(20, 120)), int(rng.integers(20, 120))
        base = rng.choice([FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION, 100], size=(h, w),
                          p=[0.9, 0.04, 0.04, 0.02]).astype(np.uint8)
        for step in range(12):
            kind = rng.random()
            if kind < 0.6:  # a few cells change (a scan marking and clearing near the robot)
                y, x = int(rng.integers(0, h)), int(rng.integers(0, w))
                patch = base[y:y + 8, x:x + 8]
                patch[...] = rng.choice([FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION], size=patch.shape)
            elif kind < 0.7:  # nothing changes
                pass
            elif kind < 0.8:  # everything is free: no seeds at all
                base[...] = FREE_SPACE
            elif kind < 0.9:  # a parameter changes
                layer.set_params(dataclasses.replace(layer.params, cost_scaling_factor=float(rng.uniform(0.5, 12.0))))
            else:  # the footprint changes
                layer.inscribed_radius = float(rng.uniform(0.0, 0.5))
            master = Costmap2D(w, h, res, data=base.copy())
            layer.update_costs(master, (0.0, 0.0, 0.0))
            assert np.array_equal(master.data, oracle_inflate(layer, base, res)), (case, step)
        windows += layer.windows
    assert windows > 50  # the partial path really ran


def test_inflation_by_rim_stamps_equals_the_distance_transform():
    """Random grids with thick blocks (seeds inside them stamp nothing), unknown patches, every
    flag, radii from none to wide, inscribed radii beyond the inflation radius."""
    rng = np.random.default_rng(21)
    for _ in range(200):
        h, w = int(rng.integers(1, 70)), int(rng.integers(1, 70))
        data = rng.choice([FREE_SPACE, 30, 200], size=(h, w), p=[0.9, 0.05, 0.05]).astype(np.uint8)
        for _ in range(int(rng.integers(0, 6))):
            y, x = int(rng.integers(0, h)), int(rng.integers(0, w))
            data[y:y + int(rng.integers(1, 12)), x:x + int(rng.integers(1, 12))] = \
                rng.choice([LETHAL_OBSTACLE, NO_INFORMATION])
        data[rng.random((h, w)) < rng.uniform(0, 0.03)] = LETHAL_OBSTACLE
        res = float(rng.choice([0.025, 0.05, 0.1]))
        params = InflationLayerParams(inflation_radius=float(rng.choice([0.0, rng.uniform(0.0, 1.0)])),
                                      cost_scaling_factor=float(rng.choice([0.0, rng.uniform(0.1, 20.0)])),
                                      inflate_unknown=bool(rng.random() < 0.5),
                                      inflate_around_unknown=bool(rng.random() < 0.5))
        layer = InflationLayer("inflation_layer", params, float(rng.uniform(0.0, 0.6)))
        assert np.array_equal(layer.inflate(data, res), oracle_inflate(layer, data, res))


def test_update_with_max_equals_the_numpy_rule():
    from core.nav.layers import _update_with_max
    rng = np.random.default_rng(22)
    values = np.array([0, 1, 100, 252, 253, 254, 255], dtype=np.uint8)
    for case in range(50):
        master = rng.choice(values, size=(int(rng.integers(1, 40)), int(rng.integers(1, 40))))
        layer = rng.choice(values, size=master.shape)
        if case % 5 == 0:  # strided views write through too
            master = np.repeat(master, 2, axis=1)[:, ::2]
            layer = np.repeat(layer, 2, axis=1)[:, ::2]
            assert not master.flags.c_contiguous
        expected = master.copy()
        take = (layer != NO_INFORMATION) & ((expected == NO_INFORMATION) | (expected < layer))
        expected[take] = layer[take]
        _update_with_max(master, layer)
        assert np.array_equal(master, expected)


def test_inflation_cache_follows_a_parameter_changed_in_place():
    """The inflation's cache key holds the parameter values: changing one on the layer's own
    parameter object (not through set_params) re-inflates, as the astuple key did."""
    layer = InflationLayer("inflation_layer", InflationLayerParams(inflation_radius=0.3), 0.1)
    base = np.zeros((40, 40), dtype=np.uint8)
    base[20, 20] = LETHAL_OBSTACLE
    first = Costmap2D(40, 40, 0.05, data=base.copy())
    layer.update_costs(first, (0.0, 0.0, 0.0))
    layer.params.inflation_radius = 0.8
    second = Costmap2D(40, 40, 0.05, data=base.copy())
    layer.update_costs(second, (0.0, 0.0, 0.0))
    assert np.array_equal(second.data, oracle_inflate(layer, base, 0.05))
    assert np.count_nonzero(second.data) > np.count_nonzero(first.data)


def test_scan_to_points_equals_the_laser_projection_bit_for_bit():
    """scan_to_points' cos/sin held per scan geometry give exactly project_laser's hits and the
    +inf clearing rays computed from beam_angles, for the lab's lidar and a shifted geometry."""
    import math

    from core.laser_geometry import beam_angles, project_laser
    from core.nav.layers import scan_to_points
    from core.scenario import Scenario
    from core.session import Session

    s = Session(Scenario(navigation=False, seed=5, start=(1.0, 1.0, 0.4)))
    scans = []
    s.topics.subscribe("/scan", scans.append)
    s.drive(0.3, 0.4, 2.0)
    assert scans and any(np.isposinf(np.asarray(sc.ranges)).any() for sc in scans)
    for scan in scans[::4]:
        for shift in (0.0, 0.2):
            moved = dataclasses.replace(scan, angle_min=scan.angle_min + shift)
            for inf_is_valid in (False, True):
                local = project_laser(moved)
                ranges = np.asarray(moved.ranges, dtype=float)
                if inf_is_valid and np.isposinf(ranges).any():
                    a = beam_angles(moved)[np.isposinf(ranges)]
                    local = np.vstack([local, moved.range_max * np.column_stack([np.cos(a), np.sin(a)])])
                c, sn = math.cos(0.7), math.sin(0.7)
                expected = np.column_stack([2.0 + c * local[:, 0] - sn * local[:, 1],
                                            3.0 + sn * local[:, 0] + c * local[:, 1]])
                pts, hits = scan_to_points(moved, 2.0, 3.0, 0.7, inf_is_valid)
                assert pts.tobytes() == expected.tobytes() and pts.shape == expected.shape
                assert int(hits.sum()) == len(project_laser(moved))
