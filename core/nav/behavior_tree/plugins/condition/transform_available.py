"""TransformAvailable (nav2_behavior_tree/plugins/condition/transform_available_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.nav.behavior_tree.nav_context import nav_context


class TransformAvailable(ConditionNode):
    """SUCCESS once TF can transform ``parent`` → ``child``; latched after the first success.
    Empty frames raise at activation, as Nav2."""

    @staticmethod
    def provided_ports():
        return [input_port("child", "", "child frame", type=str),
                input_port("parent", "", "parent frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._found = False

    def tick(self) -> NodeStatus:
        child, parent = self.get_input("child", ""), self.get_input("parent", "")
        if not self.status.is_active() and (not child or not parent):
            raise ValueError(f"TransformAvailable: child frame ('{child}') or parent frame "
                             f"('{parent}') not provided")
        if self._found:
            return SUCCESS
        if nav_context(self).tf.can_transform(child, parent):
            self._found = True
            return SUCCESS
        return FAILURE
