"""navlab's teaching leaves: small robot-acting nodes for the lessons' trees (no Nav2 server
needed). ``register_teaching_nodes(factory, robot)`` registers DriveFor, Turn, WaitFor and
IsPathBlocked acting on a :class:`RobotInterface` (topics and clock, not the Session)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from core.nav.behavior_tree.teaching.is_path_blocked import IsPathBlocked
from core.nav.behavior_tree.teaching.motion import DriveFor, RobotAction, Turn, WaitFor
from core.nav.behavior_tree.teaching.robot_interface import RobotInterface, TopicRobot

if TYPE_CHECKING:
    from core.bt.factory import BehaviorTreeFactory

TEACHING_NODES: dict[str, type] = {"DriveFor": DriveFor, "Turn": Turn, "WaitFor": WaitFor,
                                   "IsPathBlocked": IsPathBlocked}


def register_teaching_nodes(factory: "BehaviorTreeFactory", robot: RobotInterface) -> None:
    """Register DriveFor, Turn, WaitFor and IsPathBlocked acting on ``robot``."""
    for node_id, cls in TEACHING_NODES.items():
        factory.register_node_type(node_id, cls, robot)


__all__ = ["DriveFor", "IsPathBlocked", "RobotAction", "RobotInterface", "TEACHING_NODES",
           "TopicRobot", "Turn", "WaitFor", "register_teaching_nodes"]
