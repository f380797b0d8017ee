"""PathExpiringTimer (nav2_behavior_tree/plugins/condition/path_expiring_timer_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Path
from core.nav.behavior_tree.bt_utils import same_path


class PathExpiringTimer(ConditionNode):
    """Like TimeExpired, but a new ``path`` restarts the timer. The first tick ever (a member
    flag, not the status) returns FAILURE."""

    @staticmethod
    def provided_ports():
        return [input_port("seconds", 1.0, "period (s)"),
                input_port("path", None, "path whose update restarts the timer", type=Path)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._first = True
        self._start = 0
        self._period = 1.0
        self._path = None

    def tick(self) -> NodeStatus:
        now = self.now_ns()
        if self._first:
            self._period = self.get_input("seconds")
            self._path = self.get_input("path", None)
            self._first = False
            self._start = now
            return FAILURE
        path = self.get_input("path", None)
        if not same_path(path, self._path):
            self._path = path
            self._start = now
        if (now - self._start) * 1e-9 < self._period:
            return FAILURE
        self._start = now
        return SUCCESS
