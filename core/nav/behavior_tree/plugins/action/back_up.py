"""BackUp (nav2_behavior_tree/plugins/action/back_up_action.cpp)."""

from __future__ import annotations

from core.bt.ports import input_port
from core.nav.actions import DriveOnHeadingGoal
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode
from core.nav.behavior_tree.plugins.action.drive_on_heading import drive_goal


class BackUp(BtActionNode):
    default_server = "backup"
    ports = [input_port("backup_dist", 0.15, "Distance to backup", float),
             input_port("backup_speed", 0.025, "Speed at which to backup", float),
             input_port("time_allowance", 10.0, "Allowed time for reversing", float),
             input_port("disable_collision_checks", False, "Disable collision checking", bool)]

    def on_tick(self, ctx: NavContext) -> DriveOnHeadingGoal:
        self.increment_recovery_count()
        return drive_goal(self, "backup_dist", "backup_speed")
