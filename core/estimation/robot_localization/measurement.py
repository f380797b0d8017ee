"""Inputs to the filter: odomN, poseN, twistN and imuN messages → queued measurements.

This is the measurement half of ros_filter.cpp. Each message is split into sub-measurements
(odometry: ``<topic>_pose`` and ``<topic>_twist``; Imu: ``_pose``, ``_twist``,
``_acceleration``), each with its own update mask, covariance and Mahalanobis threshold,
brought into the frame the filter needs, and pushed on a queue ordered by stamp:

* pose → ``world_frame`` (T_world←frame_id · pose); twist → ``base_link_frame`` (R·v + t × ω of
  the state, R·ω); the 6×6 covariance turns with diag(R, R), and the mask turns with R (a row
  of R·diag(mask) with norm ≥ 1e-6 is measured);
* **differential** (pose data): Δ = T_prev⁻¹·T_cur over the stamps' dt becomes a body twist
  (mask bits 0–5 move to 6–11), its covariance (C_prev + C_cur)·dt — multiplied by dt, not
  divided, as robot_localization does; the first message only primes;
* **relative**: the first pose of the topic is the origin, T0⁻¹·T is fused as absolute pose;
* **two_d_mode**: z, roll, pitch, vz, vroll, vpitch and az are measured as 0 with variance 1e-6
  on every measurement (forceTwoD);
* a message older than the topic's previous one, or stamped at or before the last ``set_pose``,
  is dropped; a zero stamp is fused but noted.

TF lookups use the message stamp and fall back to the latest transform; a same-frame lookup is
the identity; with no transform at all the sub-measurement is dropped with a diagnostic.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from core.estimation.robot_localization.rotations import (block_rotation, matrix_to_rpy,
                                                          rpy_of_elements,
                                                          quaternion_matrix, rotate_mask,
                                                          rpy_to_matrix)
from core.estimation.robot_localization.state import (STATE_SIZE, TWO_D_FORCED, TWO_D_VARIANCE,
                                                      Measurement)
from core.messages import (Imu, Odometry, Pose, PoseWithCovarianceStamped, Time, Twist,
                           TwistWithCovarianceStamped)
from core.tf import Buffer, TransformException
from core.tf.transforms import transform_to_matrix

INFINITE = math.inf
_IDENTITY = np.eye(4)  # the same-frame "transform": callers skip the rotations for it
_IDENTITY.flags.writeable = False


@dataclass(frozen=True)
class InputConfig:
    """One input of the node (``odom0``, ``imu1``...) as its parameters describe it."""

    kind: str  # "odom" | "pose" | "twist" | "imu"
    name: str  # "odom0"
    topic: str  # absolute topic name
    update_vector: tuple[bool, ...]
    queue_size: int = 10
    differential: bool = False
    relative: bool = False
    pose_use_child_frame: bool = False
    pose_threshold: float = INFINITE
    twist_threshold: float = INFINITE
    acceleration_threshold: float = INFINITE
    remove_gravitational_acceleration: bool = False


@dataclass(frozen=True)
class FrameSettings:
    world_frame: str = "odom"
    base_link_frame: str = "base_link"
    two_d_mode: bool = False
    gravity: float = 9.80665


class Diagnostics:
    """What the node would report on /diagnostics: the last messages and a count per kind."""

    def __init__(self, keep: int = 200) -> None:
        self.messages: deque[str] = deque(maxlen=keep)
        self.counts: dict[str, int] = {}

    def warn(self, kind: str, message: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1
        self.messages.append(message)

    def count(self, kind: str) -> int:
        return self.counts.get(kind, 0)


@dataclass
class _Prepared:
    values: np.ndarray
    covariance: np.ndarray
    mask: np.ndarray


def _empty() -> _Prepared:
    return _Prepared(np.zeros(STATE_SIZE), np.zeros((STATE_SIZE, STATE_SIZE)),
                     np.zeros(STATE_SIZE, dtype=bool))


def _cov6(flat: list[float]) -> np.ndarray:
    return np.asarray(flat, dtype=float).reshape(6, 6)


def _cov3(flat: list[float]) -> np.ndarray:
    return np.asarray(flat, dtype=float).reshape(3, 3)


def _pose_matrix(pose: Pose) -> np.ndarray | None:
    r = quaternion_matrix(pose.orientation)
    if r is None:
        return None
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    return m


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs ~50 µs of argument handling per call)."""
    ax, ay, az = a.tolist()
    bx, by, bz = b.tolist()
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def _rigid_inverse(m: np.ndarray) -> np.ndarray:
    """The inverse of a 4×4 rigid transform, (Rᵀ, −Rᵀt): what np.linalg.inv gives a pose
    matrix, without LAPACK's call overhead."""
    out = np.eye(4)
    r = m[:3, :3].T
    out[:3, :3] = r
    out[:3, 3] = -(r @ m[:3, 3])
    return out


