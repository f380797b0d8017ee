"""GoalUpdater (nav2_behavior_tree/plugins/decorator/goal_updater_node.cpp)."""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.ports import input_port, output_port
from core.bt.status import NodeStatus
from core.messages import Goals, PoseStamped, Time
from core.nav.behavior_tree.nav_context import nav_context


GOAL_UPDATE_TOPIC = "/goal_update"    # bt_navigator parameter goal_updater_topic (Nav2 default)


GOALS_UPDATE_TOPIC = "/goals_update"  # goals_updater_topic


class GoalUpdater(DecoratorNode):
    """Writes ``output_goal`` / ``output_goals``: the last goal received on /goal_update
    (/goals_update) since the node was first ticked, if its stamp is not older than the input
    goal's; otherwise the input passes through. Unstamped received goals are ignored. Then
    ticks the child and returns its status."""

    @staticmethod
    def provided_ports():
        return [input_port("input_goal", None, "original goal", type=PoseStamped),
                input_port("input_goals", None, "original goals", type=Goals),
                output_port("output_goal", None, "updated goal", type=PoseStamped),
                output_port("output_goals", None, "updated goals", type=Goals)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._seen: dict[str, int] | None = None  # message counts when "subscribed"
        self._last: dict[str, object] = {}

    def _poll(self, topics) -> None:
        if self._seen is None:  # Nav2 subscribes in the constructor; here at the first tick
            self._seen = {t: topics.message_count(t) for t in (GOAL_UPDATE_TOPIC,
                                                              GOALS_UPDATE_TOPIC)}
            return
        for topic in (GOAL_UPDATE_TOPIC, GOALS_UPDATE_TOPIC):
            n = topics.message_count(topic)
            if n != self._seen[topic]:
                self._seen[topic] = n
                self._last[topic] = topics.latest(topic)

    @staticmethod
    def _choose(received, current, stamp_of):
        if received is None:
            return current
        stamp = received.header.stamp
        if stamp == Time():
            return current
        return received if stamp >= stamp_of(current) else current

    def tick(self) -> NodeStatus:
        goal, goals = self.get_input("input_goal", None), self.get_input("input_goals", None)
        self._poll(nav_context(self).topics)
        received_goals = self._last.get(GOALS_UPDATE_TOPIC)
        if received_goals is not None and not received_goals.goals:
            received_goals = None
        goal = goal if goal is not None else PoseStamped()  # Nav2 outputs a default message
        goals = goals if goals is not None else Goals()
        self.set_output("output_goal", self._choose(self._last.get(GOAL_UPDATE_TOPIC), goal,
                                                    lambda g: g.header.stamp))
        self.set_output("output_goals", self._choose(
            received_goals, goals, lambda g: g.header.stamp if isinstance(g, Goals) else Time()))
        return self.tick_child()
