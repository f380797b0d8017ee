"""The Map tab: the live occupancy grid on the floor, the SLAM pose graph, and the map files.

The page reads topics only, as RViz's Map and MarkerArray displays do: ``/map``
(nav_msgs/OccupancyGrid, slam_toolbox's growing grid in a ``localization: slam`` scenario,
map_server's otherwise), ``/slam_toolbox/graph_visualization`` (visualization_msgs/
MarkerArray, namespaces ``nodes``, ``edges``, ``loop_closures``) and ``/pose``
(PoseWithCovarianceStamped, drawn with its 2-σ ellipse). Besides ``/map`` the selector shows
the map AMCL uses (the last /map AMCL took in, else the scenario's map file) and the world's
ground truth (the world rasterised at the grid's resolution, as maps/make_lab_map.py does);
the difference overlay marks cells the shown map gets wrong against the ground truth
(red: occupied there but free in truth, blue: free there but occupied in truth) and the
panel gives the IoU of free and of occupied cells.

The grid is ONE picture (white free, black occupied, grey unknown), painted with the
difference overlay into the page's one floor plane (app.floor_composite: one texture for
the floor, the maps and the floor overlays, each cell a block of its pixels so cells stay
crisp); it is checked at most once a second (wall clock: this is the viewer, not the core)
and repainted only when its cells or geometry changed. A new loop-closure edge flashes the loop-closure
segments (yellow, thick) for ``FLASH_S`` seconds.

Files: Save map runs map_saver (``Session.save_map``) into a temporary directory this server
created and downloads, from that one click, ONE .zip holding the pair (``<name>.yaml``, whose
``image:`` names ``<name>.pgm``, and ``<name>.pgm``; unzipped side by side they load with
map_server as they are): a browser holds back a second download from one click, so the pair
travels as one file; Serialize pose graph downloads the .npz the same way, with
``Session.serialize_map``; Load pose graph writes the upload (bounded in size) under a name
of the server's own there and calls ``Session.deserialize_map``. "Switch to AMCL on this
map" saves the SLAM map there and restarts the workbench on the running scenario with
``localization: amcl`` on that file, AMCL starting at the scenario's start pose. No path
ever comes from the browser. Explore / Stop exploring call ``Session.explore`` /
``cancel_task``.
"""

from __future__ import annotations

import atexit
import dataclasses
import html
import io
import math
import shutil
import tempfile
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import viser

from core.geometry import Pose2D
from core.messages import MapMetaData, MarkerArray, OccupancyGrid
from core.session import Session

from app.localization_panel import ellipse_segments
from app.scene import grid_centre
from app.sim_loop import post_reporting


MAP_TOPIC = "/map"
GRAPH_TOPIC = "/slam_toolbox/graph_visualization"
FRONTIERS_TOPIC = "/explore/frontiers"  # explore_lite's markers (parameter visualize)
POSE_TOPIC = "/pose"
SOURCE_SLAM = "SLAM map (/map)"
SOURCE_AMCL = "AMCL's map"
SOURCE_TRUTH = "Ground truth"
SOURCES = (SOURCE_SLAM, SOURCE_AMCL, SOURCE_TRUTH)
CHECK_PERIOD_S = 1.0        # the grid is looked at no more than once a second
FLASH_S = 2.0               # a loop closure flashes this long
MAX_UPLOAD_BYTES = 1_000_000  # the message gate's upload limit
Z_GRAPH = 0.05
OCCUPIED_AT = 65            # map_saver's occupied_thresh 0.65
FREE_AT = 25                # map_saver's free_thresh 0.25 (0..25 free)
NODE_COLOR = (40, 110, 220)
EDGE_COLOR = (60, 150, 230)
LOOP_COLOR = (230, 60, 160)
FLASH_COLOR = (255, 215, 0)
POSE_COLOR = (230, 120, 0)
WRONG_OCCUPIED = (220, 30, 30, 210)   # occupied on the shown map, free in truth
WRONG_FREE = (30, 90, 230, 210)       # free on the shown map, occupied in truth

