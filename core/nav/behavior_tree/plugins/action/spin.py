"""Spin (nav2_behavior_tree/plugins/action/spin_action.cpp)."""

from __future__ import annotations

from core.bt.ports import input_port
from core.nav.actions import SpinGoal
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode, seconds_port


class Spin(BtActionNode):
    default_server = "spin"
    ports = [input_port("spin_dist", 1.57, "Spin distance", float),
             input_port("time_allowance", 10.0, "Allowed time for spinning", float),
             input_port("is_recovery", True, "True if recovery", bool),
             input_port("disable_collision_checks", False, "Disable collision checking", bool)]

    def on_tick(self, ctx: NavContext) -> SpinGoal:
        if self.get_input("is_recovery"):
            self.increment_recovery_count()
        return SpinGoal(target_yaw=self.get_input("spin_dist"),
                        time_allowance=seconds_port(self, "time_allowance"),
                        disable_collision_checks=self.get_input("disable_collision_checks"))
