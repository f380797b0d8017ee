"""rosbag2-style recording of a session into one MCAP file in ROS 2 types.

``Recorder(session, path)`` subscribes to the session's topics (core.topics.TopicBus) and writes
each message, as ROS 2 CDR with the standard .msg schemas (``ros2msg``), into an MCAP file with
the ``ros2`` profile, so Foxglove, Lichtblick and rosbag2's MCAP readers open it. ``log_time``
and ``publish_time`` are the simulated time of publication. It also records the behavior tree:
``/behavior_tree_log`` (nav2_msgs/BehaviorTreeLog, the tree's status changes since the last
one, as bt_navigator publishes it) and ``/behavior_tree_xml`` (std_msgs/String, the shown
tree's XML each time it changes). No thread: the bus calls it during ``Session.step``, and a
scheduled component (``recorder``, 20 Hz of simulated time) drains the tree's changes and
closes the chunk in progress once per ``flush_period_s`` of simulated time, so a run that
crashes leaves every message up to then in a readable file (without the summary at the end).

    rec = Recorder(session, "run.mcap")   # or session.record("run.mcap")
    session.run(30.0)
    rec.stop()                            # writes the summary and closes the file
"""

from __future__ import annotations

import importlib.metadata
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Protocol

from mcap.writer import CompressionType, Writer

from core.component import Component
from core.recording.ros2_types import Ros2Codec, Ros2TypeError
from core.validate import CommandError

BT_LOG_TOPIC = "/behavior_tree_log"
BT_XML_TOPIC = "/behavior_tree_xml"
LIDAR_ODOMETRY_TOPIC = "laser_scan_matcher.publish_odom"  # stands for the topic the node uses

#: The topics recorded by default (the lidar odometry topic is whatever the scan matcher
#: publishes, ``/laser_odom`` in the lab).
DEFAULT_TOPICS: tuple[str, ...] = (
    "/tf", "/tf_static", "/scan", "/joint_states", "/RosAria/pose", LIDAR_ODOMETRY_TOPIC,
    "/odometry/filtered", "/amcl_pose", "/particle_cloud", "/map", "/plan", "/local_plan",
    "/cmd_vel", "/ground_truth", BT_LOG_TOPIC, BT_XML_TOPIC,
)
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}
MAX_WARNINGS = 100


def run_metadata(session: Any) -> dict[str, str]:
    """The MCAP metadata record ``navlab``: seed, scenario (name and file), version, modes."""
    scenario = session.scenario
    return {"seed": str(scenario.seed), "scenario": str(scenario.name),
            "scenario_file": str(scenario.source or ""), "version": navlab_version(),
            "localization": str(scenario.localization), "odometry": str(scenario.odometry)}


def navlab_version() -> str:
    try:
        return importlib.metadata.version("navlab")
    except importlib.metadata.PackageNotFoundError:  # a source tree that is not installed
        return "unknown"


@dataclass
class RecordingStats:
    """What was written so far: messages per topic, and the bytes in the file."""

    messages: dict[str, int] = field(default_factory=dict)
    skipped: int = 0

    @property
    def total(self) -> int:
        return sum(self.messages.values())


class RecordingSink(Protocol):
    """Where a Recorder's serialized messages go: an MCAP file, or a live bridge (the app's
    Foxglove bridge queues them and publishes after the step)."""

    def add_schema(self, type_name: str, text: str) -> Any: ...
    def add_channel(self, topic: str, schema: Any) -> Any: ...
    def write(self, channel: Any, data: bytes, log_ns: int) -> None: ...
    def flush(self) -> None: ...
    def close(self) -> None: ...


class McapSink:
    """An MCAP file with the ``ros2`` profile: ``ros2msg`` schemas, ``cdr`` channels, chunks of
    ``chunk_size`` bytes compressed with ``compression`` (lz4 by default: about two points of
    the run's CPU less than zstd, for a fifth more bytes; bench/recording.py), and the run's
    metadata."""

    def __init__(self, path: str | os.PathLike, metadata: dict[str, str], *,
                 chunk_size: int = 256 * 1024, compression: str = "lz4") -> None:
        if compression not in COMPRESSIONS:
            raise CommandError(f"record: compression must be one of {sorted(COMPRESSIONS)}, "
                               f"got {compression!r}")
        if not 1024 <= int(chunk_size) <= 64 * 1024 * 1024:
            raise CommandError(f"record: chunk_size must be 1 KiB..64 MiB, got {chunk_size}")
        self.path = Path(path)
        try:
            self._file: IO[bytes] = open(self.path, "wb")
        except OSError as exc:
            raise CommandError(f"record: cannot write {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._file, chunk_size=int(chunk_size),
                              compression=COMPRESSIONS[compression])
        self._writer.start(profile="ros2", library=f"navlab {navlab_version()} (mcap, rosbags)")
        self._writer.add_metadata("navlab", metadata)

    def add_schema(self, type_name: str, text: str) -> int:
        return self._writer.register_schema(type_name, "ros2msg", text.encode())

    def add_channel(self, topic: str, schema: int) -> int:
        return self._writer.register_channel(topic, "cdr", schema)

    def write(self, channel: int, data: bytes, log_ns: int) -> None:
        self._writer.add_message(channel, log_time=log_ns, data=data, publish_time=log_ns)

    def flush(self) -> None:
        """Close the chunk in progress and push it to the file (what a crash keeps)."""
        self._writer.flush()

    def close(self) -> None:
        self._writer.finish()
        self._file.close()


