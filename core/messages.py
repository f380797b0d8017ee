"""ROS 2 message types as dataclasses.

Names and fields mirror the ROS 2 interfaces exactly (builtin_interfaces, std_msgs,
geometry_msgs, nav_msgs, sensor_msgs, tf2_msgs), so a ROS user reads
``msg.header.stamp.sec`` or ``odom.pose.pose.position.x`` as at home, and a recording maps one
to one onto ROS 2 types. Defaults are the ROS 2 defaults (``Quaternion()`` is the identity,
w = 1). Covariances are flat rows of 36 floats, row-major, as in ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

NANOS_PER_SEC = 1_000_000_000


def _zeros36() -> list[float]:
    return [0.0] * 36


# --- builtin_interfaces -------------------------------------------------------------------


@dataclass(order=True)
class Time:
    """builtin_interfaces/Time."""

    sec: int = 0
    nanosec: int = 0

    @classmethod
    def from_nanoseconds(cls, ns: int) -> "Time":
        sec, nanosec = divmod(ns, NANOS_PER_SEC)  # floor and remainder, as // and %
        return cls(int(sec), int(nanosec))

    @classmethod
    def from_seconds(cls, seconds: float) -> "Time":
        return cls.from_nanoseconds(int(round(seconds * NANOS_PER_SEC)))

    def nanoseconds(self) -> int:
        return self.sec * NANOS_PER_SEC + self.nanosec

    def seconds(self) -> float:
        return self.sec + self.nanosec * 1e-9

    def is_zero(self) -> bool:
        return self.sec == 0 and self.nanosec == 0


@dataclass(order=True)
class Duration:
    """builtin_interfaces/Duration."""

    sec: int = 0
    nanosec: int = 0

    @classmethod
    def from_seconds(cls, seconds: float) -> "Duration":
        ns = int(round(seconds * NANOS_PER_SEC))
        return cls(sec=ns // NANOS_PER_SEC, nanosec=ns % NANOS_PER_SEC)

    def nanoseconds(self) -> int:
        return self.sec * NANOS_PER_SEC + self.nanosec

    def seconds(self) -> float:
        return self.sec + self.nanosec * 1e-9


# --- std_msgs -----------------------------------------------------------------------------


@dataclass
class Header:
    """std_msgs/Header."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


# --- geometry_msgs ------------------------------------------------------------------------


