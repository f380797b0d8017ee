"""PathLongerOnApproach (nav2_behavior_tree/plugins/decorator/path_longer_on_approach.cpp)."""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import RUNNING, SKIPPED, SUCCESS, NodeStatus
from core.messages import Path
from core.nav.geometry_utils import calculate_path_length


class PathLongerOnApproach(DecoratorNode):
    """Ticks the child only when, for the same goal, a new ``path`` arrives while the old one
    is shorter than ``prox_len`` and the new one is more than ``length_factor`` times longer
    (e.g. someone stepped in front of the robot near the goal). Otherwise SUCCESS."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "planned path", type=Path),
                input_port("prox_len", 3.0, "proximity length (m)"),
                input_port("length_factor", 2.0, "how much longer counts as longer")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._old = Path()
        self._first = True

    @staticmethod
    def path_updated(new: Path, old: Path) -> bool:
        """nav2_util::isPathUpdated: same final position, different pose count."""
        return (bool(old.poses) and bool(new.poses) and len(new.poses) != len(old.poses)
                and old.poses[-1].pose.position == new.poses[-1].pose.position)

    def tick(self) -> NodeStatus:
        new = self.get_input("path", None) or Path()
        prox, factor = self.get_input("prox_len"), self.get_input("length_factor")
        old = self._old
        if not self._first and (not old.poses or not new.poses
                                or old.poses[-1].pose != new.poses[-1].pose):
            self._first = True
        self.set_status(RUNNING)
        if (self.path_updated(new, old) and calculate_path_length(old.poses) < prox
                and calculate_path_length(new.poses) > factor * calculate_path_length(old.poses)
                and not self._first):
            s = self.tick_child()
            if s is RUNNING or s is SKIPPED:
                return s
            self._old = new
            self.reset_child()
            return s
        self._old = new
        self._first = False
        return SUCCESS
