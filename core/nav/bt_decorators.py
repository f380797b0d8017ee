"""Nav2 decorator nodes that need navigation data (nav2_behavior_tree/plugins/decorator, Nav2
main a3a9704): DistanceController, SpeedController, GoalUpdater, PathLongerOnApproach.
RateController, GoalUpdatedController and SingleTrigger live in core.bt.nav2.
"""

from __future__ import annotations

from core.bt.node import DecoratorNode, NodeConfig
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, RUNNING, SKIPPED, SUCCESS, NodeStatus
from core.messages import Goals, Path, PoseStamped, Time
from core.nav.bt_conditions import (_input_or_blackboard, current_pose, frame_port,
                                    path_length, xy_distance)
from core.nav.bt_context import nav_context


class DistanceController(DecoratorNode):
    """Tick the child on activation, while it runs, and each time the robot has travelled
    ``distance`` since the child last succeeded; otherwise RUNNING. FAILURE without TF."""

    @staticmethod
    def provided_ports():
        return [input_port("distance", 1.0, "distance between child ticks (m)"),
                input_port("global_frame", None, "reference frame", type=str),
                input_port("robot_base_frame", None, "robot base frame", type=str)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._start: PoseStamped | None = None
        self._first = False

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        frames = frame_port(self, ctx, "global_frame"), frame_port(self, ctx, "robot_base_frame")
        if not self.status.is_active():
            self._start = current_pose(ctx, *frames)
            if self._start is None:
                return FAILURE
            self._first = True
        self.set_status(RUNNING)
        pose = current_pose(ctx, *frames)
        if pose is None:
            return FAILURE
        if (self._first or self.child.status is RUNNING
                or xy_distance(self._start, pose) >= self.get_input("distance")):
            self._first = False
            s = self.tick_child()
            if s is RUNNING or s is SKIPPED:
                return s
            if s is SUCCESS:
                self._start = current_pose(ctx, *frames)
                return FAILURE if self._start is None else SUCCESS
            return FAILURE
        return self.status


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
        goals, goal = _input_or_blackboard(self, "goals"), _input_or_blackboard(self, "goal")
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
        if (self.path_updated(new, old) and path_length(old.poses) < prox
                and path_length(new.poses) > factor * path_length(old.poses) and not self._first):
            s = self.tick_child()
            if s is RUNNING or s is SKIPPED:
                return s
            self._old = new
            self.reset_child()
            return s
        self._old = new
        self._first = False
        return SUCCESS


DECORATOR_NODES: dict[str, type] = {
    "DistanceController": DistanceController,
    "SpeedController": SpeedController,
    "GoalUpdater": GoalUpdater,
    "PathLongerOnApproach": PathLongerOnApproach,
}


def register_decorator_nodes(factory) -> None:
    """Register the decorators above (skipping IDs already registered)."""
    for node_id, cls in DECORATOR_NODES.items():
        if not factory.is_registered(node_id):
            factory.register_node_type(node_id, cls)
