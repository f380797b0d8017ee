"""Navigation overlays in the 3D scene, drawn from the topics RViz's Nav2 displays read: the
global plan (``/plan``), the controller's local plan and carrot (``/local_plan``,
``/lookahead_point``), the robot footprint (``/local_costmap/published_footprint``), the
local and global costmaps (``/local_costmap/costmap``, ``/global_costmap/costmap``), and,
from the command API, dropped obstacles and the goal / waypoint markers.

The first half of the module is plain maths on numpy arrays (ray ∩ floor, OccupancyGrid →
RGBA, polygons and polylines), unit-tested without a browser. The second half,
:class:`NavOverlays`, keeps viser nodes in step with the topics; its ``refresh`` runs in the
sim-loop thread, holding the loop lock, like the rest of the scene.

Frames: as RViz transforms each message from its ``header.frame_id`` into the fixed frame
(``map``), each overlay is drawn under a scene frame ``/nav/tf/<frame>`` that sits at TF
``map → frame`` (latest); only those frame nodes move each refresh, and a polyline or image
is re-sent only when a new message brings new content. The footprint, which Nav2 sends
already placed at the robot in the costmap's frame, is brought into the robot's frame
through TF at its stamp and drawn there: it then moves with the robot like the robot model
and is re-sent only when its shape changes. The controller's topics are drawn while they
are fresh (a message within ``STALE_AFTER_S`` of simulated time). Each costmap is checked at
most every ``COSTMAP_EVERY`` refreshes (~2 Hz) and re-encoded only when its cells or
geometry changed, into buffers it reuses. The global costmap, in the fixed frame, is painted
into the page's one floor plane (app.floor_composite) rather than drawn as a plane of its
own; the local costmap, a small window that moves with the robot, keeps its own plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import viser

from core.geometry import Pose2D
from core.messages import Header, OccupancyGrid, Path, PolygonStamped, Time
from core.session import Session
from core.tf import TransformException
from core.tf.transforms import transform_to_matrix

from app.floor_composite import floor_for
from app.scene import FIXED_FRAME, frame_pose, grid_centre, node_name, yaw_wxyz

PLAN_TOPIC = "/plan"
LOCAL_PLAN_TOPIC = "/local_plan"
LOOKAHEAD_TOPIC = "/lookahead_point"
FOOTPRINT_TOPIC = "/local_costmap/published_footprint"
LOCAL_COSTMAP_TOPIC = "/local_costmap/costmap"
GLOBAL_COSTMAP_TOPIC = "/global_costmap/costmap"
FOOTPRINT_TOLERANCE_M = 0.002  # a footprint outline that moved less than this is not re-sent
STALE_AFTER_S = 0.5       # sim seconds without a new /local_plan or /lookahead_point: hidden
COSTMAP_EVERY = 10        # GUI refreshes (~20 Hz) between costmap checks: ~2 Hz
MAX_IMAGE_PX = 1024       # upsampled costmap images stay at most this wide / high
OVERLAY_ALPHA = 0.7       # RViz's default Map display alpha
# Heights above the floor, so overlays do not z-fight (the occupancy map is at 0.004 m).
Z_GLOBAL_COSTMAP = 0.006
Z_LOCAL_COSTMAP = 0.008
Z_PLAN = 0.03
Z_TRAJECTORY = 0.04
Z_FOOTPRINT = 0.02
OBSTACLE_HEIGHT = 0.5     # m; the simulator's boxes are 2D, the lidar plane is at ~0.3 m
PLAN_COLOR = (20, 150, 40)
TRAJECTORY_COLOR = (230, 120, 0)
CARROT_COLOR = (230, 120, 0)
FOOTPRINT_COLOR = (30, 96, 200)
OBSTACLE_COLOR = (235, 140, 20)
GOAL_COLOR = (200, 30, 160)
WAYPOINT_COLOR = (120, 60, 200)
PREVIEW_COLOR = (250, 200, 0)
ARROW_LENGTH = 0.5


# --- maths ------------------------------------------------------------------------------------


def ray_floor_intersection(origin: Sequence[float], direction: Sequence[float],
                           z: float = 0.0) -> tuple[float, float] | None:
    """Where the ray ``origin + t·direction`` (t ≥ 0) meets the plane at height ``z``, as
    (x, y); None when the ray runs parallel to the floor or points away from it."""
    o, d = np.asarray(origin, dtype=float), np.asarray(direction, dtype=float)
    if abs(d[2]) < 1e-9:
        return None
    t = (z - o[2]) / d[2]
    if t < 0:
        return None
    with np.errstate(over="ignore", invalid="ignore"):  # a huge ray gives inf: callers check
        p = o + t * d
    return float(p[0]), float(p[1])


def floor_point_through(eye: Sequence[float], point: Sequence[float],
                        z: float = 0.0) -> tuple[float, float] | None:
    """The floor point seen through ``point`` from the camera at ``eye`` (a drag reports the
    pointer on a plane facing the camera; this brings it down onto the floor)."""
    e = np.asarray(eye, dtype=float)
    return ray_floor_intersection(e, np.asarray(point, dtype=float) - e, z)


def heading(start: Sequence[float], end: Sequence[float], min_length: float = 0.05) -> float | None:
    """The yaw of the arrow from ``start`` to ``end`` (x, y), or None when it is shorter than
    ``min_length`` (a click, not a drag)."""
    dx, dy = end[0] - start[0], end[1] - start[1]
    if math.hypot(dx, dy) < min_length:
        return None
    return math.atan2(dy, dx)


def _occupancy_palette(unknown_visible: bool) -> np.ndarray:
    """OccupancyGrid value → RGBA, indexed by the value's byte (-1 is 255), after RViz's
    "costmap" colour scheme (rviz_default_plugins map_display palette) for the values Nav2's
    Costmap2DPublisher sends: 0 (free) transparent, 1..98 a blue → red ramp, 99 (inscribed)
    cyan, 100 (lethal) magenta, -1 (unknown) grey, drawn or left transparent; bytes no
    costmap sends (101..254) transparent."""
    palette = np.zeros((256, 4), dtype=np.uint8)
    alpha = round(255 * OVERLAY_ALPHA)
    ramp = np.arange(1, 99)
    red = (255 * ramp) // 100
    palette[1:99, 0], palette[1:99, 2], palette[1:99, 3] = red, 255 - red, alpha
    palette[99] = (0, 255, 255, alpha)
    palette[100] = (255, 0, 255, alpha)
    if unknown_visible:
        palette[255] = (112, 137, 134, round(255 * 0.35))
    return palette


def _local_palette() -> np.ndarray:
    """The local costmap's colours, unlike the global one's so the two read apart where they
    overlap: 1..98 a green → orange ramp, 99 (inscribed) yellow, 100 (lethal) dark red."""
    palette = np.zeros((256, 4), dtype=np.uint8)
    alpha = round(255 * OVERLAY_ALPHA)
    t = (np.arange(1, 99) - 1) / 97.0
    palette[1:99, 0] = np.round(40 + t * 210)
    palette[1:99, 1] = np.round(180 - t * 40)
    palette[1:99, 2] = np.round(60 - t * 60)
    palette[1:99, 3] = alpha
    palette[99] = (255, 225, 0, alpha)
    palette[100] = (140, 0, 0, alpha)
    return palette


COSTMAP_PALETTE = _occupancy_palette(unknown_visible=False)
LOCAL_COSTMAP_PALETTE = _local_palette()
LOCAL_PALETTE_PIXELS = LOCAL_COSTMAP_PALETTE.view(np.uint32).ravel()
COSTMAP_PALETTE_UNKNOWN_GREY = _occupancy_palette(unknown_visible=True)
PALETTE_PIXELS = COSTMAP_PALETTE.view(np.uint32).ravel()   # one uint32 an RGBA pixel
PALETTE_PIXELS_UNKNOWN_GREY = COSTMAP_PALETTE_UNKNOWN_GREY.view(np.uint32).ravel()


def upsample_factor(size_x: int, size_y: int, max_px: int = MAX_IMAGE_PX, limit: int = 4) -> int:
    """How many pixels per cell keep cells crisp under linear texture filtering without
    making the image wider than ``max_px``."""
    return max(1, min(limit, max_px // max(1, size_x, size_y)))


def occupancy_cells(grid: OccupancyGrid) -> np.ndarray:
    """A grid's ``data`` as (height, width) bytes, -1 as 255 (no copy when ``data`` is
    already an int8 array, as Costmap2D.to_occupancy_grid sends it)."""
    info = grid.info
    data = np.asarray(grid.data)
    if data.dtype != np.int8:
        data = data.astype(np.int8)
    if data.size != info.width * info.height:
        raise ValueError(f"OccupancyGrid: {data.size} cells in data, but info says "
                         f"{info.width} x {info.height}")
    return data.view(np.uint8).reshape(info.height, info.width)


def _swatch(rgba: Sequence[int]) -> str:
    r, g, b, a = (int(v) for v in rgba)
    return (f'<span style="display:inline-block;width:0.9em;height:0.9em;vertical-align:-0.1em;'
            f'border:1px solid #9e9e9e;background:rgba({r},{g},{b},{a / 255:.2f})"></span>')


def costmap_legend_html(title: str, topic: str, palette: np.ndarray) -> str:
    """A one-paragraph legend of a costmap's colours (the OccupancyGrid values Nav2's
    Costmap2DPublisher sends: 0 free, 1..98 inflated, 99 inscribed, 100 lethal, -1 unknown)."""
    ramp = "".join(_swatch(palette[v]) for v in (1, 25, 50, 75, 98))
    return (f'<div class="nav-legend" data-topic="{topic}" style="font-size:0.75em;line-height:1.6">'
            f"<b>{title}</b> <code>{topic}</code><br>"
            f"free: not drawn · {ramp} inflated cost 1–98 (low → high) · "
            f"{_swatch(palette[99])} inscribed (99) · {_swatch(palette[100])} lethal (100) · "
            f"unknown: not drawn; cells beyond the world's walls are not drawn either</div>")


def cells_outside(info, grid_pose: Pose2D, bounds: tuple[float, float, float, float]) -> np.ndarray:
    """(height, width) True for the cells of a grid (its ``info``, its frame at ``grid_pose``
    in the fixed frame) whose centres lie outside ``bounds`` (x0, y0, x1, y1) of that frame."""
    origin = grid_pose.compose(Pose2D.from_pose(info.origin))
    cols = (np.arange(info.width) + 0.5) * info.resolution
    rows = (np.arange(info.height) + 0.5) * info.resolution
    c, s = math.cos(origin.yaw), math.sin(origin.yaw)
    x = origin.x + c * cols[None, :] - s * rows[:, None]
    y = origin.y + s * cols[None, :] + c * rows[:, None]
    x0, y0, x1, y1 = bounds
    return (x < x0) | (x > x1) | (y < y0) | (y > y1)


def clear_outside(cells: np.ndarray, info, pose: Pose2D,
                  bounds: tuple[float, float, float, float] | None) -> np.ndarray:
    """``cells`` with those beyond the world's ``bounds`` (None / empty: none) set to 0, the
    grid's frame at ``pose`` in the fixed frame (drawn only: Nav2's costmap keeps them)."""
    if not bounds:
        return cells
    outside = cells_outside(info, pose, bounds)
    return np.where(outside, np.uint8(0), cells) if outside.any() else cells


def costmap_rgba(cells: np.ndarray, upsample: int = 1, unknown_visible: bool = False,
                 out: np.ndarray | None = None, palette: np.ndarray | None = None) -> np.ndarray:
    """OccupancyGrid values (height, width) (int8, or their bytes) as an RGBA image
    (height·u, width·u, 4), written into ``out`` when it has that shape (reused buffers).

    Row 0 is the grid's row 0 (at its origin); viser's image plane puts row 0 at −y, so the
    image needs no flip (as app.scene.occupancy_rgb)."""
    cells = np.asarray(cells)
    if cells.ndim != 2:
        raise ValueError(f"costmap_rgba: cells must be 2D (height, width), got shape {cells.shape}")
    if upsample < 1:
        raise ValueError(f"costmap_rgba: upsample must be >= 1, got {upsample}")
    h, w = cells.shape
    shape = (h * upsample, w * upsample, 4)
    if out is None or out.shape != shape or out.dtype != np.uint8 or not out.flags.c_contiguous:
        out = np.empty(shape, dtype=np.uint8)
    if palette is not None:
        palette = np.ascontiguousarray(palette, dtype=np.uint8).view(np.uint32).ravel()
    else:
        palette = PALETTE_PIXELS_UNKNOWN_GREY if unknown_visible else PALETTE_PIXELS
    index = cells.view(np.uint8) if cells.dtype == np.int8 else cells.astype(np.uint8)
    # Each RGBA pixel as one uint32: gather the first pixel row of each cell row (cells
    # repeated u times across), then copy it down the other u - 1 rows. No per-cell Python.
    pixels = out.view(np.uint32).reshape(h, upsample, w * upsample)
    np.take(palette, np.repeat(index, upsample, axis=1), out=pixels[:, 0])
    pixels[:, 1:] = pixels[:, :1]
    return out


def polygon_segments(polygon: np.ndarray, z: float) -> np.ndarray:
    """A closed polygon (N, 2) as N line segments (N, 2, 3) at height ``z``."""
    pts = np.asarray(polygon, dtype=float).reshape(-1, 2)
    a, b = pts, np.roll(pts, -1, axis=0)
    seg = np.zeros((len(pts), 2, 3))
    seg[:, 0, :2], seg[:, 1, :2], seg[:, :, 2] = a, b, z
    return seg


def polyline_segments(points: np.ndarray, z: float) -> np.ndarray:
    """An open polyline (N, 2) as N−1 line segments (N−1, 2, 3) at height ``z``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return np.zeros((0, 2, 3))
    seg = np.zeros((len(pts) - 1, 2, 3))
    seg[:, 0, :2], seg[:, 1, :2], seg[:, :, 2] = pts[:-1], pts[1:], z
    return seg


