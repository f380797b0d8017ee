"""The lab world description (core.sim.world, maps/lab_world.yaml) and its map."""

from __future__ import annotations

import math
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from core.io.map_server import grid_array, load_map
from core.paths import MAPS
from core.sim.world import World, WorldError, load_world, polygon_distance

ROBOT_HALF_WIDTH = 0.20  # P3DX footprint ~0.51 x 0.40 m: inscribed radius


@pytest.fixture(scope="module")
def lab() -> World:
    return load_world(MAPS / "lab_world.yaml")


@pytest.fixture(scope="module")
def lab_grid(lab: World) -> np.ndarray:
    return grid_array(lab.to_occupancy_grid(0.05))


def cell_of(grid_origin: tuple[float, float], x: float, y: float, res: float = 0.05) -> tuple[int, int]:
    return int((y - grid_origin[1]) // res), int((x - grid_origin[0]) // res)


def test_lab_contents(lab: World) -> None:
    assert lab.name == "robotics_lab" and lab.frame_id == "map"
    assert (lab.start_pose.x, lab.start_pose.y) == (1.45, 1.0)
    assert lab.start_pose.yaw == pytest.approx(math.pi / 2)
    assert len(lab.tables) == 6 and all(tuple(t.size) == (1.6, 0.8) for t in lab.tables)
    kinds = sorted(b.kind for b in lab.boxes)
    assert kinds == ["bench", "cabinet", "column", "shelf", "shelf"]
    column = next(b for b in lab.boxes if b.kind == "column")
    assert tuple(column.size) == (0.4, 0.4)
    assert {d.name for d in lab.doors} == {"main_door", "emergency_door", "store_room_door"}
    assert 2 <= len(lab.people) <= 3 and all(p.speed > 0 for p in lab.people)
    x0, y0, x1, y1 = lab.bounds
    assert x1 - x0 == pytest.approx(12.2) and y1 - y0 == pytest.approx(8.2)
    assert x0 < 0 and y0 < 0


def test_collision_geometry(lab: World) -> None:
    polys = lab.collision_polygons()
    # 9 wall pieces (3 doors cut 2 walls), 5 boxes, 24 table legs
    assert len(polys) == 9 + 5 + 24
    for poly in polys:
        edges = np.roll(poly, -1, axis=0) - poly
        cross = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
        assert np.all(cross > 0)  # convex, counter-clockwise
    legs = [p for t in lab.tables for p in t.legs()]
    assert all(np.ptp(p, axis=0) == pytest.approx([0.05, 0.05]) for p in legs)
    segs = lab.segments()
    assert segs.shape[1] == 4 and len(segs) <= 150
    assert len(segs) < 4 * len(polys)  # hidden edges (bench back on the wall, ...) left out


def _first_hits(segments: np.ndarray, origin: np.ndarray, angles: np.ndarray) -> np.ndarray:
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)[:, None, :]
    a, b = segments[None, :, :2], segments[None, :, 2:]
    e = b - a
    w = a - origin
    den = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / den
        u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / den
    t = np.where((np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1), t, np.inf)
    return t.min(axis=1)


def test_pruned_segments_give_the_same_ray_hits(lab: World, lab_grid: np.ndarray) -> None:
    full = np.array([[*p, *q] for poly in lab.collision_polygons()
                     for p, q in zip(poly, np.roll(poly, -1, axis=0))])
    rng = np.random.default_rng(3)
    free = np.argwhere(lab_grid == 0)
    grid = lab.to_occupancy_grid(0.05)
    ox, oy = grid.info.origin.position.x, grid.info.origin.position.y
    angles = np.linspace(-math.pi, math.pi, 181, endpoint=False) + 1e-3
    for r, c in free[rng.choice(len(free), 20, replace=False)]:
        origin = np.array([ox + (c + 0.5) * 0.05, oy + (r + 0.5) * 0.05])
        np.testing.assert_allclose(_first_hits(lab.segments(), origin, angles),
                                   _first_hits(full, origin, angles), atol=1e-9)


