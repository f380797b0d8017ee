"""GetNextFewGoals (nav2_behavior_tree/plugins/action/get_next_few_goals_action.cpp)."""

from __future__ import annotations

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Goals
from core.nav.behavior_tree.conversions import goal_list, same_container


class GetNextFewGoals(ActionNodeBase):
    """``output_goals`` = the first ``num_goals`` of ``input_goals``; FAILURE if none."""

    @staticmethod
    def provided_ports():
        return [input_port("num_goals", None, "how many goals to take", type=int),
                input_port("input_goals", None, "goals", type=Goals),
                output_port("output_goals", None, "the first goals", type=Goals)]

    def tick(self) -> NodeStatus:
        raw = self.get_input("input_goals", None)
        goals = goal_list(raw)
        if not goals:
            return FAILURE
        n = max(0, self.get_input("num_goals", 0))
        self.set_output("output_goals", same_container(raw, goals[:n]))
        return SUCCESS
