"""ROS 2 message types this package needs that core.messages does not have yet.

Fields and defaults mirror sensor_msgs/Imu and geometry_msgs/{Accel, AccelWithCovariance,
AccelWithCovarianceStamped, TwistWithCovarianceStamped}. (To move into core.messages.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from core.messages import Header, Quaternion, TwistWithCovariance, Vector3


def _zeros9() -> list[float]:
    return [0.0] * 9


def _zeros36() -> list[float]:
    return [0.0] * 36


@dataclass
class Imu:
    """sensor_msgs/Imu. A covariance whose first entry is -1 means "this part is not given"."""

    header: Header = field(default_factory=Header)
    orientation: Quaternion = field(default_factory=Quaternion)
    orientation_covariance: list[float] = field(default_factory=_zeros9)
    angular_velocity: Vector3 = field(default_factory=Vector3)
    angular_velocity_covariance: list[float] = field(default_factory=_zeros9)
    linear_acceleration: Vector3 = field(default_factory=Vector3)
    linear_acceleration_covariance: list[float] = field(default_factory=_zeros9)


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


@dataclass
class TwistWithCovarianceStamped:
    header: Header = field(default_factory=Header)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)
