"""SpeedController (nav2_behavior_tree/plugins/decorator/speed_controller.cpp)."""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import RUNNING, NodeStatus
from core.messages import Goals, PoseStamped
from core.nav.behavior_tree.bt_utils import input_or_blackboard
from core.nav.behavior_tree.nav_context import nav_context


class SpeedController(DecoratorNode):
    """A RateController whose rate follows the robot's speed: ``min_rate`` at ``min_speed``
    up to ``max_rate`` at ``max_speed`` (linear, clamped). The period is recomputed each time
    it expires; a new goal resets it to 1/``max_rate`` and ticks the child at once."""

    @staticmethod
    def provided_ports():
        return [input_port("min_rate", 0.1, "minimum tick rate (Hz)"),
                input_port("max_rate", 1.0, "maximum tick rate (Hz)"),
                input_port("min_speed", 0.0, "speed (m/s) at and below which min_rate applies"),
                input_port("max_speed", 0.5, "speed (m/s) at and above which max_rate applies"),
                input_port("goal", None, "destination", type=PoseStamped),
                input_port("goals", None, "goals", type=Goals)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        for port in ("min_rate", "max_rate"):
            rate = self._literal(port)
            if rate is not None and rate <= 0.0:
                raise ValueError(f"SpeedController node cannot have rate <= 0.0 ({port}={rate})")
        self._period = 1.0
        self._start = 0
        self._first = False
        self._goal = self._goals = None

    def _literal(self, port: str):
        spec = self._in.get(port)
        return spec[1] if spec is not None and not spec[0] else None

    def scaled_rate(self, speed: float) -> float:
        """Nav2 getScaledRate."""
        lo, hi = self.get_input("min_rate"), self.get_input("max_rate")
        s0, s1 = self.get_input("min_speed"), self.get_input("max_speed")
        rate = (speed - s0) / (s1 - s0) * (hi - lo) + lo if s1 != s0 else hi
        return max(min(rate, hi), lo)

    def _reset(self, goal, goals) -> None:
        self._period = 1.0 / self.get_input("max_rate")
        self._start = self.now_ns()
        self._first = True
        self._goal, self._goals = goal, goals

    def tick(self) -> NodeStatus:
        goals, goal = input_or_blackboard(self, "goals"), input_or_blackboard(self, "goal")
        if not self.status.is_active():
            self._reset(goal, goals)
        if goal != self._goal or goals != self._goals:
            self._reset(goal, goals)
        self.set_status(RUNNING)
        elapsed = (self.now_ns() - self._start) * 1e-9
        if self._first or self.child.status is RUNNING or elapsed >= self._period:
            self._first = False
            if elapsed >= self._period:
                speed, _ = nav_context(self).robot_speed()
                self._period = 1.0 / self.scaled_rate(speed)
                self._start = self.now_ns()
            return self.tick_child()
        return self.status
