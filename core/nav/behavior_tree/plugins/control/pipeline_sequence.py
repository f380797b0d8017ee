"""PipelineSequence (nav2_behavior_tree/plugins/control/pipeline_sequence.cpp)."""

from __future__ import annotations

from core.bt.errors import LogicError
from core.bt.node import ControlNode, NodeConfig
from core.bt.status import FAILURE, RUNNING, SKIPPED, SUCCESS, NodeStatus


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