def test_corridors_are_closed_or_at_least_0_9_m(lab: World) -> None:
    # Measured between whole footprints (table tops included): every gap is either closed
    # (≤ 1 cm) or wide enough for the robot (≥ 0.9 m).
    # A gap between two footprints that a third one fills (bench | wall | shelf) is no gap.
    foot = lab.footprints()
    narrow = []
    for i, j in combinations(range(len(foot)), 2):
        d = polygon_distance(foot[i], foot[j])
        if 0.01 < d < 0.9 - 1e-9:
            p, q = _closest_points(foot[i], foot[j])
            mid = (p + q) / 2
            if not any(polygon_distance(mid[None, :].repeat(2, 0), f) < 1e-9 for f in foot):
                narrow.append((i, j, round(d, 3), mid.round(2).tolist()))
    assert narrow == []


def _closest_points(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    best = (np.inf, a[0], b[0])
    for p_set, q_set, swap in ((a, b, False), (b, a, True)):
        for p in p_set:
            for k in range(len(q_set)):
                s, e = q_set[k], q_set[(k + 1) % len(q_set)]
                t = np.clip((p - s) @ (e - s) / ((e - s) @ (e - s)), 0, 1)
                c = s + t * (e - s)
                d = float(np.hypot(*(p - c)))
                if d < best[0]:
                    best = (d, c, p) if swap else (d, p, c)
    return best[1], best[2]


def test_robot_reaches_every_part_of_the_lab(lab: World, lab_grid: np.ndarray) -> None:
    grid = lab.to_occupancy_grid(0.05)
    origin = (grid.info.origin.position.x, grid.info.origin.position.y)
    clearance = ndimage.distance_transform_edt(lab_grid != 100) * 0.05
    room = (clearance > ROBOT_HALF_WIDTH + 0.05) & (lab_grid == 0)
    labels, _ = ndimage.label(room)
    start = labels[cell_of(origin, 1.45, 1.0)]
    assert start > 0
    for x, y in [(10.75, 6.0), (0.3, 6.45), (1.45, 0.05), (4.45, 6.2), (9.7, 1.0), (10.75, 4.45),
                 (8.45, 4.7), (3.1, 3.55)]:
        assert labels[cell_of(origin, x, y)] == start, (x, y)


def test_map_door_gaps_free_and_walls_occupied(lab: World, lab_grid: np.ndarray) -> None:
    grid = lab.to_occupancy_grid(0.05)
    origin = (grid.info.origin.position.x, grid.info.origin.position.y)
    row = cell_of(origin, 0.0, -0.05)[0]
    cols_in_gap = [c for c in range(lab_grid.shape[1])
                   if 1.0 < origin[0] + (c + 0.5) * 0.05 < 1.9]
    assert len(cols_in_gap) == 18 and all(lab_grid[row, c] == 0 for c in cols_in_gap)
    assert lab_grid[cell_of(origin, 0.975, -0.05)] == 100 and lab_grid[cell_of(origin, 1.925, -0.05)] == 100
    assert lab_grid[cell_of(origin, 5.0, -0.05)] == 100  # solid south wall
    assert lab_grid[cell_of(origin, -0.05, 6.45)] == 0  # emergency door
    assert lab_grid[cell_of(origin, -0.05, 5.5)] == 100
    assert lab_grid[cell_of(origin, 10.75, 4.45)] == 0  # store room door
    assert lab_grid[cell_of(origin, 9.5, 4.45)] == 100
    assert lab_grid[cell_of(origin, 1.45, -0.3)] == -1  # corridor beyond the main door
    assert lab_grid[cell_of(origin, -0.3, 3.0)] == -1  # outside the building


def test_map_table_legs_occupied_tops_free(lab: World, lab_grid: np.ndarray) -> None:
    grid = lab.to_occupancy_grid(0.05)
    origin = (grid.info.origin.position.x, grid.info.origin.position.y)
    for table in lab.tables:
        for cx, cy in table.leg_centers():
            assert lab_grid[cell_of(origin, cx, cy)] == 100
        assert lab_grid[cell_of(origin, *table.center)] == 0  # under the top: free
    legs = sum(len(t.legs()) for t in lab.tables)
    assert legs == 24


def test_committed_map_matches_world(lab: World) -> None:
    committed = load_map(MAPS / "lab.yaml")
    fresh = lab.to_occupancy_grid(0.05)
    assert (committed.info.width, committed.info.height) == (fresh.info.width, fresh.info.height)
    assert committed.info.origin.position.x == pytest.approx(fresh.info.origin.position.x)
    np.testing.assert_array_equal(grid_array(committed), grid_array(fresh))


def test_visual_boxes(lab: World) -> None:
    boxes = lab.visual_boxes()
    tops = [b for b in boxes if b.kind == "table"]
    assert len(tops) == 6 and all(b.center[2] + b.size[2] / 2 == pytest.approx(0.75) for b in tops)
    assert len([b for b in boxes if b.kind == "table_leg"]) == 24
    walls = [b for b in boxes if b.kind == "wall"]
    assert len(walls) == 9 and all(b.size[2] == 2.8 for b in walls)
    lintels = [b for b in boxes if b.kind == "door"]
    assert len(lintels) == 3 and all(b.center[2] - b.size[2] / 2 == pytest.approx(2.1) for b in lintels)
    assert all(len(b.color) == 3 and all(0 <= c <= 255 for c in b.color) for b in boxes)


def test_person_pose_along_closed_path(lab: World) -> None:
    p = lab.people[0]
    start = p.pose_at(0.0)
    assert (start.x, start.y) == tuple(p.waypoints[0])
    first_leg = float(np.hypot(*(p.waypoints[1] - p.waypoints[0])))
    half = p.pose_at(first_leg / 2 / p.speed)
    np.testing.assert_allclose([half.x, half.y], (p.waypoints[0] + p.waypoints[1]) / 2)
    lap = p.pose_at(p.length / p.speed + 1e-9)
    assert (lap.x, lap.y) == pytest.approx(tuple(p.waypoints[0]), abs=1e-6)


# --- validation -------------------------------------------------------------------------

GOOD = """\
name: tiny
start_pose: {x: 1.0, y: 1.0, yaw_deg: 0}
objects:
  - kind: wall
    points: [[0, 0], [4, 0], [4, 3], [0, 3]]
    closed: true
  - kind: door
    center: [2.0, 0.0]
    width: 0.9
  - kind: table
    center: [2.0, 2.0]
    size: [1.2, 0.6]
people:
  - name: p
    waypoints: [[0.5, 0.5], [3.5, 0.5]]
    speed: 1.0
"""


def load_text(tmp_path: Path, text: str) -> World:
    path = tmp_path / "w.yaml"
    path.write_text(text)
    return load_world(path)


def test_small_world_loads(tmp_path: Path) -> None:
    world = load_text(tmp_path, GOOD)
    assert len(world.wall_pieces) == 5  # the south wall cut in two by the door
    assert len(world.collision_polygons()) == 5 + 4
    assert world.people[0].radius == 0.25 and world.walls[0].height == 2.5


@pytest.mark.parametrize("old, new, line, pattern", [
    ("name: tiny\n", "name: tiny\ncolour: red\n", 2, r"world: field 'colour': expected one of the fields"),
    ("  - kind: table\n", "  - kind: sofa\n", 10, r"objects\[2\]: field 'kind': expected a kind, one of"),
    ("    size: [1.2, 0.6]\n", "", 10, r"objects\[2\] \(table\): expected the required field 'size'"),
    ("    size: [1.2, 0.6]\n", "    size: big\n", 12, r"field 'size': expected a size \[sx, sy\] of 2 numbers > 0, got 'big'"),
    ("    size: [1.2, 0.6]\n", "    size: [0, 0.6]\n", 12, r"field 'size': expected a size"),
    ("    size: [1.2, 0.6]\n", "    size: [1.2, 0.6]\n    legs: 4\n", 13, r"field 'legs': expected one of the fields"),
    ("    size: [1.2, 0.6]\n", "    size: [1.2, 0.6]\n    leg_size: 0.3\n", 13, r"field 'leg_size': expected legs that fit"),
    ("    size: [1.2, 0.6]\n", "    size: [1.2, 0.6]\n    color: blue\n", 13, r"field 'color': expected a colour"),
    ("[4, 0], [4, 3]", "[4, 0], [4, 0]", 5, r"field 'points\[2\]': expected a point different"),
    ("    closed: true\n", "    closed: yes please\n", 6, r"field 'closed': expected true or false"),
    ("    center: [2.0, 0.0]\n", "    center: [2.0, 1.0]\n", 7, r"door 'door_1': field 'center': expected a point on a wall"),
    ("    width: 0.9\n", "    width: 5.0\n", 7, r"field 'width': expected the opening to fit"),
    ("    width: 0.9\n", "", 7, r"expected the required field 'width'"),
    ("[[0.5, 0.5], [3.5, 0.5]]", "[[0.5, 2.0], [3.5, 2.0]]", 14, r"person 'p': field 'waypoints': expected a path at least radius"),
    ("    speed: 1.0\n", "    speed: -1\n", 16, r"field 'speed': expected a number > 0"),
    ("{x: 1.0, y: 1.0, yaw_deg: 0}", "{x: 0.0, y: 1.5}", 2, r"start_pose: expected a free position"),
    ("{x: 1.0, y: 1.0, yaw_deg: 0}", "{x: 1.0}", 2, r"start_pose: expected the required field 'y'"),
    ("objects:\n", "objects: 3\nold:\n", 4, r"field 'old'"),
    ("  - kind: door\n", "  - 7\n  - kind: door\n", 7, r"objects\[1\]: expected a mapping"),
    ("{x: 1.0, y: 1.0, yaw_deg: 0}", "3", 2, r"world: field 'start_pose': expected a mapping, got 3"),
    ("    size: [1.2, 0.6]\n", "    size: [1.2, 0.6]\n    top_thickness: 1.0\n", 13,
     r"objects\[2\] \(table\): field 'top_thickness': expected less than the table height 0\.75, got 1\.0"),
])
def test_validation_errors_name_line_and_field(tmp_path: Path, old: str, new: str, line: int,
                                               pattern: str) -> None:
    assert old in GOOD
    with pytest.raises(WorldError, match=pattern) as err:
        load_text(tmp_path, GOOD.replace(old, new, 1))
    assert f"w.yaml:{line}:" in str(err.value), str(err.value)


def test_the_first_problem_in_reading_order_is_reported(tmp_path: Path) -> None:
    """The file's typed description (WorldFile) finds every problem; the one reported is the
    first a reader meets: objects in order, and in one mapping its unknown fields first."""
    two = GOOD.replace("    width: 0.9\n", "    width: -1\n").replace(
        "    size: [1.2, 0.6]\n", "    size: [1.2, 0.6]\n    legs: 4\n")
    with pytest.raises(WorldError) as err:
        load_text(tmp_path, two)
    assert "w.yaml:9: objects[1] (door): field 'width': expected a number > 0, got -1" in str(err.value)
    same = GOOD.replace("    width: 0.9\n", "    width: -1\n    wide: yes\n")
    with pytest.raises(WorldError) as err:
        load_text(tmp_path, same)
    assert ("w.yaml:10: objects[1] (door): field 'wide': expected one of the fields kind, name, "
            "height, color, center, width (unknown field)") in str(err.value)


def test_file_level_errors(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match=r"nope.yaml: file not found"):
        load_world(tmp_path / "nope.yaml")
    with pytest.raises(WorldError, match=r"w.yaml:\d+: not valid YAML"):
        load_text(tmp_path, "name: x\nobjects: [\n  {a: 1\n")
    with pytest.raises(WorldError, match=r"expected the required field 'objects'"):
        load_text(tmp_path, "name: x\nstart_pose: {x: 0, y: 0}\n")
    with pytest.raises(WorldError, match=r"at least one object of kind 'wall'"):
        load_text(tmp_path, "name: x\nstart_pose: {x: 0, y: 0}\nobjects:\n  - {kind: column, center: [1, 1], size: [0.4, 0.4]}\n")
