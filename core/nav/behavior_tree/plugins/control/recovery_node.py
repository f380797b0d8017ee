"""RecoveryNode (nav2_behavior_tree/plugins/control/recovery_node.cpp), with Humble's
differences (the port read once, no SKIPPED handling)."""

from __future__ import annotations

from core.bt.errors import LogicError
from core.bt.node import ControlNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, RUNNING, SKIPPED, SUCCESS, NodeStatus
from core.nav.behavior_tree.bt_utils import branch_of


class RecoveryNode(ControlNode):
    """Two children: the main action and a recovery. When the action fails, run the
    recovery; if it succeeds, retry the action in the same tick, up to ``number_of_retries``.
    The child count is checked at tick time, as in Nav2."""

    __slots__ = ("_idx", "_retries", "_num", "_distro")

    @staticmethod
    def provided_ports():
        return [input_port("number_of_retries", 1, "how many times to run the recovery")]

    def __init__(self, name: str, config: NodeConfig, distro: str = "main"):
        super().__init__(name, config)
        self._idx = 0
        self._retries = 0
        self._num = None
        self._distro = distro

    def tick(self) -> NodeStatus:
        humble = branch_of(self, self._distro) == "humble"
        if self._num is None or not humble:  # Humble reads the port once
            self._num = self.get_input("number_of_retries")
        if len(self.children) != 2:
            raise LogicError(f"Recovery Node '{self.name}' must only have 2 children.",
                             self.full_path)
        self.set_status(RUNNING)
        while self._idx < 2 and self._retries <= self._num:
            s = self.children[self._idx].execute_tick()
            result = self._main(s, humble) if self._idx == 0 else self._recovery(s, humble)
            if result is not None:
                return result
        self.halt()
        return FAILURE

    def _main(self, s: NodeStatus, humble: bool) -> NodeStatus | None:
        """The first child returned ``s``: the node's status, or None to go on looping."""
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
            if self._retries < self._num:
                self.halt_child(0)
                self._idx = 1
                return None
            self.halt()
            return FAILURE
        raise LogicError("A child node must never return IDLE", self.full_path)

    def _recovery(self, s: NodeStatus, humble: bool) -> NodeStatus | None:
        """The recovery child returned ``s``."""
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
            return None
        if s is FAILURE:
            self.halt()
            return FAILURE
        raise LogicError("A child node must never return IDLE", self.full_path)

    def budget_explanation(self) -> str:
        """Why this node used up a tick's budget (core.bt.budget)."""
        return (f"number_of_retries={self._num}: the first child fails and the recovery "
                f"succeeds at once, so it retries {self._num} times within one tick")

    def halt(self) -> None:
        ControlNode.halt(self)
        self._retries = 0
        self._idx = 0
