"""RateController (nav2_behavior_tree/plugins/decorator/rate_controller.cpp)."""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import IDLE, RUNNING, SUCCESS, NodeStatus
from core.nav.behavior_tree.bt_utils import branch_of


class RateController(DecoratorNode):
    """Tick the child at most at ``hz`` (simulated time). While waiting it returns RUNNING,
    so a PipelineSequence moves on to the next child. Humble reads ``hz`` once and restarts
    only from IDLE."""

    __slots__ = ("_start", "_first", "_period_ns", "_distro")

    @staticmethod
    def provided_ports():
        return [input_port("hz", 10.0, "rate")]

    def __init__(self, name: str, config: NodeConfig, distro: str = "main"):
        super().__init__(name, config)
        self._start = 0
        self._first = True
        self._period_ns = None
        self._distro = distro

    def _read_period(self) -> None:
        try:
            hz = float(self.get_input("hz"))
        except Exception:  # unparseable: Nav2's initialize() preset
            hz = 1.0
        self._period_ns = int(1e9 / hz) if hz > 0 else 0

    def tick(self) -> NodeStatus:
        humble = branch_of(self, self._distro) == "humble"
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
