"""ConcatenatePaths (nav2_behavior_tree/plugins/action/concatenate_paths_action.cpp)."""

from __future__ import annotations

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Header, Path


class ConcatenatePaths(ActionNodeBase):
    """``output_path`` = ``input_path1`` + ``input_path2`` (header of the first non-empty
    header); FAILURE when both are empty."""

    @staticmethod
    def provided_ports():
        return [input_port("input_path1", None, "first path", type=Path),
                input_port("input_path2", None, "second path", type=Path),
                output_port("output_path", None, "concatenated path", type=Path)]

    def tick(self) -> NodeStatus:
        a = self.get_input("input_path1", None) or Path()
        b = self.get_input("input_path2", None) or Path()
        if not a.poses and not b.poses:
            return FAILURE
        header = a.header if a.header != Header() else b.header
        self.set_output("output_path", Path(header, list(a.poses) + list(b.poses)))
        return SUCCESS
