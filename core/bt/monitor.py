"""Monitoring: a status-change log (the content of nav2_msgs/BehaviorTreeLog) and per-node
statistics (BT.CPP ``TreeObserver`` style), both on the tree's simulated clock.

    log = StatusChangeLog(tree)          # attaches itself as a status observer
    tree.tick_once()
    for ev in log.drain(): ...           # StatusChange(stamp_ns, uid, path, previous, current)
    stats = TreeStatistics(tree)         # transitions, success/failure counts, RUNNING time
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from core.bt.status import FAILURE, IDLE, RUNNING, SUCCESS, NodeStatus
from core.messages import Time


@dataclass(frozen=True)
class StatusChange:
    """One transition: nav2_msgs/BehaviorTreeStatusChange plus the node path."""

    stamp_ns: int
    uid: int
    path: str
    node_name: str
    previous: NodeStatus
    current: NodeStatus

    def to_dict(self) -> dict:
        return {"stamp_ns": self.stamp_ns, "uid": self.uid, "path": self.path,
                "node_name": self.node_name, "previous_status": self.previous.name,
                "current_status": self.current.name}


class StatusChangeLog:
    """Records every stored status change of ``tree`` (bounded to ``maxlen`` events)."""

    def __init__(self, tree, maxlen: int = 10_000):
        self.tree = tree
        self.events: deque[StatusChange] = deque(maxlen=maxlen)
        self._cursor = 0
        self._total = 0
        tree.add_status_observer(self._on_change)

    def _on_change(self, node, prev: NodeStatus, cur: NodeStatus) -> None:
        self.events.append(StatusChange(self.tree.clock(), node.uid, node.full_path, node.name,
                                        prev, cur))
        self._total += 1

    def drain(self) -> list[StatusChange]:
        """Events recorded since the last drain (oldest first)."""
        new = self._total - self._cursor
        self._cursor = self._total
        if new <= 0:
            return []
        return list(self.events)[-min(new, len(self.events)):]

    def detach(self) -> None:
        self.tree.remove_status_observer(self._on_change)

    def to_behavior_tree_log(self, events: list[StatusChange] | None = None) -> dict:
        """nav2_msgs/BehaviorTreeLog as a dict: ``timestamp`` and ``event_log`` entries with
        builtin_interfaces Time stamps, node_name, uid, previous/current status names."""
        events = list(self.events) if events is None else events
        return {"timestamp": Time.from_nanoseconds(self.tree.clock()),
                "event_log": [{"timestamp": Time.from_nanoseconds(e.stamp_ns),
                               "node_name": e.node_name, "uid": e.uid,
                               "previous_status": e.previous.name,
                               "current_status": e.current.name} for e in events]}


@dataclass
class NodeStatistics:
    """Per-node counters (BT.CPP TreeObserver fields) and simulated time spent RUNNING."""

    transitions_count: int = 0
    success_count: int = 0
    failure_count: int = 0
    last_result: NodeStatus = IDLE
    current_status: NodeStatus = IDLE
    last_timestamp_ns: int = 0
    running_since_ns: int | None = None
    running_time_ns: int = 0


class TreeStatistics:
    """Per-node statistics keyed by uid; tick counts are ``node.tick_count``."""

    def __init__(self, tree):
        self.tree = tree
        self.stats: dict[int, NodeStatistics] = {n.uid: NodeStatistics() for n in tree.nodes}
        tree.add_status_observer(self._on_change)

    def _on_change(self, node, prev: NodeStatus, cur: NodeStatus) -> None:
        st = self.stats[node.uid]
        now = self.tree.clock()
        st.transitions_count += 1
        st.current_status = cur
        st.last_timestamp_ns = now
        if cur is SUCCESS:
            st.success_count += 1
            st.last_result = cur
        elif cur is FAILURE:
            st.failure_count += 1
            st.last_result = cur
        if cur is RUNNING and st.running_since_ns is None:
            st.running_since_ns = now
        elif cur is not RUNNING and st.running_since_ns is not None:
            st.running_time_ns += now - st.running_since_ns
            st.running_since_ns = None

    def __getitem__(self, uid: int) -> NodeStatistics:
        return self.stats[uid]

    def detach(self) -> None:
        self.tree.remove_status_observer(self._on_change)
