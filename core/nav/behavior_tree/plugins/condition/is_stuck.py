"""IsStuck (nav2_behavior_tree/plugins/condition/is_stuck_condition.cpp)."""

from __future__ import annotations

from collections import deque

from core.bt.node import ConditionNode, NodeConfig
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.nav.behavior_tree.nav_context import NavContext, nav_context


class IsStuck(ConditionNode):
    """SUCCESS when the robot decelerates harder than ``brake_accel_limit`` (-10 m/s², as
    Nav2) between the last two odometry messages (of a 10-message history)."""

    brake_accel_limit = -10.0
    history_size = 10

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._history: deque = deque(maxlen=self.history_size)
        self._seen = 0
        self._accel = 0.0

    def _poll(self, ctx: NavContext) -> None:
        count = ctx.topics.message_count(ctx.odom_topic)
        if count == self._seen:
            return
        self._seen = count
        self._history.append(ctx.topics.latest(ctx.odom_topic))
        if len(self._history) > 2:
            cur, prev = self._history[-1], self._history[-2]
            dt = cur.header.stamp.seconds() - prev.header.stamp.seconds()
            if dt > 0:
                self._accel = (cur.twist.twist.linear.x - prev.twist.twist.linear.x) / dt

    def tick(self) -> NodeStatus:
        self._poll(nav_context(self))
        return SUCCESS if self._accel < self.brake_accel_limit else FAILURE
