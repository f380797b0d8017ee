"""InitialPoseReceived (nav2_behavior_tree/plugins/condition/
initial_pose_received_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.nav.behavior_tree.bt_utils import input_or_blackboard


class InitialPoseReceived(ConditionNode):
    """``initial_pose_received`` (port or blackboard) true → SUCCESS."""

    @staticmethod
    def provided_ports():
        return [input_port("initial_pose_received", None, "whether an initial pose was set",
                           type=bool)]

    def tick(self) -> NodeStatus:
        return SUCCESS if input_or_blackboard(self, "initial_pose_received") is True else FAILURE
