"""Nav2 ``nav2_behavior_tree`` nodes that need no navigation data.

Controls: PipelineSequence, RecoveryNode, RoundRobin. Decorators: SingleTrigger,
RateController, GoalUpdatedController. Conditions: GoalUpdated, GlobalUpdatedGoal.
Semantics per bt_semantics.md §2 (Nav2 main a3a9704; jazzy and humble differences noted);
the branch is chosen by the tree's ``nav2_distro`` (factory argument, default "main"); trees
in the v3 format always get the Humble behaviour.

:func:`register_placeholders_from_model` registers stand-in nodes for every node of a Nav2
``TreeNodesModel`` (e.g. nav2_tree_nodes.xml) that is not registered yet, so Nav2 trees can be
loaded and validated before the navigation nodes exist.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from lxml import etree

from core.bt.errors import LogicError
from core.bt.node import (ActionNodeBase, ConditionNode, ControlNode, DecoratorNode,
                          NodeConfig)
from core.bt.ports import PortDirection, PortInfo, input_port
from core.bt.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, NodeStatus, NodeType
from core.bt.xml_doc import safe_parser

if TYPE_CHECKING:
    from core.bt.factory import BehaviorTreeFactory

_OLD_DISTROS = {"humble", "iron", "jazzy", "kilted"}  # RoundRobin always wraps around


def _distro(node) -> str:
    return "humble" if node.config.version < 4 else node._ctx.nav2_distro


class PipelineSequence(ControlNode):
    """Ticks every child each tick; an earlier child still RUNNING (e.g. a RateController
    waiting) does not stop the pipeline from reaching the child that is furthest along."""

    __slots__ = ("_last",)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._last = 0

    def tick(self) -> NodeStatus:
        all_skipped = True
        for i, child in enumerate(self.children):
            s = child.execute_tick()
            if s is FAILURE:
                self.halt_children()
                self._last = 0
                return FAILURE
            if s is SUCCESS:
                all_skipped = False
            elif s is RUNNING:
                all_skipped = False
                if i >= self._last:
                    self._last = i
                    return RUNNING
            elif s is not SKIPPED:
                raise LogicError("Invalid status return from BT node", self.full_path)
        self.halt_children()
        self._last = 0
        return SKIPPED if all_skipped else SUCCESS

    def halt(self) -> None:
        ControlNode.halt(self)
        self._last = 0


class RecoveryNode(ControlNode):
    """Two children: the main action and a recovery. When the action fails, run the
    recovery; if it succeeds, retry the action in the same tick, up to ``number_of_retries``.
    The child count is checked at tick time, as in Nav2."""

    __slots__ = ("_idx", "_retries", "_num")

    @staticmethod
    def provided_ports():
        return [input_port("number_of_retries", 1, "how many times to run the recovery")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._idx = 0
        self._retries = 0
        self._num = None

    def tick(self) -> NodeStatus:
        humble = _distro(self) == "humble"
        if self._num is None or not humble:  # Humble reads the port once
            self._num = self.get_input("number_of_retries")
        num = self._num
        if len(self.children) != 2:
            raise LogicError(f"Recovery Node '{self.name}' must only have 2 children.",
                             self.full_path)
        self.set_status(RUNNING)
        while self._idx < 2 and self._retries <= num:
            child = self.children[self._idx]
            s = child.execute_tick()
            if self._idx == 0:
                if s is SKIPPED and not humble:
                    self.halt()
                    return SKIPPED
                if s is SUCCESS:
                    if not humble:
                        self.halt_child(1)
                    self.halt()
                    return SUCCESS
                if s is RUNNING:
                    return RUNNING
                if s is FAILURE:
                    if self._retries < num:
                        self.halt_child(0)
                        self._idx = 1
                        continue
                    self.halt()
                    return FAILURE
                raise LogicError("A child node must never return IDLE", self.full_path)
            if s is SKIPPED and not humble:
                self._idx = 0
                self.halt_child(1)
                return FAILURE
            if s is RUNNING:
                return RUNNING
            if s is SUCCESS:
                self.halt_child(1)
                self._retries += 1
                self._idx = 0
            elif s is FAILURE:
                self.halt()
                return FAILURE
            else:
                raise LogicError("A child node must never return IDLE", self.full_path)
        self.halt()
        return FAILURE

    def budget_explanation(self) -> str:
        """Why this node used up a tick's budget (core.bt.budget)."""
        return (f"number_of_retries={self._num}: the first child fails and the recovery "
                f"succeeds at once, so it retries {self._num} times within one tick")

    def halt(self) -> None:
        ControlNode.halt(self)
        self._retries = 0
        self._idx = 0


