"""``navlab replay FILE.mcap``: the page over a recording, with a timeline.

A recording (core.recording, or any MCAP in ROS 2 types with the same topics) is read once:
every message's bytes and log time are kept per topic, ``/tf`` and ``/tf_static`` and the
behavior tree's log are decoded at load. At each instant of the timeline the page shows what
RViz would have shown then: the lab and the robot placed by TF, ``/scan``, the TF frames,
``/map``, ``/plan`` and ``/local_plan``, ``/particle_cloud`` and the tree's node statuses
(the last status change of each node up to then, from ``/behavior_tree_log``). The 3D scene is
app.scene.SceneView, fed by :class:`ReplaySource`, which answers what SceneView asks a Session
(``latest``, ``tf``, ``world``, ``robot_description``) from the recording at the chosen time.

Messages are decoded by schema *name* with navlab's own type store (rosbags), never from the
schema text a file carries, and a file that is not one (or is cut short, as after a crash) is
read as far as it goes. The page is served as the workbench's is: its own Origin only
(app.security), every browser message screened (app.message_gate).
"""

from __future__ import annotations

import bisect
import struct
import html
import math
import threading
import time
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

import numpy as np

from core import messages as msgs
from core.geometry import Pose2D
from core.recording.recorder import BT_LOG_TOPIC, BT_XML_TOPIC
from core.recording.ros2_types import Ros2Codec, particle_cloud_arrays
from core.tf import Buffer

MAX_FILE_BYTES = 4 * 2**30          # a recording larger than this is refused
MAX_RECORD_BYTES = 256 * 2**20      # one MCAP record (a chunk) at most
SPEEDS = ("0.25", "0.5", "1", "2", "5", "10")
PLAY_PERIOD_S = 0.1                 # wall time between two frames while playing
STATUS_COLORS = {"SUCCESS": "#2e9e44", "RUNNING": "#e08a00", "FAILURE": "#c0392b",
                 "IDLE": "#8a8a8a"}
PARTICLE_COLOR = (200, 60, 200)
MAX_PARTICLES_DRAWN = 5000


class RecordingError(ValueError):
    """A file that cannot be replayed (names the file and why)."""


# --- the recording ----------------------------------------------------------------------------


@dataclass
class _Topic:
    name: str
    type_name: str
    times: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)


@dataclass
class _Edge:
    """One TF edge (parent -> child) over time: stamps and (parent, translation, rotation)."""

    times: list[int] = field(default_factory=list)
    values: list[tuple[str, tuple, tuple]] = field(default_factory=list)