def relative_motion(previous: np.ndarray, current: np.ndarray
                    ) -> tuple[float, float, float, float, float, float]:
    """(x, y, z, roll, pitch, yaw) of previous⁻¹·current for 4×4 rigid transforms: the motion
    in the previous body frame, as (Rₚᵀ(t − tₚ), rpy(Rₚᵀ R)) in scalar arithmetic (the numpy
    4×4 inverse and product it replaces cost ~20 µs of call overhead a message)."""
    (a00, a01, a02, ax), (a10, a11, a12, ay), (a20, a21, a22, az), _ = previous.tolist()
    (b00, b01, b02, bx), (b10, b11, b12, by), (b20, b21, b22, bz), _ = current.tolist()
    dx, dy, dz = bx - ax, by - ay, bz - az
    x = a00 * dx + a10 * dy + a20 * dz
    y = a01 * dx + a11 * dy + a21 * dz
    z = a02 * dx + a12 * dy + a22 * dz
    # the entries of Rₚᵀ R that matrix_to_rpy reads: (i, j) = column i of Rₚ · column j of R
    r00 = a00 * b00 + a10 * b10 + a20 * b20
    r01 = a00 * b01 + a10 * b11 + a20 * b21
    r10 = a01 * b00 + a11 * b10 + a21 * b20
    r11 = a01 * b01 + a11 * b11 + a21 * b21
    r20 = a02 * b00 + a12 * b10 + a22 * b20
    r21 = a02 * b01 + a12 * b11 + a22 * b21
    r22 = a02 * b02 + a12 * b12 + a22 * b22
    return (x, y, z, *rpy_of_elements(r00, r01, r10, r11, r20, r21, r22))


def _vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


