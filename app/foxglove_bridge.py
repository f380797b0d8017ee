"""A live Foxglove WebSocket bridge over the running session (``navlab serve --foxglove``).

Foxglove or Lichtblick connect to ``ws://127.0.0.1:8765`` and see the session's topics in ROS 2
types, as foxglove_bridge serves a ROS 2 graph: each channel has a ``ros2msg`` schema (the
.msg text with its dependencies) and ``cdr`` messages, the same bytes as a recording
(core.recording). The Foxglove SDK runs the server in its own thread; this module never runs in
core. A core.recording.Recorder over the session feeds a queue (the serialization runs in the
loop thread, during the step), and ``after_step`` -- which app/sim_loop.py calls after each batch
of steps, holding the loop's lock -- hands the queued messages to the SDK and broadcasts the
simulated time (the ``time`` capability, so the client's clock is the session's). Latched topics
(``/tf_static``, ``/map``, the tree XML) are sent again to a client when it subscribes. After a
``reset`` (or a new session) the bridge subscribes again at its next ``after_step``: what the
rest of that batch of steps published is not sent.

    bridge = FoxgloveBridge(port=8765)   # listens on 127.0.0.1 unless told otherwise
    loop.after_steps.append(bridge.after_step)
"""

from __future__ import annotations

import collections
import logging
import threading
from typing import Any

import foxglove
from foxglove.websocket import Capability, ServerListener

from core.recording import DEFAULT_TOPICS, Recorder
from core.recording.recorder import BT_XML_TOPIC
from core.topics import LATCHED_TOPICS

log = logging.getLogger(__name__)

DEFAULT_PORT = 8765
MAX_QUEUED = 20_000  # messages between two after_step calls; the oldest are dropped beyond


class _QueueSink:
    """A core.recording sink that queues messages for the bridge (never blocks the loop)."""

    def __init__(self, context: foxglove.Context) -> None:
        self.context = context
        self.queue: collections.deque[tuple[Any, bytes, int]] = collections.deque(maxlen=MAX_QUEUED)
        self.channels: dict[str, foxglove.Channel] = {}
        self.dropped = 0

    def add_schema(self, type_name: str, text: str) -> foxglove.Schema:
        return foxglove.Schema(name=type_name, encoding="ros2msg", data=text.encode())

    def add_channel(self, topic: str, schema: foxglove.Schema) -> foxglove.Channel:
        channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                   context=self.context)
        self.channels[topic] = channel
        return channel

    def write(self, channel: foxglove.Channel, data: bytes, log_ns: int) -> None:
        if len(self.queue) == self.queue.maxlen:
            self.dropped += 1
        self.queue.append((channel, data, log_ns))

    def flush(self) -> None:
        pass  # after_step publishes

    def close(self) -> None:
        for channel in self.channels.values():
            channel.close()
        self.channels.clear()
        self.queue.clear()


class _Listener(ServerListener):
    """Runs in the SDK's thread: notes subscriptions to latched topics for the loop."""

    def __init__(self, bridge: "FoxgloveBridge") -> None:
        self.bridge = bridge

    def on_subscribe(self, client: Any, channel: Any) -> None:
        if channel.topic in LATCHED_TOPICS or channel.topic == BT_XML_TOPIC:
            with self.bridge._lock:
                self.bridge._resend.add(channel.topic)


class FoxgloveBridge:
    """The Foxglove WebSocket server (foxglove-sdk) publishing a session's topics live.

    ``host`` defaults to 127.0.0.1 (this machine only); ``port`` 0 takes a free one (read
    ``port`` after construction). ``topics`` as core.recording.Recorder's (its defaults)."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, *,
                 topics: tuple[str, ...] = DEFAULT_TOPICS) -> None:
        if not isinstance(port, int) or not 0 <= port <= 65535:
            raise ValueError(f"foxglove: port must be 0-65535, got {port!r}")
        self.host = host
        self.topics = topics
        self._lock = threading.Lock()
        self._resend: set[str] = set()
        self.context = foxglove.Context()
        self.sink = _QueueSink(self.context)
        self.recorder: Recorder | None = None
        self._bus = None
        self.server = foxglove.start_server(
            name="navlab", host=host, port=port, context=self.context,
            capabilities=[Capability.Time], server_listener=_Listener(self))
        self.port = self.server.port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def attach(self, session: Any) -> None:
        """Start serving ``session``'s topics (between two steps, holding the loop's lock);
        ``after_step`` does it on its first call otherwise."""
        if self.recorder is None:
            self.recorder = Recorder(session, self.sink, topics=self.topics,
                                     name="foxglove_bridge")
            self._bus = session.topics

    def after_step(self, session: Any) -> None:
        """Publish what the session's topics carried since the last call (the loop's thread,
        holding its lock). Follows a reset or a new session by subscribing again."""
        if self.recorder is None:
            self.attach(session)
        elif self.recorder.session is not session or session.topics is not self._bus:
            if self.recorder.session is session:
                self.recorder.attach()  # a reset rebuilt the topics
            else:
                self.recorder.attach(session)
                self.server.clear_session()  # a new session: clients drop old state
        self._bus = session.topics
        with self._lock:
            resend, self._resend = self._resend, set()
        now = session.clock.now_ns
        for topic in sorted(resend):
            msg = (session.behavior_tree_xml if topic == BT_XML_TOPIC
                   else session.topics.latest(topic))
            if msg:
                self.recorder.write(topic, msg, now)
        queue = self.sink.queue
        while queue:
            channel, data, log_ns = queue.popleft()
            channel.log(data, log_time=log_ns)
        self.server.broadcast_time(self.recorder.log_time(now))

    def stop(self) -> None:
        """Stop the server and unsubscribe from the session."""
        if self.recorder is not None:
            self.recorder.stop()
            self.recorder = None
        self.server.stop()
