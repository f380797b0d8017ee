"""The simulator's ROS face: the topics a real P3DX with RosAria and a lidar driver would offer.

- subscribes ``/cmd_vel`` (geometry_msgs/Twist), with RosAria's 0.6 s watchdog in the robot;
- publishes ``/joint_states`` (wheel angles from the encoder ticks, as ros2_control's
  joint_state_broadcaster does), ``/scan`` (sensor_msgs/LaserScan, frame ``laser``),
  ``/RosAria/bumper_state`` (rosaria/BumperState);
- and what only a simulator knows, as Gazebo's plugins publish it: ``/ground_truth``
  (nav_msgs/Odometry in ``map``, like the p3d plugin), ``/people_markers`` (the walking people
  as visualization_msgs/MarkerArray, one CYLINDER each, what RViz draws) and
  ``/sim/collision_count`` (std_msgs/UInt32: contacts of the robot with the world or a person
  that began since the start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from core.clock import SimClock
from core.component import Component
from core.geometry import Pose2D
from core.messages import (ColorRGBA, Header, JointState, LaserScan, Marker, MarkerArray,
                           Odometry, Pose, Point, Quaternion, Time, Twist, UInt32, Vector3)
from core.sim.people import PERSON_HEIGHT, Walker
from core.sim.simulator import Simulator
from core.topics import TopicBus

LEFT_WHEEL_JOINT = "left_wheel_joint"
RIGHT_WHEEL_JOINT = "right_wheel_joint"
CASTER_SWIVEL_JOINT = "caster_swivel_joint"
CASTER_WHEEL_JOINT = "caster_wheel_joint"
PEOPLE_TOPIC = "/people_markers"
PEOPLE_NAMESPACE = "people"          # the markers' ns; the id is the person's index
PERSON_RGBA = (52 / 255, 101 / 255, 164 / 255, 1.0)
COLLISION_COUNT_TOPIC = "/sim/collision_count"


@dataclass
class BumperState:
    """rosaria/BumperState: which of the five front and five rear bumpers are pressed."""

    header: Header = field(default_factory=Header)
    front_bumpers: list[bool] = field(default_factory=list)
    rear_bumpers: list[bool] = field(default_factory=list)


def pose_msg(x: float, y: float, yaw: float, z: float = 0.0) -> Pose:
    return Pose(Point(x, y, z), Quaternion.from_yaw(yaw))


class CmdVelSubscriber:
    """Feeds ``/cmd_vel`` into the robot's motor controller."""

    def __init__(self, topics: TopicBus, sim: Simulator, clock: SimClock) -> None:
        self._sim, self._clock = sim, clock
        topics.subscribe("/cmd_vel", self._on_cmd_vel)

    def _on_cmd_vel(self, msg: Twist) -> None:
        self._sim.robot.command(msg.linear.x, msg.angular.z, self._clock.now_ns)


class JointStatePublisher(Component):
    """Wheel joint positions from the encoders (what wheel odometry and robot_state_publisher
    read), and the free caster's swivel and roll from the motion."""

    name = "joint_state_broadcaster"

    def __init__(self, topics: TopicBus, sim: Simulator, rate_hz: float = 10.0) -> None:
        self.rate_hz = rate_hz
        self._topics, self._sim = topics, sim

    def update(self, now_ns: int) -> None:
        left, right = self._sim.encoders.ticks()
        rad_per_tick = 2 * math.pi / self._sim.encoders.ticks_per_revolution
        left_speed, right_speed = self._sim.robot.wheel_speeds()
        radius = self._sim.robot.params.wheel_radius
        robot = self._sim.robot
        self._topics.publish("/joint_states", JointState(
            header=Header(stamp=Time.from_nanoseconds(now_ns), frame_id=""),
            name=[LEFT_WHEEL_JOINT, RIGHT_WHEEL_JOINT, CASTER_SWIVEL_JOINT, CASTER_WHEEL_JOINT],
            position=[left * rad_per_tick, right * rad_per_tick, robot.caster_swivel_angle,
                      robot.caster_wheel_angle],
            velocity=[left_speed / radius, right_speed / radius]))


