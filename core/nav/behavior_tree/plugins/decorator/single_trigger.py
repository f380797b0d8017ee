"""SingleTrigger (nav2_behavior_tree/plugins/decorator/single_trigger_node.cpp)."""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.status import FAILURE, RUNNING, SKIPPED, NodeStatus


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