@dataclass
class Vector3:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass
class Point:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass
class Quaternion:
    """geometry_msgs/Quaternion; the default is the identity rotation (w = 1) as in ROS 2."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0

    @classmethod
    def from_yaw(cls, yaw: float) -> "Quaternion":
        half = yaw / 2.0
        return cls(0.0, 0.0, math.sin(half), math.cos(half))

    @classmethod
    def from_rpy(cls, roll: float, pitch: float, yaw: float) -> "Quaternion":
        cr, sr = math.cos(roll / 2), math.sin(roll / 2)
        cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
        cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
        return cls(
            x=sr * cp * cy - cr * sp * sy,
            y=cr * sp * cy + sr * cp * sy,
            z=cr * cp * sy - sr * sp * cy,
            w=cr * cp * cy + sr * sp * sy,
        )

    def yaw(self) -> float:
        return math.atan2(2.0 * (self.w * self.z + self.x * self.y),
                          1.0 - 2.0 * (self.y * self.y + self.z * self.z))

    def rpy(self) -> tuple[float, float, float]:
        x, y, z, w = self.x, self.y, self.z, self.w
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        sinp = max(-1.0, min(1.0, 2 * (w * y - z * x)))
        pitch = math.asin(sinp)
        return roll, pitch, self.yaw()


@dataclass
class Pose:
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped:
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseWithCovariance:
    pose: Pose = field(default_factory=Pose)
    covariance: list[float] = field(default_factory=_zeros36)


@dataclass
class PoseWithCovarianceStamped:
    header: Header = field(default_factory=Header)
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)


@dataclass
class PoseArray:
    header: Header = field(default_factory=Header)
    poses: list[Pose] = field(default_factory=list)


@dataclass
class Twist:
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistStamped:
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass
class TwistWithCovariance:
    twist: Twist = field(default_factory=Twist)
    covariance: list[float] = field(default_factory=_zeros36)


@dataclass
class TwistWithCovarianceStamped:
    header: Header = field(default_factory=Header)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Transform:
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped:
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


# --- nav_msgs -----------------------------------------------------------------------------


@dataclass
class Odometry:
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class MapMetaData:
    map_load_time: Time = field(default_factory=Time)
    resolution: float = 0.0
    width: int = 0
    height: int = 0
    origin: Pose = field(default_factory=Pose)


@dataclass
class OccupancyGrid:
    """nav_msgs/OccupancyGrid. ``data`` is row-major, row 0 at the origin (y up), values
    -1 (unknown) or 0..100. It may be a list or a numpy int8 array."""

    header: Header = field(default_factory=Header)
    info: MapMetaData = field(default_factory=MapMetaData)
    data: list[int] = field(default_factory=list)


@dataclass
class Path:
    header: Header = field(default_factory=Header)
    poses: list[PoseStamped] = field(default_factory=list)


# --- sensor_msgs --------------------------------------------------------------------------


@dataclass
class LaserScan:
    header: Header = field(default_factory=Header)
    angle_min: float = 0.0
    angle_max: float = 0.0
    angle_increment: float = 0.0
    time_increment: float = 0.0
    scan_time: float = 0.0
    range_min: float = 0.0
    range_max: float = 0.0
    ranges: list[float] = field(default_factory=list)
    intensities: list[float] = field(default_factory=list)


@dataclass
class JointState:
    header: Header = field(default_factory=Header)
    name: list[str] = field(default_factory=list)
    position: list[float] = field(default_factory=list)
    velocity: list[float] = field(default_factory=list)
    effort: list[float] = field(default_factory=list)


# --- tf2_msgs -----------------------------------------------------------------------------


@dataclass
class TFMessage:
    transforms: list[TransformStamped] = field(default_factory=list)


# --- std_msgs scalars used by topics --------------------------------------------------------


@dataclass
class Bool:
    data: bool = False


@dataclass
class Float32:
    data: float = 0.0


@dataclass
class UInt32:
    data: int = 0


@dataclass
class BatteryState:
    """sensor_msgs/BatteryState (the fields navlab's simulated battery fills)."""

    header: Header = field(default_factory=Header)
    voltage: float = float("nan")
    temperature: float = float("nan")
    current: float = float("nan")
    charge: float = float("nan")
    capacity: float = float("nan")
    design_capacity: float = float("nan")
    percentage: float = float("nan")  # 0..1
    power_supply_status: int = 0
    power_supply_health: int = 0
    power_supply_technology: int = 0
    present: bool = True
    cell_voltage: list[float] = field(default_factory=list)
    cell_temperature: list[float] = field(default_factory=list)
    location: str = ""
    serial_number: str = ""


@dataclass
class Goals:
    """nav_msgs/Goals (Nav2 main): a list of goal poses with a header."""

    header: Header = field(default_factory=Header)
    goals: list[PoseStamped] = field(default_factory=list)


# --- more geometry_msgs -------------------------------------------------------------------


@dataclass
class PointStamped:
    header: Header = field(default_factory=Header)
    point: Point = field(default_factory=Point)


@dataclass
class Point32:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass
class Polygon:
    points: list[Point32] = field(default_factory=list)


@dataclass
class PolygonStamped:
    header: Header = field(default_factory=Header)
    polygon: Polygon = field(default_factory=Polygon)


@dataclass
class Accel:
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class AccelWithCovariance:
    accel: Accel = field(default_factory=Accel)
    covariance: list[float] = field(default_factory=_zeros36)


@dataclass
class AccelWithCovarianceStamped:
    header: Header = field(default_factory=Header)
    accel: AccelWithCovariance = field(default_factory=AccelWithCovariance)


# --- more sensor_msgs ---------------------------------------------------------------------


def _zeros9() -> list[float]:
    return [0.0] * 9


@dataclass
class Imu:
    """sensor_msgs/Imu; covariances are 9 floats, row-major; ``orientation_covariance[0] = -1``
    means "no orientation estimate", as in ROS."""

    header: Header = field(default_factory=Header)
    orientation: Quaternion = field(default_factory=Quaternion)
    orientation_covariance: list[float] = field(default_factory=_zeros9)
    angular_velocity: Vector3 = field(default_factory=Vector3)
    angular_velocity_covariance: list[float] = field(default_factory=_zeros9)
    linear_acceleration: Vector3 = field(default_factory=Vector3)
    linear_acceleration_covariance: list[float] = field(default_factory=_zeros9)


# --- std_msgs / visualization_msgs --------------------------------------------------------


@dataclass
class ColorRGBA:
    r: float = 0.0
    g: float = 0.0
    b: float = 0.0
    a: float = 0.0


@dataclass
class Marker:
    """visualization_msgs/Marker (the fields navlab uses; the constants are ROS's)."""

    ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST, CUBE_LIST, SPHERE_LIST, POINTS = range(9)
    TEXT_VIEW_FACING, MESH_RESOURCE, TRIANGLE_LIST = 9, 10, 11
    ADD, MODIFY, DELETE, DELETEALL = 0, 0, 2, 3

    header: Header = field(default_factory=Header)
    ns: str = ""
    id: int = 0
    type: int = 0
    action: int = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: list[Point] = field(default_factory=list)
    colors: list[ColorRGBA] = field(default_factory=list)
    text: str = ""


@dataclass
class MarkerArray:
    markers: list[Marker] = field(default_factory=list)


# --- nav2_msgs ------------------------------------------------------------------------------


@dataclass
class Particle:
    pose: Pose = field(default_factory=Pose)
    weight: float = 0.0


@dataclass
class ParticleCloud:
    header: Header = field(default_factory=Header)
    particles: list[Particle] = field(default_factory=list)