class LaserScanPublisher(Component):
    """Casts the scan from the laser's true pose and publishes ``/scan``."""

    name = "lidar"

    def __init__(self, topics: TopicBus, sim: Simulator, laser_offset: tuple[float, float, float],
                 frame_id: str = "laser") -> None:
        self.rate_hz = sim.lidar.preset.rate_hz
        self._topics, self._sim = topics, sim
        self._offset = laser_offset  # (x, y, yaw) of the laser in base_footprint
        self._frame_id = frame_id

    def laser_pose(self) -> tuple[float, float, float]:
        """The laser's true (x, y, yaw) in map: the robot's pose composed with the offset."""
        p = Pose2D(*self._sim.robot.pose()).compose(Pose2D(*self._offset))
        return p.x, p.y, p.yaw

    def update(self, now_ns: int) -> None:
        preset = self._sim.lidar.preset
        ranges = self._sim.scan_from(*self.laser_pose())
        inc = preset.angle_increment
        self._topics.publish("/scan", LaserScan(
            header=Header(stamp=Time.from_nanoseconds(now_ns), frame_id=self._frame_id),
            angle_min=preset.angle_min,
            angle_max=preset.angle_min + inc * (preset.beams - 1),
            angle_increment=inc,
            time_increment=(1.0 / preset.rate_hz) / preset.beams,
            scan_time=1.0 / preset.rate_hz,
            range_min=preset.range_min,
            range_max=preset.range_max,
            ranges=ranges))


def person_marker(walker: Walker, index: int, stamp: Time, frame_id: str = "map") -> Marker:
    """One person as RViz draws them: an upright CYLINDER as wide as their disc and
    ``PERSON_HEIGHT`` tall, standing on the floor, turned to where they walk."""
    state = walker.state()
    return Marker(header=Header(stamp=stamp, frame_id=frame_id), ns=PEOPLE_NAMESPACE, id=index,
                  type=Marker.CYLINDER, action=Marker.ADD,
                  pose=pose_msg(state.x, state.y, state.yaw, PERSON_HEIGHT / 2),
                  scale=Vector3(2 * walker.radius, 2 * walker.radius, PERSON_HEIGHT),
                  color=ColorRGBA(*PERSON_RGBA), text=walker.name)  # RViz ignores text on a CYLINDER


def people_poses(markers: MarkerArray | None) -> list[tuple[float, float, float]]:
    """(x, y, yaw) of each person on ``/people_markers`` (the CYLINDERs of ns "people"), in
    the markers' frame; [] before the first array."""
    if markers is None:
        return []
    return [(m.pose.position.x, m.pose.position.y, m.pose.orientation.yaw())
            for m in markers.markers
            if m.ns == PEOPLE_NAMESPACE and m.type == Marker.CYLINDER and m.action == Marker.ADD]


class GroundTruthPublisher(Component):
    """What the simulator knows to be true, at 20 Hz (the rate the people look up and decide,
    core.sim.simulator.PEOPLE_LOOK_EVERY physics ticks): the robot's pose and velocity in
    ``map`` on ``/ground_truth``, and the people on ``/people_markers``."""

    name = "ground_truth"

    def __init__(self, topics: TopicBus, sim: Simulator, rate_hz: float = 20.0,
                 child_frame_id: str = "base_footprint") -> None:
        self.rate_hz = rate_hz
        self._topics, self._sim = topics, sim
        self._child = child_frame_id

    def update(self, now_ns: int) -> None:
        self._publish_robot(now_ns)
        if self._sim.people:
            stamp = Time.from_nanoseconds(now_ns)
            self._topics.publish(PEOPLE_TOPIC, MarkerArray(
                [person_marker(w, i, stamp) for i, w in enumerate(self._sim.people)]), self.name)

    def _publish_robot(self, now_ns: int) -> None:
        x, y, yaw = self._sim.robot.pose()
        body = self._sim.robot.body
        c, s = math.cos(yaw), math.sin(yaw)
        vx, vy = body.velocity
        odom = Odometry(header=Header(stamp=Time.from_nanoseconds(now_ns), frame_id="map"),
                        child_frame_id=self._child)
        odom.pose.pose = pose_msg(x, y, yaw)
        odom.twist.twist = Twist(linear=Vector3(c * vx + s * vy, -s * vx + c * vy, 0.0),
                                 angular=Vector3(0.0, 0.0, float(body.angular_velocity)))
        self._topics.publish("/ground_truth", odom)


class BumperPublisher(Component):
    """``/RosAria/bumper_state``: which side touches something; and the simulator's count of
    contacts that began (with the world or a person) on ``/sim/collision_count``."""

    name = "bumpers"

    def __init__(self, topics: TopicBus, sim: Simulator, rate_hz: float = 10.0) -> None:
        self.rate_hz = rate_hz
        self._topics, self._sim = topics, sim

    def update(self, now_ns: int) -> None:
        c = self._sim.collisions
        self._topics.publish("/RosAria/bumper_state", BumperState(
            header=Header(stamp=Time.from_nanoseconds(now_ns), frame_id="base_link"),
            front_bumpers=[c.front] * 5, rear_bumpers=[c.rear] * 5), self.name)
        self._topics.publish(COLLISION_COUNT_TOPIC, UInt32(c.total), self.name)
