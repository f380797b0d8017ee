"""GoalUpdatedController (nav2_behavior_tree/plugins/decorator/goal_updated_controller.cpp)."""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.status import RUNNING, NodeStatus
from core.nav.behavior_tree.bt_utils import GoalMemory, goal_ports


class GoalUpdatedController(DecoratorNode):
    """Tick the child on activation, when ``goal``/``goals`` changed, or while it runs."""

    __slots__ = ("_memory", "_updated")
    provided_ports = staticmethod(goal_ports)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._memory = GoalMemory()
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
