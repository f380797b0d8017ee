"""SmoothPath (nav2_behavior_tree/plugins/action/smooth_path_action.cpp)."""

from __future__ import annotations

from core.bt.ports import input_port, output_port
from core.bt.status import NodeStatus
from core.messages import Path
from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode, seconds_port
from core.nav.smoother_server import SmoothPathGoal


class SmoothPath(BtActionNode):
    default_server = "smooth_path"
    ports = [input_port("unsmoothed_path", None, "Path to be smoothed", Path),
             input_port("max_smoothing_duration", 3.0, "Maximum smoothing duration", float),
             input_port("check_for_collisions", False,
                        "If true collision check will be performed after smoothing", bool),
             input_port("smoother_id", "", "", str),
             output_port("smoothed_path", None, "Path smoothed by SmootherServer node"),
             output_port("smoothing_duration", None, "Time taken to smooth path"),
             output_port("was_completed", None, "True if smoothing was not interrupted by time limit")]

    def on_tick(self, ctx: NavContext) -> SmoothPathGoal:
        return SmoothPathGoal(path=self.get_input("unsmoothed_path"),
                              smoother_id=self.get_input("smoother_id", ""),
                              max_smoothing_duration=seconds_port(self, "max_smoothing_duration"),
                              check_for_collisions=self.get_input("check_for_collisions"))

    def on_success(self) -> NodeStatus:
        path, completed = self.handle.result.value
        self.set_output("smoothed_path", path)
        self.set_output("smoothing_duration", self.handle.result.total_elapsed_time.seconds())
        self.set_output("was_completed", completed)
        return super().on_success()