def path_points(path: Path) -> np.ndarray:
    """A nav_msgs/Path's positions as (N, 2)."""
    return np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses],
                    dtype=float).reshape(-1, 2)


def points_in_frame(session: Session, points: np.ndarray, header: Header,
                    target: str) -> np.ndarray | None:
    """(N, 2) points given in ``header.frame_id`` expressed in ``target``, through TF at
    ``header.stamp`` (the latest transform where TF has none at that time); None while TF
    cannot say."""
    if header.frame_id == target:
        return points
    try:
        t = session.tf.lookup_transform(target, header.frame_id, header.stamp)
    except TransformException:
        try:
            t = session.tf.lookup_transform(target, header.frame_id, Time())
        except TransformException:
            return None
    m = transform_to_matrix(t.transform)
    return points @ m[:2, :2].T + m[:2, 3]


def polygon_points(msg: PolygonStamped) -> np.ndarray:
    """A geometry_msgs/PolygonStamped's vertices as (N, 2)."""
    return np.array([(p.x, p.y) for p in msg.polygon.points], dtype=float).reshape(-1, 2)


def prism_mesh(polygon: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A convex polygon (N, 2) extruded from z = 0 to ``height``: vertices (2N, 3), faces."""
    pts = np.asarray(polygon, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n < 3:
        raise ValueError(f"prism_mesh: a polygon needs at least 3 vertices, got {n}")
    if _signed_area(pts) < 0:  # counter-clockwise, so the faces point outwards
        pts = pts[::-1]
    vertices = np.concatenate([np.c_[pts, np.zeros(n)], np.c_[pts, np.full(n, height)]])
    faces = [(0, i + 1, i) for i in range(1, n - 1)]                    # bottom, facing down
    faces += [(n, n + i, n + i + 1) for i in range(1, n - 1)]           # top, facing up
    for i in range(n):                                                  # sides
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i)]
    return vertices.astype(np.float32), np.array(faces, dtype=np.uint32)


def _signed_area(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def pose_arrows(poses: Sequence[tuple[float, float, float]], z: float,
                length: float = ARROW_LENGTH) -> np.ndarray:
    """(x, y, yaw) poses as arrows (N, 2, 3) from each position along its heading."""
    arrows = np.zeros((len(poses), 2, 3))
    for i, (x, y, yaw) in enumerate(poses):
        arrows[i, 0] = (x, y, z)
        arrows[i, 1] = (x + length * math.cos(yaw), y + length * math.sin(yaw), z)
    return arrows


# --- the scene nodes ------------------------------------------------------------------------


@dataclass
class OverlayVisibility:
    """Which overlays are drawn (the navigation panel's checkboxes)."""

    plan: bool = True
    trajectory: bool = True   # the local plan and the carrot
    footprint: bool = True
    local_costmap: bool = True
    global_costmap: bool = False


class TfFrames:
    """Scene frames ``/nav/tf/<frame>`` that follow TF ``map → frame``: what a message in
    that frame shows is drawn under it, so it moves with one small pose message."""

    ROOT = "/nav/tf"

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.handles: dict[str, viser.FrameHandle] = {}
        self.poses: dict[str, Pose2D | None] = {}
        server.scene.add_frame(self.ROOT, show_axes=False)

    def node(self, session: Session, frame_id: str) -> str | None:
        """The scene name of ``frame_id``'s node, placed at TF now; None while TF has no
        ``map → frame_id``."""
        frame_id = frame_id or FIXED_FRAME
        if frame_id not in self.handles:
            self.handles[frame_id] = self.server.scene.add_frame(
                f"{self.ROOT}/{node_name(frame_id)}", show_axes=False)
            self._place(session, frame_id)
        return self.handles[frame_id].name if self.poses[frame_id] is not None else None

    def update(self, session: Session) -> None:
        """Move every frame node to the latest TF."""
        for frame_id in self.handles:
            self._place(session, frame_id)

    def _place(self, session: Session, frame_id: str) -> None:
        pose = frame_pose(session, frame_id)
        if pose is not None and pose != self.poses.get(frame_id):  # map, odom mostly stand still
            handle = self.handles[frame_id]
            handle.position = (pose.x, pose.y, 0.0)
            handle.wxyz = yaw_wxyz(pose.yaw)
        self.poses[frame_id] = pose

    def clear(self) -> None:
        """Forget every frame (a reset: the frames drawn under them go too)."""
        for handle in self.handles.values():
            handle.remove()
        self.handles.clear()
        self.poses.clear()


class _InFrame:
    """One scene node of an overlay under the frame node of its message; made again under
    another frame node when the message's frame changes."""

    def __init__(self, leaf: str, make: Callable[[str], viser.SceneNodeHandle]) -> None:
        self.leaf, self.make = leaf, make
        self.handle: viser.SceneNodeHandle | None = None
        self.parent: str | None = None
        self.drawn: object | None = None  # the message whose content the node shows
        self.empty = True                 # ... and it had nothing to draw

    def under(self, parent: str) -> viser.SceneNodeHandle:
        """The node under ``parent`` (made there, empty, if it is elsewhere or not yet)."""
        if self.handle is None or parent != self.parent:
            if self.handle is not None:
                self.handle.remove()
            self.handle, self.parent = self.make(f"{parent}/{self.leaf}"), parent
            self.drawn = None
        return self.handle

    def hide(self) -> None:
        if self.handle is not None:
            self.handle.visible = False

    @property
    def visible(self) -> bool:
        return self.handle is not None and self.handle.visible

    def forget(self) -> None:
        """Draw the next message again (after a reset)."""
        self.drawn = None


class _Freshness:
    """When a topic last brought a message, in simulated time (as a Marker lifetime)."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self._count = 0
        self._since = 0.0

    def fresh(self, session: Session) -> bool:
        count = session.topics.message_count(self.topic)
        if count != self._count:
            self._count, self._since = count, session.time
        return count > 0 and session.time - self._since <= STALE_AFTER_S


class _CostmapImage:
    """One OccupancyGrid drawn as an image under its frame node, re-encoded only when its
    cells or geometry changed, into buffers it keeps.

    With ``floor_layer``, a grid in the fixed frame is painted into the page's one floor
    plane instead (app.floor_composite: a full-floor transparent plane is one more pass
    over most of the screen in software WebGL); a grid in another frame (a rolling window
    in ``odom``) keeps its own plane under its frame node."""

    def __init__(self, server: viser.ViserServer, topic: str, leaf: str, z: float,
                 palette: np.ndarray = COSTMAP_PALETTE, floor_layer: str | None = None) -> None:
        self.server, self.topic, self.leaf, self.z = server, topic, leaf, z
        self.palette = palette
        self.floor_layer = floor_layer
        self.in_floor = False   # the grid last drawn went into the floor composite
        self._clip: tuple | None = None  # (bounds, grid pose) the outside mask was made for
        self.handle: viser.ImageHandle | None = None
        self._msg: OccupancyGrid | None = None
        self._parent: str | None = None
        self._key: tuple | None = None
        self._cells: np.ndarray | None = None   # the cells last drawn (a copy)
        self._image: np.ndarray | None = None   # the RGBA image last sent
        self.sends = 0

    def update(self, session: Session, frames: TfFrames, visible: bool) -> None:
        grid = session.latest(self.topic)
        parent = frames.node(session, grid.header.frame_id) if grid is not None else None
        floor = floor_for(self.server) if self.floor_layer else None
        if not visible or parent is None:
            if self.handle is not None:
                self.handle.visible = False
            if floor is not None:
                floor.set_visible(self.floor_layer, False)
            return
        if floor is not None and (grid.header.frame_id or FIXED_FRAME) == FIXED_FRAME:
            self._draw_in_floor(session, grid, floor)
            return
        if floor is not None:
            floor.set_visible(self.floor_layer, False)
            self.in_floor = False
        pose = frame_pose(session, grid.header.frame_id)
        clip = None
        if pose is not None:  # to the cell: a grid that moved by less is not re-drawn
            clip = (session.world.bounds, round(pose.x / grid.info.resolution),
                    round(pose.y / grid.info.resolution), round(pose.yaw, 2))
        if grid is not self._msg or self.handle is None or parent != self._parent \
                or clip != self._clip:
            self._msg, self._parent, self._clip = grid, parent, clip
            self._draw(grid, parent, (session.world.bounds, pose) if pose is not None else None)
        self.handle.visible = True

    def _draw(self, grid: OccupancyGrid, parent: str,
              clip: tuple[tuple[float, float, float, float], Pose2D] | None = None) -> None:
        """Draw ``grid``; with ``clip`` (the world's bounds, the grid frame's pose in the fixed
        frame) the cells beyond the world's walls are left out of the image (not of Nav2's
        costmap: the planner still sees them)."""
        info = grid.info
        cells = occupancy_cells(grid)
        if clip is not None:
            cells = clear_outside(cells, info, clip[1], clip[0])
        name = f"{parent}/{self.leaf}"
        size = (info.width * info.resolution, info.height * info.resolution)
        centre = grid_centre(info)
        key = (name, cells.shape, size, centre)
        if key == self._key and np.array_equal(cells, self._cells):
            return  # the same grid published again
        if self._cells is None or self._cells.shape != cells.shape:
            self._cells = np.empty_like(cells)
        np.copyto(self._cells, cells)
        factor = upsample_factor(info.width, info.height)
        self._image = costmap_rgba(cells, factor, out=self._image, palette=self.palette)
        position, wxyz = (centre.x, centre.y, self.z), yaw_wxyz(centre.yaw)
        if self.handle is None or self._key is None or self._key[:3] != key[:3]:
            if self.handle is not None:
                self.handle.remove()
            self.handle = self.server.scene.add_image(
                name, self._image, render_width=size[0], render_height=size[1], format="png",
                position=position, wxyz=wxyz, cast_shadow=False, receive_shadow=False)
        else:
            self.handle.image = self._image
            self.handle.position, self.handle.wxyz = position, wxyz
        self._key = key
        self.sends += 1

    def _draw_in_floor(self, session: Session, grid: OccupancyGrid, floor) -> None:
        """Paint ``grid`` (in the fixed frame) into the floor composite, one pixel a cell,
        cells beyond the world's walls left out; only when its cells or geometry changed."""
        if self.handle is not None:
            self.handle.visible = False
        info = grid.info
        if grid is not self._msg or not self.in_floor or self.floor_layer not in floor.layers:
            self._msg = grid
            cells = clear_outside(occupancy_cells(grid), info, Pose2D(), session.world.bounds)
            centre = grid_centre(info)
            key = ("floor", cells.shape, info.resolution, centre)
            if not (self.in_floor and key == self._key and np.array_equal(cells, self._cells)
                    and self.floor_layer in floor.layers):
                self._cells = cells.copy()
                self._image = costmap_rgba(cells, 1, palette=self.palette)
                floor.set_layer(self.floor_layer, self._image, (centre.x, centre.y), centre.yaw,
                                info.width * info.resolution, info.height * info.resolution)
                self._key = key
                self.sends += 1
            self.in_floor = True
        floor.set_visible(self.floor_layer, True)

    def forget(self) -> None:
        """Compare the next grid with nothing (after a reset)."""
        self._msg = self._key = self._clip = None
        self.in_floor = False


class NavOverlays:
    """The navigation overlays of one page. Build and refresh in the sim-loop thread."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.show = OverlayVisibility()
        scene = server.scene
        scene.add_frame("/nav", show_axes=False)
        self.frames = TfFrames(server)
        empty = np.zeros((1, 2, 3))

        def lines(color: tuple[int, int, int], thickness: float) -> Callable[[str], viser.SceneNodeHandle]:
            return lambda name: scene.add_line_segments(
                name, empty, colors=color, thickness=thickness, thickness_units="screen",
                visible=False)
        self.plan = _InFrame("plan", lines(PLAN_COLOR, 4.0))
        self.local_plan = _InFrame("local_plan", lines(TRAJECTORY_COLOR, 5.0))
        self.footprint = _InFrame("footprint", lines(FOOTPRINT_COLOR, 3.0))
        self.carrot = _InFrame("carrot", lambda name: scene.add_icosphere(
            name, radius=0.05, color=CARROT_COLOR, visible=False))
        self.goal = scene.add_arrows("/nav/goal", pose_arrows([(0, 0, 0)], 0.05), colors=GOAL_COLOR,
                                     shaft_radius=0.03, head_radius=0.08, head_length=0.15,
                                     visible=False)
        self.waypoints = scene.add_arrows("/nav/waypoints", pose_arrows([(0, 0, 0)], 0.05),
                                          colors=WAYPOINT_COLOR, shaft_radius=0.025,
                                          head_radius=0.07, head_length=0.12, visible=False)
        self.preview = scene.add_arrows("/nav/preview", pose_arrows([(0, 0, 0)], 0.06),
                                        colors=PREVIEW_COLOR, shaft_radius=0.03,
                                        head_radius=0.08, head_length=0.15, visible=False)
        self.local_costmap = _CostmapImage(server, LOCAL_COSTMAP_TOPIC, "local_costmap",
                                           Z_LOCAL_COSTMAP, LOCAL_COSTMAP_PALETTE)
        self.global_costmap = _CostmapImage(server, GLOBAL_COSTMAP_TOPIC, "global_costmap",
                                            Z_GLOBAL_COSTMAP, floor_layer="global_costmap")
        self._obstacles: list[viser.MeshHandle] = []
        self._obstacle_key: tuple = ()
        self._waypoint_labels: list[viser.LabelHandle] = []
        self._topics: object | None = None  # the session's TopicBus: a new one means a reset
        self._footprint_msg: PolygonStamped | None = None
        self._local_plan_fresh = _Freshness(LOCAL_PLAN_TOPIC)
        self._carrot_fresh = _Freshness(LOOKAHEAD_TOPIC)
        self._count = 0

    # --- markers the panel sets (any thread) --------------------------------------------------

    def show_goal(self, pose: tuple[float, float, float] | None) -> None:
        if pose is None:
            self.goal.visible = False
            return
        self.goal.points = pose_arrows([pose], 0.06)
        self.goal.visible = True

    def show_waypoints(self, poses: Sequence[tuple[float, float, float]]) -> None:
        for label in self._waypoint_labels:
            label.remove()
        self._waypoint_labels = []
        if not poses:
            self.waypoints.visible = False
            return
        self.waypoints.points = pose_arrows(poses, 0.05)
        self.waypoints.visible = True
        for i, (x, y, _) in enumerate(poses):
            self._waypoint_labels.append(self.server.scene.add_label(
                f"/nav/waypoint_labels/{i}", str(i + 1), position=(x, y, 0.15),
                font_screen_scale=0.8, anchor="bottom-center"))

    def show_preview(self, start: tuple[float, float], yaw: float | None) -> None:
        """The arrow that follows the pointer while a goal is being dragged."""
        self.preview.points = pose_arrows([(start[0], start[1], yaw or 0.0)], 0.07,
                                          ARROW_LENGTH if yaw is not None else 0.12)
        self.preview.visible = True

    def hide_preview(self) -> None:
        self.preview.visible = False

    # --- per refresh (loop thread) ------------------------------------------------------------

    def refresh(self, session: Session) -> None:
        """Bring every overlay up to the latest messages and TF."""
        self._count += 1
        if session.topics is not self._topics:  # a reset: new topics, nothing drawn yet
            self._topics = session.topics
            self._forget()
        self._refresh_obstacles(session)
        self.frames.update(session)
        self._refresh_path(session, PLAN_TOPIC, self.plan, self.show.plan, Z_PLAN)
        fresh = self.show.trajectory and self._local_plan_fresh.fresh(session)
        self._refresh_path(session, LOCAL_PLAN_TOPIC, self.local_plan, fresh, Z_TRAJECTORY)
        self._refresh_carrot(session, self.show.trajectory and self._carrot_fresh.fresh(session))
        self._refresh_footprint(session)
        if self._count % COSTMAP_EVERY == 1:
            self.local_costmap.update(session, self.frames, self.show.local_costmap)
            self.global_costmap.update(session, self.frames, self.show.global_costmap)

    def set_visibility(self, **flags: bool) -> None:
        """Toggle overlays (``plan=``, ``trajectory=``, ``footprint=``, ``local_costmap=``,
        ``global_costmap=``); costmaps appear on the next costmap check."""
        for name, value in flags.items():
            if not hasattr(self.show, name):
                raise ValueError(f"unknown overlay {name!r}; expected one of "
                                 f"{list(OverlayVisibility.__dataclass_fields__)}")
            setattr(self.show, name, bool(value))
        self._count = 0  # check the costmaps on the next refresh

    @staticmethod
    def frame_pose(session: Session, frame_id: str) -> Pose2D | None:
        """Where ``frame_id`` is in the fixed frame (latest TF), or None."""
        return frame_pose(session, frame_id)

    def _forget(self) -> None:
        for overlay in (self.plan, self.local_plan, self.footprint, self.carrot):
            overlay.forget()
        self._footprint_msg = None
        self._local_plan_fresh = _Freshness(LOCAL_PLAN_TOPIC)
        self._carrot_fresh = _Freshness(LOOKAHEAD_TOPIC)
        self.local_costmap.forget()
        self.global_costmap.forget()
        self._count = 0

    def _placed(self, session: Session, topic: str, overlay: _InFrame, visible: bool):
        """The latest message on ``topic`` and the overlay's node under its frame, or
        (None, None) with the overlay hidden (off, no message, or no TF to its frame)."""
        msg = session.latest(topic) if visible else None
        parent = self.frames.node(session, msg.header.frame_id) if msg is not None else None
        if parent is None:
            overlay.hide()
            return None, None
        return msg, overlay.under(parent)

    def _refresh_path(self, session: Session, topic: str, overlay: _InFrame, visible: bool,
                      z: float) -> None:
        """A nav_msgs/Path as a polyline in its frame, re-sent only for a new message."""
        path, handle = self._placed(session, topic, overlay, visible)
        if path is None:
            return
        if path is not overlay.drawn:
            overlay.drawn = path
            segments = polyline_segments(path_points(path), z)
            overlay.empty = len(segments) == 0
            if not overlay.empty:
                handle.points = segments
        handle.visible = not overlay.empty

    def _refresh_carrot(self, session: Session, visible: bool) -> None:
        point, handle = self._placed(session, LOOKAHEAD_TOPIC, self.carrot, visible)
        if point is not None:
            handle.position = (point.point.x, point.point.y, Z_TRAJECTORY)
            handle.visible = True

    def _refresh_footprint(self, session: Session) -> None:
        """geometry_msgs/PolygonStamped: Nav2 sends the footprint placed at the robot, in the
        costmap's frame. It is drawn in the robot's frame, brought there through TF at the
        message's stamp: so it moves with the robot between two messages (one small pose
        message, as the robot model) and is re-sent only when its shape changes."""
        msg = session.latest(FOOTPRINT_TOPIC) if self.show.footprint else None
        base = session.robot_description.root_frame
        parent = self.frames.node(session, base) if msg is not None else None
        overlay = self.footprint
        if parent is None:
            overlay.hide()
            self._footprint_msg = None
            return
        if msg is self._footprint_msg and parent == overlay.parent:
            return  # drawn already: its frame node carries it along
        self._footprint_msg = msg
        local = points_in_frame(session, polygon_points(msg), msg.header, base)
        if local is None or len(local) < 2:
            overlay.hide()
            return
        handle = overlay.under(parent)
        drawn = overlay.drawn
        if not (isinstance(drawn, np.ndarray) and drawn.shape == local.shape
                and np.allclose(drawn, local, atol=FOOTPRINT_TOLERANCE_M)):
            overlay.drawn = local
            handle.points = polygon_segments(local, Z_FOOTPRINT)
        handle.visible = True

    def _refresh_obstacles(self, session: Session) -> None:
        polygons = session.obstacles()
        key = tuple(p.tobytes() for p in polygons)
        if key == self._obstacle_key:
            return
        self._obstacle_key = key
        for handle in self._obstacles:
            handle.remove()
        self._obstacles = []
        for i, polygon in enumerate(polygons):
            vertices, faces = prism_mesh(polygon, OBSTACLE_HEIGHT)
            self._obstacles.append(self.server.scene.add_mesh_simple(
                f"/nav/obstacles/{i}", vertices, faces, color=OBSTACLE_COLOR))

    @property
    def obstacle_node_names(self) -> list[str]:
        """Scene node names of the obstacles drawn now (for tests)."""
        return [h.name for h in self._obstacles]
