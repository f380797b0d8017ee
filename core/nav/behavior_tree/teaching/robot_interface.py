"""What the teaching leaves need of a robot: publish a velocity, read a topic, read the clock.

:class:`RobotInterface` is that small interface (a Protocol), so the leaves never see the
Session. :class:`TopicRobot` implements it over the session's topics and clock: it publishes
geometry_msgs/Twist on ``/cmd_vel`` (publisher ``bt_navigator``), as a BT node in ROS would.
"""

from __future__ import annotations

from typing import Any, Callable, Protocol, runtime_checkable

from core import validate
from core.messages import Twist, Vector3
from core.topics import TopicBus

CMD_VEL_TOPIC = "/cmd_vel"


@runtime_checkable
class RobotInterface(Protocol):
    """Topics and clock, as the teaching leaves use them."""

    def send_cmd_vel(self, linear_x: float, angular_z: float) -> None:
        """Publish a velocity command on /cmd_vel (m/s, rad/s)."""

    def latest(self, topic: str) -> Any:
        """The last message on ``topic`` (None if none yet): '/scan' gives a LaserScan,
        '/ground_truth' an Odometry."""

    def now_ns(self) -> int:
        """Simulated time, in nanoseconds."""


class TopicRobot:
    """:class:`RobotInterface` over a TopicBus and a clock."""

    def __init__(self, topics: TopicBus, clock: Callable[[], int],
                 publisher: str = "bt_navigator") -> None:
        self.topics = topics
        self.clock = clock
        self.publisher = publisher

    def send_cmd_vel(self, linear_x: float, angular_z: float) -> None:
        """Publish a Twist on /cmd_vel; a NaN, infinite or absurd speed raises CommandError
        (a tick-time error of the node that asked)."""
        linear_x = validate.speed("cmd_vel", "linear.x", linear_x, "m/s")
        angular_z = validate.speed("cmd_vel", "angular.z", angular_z, "rad/s")
        self.topics.publish(CMD_VEL_TOPIC, Twist(linear=Vector3(linear_x, 0.0, 0.0),
                                                 angular=Vector3(0.0, 0.0, angular_z)),
                            self.publisher)

    def latest(self, topic: str) -> Any:
        return self.topics.latest(topic)

    def now_ns(self) -> int:
        return self.clock()
