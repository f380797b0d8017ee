"""The 3D scene: floor, the lab, the occupancy map, the robot, the scan, TF axes and people.

As RViz does, the scene reads topics and TF only: ``/map`` (nav_msgs/OccupancyGrid),
``/joint_states``, ``/scan`` (through laser_geometry's projection, placed with TF at the
scan's stamp), ``/people_markers`` (visualization_msgs/MarkerArray) and the TF buffer.
Static things (walls, furniture, the robot's meshes) are sent once; the static world goes as
ONE unlit mesh whose face colours hold the plain lights' shading, baked on the server
(app.baked_lighting, app.lab_mesh), which software WebGL (SwiftShader, what many laptops and
every CI browser have) draws far more cheaply than lit meshes; the lighting is plain lights
without shadows or an environment map unless ``set_fancy_lighting`` turns them on (then the
lab is drawn lit, one mesh per colour). Everything flat on
the floor -- the floor's grid, the occupancy map, and the panels' floor overlays (the Map
tab's grid and difference, the global costmap, AMCL's likelihood field) -- is ONE picture on
ONE quad (``self.floor``, app.floor_composite), re-sent at most twice a second when a
layer changed, as an opaque unlit GLB quad with a cheaper texture filter than viser's image
plane (app.floor_glb) while its colours allow, else as that image plane. The robot's frames
share one label and one set of axes (the TF tab can show every frame). Each refresh only moves nodes that moved and replaces the scan points; the
occupancy image is re-encoded only when ``/map`` changes, people only when a new marker array
arrives. All refresh methods run in the sim-loop thread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser
from viser.extras import ViserUrdf

from core.geometry import Pose2D
from core.laser_geometry import project_laser
from core.messages import MapMetaData, Marker, MarkerArray, OccupancyGrid, Time, TransformStamped
from core.session import Session
from core.sim.world import World
from core.tf import TransformException
from core.tf.transforms import transform_to_matrix

from app.baked_lighting import HemisphereLight, shade
from app.camera_view import start_view
from app.floor_composite import FloorComposite
from app.lab_mesh import baked_box_mesh, box_faces, unlit_glb

FIXED_FRAME = "map"
SCAN_COLOR = (40, 210, 60)
PEOPLE_TOPIC = "/people_markers"
MAP_UPSAMPLE = 4      # cells are drawn crisp: the texture is filtered linearly (viser.md §0)
FLOOR_COMPOSITE_PX_PER_M = 80  # the floor composite: 4 pixels a 0.05 m map cell
TF_AXES = (0.22, 0.008)           # length, radius
TF_AXES_HIGHLIGHT = (0.45, 0.02)
HIGHLIGHT_COLOR = (255, 200, 0)
NORMAL_ORIGIN_COLOR = (236, 236, 0)
HEADING_COLOR = (255, 255, 255)
HEADING_Z = 0.245     # m above base_link: just over the top plate (0.234 m)
MOVE_EPS = 1e-4       # m / quaternion units: a node closer than this to where it is stays put
SKY_LIGHT = HemisphereLight(sky=(255, 255, 255), ground=(120, 120, 110), intensity=1.6)
BAKED_LAB = "/lab/baked"  # the lab with its lighting baked (plain lights); /lab/<kinds>_<k> lit


def heading_arrow() -> tuple[np.ndarray, np.ndarray]:
    """A flat arrow (a thin prism) pointing along +x, centred on the robot's rotation axis."""
    outline = [(0.2, 0.0), (0.02, 0.13), (0.02, 0.05), (-0.16, 0.05), (-0.16, -0.05),
               (0.02, -0.05), (0.02, -0.13)]
    n = len(outline)
    vertices = np.array([(x, y, z) for z in (0.0, 0.012) for x, y in outline], np.float32)
    fan = [(0, 1, 2), (0, 2, 5), (0, 5, 6), (2, 3, 4), (2, 4, 5)]
    faces = [f for a, b, c in fan for f in ((a, c, b), (a + n, b + n, c + n))]
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, j + n), (i, j + n, i + n)]
    return vertices, np.array(faces, np.uint32)


def robot_frames(session: Session) -> set[str]:
    """The frames fixed to the robot: its root frame and everything below it in TF."""
    root = session.robot_description.root_frame
    frames = session.tf.frames()
    out = set()
    for frame_id in session.tf.all_frame_names():
        chain, f = set(), frame_id
        while f and f not in chain:
            chain.add(f)
            if f == root:
                out.add(frame_id)
                break
            info = frames.get(f)
            f = info.parent if info is not None else ""
    return out


def yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) of a rotation by ``yaw`` about +z."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def transform_wxyz_xyz(t: TransformStamped) -> tuple[tuple, tuple]:
    q, p = t.transform.rotation, t.transform.translation
    return (q.w, q.x, q.y, q.z), (p.x, p.y, p.z)


def node_name(frame_id: str) -> str:
    """A TF frame id as one scene-tree path element."""
    return frame_id.replace("/", "_") or "_"


def grid_centre(info: MapMetaData) -> Pose2D:
    """Where the centre of a grid is, with the grid's yaw, in the grid's own frame: the
    image of a grid is placed there (the origin is the corner of cell (0, 0))."""
    origin = Pose2D.from_pose(info.origin)
    half = Pose2D(info.width * info.resolution / 2, info.height * info.resolution / 2)
    return origin.compose(half)


def frame_pose(session: Session, frame_id: str) -> Pose2D | None:
    """Where ``frame_id`` is in the fixed frame (latest TF), or None while TF cannot say."""
    if frame_id in ("", FIXED_FRAME):
        return Pose2D()
    try:
        t = session.tf.lookup_transform(FIXED_FRAME, frame_id, Time())
    except TransformException:
        return None
    return Pose2D.from_transform(t.transform)


def marker_rgb(marker: Marker) -> tuple[int, int, int]:
    """A marker's std_msgs/ColorRGBA (0..1) as 8-bit RGB."""
    c = marker.color
    return tuple(int(round(255 * min(1.0, max(0.0, v)))) for v in (c.r, c.g, c.b))


