"""A scan-reactive wanderer: the simplest driver that roams the lab without hitting it.

It reads ``/scan`` and sends ``/cmd_vel`` as a teleop node would (call it every 0.1 s of
simulated time): ahead at ``speed`` with a little random steering, and when something is
within ``react_at`` in front of the robot's width, slower (stopping ``stop_at`` short) and
turning towards the more open side, and on that way until the way ahead is clear (it does not
choose again each command: between the lab's table legs the more open side swaps as it
turns, and a wanderer that follows it dithers left-right on the spot for good). The benchmarks and the localization tests drive with it.

:class:`WanderNode` runs it as a component of the session's loop, at 10 Hz of simulated time
(``Session.wander``): the driving then depends on the simulated clock only, not on how fast a
script or the page's loop thread happens to run, so a run with a page is the same as without.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.component import Component
from core.messages import LaserScan, Twist, Vector3
from core.topics import TopicBus

ROBOT_HALF_WIDTH = 0.3  # m: the corridor ahead that counts as "in front"


@dataclass
class Wanderer:
    """``wanderer(session)`` sends one ``/cmd_vel``; the random steering comes from ``rng``."""

    rng: np.random.Generator
    speed: float = 0.5        # m/s when the way ahead is clear
    turn_noise: float = 0.1   # rad/s: σ of the random steering
    react_at: float = 1.3     # m: something this close ahead makes it turn away
    stop_at: float = 0.8      # m: the distance it brakes to (0.4 m/s per metre beyond it)
    turn_rate: float = 1.0    # rad/s when turning away
    _turn: float = field(default=0.0, init=False, repr=False)  # the way it turns away, 0 = clear

    def command(self, scan: LaserScan | None) -> tuple[float, float]:
        """The (v, ω) for the latest scan (random steering only when there is none)."""
        v, w = self.speed, self.rng.normal(0.0, self.turn_noise)
        if scan is None:
            return v, w
        r = np.asarray(scan.ranges)
        r = np.where(np.isfinite(r), r, 99.0)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        ahead = (np.abs(r * np.sin(a)) < ROBOT_HALF_WIDTH) & (np.abs(a) < math.pi / 2)
        near = (r * np.cos(a))[ahead].min(initial=99.0)
        if near < self.react_at:
            if not self._turn:
                left, right = r[(a > 0.3) & (a < 2.0)].mean(), r[(a < -0.3) & (a > -2.0)].mean()
                self._turn = self.turn_rate if left > right else -self.turn_rate
            v = max(0.0, 0.4 * (near - self.stop_at))
            w = self._turn
        else:
            self._turn = 0.0
        return v, w

    def __call__(self, session) -> None:
        session.send_cmd_vel(*self.command(session.latest("/scan")))


class WanderNode(Component):
    """The wanderer as a node of the loop: every 0.1 s of simulated time it reads the latest
    ``/scan`` from the bus and publishes one ``/cmd_vel`` (publisher ``wanderer``)."""

    name = "wanderer"
    rate_hz = 10.0

    def __init__(self, topics: TopicBus, wanderer: Wanderer, scan_topic: str = "/scan",
                 cmd_vel_topic: str = "/cmd_vel") -> None:
        self.topics, self.wanderer = topics, wanderer
        self.scan_topic, self.cmd_vel_topic = scan_topic, cmd_vel_topic
        self.commands = 0

    def update(self, now_ns: int) -> None:
        v, w = self.wanderer.command(self.topics.latest(self.scan_topic))
        self.topics.publish(self.cmd_vel_topic, Twist(linear=Vector3(v, 0.0, 0.0),
                                                      angular=Vector3(0.0, 0.0, w)), self.name)
        self.commands += 1