class Recording:
    """An MCAP file in ROS 2 types, indexed by topic and log time (nanoseconds)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.codec = Ros2Codec()
        self.topics: dict[str, _Topic] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.truncated = ""  # why reading stopped early ("" when the file was complete)
        self.skipped: dict[str, int] = {}  # topic -> messages of a type navlab does not know
        self._edges: dict[str, _Edge] = {}
        self._static: dict[str, tuple[str, tuple, tuple]] = {}
        self.bt_events: list[tuple[int, int, str, str]] = []  # (t, uid, node, status)
        self.bt_xml: list[tuple[int, str]] = []
        self._bt_times: list[int] = []
        self._schemas: dict[int, str] = {}  # schema id -> ROS 2 type name ('' if not ros2msg)
        self._channels: dict[int, tuple[str, str]] = {}  # channel id -> (topic, type name)
        self._read()
        self._index()
        self._cache: dict[tuple[str, int], Any] = {}

    def _read(self) -> None:
        from mcap.exceptions import McapError
        from mcap.stream_reader import StreamReader

        try:
            size = self.path.stat().st_size
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot read: {exc.strerror or exc}") from None
        if size > MAX_FILE_BYTES:
            raise RecordingError(f"{self.path}: {size} bytes, more than the "
                                 f"{MAX_FILE_BYTES} a replay reads")
        known = set(self.codec.store.types)
        with open(self.path, "rb") as f:
            reader = StreamReader(f, record_size_limit=MAX_RECORD_BYTES)  # chunks opened
            try:
                for record in reader.records:
                    self._take(record, known)
            except (McapError, EOFError, ValueError, struct.error, RuntimeError) as exc:
                if not self.topics:
                    raise RecordingError(f"{self.path}: not a readable MCAP file "
                                         f"({type(exc).__name__}: {exc})") from None
                self.truncated = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        if not any(t.times for t in self.topics.values()):
            raise RecordingError(f"{self.path}: no messages in ROS 2 types (cdr) to replay")

    def _take(self, record: Any, known: set[str]) -> None:
        from mcap.records import Channel, Message, Metadata, Schema

        if isinstance(record, Schema):
            self._schemas[record.id] = record.name if record.encoding == "ros2msg" else ""
        elif isinstance(record, Channel):
            type_name = self._schemas.get(record.schema_id, "")
            if record.message_encoding != "cdr" or type_name not in known:
                type_name = ""
            self._channels[record.id] = (record.topic, type_name)
        elif isinstance(record, Message):
            topic, type_name = self._channels.get(record.channel_id, ("", ""))
            if not type_name:
                if topic:
                    self.skipped[topic] = self.skipped.get(topic, 0) + 1
                return
            entry = self.topics.get(topic)
            if entry is None:
                entry = self.topics[topic] = _Topic(topic, type_name)
            if entry.type_name != type_name:
                self.skipped[topic] = self.skipped.get(topic, 0) + 1
                return
            entry.times.append(record.log_time)
            entry.data.append(record.data)
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)

    def _index(self) -> None:
        for entry in self.topics.values():  # log time order (a recording is already in it)
            if any(a > b for a, b in zip(entry.times, entry.times[1:])):
                order = sorted(range(len(entry.times)), key=entry.times.__getitem__)
                entry.times = [entry.times[i] for i in order]
                entry.data = [entry.data[i] for i in order]
        for topic, static in (("/tf", False), ("/tf_static", True)):
            entry = self.topics.get(topic)
            if entry is None or entry.type_name != "tf2_msgs/msg/TFMessage":
                continue
            for t, data in zip(entry.times, entry.data):
                for tr in self._decode_safe(topic, data, entry.type_name, "transforms"):
                    tt, rot = tr.transform.translation, tr.transform.rotation
                    value = (tr.header.frame_id.removeprefix("/"), (tt.x, tt.y, tt.z),
                             (rot.x, rot.y, rot.z, rot.w))
                    child = tr.child_frame_id.removeprefix("/")
                    if static:
                        self._static[child] = value
                    else:
                        edge = self._edges.setdefault(child, _Edge())
                        edge.times.append(t)
                        edge.values.append(value)
        entry = self.topics.get(BT_LOG_TOPIC)
        if entry is not None and entry.type_name == "nav2_msgs/msg/BehaviorTreeLog":
            for t, data in zip(entry.times, entry.data):
                for e in self._decode_safe(BT_LOG_TOPIC, data, entry.type_name, "event_log"):
                    stamp = e.timestamp.sec * 1_000_000_000 + e.timestamp.nanosec
                    self.bt_events.append((min(stamp, t), int(e.uid), str(e.node_name),
                                           str(e.current_status)))
            self.bt_events.sort(key=lambda e: e[0])
        self._bt_times = [e[0] for e in self.bt_events]
        entry = self.topics.get(BT_XML_TOPIC)
        if entry is not None and entry.type_name == "std_msgs/msg/String":
            for t, data in zip(entry.times, entry.data):
                msg = self._decode_one(data, entry.type_name)
                if msg is not None:
                    self.bt_xml.append((t, str(msg.data)))

    def _decode_one(self, data: bytes, type_name: str) -> Any:
        try:
            return self.codec.decode(data, type_name)
        except Exception:  # noqa: BLE001 - a malformed message is skipped, never raised
            return None

    def _decode_safe(self, topic: str, data: bytes, type_name: str, attr: str) -> list:
        msg = self._decode_one(data, type_name)
        if msg is None:
            self.skipped[topic] = self.skipped.get(topic, 0) + 1
            return []
        return list(getattr(msg, attr))

    # --- queries ------------------------------------------------------------------------------

    @property
    def start_ns(self) -> int:
        return min((t.times[0] for t in self.topics.values() if t.times), default=0)

    @property
    def end_ns(self) -> int:
        return max((t.times[-1] for t in self.topics.values() if t.times), default=0)

    def message_count(self) -> int:
        return sum(len(t.times) for t in self.topics.values())

    def index_at(self, topic: str, t_ns: int) -> int:
        """The index of the last message on ``topic`` logged at or before ``t_ns`` (-1: none)."""
        entry = self.topics.get(topic)
        return -1 if entry is None else bisect.bisect_right(entry.times, t_ns) - 1

    def message_at(self, topic: str, t_ns: int) -> Any:
        """The last message on ``topic`` at or before ``t_ns`` as a core.messages dataclass
        (a ParticleCloud as its arrays), or None."""
        i = self.index_at(topic, t_ns)
        if i < 0:
            return None
        key = (topic, i)
        if key in self._cache:
            return self._cache[key]
        entry = self.topics[topic]
        if entry.type_name == "nav2_msgs/msg/ParticleCloud":
            try:
                value: Any = particle_cloud_arrays(entry.data[i])
            except ValueError:
                value = None
        else:
            raw = self._decode_one(entry.data[i], entry.type_name)
            value = None if raw is None else to_dataclass(raw, _OURS.get(entry.type_name))
        if len(self._cache) > 256:
            self._cache.clear()
        self._cache[key] = value
        return value

    def tf_at(self, t_ns: int) -> Buffer:
        """A tf2 buffer holding, for every frame, its last transform at or before ``t_ns``
        (and every static one)."""
        buffer = Buffer()
        stamp = msgs.Time.from_nanoseconds(max(t_ns, 0))
        for child, (parent, xyz, q) in self._static.items():
            buffer.set_transform(_transform(parent, child, xyz, q, msgs.Time()), "recording", True)
        for child, edge in self._edges.items():
            i = bisect.bisect_right(edge.times, t_ns) - 1
            if i >= 0:
                parent, xyz, q = edge.values[i]
                buffer.set_transform(_transform(parent, child, xyz, q, stamp), "recording")
        return buffer

    def bt_statuses(self, t_ns: int) -> list[tuple[int, str, str]]:
        """(uid, node name, status) of every node seen in the log, its last status at
        ``t_ns``, in uid order (the tree's depth-first order)."""
        last: dict[int, tuple[str, str]] = {}
        stop = bisect.bisect_right(self._bt_times, t_ns)
        for _, uid, name, status in self.bt_events[:stop]:
            last[uid] = (name, status)
        return [(uid, name, status) for uid, (name, status) in sorted(last.items())]

    def bt_xml_at(self, t_ns: int) -> str:
        i = bisect.bisect_right([t for t, _ in self.bt_xml], t_ns) - 1
        return self.bt_xml[i][1] if i >= 0 else ""


def _transform(parent: str, child: str, xyz: tuple, q: tuple, stamp: msgs.Time) -> msgs.TransformStamped:
    return msgs.TransformStamped(
        header=msgs.Header(stamp=stamp, frame_id=parent), child_frame_id=child,
        transform=msgs.Transform(msgs.Vector3(*xyz), msgs.Quaternion(*q)))


_OURS = {
    "sensor_msgs/msg/LaserScan": msgs.LaserScan, "sensor_msgs/msg/JointState": msgs.JointState,
    "nav_msgs/msg/OccupancyGrid": msgs.OccupancyGrid, "nav_msgs/msg/Path": msgs.Path,
    "nav_msgs/msg/Odometry": msgs.Odometry, "tf2_msgs/msg/TFMessage": msgs.TFMessage,
    "geometry_msgs/msg/PoseWithCovarianceStamped": msgs.PoseWithCovarianceStamped,
    "geometry_msgs/msg/Twist": msgs.Twist, "std_msgs/msg/String": None,
}
_HINTS: dict[type, dict[str, Any]] = {}


def to_dataclass(obj: Any, cls: type | None) -> Any:
    """A decoded ROS message (rosbags' class) as the core.messages dataclass ``cls``, field by
    field by name (numpy arrays stay arrays; None ``cls`` returns ``obj``)."""
    if cls is None or not is_dataclass(cls):
        return obj
    hints = _HINTS.get(cls)
    if hints is None:
        hints = _HINTS[cls] = get_type_hints(cls)
    values = {}
    for f in fields(cls):
        if not hasattr(obj, f.name):
            continue
        value, hint = getattr(obj, f.name), hints.get(f.name)
        if is_dataclass(hint):
            value = to_dataclass(value, hint)
        elif get_origin(hint) is list and get_args(hint) and is_dataclass(get_args(hint)[0]):
            value = [to_dataclass(v, get_args(hint)[0]) for v in value]
        values[f.name] = value
    return cls(**values)


# --- what SceneView reads ---------------------------------------------------------------------


class _Bus:
    """Stands for a TopicBus: a new one tells the scene to forget what it drew (a new file)."""


class ReplaySource:
    """The recording at one instant, answering what app.scene.SceneView asks of a Session."""

    def __init__(self, recording: Recording) -> None:
        from core.robot_description import load_robot_description
        from core.scenario import Scenario, load_scenario
        from core.sim.world import load_world

        self.recording = recording
        self.warnings: list[str] = []
        meta = recording.metadata.get("navlab", {})
        scenario = Scenario()
        source = meta.get("scenario_file", "")
        if source:
            try:
                scenario = load_scenario(source)
            except Exception as exc:  # noqa: BLE001 - the lab is drawn instead
                self.warnings.append(f"scenario {source} not loaded ({exc}); showing the lab")
        self.scenario = scenario
        self.world = load_world(scenario.world, self.warnings)
        self.robot_description = load_robot_description(scenario.robot)
        self.topics = _Bus()
        self.t_ns = recording.start_ns
        self.tf = recording.tf_at(self.t_ns)

    def seek(self, t_ns: int) -> None:
        self.t_ns = min(max(int(t_ns), self.recording.start_ns), self.recording.end_ns)
        self.tf = self.recording.tf_at(self.t_ns)

    def latest(self, topic: str) -> Any:
        if topic == "/people_markers":
            return None  # not recorded
        return self.recording.message_at(topic, self.t_ns)

    def ground_truth_pose(self) -> Pose2D:
        """The recorded /ground_truth then (before its first message: that first one, the
        robot's start), where the scene puts the robot while TF cannot."""
        rec = self.recording
        odom = self.latest("/ground_truth")
        if odom is None and rec.topics.get("/ground_truth") and rec.topics["/ground_truth"].times:
            odom = rec.message_at("/ground_truth", rec.topics["/ground_truth"].times[0])
        if odom is None:
            return Pose2D()
        return Pose2D.from_pose(odom.pose.pose)


# --- the page ---------------------------------------------------------------------------------


def bt_status_html(statuses: list[tuple[int, str, str]]) -> str:
    """The tree's nodes with their status at this instant, coloured as the BT tab colours."""
    if not statuses:
        return "<small>no behavior tree status changes recorded up to now</small>"
    rows = "".join(
        f'<tr><td style="color:#666">{uid}</td><td>{html.escape(name)}</td>'
        f'<td><span class="bt-status" style="color:#fff;background:{STATUS_COLORS.get(s, "#555")};'
        f'padding:0 6px;border-radius:3px">{html.escape(s)}</span></td></tr>'
        for uid, name, s in statuses)
    return f'<table style="font-size:12px;border-spacing:4px 1px">{rows}</table>'


class ReplayPage:
    """The replay page for ``recording`` (viser server, scene, timeline, BT statuses)."""

    def __init__(self, recording: Recording, host: str = "127.0.0.1", port: int = 8080, *,
                 allow_origins: tuple[str, ...] = ()) -> None:
        import viser

        from app.message_gate import Limits, MessageGate
        from app.nav_overlays import PLAN_COLOR, TRAJECTORY_COLOR
        from app.scene import SceneView
        from app.security import HandshakeGuard, is_loopback, new_token, normalize_origin, start_viser

        self.recording = recording
        self.source = ReplaySource(recording)
        self.host = host
        self.token = None if is_loopback(host) else new_token()
        self.guard = HandshakeGuard(host, tuple(normalize_origin(o) for o in allow_origins),
                                    self.token)
        self.gate = MessageGate(Limits())
        self.server = start_viser(self.guard, self.gate.wrap_handler, host=host, port=port,
                                  label="navlab replay", verbose=False)
        self.gate.bind(self.server)
        gui, scene = self.server.gui, self.server.scene
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False,
                            show_share_button=False, brand_color=(30, 96, 160))
        self.lock = threading.RLock()
        self.playing = False
        self.speed = 1.0
        self.scene = SceneView(self.server, self.source)
        empty = np.zeros((1, 2, 3), np.float32)
        self.plan = scene.add_line_segments("/replay/plan", empty, colors=PLAN_COLOR,
                                            thickness=4.0, thickness_units="screen", visible=False)
        self.local_plan = scene.add_line_segments("/replay/local_plan", empty,
                                                  colors=TRAJECTORY_COLOR, thickness=5.0,
                                                  thickness_units="screen", visible=False)
        self.particles = scene.add_point_cloud("/replay/particles", np.zeros((0, 3), np.float32),
                                               colors=PARTICLE_COLOR, point_size=0.03,
                                               point_shape="circle", visible=False)
        duration = max((recording.end_ns - recording.start_ns) / 1e9, 0.1)
        self.duration_s = round(duration, 1) if round(duration, 1) >= duration else duration
        meta = recording.metadata.get("navlab", {})
        gui.add_markdown(f"**Replay** `{html.escape(recording.path.name)}` — "
                         f"{recording.message_count()} messages, {duration:.1f} s"
                         + (f", scenario {html.escape(meta.get('scenario', ''))}, "
                            f"seed {html.escape(meta.get('seed', ''))}" if meta else ""))
        if recording.truncated:
            gui.add_markdown("*The file ends early (a run that crashed?): replaying what it "
                             "holds.*")
        self.time_slider = gui.add_slider("Time (s)", min=0.0, max=self.duration_s, step=0.1,
                                          initial_value=0.0)
        self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
        self.pause_button = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, visible=False)
        self.speed_dropdown = gui.add_dropdown("Speed", SPEEDS, initial_value="1")
        self.status = gui.add_html("")
        with gui.add_folder("Behavior tree"):
            self.bt_html = gui.add_html("")
        self.time_slider.on_update(lambda _: self.show(self.time_slider.value))
        self.play_button.on_click(lambda _: self.set_playing(True))
        self.pause_button.on_click(lambda _: self.set_playing(False))
        self.speed_dropdown.on_update(lambda _: self._set_speed(self.speed_dropdown.value))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="navlab-replay", daemon=True)
        self.show(0.0)

    # --- the timeline ---------------------------------------------------------------------------

    def _set_speed(self, text: str) -> None:
        if text in SPEEDS:
            self.speed = float(text)

    def set_playing(self, on: bool) -> None:
        with self.lock:  # never between the play thread's check and its step
            self.playing = bool(on)
            self.play_button.visible = not self.playing
            self.pause_button.visible = self.playing

    def _run(self) -> None:
        while not self._stop.wait(PLAY_PERIOD_S):
            with self.lock:
                if not self.playing:
                    continue
                t = self.time_slider.value + PLAY_PERIOD_S * self.speed
                if t >= self.duration_s:
                    t = self.duration_s
                    self.set_playing(False)
                self.time_slider.value = round(t, 3)  # its on_update shows it

    def show(self, t_s: float) -> None:
        """Draw the recording as it was ``t_s`` seconds after its start."""
        if not math.isfinite(t_s):
            return
        with self.lock:
            rec = self.recording
            t_ns = rec.start_ns + int(round(min(max(t_s, 0.0), self.duration_s) * 1e9))
            self.source.seek(t_ns)
            with self.server.atomic():
                self.scene.refresh(self.source)
                self._draw_path(self.plan, "/plan")
                self._draw_path(self.local_plan, "/local_plan")
                self._draw_particles()
                self.bt_html.content = bt_status_html(rec.bt_statuses(t_ns))
                pose = self.scene.robot_pose
                self.status.content = (f"<small>t = {(t_ns - rec.start_ns) / 1e9:.2f} s · robot "
                                       f"({pose.x:.2f}, {pose.y:.2f}, {math.degrees(pose.yaw):.0f}°)"
                                       f"</small>")

    def _draw_path(self, handle: Any, topic: str) -> None:
        from app.nav_overlays import path_points, polyline_segments

        path = self.source.latest(topic)
        if path is None or len(path.poses) < 2:
            handle.visible = False
            return
        points = path_points(path)
        frame = self._frame_pose(path.header.frame_id)
        if frame is None:
            handle.visible = False
            return
        handle.points = polyline_segments(_in_map(points, frame), 0.03).astype(np.float32)
        handle.visible = True

    def _draw_particles(self) -> None:
        cloud = self.source.latest("/particle_cloud")
        if cloud is None:
            self.particles.visible = False
            return
        frame_id, _, poses, _ = cloud
        frame = self._frame_pose(frame_id)
        if frame is None or not len(poses):
            self.particles.visible = False
            return
        step = max(1, len(poses) // MAX_PARTICLES_DRAWN)
        xy = _in_map(poses[::step, :2], frame)
        self.particles.points = np.column_stack([xy, np.full(len(xy), 0.02)]).astype(np.float32)
        self.particles.visible = True

    def _frame_pose(self, frame_id: str) -> Pose2D | None:
        from app.scene import frame_pose

        return frame_pose(self.source, frame_id)

    # --- serving --------------------------------------------------------------------------------

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        from app.security import page_url
        return page_url(self.host, self.port, self.token)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.server.stop()


def _in_map(points: np.ndarray, frame: Pose2D) -> np.ndarray:
    """(n, 2) points of a frame at ``frame`` (in map) as map coordinates."""
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    pts = np.asarray(points, float)[:, :2]
    return np.column_stack([frame.x + c * pts[:, 0] - s * pts[:, 1],
                            frame.y + s * pts[:, 0] + c * pts[:, 1]])


def serve_replay(path: str | Path, host: str = "127.0.0.1", port: int = 8080) -> int:
    """Load ``path``, serve its page until Ctrl-C; the exit status (2 for a bad file)."""
    import sys

    try:
        t0 = time.process_time()
        recording = Recording(path)
        load_s = time.process_time() - t0
    except RecordingError as exc:
        print(f"navlab replay: {exc}", file=sys.stderr)
        return 2
    page = ReplayPage(recording, host=host, port=port)
    for warning in page.source.warnings:
        print(f"navlab replay: warning: {warning}", file=sys.stderr)
    if recording.truncated:
        print(f"navlab replay: warning: {path} ends early ({recording.truncated}); replaying "
              f"what it holds", file=sys.stderr)
    page.start()
    print(f"navlab replay: {recording.message_count()} messages loaded in {load_s:.2f} s CPU; "
          f"open {page.url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("\nnavlab replay: stopping", flush=True)
    finally:
        page.stop()
    return 0
