"""Costmap grid, footprint and layers (core.nav.costmap_2d / footprint / layers)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.plugins import PluginError

from core.messages import LaserScan, MapMetaData, OccupancyGrid, Point, Pose
from core.nav.costmap_2d import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap2D,
)
from core.nav.footprint import (
    footprint_cost,
    footprint_from_radius,
    in_collision,
    inscribed_radius,
    circumscribed_radius,
    p3dx_footprint,
    parse_footprint,
)
from core.nav.layers import (
    CostmapParams,
    InflationLayer,
    InflationLayerParams,
    LayeredCostmap,
    ObservationSourceParams,
    ObstacleLayer,
    inflation_cost,
    occupancy_to_costs,
    raytrace_cells,
    scan_to_points,
)

NAV2_PARAMS = Path(__file__).resolve().parents[2] / "shared/reference/ros_params/nav2_params__full__main.yaml"


def make_grid(values: np.ndarray, resolution: float = 0.05, ox: float = 0.0, oy: float = 0.0) -> OccupancyGrid:
    h, w = values.shape
    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info = MapMetaData(resolution=resolution, width=w, height=h,
                            origin=Pose(position=Point(x=ox, y=oy)))
    grid.data = values.astype(np.int8).ravel()
    return grid


# --- Costmap2D --------------------------------------------------------------------------------


def test_world_map_conversions_and_bounds():
    cm = Costmap2D(40, 20, 0.05, origin_x=-1.0, origin_y=0.5)
    assert cm.world_to_map(-1.0, 0.5) == (0, 0)
    assert cm.world_to_map(-0.976, 0.524) == (0, 0)
    assert cm.world_to_map(0.99, 1.49) == (39, 19)
    assert cm.world_to_map(1.0, 1.0) is None       # right edge is outside
    assert cm.world_to_map(-1.01, 1.0) is None
    assert cm.map_to_world(0, 0) == pytest.approx((-0.975, 0.525))
    assert cm.cell_distance(0.7) == 14 and cm.cell_distance(0.71) == 15


def test_update_origin_keeps_overlap_in_world_coordinates():
    cm = Costmap2D(20, 20, 0.1)
    cm.set_cost(12, 7, LETHAL_OBSTACLE)   # world (1.25, 0.75)
    cm.update_origin(0.53, -0.21)         # snaps to whole cells: +5, -2
    assert (cm.origin_x, cm.origin_y) == pytest.approx((0.5, -0.2))
    assert cm.cost_at_world(1.25, 0.75) == LETHAL_OBSTACLE
    assert int((cm.data == LETHAL_OBSTACLE).sum()) == 1
    cm.update_origin(5.0, 5.0)            # no overlap any more
    assert not (cm.data == LETHAL_OBSTACLE).any()


def test_occupancy_grid_translation_matches_nav2_publisher():
    cm = Costmap2D(5, 1, 0.1, data=np.array([[0, 1, 252, 253, 254]], dtype=np.uint8))
    cm.data[0, 2] = NO_INFORMATION
    grid = cm.to_occupancy_grid()
    assert list(grid.data) == [0, 1, -1, 99, 100]
    cm.data[0, 2] = 252
    assert list(cm.to_occupancy_grid().data)[2] == 98  # 1 + 97*251/251


# --- footprint ------------------------------------------------------------------------------


def test_footprint_parsing_and_radii():
    fp = parse_footprint("[[0.2, 0.1], [0.2, -0.1], [-0.2, -0.1], [-0.2, 0.1]]")
    assert fp.shape == (4, 2)
    assert inscribed_radius(fp) == pytest.approx(0.1)
    assert circumscribed_radius(fp) == pytest.approx(math.hypot(0.2, 0.1))
    circle = footprint_from_radius(0.22)
    assert len(circle) == 16 and circumscribed_radius(circle) == pytest.approx(0.22)
    assert inscribed_radius(circle) == pytest.approx(0.22 * math.cos(math.pi / 16))
    p3dx = p3dx_footprint()
    assert inscribed_radius(p3dx) == pytest.approx(0.200)      # half the 0.400 m width
    assert p3dx[:, 0].max() == pytest.approx(0.210) and p3dx[:, 0].min() == pytest.approx(-0.301)
    with pytest.raises(ValueError, match="at least 3"):
        parse_footprint("[[0, 0], [1, 1]]")
    with pytest.raises(ValueError, match="robot.footprint"):
        parse_footprint("[[0, 0], [1, oops]]", "robot.footprint")


def test_footprint_collision_sees_outline_and_interior():
    cm = Costmap2D(40, 40, 0.05)
    fp = p3dx_footprint()
    cm.data[20, 20] = LETHAL_OBSTACLE              # world (1.025, 1.025): under the robot centre
    assert in_collision(cm, 1.0, 1.0, 0.0, fp)     # interior hit (outline-only checks miss this)
    cm.data[20, 20] = 0
    cm.data[20, 24] = LETHAL_OBSTACLE              # the cell spans x 1.20 .. 1.25
    assert not in_collision(cm, 0.98, 1.025, 0.0, fp)  # front edge at 0.98 + 0.21 = 1.19
    assert in_collision(cm, 1.0, 1.025, 0.0, fp)       # 2 cm further and it touches the cell
    assert footprint_cost(cm, 0.98, 1.025, math.pi / 2, fp) == 0   # turned, the side is at 1.18
    assert footprint_cost(cm, 0.1, 1.0, 0.0, fp) == LETHAL_OBSTACLE  # rear hangs off the map


# --- static layer -----------------------------------------------------------------------------


def test_static_layer_interprets_occupancy_as_nav2():
    grid = make_grid(np.array([[-1, 0, 50, 99, 100]]))
    trinary = occupancy_to_costs(grid, CostmapParams(track_unknown_space=True))
    assert trinary.tolist() == [[NO_INFORMATION, FREE_SPACE, FREE_SPACE, FREE_SPACE, LETHAL_OBSTACLE]]
    untracked = occupancy_to_costs(grid, CostmapParams(track_unknown_space=False))
    assert untracked.tolist() == [[0, 0, 0, 0, 254]]
    scaled = occupancy_to_costs(grid, CostmapParams(track_unknown_space=True, trinary_costmap=False))
    assert scaled.tolist() == [[255, 0, 127, 251, 254]]   # (unsigned char)(v / 100 * 254)
    low = occupancy_to_costs(grid, CostmapParams(lethal_cost_threshold=50))
    assert low.tolist() == [[0, 0, 254, 254, 254]]


def test_static_layer_rejects_malformed_grids():
    grid = make_grid(np.zeros((2, 3)))
    grid.data = grid.data[:5]
    with pytest.raises(ValueError, match=r"map.data: expected width\*height = 3\*2 = 6"):
        occupancy_to_costs(grid, CostmapParams(), "map")
    bad = make_grid(np.zeros((1, 3)))
    bad.data = np.array([0, 101, 0])
    with pytest.raises(ValueError, match=r"data\[1\] = 101: expected -1 \(unknown\) or 0..100"):
        occupancy_to_costs(bad, CostmapParams())


def test_global_costmap_takes_the_map_geometry():
    values = np.zeros((60, 80))
    values[30, 40] = 100
    values[0:5, 0:5] = -1
    cm = LayeredCostmap.from_params({"robot_radius": 0.2, "footprint_padding": 0.0, "track_unknown_space": True,
                                     "plugins": ["static_layer", "inflation_layer"],
                                     "inflation_layer": {"inflation_radius": 0.5, "cost_scaling_factor": 5.0}},
                                    "global_costmap")
    cm.set_map(make_grid(values, 0.05, ox=-2.0, oy=-1.5))
    out = cm.update_map(0.0, 0.0, 0.0)
    assert (out.size_x, out.size_y, out.origin_x, out.origin_y) == (80, 60, -2.0, -1.5)
    assert out.cost_at_world(-2.0 + 40.5 * 0.05, -1.5 + 30.5 * 0.05) == LETHAL_OBSTACLE
    assert out.data[2, 2] == NO_INFORMATION
    assert out.data[30, 43] == INSCRIBED_INFLATED_OBSTACLE        # 0.15 m < 16-gon inscribed 0.197
    assert out.data[30, 48] == int(252 * math.exp(-5.0 * (0.40 - inscribed_radius(footprint_from_radius(0.2)))))


# --- inflation ------------------------------------------------------------------------------


def nav2_cost(d_cells: float, res: float, r_in: float, k: float, r_inf: float) -> int:
    """Nav2 InflationLayer::computeCost, written out independently for the test."""
    if d_cells == 0:
        return 254
    if d_cells * res <= r_in:
        return 253
    if d_cells > math.ceil(r_inf / res):
        return 0
    return int(252 * math.exp(-k * (d_cells * res - r_in)))


@pytest.mark.parametrize("k, r_inf", [(10.0, 0.55), (3.0, 0.7)])
def test_inflation_matches_nav2_formula_around_one_obstacle(k, r_inf):
    res, r_in = 0.05, 0.2
    master = Costmap2D(61, 61, res)
    master.set_cost(30, 30, LETHAL_OBSTACLE)
    InflationLayer(params=InflationLayerParams(inflation_radius=r_inf, cost_scaling_factor=k),
                   inscribed_radius=r_in).update_costs(master, (0.0, 0.0, 0.0))
    for dx, dy in [(0, 0), (1, 0), (4, 0), (3, 3), (5, 0), (3, 4), (6, 2), (8, 0), (10, 5), (11, 0),
                   (14, 0), (15, 0), (20, 0)]:
        d = math.hypot(dx, dy)
        assert master.get_cost(30 + dx, 30 + dy) == nav2_cost(d, res, r_in, k, r_inf), (dx, dy)


def test_inflation_reference_values():
    # Hand-computed: 252 * exp(-10 * (0.25 - 0.2)) = 152.8 -> 152; at 0.55 m: 252 * e^-3.5 = 7.6 -> 7.
    costs = inflation_cost(np.array([0, 4, 5, 11, 12]), 0.05, 0.2, 10.0, 0.55)
    assert costs.tolist() == [254, 253, 152, 7, 0]
    # robot_radius 0.22 and the Nav2 bringup's k = 3, r = 0.7 at 0.5 m: 252 * e^-0.84 = 108.8.
    assert int(inflation_cost(10, 0.05, 0.22, 3.0, 0.7)) == 108


def test_inflation_leaves_unknown_unless_inscribed():
    master = Costmap2D(30, 10, 0.05, data=np.full((10, 30), NO_INFORMATION, dtype=np.uint8))
    master.data[5, 0:10] = 0
    master.data[5, 0] = LETHAL_OBSTACLE
    InflationLayer(params=InflationLayerParams(inflation_radius=0.55, cost_scaling_factor=10.0),
                   inscribed_radius=0.1).update_costs(master, (0.0, 0.0, 0.0))
    assert master.data[5, 1] == INSCRIBED_INFLATED_OBSTACLE and master.data[6, 1] == INSCRIBED_INFLATED_OBSTACLE
    assert master.data[5, 5] == nav2_cost(5, 0.05, 0.1, 10.0, 0.55)
    assert master.data[8, 5] == NO_INFORMATION           # unknown keeps unknown under low costs


# --- obstacle layer -----------------------------------------------------------------------------


def obstacle_layer(**source) -> ObstacleLayer:
    layer = ObstacleLayer(sources={"scan": ObservationSourceParams(clearing=True, **source)})
    layer.match_size(Costmap2D(80, 80, 0.05))   # 4 x 4 m
    return layer


def test_obstacle_layer_marks_hits_and_raytrace_clears():
    layer = obstacle_layer()
    layer.add_observation((1.0, 2.0), np.array([[2.5, 2.0], [1.0, 3.0]]))
    g = layer.grid
    assert g.cost_at_world(2.5, 2.0) == LETHAL_OBSTACLE and g.cost_at_world(1.0, 3.0) == LETHAL_OBSTACLE
    # The person walks away: the same beam now ends further out and clears the old mark.
    layer.add_observation((1.0, 2.0), np.array([[3.2, 2.0], [1.0, 3.0]]))
    assert g.cost_at_world(2.5, 2.0) == FREE_SPACE
    assert g.cost_at_world(3.2, 2.0) == LETHAL_OBSTACLE
    assert g.cost_at_world(1.0, 3.0) == LETHAL_OBSTACLE
    assert int((g.data == LETHAL_OBSTACLE).sum()) == 2


def test_obstacle_layer_respects_ranges_and_hit_mask():
    layer = obstacle_layer(obstacle_max_range=1.0, raytrace_max_range=1.5)
    layer.grid.data[...] = LETHAL_OBSTACLE
    layer.add_observation((0.5, 0.5), np.array([[3.5, 0.5], [0.5, 1.2], [0.5, 0.1]]),
                          hits=np.array([True, True, False]))
    g = layer.grid
    assert g.cost_at_world(1.9, 0.5) == FREE_SPACE       # cleared up to 1.5 m
    assert g.cost_at_world(2.2, 0.5) == LETHAL_OBSTACLE  # beyond raytrace_max_range: untouched
    assert g.cost_at_world(0.5, 1.2) == LETHAL_OBSTACLE  # hit within obstacle_max_range
    assert g.cost_at_world(0.5, 0.12) == FREE_SPACE      # clearing-only ray end is not marked


def test_raytrace_visits_a_connected_line():
    g = Costmap2D(100, 100, 0.05)
    mx, my = raytrace_cells(g, 0.52, 0.51, np.array([[3.73, 2.11]]), max_range=10.0)
    assert (mx[0], my[0]) == (10, 10) and (mx[-1], my[-1]) == (74, 42)
    steps = np.abs(np.diff(np.column_stack([mx, my]), axis=0))
    assert steps.max() == 1 and len(mx) == 65       # one cell per major-axis step, end inclusive


def test_scan_to_points_drops_or_keeps_inf_like_nav2():
    scan = LaserScan(angle_min=0.0, angle_increment=math.pi / 2, range_min=0.1, range_max=4.0,
                     ranges=[1.0, math.inf, 0.05, math.nan])
    pts, hits = scan_to_points(scan, 1.0, 2.0, math.pi / 2)
    assert pts == pytest.approx(np.array([[1.0, 3.0]])) and hits.tolist() == [True]
    pts, hits = scan_to_points(scan, 1.0, 2.0, math.pi / 2, inf_is_valid=True)
    assert pts == pytest.approx(np.array([[1.0, 3.0], [-3.0, 2.0]]))
    assert hits.tolist() == [True, False]


# --- layered costmaps ------------------------------------------------------------------------------


def local_costmap() -> LayeredCostmap:
    return LayeredCostmap.from_params({
        "global_frame": "odom", "rolling_window": True, "width": 3, "height": 3, "resolution": 0.05,
        "robot_radius": 0.22, "plugins": ["obstacle_layer", "inflation_layer"],
        "obstacle_layer": {"plugin": "nav2_costmap_2d::ObstacleLayer", "observation_sources": "scan",
                           "scan": {"clearing": True, "marking": True}},
        "inflation_layer": {"plugin": "nav2_costmap_2d::InflationLayer", "inflation_radius": 0.55}},
        "local_costmap")


def test_rolling_window_follows_the_robot():
    cm = local_costmap()
    cm.update_map(0.0, 0.0, 0.0)
    assert (cm.costmap.origin_x, cm.costmap.origin_y) == pytest.approx((-1.5, -1.5))
    cm.add_observation((0.0, 0.0), np.array([[1.0, 0.5]]))
    cm.update_map(0.0, 0.0, 0.0)
    assert cm.costmap.cost_at_world(1.0, 0.5) == LETHAL_OBSTACLE
    out = cm.update_map(0.52, 0.21, 0.3)
    assert (out.origin_x, out.origin_y) == pytest.approx((-1.0, -1.3))  # snapped to cells
    assert out.cost_at_world(1.0, 0.5) == LETHAL_OBSTACLE               # the mark stays put in the world
    assert out.cost_at_world(1.0, 0.75) == INSCRIBED_INFLATED_OBSTACLE  # and is inflated again
    cm.update_map(5.0, 5.0, 0.0)                                        # leaves the window: forgotten
    back = cm.update_map(0.0, 0.0, 0.0)
    assert back.cost_at_world(1.0, 0.5) == FREE_SPACE


def test_footprint_clearing_removes_marks_under_the_robot():
    cm = local_costmap()
    cm.update_map(0.0, 0.0, 0.0)
    cm.add_observation((0.0, 0.0), np.array([[0.1, 0.05], [0.8, 0.0]]))
    out = cm.update_map(0.0, 0.0, 0.0)
    assert out.cost_at_world(0.1, 0.05) != LETHAL_OBSTACLE
    assert out.cost_at_world(0.8, 0.0) == LETHAL_OBSTACLE


def test_clear_services_clear_only_the_obstacle_layer_region():
    cm = local_costmap()
    cm.update_map(0.0, 0.0, 0.0)
    cm.add_observation((0.0, 0.0), np.array([[0.5, 0.0], [1.3, 1.3]]))
    cm.clear_region(0.0, 0.0, 2.0, invert=False)          # ClearCostmapAroundRobot, 2 m square
    out = cm.update_map(0.0, 0.0, 0.0)
    assert out.cost_at_world(0.5, 0.0) == FREE_SPACE and out.cost_at_world(1.3, 1.3) == LETHAL_OBSTACLE
    cm.add_observation((0.0, 0.0), np.array([[0.5, 0.0]]))
    cm.clear_region(0.0, 0.0, 2.0, invert=True)           # ClearCostmapExceptRegion
    out = cm.update_map(0.0, 0.0, 0.0)
    assert out.cost_at_world(0.5, 0.0) == LETHAL_OBSTACLE and out.cost_at_world(1.3, 1.3) == FREE_SPACE
    cm.reset_layers()                                     # ClearEntireCostmap
    assert not (cm.update_map(0.0, 0.0, 0.0).data == LETHAL_OBSTACLE).any()


def test_layer_plugins_follow_the_one_loader_policy():
    """Provided, stood in for (VoxelLayer as a 2D obstacle layer, with the parameters both
    declare), left out (DenoiseLayer) or unknown (PluginError naming the place, the type, the
    known ones). A bad value is refused with rclcpp's wording."""
    cm = LayeredCostmap.from_params({"plugins": ["voxel", "denoise", "inflation_layer"],
                                     "voxel": {"plugin": "nav2_costmap_2d::VoxelLayer", "z_voxels": 16,
                                               "observation_sources": "scan"},
                                     "denoise": {"plugin": "nav2_costmap_2d::DenoiseLayer", "minimal_group_size": 2}},
                                    "global_costmap")
    assert [type(l).__name__ for l in cm.layers] == ["ObstacleLayer", "InflationLayer"]
    assert list(cm.layer("voxel").sources) == ["scan"]
    assert len(cm.warnings) == 2
    assert "VoxelLayer is not available in navlab; nav2_costmap_2d::ObstacleLayer runs in its place" in cm.warnings[0]
    assert cm.warnings[0].endswith("taken from the file: observation_sources")
    assert "DenoiseLayer is not available in navlab; this costmap layer is left out" in cm.warnings[1]
    with pytest.raises(PluginError, match=r"global_costmap/global_costmap.denoise.plugin: unknown costmap layer "
                                          r"plugin type 'nav2_costmap_2d::DenoizeLayer' \(did you mean "
                                          r"'nav2_costmap_2d::DenoiseLayer'\?\); navlab provides"):
        LayeredCostmap.from_params({"plugins": ["denoise"], "denoise": {"plugin": "nav2_costmap_2d::DenoizeLayer"}},
                                   "global_costmap")
    with pytest.raises(ValueError, match=r"parameter 'width' could not be set: Wrong parameter type, "
                                         r"parameter \{width\} is of type \{integer\}"):
        LayeredCostmap.from_params({"width": "wide"}, "local_costmap")


@pytest.mark.skipif(not NAV2_PARAMS.exists(), reason="shared reference parameters not present")
def test_nav2_bringup_parameters_load_unmodified():
    from core.io.params import load_params, parameters_for

    sets = load_params(NAV2_PARAMS)
    glob = LayeredCostmap.from_params(parameters_for(sets, "/global_costmap/global_costmap").values, "global_costmap")
    assert [l.name for l in glob.layers] == ["static_layer", "obstacle_layer", "inflation_layer"]
    assert glob.layers[2].params.inflation_radius == 0.7 and glob.params.track_unknown_space
    assert glob.layers[1].sources["scan"].raytrace_max_range == 3.0
    loc = LayeredCostmap.from_params(parameters_for(sets, "/local_costmap/local_costmap").values, "local_costmap")
    assert loc.params.rolling_window and loc.costmap.size_x == 60 and loc.costmap.frame_id == "odom"
    assert loc.inscribed_radius == pytest.approx(inscribed_radius(footprint_from_radius(0.22) * 1) + 0.0, abs=0.011)
