"""core.nav.explore: explore_lite's frontier search on hand-made OccupancyGrids, its cost
(with explore_lite's quirk), blacklisting, the goal point, the coverage measure, and the
node's parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.geometry import Pose2D
from core.messages import MapMetaData, OccupancyGrid
from core.nav.explore import (ExploreFeedback, ExploreParams, ExploreServer, FrontierSearch,
                              explored_fraction, frontier_goal, grid_cells)
from core.parameters import ParameterError
from core.tf import Buffer
from core.topics import TopicBus

RES = 0.1


def grid(cells: np.ndarray, res: float = RES, origin: tuple[float, float, float] = (0, 0, 0)
         ) -> OccupancyGrid:
    """An OccupancyGrid from a (rows, cols) array, row 0 at the origin."""
    h, w = cells.shape
    return OccupancyGrid(info=MapMetaData(resolution=res, width=w, height=h,
                                          origin=Pose2D(*origin).to_pose()),
                         data=cells.astype(np.int8).ravel().tolist())


def half_known(width: int = 40, height: int = 20, known_cols: int = 20) -> np.ndarray:
    """Free cells in the left ``known_cols`` columns, unknown on the right, walls around."""
    c = np.full((height, width), -1, dtype=np.int16)
    c[:, :known_cols] = 0
    c[0, :known_cols] = c[-1, :known_cols] = 100
    c[:, 0] = 100
    return c


def test_one_frontier_along_the_unknown_edge():
    search = FrontierSearch(potential_scale=1e-3, gain_scale=1.0, min_frontier_size=0.5)
    frontiers = search.search_from(grid(half_known()), 0.5, 1.0)
    assert len(frontiers) == 1
    f = frontiers[0]
    # the unknown column next to the free cells, minus the two wall rows (their neighbours
    # are walls, not free): 18 cells at x = 2.05
    assert f.size == 18
    assert f.centroid == pytest.approx((2.05, 1.0))
    assert f.points[:, 0] == pytest.approx(np.full(18, 2.05))
    # the nearest frontier cell to (0.5, 1.0) is the one at y = 1.05 or 0.95
    assert f.min_distance == pytest.approx(math.hypot(1.55, 0.05))
    assert f.middle[0] == pytest.approx(2.05)


def test_cost_multiplies_the_distance_by_the_resolution_as_explore_lite():
    """explore_lite's frontierCost: potential_scale · min_distance · resolution − gain_scale ·
    size · resolution, min_distance already in metres (a ROS quirk kept on purpose)."""
    search = FrontierSearch(potential_scale=3.0, gain_scale=1.0, min_frontier_size=0.0)
    f = search.search_from(grid(half_known()), 0.5, 1.0)[0]
    assert f.cost == pytest.approx(3.0 * f.min_distance * RES - 1.0 * f.size * RES)


def test_frontiers_sorted_by_cost_big_before_near_with_default_scales():
    c = np.zeros((30, 30), dtype=np.int16)
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = 100
    c[1:3, 10:14] = -1        # a small unknown patch near the robot: perimeter frontier
    c[5:29, 25:29] = -1       # a long unknown strip far away
    search = FrontierSearch(min_frontier_size=0.0)
    frontiers = search.search_from(grid(c), 1.0, 1.0)
    assert len(frontiers) == 2
    assert frontiers[0].size > frontiers[1].size  # gain dominates with potential 1e-3
    assert [f.cost for f in frontiers] == sorted(f.cost for f in frontiers)
    near_first = FrontierSearch(potential_scale=1000.0, gain_scale=1.0, min_frontier_size=0.0)
    assert near_first.search_from(grid(c), 1.0, 1.0)[0].size == frontiers[1].size


def test_unreachable_frontier_behind_a_wall_is_not_found():
    c = np.zeros((20, 40), dtype=np.int16)
    c[:, 15] = 100            # a wall across the room
    c[:, 30:] = -1            # unknown beyond, only reachable through the wall
    assert FrontierSearch(min_frontier_size=0.0).search_from(grid(c), 0.5, 0.5) == []
    c[8:12, 15] = 0           # a door
    assert len(FrontierSearch(min_frontier_size=0.0).search_from(grid(c), 0.5, 0.5)) == 1


def test_min_frontier_size_drops_small_frontiers():
    c = np.zeros((20, 20), dtype=np.int16)
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = 100
    c[9, 9] = -1              # one unknown cell in the open: its 4-neighbours are free
    g = grid(c)
    # explore_lite checks size × resolution: the cell is a frontier of 1 cell = 0.1 m
    assert [f.size for f in FrontierSearch(min_frontier_size=0.1).search_from(g, 0.5, 0.5)] == [1]
    assert FrontierSearch(min_frontier_size=0.11).search_from(g, 0.5, 0.5) == []


def test_frontier_cells_group_8_connected():
    c = np.zeros((20, 20), dtype=np.int16)
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = 100
    c[5, 5] = c[6, 6] = -1    # diagonal neighbours: one frontier
    c[12, 12] = c[12, 14] = -1  # two apart: two frontiers
    sizes = sorted(f.size for f in FrontierSearch(min_frontier_size=0.0).search_from(grid(c), 0.5, 0.5))
    assert sizes == [1, 1, 2]


def test_robot_in_unknown_or_occupied_starts_from_the_nearest_free_cell():
    c = half_known()
    g = grid(c)
    search = FrontierSearch(min_frontier_size=0.0)
    # the robot inside the wall column, or in unknown space: nearest free cell
    assert len(search.search_from(g, 0.05, 1.0)) == 1 and search.started
    assert len(search.search_from(g, 3.0, 1.0)) == 1
    empty = grid(np.full((10, 10), -1, dtype=np.int16))
    assert search.search_from(empty, 0.5, 0.5) == [] and not search.started


def test_rotated_and_offset_grid_gives_world_positions():
    c = half_known()
    g = grid(c, origin=(1.0, 2.0, math.pi / 2))   # columns along +y, rows along −x
    f = FrontierSearch(min_frontier_size=0.0).search_from(g, 1.0 - 1.0, 2.0 + 0.5)[0]
    assert f.centroid == pytest.approx((1.0 - 1.0, 2.0 + 2.05))


def test_goal_moves_off_a_blocked_centroid():
    c = np.zeros((20, 20), dtype=np.int16)
    c[10:, 10:] = -1          # an L-shaped frontier around the unknown quadrant
    g = grid(c)
    f = FrontierSearch(min_frontier_size=0.0).search_from(g, 0.5, 0.5)[0]
    assert frontier_goal(f, None) == f.centroid
    costmap = np.zeros((20, 20), dtype=np.int16)
    row, col = int(f.centroid[1] / RES), int(f.centroid[0] / RES)
    costmap[row - 1:row + 2, col - 1:col + 2] = 100   # lethal at the centroid
    goal = frontier_goal(f, grid(costmap))
    assert goal != f.centroid
    assert any(np.allclose(goal, p) for p in f.points)   # a frontier cell, not blocked
    assert costmap[int(goal[1] / RES), int(goal[0] / RES)] < 99


def test_blacklist_tolerance_is_five_cells_in_x_and_y():
    fb = ExploreFeedback(blacklist=[(2.0, 1.0)])
    assert ExploreServer._blacklisted(fb, (2.0 + 4.9 * RES, 1.0 - 4.9 * RES), RES)
    assert not ExploreServer._blacklisted(fb, (2.0 + 5.1 * RES, 1.0), RES)
    assert not ExploreServer._blacklisted(fb, (2.0, 1.0 + 5.1 * RES), RES)


def test_explored_fraction_counts_observed_reachable_floor():
    truth = np.zeros((10, 10), dtype=np.int16)
    truth[:, 5] = 100         # a wall: only the left 5 columns are reachable from (0.2, 0.2)
    known = np.full((10, 10), -1, dtype=np.int16)
    known[:, :2] = 0          # 2 of the 5 reachable columns observed
    known[:, 6:] = 0          # observed beyond the wall: not counted
    assert explored_fraction(grid(known), grid(truth), 0.2, 0.2) == pytest.approx(0.4)
    assert explored_fraction(grid(truth), grid(truth), 0.2, 0.2) == 1.0


def test_bad_grid_is_refused_clearly():
    g = grid(half_known())
    g.data = g.data[:-1]
    with pytest.raises(ValueError, match="values for 40 × 20 cells"):
        grid_cells(g)


def test_parameters_declared_with_explore_lite_names_and_defaults():
    server = ExploreServer(TopicBus(), Buffer(), lambda: 0, navigate_to_pose=None)
    names = server.parameters.list_parameters([])
    for name in ("planner_frequency", "progress_timeout", "potential_scale", "gain_scale",
                 "min_frontier_size", "orientation_scale", "return_to_init"):
        assert name in names
    assert server.params == ExploreParams()
    assert (server.params.planner_frequency, server.params.progress_timeout,
            server.params.potential_scale, server.params.gain_scale,
            server.params.min_frontier_size) == (1.0, 30.0, 1e-3, 1.0, 0.5)


def test_parameters_from_a_file_block_and_live_sets():
    server = ExploreServer(TopicBus(), Buffer(), lambda: 0, None,
                           {"potential_scale": 3.0, "min_frontier_size": 0.75})
    assert server.search.potential_scale == 3.0 and server.search.min_frontier_size == 0.75
    result = server.parameters.set_parameters_atomically({"gain_scale": 2.0})
    assert result.successful and server.search.gain_scale == 2.0
    bad = server.parameters.set_parameters_atomically({"planner_frequency": 0.0,
                                                       "gain_scale": 5.0})
    assert not bad.successful and "planner_frequency" in bad.reason
    assert server.params.gain_scale == 2.0 and server.params.planner_frequency == 1.0
    with pytest.raises(ParameterError, match="progress_timeout"):
        ExploreServer(TopicBus(), Buffer(), lambda: 0, None, {"progress_timeout": "soon"})
