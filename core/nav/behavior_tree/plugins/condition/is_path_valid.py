"""IsPathValid (Nav2 Jazzy/Humble nav2_behavior_tree/plugins/condition/is_path_valid_condition.cpp;
Nav2 main replaced it with the ValidatePath action)."""

from __future__ import annotations

from core.bt.node import ConditionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Path
from core.nav.behavior_tree.nav_context import nav_context


class IsPathValid(ConditionNode):
    """Jazzy/Humble: SUCCESS when planner_server's IsPathValid says the path is free (no pose
    from the robot's on lies on a lethal cell of the global costmap)."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "path to check", type=Path),
                input_port("server_timeout", None, "service timeout (ms)", type=int),
                input_port("max_cost", 253, "cost at or above which a pose is invalid (Jazzy: "
                                            "lethal or inscribed)"),
                input_port("consider_unknown_as_obstacle", False, "unknown cells block")]

    def tick(self) -> NodeStatus:
        path = self.get_input("path", None)
        if path is None:
            return FAILURE
        ok = nav_context(self).is_path_valid(path, self.get_input("max_cost"),
                                             self.get_input("consider_unknown_as_obstacle"))
        return SUCCESS if ok else FAILURE
