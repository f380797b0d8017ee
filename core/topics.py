"""Topics with ROS names: publish / subscribe in one process, with latched topics.

A latched topic behaves like a ROS 2 publisher with durability TRANSIENT_LOCAL and depth 1
(`/tf_static`, `/map`): a subscriber that joins late receives the last message at once.
Delivery is synchronous and in subscription order, so a run is deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

Callback = Callable[[Any], None]
InfoCallback = Callable[[Any, "MessageInfo"], None]

LATCHED_TOPICS = frozenset({"/tf_static", "/map", "/robot_description"})


def absolute_topic(name: str) -> str:
    """A topic name as ROS resolves it for a node in the root namespace: ``scan`` → ``/scan``."""
    return name if name.startswith("/") else "/" + name


@dataclass(frozen=True)
class MessageInfo:
    """What rclpy's MessageInfo tells a subscriber: here, the publishing node's name."""

    publisher: str


@dataclass
class _Topic:
    name: str
    latched: bool
    subscribers: list[tuple[Callable, bool]] = field(default_factory=list)
    latest: Any = None
    latest_info: MessageInfo = MessageInfo("")
    count: int = 0


class TopicBus:
    """All topics of one session."""

    def __init__(self) -> None:
        self._topics: dict[str, _Topic] = {}
        self._infos: dict[str, MessageInfo] = {}  # one (immutable) MessageInfo per publisher

    def _topic(self, name: str) -> _Topic:
        topic = self._topics.get(name)
        if topic is None:
            if not name.startswith("/"):
                raise ValueError(f"topic names are absolute in navlab: {name!r} should start with '/'")
            topic = _Topic(name, latched=name in LATCHED_TOPICS)
            self._topics[name] = topic
        return topic

    def publish(self, name: str, msg: Any, publisher: str = "") -> None:
        """Deliver ``msg`` to every subscriber of ``name``, now, in subscription order."""
        topic = self._topics.get(name) or self._topic(name)
        info = self._infos.get(publisher)
        if info is None:
            info = self._infos[publisher] = MessageInfo(publisher)
        topic.latest = msg
        topic.latest_info = info
        topic.count += 1
        for callback, wants_info in topic.subscribers:
            if wants_info:
                callback(msg, info)
            else:
                callback(msg)

    def subscribe(self, name: str, callback: Callback) -> None:
        """Call ``callback(msg)`` for each message; latched topics replay their last one."""
        self._add(name, callback, False)

    def subscribe_with_info(self, name: str, callback: InfoCallback) -> None:
        """Like ``subscribe``, calling ``callback(msg, MessageInfo)``."""
        self._add(name, callback, True)

    def _add(self, name: str, callback: Callable, wants_info: bool) -> None:
        topic = self._topic(name)
        topic.subscribers.append((callback, wants_info))
        if topic.latched and topic.latest is not None:
            if wants_info:
                callback(topic.latest, topic.latest_info)
            else:
                callback(topic.latest)

    def unsubscribe(self, name: str, callback: Callable) -> None:
        topic = self._topic(name)
        topic.subscribers = [(c, w) for c, w in topic.subscribers if c != callback]

    def latest(self, name: str) -> Any:
        """The last message published on ``name``, or None."""
        topic = self._topics.get(name)
        return None if topic is None else topic.latest

    def names(self) -> list[str]:
        return sorted(self._topics)

    def message_count(self, name: str) -> int:
        topic = self._topics.get(name)
        return 0 if topic is None else topic.count
