"""The robot_localization state: 15 numbers in the ``*_config`` order (filter_common.hpp).

``x, y, z, roll, pitch, yaw`` are the pose in ``world_frame``; ``vx .. vyaw`` the twist and
``ax, ay, az`` the linear acceleration, both in ``base_link_frame``. Every 15-boolean
``*_config`` vector and every 15×15 matrix parameter uses this order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

STATE_SIZE = 15
POSE_SIZE = 6
TWIST_SIZE = 6
CONTROL_SIZE = 6

X, Y, Z, ROLL, PITCH, YAW, VX, VY, VZ, VROLL, VPITCH, VYAW, AX, AY, AZ = range(STATE_SIZE)

STATE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz",
               "vroll", "vpitch", "vyaw", "ax", "ay", "az")
CONTROL_NAMES = ("vx", "vy", "vz", "vroll", "vpitch", "vyaw")
ANGLES = (ROLL, PITCH, YAW)

# What two_d_mode measures as zero on every measurement (ros_filter.cpp forceTwoD).
TWO_D_FORCED = (Z, ROLL, PITCH, VZ, VROLL, VPITCH, AZ)
TWO_D_VARIANCE = 1e-6

# Measurement variances are clamped to at least this (Ekf::correct, Ukf::correct).
MIN_VARIANCE = 1e-9

# The code defaults (filter_base.cpp / ros_filter.cpp), not the yaml comments.
DEFAULT_PROCESS_NOISE_DIAGONAL = (0.05, 0.05, 0.06, 0.03, 0.03, 0.06, 0.025, 0.025, 0.04,
                                  0.01, 0.01, 0.02, 0.01, 0.01, 0.015)
DEFAULT_INITIAL_COVARIANCE_DIAGONAL = (1e-9,) * STATE_SIZE

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap to [-π, π] as FilterUtilities::clampRotation does."""
    if -math.pi <= angle <= math.pi:
        return angle
    return math.remainder(angle, TWO_PI)


def wrap_state_angles(state: np.ndarray) -> None:
    """Wrap roll, pitch and yaw of ``state`` in place."""
    for i in ANGLES:
        value = state[i]
        if not -math.pi <= value <= math.pi:
            state[i] = math.remainder(value, TWO_PI)


def matrix_parameter(values: list[float], name: str) -> np.ndarray:
    """A 15×15 matrix from a parameter of 15 values (the diagonal) or 225 (row-major).

    robot_localization maps any length other than 15 as 225 values (its size check looks at the
    destination matrix); navlab refuses every other length instead (ValueError)."""
    if len(values) == STATE_SIZE:
        matrix = np.diag(np.asarray(values, dtype=float))
    elif len(values) == STATE_SIZE * STATE_SIZE:
        matrix = np.asarray(values, dtype=float).reshape(STATE_SIZE, STATE_SIZE)
    else:
        raise ValueError(f"parameter '{name}': expected 15 values (the diagonal) or 225 (the full "
                         f"15x15 matrix, row by row), got {len(values)}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"parameter '{name}': expected finite numbers")
    if np.any(np.diag(matrix) < 0.0):
        i = int(np.argmin(np.diag(matrix)))
        raise ValueError(f"parameter '{name}': expected variances >= 0 on the diagonal, got "
                         f"{matrix[i, i]} for {STATE_NAMES[i]}")
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-12):
        i, j = np.unravel_index(int(np.argmax(np.abs(matrix - matrix.T))), matrix.shape)
        raise ValueError(f"parameter '{name}': expected a symmetric matrix, but entry "
                         f"({STATE_NAMES[i]}, {STATE_NAMES[j]}) = {matrix[i, j]} differs from "
                         f"({STATE_NAMES[j]}, {STATE_NAMES[i]}) = {matrix[j, i]}")
    return matrix


@dataclass(order=True)
class Measurement:
    """One sub-measurement, as robot_localization queues it (filter_common.hpp Measurement).

    ``values``, ``covariance`` and ``update_vector`` are full 15-size; only the entries whose
    ``update_vector`` bit is set are fused. Ordered by stamp, then by arrival (``sequence``),
    so a heap pops the oldest first."""

    time_ns: int
    sequence: int
    topic: str = field(compare=False)
    values: np.ndarray = field(compare=False)
    covariance: np.ndarray = field(compare=False)
    update_vector: np.ndarray = field(compare=False)
    mahalanobis_threshold: float = field(compare=False, default=float("inf"))

    @property
    def time(self) -> float:
        return self.time_ns * 1e-9