class MeasurementQueue:
    """Prepares measurements from messages and keeps them ordered by stamp."""

    def __init__(self, tf: Buffer, frames: FrameSettings, state: Callable[[], np.ndarray],
                 angular_acceleration: Callable[[], np.ndarray] | None = None,
                 diagnostics: Diagnostics | None = None) -> None:
        self.tf = tf
        self.frames = frames
        self._state = state
        self._angular_acceleration = angular_acceleration or (lambda: np.zeros(3))
        self.diagnostics = diagnostics or Diagnostics()
        self.queue: list[Measurement] = []
        self._sequence = 0
        self.last_message_ns: dict[str, int] = {}
        self.previous: dict[str, tuple[np.ndarray, np.ndarray, int]] = {}  # differential
        self.initial: dict[str, np.ndarray] = {}  # relative
        self.last_set_pose_ns: int | None = None

    # --- the queue --------------------------------------------------------------------------

    def clear(self) -> None:
        """Forget queued measurements and the differential/relative references."""
        self.queue.clear()
        self.previous.clear()
        self.initial.clear()
        self.last_message_ns.clear()

    def pop_until(self, time_ns: int) -> list[Measurement]:
        """Every queued measurement stamped at or before ``time_ns``, oldest first."""
        out = []
        while self.queue and self.queue[0].time_ns <= time_ns:
            out.append(heapq.heappop(self.queue))
        return out

    def _accept(self, name: str, stamp_ns: int) -> bool:
        """The per-topic checks of ros_filter.cpp's callbacks."""
        if stamp_ns == 0:
            self.diagnostics.warn("timestamp", f"{name}: message has a zero timestamp")
        if self.last_set_pose_ns is not None and stamp_ns <= self.last_set_pose_ns:
            self.diagnostics.warn("before_set_pose",
                                  f"{name}: message stamped at or before the last set_pose; dropped")
            return False
        last = self.last_message_ns.get(name)
        if last is not None and stamp_ns < last:
            self.diagnostics.warn("older", f"{name}: message older than the topic's previous "
                                           "message; dropped")
            return False
        self.last_message_ns[name] = stamp_ns
        return True

    def _enqueue(self, name: str, stamp_ns: int, prepared: _Prepared, threshold: float) -> None:
        if self.frames.two_d_mode:
            force_two_d(prepared)  # which measures something: the mask is never empty
        elif not prepared.mask.any():
            return
        self._sequence += 1
        heapq.heappush(self.queue, Measurement(stamp_ns, self._sequence, name, prepared.values,
                                               prepared.covariance, prepared.mask, threshold))

    # --- tf ---------------------------------------------------------------------------------

    def lookup(self, target: str, source: str, stamp_ns: int) -> np.ndarray | None:
        """T_target←source at the stamp, else the latest; identity for one frame; else None."""
        if target == source:
            return _IDENTITY
        for time in (Time.from_nanoseconds(stamp_ns), Time()):
            try:
                return transform_to_matrix(self.tf.lookup_transform(target, source, time))
            except TransformException:
                continue
        self.diagnostics.warn("transform", f"could not obtain a transform from {source} to "
                                           f"{target}; measurement dropped")
        return None

    # --- inputs -----------------------------------------------------------------------------

    def odometry(self, config: InputConfig, msg: Odometry) -> None:
        """nav_msgs/Odometry → ``<topic>_pose`` (to world_frame) and ``<topic>_twist``."""
        stamp = msg.header.stamp.nanoseconds()
        vector = config.update_vector
        mask = np.array(vector, dtype=bool)
        if any(vector[:6]):
            pose = PoseWithCovarianceStamped(header=msg.header, pose=msg.pose)
            self._pose(config.topic + "_pose", config, pose, mask, msg.child_frame_id)
        if any(vector[6:12]):
            name = config.topic + "_twist"
            if self._accept(name, stamp):
                prepared = self._twist(msg.twist.twist, _cov6(msg.twist.covariance),
                                       msg.child_frame_id, stamp, mask)
                if prepared is not None:
                    self._enqueue(name, stamp, prepared, config.twist_threshold)

    def pose(self, config: InputConfig, msg: PoseWithCovarianceStamped) -> None:
        """geometry_msgs/PoseWithCovarianceStamped → ``<topic>`` (mask bits 6–14 off)."""
        self._pose(config.topic, config, msg, np.array(config.update_vector, dtype=bool), "")

    def twist(self, config: InputConfig, msg: TwistWithCovarianceStamped) -> None:
        """geometry_msgs/TwistWithCovarianceStamped → ``<topic>`` (mask bits 0–5 off)."""
        stamp = msg.header.stamp.nanoseconds()
        if not self._accept(config.topic, stamp):
            return
        prepared = self._twist(msg.twist.twist, _cov6(msg.twist.covariance), msg.header.frame_id,
                               stamp, np.array(config.update_vector, dtype=bool))
        if prepared is not None:
            self._enqueue(config.topic, stamp, prepared, config.twist_threshold)

    def imu(self, config: InputConfig, msg: Imu) -> None:
        """sensor_msgs/Imu → orientation, angular velocity and acceleration measurements."""
        stamp = msg.header.stamp.nanoseconds()
        mask = np.array(config.update_vector, dtype=bool)
        frame = msg.header.frame_id or self.frames.base_link_frame
        has_orientation = msg.orientation_covariance[0] != -1
        if has_orientation and mask[3:6].any():
            self._imu_orientation(config, msg, frame, stamp, mask)
        if msg.angular_velocity_covariance[0] != -1 and mask[9:12].any():
            name = config.topic + "_twist"
            if self._accept(name, stamp):
                cov = np.zeros((6, 6))
                cov[3:, 3:] = _cov3(msg.angular_velocity_covariance)
                angular_only = mask.copy()
                angular_only[6:9] = False
                prepared = self._twist(Twist(angular=msg.angular_velocity), cov, frame, stamp,
                                       angular_only)
                if prepared is not None:
                    self._enqueue(name, stamp, prepared, config.twist_threshold)
        if msg.linear_acceleration_covariance[0] != -1 and mask[12:15].any():
            name = config.topic + "_acceleration"
            if self._accept(name, stamp):
                prepared = self._acceleration(config, msg, frame, stamp, mask)
                if prepared is not None:
                    self._enqueue(name, stamp, prepared, config.acceleration_threshold)

    # --- pose -------------------------------------------------------------------------------

    def _pose(self, name: str, config: InputConfig, msg: PoseWithCovarianceStamped,
              mask: np.ndarray, child_frame: str) -> None:
        stamp = msg.header.stamp.nanoseconds()
        if not self._accept(name, stamp):
            return
        mask = mask.copy()
        mask[6:] = False
        measured = _pose_matrix(msg.pose.pose)
        if measured is None:
            if mask[3:6].any():
                self.diagnostics.warn("quaternion", f"{name}: invalid (zero) quaternion; "
                                                    "orientation ignored")
            mask[3:6] = False
            measured = _pose_matrix(Pose(position=msg.pose.pose.position))
        cov = _cov6(msg.pose.covariance)
        frame = msg.header.frame_id or self.frames.world_frame
        child = child_frame or self.frames.base_link_frame
        if config.differential:
            prepared = self._differential(name, measured, cov, stamp, child, mask)
        else:
            prepared = self._absolute(name, config, measured, cov, stamp, frame, child, mask)
        if prepared is not None:
            self._enqueue(name, stamp, prepared, config.pose_threshold)

    def _absolute(self, name: str, config: InputConfig, measured: np.ndarray, cov: np.ndarray,
                  stamp: int, frame: str, child: str, mask: np.ndarray) -> _Prepared | None:
        if config.relative:
            origin = self.initial.setdefault(name, measured)
            measured = _rigid_inverse(origin) @ measured
        world = self.lookup(self.frames.world_frame, frame, stamp)
        if world is None:
            return None
        if config.pose_use_child_frame:
            child_to_base = self.lookup(child, self.frames.base_link_frame, stamp)
            if child_to_base is None:
                return None
            measured = measured @ child_to_base
        pose = measured if world is _IDENTITY else world @ measured
        out = _empty()
        out.values[0:3] = pose[:3, 3]
        out.values[3:6] = matrix_to_rpy(pose[:3, :3])
        if world is _IDENTITY:
            out.covariance[0:6, 0:6] = cov
            out.mask[0:6] = mask[0:6]
            return out
        rotation = world[:3, :3]
        r6 = block_rotation(rotation)
        out.covariance[0:6, 0:6] = r6 @ cov @ r6.T
        out.mask[0:3] = rotate_mask(rotation, mask[0:3])
        out.mask[3:6] = rotate_mask(rotation, mask[3:6])
        return out

    def _differential(self, name: str, measured: np.ndarray, cov: np.ndarray, stamp: int,
                      child: str, mask: np.ndarray) -> _Prepared | None:
        previous = self.previous.get(name)
        self.previous[name] = (measured, cov, stamp)
        if previous is None:
            return None  # the first message primes
        prev_pose, prev_cov, prev_stamp = previous
        dt = (stamp - prev_stamp) * 1e-9
        if dt <= 0.0:
            return None
        to_base = self.lookup(self.frames.base_link_frame, child, stamp)
        if to_base is None:
            return None
        motion = relative_motion(prev_pose, measured)  # in the previous body frame
        out = _empty()
        if to_base is _IDENTITY:
            out.values[6:12] = [v / dt for v in motion]
            out.covariance[6:12, 6:12] = (cov + prev_cov) * dt
            out.mask[6:12] = mask[0:6]
            return out
        rotation = to_base[:3, :3]
        out.values[6:9] = rotation @ np.array(motion[:3]) / dt
        out.values[9:12] = rotation @ np.array(motion[3:]) / dt
        r6 = block_rotation(rotation)
        out.covariance[6:12, 6:12] = (r6 @ cov @ r6.T + r6 @ prev_cov @ r6.T) * dt
        out.mask[6:9] = rotate_mask(rotation, mask[0:3])
        out.mask[9:12] = rotate_mask(rotation, mask[3:6])
        return out

    # --- twist ------------------------------------------------------------------------------

    def _twist(self, twist: Twist, cov: np.ndarray, frame: str, stamp: int,
               mask: np.ndarray) -> _Prepared | None:
        mask = mask.copy()
        mask[:6] = False
        mask[12:] = False
        to_base = self.lookup(self.frames.base_link_frame, frame or self.frames.base_link_frame,
                              stamp)
        if to_base is None:
            return None
        out = _empty()
        if to_base is _IDENTITY:
            out.values[6:9] = _vec(twist.linear)
            out.values[9:12] = _vec(twist.angular)
            out.covariance[6:12, 6:12] = cov
            out.mask[6:12] = mask[6:12]
            return out
        rotation, offset = to_base[:3, :3], to_base[:3, 3]
        state_rates = self._state()[9:12]
        out.values[6:9] = rotation @ _vec(twist.linear) + _cross(offset, state_rates)
        out.values[9:12] = rotation @ _vec(twist.angular)
        r6 = block_rotation(rotation)
        out.covariance[6:12, 6:12] = r6 @ cov @ r6.T
        out.mask[6:9] = rotate_mask(rotation, mask[6:9])
        out.mask[9:12] = rotate_mask(rotation, mask[9:12])
        return out

    # --- imu --------------------------------------------------------------------------------

    def _imu_orientation(self, config: InputConfig, msg: Imu, frame: str, stamp: int,
                         mask: np.ndarray) -> None:
        name = config.topic + "_pose"
        if not self._accept(name, stamp):
            return
        measured = quaternion_matrix(msg.orientation)
        if measured is None:
            self.diagnostics.warn("quaternion", f"{name}: invalid (zero) quaternion; ignored")
            return
        to_base = self.lookup(self.frames.base_link_frame, frame, stamp)
        if to_base is None:
            return
        mount = to_base[:3, :3]
        base = measured @ mount.T  # the orientation of base_link, the mounting removed
        pose = np.eye(4)
        pose[:3, :3] = base
        cov = np.zeros((6, 6))
        cov[3:, 3:] = mount @ _cov3(msg.orientation_covariance) @ mount.T
        mask = mask.copy()
        mask[:3] = False
        mask[6:] = False
        if config.differential:
            prepared = self._differential(name, pose, cov, stamp, self.frames.base_link_frame, mask)
        else:
            if config.relative:
                origin = self.initial.setdefault(name, pose)
                pose = _rigid_inverse(origin) @ pose
            prepared = _empty()
            prepared.values[3:6] = matrix_to_rpy(pose[:3, :3])
            prepared.covariance[3:6, 3:6] = cov[3:, 3:]
            prepared.mask[3:6] = mask[3:6]
        if prepared is not None:
            self._enqueue(name, stamp, prepared, config.pose_threshold)

    def _acceleration(self, config: InputConfig, msg: Imu, frame: str, stamp: int,
                      mask: np.ndarray) -> _Prepared | None:
        to_base = self.lookup(self.frames.base_link_frame, frame, stamp)
        if to_base is None:
            return None
        rotation, offset = to_base[:3, :3], to_base[:3, 3]
        accel = _vec(msg.linear_acceleration)
        if config.remove_gravitational_acceleration:
            imu_in_world = quaternion_matrix(msg.orientation)
            if imu_in_world is None or msg.orientation_covariance[0] == -1:
                state = self._state()
                imu_in_world = rpy_to_matrix(*state[3:6]) @ rotation
            accel = accel - imu_in_world.T @ np.array([0.0, 0.0, self.frames.gravity])
        rates = self._state()[9:12]
        # a_base = R·a − α × t − ω × (ω × t): the lever arm of an IMU away from base_link.
        accel = (rotation @ accel - _cross(self._angular_acceleration(), offset)
                 - _cross(rates, _cross(rates, offset)))
        out = _empty()
        out.values[12:15] = accel
        out.covariance[12:15, 12:15] = rotation @ _cov3(msg.linear_acceleration_covariance) @ rotation.T
        out.mask[12:15] = rotate_mask(rotation, mask[12:15])
        return out

    # --- set_pose ---------------------------------------------------------------------------

    def set_pose(self, msg: PoseWithCovarianceStamped) -> tuple[np.ndarray, np.ndarray] | None:
        """RosFilter::setPoseCallback: forget everything queued and every reference, ignore
        messages up to the stamp; returns the new (state, covariance), or None without TF."""
        self.clear()
        stamp = msg.header.stamp.nanoseconds()
        self.last_set_pose_ns = stamp
        measured = _pose_matrix(msg.pose.pose)
        if measured is None:
            measured = _pose_matrix(Pose(position=msg.pose.pose.position))
        config = InputConfig("pose", "set_pose", "set_pose", (True,) * 6 + (False,) * 9)
        prepared = self._absolute("set_pose", config, measured, _cov6(msg.pose.covariance), stamp,
                                  msg.header.frame_id or self.frames.world_frame,
                                  self.frames.base_link_frame, np.ones(STATE_SIZE, dtype=bool))
        if prepared is None:
            return None
        covariance = np.eye(STATE_SIZE) * 1e-6
        covariance[:6, :6] = prepared.covariance[:6, :6]
        state = np.zeros(STATE_SIZE)
        state[:6] = prepared.values[:6]
        return state, covariance


_TWO_D = np.array(TWO_D_FORCED)


def force_two_d(prepared: _Prepared) -> None:
    """two_d_mode: z, roll, pitch, vz, vroll, vpitch, az measured as 0 with variance 1e-6."""
    prepared.values[_TWO_D] = 0.0
    prepared.covariance[_TWO_D, _TWO_D] = TWO_D_VARIANCE
    prepared.mask[_TWO_D] = True