# RViz's map palette for the values map_server and slam_toolbox send: 0 white, 100 black,
# -1 grey (205, as map_saver writes unknown); in between a grey ramp.
_PALETTE = np.full((256, 3), 205, dtype=np.uint8)
_PALETTE[:101] = (254 - np.arange(101) * 254 // 100)[:, None]


# --- maths (no GUI) ----------------------------------------------------------------------------


def cells_of(grid: OccupancyGrid) -> np.ndarray:
    """A grid's values as (height, width) int16, row 0 at the origin."""
    info = grid.info
    data = np.asarray(grid.data, dtype=np.int16)
    if data.size != info.width * info.height or info.width <= 0 or info.height <= 0:
        raise ValueError(f"OccupancyGrid: {data.size} values for {info.width} × {info.height} cells")
    return data.reshape(info.height, info.width)


def map_rgb(cells: np.ndarray, upsample: int) -> np.ndarray:
    """The grid as RGB pixels, each cell an ``upsample`` × ``upsample`` block (crisp under
    linear filtering); row 0 at the origin, which viser's image plane puts at −y."""
    index = np.asarray(cells, dtype=np.int16).astype(np.uint8)  # -1 → 255
    rgb = _PALETTE[index]
    return np.repeat(np.repeat(rgb, upsample, axis=0), upsample, axis=1)


def resample(grid: OccupancyGrid, info: MapMetaData) -> np.ndarray:
    """``grid``'s values at the cell centres of the geometry ``info`` (nearest cell; -1
    outside ``grid``), so two maps of different extent compare cell by cell."""
    src = cells_of(grid)
    dst_origin = Pose2D.from_pose(info.origin)
    inv = Pose2D.from_pose(grid.info.origin).inverse()
    rows, cols = np.mgrid[0:info.height, 0:info.width]
    u, v = (cols + 0.5) * info.resolution, (rows + 0.5) * info.resolution
    c, s = math.cos(dst_origin.yaw), math.sin(dst_origin.yaw)
    wx, wy = dst_origin.x + c * u - s * v, dst_origin.y + s * u + c * v
    c, s = math.cos(inv.yaw), math.sin(inv.yaw)
    lx, ly = inv.x + c * wx - s * wy, inv.y + s * wx + c * wy
    sc = np.floor(lx / grid.info.resolution).astype(np.int64)
    sr = np.floor(ly / grid.info.resolution).astype(np.int64)
    inside = (sr >= 0) & (sr < src.shape[0]) & (sc >= 0) & (sc < src.shape[1])
    out = np.full((info.height, info.width), -1, dtype=np.int16)
    out[inside] = src[sr[inside], sc[inside]]
    return out


@dataclass
class MapComparison:
    """How a map agrees with the ground truth, over the cells both know."""

    iou_free: float
    iou_occupied: float
    wrong_occupied: int   # occupied on the map, free in truth
    wrong_free: int       # free on the map, occupied in truth


def compare(cells: np.ndarray, truth: np.ndarray) -> MapComparison:
    """IoU of free and of occupied cells over the cells the map knows (a map still growing
    is judged on what it has seen), and the two kinds of wrong cells."""
    known = cells >= 0
    free, occ = known & (cells <= FREE_AT), cells >= OCCUPIED_AT
    tfree = known & (truth >= 0) & (truth <= FREE_AT)
    tocc = known & (truth >= OCCUPIED_AT)

    def iou(a: np.ndarray, b: np.ndarray) -> float:
        union = np.count_nonzero(a | b)
        return float(np.count_nonzero(a & b) / union) if union else 1.0

    return MapComparison(iou(free, tfree), iou(occ, tocc), int(np.count_nonzero(occ & tfree)),
                         int(np.count_nonzero(free & tocc)))


def difference_rgba(cells: np.ndarray, truth: np.ndarray, upsample: int) -> np.ndarray:
    """RGBA pixels marking the map's wrong cells against ``truth`` (same geometry);
    transparent elsewhere."""
    free, occ = (cells >= 0) & (cells <= FREE_AT), cells >= OCCUPIED_AT
    tfree, tocc = (truth >= 0) & (truth <= FREE_AT), truth >= OCCUPIED_AT
    out = np.zeros(cells.shape + (4,), dtype=np.uint8)
    out[occ & tfree] = WRONG_OCCUPIED
    out[free & tocc] = WRONG_FREE
    return np.repeat(np.repeat(out, upsample, axis=0), upsample, axis=1)


@dataclass
class PoseGraphView:
    """The pose graph of one MarkerArray: node positions (N, 3), odometry-edge and
    loop-closure segments (M, 2, 3)."""

    nodes: np.ndarray
    edges: np.ndarray
    loops: np.ndarray


def pose_graph(msg: MarkerArray | None, z: float = Z_GRAPH) -> PoseGraphView:
    """Read slam_toolbox's graph markers: namespace ``nodes`` (a SPHERE per node, or one
    list marker with points), ``edges`` and ``loop_closures`` (LINE_LIST: point pairs).
    A DELETEALL marker clears what came before it in the array."""
    nodes: list[tuple[float, float]] = []
    lines: dict[str, list[tuple[float, float]]] = {"edges": [], "loop_closures": []}
    for m in (msg.markers if msg is not None else []):
        if m.action == 3:  # DELETEALL
            nodes.clear()
            for v in lines.values():
                v.clear()
            continue
        if m.action == 2:  # DELETE
            continue
        pts = [(p.x, p.y) for p in m.points] or [(m.pose.position.x, m.pose.position.y)]
        if m.ns == "nodes":
            nodes.extend(pts)
        elif m.ns in lines:
            lines[m.ns].extend(pts[: len(pts) - len(pts) % 2])

    def segments(pts: list[tuple[float, float]]) -> np.ndarray:
        if not pts:
            return np.zeros((0, 2, 3), dtype=np.float32)
        a = np.asarray(pts, dtype=np.float32).reshape(-1, 2, 2)
        return np.concatenate([a, np.full(a.shape[:2] + (1,), z, dtype=np.float32)], axis=2)

    node_arr = (np.column_stack([np.asarray(nodes, dtype=np.float32).reshape(-1, 2),
                                 np.full(len(nodes), z, dtype=np.float32)])
                if nodes else np.zeros((0, 3), dtype=np.float32))
    return PoseGraphView(node_arr, segments(lines["edges"]), segments(lines["loop_closures"]))


def grid_key(grid: OccupancyGrid, cells: np.ndarray) -> tuple:
    info = grid.info
    return (info.width, info.height, info.resolution, info.origin.position.x,
            info.origin.position.y, info.origin.orientation.z, info.origin.orientation.w,
            hash(cells.tobytes()))


class MapFiles:
    """The one temporary directory this server writes maps and pose graphs into (removed
    when the process ends). Names are the server's own: ``<stem>_<n>``."""

    _lock = threading.Lock()
    _dir: Path | None = None
    _count = 0

    @classmethod
    def fresh(cls, stem: str) -> Path:
        with cls._lock:
            if cls._dir is None:
                cls._dir = Path(tempfile.mkdtemp(prefix="navlab_maps_"))
                atexit.register(shutil.rmtree, cls._dir, True)
            cls._count += 1
            return cls._dir / f"{stem}_{cls._count}"


# --- the panel ---------------------------------------------------------------------------------


class MapPanel:
    """The Map tab's widgets and floor drawings. Build it inside a tab holding the loop lock;
    ``refresh`` runs in the loop thread (holding it) from the workbench's refresh.

    ``switch_to(label, build)`` restarts the workbench on the Session ``build()`` makes
    (Workbench.switch_to)."""

    def __init__(self, gui: viser.GuiApi, server: viser.ViserServer, loop: Any, scene: Any,
                 switch_to: Callable[[str, Callable[[], Session]], None]) -> None:
        self.server, self.loop, self.scene, self.switch_to = server, loop, scene, switch_to
        session = loop.session
        slam = getattr(session, "slam", None) is not None
        self.source = gui.add_dropdown("Map", SOURCES, initial_value=SOURCE_SLAM,
                                       hint="/map: slam_toolbox's grid while mapping, "
                                            "map_server's otherwise")
        self.show = gui.add_checkbox("Show map", True, hint="the selected map on the floor")
        self.diff = gui.add_checkbox("Difference to ground truth", False,
                                     hint="red: occupied but free in truth; blue: free but occupied")
        self.graph = gui.add_checkbox("Pose graph", True, hint="/slam_toolbox/graph_visualization")
        explorer = getattr(session, "explorer", None)
        self.frontiers = gui.add_checkbox(
            "Frontiers", bool(explorer is not None and explorer.params.visualize),
            disabled=explorer is None,
            hint="/explore/frontiers: sets the explore node's visualize parameter")
        self.info = gui.add_html("")
        self.save = gui.add_button("Save map", icon=viser.Icon.DOWNLOAD,
                                   hint="map_saver: YAML + PGM of /map, downloaded as one .zip")
        self.serialize = gui.add_button("Serialize pose graph", icon=viser.Icon.DOWNLOAD,
                                        disabled=not slam)
        self.load = gui.add_upload_button("Load pose graph", icon=viser.Icon.UPLOAD,
                                          disabled=not slam)
        self.to_amcl = gui.add_button("Switch to AMCL on this map", icon=viser.Icon.SWITCH_HORIZONTAL,
                                      hint="save /map, then restart with localization: amcl on it")
        self.explore = gui.add_button("Explore", icon=viser.Icon.MAP_SEARCH,
                                      disabled=getattr(session, "explorer", None) is None)
        self.stop = gui.add_button("Stop exploring", icon=viser.Icon.PLAYER_STOP)
        self.status = gui.add_html("")
        for widget in (self.source, self.show, self.diff, self.graph):
            widget.on_update(lambda _: self._force())
        self.frontiers.on_update(self._on_frontiers)
        self.save.on_click(self._on_save)
        self.serialize.on_click(self._on_serialize)
        self.load.on_upload(self._on_load)
        self.to_amcl.on_click(self._on_to_amcl)
        self.explore.on_click(lambda _: self._post(self._start_exploring))
        self.stop.on_click(lambda _: self._post(self._stop_exploring))
        # the pictures last painted into the page's floor composite (None: not drawn)
        self._image: np.ndarray | None = None
        self._diff_image: np.ndarray | None = None
        self._key: tuple | None = None
        self._checked_at = -math.inf
        self._truth: tuple[float, OccupancyGrid] | None = None
        self._graph_msg: Any = None
        self._loop_count = 0
        self._flash_until = 0.0
        self.flashes = 0               # loop closures seen (tests read it)
        self.updates = 0               # images sent (tests read it)
        self.last_error = ""
        self.last_saved: list[Path] = []
        self._nodes = server.scene.add_point_cloud(
            "/map_panel/graph/nodes", np.zeros((1, 3), dtype=np.float32),
            np.array([NODE_COLOR], dtype=np.uint8), point_size=0.08, point_shape="circle",
            precision="float32", visible=False)
        self._node_count = 0
        self._edges = self._lines("/map_panel/graph/edges", EDGE_COLOR, 0.015)
        self._loops = self._lines("/map_panel/graph/loops", LOOP_COLOR, 0.03)
        self._loops_flash = self._lines("/map_panel/graph/loops_flash", FLASH_COLOR, 0.07)
        self._edge_count = 0
        self._pose = self._lines("/map_panel/pose_ellipse", POSE_COLOR, 0.02)
        self._frontier_cloud = server.scene.add_point_cloud(
            "/map_panel/frontiers", np.zeros((1, 3), dtype=np.float32),
            np.array([EDGE_COLOR], dtype=np.uint8), point_size=0.06, point_shape="square",
            precision="float32", visible=False)
        self._frontier_msg: Any = None
        self._flash_label = server.scene.add_label("/map_panel/loop_closed", "loop closed",
                                                   position=(0.0, 0.0, 0.6), visible=False)

    def _lines(self, name: str, color: tuple[int, int, int], thickness: float):
        return self.server.scene.add_line_segments(
            name, np.zeros((1, 2, 3), dtype=np.float32), color, thickness=thickness, visible=False)

    # --- refresh (loop thread, loop lock held) -------------------------------------------------
    def _force(self) -> None:
        self._checked_at = -math.inf
        self._key = None

    def refresh(self, session: Session) -> None:
        now = time.monotonic()
        self._refresh_graph(session, now)
        if now - self._checked_at < CHECK_PERIOD_S:
            return
        self._checked_at = now
        self._refresh_map(session)
        self._refresh_pose(session)
        self._refresh_frontiers(session)
        self._refresh_status(session)

    def _selected(self, session: Session) -> OccupancyGrid | None:
        source = self.source.value
        if source == SOURCE_SLAM:
            return session.latest(MAP_TOPIC)
        if source == SOURCE_AMCL:
            amcl = getattr(session, "amcl", None)
            if amcl is not None and session.latest(MAP_TOPIC) is not None and amcl.map is not None:
                return session.latest(MAP_TOPIC)  # AMCL takes every /map (first_map_only aside)
            return session.map
        return self.truth(session)

    def truth(self, session: Session) -> OccupancyGrid:
        """The world rasterised (cached) at the resolution of /map (0.05 m without one)."""
        grid = session.latest(MAP_TOPIC)
        res = grid.info.resolution if grid is not None and grid.info.resolution > 0 else 0.05
        if self._truth is None or self._truth[0] != res:
            self._truth = (res, session.world.to_occupancy_grid(resolution=res))
        return self._truth[1]

    def _refresh_map(self, session: Session) -> None:
        if not self.show.value:
            self._hide()
            self.scene.set_show_map(True)
            return
        grid = self._selected(session)
        if grid is None:
            self._hide()
            return
        try:
            cells = cells_of(grid)
        except ValueError as exc:
            self.last_error = str(exc)
            return
        key = grid_key(grid, cells) + (self.diff.value,)
        self.scene.set_show_map(False)  # one grid on the floor: this one
        if key == self._key:
            return
        self._key = key
        info = grid.info
        centre = grid_centre(info)
        # Both pictures go into the page's one floor plane (app.floor_composite), one pixel
        # a cell: the composite resamples them onto its finer pixels, so cells stay crisp.
        pose = ((centre.x, centre.y), centre.yaw, info.width * info.resolution,
                info.height * info.resolution)
        floor = self.scene.floor
        self._image = map_rgb(cells, 1)
        floor.set_layer("map_panel", self._image, *pose)
        self.updates += 1
        truth = resample(self.truth(session), info)
        self.comparison = compare(cells, truth)
        self._diff_image = None
        if self.diff.value and self.source.value != SOURCE_TRUTH:
            self._diff_image = difference_rgba(cells, truth, 1)
            floor.set_layer("difference", self._diff_image, *pose)
        else:
            floor.remove_layer("difference")

    def _hide(self) -> None:
        self.scene.floor.remove_layer("map_panel")
        self.scene.floor.remove_layer("difference")
        self._image = self._diff_image = None
        self._key = None

    def _refresh_graph(self, session: Session, now: float) -> None:
        msg = session.latest(GRAPH_TOPIC)
        visible = self.graph.value and msg is not None
        if msg is not self._graph_msg:
            self._graph_msg = msg
            view = pose_graph(msg)
            if len(view.loops) > self._loop_count and msg is not None:
                self._flash_until = now + FLASH_S
                self.flashes += 1
                if len(view.loops):
                    mid = view.loops[-1].mean(axis=0)
                    self._flash_label.position = (float(mid[0]), float(mid[1]), 0.6)
            self._loop_count = len(view.loops)
            self._node_count, self._edge_count = len(view.nodes), len(view.edges)
            if len(view.nodes):
                with self.server.atomic():
                    self._nodes.points = view.nodes
                    self._nodes.colors = np.tile(np.array(NODE_COLOR, dtype=np.uint8),
                                                 (len(view.nodes), 1))
            self._set_lines(self._edges, view.edges)
            self._set_lines(self._loops, view.loops)
            self._set_lines(self._loops_flash, view.loops)
        flashing = now < self._flash_until
        self._show(self._nodes, visible and self._node_count > 0)
        self._show(self._edges, visible and self._edge_count > 0)
        self._show(self._loops, visible and self._loop_count > 0 and not flashing)
        self._show(self._loops_flash, visible and self._loop_count > 0 and flashing)
        self._show(self._flash_label, visible and flashing)

    @staticmethod
    def _show(handle, visible: bool) -> None:
        if handle.visible != visible:
            handle.visible = visible

    @staticmethod
    def _set_lines(handle, segments: np.ndarray) -> None:
        handle.points = segments if len(segments) else np.zeros((1, 2, 3), dtype=np.float32)

    def _refresh_frontiers(self, session: Session) -> None:
        msg = session.latest(FRONTIERS_TOPIC)
        if msg is not self._frontier_msg:
            self._frontier_msg = msg
            pts, colors = frontier_points(msg)
            if len(pts):
                with self.server.atomic():
                    self._frontier_cloud.points = pts
                    self._frontier_cloud.colors = colors
            self._frontier_count = len(pts)
        self._show(self._frontier_cloud, bool(self.frontiers.value and msg is not None
                                              and getattr(self, "_frontier_count", 0)))

    def _on_frontiers(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return  # set by the server
        value = bool(self.frontiers.value)
        self._post(lambda s: _set_visualize(s, value))

    def _refresh_pose(self, session: Session) -> None:
        msg = session.latest(POSE_TOPIC)
        if msg is None or getattr(session, "slam", None) is None:
            self._pose.visible = False
            return
        cov = np.array(msg.pose.covariance, dtype=float).reshape(6, 6)[:2, :2]
        if not np.all(np.isfinite(cov)):
            self._pose.visible = False
            return
        p = msg.pose.pose.position
        self._pose.points = ellipse_segments(p.x, p.y, cov, 2.0, Z_GRAPH)
        self._pose.visible = True

    def _refresh_status(self, session: Session) -> None:
        grid = session.latest(MAP_TOPIC)
        lines = []
        if grid is None:
            lines.append("no map on /map yet")
        else:
            i = grid.info
            lines.append(f"/map: {i.width} × {i.height} cells at {i.resolution:g} m, "
                         f"stamp {grid.header.stamp.sec}.{grid.header.stamp.nanosec // 10_000_000:02d} s")
        comparison = getattr(self, "comparison", None)
        if comparison is not None and self._image is not None and self.source.value != SOURCE_TRUTH:
            lines.append(f"against ground truth, where the map knows: IoU free {comparison.iou_free:.3f}, "
                         f"occupied {comparison.iou_occupied:.3f}; wrong cells "
                         f"{comparison.wrong_occupied} occupied, {comparison.wrong_free} free")
        lines.append(f"pose graph: {self._node_count} nodes, {self._loop_count} loop "
                     f"closure{'s' if self._loop_count != 1 else ''}")
        task = getattr(session, "current_task", None)
        if task is not None and task.action == "explore":
            fb = task.feedback
            state = "exploring" if task.is_active else (
                (task.result.error_msg if task.result is not None else "")
                or ("stopped" if task.status == 5 else str(task.status)))  # 5: CANCELED
            if fb is not None:
                lines.append(f"{html.escape(state)}: {fb.frontiers} frontiers, {fb.goals_sent} goals "
                             f"sent, {fb.goals_reached} reached, {len(fb.blacklist)} blacklisted")
        content = "<small>" + "<br>".join(lines) + "</small>"
        if self.info.content != content:
            self.info.content = content
        message = (f'<span style="color:#c0392b">{html.escape(self.last_error)}</span>'
                   if self.last_error else "")
        if self.status.content != message:
            self.status.content = message

    # --- commands --------------------------------------------------------------------------------
    def _post(self, command: Callable[[Session], Any]) -> None:
        """Run ``command(session)`` between two steps; an error shows in the tab."""
        post_reporting(self.loop.session, command, self._report, "map panel")

    def _report(self, error: str) -> None:
        self.last_error = error
        self._checked_at = -math.inf

    def _start_exploring(self, session: Session) -> None:
        session.explore()

    def _stop_exploring(self, session: Session) -> None:
        task = session.current_task
        if task is not None and task.action == "explore":
            session.cancel_task()

    def save_files(self, session: Session) -> list[Path]:
        """map_saver into the server's temporary directory: [yaml, image]."""
        saved = session.save_map(MapFiles.fresh("navlab_map"))
        files = [Path(saved.yaml_path), Path(saved.image_path)]
        self.last_saved = files
        return files

    def _on_save(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        try:
            with self.loop.lock:
                files = self.save_files(self.loop.session)
        except Exception as exc:  # noqa: BLE001 - shown to the user
            self._error(exc)
            return
        # Browsers hold back a second download from one click (Chromium asks first), so the
        # pair goes as one archive.
        archive = files[0].with_suffix(".zip")
        event.client.send_file_download(archive.name, map_archive(files), save_immediately=True)
        self.last_error = ""

    def _on_serialize(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        try:
            with self.loop.lock:
                path = Path(self.loop.session.serialize_map(MapFiles.fresh("navlab_pose_graph")))
        except Exception as exc:  # noqa: BLE001
            self._error(exc)
            return
        event.client.send_file_download(path.name, path.read_bytes(), save_immediately=True)
        self.last_error = ""

    def _on_load(self, _event: viser.GuiEvent) -> None:
        uploaded = self.load.value
        if len(uploaded.content) > MAX_UPLOAD_BYTES:
            self.last_error = (f"refused: the pose graph is {len(uploaded.content)} bytes; the "
                               f"limit is {MAX_UPLOAD_BYTES}")
            self._checked_at = -math.inf
            return
        suffix = ".npz" if uploaded.name.lower().endswith(".npz") else ""
        path = MapFiles.fresh("uploaded_pose_graph").with_suffix(suffix or ".npz")
        path.write_bytes(uploaded.content)
        self._post(lambda s: s.deserialize_map(path))

    def _on_to_amcl(self, event: viser.GuiEvent) -> None:
        try:
            with self.loop.lock:
                session = self.loop.session
                yaml_path = self.save_files(session)[0]
                scenario = amcl_scenario(session, yaml_path)
        except Exception as exc:  # noqa: BLE001
            self._error(exc)
            return
        self.switch_to(f"AMCL on {yaml_path.name}", lambda: Session(scenario))

    def _error(self, exc: Exception) -> None:
        self.last_error = f"{type(exc).__name__}: {exc}"
        self._checked_at = -math.inf


def map_archive(files: list[Path]) -> bytes:
    """A .zip of map_saver's files (the YAML, then its image) under their own base names, so
    the YAML's relative ``image:`` finds the image once unzipped."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for path in files:
            archive.writestr(path.name, path.read_bytes())
    return buffer.getvalue()


def _set_visualize(session: Session, value: bool) -> None:
    result = session.set_parameters("/explore", {"visualize": value})[0]
    if not result.successful:
        raise ValueError(f"/explore visualize: {result.reason}")


def frontier_points(msg: MarkerArray | None, z: float = Z_GRAPH) -> tuple[np.ndarray, np.ndarray]:
    """explore_lite's frontier markers as points (N, 3) and their colours (N, 3) uint8."""
    pts: list[tuple[float, float, float]] = []
    colors: list[tuple[int, int, int]] = []
    for m in (msg.markers if msg is not None else []):
        if m.action != 0 or not m.points:
            continue
        c = m.color
        rgb = tuple(int(round(255 * min(1.0, max(0.0, v)))) for v in (c.r, c.g, c.b))
        for p in m.points:
            pts.append((p.x, p.y, z))
            colors.append(rgb)
    return (np.asarray(pts, dtype=np.float32).reshape(-1, 3),
            np.asarray(colors, dtype=np.uint8).reshape(-1, 3))


def amcl_scenario(session: Session, map_yaml: Path):
    """The running scenario with ``localization: amcl`` on ``map_yaml``, AMCL starting at the
    scenario's start pose (the world's when it gives none); the rest unchanged."""
    scenario = session.scenario
    sp = session.world.start_pose
    x, y, yaw = scenario.start if scenario.start is not None else (sp.x, sp.y, sp.yaw)
    parameters = {node: dict(values) for node, values in scenario.parameters.items()}
    amcl = parameters.setdefault("amcl", {})
    amcl["set_initial_pose"] = True
    amcl["initial_pose"] = {"x": x, "y": y, "yaw": yaw}
    return dataclasses.replace(scenario, localization="amcl", map=Path(map_yaml),
                               parameters=parameters, source=None, lines={}, warnings=[],
                               name=f"{getattr(scenario, 'name', 'scenario')} (AMCL on the SLAM map)")
