"""GoalUpdated and GlobalUpdatedGoal (nav2_behavior_tree/plugins/condition/
goal_updated_condition.cpp, globally_updated_goal_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode, NodeConfig
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.nav.behavior_tree.bt_utils import GoalMemory, goal_ports


class GoalUpdated(ConditionNode):
    """FAILURE on activation (stores the goal); then SUCCESS when the goal changed. Under a
    reactive parent that resets it every tick it never fires (Nav2 #6082), as upstream."""

    __slots__ = ("_memory",)
    provided_ports = staticmethod(goal_ports)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._memory = GoalMemory()

    def tick(self) -> NodeStatus:
        if not self.status.is_active():
            self._memory.remember(self)
            return FAILURE
        return SUCCESS if self._memory.update(self) else FAILURE


class GlobalUpdatedGoal(ConditionNode):
    """SUCCESS on its first tick ever, then SUCCESS whenever the goal changed."""

    __slots__ = ("_memory", "_first")
    provided_ports = staticmethod(goal_ports)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._memory = GoalMemory()
        self._first = True

    def tick(self) -> NodeStatus:
        if self._first:
            self._first = False
            self._memory.remember(self)
            return SUCCESS
        return SUCCESS if self._memory.update(self) else FAILURE
