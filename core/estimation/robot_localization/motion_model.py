"""The motion model of robot_localization's filters (ekf.cpp, ukf.cpp, filter_base.cpp).

An omnidirectional 3D model with constant velocity and constant acceleration: the body-frame
twist and acceleration move the pose through the rotation R(roll, pitch, yaw) = Rz·Ry·Rx,

    position    += R·(v Δ + ½ a Δ²)
    orientation += E(roll, pitch)·ω Δ        (body rates to Euler-angle rates)
    v           += a Δ                       (angular rates and accelerations stay constant)

written as a transfer matrix F(x, Δ) with x ← F·x. The EKF propagates the covariance with the
Jacobian J = F + ∂(F·x)/∂(roll, pitch, yaw). In 2D (roll = pitch = 0) this is the planar
model x += (vx cos ψ − vy sin ψ)Δ + …, ψ += vyaw Δ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.estimation.robot_localization.state import (AX, AY, AZ, CONTROL_SIZE, PITCH, ROLL,
                                                      STATE_SIZE, VPITCH, VROLL, VX, VY, VYAW,
                                                      VZ, YAW, wrap_state_angles)

_IDENTITY = np.eye(STATE_SIZE)
_I3 = np.eye(3)


def _trig(state: np.ndarray) -> tuple[float, float, float, float, float, float]:
    roll, pitch, yaw = float(state[ROLL]), float(state[PITCH]), float(state[YAW])
    return (math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch),
            math.sin(yaw), math.cos(yaw))


def rotation(sr: float, cr: float, sp: float, cp: float, sy: float, cy: float) -> np.ndarray:
    """R = Rz(yaw)·Ry(pitch)·Rx(roll): body frame → world frame."""
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def transfer_function(state: np.ndarray, dt: float) -> np.ndarray:
    """F(x, Δ): the 15×15 transfer matrix of ekf.cpp at the state's orientation."""
    sr, cr, sp, cp, sy, cy = _trig(state)
    r = rotation(sr, cr, sp, cp, sy, cy)
    f = _IDENTITY.copy()
    f[0:3, 6:9] = r * dt
    f[0:3, 12:15] = r * (0.5 * dt * dt)
    tp = sp / cp
    f[ROLL, VROLL] = dt
    f[ROLL, VPITCH] = sr * tp * dt
    f[ROLL, VYAW] = cr * tp * dt
    f[PITCH, VPITCH] = cr * dt
    f[PITCH, VYAW] = -sr * dt
    f[YAW, VPITCH] = sr / cp * dt
    f[YAW, VYAW] = cr / cp * dt
    f[VX, AX] = f[VY, AY] = f[VZ, AZ] = dt
    return f


def transfer_jacobian(state: np.ndarray, dt: float, f: np.ndarray | None = None) -> np.ndarray:
    """J = ∂(F(x)·x)/∂x: F plus the derivatives of the pose rows by roll, pitch and yaw."""
    if f is None:
        f = transfer_function(state, dt)
    sr, cr, sp, cp, sy, cy = _trig(state)
    j = f.copy()
    u = state[6:9] * dt + state[12:15] * (0.5 * dt * dt)  # body-frame displacement
    ux, uy, uz = float(u[0]), float(u[1]), float(u[2])
    r = f[0:3, 6:9] / dt if dt != 0.0 else rotation(sr, cr, sp, cp, sy, cy)
    # ∂R/∂roll·u = R·(e_x × u)
    j[0:3, ROLL] = r @ np.array([0.0, -uz, uy])
    # ∂R/∂pitch·u = Rz·Ry·(e_y × Rx·u)
    wy, wz = cr * uy - sr * uz, sr * uy + cr * uz  # Rx·u (x unchanged)
    a, c = wz, -ux  # e_y × (ux, wy, wz) = (wz, 0, -ux)
    ry_x, ry_z = cp * a + sp * c, -sp * a + cp * c  # Ry·(a, 0, c)
    j[0:3, PITCH] = (cy * ry_x, sy * ry_x, ry_z)
    # ∂R/∂yaw·u = e_z × (R·u)
    ru = r @ u
    j[0:3, YAW] = (-ru[1], ru[0], 0.0)
    vp, vy = float(state[VPITCH]), float(state[VYAW])
    tp, cp2 = sp / cp, cp * cp
    j[ROLL, ROLL] = 1.0 + (cr * tp * vp - sr * tp * vy) * dt
    j[ROLL, PITCH] = (sr * vp + cr * vy) / cp2 * dt
    j[PITCH, ROLL] = (-sr * vp - cr * vy) * dt
    j[YAW, ROLL] = (cr * vp - sr * vy) / cp * dt
    j[YAW, PITCH] = (sr * vp + cr * vy) * sp / cp2 * dt
    return j


def propagate(state: np.ndarray, dt: float) -> np.ndarray:
    """x ← F(x, Δ)·x with the angles wrapped (a new array)."""
    out = transfer_function(state, dt) @ state
    wrap_state_angles(out)
    return out


# --- control (FilterBase::prepareControl / computeControlAcceleration) ------------------------


def control_acceleration(velocity: float, command: float, acceleration_limit: float,
                         acceleration_gain: float, deceleration_limit: float,
                         deceleration_gain: float) -> float:
    """The acceleration the controller applies to reach ``command`` from ``velocity``."""
    error = command - velocity
    same_sign = abs(error) <= abs(command) + 0.01
    set_point = command if same_sign else 0.0
    decelerating = abs(set_point) < abs(velocity)
    limit, gain = ((deceleration_limit, deceleration_gain) if decelerating
                   else (acceleration_limit, acceleration_gain))
    return min(max(gain * error, -limit), limit)


@dataclass
class ControlModel:
    """``use_control``: the latest command and how the filter follows it.

    A command older than ``timeout`` (seconds; robot_localization's code default 0.0 makes every
    command count as timed out) is taken as zero: the filter then brakes towards standstill."""

    update_vector: tuple[bool, ...]
    acceleration_limits: tuple[float, ...]
    acceleration_gains: tuple[float, ...]
    deceleration_limits: tuple[float, ...]
    deceleration_gains: tuple[float, ...]
    timeout: float = 0.0
    command: tuple[float, ...] = (0.0,) * CONTROL_SIZE
    command_time: float = -math.inf

    def accelerations(self, state: np.ndarray, reference_time: float) -> np.ndarray:
        """The 6 control accelerations for a prediction to ``reference_time`` (seconds)."""
        timed_out = reference_time - self.command_time >= self.timeout
        out = np.zeros(CONTROL_SIZE)
        for i in range(CONTROL_SIZE):
            if self.update_vector[i]:
                command = 0.0 if timed_out else self.command[i]
                out[i] = control_acceleration(
                    float(state[VX + i]), command, self.acceleration_limits[i],
                    self.acceleration_gains[i], self.deceleration_limits[i],
                    self.deceleration_gains[i])
        return out

    def apply(self, state: np.ndarray, reference_time: float, dt: float) -> None:
        """Angular axes: v += a·Δ; linear axes: the state's acceleration is replaced by a."""
        accel = self.accelerations(state, reference_time)
        for i in range(3):
            if self.update_vector[i]:
                state[AX + i] = accel[i]
            if self.update_vector[3 + i]:
                state[VROLL + i] += accel[3 + i] * dt

