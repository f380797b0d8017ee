"""TimeExpired (nav2_behavior_tree/plugins/condition/time_expired_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus


class TimeExpired(ConditionNode):
    """FAILURE on activation (starts the timer); then SUCCESS each time ``seconds`` of
    simulated time have passed (the timer restarts)."""

    @staticmethod
    def provided_ports():
        return [input_port("seconds", 1.0, "period (s)")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._start = 0

    def tick(self) -> NodeStatus:
        now = self.now_ns()
        if not self.status.is_active():
            self._start = now
            return FAILURE
        if (now - self._start) * 1e-9 < self.get_input("seconds"):
            return FAILURE
        self._start = now
        return SUCCESS
