"""The lab as data: walls, doors, furniture and walking people, read from a world YAML file.

A world file (see maps/lab_world.yaml) has ``name``, ``start_pose: {x, y, yaw_deg}``, a list of
``objects`` and a list of ``people``. Coordinates are metres in the ``map`` frame. Each object
has a ``kind``:

* ``wall``: ``points`` (a polyline of the wall's centre line), ``closed``, ``thickness``;
  square-capped so corners close.
* ``door``: ``center``, ``width``: an opening cut out of the wall it sits on.
* ``bench``, ``cabinet``, ``column``, ``shelf``, ``box``: ``center``, ``size: [sx, sy]``,
  ``yaw_deg``: solid boxes.
* ``table``: ``center``, ``size``, ``yaw_deg``, ``leg_size``, ``leg_inset``: only the four legs
  collide (a lidar at 0.3 m sees legs); the top is drawn but not felt.

Every object also has ``height`` (m, for the 3D view) and ``color`` (``"#rrggbb"``); both
default per kind. The file's layout is :class:`WorldFile`, a typed description
(core.io.file_models); errors raise :class:`WorldError` naming file, line, field and
expectation.

Numbers must be finite and sane: coordinates within ±:data:`MAX_COORDINATE` m, lengths up to
:data:`MAX_LENGTH` m, heights up to :data:`MAX_HEIGHT` m, people no faster than
:data:`MAX_PERSON_SPEED` m/s and no wider than :data:`MAX_PERSON_RADIUS` m.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Callable

import numpy as np
from pydantic import model_validator

from core.geometry import Pose2D

from core.io.map_server import MAX_MAP_CELLS
from core.io.file_models import (NO_VALUE, DocumentError, FieldProblem, FileModel, check,
                                 expected, tagged_union, validate_document)
from core.io.yaml_files import YamlFileError, YamlMap, load_yaml_with_lines
from core.messages import Header, MapMetaData, OccupancyGrid, Point, Pose

Color = tuple[int, int, int]

MAX_COORDINATE = 1e4  # m: a world 20 km across is a typo (and a map of it would not fit)
MAX_LENGTH = 1e4  # m: sizes, widths, thicknesses
MAX_HEIGHT = 100.0  # m
MAX_PERSON_SPEED = 10.0  # m/s: a sprinter
MAX_PERSON_RADIUS = 5.0  # m
MAX_OBJECTS = 2000  # walls, doors and furniture in one world (the lab has 60)
MAX_PEOPLE = 100
MAX_POINTS = 1000  # points of one wall or one person's path
MAX_SHOWN = 200  # characters of a wrong value quoted in an error


class WorldError(ValueError):
    """An invalid world description; the message names file, line, field and expectation."""


# --- geometry helpers -----------------------------------------------------------------------


def rectangle(center: tuple[float, float], size: tuple[float, float], yaw: float) -> np.ndarray:
    """The (4, 2) corners, counter-clockwise, of a ``size`` box at ``center`` rotated ``yaw``."""
    hx, hy = size[0] / 2.0, size[1] / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=float)


def _axes(poly: np.ndarray) -> np.ndarray:
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    lengths = np.hypot(normals[:, 0], normals[:, 1])
    return normals[lengths > 1e-12] / lengths[lengths > 1e-12, None]


def convex_overlap(a: np.ndarray, b: np.ndarray, eps: float = 1e-9) -> bool:
    """Whether two convex polygons (or segments, as 2-point polygons) share interior area or
    cross; touching along an edge or corner does not count (separating-axis test)."""
    for axis in np.vstack([_axes(a), _axes(b)]):
        pa, pb = a @ axis, b @ axis
        if pa.max() <= pb.min() + eps or pb.max() <= pa.min() + eps:
            return False
    return True


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point in ``p`` (k, 2) to segment a–b."""
    ab = b - a
    denom = float(ab @ ab)
    t = np.clip(((p - a) @ ab) / denom, 0.0, 1.0) if denom > 0 else np.zeros(len(p))
    closest = a + t[:, None] * ab
    return np.hypot(*(p - closest).T)


