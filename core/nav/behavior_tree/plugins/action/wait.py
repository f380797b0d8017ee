"""Wait (nav2_behavior_tree/plugins/action/wait_action.cpp)."""

from __future__ import annotations

from core.bt.ports import input_port
from core.messages import Duration
from core.nav.actions import WaitGoal
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode, seconds_input


class Wait(BtActionNode):
    default_server = "wait"
    ports = [input_port("wait_duration", 1.0, "Wait time", float)]

    def on_tick(self, ctx: NavContext) -> WaitGoal:
        self.increment_recovery_count()
        # Nav2's Wait node: "Wait duration is negative or zero. Setting to positive."
        return WaitGoal(time=Duration.from_seconds(abs(seconds_input(self, "wait_duration"))))
