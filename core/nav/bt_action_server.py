"""What Nav2's BtActionServer (nav2_behavior_tree/bt_action_server_impl.hpp) does for each
navigator: load and build a tree in full, seed the blackboard with Nav2's keys, and pace the
BT loop at ``bt_loop_duration`` on the simulated clock."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Callable

from core import paths
from core.bt import BehaviorTreeFactory, Blackboard
from core.bt.monitor import StatusChangeLog
from core.bt.tree import Tree
from core.bt.xml_doc import read_tree_text
from core.nav.behavior_tree.nav_context import NavContext

if TYPE_CHECKING:
    from core.nav.bt_navigator_params import BtNavigatorParams

#: The navigators and the free runner are called at every physics step (the scheduler cannot
#: call them more often) and tick when ``bt_loop_duration`` has elapsed, so the period can
#: change while they run.
SCHEDULED_RATE_HZ = 1000.0
NS_PER_MS = 1_000_000


@dataclass
class LoadedTree:
    """A tree with its source, ready to tick."""

    tree: Tree
    xml: str
    source: str
    log: StatusChangeLog
    error: str = ""  # the last tick-time error (a node raised), shown by viewers


class LoopTimer:
    """Nav2's BT loop rate on the simulated clock: ``due(now_ns)`` is True once per
    ``period_ns``; the period may change between calls."""

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self._next_ns: int | None = None

    def due(self, now_ns: int) -> bool:
        if self._next_ns is not None and now_ns < self._next_ns:
            return False
        self._next_ns = (now_ns if self._next_ns is None else self._next_ns) + self.period_ns
        if self._next_ns <= now_ns:  # fell behind (a period shorter than the physics step)
            self._next_ns = now_ns + self.period_ns
        return True


class TreeHost:
    """Loads trees from XML with the shared factory and seeds Nav2's blackboard keys."""

    def __init__(self, factory: BehaviorTreeFactory, context: NavContext | None,
                 params: Callable[[], "BtNavigatorParams"]) -> None:
        self.factory = factory
        self.context = context
        self.params = params

    def load(self, xml: str, source: str) -> LoadedTree:
        """Parse and build in full (raises BTError with every diagnostic; nothing half-built)."""
        base_dir = FilePath(source).parent if source and not source.startswith("<") else paths.TREES
        blackboard = Blackboard.create()
        self.seed(blackboard)
        tree = self.factory.create_tree_from_text(xml, blackboard=blackboard, file_name=source,
                                                  base_dir=base_dir)
        return LoadedTree(tree, xml, source, StatusChangeLog(tree))

    def load_file(self, path: str | FilePath) -> LoadedTree:
        """``load`` from a file: unreadable, non-UTF-8 or oversized files raise BTError."""
        path = FilePath(path)
        return self.load(read_tree_text(path), str(path))

    def seed(self, bb: Blackboard) -> None:
        """Nav2's seeded keys: node, server_timeout, bt_loop_duration,
        wait_for_service_timeout, number_recoveries."""
        p = self.params()
        if self.context is not None:
            bb.set("node", self.context)
        bb.set("server_timeout", float(p.default_server_timeout))
        bb.set("bt_loop_duration", float(p.bt_loop_duration))
        bb.set("wait_for_service_timeout", float(p.wait_for_service_timeout))
        bb.set("number_recoveries", 0)

