"""NavFn-like planner (core.nav.planner)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from core.messages import MapMetaData, OccupancyGrid, Point, Pose, PoseStamped, Quaternion
from core.nav.costmap_2d import INSCRIBED_INFLATED_OBSTACLE, Costmap2D
from core.nav.layers import LayeredCostmap
from core.nav.planner import (
    GOAL_OCCUPIED,
    GOAL_OUTSIDE_MAP,
    NO_VALID_PATH,
    START_OCCUPIED,
    NavfnParams,
    NavfnPlanner,
    NoValidPathCouldBeFound,
    PlanningError,
)
from core.nav.geometry_utils import calculate_path_length as path_length


def pose(x: float, y: float, yaw: float = 0.0) -> PoseStamped:
    p = PoseStamped()
    p.header.frame_id = "map"
    p.pose.position = Point(x=x, y=y)
    p.pose.orientation = Quaternion.from_yaw(yaw)
    return p


def costmap_from(values: np.ndarray, res: float = 0.05, track_unknown: bool = True) -> Costmap2D:
    h, w = values.shape
    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info = MapMetaData(resolution=res, width=w, height=h, origin=Pose(position=Point()))
    grid.data = values.astype(np.int8).ravel()
    cm = LayeredCostmap.from_params({"robot_radius": 0.22, "resolution": res, "track_unknown_space": track_unknown,
                                     "plugins": ["static_layer", "inflation_layer"],
                                     "inflation_layer": {"cost_scaling_factor": 3.0, "inflation_radius": 0.7}},
                                    "global_costmap")
    cm.set_map(grid)
    return cm.update_map(0.0, 0.0, 0.0)


def walled(w: int, h: int) -> np.ndarray:
    v = np.zeros((h, w))
    v[0, :] = v[-1, :] = v[:, 0] = v[:, -1] = 100
    return v


def block_map() -> Costmap2D:
    """6 x 4 m room with a 1 x 2.4 m block in the middle, touching the bottom wall."""
    v = walled(120, 80)
    v[0:48, 50:70] = 100
    return costmap_from(v)


def lab_map() -> Costmap2D:
    """12 x 8 m at 0.05 m (240 x 160 cells): two staggered walls with doors, furniture, an
    unknown patch."""
    v = walled(240, 160)
    v[:100, 80] = 100
    v[60:, 160] = 100
    v[20:40, 20:60] = 100
    v[120:140, 100:140] = 100
    v[70:90, 190:230] = 100
    v[140:150, 10:30] = -1
    return costmap_from(v)


def cells_of(path, cm: Costmap2D) -> np.ndarray:
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
    mx, my, inside = cm.world_to_map_array(xy[:, 0], xy[:, 1])
    assert inside.all()
    return cm.data[my, mx]


def test_path_goes_around_the_block_collision_free_and_near_shortest():
    cm = block_map()
    start, goal = pose(1.0, 1.0), pose(5.0, 1.0, math.pi / 2)
    path = NavfnPlanner().create_plan(cm, start, goal)
    assert path.header.frame_id == "map"
    first, last = path.poses[0].pose, path.poses[-1].pose
    assert (first.position.x, first.position.y) == (1.0, 1.0)
    assert (last.position.x, last.position.y) == (5.0, 1.0)
    assert last.orientation.yaw() == pytest.approx(math.pi / 2)
    assert (cells_of(path, cm) < INSCRIBED_INFLATED_OBSTACLE).all()
    # It must pass above the block (y > 2.4 + inscribed radius) ...
    assert max(p.pose.position.y for p in path.poses) > 2.6
    # ... and stay close to the geometric shortest path over the same free cells (cost ignored).
    shortest = NavfnPlanner(NavfnParams(cost_factor=0.0, smooth_path=False)).create_plan(cm, start, goal)
    assert path_length(path) <= 1.2 * path_length(shortest)
    assert path_length(shortest) > 2 * math.hypot(1.5, 1.7)   # it really detours


def test_orientations_follow_the_path():
    cm = block_map()
    path = NavfnPlanner().create_plan(cm, pose(1.0, 3.3), pose(5.0, 3.3))
    for a, b in zip(path.poses[:-2], path.poses[1:-1]):
        heading = math.atan2(b.pose.position.y - a.pose.position.y, b.pose.position.x - a.pose.position.x)
        assert a.pose.orientation.yaw() == pytest.approx(heading, abs=1e-9)


def test_astar_and_dijkstra_agree():
    cm = lab_map()
    start, goal = pose(0.6, 0.6), pose(11.4, 7.4)
    dijkstra = NavfnPlanner().create_plan(cm, start, goal)
    astar = NavfnPlanner(NavfnParams(use_astar=True)).create_plan(cm, start, goal)
    assert path_length(astar) == pytest.approx(path_length(dijkstra), rel=0.05)
    assert (cells_of(astar, cm) < INSCRIBED_INFLATED_OBSTACLE).all()


def test_enclosed_goal_reports_no_valid_path():
    v = walled(120, 80)
    v[30:50, 80:100] = 100
    v[32:48, 82:98] = 0            # a closed box with free space inside
    cm = costmap_from(v)
    with pytest.raises(NoValidPathCouldBeFound, match="enclosed / no valid path") as err:
        NavfnPlanner(NavfnParams(tolerance=0.2)).create_plan(cm, pose(1.0, 1.0), pose(4.5, 2.0))
    assert err.value.error_code == NO_VALID_PATH == 208


def test_lethal_start_and_outside_goal_are_reported():
    cm = block_map()
    with pytest.raises(PlanningError, match="start .* is in a lethal cell") as err:
        NavfnPlanner().create_plan(cm, pose(3.0, 1.0), pose(5.0, 1.0))
    assert err.value.error_code == START_OCCUPIED
    with pytest.raises(PlanningError, match="goal .* is outside the map") as err:
        NavfnPlanner().create_plan(cm, pose(1.0, 1.0), pose(7.0, 1.0))
    assert err.value.error_code == GOAL_OUTSIDE_MAP


def test_goal_in_an_obstacle_uses_tolerance_like_navfn():
    cm = block_map()
    goal = pose(2.6, 1.0)            # inside the block
    with pytest.raises(PlanningError) as err:
        NavfnPlanner(NavfnParams(tolerance=0.0)).create_plan(cm, pose(1.0, 1.0), goal)
    assert err.value.error_code == GOAL_OCCUPIED
    path = NavfnPlanner(NavfnParams(tolerance=0.5)).create_plan(cm, pose(1.0, 1.0), goal)
    end = path.poses[-1].pose.position
    assert math.hypot(end.x - 2.6, end.y - 1.0) <= 0.5
    assert cm.cost_at_world(end.x, end.y) < INSCRIBED_INFLATED_OBSTACLE
    with pytest.raises(NoValidPathCouldBeFound):
        NavfnPlanner(NavfnParams(tolerance=0.2)).create_plan(cm, pose(1.0, 1.0), pose(3.0, 1.0))


def test_unknown_space_only_when_allowed():
    v = walled(120, 80)
    v[1:-1, 55:65] = -1              # an unknown band across the room
    cm = costmap_from(v)
    with pytest.raises(NoValidPathCouldBeFound):
        NavfnPlanner(NavfnParams(allow_unknown=False, tolerance=0.0)).create_plan(cm, pose(1.0, 2.0), pose(5.0, 2.0))
    path = NavfnPlanner(NavfnParams(allow_unknown=True)).create_plan(cm, pose(1.0, 2.0), pose(5.0, 2.0))
    assert path.poses[-1].pose.position.x == 5.0


def test_start_inside_inflation_can_escape():
    cm = block_map()
    start = pose(2.35, 1.0)          # 0.15 m from the block: inscribed cost, not lethal
    assert cm.cost_at_world(2.35, 1.0) == INSCRIBED_INFLATED_OBSTACLE
    path = NavfnPlanner().create_plan(cm, start, pose(1.0, 1.0))
    assert path.poses[-1].pose.position.x == 1.0


def test_planner_latency_across_the_lab():
    cm = lab_map()
    planner = NavfnPlanner()
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        path = planner.create_plan(cm, pose(0.6, 0.6), pose(11.4, 7.4))
        times.append(time.perf_counter() - t0)
    p50 = float(np.median(times))
    print(f"planner p50 {p50 * 1e3:.1f} ms over 240x160 cells, path {path_length(path):.2f} m")
    assert path_length(path) > 12.0
    assert p50 < 0.1   # target 50 ms; slack for a loaded CI runner