class RoundRobin(ControlNode):
    """Each activation starts at the child after the last one that completed. Main/lyrical:
    ``wrap_around`` (default false) and the quirk that a last child's SUCCESS without
    wrap-around returns FAILURE; humble/jazzy/kilted always wrap."""

    __slots__ = ("_idx", "_failed")

    @staticmethod
    def provided_ports():
        return [input_port("wrap_around", False, "start again at the first child after the "
                                                 "last one (Nav2 main)")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._idx = 0
        self._failed = 0

    def tick(self) -> NodeStatus:
        distro = _distro(self)
        wrap = True if distro in _OLD_DISTROS else self.get_input("wrap_around")
        n = len(self.children)
        self.set_status(RUNNING)
        skipped = 0
        while self._failed + skipped < n:
            child = self.children[self._idx]
            s = child.execute_tick()
            if s is not RUNNING:
                self._idx += 1
                if self._idx == n:
                    if not wrap:
                        if s is FAILURE:
                            self._failed += 1
                        elif s is SKIPPED:
                            skipped += 1
                        break
                    self._idx = 0
            if s is SUCCESS:
                self._failed = 0
                self.halt_children()
                return SUCCESS
            if s is FAILURE:
                self._failed += 1
            elif s is SKIPPED:
                skipped += 1
            elif s is RUNNING:
                return RUNNING
            else:
                raise LogicError("Invalid status return from BT node", self.full_path)
        all_skipped = skipped == n
        self.halt()
        return SKIPPED if all_skipped else FAILURE

    def halt(self) -> None:
        ControlNode.halt(self)
        self._idx = 0
        self._failed = 0


class SingleTrigger(DecoratorNode):
    """Tick the child once per activation; afterwards FAILURE until reset to IDLE."""

    __slots__ = ("_first",)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._first = True

    def tick(self) -> NodeStatus:
        if not self.status.is_active():
            self._first = True
        self.set_status(RUNNING)
        if self._first:
            s = self.tick_child()
            if s is RUNNING or s is SKIPPED:
                return s
            self._first = False
            return s
        return FAILURE


class RateController(DecoratorNode):
    """Tick the child at most at ``hz`` (simulated time). While waiting it returns RUNNING,
    so a PipelineSequence moves on to the next child."""

    __slots__ = ("_start", "_first", "_period_ns")

    @staticmethod
    def provided_ports():
        return [input_port("hz", 10.0, "rate")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._start = 0
        self._first = True
        self._period_ns = None

    def _read_period(self) -> None:
        try:
            hz = float(self.get_input("hz"))
        except Exception:  # unparseable: Nav2's initialize() preset
            hz = 1.0
        self._period_ns = int(1e9 / hz) if hz > 0 else 0

    def tick(self) -> NodeStatus:
        humble = _distro(self) == "humble"
        restart = self.status is IDLE if humble else not self.status.is_active()
        if restart:
            if self._period_ns is None or not humble:
                self._read_period()
            self._start = self.now_ns()
            self._first = True
        self.set_status(RUNNING)
        child = self.children[0]
        if (self._first or child.status is RUNNING
                or self.now_ns() - self._start >= self._period_ns):
            self._first = False
            s = self.tick_child()
            if s is SUCCESS:
                self._start = self.now_ns()
            return s
        return self.status


def _input_or_blackboard(node, key: str) -> Any:
    """Nav2 ``BT::getInputOrBlackboard``: the port if set, else the same-named key."""
    if node.has_input(key):
        return node.get_input(key, None)
    return node.config.blackboard.get(key, None)


def _goal_ports() -> list[PortInfo]:
    return [input_port("goal", None, "destination"), input_port("goals", None, "poses")]


class _GoalMemory:
    """The last ``goal``/``goals`` a node saw (port if set, else the blackboard key)."""

    __slots__ = ("goal", "goals")

    def __init__(self) -> None:
        self.goal = self.goals = None

    def remember(self, node) -> None:
        self.goal, self.goals = _input_or_blackboard(node, "goal"), _input_or_blackboard(node, "goals")

    def update(self, node) -> bool:
        """Read the goals again; True (and remembered) if they changed."""
        goal, goals = _input_or_blackboard(node, "goal"), _input_or_blackboard(node, "goals")
        if goal != self.goal or goals != self.goals:
            self.goal, self.goals = goal, goals
            return True
        return False


class GoalUpdatedController(DecoratorNode):
    """Tick the child on activation, when ``goal``/``goals`` changed, or while it runs."""

    __slots__ = ("_memory", "_updated")
    provided_ports = staticmethod(_goal_ports)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._memory = _GoalMemory()
        self._updated = False

    def tick(self) -> NodeStatus:
        if not self.status.is_active():
            self._memory.remember(self)
            self._updated = True
        self.set_status(RUNNING)
        if self._memory.update(self):
            self._updated = True
        if self.children[0].status is RUNNING or self._updated:
            self._updated = False
            return self.tick_child()
        return self.status


class GoalUpdated(ConditionNode):
    """FAILURE on activation (stores the goal); then SUCCESS when the goal changed. Under a
    reactive parent that resets it every tick it never fires (Nav2 #6082), as upstream."""

    __slots__ = ("_memory",)
    provided_ports = staticmethod(_goal_ports)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._memory = _GoalMemory()

    def tick(self) -> NodeStatus:
        if not self.status.is_active():
            self._memory.remember(self)
            return FAILURE
        return SUCCESS if self._memory.update(self) else FAILURE


class GlobalUpdatedGoal(ConditionNode):
    """SUCCESS on its first tick ever, then SUCCESS whenever the goal changed."""

    __slots__ = ("_memory", "_first")
    provided_ports = staticmethod(_goal_ports)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._memory = _GoalMemory()
        self._first = True

    def tick(self) -> NodeStatus:
        if self._first:
            self._first = False
            self._memory.remember(self)
            return SUCCESS
        return SUCCESS if self._memory.update(self) else FAILURE


NAV2_NODES: dict[str, type] = {
    "PipelineSequence": PipelineSequence,
    "RecoveryNode": RecoveryNode,
    "RoundRobin": RoundRobin,
    "SingleTrigger": SingleTrigger,
    "RateController": RateController,
    "GoalUpdatedController": GoalUpdatedController,
    "GoalUpdated": GoalUpdated,
    "GlobalUpdatedGoal": GlobalUpdatedGoal,
}


def register_nav2_nodes(factory: "BehaviorTreeFactory") -> None:
    """Register the Nav2 nodes of this module (skipping IDs already registered)."""
    for node_id, cls in NAV2_NODES.items():
        if not factory.is_registered(node_id):
            factory.register_node_type(node_id, cls)


# --- placeholders from a TreeNodesModel ---------------------------------------------------

class PlaceholderAction(ActionNodeBase):
    """Stand-in for a node that is declared but not implemented yet: returns ``result``."""

    __slots__ = ()
    result = FAILURE

    def tick(self) -> NodeStatus:
        return self.result


class PlaceholderCondition(ConditionNode):
    __slots__ = ()

    def tick(self) -> NodeStatus:
        return FAILURE


class PlaceholderDecorator(DecoratorNode):
    __slots__ = ()

    def tick(self) -> NodeStatus:
        return self.tick_child()


class PlaceholderControl(ControlNode):
    """Behaves as a Sequence without memory."""

    __slots__ = ()

    def tick(self) -> NodeStatus:
        for child in self.children:
            s = child.execute_tick()
            if s is not SUCCESS and s is not SKIPPED:
                if s is FAILURE:
                    self.reset_children()
                return s
        self.reset_children()
        return SUCCESS


_PLACEHOLDER = {NodeType.ACTION: PlaceholderAction, NodeType.CONDITION: PlaceholderCondition,
                NodeType.DECORATOR: PlaceholderDecorator, NodeType.CONTROL: PlaceholderControl}

_DIRECTIONS = {"input_port": PortDirection.INPUT, "output_port": PortDirection.OUTPUT,
               "inout_port": PortDirection.INOUT}


def read_tree_nodes_model(path: str | Path) -> dict[str, tuple[NodeType, list[PortInfo]]]:
    """Node ID → (kind, ports) from the ``<TreeNodesModel>`` of an XML file."""
    doc = etree.parse(str(path), safe_parser())
    out: dict[str, tuple[NodeType, list[PortInfo]]] = {}
    for model in doc.getroot().iter("TreeNodesModel"):
        for el in model:
            if not isinstance(el.tag, str) or el.tag not in NodeType._value2member_map_:
                continue
            kind = NodeType(el.tag)
            ports = [PortInfo(p.get("name"), _DIRECTIONS[p.tag], None, p.get("default"),
                              (p.text or "").strip())
                     for p in el if isinstance(p.tag, str) and p.tag in _DIRECTIONS]
            out[el.get("ID")] = (kind, ports)
    return out


def register_placeholders_from_model(factory: "BehaviorTreeFactory", path: str | Path,
                                     extra_ports: dict[str, list[PortInfo]] | None = None
                                     ) -> list[str]:
    """Register placeholder nodes for every model entry not yet registered; returns the IDs
    registered. ``extra_ports`` adds ports the model file lacks."""
    done = []
    for node_id, (kind, ports) in read_tree_nodes_model(path).items():
        if kind is NodeType.SUBTREE or factory.is_registered(node_id):
            continue
        ports = list(ports) + list((extra_ports or {}).get(node_id, []))
        factory.register_node_type(node_id, _PLACEHOLDER[kind], ports=ports)
        done.append(node_id)
    return done
