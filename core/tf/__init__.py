"""core.tf — stands in for tf2 / tf2_ros and robot_state_publisher.

* ``Buffer``: tf2 BufferCore semantics (lookup_transform, can_transform, static transforms,
  latest-common-time lookups, interpolation without extrapolation, tf2's error messages);
* the tf2 exception hierarchy (``TransformException`` and subclasses);
* ``transforms``: quaternion / rigid-transform math and tf2_geometry_msgs-style helpers;
* ``RobotStatePublisher``: URDF joints → /tf_static and /tf transforms.
"""

from core.tf.buffer import DEFAULT_CACHE_TIME_NS, Buffer, FrameInfo
from core.tf.exceptions import (
    BackwardExtrapolationException,
    ConnectivityException,
    ExtrapolationException,
    ForwardExtrapolationException,
    InvalidArgumentException,
    LookupException,
    NoDataForExtrapolationException,
    TimeoutException,
    TransformException,
)
from core.tf.robot_state_publisher import RobotStatePublisher

__all__ = [
    "Buffer",
    "FrameInfo",
    "DEFAULT_CACHE_TIME_NS",
    "RobotStatePublisher",
    "TransformException",
    "ConnectivityException",
    "LookupException",
    "ExtrapolationException",
    "BackwardExtrapolationException",
    "ForwardExtrapolationException",
    "NoDataForExtrapolationException",
    "InvalidArgumentException",
    "TimeoutException",
]
