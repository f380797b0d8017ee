"""DriveOnHeading (nav2_behavior_tree/plugins/action/drive_on_heading_action.cpp)."""

from __future__ import annotations

from core.bt.ports import input_port
from core.messages import Point
from core.nav.actions import DriveOnHeadingGoal
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode, seconds_port


def drive_goal(node: BtActionNode, distance_port: str, speed_port: str) -> DriveOnHeadingGoal:
    """The DriveOnHeading / BackUp goal from the node's ports."""
    return DriveOnHeadingGoal(target=Point(node.get_input(distance_port), 0.0, 0.0),
                              speed=node.get_input(speed_port),
                              time_allowance=seconds_port(node, "time_allowance"),
                              disable_collision_checks=node.get_input("disable_collision_checks"))


class DriveOnHeading(BtActionNode):
    default_server = "drive_on_heading"
    ports = [input_port("dist_to_travel", 0.15, "Distance to travel", float),
             input_port("speed", 0.025, "Speed at which to travel", float),
             input_port("time_allowance", 10.0, "Allowed time for driving on heading", float),
             input_port("disable_collision_checks", False, "Disable collision checking", bool)]

    def on_tick(self, ctx: NavContext) -> DriveOnHeadingGoal:
        return drive_goal(self, "dist_to_travel", "speed")
