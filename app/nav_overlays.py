"""Navigation overlays in the 3D scene: the global plan, the controller's local trajectory and
carrot, the robot footprint, the local and global costmaps, dropped obstacles, and the goal /
waypoint markers.

The first half of the module is plain maths on numpy arrays (ray ∩ floor, costmap → RGBA,
placing grids and polygons with a 2D pose), unit-tested without a browser. The second half,
:class:`NavOverlays`, keeps viser nodes in step with the session; its ``refresh`` runs in the
sim-loop thread, holding the loop lock, like the rest of the scene.

Frames (REP 105): the plan is in ``map``; the local costmap and the local trajectory are in
``odom`` (the local costmap's global frame), drawn under the node ``/nav/odom`` that follows
TF ``map → odom``; the footprint and the carrot are in the robot frame, under ``/nav/base``
at TF ``map → base_footprint``. Only those two frames move each refresh. Each costmap image is re-encoded at most every
``COSTMAP_EVERY`` refreshes (~2 Hz) and only when its cells or geometry changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import viser

from core.geometry import Pose2D
from core.messages import Path, Time
from core.nav.costmap_2d import COST_TRANSLATION_TABLE, Costmap2D
from core.session import Session
from core.tf import TransformException

FIXED_FRAME = "map"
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


def _costmap_palette(unknown_visible: bool) -> np.ndarray:
    """Nav2 cost (0..255) → RGBA, after RViz's "costmap" colour scheme (rviz_default_plugins
    map_display palette) applied to the OccupancyGrid values Nav2's Costmap2DPublisher sends:
    free transparent, 1..98 a blue → red ramp, 99 (inscribed) cyan, 100 (lethal) magenta,
    -1 (unknown) grey, drawn or left transparent."""
    palette = np.zeros((256, 4), dtype=np.uint8)
    alpha = round(255 * OVERLAY_ALPHA)
    for cost in range(256):
        value = int(COST_TRANSLATION_TABLE[cost])
        if value == 0:
            continue
        if 1 <= value <= 98:
            v = (255 * value) // 100
            palette[cost] = (v, 0, 255 - v, alpha)
        elif value == 99:
            palette[cost] = (0, 255, 255, alpha)
        elif value == 100:
            palette[cost] = (255, 0, 255, alpha)
        elif value == -1 and unknown_visible:
            palette[cost] = (112, 137, 134, round(255 * 0.35))
    return palette


COSTMAP_PALETTE = _costmap_palette(unknown_visible=False)
COSTMAP_PALETTE_UNKNOWN_GREY = _costmap_palette(unknown_visible=True)


def upsample_factor(size_x: int, size_y: int, max_px: int = MAX_IMAGE_PX, limit: int = 4) -> int:
    """How many pixels per cell keep cells crisp under linear texture filtering without
    making the image wider than ``max_px``."""
    return max(1, min(limit, max_px // max(1, size_x, size_y)))


def costmap_rgba(data: np.ndarray, upsample: int = 1, unknown_visible: bool = False) -> np.ndarray:
    """A costmap's ``data`` (size_y, size_x) uint8 as an RGBA image (size_y·u, size_x·u, 4).

    Row 0 is the costmap's row 0 (at its origin); viser's image plane puts row 0 at −y, so the
    image needs no flip (as app.scene.occupancy_rgb)."""
    cells = np.asarray(data)
    if cells.ndim != 2:
        raise ValueError(f"costmap_rgba: data must be 2D (size_y, size_x), got shape {cells.shape}")
    if upsample < 1:
        raise ValueError(f"costmap_rgba: upsample must be >= 1, got {upsample}")
    palette = COSTMAP_PALETTE_UNKNOWN_GREY if unknown_visible else COSTMAP_PALETTE
    rgba = palette[cells.astype(np.uint8)]
    if upsample > 1:
        rgba = np.repeat(np.repeat(rgba, upsample, axis=0), upsample, axis=1)
    return rgba


def yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) of a rotation by ``yaw`` about +z."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def compose(frame: Pose2D, x: float, y: float) -> tuple[float, float]:
    """Point (x, y) given in ``frame`` (the frame's pose in the fixed frame), in the fixed frame."""
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    return frame.x + c * x - s * y, frame.y + s * x + c * y


def transform_points(points: np.ndarray, frame: Pose2D) -> np.ndarray:
    """(N, 2) points given in ``frame``, in the fixed frame."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    rot = np.array([[c, -s], [s, c]])
    return pts @ rot.T + (frame.x, frame.y)


def grid_image_pose(costmap: Costmap2D, frame: Pose2D) -> tuple[float, float, float]:
    """Centre (x, y) and yaw, in the fixed frame, of the image of ``costmap``, whose frame has
    pose ``frame`` (a Nav2 costmap is axis-aligned in its own frame, origin at its corner)."""
    cx = costmap.origin_x + costmap.size_in_meters_x / 2
    cy = costmap.origin_y + costmap.size_in_meters_y / 2
    x, y = compose(frame, cx, cy)
    return x, y, frame.yaw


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
    trajectory: bool = True
    footprint: bool = True
    local_costmap: bool = True
    global_costmap: bool = False


class _CostmapImage:
    """One costmap drawn as an image on the floor, re-sent only when it changed."""

    def __init__(self, server: viser.ViserServer, name: str, z: float) -> None:
        self.server, self.name, self.z = server, name, z
        self.handle: viser.ImageHandle | None = None
        self._key: tuple | None = None
        self.sends = 0

    def update(self, costmap: Costmap2D, frame: Pose2D, visible: bool) -> None:
        if not visible:
            if self.handle is not None:
                self.handle.visible = False
            return
        data = costmap.data
        key = (data.shape, costmap.resolution, costmap.origin_x, costmap.origin_y,
               hash(data.tobytes()))
        x, y, yaw = grid_image_pose(costmap, frame)
        wxyz = yaw_wxyz(yaw)
        if key != self._key or self.handle is None:
            self._key = key
            factor = upsample_factor(costmap.size_x, costmap.size_y)
            image = costmap_rgba(data, factor)
            size = (costmap.size_in_meters_x, costmap.size_in_meters_y)
            if (self.handle is None or self.handle.image.shape != image.shape
                    or (self.handle.render_width, self.handle.render_height) != size):
                if self.handle is not None:
                    self.handle.remove()
                self.handle = self.server.scene.add_image(
                    self.name, image, render_width=size[0], render_height=size[1], format="png",
                    position=(x, y, self.z), wxyz=wxyz, cast_shadow=False, receive_shadow=False)
            else:
                self.handle.image = image
            self.sends += 1
        self.handle.position = (x, y, self.z)
        self.handle.wxyz = wxyz
        self.handle.visible = True

    def forget(self) -> None:
        """Re-send on the next update (after a session reset)."""
        self._key = None


class NavOverlays:
    """The navigation overlays of one page. Build and refresh in the sim-loop thread."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.show = OverlayVisibility()
        scene = server.scene
        scene.add_frame("/nav", show_axes=False)
        # Frames that follow TF, so what is drawn in odom or in the robot frame moves with one
        # small pose message (not a re-sent polyline) in step with the robot model.
        self.odom_frame = scene.add_frame("/nav/odom", show_axes=False)
        self.base_frame = scene.add_frame("/nav/base", show_axes=False)
        empty = np.zeros((1, 2, 3))
        self.plan = scene.add_line_segments("/nav/plan", empty, colors=PLAN_COLOR,
                                            thickness=4.0, thickness_units="screen", visible=False)
        self.trajectory = scene.add_line_segments("/nav/odom/local_trajectory", empty,
                                                  colors=TRAJECTORY_COLOR, thickness=5.0,
                                                  thickness_units="screen", visible=False)
        self.carrot = scene.add_icosphere("/nav/base/carrot", radius=0.05, color=CARROT_COLOR,
                                          visible=False)
        self.footprint = scene.add_line_segments("/nav/base/footprint", empty,
                                                 colors=FOOTPRINT_COLOR, thickness=3.0,
                                                 thickness_units="screen", visible=False)
        self.goal = scene.add_arrows("/nav/goal", pose_arrows([(0, 0, 0)], 0.05), colors=GOAL_COLOR,
                                     shaft_radius=0.03, head_radius=0.08, head_length=0.15,
                                     visible=False)
        self.waypoints = scene.add_arrows("/nav/waypoints", pose_arrows([(0, 0, 0)], 0.05),
                                          colors=WAYPOINT_COLOR, shaft_radius=0.025,
                                          head_radius=0.07, head_length=0.12, visible=False)
        self.preview = scene.add_arrows("/nav/preview", pose_arrows([(0, 0, 0)], 0.06),
                                        colors=PREVIEW_COLOR, shaft_radius=0.03,
                                        head_radius=0.08, head_length=0.15, visible=False)
        self.local_costmap = _CostmapImage(server, "/nav/odom/local_costmap", Z_LOCAL_COSTMAP)
        self.global_costmap = _CostmapImage(server, "/nav/global_costmap", Z_GLOBAL_COSTMAP)
        self._obstacles: list[viser.MeshHandle] = []
        self._obstacle_key: tuple = ()
        self._waypoint_labels: list[viser.LabelHandle] = []
        self._plan_msg: Path | None = None
        self._footprint: np.ndarray | None = None
        self._nav_id: int | None = None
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
        self._count += 1
        self._refresh_obstacles(session)
        nav = session.nav
        if nav is None:
            for handle in (self.plan, self.trajectory, self.carrot, self.footprint):
                handle.visible = False
            return
        if id(nav) != self._nav_id:  # a reset built a new stack
            self._nav_id = id(nav)
            self._plan_msg = None
            self._footprint = None
            self.local_costmap.forget()
            self.global_costmap.forget()
            self._count = 0
        odom, base = self._refresh_frames(session)
        self._refresh_plan(session)
        self._refresh_trajectory(session, odom, base)
        self._refresh_footprint(session, base)
        if self._count % COSTMAP_EVERY == 1:
            self._refresh_costmaps(session)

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
        if frame_id in ("", FIXED_FRAME):
            return Pose2D(0.0, 0.0, 0.0)
        try:
            t = session.tf.lookup_transform(FIXED_FRAME, frame_id, Time())
        except TransformException:
            return None
        return Pose2D.from_transform(t.transform)

    def _refresh_plan(self, session: Session) -> None:
        path = session.latest("/plan")
        if not self.show.plan or path is None or not path.poses:
            self.plan.visible = False
            return
        if path is not self._plan_msg:
            frame = self.frame_pose(session, path.header.frame_id)
            if frame is None:
                return
            self._plan_msg = path
            segments = polyline_segments(transform_points(path_points(path), frame), Z_PLAN)
            if len(segments) == 0:
                self.plan.visible = False
                return
            self.plan.points = segments
        self.plan.visible = True

    def _refresh_frames(self, session: Session) -> tuple[Pose2D | None, Pose2D | None]:
        """Move /nav/odom and /nav/base to TF map → odom and map → base_footprint."""
        costmap = session.nav.local_costmap
        poses = []
        for handle, frame_id in ((self.odom_frame, costmap.global_frame),
                                 (self.base_frame, costmap.robot_base_frame)):
            pose = self.frame_pose(session, frame_id)
            if pose is not None:
                handle.position = (pose.x, pose.y, 0.0)
                handle.wxyz = yaw_wxyz(pose.yaw)
            poses.append(pose)
        return poses[0], poses[1]

    def _refresh_trajectory(self, session: Session, odom: Pose2D | None,
                            base: Pose2D | None) -> None:
        server = session.nav.controller_server
        current = server.current
        if not self.show.trajectory or current is None or odom is None:
            self.trajectory.visible = self.carrot.visible = False
            return
        controller = (server.controllers.get(current.goal.controller_id)
                      or next(iter(server.controllers.values())))
        trajectory = np.array([(x, y) for x, y, _ in controller.local_trajectory]).reshape(-1, 2)
        segments = polyline_segments(trajectory, Z_TRAJECTORY)  # in odom, under /nav/odom
        if len(segments):
            self.trajectory.points = segments
        self.trajectory.visible = len(segments) > 0
        if controller.carrot is not None and base is not None:
            self.carrot.position = (*controller.carrot, Z_TRAJECTORY)  # robot frame
            self.carrot.visible = True
        else:
            self.carrot.visible = False

    def _refresh_footprint(self, session: Session, base: Pose2D | None) -> None:
        footprint = session.nav.local_costmap.footprint
        if not self.show.footprint or base is None:
            self.footprint.visible = False
            return
        if not np.array_equal(footprint, self._footprint):  # drawn in the robot frame
            self._footprint = np.array(footprint, dtype=float)
            self.footprint.points = polygon_segments(self._footprint, Z_FOOTPRINT)
        self.footprint.visible = True

    def _refresh_costmaps(self, session: Session) -> None:
        nav = session.nav
        # The local costmap lives in its global frame (odom): drawn under /nav/odom.
        self.local_costmap.update(nav.local_costmap.costmap, Pose2D(), self.show.local_costmap)
        frame = self.frame_pose(session, nav.global_costmap.global_frame)
        if frame is not None or not self.show.global_costmap:
            self.global_costmap.update(nav.global_costmap.costmap, frame or Pose2D(),
                                       self.show.global_costmap)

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
