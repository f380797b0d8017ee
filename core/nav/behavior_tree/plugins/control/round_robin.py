"""RoundRobin (nav2_behavior_tree/plugins/control/round_robin_node.cpp): main's
``wrap_around`` port, and the older branches that always wrap."""

from __future__ import annotations

from core.bt.errors import LogicError
from core.bt.node import ControlNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, RUNNING, SKIPPED, SUCCESS, NodeStatus
from core.nav.behavior_tree.bt_utils import branch_of

_ALWAYS_WRAP = {"humble", "iron", "jazzy", "kilted"}


class RoundRobin(ControlNode):
    """Each activation starts at the child after the last one that completed. Main/lyrical:
    ``wrap_around`` (default false) and the quirk that a last child's SUCCESS without
    wrap-around returns FAILURE; humble/jazzy/kilted always wrap."""

    __slots__ = ("_idx", "_failed", "_distro")

    @staticmethod
    def provided_ports():
        return [input_port("wrap_around", False, "start again at the first child after the "
                                                 "last one (Nav2 main)")]

    def __init__(self, name: str, config: NodeConfig, distro: str = "main"):
        super().__init__(name, config)
        self._idx = 0
        self._failed = 0
        self._distro = distro

    def tick(self) -> NodeStatus:
        wrap = branch_of(self, self._distro) in _ALWAYS_WRAP or self.get_input("wrap_around")
        n = len(self.children)
        self.set_status(RUNNING)
        skipped = 0
        while self._failed + skipped < n:
            s = self.children[self._idx].execute_tick()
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
