"""Rotation helpers for the filter's measurement preparation (tf2's Matrix3x3 getRPY/setRPY)."""

from __future__ import annotations

import math

import numpy as np

from core.messages import Quaternion


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw)·Ry(pitch)·Rx(roll) (fixed axes X, Y, Z; REP 103)."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def matrix_to_rpy(r: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of a rotation matrix, pitch in [-π/2, π/2]."""
    return rpy_of_elements(float(r[0, 0]), float(r[0, 1]), float(r[1, 0]), float(r[1, 1]),
                           float(r[2, 0]), float(r[2, 1]), float(r[2, 2]))


def rpy_of_elements(r00: float, r01: float, r10: float, r11: float, r20: float, r21: float,
                    r22: float) -> tuple[float, float, float]:
    """:func:`matrix_to_rpy` from the entries it reads (Python floats: no array indexing)."""
    pitch = -math.asin(max(-1.0, min(1.0, r20)))
    if abs(r20) < 1.0 - 1e-12:
        roll = math.atan2(r21, r22)
        yaw = math.atan2(r10, r00)
    else:  # gimbal lock: put the whole rotation about z into yaw
        roll = 0.0
        yaw = math.atan2(-r01, r11)
    return roll, pitch, yaw


def quaternion_matrix(q: Quaternion) -> np.ndarray | None:
    """The rotation of ``q``, normalised; None for the all-zero (invalid) quaternion."""
    x, y, z, w = q.x, q.y, q.z, q.w
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or norm < 1e-12:
        return None
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def block_rotation(r: np.ndarray) -> np.ndarray:
    """The 6×6 block-diagonal rotation diag(R, R) that turns a pose/twist covariance."""
    out = np.zeros((6, 6))
    out[:3, :3] = r
    out[3:, 3:] = r
    return out


def rotate_mask(r: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """robot_localization's mask rotation: the rows of R·diag(mask) with a norm ≥ 1e-6 are
    measured, so an x-only measurement in a rotated frame can switch on both x and y."""
    rotated = r * mask
    return np.sqrt((rotated * rotated).sum(axis=1)) >= 1e-6