class _RecorderComponent(Component):
    """The recorder's beat on the simulated clock: BT changes out, chunks flushed."""

    rate_hz = 20.0

    def __init__(self, recorder: "Recorder", name: str) -> None:
        self.recorder = recorder
        self.name = name

    def update(self, now_ns: int) -> None:
        self.recorder._on_beat(now_ns)


class Recorder:
    """Records ``session``'s topics into the MCAP file ``path`` until ``stop()``.

    ``topics`` replaces the default list (``DEFAULT_TOPICS``); ``chunk_size`` bytes per chunk
    and ``flush_period_s`` of simulated time bound what a crash can lose. A message whose type
    has no ROS 2 counterpart is skipped with a warning (``warnings``), never raised into the
    loop. ``session.reset()`` keeps the recording going: log times carry on from where they
    were (the messages' own stamps start again from zero, as after a restart)."""

    def __init__(self, session: Any, path: str | os.PathLike | RecordingSink, *,
                 topics: Iterable[str] | None = None, chunk_size: int = 256 * 1024,
                 compression: str = "lz4", flush_period_s: float = 1.0,
                 name: str = "recorder") -> None:
        if not 0.01 <= float(flush_period_s) <= 60.0:
            raise CommandError(f"record: flush_period_s must be 0.01..60 s, got {flush_period_s}")
        self._wanted = tuple(DEFAULT_TOPICS if topics is None else topics)
        for topic in self._wanted:
            if not isinstance(topic, str) or not topic.startswith("/"):
                if topic != LIDAR_ODOMETRY_TOPIC:
                    raise CommandError(f"record: topic names start with '/', got {topic!r}")
        self.session = session
        self.name = name
        self.codec = Ros2Codec()
        self.stats = RecordingStats()
        self.warnings: list[str] = []
        if isinstance(path, (str, os.PathLike)):
            self.path: Path | None = Path(path)
            self.sink: RecordingSink = McapSink(path, run_metadata(session),
                                                chunk_size=chunk_size, compression=compression)
        elif all(hasattr(path, m) for m in ("add_schema", "add_channel", "write", "flush")):
            self.path, self.sink = None, path
        else:
            raise CommandError(f"record: path must be a str or a path, got {type(path).__name__}")
        self._flush_period_ns = int(float(flush_period_s) * 1e9)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._subscribed: list[tuple[Any, str, Any]] = []
        self._offset_ns = 0
        self._last_ns = 0
        self._next_flush_ns = 0
        self._tree = None
        self._tree_events: list[Any] = []
        self._component: _RecorderComponent | None = None
        self.closed = False
        self.attach()

    # --- wiring -----------------------------------------------------------------------------

    @property
    def topics(self) -> list[str]:
        """The topic names recorded (the lidar odometry placeholder resolved)."""
        return [self._resolve(t) for t in self._wanted if self._resolve(t)]

    def _resolve(self, name: str) -> str:
        if name != LIDAR_ODOMETRY_TOPIC:
            return name
        lsm = getattr(getattr(self.session, "odometry", None), "laser_scan_matcher", None)
        return lsm.params.publish_odom if lsm is not None else ""

    def attach(self, session: Any = None) -> None:
        """Subscribe to the session's current topic bus and scheduler (again after a reset),
        or to ``session``'s, leaving the one recorded so far (a bridge over a new session)."""
        if self.closed:
            return
        self._detach()
        if session is not None:
            self.session = session
        session = self.session
        if self._last_ns:  # a reset: time starts again at zero, the log carries on
            self._offset_ns = self._last_ns + 1
        self._tree = None
        bus = session.topics
        for name in self.topics:
            if name in (BT_LOG_TOPIC, BT_XML_TOPIC):
                continue
            callback = self._callback(name)
            self._subscribed.append((bus, name, callback))
            bus.subscribe(name, callback)
        self._component = _RecorderComponent(self, self.name)
        session.scheduler.add(self._component, start_ns=session.clock.now_ns)
        self._on_beat(session.clock.now_ns)

    def _detach(self) -> None:
        for bus, name, callback in self._subscribed:
            bus.unsubscribe(name, callback)
        self._subscribed.clear()
        if self._component is not None:
            self.session.scheduler.remove(self._component.name)
            self._component = None
        self._watch_tree(None)

    def _callback(self, topic: str):
        def on_message(msg: Any) -> None:
            self.write(topic, msg, self.session.clock.now_ns)
        return on_message

    def log_time(self, now_ns: int) -> int:
        """The log time of simulated time ``now_ns`` (it carries on across resets)."""
        return now_ns + self._offset_ns

    # --- writing ----------------------------------------------------------------------------

    def write(self, topic: str, msg: Any, now_ns: int) -> None:
        """Write ``msg`` on ``topic`` at simulated time ``now_ns`` (skipped with a warning if
        it has no ROS 2 type, or its type differs from the topic's first message)."""
        if self.closed:
            return
        try:
            type_name = self.codec.type_name(msg)
            channel = self._channels.get(topic)
            if channel is None:
                channel = self._channels[topic] = (self._register(topic, type_name), type_name)
            elif channel[1] != type_name:
                raise Ros2TypeError(f"{topic}: a {type_name} on a {channel[1]} topic")
            data = self.codec.encode(msg, type_name)
        except (Ros2TypeError, ValueError, TypeError, OverflowError) as exc:
            self.stats.skipped += 1
            if len(self.warnings) < MAX_WARNINGS:
                self.warnings.append(f"record: {topic}: skipped ({exc})")
            return
        log_ns = self.log_time(now_ns)
        self._last_ns = max(self._last_ns, log_ns)
        self.sink.write(channel[0], data, log_ns)
        self.stats.messages[topic] = self.stats.messages.get(topic, 0) + 1

    def _register(self, topic: str, type_name: str) -> int:
        schema = self._schemas.get(type_name)
        if schema is None:
            schema = self._schemas[type_name] = self.sink.add_schema(
                type_name, self.codec.schema_text(type_name))
        return self.sink.add_channel(topic, schema)

    def _on_beat(self, now_ns: int) -> None:
        self._watch_tree(self.session.behavior_tree)
        if self._tree_events and self._wants(BT_LOG_TOPIC):
            events, self._tree_events = self._tree_events, []
            self.write(BT_LOG_TOPIC, self._bt_log(events, now_ns), now_ns)
        if now_ns >= self._next_flush_ns:
            self.sink.flush()
            self._next_flush_ns = now_ns + self._flush_period_ns

    def _wants(self, topic: str) -> bool:
        return topic in self._wanted

    def _watch_tree(self, tree: Any) -> None:
        if tree is self._tree:
            return
        if self._tree is not None:
            try:
                self._tree.remove_status_observer(self._on_status)
            except ValueError:
                pass
        self._tree = tree
        if tree is None:
            return
        tree.add_status_observer(self._on_status)
        if self._wants(BT_XML_TOPIC):
            self.write(BT_XML_TOPIC, self.session.behavior_tree_xml, self.session.clock.now_ns)

    def _on_status(self, node: Any, previous: Any, current: Any) -> None:
        if len(self._tree_events) < 10_000:  # bounded between two beats
            self._tree_events.append(self.codec.make(
                "nav2_msgs/msg/BehaviorTreeStatusChange",
                timestamp=_time(self.session.clock.now_ns), node_name=str(node.name),
                uid=int(node.uid) & 0xFFFF, previous_status=previous.name,
                current_status=current.name))

    def _bt_log(self, events: list, now_ns: int) -> Any:
        return self.codec.make("nav2_msgs/msg/BehaviorTreeLog", timestamp=_time(now_ns),
                               event_log=events)

    # --- the end ----------------------------------------------------------------------------

    def stop(self) -> RecordingStats:
        """Unsubscribe, write the summary (statistics, indexes) and close the file."""
        if self.closed:
            return self.stats
        if self._tree_events and self._wants(BT_LOG_TOPIC):
            now = self.session.clock.now_ns
            self.write(BT_LOG_TOPIC, self._bt_log(self._tree_events, now), now)
            self._tree_events = []
        self._detach()
        self.sink.close()
        self.closed = True
        return self.stats


def _time(ns: int):
    from core.messages import Time

    return Time.from_nanoseconds(ns)