def polygon_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between two convex polygons (or segments); 0 when they overlap."""
    if len(a) >= 2 and len(b) >= 2 and convex_overlap(a, b, eps=-1e-12):
        return 0.0
    best = math.inf
    for p, q in ((a, b), (b, a)):
        for i in range(len(q)):
            j = (i + 1) % len(q)
            if len(q) == 2 and i == 1:
                break
            best = min(best, float(_point_segment_distance(p, q[i], q[j]).min()))
    return best


def _bounding_boxes(polys: list[np.ndarray]) -> np.ndarray:
    """(n, 4) [x_min, y_min, x_max, y_max] of each polygon."""
    if not polys:
        return np.zeros((0, 4))
    return np.array([[*p.min(axis=0), *p.max(axis=0)] for p in polys], dtype=float)


def _boxes_hold(boxes: np.ndarray, lo: np.ndarray, hi: np.ndarray, margin: float = 1e-6) -> np.ndarray:
    """Mask of the boxes that overlap the box ``lo``..``hi`` grown by ``margin``."""
    return ((boxes[:, 0] <= hi[0] + margin) & (boxes[:, 2] >= lo[0] - margin)
            & (boxes[:, 1] <= hi[1] + margin) & (boxes[:, 3] >= lo[1] - margin))


def _point_in_convex(p: np.ndarray, poly: np.ndarray, eps: float = 1e-9) -> bool:
    """Whether point ``p`` is inside or on the counter-clockwise convex polygon ``poly``."""
    edges = np.roll(poly, -1, axis=0) - poly
    rel = p - poly
    return bool(np.all(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] >= -eps))


# --- the world's parts ----------------------------------------------------------------------


@dataclass
class Wall:
    """A wall's centre-line polyline with a thickness; doors cut openings into it."""

    name: str
    points: np.ndarray  # (k, 2)
    closed: bool
    thickness: float
    height: float
    color: Color
    line: int = 0

    def centre_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        pts = list(self.points) + ([self.points[0]] if self.closed else [])
        return [(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]


@dataclass
class Door:
    """An opening of ``width`` in the wall under ``center``; ``height`` is the lintel's."""

    name: str
    center: np.ndarray
    width: float
    height: float
    color: Color
    line: int = 0


@dataclass
class Box:
    """A solid box on the floor: bench, cabinet, column, shelf or box."""

    name: str
    kind: str
    center: np.ndarray
    size: np.ndarray
    yaw: float
    height: float
    color: Color
    line: int = 0

    def polygon(self) -> np.ndarray:
        return rectangle(self.center, self.size, self.yaw)


@dataclass
class Table:
    """A table: four square legs collide; the top (``top_thickness`` thick) is only visual."""

    name: str
    center: np.ndarray
    size: np.ndarray
    yaw: float
    height: float
    leg_size: float
    leg_inset: float
    top_thickness: float
    color: Color
    leg_color: Color
    line: int = 0

    def footprint(self) -> np.ndarray:
        return rectangle(self.center, self.size, self.yaw)

    def leg_centers(self) -> np.ndarray:
        ox = self.size[0] / 2.0 - self.leg_inset - self.leg_size / 2.0
        oy = self.size[1] / 2.0 - self.leg_inset - self.leg_size / 2.0
        local = np.array([[-ox, -oy], [ox, -oy], [ox, oy], [-ox, oy]])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return local @ np.array([[c, s], [-s, c]]) + self.center

    def legs(self) -> list[np.ndarray]:
        return [rectangle(c, (self.leg_size, self.leg_size), self.yaw) for c in self.leg_centers()]


@dataclass
class PersonPath:
    """A person walking a closed polyline (last waypoint joins the first) at ``speed`` m/s."""

    name: str
    waypoints: np.ndarray  # (k, 2)
    speed: float
    radius: float
    height: float
    color: Color
    line: int = 0

    def segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        pts = np.vstack([self.waypoints, self.waypoints[:1]])
        return [(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]

    @property
    def length(self) -> float:
        closed = np.vstack([self.waypoints, self.waypoints[:1]])
        return float(np.hypot(*np.diff(closed, axis=0).T).sum())

    def pose_at(self, t: float) -> Pose2D:
        """Where the person is ``t`` seconds after starting at the first waypoint."""
        d = (self.speed * t) % self.length
        for a, b in self.segments():
            seg = float(np.hypot(*(b - a)))
            if d <= seg and seg > 0:
                p = a + (b - a) * (d / seg)
                return Pose2D(float(p[0]), float(p[1]), math.atan2(b[1] - a[1], b[0] - a[0]))
            d -= seg
        a, b = self.segments()[-1]
        return Pose2D(float(b[0]), float(b[1]), math.atan2(b[1] - a[1], b[0] - a[0]))


@dataclass(frozen=True)
class VisualBox:
    """Something to draw: a box with its centre at (x, y, z), size (sx, sy, sz), yaw, colour."""

    name: str
    kind: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    color: Color


@dataclass
class WallPiece:
    """One straight, solid stretch of wall after door openings are cut out."""

    wall: Wall
    start: np.ndarray
    end: np.ndarray

    def polygon(self) -> np.ndarray:
        d = self.end - self.start
        length = float(np.hypot(*d))
        return rectangle((self.start + self.end) / 2.0, (length, self.wall.thickness),
                         math.atan2(d[1], d[0]))


@dataclass
class World:
    """The static lab plus the people's paths and the robot's start pose."""

    name: str
    source: str
    start_pose: Pose2D
    walls: list[Wall] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    boxes: list[Box] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    people: list[PersonPath] = field(default_factory=list)
    frame_id: str = "map"
    description: str = ""
    start_line: int = 0  # line of ``start_pose`` in ``source``

    @cached_property
    def wall_pieces(self) -> list[WallPiece]:
        """The walls' solid stretches, with door openings removed and ends square-capped."""
        return _cut_walls(self.walls, self.doors, self.source)

    def collision_polygons(self) -> list[np.ndarray]:
        """Convex (k, 2) polygons the robot collides with and the lidar sees: wall pieces, boxes
        and table legs (not table tops, not people)."""
        polys = [p.polygon() for p in self.wall_pieces] + [b.polygon() for b in self.boxes]
        for table in self.tables:
            polys.extend(table.legs())
        return polys

    def footprints(self) -> list[np.ndarray]:
        """Like :meth:`collision_polygons` but with whole table footprints: what a person
        cannot walk through and what corridor widths are measured against."""
        return ([p.polygon() for p in self.wall_pieces] + [b.polygon() for b in self.boxes]
                + [t.footprint() for t in self.tables])

    def obstacle_at(self, x: float, y: float) -> str | None:
        """What holds point (x, y) among the collision polygons (``"wall 'north'"``,
        ``"bench 'b1'"``, ``"a leg of table 't1'"``), or None where the point is free."""
        p = np.array([x, y], dtype=float)
        named = [(f"wall '{piece.wall.name}'", piece.polygon()) for piece in self.wall_pieces]
        named += [(f"{b.kind} '{b.name}'", b.polygon()) for b in self.boxes]
        named += [(f"a leg of table '{t.name}'", leg) for t in self.tables for leg in t.legs()]
        for name, poly in named:
            if _point_in_convex(p, poly):
                return name
        return None

    @cached_property
    def _segments(self) -> np.ndarray:
        polys = self.collision_polygons()
        boxes = _bounding_boxes(polys)
        rows = []
        for i, poly in enumerate(polys):
            for a, b in zip(poly, np.roll(poly, -1, axis=0)):
                # An edge inside (or on) another convex polygon can never be the first hit of
                # a ray cast from free space, so ray casting does not need it. Only polygons
                # whose bounding box holds the edge can hide it (this keeps it near linear).
                near = np.flatnonzero(_boxes_hold(boxes, np.minimum(a, b), np.maximum(a, b)))
                hidden = any(j != i and _point_in_convex(a, polys[j]) and _point_in_convex(b, polys[j])
                             for j in near)
                if not hidden:
                    rows.append([a[0], a[1], b[0], b[1]])
        return np.array(rows, dtype=float).reshape(-1, 4)

    def segments(self) -> np.ndarray:
        """(N, 4) [x1, y1, x2, y2] edges of the collision polygons, for ray casting. Edges
        hidden inside another polygon (e.g. a bench's back against the wall) are left out."""
        return self._segments.copy()

    def visual_boxes(self) -> list[VisualBox]:
        """Everything static to draw in 3D: walls, door lintels, boxes, table tops and legs."""
        out = []
        for i, piece in enumerate(self.wall_pieces):
            d = piece.end - piece.start
            mid = (piece.start + piece.end) / 2.0
            h = piece.wall.height
            out.append(VisualBox(f"{piece.wall.name}/{i}", "wall", (mid[0], mid[1], h / 2),
                                 (float(np.hypot(*d)), piece.wall.thickness, h),
                                 math.atan2(d[1], d[0]), piece.wall.color))
        for door in self.doors:
            wall, start, end = _door_opening(door, self.walls)
            d = end - start
            top = wall.height - door.height
            if top > 1e-6:
                out.append(VisualBox(door.name, "door", (door.center[0], door.center[1],
                                     door.height + top / 2), (door.width, wall.thickness, top),
                                     math.atan2(d[1], d[0]), door.color))
        for b in self.boxes:
            out.append(VisualBox(b.name, b.kind, (b.center[0], b.center[1], b.height / 2),
                                 (b.size[0], b.size[1], b.height), b.yaw, b.color))
        for t in self.tables:
            leg_h = t.height - t.top_thickness
            out.append(VisualBox(f"{t.name}/top", "table", (t.center[0], t.center[1],
                                 t.height - t.top_thickness / 2), (t.size[0], t.size[1],
                                 t.top_thickness), t.yaw, t.color))
            for k, c in enumerate(t.leg_centers()):
                out.append(VisualBox(f"{t.name}/leg{k}", "table_leg", (c[0], c[1], leg_h / 2),
                                     (t.leg_size, t.leg_size, leg_h), t.yaw, t.leg_color))
        return out

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of all collision geometry, metres."""
        pts = np.vstack(self.collision_polygons())
        return (float(pts[:, 0].min()), float(pts[:, 1].min()),
                float(pts[:, 0].max()), float(pts[:, 1].max()))

    def to_occupancy_grid(self, resolution: float = 0.05, margin: float = 0.25,
                          unknown_outside: bool = True) -> OccupancyGrid:
        """Rasterise the collision polygons (no people) into a nav_msgs/OccupancyGrid.

        A cell is occupied (100) when a polygon covers part of it. With ``unknown_outside``,
        free cells the robot cannot reach from its start pose without leaving the building
        (outside the walls, beyond the outer doors, pockets closed in by furniture) are
        unknown (−1). The origin is on the resolution grid, ``margin`` beyond the
        bounds."""
        if not (math.isfinite(resolution) and resolution > 0 and math.isfinite(margin)):
            raise WorldError(f"{self.source}: to_occupancy_grid: expected a finite resolution > 0 "
                             f"and a finite margin, got {resolution!r} and {margin!r}")
        x0, y0, x1, y1 = self.bounds
        # the 1e-6 keeps float noise in the bounds (-0.1000000000000001) from adding a cell
        ox = math.floor((x0 - margin) / resolution + 1e-6) * resolution
        oy = math.floor((y0 - margin) / resolution + 1e-6) * resolution
        cells_x = math.ceil((x1 + margin - ox) / resolution - 1e-9)
        cells_y = math.ceil((y1 + margin - oy) / resolution - 1e-9)
        if cells_x * cells_y > MAX_MAP_CELLS:
            raise WorldError(f"{self.source}: a map of this world at {resolution:g} m would need "
                             f"{cells_x} x {cells_y} = {cells_x * cells_y} cells; maps are limited "
                             f"to {MAX_MAP_CELLS} cells")
        width, height = int(cells_x), int(cells_y)
        occupied = rasterize(self.collision_polygons(), (ox, oy), resolution, width, height)
        cells = np.where(occupied, 100, 0).astype(np.int8)
        if unknown_outside:
            openings = [_opening_polygon(d, self.walls) for d in self.doors]
            closed = occupied | rasterize(openings, (ox, oy), resolution, width, height)
            outside = _outside(closed)
            start = (int((self.start_pose.y - oy) // resolution),
                     int((self.start_pose.x - ox) // resolution))
            cells[~occupied & ~_reachable(occupied | outside, start)] = -1
        info = MapMetaData(resolution=resolution, width=width, height=height,
                           origin=Pose(position=Point(ox, oy, 0.0)))
        return OccupancyGrid(header=Header(frame_id=self.frame_id), info=info,
                             data=cells.reshape(-1))


def rasterize(polygons: list[np.ndarray], origin: tuple[float, float], resolution: float,
              width: int, height: int) -> np.ndarray:
    """(height, width) bool grid, row 0 at ``origin``: True where a convex polygon overlaps a
    cell with positive area (so a 0.05 m table leg always marks at least one 0.05 m cell)."""
    grid = np.zeros((height, width), dtype=bool)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float) * resolution
    for poly in polygons:
        rel = (poly - np.asarray(origin)) / resolution
        i0 = max(int(math.floor(rel[:, 0].min())), 0)
        i1 = min(int(math.ceil(rel[:, 0].max())), width)
        j0 = max(int(math.floor(rel[:, 1].min())), 0)
        j1 = min(int(math.ceil(rel[:, 1].max())), height)
        if i0 >= i1 or j0 >= j1:
            continue
        ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1))
        ll = np.stack([ii.ravel() * resolution + origin[0], jj.ravel() * resolution + origin[1]], 1)
        inside = np.ones(len(ll), dtype=bool)
        eps = 1e-9 * resolution
        for axis in np.vstack([_axes(poly), np.eye(2)]):
            p_lo, p_hi = (poly @ axis).min(), (poly @ axis).max()
            c = ll @ axis
            c_off = corners @ axis
            inside &= (c + c_off.max() > p_lo + eps) & (c + c_off.min() < p_hi - eps)
        grid[jj.ravel()[inside], ii.ravel()[inside]] = True
    return grid


def _reachable(blocked: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Free cells 4-connected to cell ``start`` (row, column)."""
    from scipy import ndimage

    labels, _ = ndimage.label(~blocked)
    label = labels[start]
    return labels == label if label > 0 else np.zeros_like(blocked)


def _outside(blocked: np.ndarray) -> np.ndarray:
    """Free cells 4-connected to the grid's border."""
    from scipy import ndimage

    labels, _ = ndimage.label(~blocked)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    border = border[border > 0]
    return np.isin(labels, border)


# --- doors and walls ------------------------------------------------------------------------


def _door_on(door: Door, a: np.ndarray, b: np.ndarray, thickness: float) -> float | None:
    """Arc position of the door's centre along centre segment a–b, if the door sits on it."""
    d = b - a
    length = float(np.hypot(*d))
    u = d / length
    rel = door.center - a
    s = float(rel @ u)
    off = abs(float(rel[0] * u[1] - rel[1] * u[0]))
    return s if off <= thickness / 2 + 1e-9 and 0.0 <= s <= length else None


def _door_opening(door: Door, walls: list[Wall]) -> tuple[Wall, np.ndarray, np.ndarray]:
    for wall in walls:
        for a, b in wall.centre_segments():
            s = _door_on(door, a, b, wall.thickness)
            if s is not None:
                u = (b - a) / np.hypot(*(b - a))
                return wall, a + u * (s - door.width / 2), a + u * (s + door.width / 2)
    raise AssertionError("validated at load")  # pragma: no cover


def _opening_polygon(door: Door, walls: list[Wall]) -> np.ndarray:
    wall, start, end = _door_opening(door, walls)
    d = end - start
    return rectangle((start + end) / 2, (door.width, wall.thickness), math.atan2(d[1], d[0]))


def _cut_walls(walls: list[Wall], doors: list[Door], source: str) -> list[WallPiece]:
    pieces = []
    for wall in walls:
        for a, b in wall.centre_segments():
            d = b - a
            length = float(np.hypot(*d))
            u = d / length
            half = wall.thickness / 2
            cuts = sorted((s - dr.width / 2, s + dr.width / 2) for dr in doors
                          if (s := _door_on(dr, a, b, wall.thickness)) is not None)
            start = -half  # square caps: each end reaches half a thickness past its point
            for lo, hi in cuts:
                if lo > start + 1e-9:
                    pieces.append(WallPiece(wall, a + u * start, a + u * lo))
                start = max(start, hi)
            if length + half > start + 1e-9:
                pieces.append(WallPiece(wall, a + u * start, a + u * (length + half)))
    return pieces


# --- the file's layout (core.io.file_models) --------------------------------------------------

BOX_KINDS = ("bench", "cabinet", "column", "shelf", "box")
KINDS = ("wall", "door", "table") + BOX_KINDS
_HEX = re.compile(r"^#[0-9a-fA-F]{6}$")

_DEFAULT_HEIGHT = {"wall": 2.5, "door": 2.1, "bench": 0.9, "cabinet": 2.0, "column": 3.0,
                   "shelf": 2.0, "box": 1.0, "table": 0.75}
_DEFAULT_COLOR = {"wall": "#d9d4c7", "door": "#8a6d4b", "bench": "#7a8c99", "cabinet": "#9aa5ad",
                  "column": "#b8b2a7", "shelf": "#8c7b62", "box": "#a08f70", "table": "#c8b591"}


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _number(positive: bool = False, non_negative: bool = False,
            limit: float = MAX_COORDINATE) -> Callable[[Any], float]:
    """A check for a finite number, > 0 or >= 0 if asked, of magnitude at most ``limit``."""
    def parse(v: Any) -> float:
        if not _is_num(v) or (positive and v <= 0) or (non_negative and v < 0):
            raise expected("a number > 0" if positive else "a number >= 0" if non_negative
                           else "a number", v)
        if abs(v) > limit:
            raise expected(f"at most {limit:g}" if positive or non_negative
                           else f"a number within ±{limit:g}", v)
        return float(v)
    return parse


def _text(v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise expected("a non-empty string", v)
    return v


def _flag(v: Any) -> bool:
    if not isinstance(v, bool):
        raise expected("true or false", v)
    return v


def _color(v: Any) -> Color:
    if not isinstance(v, str) or not _HEX.match(v):
        raise expected('a colour "#rrggbb"', v)
    return int(v[1:3], 16), int(v[3:5], 16), int(v[5:7], 16)


def _coordinates_ok(values: list) -> bool:
    return all(_is_num(x) and abs(x) <= MAX_COORDINATE for x in values)


def _point(v: Any, at: tuple = ()) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2 or not all(_is_num(x) for x in v):
        raise expected("a point [x, y] of 2 numbers", v, at=at)
    if not _coordinates_ok(v):
        raise expected(f"a point [x, y] within ±{MAX_COORDINATE:g} m", v, at=at)
    return float(v[0]), float(v[1])


def _size(v: Any) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2 or not all(_is_num(x) and x > 0 for x in v):
        raise expected("a size [sx, sy] of 2 numbers > 0", v)
    if max(v) > MAX_LENGTH:
        raise expected(f"a size [sx, sy] of at most {MAX_LENGTH:g} m", v)
    return float(v[0]), float(v[1])


def _points(v: Any) -> tuple[tuple[float, float], ...]:
    if isinstance(v, list) and len(v) > MAX_POINTS:
        raise expected(f"at most {MAX_POINTS} points", f"{len(v)} points")
    if not isinstance(v, list) or len(v) < 2:
        raise expected("a list of at least 2 points [x, y]", v)
    pts = [_point(p, at=(i,)) for i, p in enumerate(v)]
    for i in range(len(pts) - 1):
        if math.hypot(pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]) < 1e-6:
            raise expected("a point different from the one before it", list(pts[i + 1]), at=(i + 1,))
    return tuple(pts)


def _bounded_list(limit: int, what: str, non_empty: bool = False) -> Callable[[Any], list]:
    def parse(v: Any) -> list:
        if v is None and not non_empty:
            return []
        if not isinstance(v, list) or (non_empty and not v):
            raise expected(f"a non-empty list of {what}" if non_empty else f"a list of {what}", v)
        if len(v) > limit:
            raise expected(f"at most {limit} {what}", f"{len(v)} {what}")
        return v
    return parse


Coordinate = Annotated[float, check(_number())]
Length = Annotated[float, check(_number(positive=True, limit=MAX_LENGTH))]
Height = Annotated[float, check(_number(positive=True, limit=MAX_HEIGHT))]
Degrees = Annotated[float, check(_number(limit=1e6))]
Text = Annotated[str, check(_text)]
Flag = Annotated[bool, check(_flag)]
Colour = Annotated[tuple[int, int, int], check(_color)]
PointXY = Annotated[tuple[float, float], check(_point)]
SizeXY = Annotated[tuple[float, float], check(_size)]
Polyline = Annotated[tuple[tuple[float, float], ...], check(_points)]


class ObjectEntry(FileModel):
    """Fields every object has; ``height`` and ``color`` default per kind."""

    kind: str
    name: Text = ""
    height: Height | None = None
    color: Colour | None = None


class WallEntry(ObjectEntry):
    points: Polyline
    closed: Flag = False
    thickness: Length = 0.1


class DoorEntry(ObjectEntry):
    center: PointXY
    width: Length


class BoxEntry(ObjectEntry):
    center: PointXY
    size: SizeXY
    yaw_deg: Degrees = 0.0


class TableEntry(BoxEntry):
    leg_size: Length = 0.05
    leg_inset: Annotated[float, check(_number(non_negative=True, limit=MAX_LENGTH))] = 0.05
    top_thickness: Height = 0.03
    leg_color: Colour = (90, 90, 90)

    @model_validator(mode="after")
    def _legs_fit(self) -> "TableEntry":
        if 2 * (self.leg_inset + self.leg_size) >= min(self.size):
            raise expected(f"legs that fit the table: 2 × (leg_inset + leg_size) < "
                           f"{min(self.size)} m", self.leg_size, at=("leg_size",))
        height = self.height if self.height is not None else _DEFAULT_HEIGHT["table"]
        if self.top_thickness >= height:
            raise expected(f"less than the table height {height}", self.top_thickness,
                           at=("top_thickness",))
        return self


Objects = tagged_union("kind", {"wall": WallEntry, "door": DoorEntry, "table": TableEntry,
                                **{kind: BoxEntry for kind in BOX_KINDS}},
                       f"a kind, one of {', '.join(KINDS)}")


class PersonEntry(FileModel):
    name: Text
    waypoints: Polyline
    speed: Annotated[float, check(_number(positive=True, limit=MAX_PERSON_SPEED))]
    radius: Annotated[float, check(_number(positive=True, limit=MAX_PERSON_RADIUS))] = 0.25
    height: Height = 1.7
    color: Colour = (60, 110, 200)


class StartPoseEntry(FileModel):
    x: Coordinate
    y: Coordinate
    yaw_deg: Degrees = 0.0


class WorldFile(FileModel):
    """A world file: its name, the robot's start pose, the objects and the walking people."""

    name: Text
    description: Text = ""
    frame_id: Text = "map"
    start_pose: StartPoseEntry
    objects: Annotated[list[Objects], check(_bounded_list(MAX_OBJECTS, "objects", non_empty=True))]
    people: Annotated[list[PersonEntry], check(_bounded_list(MAX_PEOPLE, "people"))] = []


# --- loading ----------------------------------------------------------------------------------


def _problem_message(path: str, data: YamlMap, problem: FieldProblem) -> str:
    """``file:line: <what>: field '<key>': expected ..., got ...`` for the first problem."""
    what, key = _what_and_key(data, problem)
    if problem.kind == "unknown":
        wanted = f"one of the fields {', '.join(problem.known)} (unknown field)"
    else:
        wanted = problem.expected
    if problem.kind == "missing":
        key = None
    fld = f" field '{key}':" if key else ""
    got = problem.got
    shown = repr(got) if len(repr(got)) <= MAX_SHOWN else repr(got)[:MAX_SHOWN] + "..."
    tail = f", got {shown}" if got is not NO_VALUE and got is not None and problem.kind == "invalid" else ""
    return f"{path}:{problem.line}: {what}:{fld} expected {wanted}{tail}"


def _what_and_key(data: YamlMap, problem: FieldProblem) -> tuple[str, str | None]:
    """What a problem is in (``world``, ``start_pose``, ``objects[2] (table 't1')``,
    ``people[0]``) and the field's name within it."""
    loc = problem.loc
    if len(loc) <= 1 or loc[0] not in ("start_pose", "objects", "people"):
        return "world", _join(loc)
    if loc[0] == "start_pose":
        return "start_pose", _join(loc[1:])
    what = f"{loc[0]}[{loc[1]}]"
    rest = _join(loc[2:])
    if loc[0] == "objects" and rest and rest != "kind":
        raw = problem.container(data) if len(loc) == 3 else data["objects"][loc[1]]
        kind = raw.get("kind") if isinstance(raw, dict) else None
        what += f" ({kind} {raw.get('name', '')!r})".replace(" ''", "")
    return what, rest or None


def _join(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _build_world(model: WorldFile, data: YamlMap, src: str) -> World:
    pose = model.start_pose
    world = World(model.name, src, Pose2D(pose.x, pose.y, math.radians(pose.yaw_deg)),
                  frame_id=model.frame_id, description=model.description,
                  start_line=data["start_pose"].line)
    for i, entry in enumerate(model.objects):
        _add_object(world, entry, i, data["objects"].line_of(i))
    if not world.walls:
        raise WorldError(f"{src}:{data.line_of('objects')}: world: field 'objects': expected at "
                         f"least one object of kind 'wall'")
    people = data.get("people") or []
    for i, p in enumerate(model.people):
        world.people.append(PersonPath(p.name, np.array(p.waypoints), p.speed, p.radius, p.height,
                                       p.color, people.line_of(i)))
    return world


def _add_object(world: World, e: ObjectEntry, index: int, line: int) -> None:
    kind = e.kind
    name = e.name or f"{kind}_{index}"
    height = e.height if e.height is not None else _DEFAULT_HEIGHT[kind]
    color = e.color if e.color is not None else _color(_DEFAULT_COLOR[kind])
    if isinstance(e, WallEntry):
        world.walls.append(Wall(name, np.array(e.points), e.closed, e.thickness, height, color, line))
    elif isinstance(e, DoorEntry):
        world.doors.append(Door(name, np.array(e.center), e.width, height, color, line))
    elif isinstance(e, TableEntry):
        world.tables.append(Table(name, np.array(e.center), np.array(e.size), math.radians(e.yaw_deg),
                                  height, e.leg_size, e.leg_inset, e.top_thickness, color,
                                  e.leg_color, line))
    else:
        world.boxes.append(Box(name, kind, np.array(e.center), np.array(e.size),
                               math.radians(e.yaw_deg), height, color, line))


def _check_doors(world: World, path: str) -> None:
    for door in world.doors:
        hits = [(w, a, b, s) for w in world.walls for a, b in w.centre_segments()
                if (s := _door_on(door, a, b, w.thickness)) is not None]
        where = f"{path}:{door.line}: door '{door.name}':"
        if not hits:
            raise WorldError(f"{where} field 'center': expected a point on a wall, got "
                             f"{list(map(float, door.center))}")
        wall, a, b, s = hits[0]
        length = float(np.hypot(*(b - a)))
        if s - door.width / 2 < -1e-9 or s + door.width / 2 > length + 1e-9:
            raise WorldError(f"{where} field 'width': expected the opening to fit inside wall "
                             f"'{wall.name}' (segment {length:.3f} m long), got {door.width}")
        if door.height > wall.height:
            raise WorldError(f"{where} field 'height': expected at most the wall's height "
                             f"{wall.height}, got {door.height}")


def _check_people(world: World, path: str) -> None:
    obstacles = world.footprints()
    boxes = _bounding_boxes(obstacles)
    for person in world.people:
        for k, (a, b) in enumerate(person.segments()):
            seg = np.array([a, b])
            # only obstacles within a radius of the leg's bounding box can come too close
            near = np.flatnonzero(_boxes_hold(boxes, seg.min(axis=0), seg.max(axis=0),
                                              person.radius + 1e-6))
            clearance = min((polygon_distance(seg, obstacles[j]) for j in near), default=math.inf)
            if clearance < person.radius - 1e-9:
                raise WorldError(
                    f"{path}:{person.line}: person '{person.name}': field 'waypoints': expected a "
                    f"path at least radius {person.radius} m from walls and furniture; the leg "
                    f"from {list(map(float, a))} to {list(map(float, b))} (leg {k}) comes within "
                    f"{clearance:.3f} m")


def load_world(path: str | Path, warnings: list[str] | None = None) -> World:
    """Read and validate a world YAML file (its layout: :class:`WorldFile`). Raises
    :class:`WorldError` naming the file, the line, the field and what was expected. Duplicate
    keys are reported into ``warnings`` (see :func:`core.io.yaml_files.load_yaml_with_lines`)."""
    path = Path(path)
    src = str(path)
    try:
        data = load_yaml_with_lines(path, warnings)
    except YamlFileError as exc:
        raise WorldError(str(exc)) from None
    if not isinstance(data, YamlMap):
        raise WorldError(f"{src}: expected a mapping with name, start_pose, objects, people")
    try:
        model = validate_document(WorldFile, data)
    except DocumentError as exc:
        raise WorldError(_problem_message(src, data, exc.problem)) from None
    world = _build_world(model, data, src)
    _check_doors(world, src)
    _check_people(world, src)
    obstacle = world.obstacle_at(world.start_pose.x, world.start_pose.y)
    if obstacle is not None:
        raise WorldError(f"{src}:{world.start_line}: start_pose: expected a free position, got "
                         f"({world.start_pose.x}, {world.start_pose.y}) inside {obstacle}")
    return world
