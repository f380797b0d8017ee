"""Scripted leaves for testing trees (the convention of bt_cases.md §A).

A :class:`LeafScripts` book gives each leaf, by instance name, a script of letters: the i-th
tick returns the i-th letter (S, F, R, K = SKIPPED, I = IDLE) and the last letter repeats; a
halt does not rewind it. The book records every tick and every halt::

    book = LeafScripts(factory)          # registers Leaf (action) and Cond (condition)
    book.set(a="RRS", c="S")
    tree = factory.create_tree_from_text('<root ...><Sequence><Cond name="c"/><Leaf name="a"/>')
    tree.tick_exactly_once(); book.ticked  # ['c', 'a']
"""

from __future__ import annotations

from collections import Counter

from core.bt.node import ActionNodeBase, NodeConfig, StatefulActionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus

LETTERS = {"S": NodeStatus.SUCCESS, "F": NodeStatus.FAILURE, "R": NodeStatus.RUNNING,
           "K": NodeStatus.SKIPPED, "I": NodeStatus.IDLE}


class LeafScripts:
    """Scripts and records for :class:`ScriptedLeaf` nodes."""

    def __init__(self, factory=None, action_id: str = "Leaf", condition_id: str = "Cond"):
        self.scripts: dict[str, str] = {}
        self.positions: Counter = Counter()
        self.ticked: list[str] = []
        self.halted: list[str] = []
        self.counts: Counter = Counter()
        if factory is not None:
            factory.register_node_type(action_id, ScriptedLeaf, self)
            factory.register_node_type(condition_id, ScriptedLeaf, self)

    def set(self, **scripts: str) -> None:
        """Give leaves new scripts (their position restarts at the first letter)."""
        for name, script in scripts.items():
            self.scripts[name] = script
            self.positions[name] = 0

    def next_status(self, name: str) -> NodeStatus:
        script = self.scripts.get(name, "S")
        i = self.positions[name]
        self.positions[name] = i + 1
        self.ticked.append(name)
        self.counts[name] += 1
        return LETTERS[script[min(i, len(script) - 1)]]

    def clear_log(self) -> None:
        self.ticked.clear()
        self.halted.clear()


class ScriptedLeaf(ActionNodeBase):
    """A leaf whose statuses come from a :class:`LeafScripts` book."""

    def __init__(self, name: str, config: NodeConfig, book: LeafScripts):
        super().__init__(name, config)
        self.book = book

    def tick(self) -> NodeStatus:
        return self.book.next_status(self.name)

    def halt(self) -> None:
        if self.status is RUNNING:
            self.book.halted.append(self.name)
        self.reset_status()


class TimedAction(StatefulActionNode):
    """RUNNING for ``msec`` of simulated time after it starts, then ``result``."""

    @staticmethod
    def provided_ports():
        return [input_port("msec", 100, "duration in milliseconds"),
                input_port("result", NodeStatus.SUCCESS, "final status")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self.end_ns = 0
        self.halted = 0
        self.results: Counter = Counter()

    def on_start(self) -> NodeStatus:
        self.end_ns = self.now_ns() + self.get_input("msec") * 1_000_000
        return self.on_running()

    def on_running(self) -> NodeStatus:
        if self.now_ns() >= self.end_ns:
            r = self.get_input("result")
            self.results[r] += 1
            return r
        return RUNNING

    def on_halted(self) -> None:
        self.halted += 1


__all__ = ["LETTERS", "LeafScripts", "ScriptedLeaf", "TimedAction", "SUCCESS", "FAILURE"]