def occupancy_rgb(grid: OccupancyGrid, upsample: int = MAP_UPSAMPLE) -> np.ndarray:
    """The grid as an RViz-"map"-like image: free white, occupied black, unknown grey.

    Row 0 is the row at the map origin; viser's image plane puts row 0 at −y, which is the
    OccupancyGrid layout, so no flip is needed."""
    w, h = grid.info.width, grid.info.height
    cells = np.asarray(grid.data, dtype=np.int16).reshape(h, w)
    grey = np.where(cells < 0, 205, 254 - np.clip(cells, 0, 100) * 254 // 100).astype(np.uint8)
    grey = np.repeat(np.repeat(grey, upsample, axis=0), upsample, axis=1)
    return np.repeat(grey[:, :, None], 3, axis=2)


FLOOR_COLOR = (238, 238, 233)
FLOOR_CELL = (0.5, (215, 215, 210), 1)      # m between lines, colour, line width in pixels
FLOOR_SECTION = (1.0, (185, 185, 180), 2)
FLOOR_PX_PER_M = 40


def floor_grid_rgb(size: float, px_per_m: int = FLOOR_PX_PER_M) -> np.ndarray:
    """A ``size`` × ``size`` m floor as an RGB image: 0.5 m cell lines and darker 1 m
    section lines on a light ground, on multiples of their spacing from the image's centre
    (where the floor's centre is). A line ``w`` pixels wide covers the pixels whose left
    edge lies within ``[-w/2, w/2)`` pixels of it, so it is ``w`` pixels wide wherever it
    falls."""
    n = max(2, int(round(size * px_per_m)))
    image = np.empty((n, n, 3), np.uint8)
    image[:] = FLOOR_COLOR
    edge = np.arange(n) / px_per_m - size / 2   # m from the centre, each pixel's left edge
    for step, colour, width in (FLOOR_CELL, FLOOR_SECTION):
        signed = (edge - step * np.round(edge / step)) * px_per_m  # pixels from the line
        on = (signed >= -width / 2 - 1e-6) & (signed < width / 2 - 1e-6)
        image[on, :] = colour
        image[:, on] = colour
    return image


LABEL_CROWD_RADIUS = 0.35  # m: frames closer than this (in x, y) share a label column
LABEL_STEP = 0.12  # m between stacked labels
LABEL_ANCHORS = ("bottom-left", "top-left", "bottom-right", "top-right")  # k-th label's corner


@dataclass
class _TfNode:
    frame: viser.FrameHandle
    label: viser.LabelHandle
    highlighted: bool = False
    key: tuple | None = None  # the pose last sent


class SceneView:
    """Builds the static scene and keeps the moving parts in step with the session."""

    def __init__(self, server: viser.ViserServer, session: Session) -> None:
        self.server = server
        self.show_tf = True
        self.show_map = True
        self.label_all_frames = False  # False: the robot's frames share one label
        self.highlighted: set[str] = set()
        self._map_key: tuple | None = None
        self._map_msg: OccupancyGrid | None = None
        self._wheel_cfg: np.ndarray | None = None
        self._tf_nodes: dict[str, _TfNode] = {}
        self._people: dict[tuple[str, int], tuple[viser.CylinderHandle, tuple]] = {}
        self._people_msg: MarkerArray | None = None
        self._topics: object | None = None  # the session's TopicBus: a new one means a reset
        self.robot_pose_source = "tf"
        self._build_static(session)

    # --- static content -------------------------------------------------------------------

    def _build_static(self, session: Session) -> None:
        scene, world = self.server.scene, session.world
        x0, y0, x1, y1 = world.bounds
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        size = max(x1 - x0, y1 - y0) + 4.0
        self._add_floor((cx, cy), size)
        self._add_world(world, start_view(session.ground_truth_pose())[0])
        self.set_fancy_lighting(False)
        self.robot_frame = scene.add_frame("/robot", show_axes=False)
        self.urdf = ViserUrdf(self.server, session.robot_description.path, root_node_name="/robot")
        vertices, faces = heading_arrow()
        self.heading = scene.add_mesh_simple("/robot/heading", vertices, faces,
                                             color=HEADING_COLOR, flat_shading=True,
                                             position=(0.0, 0.0, HEADING_Z), cast_shadow=False)
        self._robot_key: tuple | None = None
        self._robot_root = session.robot_description.root_frame
        self._joint_index = {n: i for i, n in enumerate(self.urdf.get_actuated_joint_names())}
        self.scan = scene.add_point_cloud("/scan", np.zeros((0, 3), np.float32),
                                          colors=SCAN_COLOR, point_size=0.05,
                                          point_shape="circle", precision="float32")
        scene.add_frame("/tf_frames", show_axes=False)
        scene.add_frame("/tf_labels", show_axes=False)
        self.robot_pose = session.ground_truth_pose()  # as drawn (app.camera_view follows it)

    def _add_floor(self, centre: tuple[float, float], size: float) -> None:
        """The floor with 0.5 m cells and 1 m sections: the bottom layer of the page's one
        floor plane (app.floor_composite), which the occupancy map and the panels' floor
        overlays are painted into. One unlit texture instead of a lit plane and two sets of
        screen-space lines, which in headless Chromium's SwiftShader cost a rendered frame
        15-35 % of its time (A/B in one session, on a loaded 2-core machine); sent as an
        opaque GLB quad sampled LINEAR_MIPMAP_NEAREST rather than viser's transparent,
        trilinear image plane while its colours allow (``bench/page.py --floor-ab``: 12-44 ms
        a frame less)."""
        self.floor = FloorComposite(self.server, centre, size, FLOOR_COMPOSITE_PX_PER_M)
        picture = floor_grid_rgb(size)
        scale = max(1, int(round(self.floor.px_per_m / FLOOR_PX_PER_M)))
        if scale > 1:  # the same lines, each pixel a block (the composite's resolution)
            picture = np.repeat(np.repeat(picture, scale, axis=0), scale, axis=1)
        self.floor.set_layer("floor", picture, centre, 0.0, size, size)
        self.floor.flush(force=True)

    def _add_world(self, world: World, camera: tuple[float, float, float]) -> None:
        """The walls, doors and furniture as :data:`BAKED_LAB`: one unlit mesh whose face
        colours are what lit meshes show under the plain lights (app.baked_lighting, the
        view-dependent terms for the start camera at ``camera``), which software WebGL draws
        at a fraction of a lit mesh's cost. The lit meshes (one a colour, named after the
        kinds in it) are sent when first needed: with fancy lighting (shadows and the
        environment map, which no face colour can hold)."""
        scene = self.server.scene
        scene.add_frame("/lab", show_axes=False)
        self._world = world
        self._lit_lab: list = []
        self.world_meshes: dict[str, int] = {}  # node name → boxes in it (for tests)
        self.baked_lab = None  # a world without boxes (a map only) has no lab to draw
        if world.visual_boxes():
            eye = np.asarray(camera, dtype=float)
            positions, colours, triangles = baked_box_mesh(
                world.visual_boxes(),
                lambda rgb, normals, centres: shade(rgb, normals, eye - centres,
                                                    hemisphere=SKY_LIGHT))
            self.baked_lab = scene.add_glb(
                BAKED_LAB, unlit_glb(positions, colours, triangles), cast_shadow=False,
                receive_shadow=False)

    def _add_lit_lab(self) -> None:
        """The lab lit: one mesh per colour (flat-shaded MeshStandardMaterial, shadows)."""
        by_colour: dict[tuple, list] = {}
        for box in self._world.visual_boxes():
            by_colour.setdefault(tuple(box.color), []).append(box)
        for k, (colour, group) in enumerate(by_colour.items()):
            kinds = "_".join(sorted({b.kind for b in group}))
            name = f"/lab/{kinds}_{k}"
            vertices, _, _, faces = box_faces(group)  # four corners a face: flat-shaded anyway
            self._lit_lab.append(self.server.scene.add_mesh_simple(
                name, vertices, faces, color=colour, flat_shading=True, cast_shadow=True,
                receive_shadow=True))
            self.world_meshes[name] = len(group)

    def set_fancy_lighting(self, on: bool) -> None:
        """Shadows and the environment map (costly in software WebGL) or plain lights:
        viser's two default directional lights (from above and below) and one hemisphere
        light for fill where the environment map would give it. Each light is paid for at
        every lit pixel of every frame, so there are no more than these. With plain lights
        the lab is drawn unlit, its lighting baked (:data:`BAKED_LAB`); with fancy ones, lit
        (an environment map and shadows cannot be baked into face colours)."""
        scene = self.server.scene
        self.fancy_lighting = on
        scene.configure_environment_map("warehouse" if on else None)
        scene.configure_default_lights(True, cast_shadow=on)
        if not on and not hasattr(self, "_plain_lights"):
            self._plain_lights = (
                scene.add_light_hemisphere("/lights/sky", sky_color=SKY_LIGHT.sky,
                                           ground_color=SKY_LIGHT.ground,
                                           intensity=SKY_LIGHT.intensity),)
        for light in getattr(self, "_plain_lights", ()):
            light.visible = not on
        self.set_lab_baked(not on)

    def set_lab_baked(self, baked: bool) -> None:
        """Show the lab unlit with its lighting baked (what the plain lights give) or lit by
        the page's lights (set_fancy_lighting does this; bench/page.py compares the two)."""
        self.lab_baked = baked
        if not baked and not self._lit_lab:
            self._add_lit_lab()
        for mesh in self._lit_lab:
            mesh.visible = not baked
        if self.baked_lab is not None:
            self.baked_lab.visible = baked

    # --- per refresh ----------------------------------------------------------------------

    def refresh(self, session: Session) -> None:
        if session.topics is not self._topics:  # a reset: what was drawn from topics goes
            self._topics = session.topics
            self._clear_people()
        self._refresh_map(session)
        self._refresh_robot(session)
        self._refresh_scan(session)
        self._refresh_people(session)
        self._refresh_tf(session)
        self.floor.flush()  # what the panels painted on the floor, at most 2 Hz

    def set_show_map(self, visible: bool) -> None:
        self.show_map = visible
        self.floor.set_visible("map", visible)

    def set_show_tf(self, visible: bool) -> None:
        self.show_tf = visible  # applied on the next refresh

    def _refresh_map(self, session: Session) -> None:
        grid = session.latest("/map")
        if grid is None or grid is self._map_msg:
            return
        self._map_msg = grid
        info = grid.info
        data = np.asarray(grid.data, dtype=np.int8)
        key = (info.width, info.height, info.resolution, info.origin.position.x,
               info.origin.position.y, info.origin.orientation.yaw(), hash(data.tobytes()))
        if key == self._map_key:  # same map re-published (e.g. after a reset)
            return
        self._map_key = key
        centre = grid_centre(info)
        # one pixel a cell: the composite resamples it onto its own (finer) pixels
        self.floor.set_layer("map", occupancy_rgb(grid, upsample=1), (centre.x, centre.y),
                             centre.yaw, info.width * info.resolution,
                             info.height * info.resolution, visible=self.show_map)

    def _lookup(self, session: Session, target: str, source: str,
                time: Time | None = None) -> TransformStamped | None:
        try:
            return session.tf.lookup_transform(target, source, time or Time())
        except TransformException:
            return None

    def _refresh_robot(self, session: Session) -> None:
        base = session.robot_description.root_frame
        t = self._lookup(session, FIXED_FRAME, base)
        if t is not None:
            self.robot_pose_source = "tf"
            wxyz, xyz = transform_wxyz_xyz(t)
        else:  # no map → base chain yet: fall back to ground truth so the robot stays visible
            self.robot_pose_source = "ground truth"
            pose = session.ground_truth_pose()
            wxyz, xyz = yaw_wxyz(pose.yaw), (pose.x, pose.y, 0.0)
        yaw = 2 * math.atan2(wxyz[3], wxyz[0])  # a yaw-only quaternion (the robot is planar)
        self.robot_pose = Pose2D(float(xyz[0]), float(xyz[1]), math.remainder(yaw, math.tau))
        key = tuple(round(v / MOVE_EPS) for v in (*wxyz, *xyz))
        if key != self._robot_key:
            self._robot_key = key
            self.robot_frame.wxyz, self.robot_frame.position = wxyz, xyz
        joints = session.latest("/joint_states")
        if joints is None:
            return
        cfg = np.zeros(len(self._joint_index)) if self._wheel_cfg is None else self._wheel_cfg.copy()
        for name, position in zip(joints.name, joints.position):
            if name in self._joint_index:
                cfg[self._joint_index[name]] = position
        if self._wheel_cfg is None or not np.array_equal(cfg, self._wheel_cfg):
            self._wheel_cfg = cfg
            self.urdf.update_cfg(cfg)

    def _refresh_scan(self, session: Session) -> None:
        scan = session.latest("/scan")
        if scan is None:
            return
        # As RViz does: place the scan where the laser was when it was taken.
        t = self._lookup(session, FIXED_FRAME, scan.header.frame_id, scan.header.stamp)
        t = t or self._lookup(session, FIXED_FRAME, scan.header.frame_id)
        if t is None:
            self.scan.visible = False
            return
        local = project_laser(scan)
        # Points go out already in the fixed frame: one message, so the browser never draws
        # new points under an old laser pose (or the reverse) while the robot turns.
        m = transform_to_matrix(t.transform)
        self.scan.points = (local @ m[:3, :2].T + m[:3, 3]).astype(np.float32)
        self.scan.visible = True

    def _refresh_people(self, session: Session) -> None:
        """The CYLINDER markers of ``/people_markers``, kept as RViz keeps markers: ADD
        places or replaces (ns, id), DELETE removes it, DELETEALL removes them all. Each is
        placed once, at arrival, through TF from its frame (markers are not frame-locked)."""
        markers = session.latest(PEOPLE_TOPIC)
        if markers is None or markers is self._people_msg:
            return
        self._people_msg = markers
        frames: dict[str, Pose2D | None] = {}
        for marker in markers.markers:
            key = (marker.ns, marker.id)
            if marker.action == Marker.DELETEALL:
                self._clear_people()
            elif marker.action == Marker.DELETE or marker.type != Marker.CYLINDER:
                self._remove_person(key)
            else:
                frame_id = marker.header.frame_id
                if frame_id not in frames:
                    frames[frame_id] = frame_pose(session, frame_id)
                self._place_person(key, marker, frames[frame_id])

    def _place_person(self, key: tuple[str, int], marker: Marker, frame: Pose2D | None) -> None:
        if frame is None:  # no TF to the marker's frame yet: drop it, as RViz does
            self._remove_person(key)
            return
        look = (marker.scale.x, marker.scale.z, marker_rgb(marker))
        handle, drawn = self._people.get(key, (None, None))
        if handle is None or drawn != look:
            self._remove_person(key)
            handle = self.server.scene.add_cylinder(
                f"/people/{node_name(key[0])}_{key[1]}", radius=marker.scale.x / 2,
                height=marker.scale.z, color=look[2])
            self._people[key] = (handle, look)
        pose = frame.compose(Pose2D.from_pose(marker.pose))
        handle.position = (pose.x, pose.y, marker.pose.position.z)
        handle.wxyz = yaw_wxyz(pose.yaw)

    def _remove_person(self, key: tuple[str, int]) -> None:
        entry = self._people.pop(key, None)
        if entry is not None:
            entry[0].remove()

    def _clear_people(self) -> None:
        for key in list(self._people):
            self._remove_person(key)
        self._people_msg = None

    @property
    def people_positions(self) -> dict[str, tuple[float, float, float]]:
        """Scene node name → position of each person drawn now (for tests)."""
        return {h.name: tuple(float(v) for v in h.position) for h, _ in self._people.values()}

    def _refresh_tf(self, session: Session) -> None:
        names = session.tf.all_frame_names()
        on_robot = robot_frames(session) if not self.label_all_frames else set()
        placed: list[tuple[str, tuple]] = []
        for frame_id in names:
            node = self._tf_nodes.get(frame_id) or self._add_tf_node(frame_id)
            highlight = frame_id in self.highlighted
            if highlight != node.highlighted:
                self._style_tf_node(node, frame_id, highlight)
            if not (self.show_tf or highlight):
                node.frame.visible = node.label.visible = False
                continue
            t = self._lookup(session, FIXED_FRAME, frame_id)
            if t is None:
                node.frame.visible = node.label.visible = False
                continue
            wxyz, xyz = transform_wxyz_xyz(t)
            key = tuple(round(v / MOVE_EPS) for v in (*wxyz, *xyz))
            if key != node.key:  # only what moved goes to the browser
                node.key = key
                node.frame.wxyz, node.frame.position = wxyz, xyz
            shown = highlight or frame_id not in on_robot or frame_id == self._robot_root
            node.frame.visible = shown  # the robot's links: axes and label with the root's
            text = self._label_text(frame_id, highlight, on_robot)
            if node.label.text != text:
                node.label.text = text
            node.label.visible = shown
            if shown:
                placed.append((frame_id, xyz))
        self._stack_labels(placed)
        for frame_id in [f for f in self._tf_nodes if f not in names]:  # gone after a reset
            node = self._tf_nodes.pop(frame_id)
            node.frame.remove()
            node.label.remove()

    def _label_text(self, frame_id: str, highlight: bool, on_robot: set[str]) -> str:
        """A frame's label; the robot's root frame speaks for the frames it hides."""
        text = f"▶ {frame_id}" if highlight else frame_id
        if frame_id == self._robot_root and len(on_robot) > 1:
            text += f" (+{len(on_robot) - 1} robot frames)"
        return text

    def set_label_all_frames(self, on: bool) -> None:
        self.label_all_frames = on  # applied on the next refresh

    def _stack_labels(self, placed: list[tuple[str, tuple]]) -> None:
        """Labels of frames that sit close together (the robot's frames, odom at the start)
        go in a column above them, and each in its own corner round the point (up-right,
        down-right, up-left, down-left on screen): seen from above, a column in 3D falls on
        one spot. Labels stay upright as frames turn."""
        for i, (frame_id, (x, y, z)) in enumerate(placed):
            k = sum(1 for _, (x2, y2, _z) in placed[:i]
                    if (x - x2) ** 2 + (y - y2) ** 2 < LABEL_CROWD_RADIUS ** 2)
            position = (x, y, z + 0.05 + LABEL_STEP * k)
            label = self._tf_nodes[frame_id].label
            if np.abs(np.asarray(label.position) - position).max() > MOVE_EPS:
                label.position = position
            anchor = LABEL_ANCHORS[k % len(LABEL_ANCHORS)]
            if label.anchor != anchor:
                label.anchor = anchor

    def _add_tf_node(self, frame_id: str) -> _TfNode:
        scene = self.server.scene
        name = f"/tf_frames/{node_name(frame_id)}"
        frame = scene.add_frame(name, axes_length=TF_AXES[0], axes_radius=TF_AXES[1],
                                visible=False)
        label = scene.add_label(f"/tf_labels/{node_name(frame_id)}", frame_id,
                                font_screen_scale=0.7, anchor="bottom-left", visible=False)
        node = _TfNode(frame, label)
        self._tf_nodes[frame_id] = node
        return node

    def _style_tf_node(self, node: _TfNode, frame_id: str, highlight: bool) -> None:
        length, radius = TF_AXES_HIGHLIGHT if highlight else TF_AXES
        node.frame.axes_length, node.frame.axes_radius = length, radius
        node.frame.origin_color = HIGHLIGHT_COLOR if highlight else NORMAL_ORIGIN_COLOR
        node.label.font_screen_scale = 1.0 if highlight else 0.7
        node.highlighted = highlight

    @property
    def joint_positions(self) -> dict[str, float]:
        """The robot model's actuated joint angles as last drawn (radians)."""
        cfg = self._wheel_cfg if self._wheel_cfg is not None else np.zeros(len(self._joint_index))
        return {name: float(cfg[i]) for name, i in self._joint_index.items()}

    def tf_nodes_highlighted(self) -> set[str]:
        """The TF frames drawn highlighted right now."""
        return {f for f, node in self._tf_nodes.items() if node.highlighted}

    def tf_node_names(self) -> dict[str, str]:
        """TF frame id → its scene node name (for tests and the TF panel)."""
        return {f: f"/tf_frames/{node_name(f)}" for f in self._tf_nodes}
