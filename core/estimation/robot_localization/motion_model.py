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


def _trig(state: np.ndarray) -> tuple[float, float, float, float, float, float]:
    roll, pitch, yaw = state[ROLL:YAW + 1].tolist()
    return (math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch),
            math.sin(yaw), math.cos(yaw))


def transfer_function(state: np.ndarray, dt: float) -> np.ndarray:
    """F(x, Δ): the 15×15 transfer matrix of ekf.cpp at the state's orientation.

    Filled entry by entry from Python floats: for a 15×15 matrix that is several times faster
    than assembling blocks with numpy (the EKF builds one per prediction)."""
    sr, cr, sp, cp, sy, cy = _trig(state)
    r = (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
         sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
         -sp, cp * sr, cp * cr)
    f = _IDENTITY.copy()
    half = 0.5 * dt * dt
    for row in range(3):
        for col in range(3):
            coefficient = r[3 * row + col]
            f[row, 6 + col] = coefficient * dt
            f[row, 12 + col] = coefficient * half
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
    v = state.tolist()
    half = 0.5 * dt * dt
    ux, uy, uz = (v[VX] * dt + v[AX] * half, v[VY] * dt + v[AY] * half,
                  v[VZ] * dt + v[AZ] * half)  # the body-frame displacement u
    # ∂(R·u)/∂roll = R·(e_x × u) = R·(0, −uz, uy)
    a, b = -uz, uy
    j[0, ROLL] = (cy * sp * sr - sy * cr) * a + (cy * sp * cr + sy * sr) * b
    j[1, ROLL] = (sy * sp * sr + cy * cr) * a + (sy * sp * cr - cy * sr) * b
    j[2, ROLL] = cp * sr * a + cp * cr * b
    # ∂(R·u)/∂pitch = Rz·Ry·(e_y × Rx·u); Rx·u = (ux, wy, wz)
    wz = sr * uy + cr * uz
    px, pz = cp * wz - sp * ux, -sp * wz - cp * ux  # Ry·(wz, 0, −ux)
    j[0, PITCH] = cy * px
    j[1, PITCH] = sy * px
    j[2, PITCH] = pz
    # ∂(R·u)/∂yaw = e_z × (R·u)
    rux = cy * cp * ux + (cy * sp * sr - sy * cr) * uy + (cy * sp * cr + sy * sr) * uz
    ruy = sy * cp * ux + (sy * sp * sr + cy * cr) * uy + (sy * sp * cr - cy * sr) * uz
    j[0, YAW] = -ruy
    j[1, YAW] = rux
    j[2, YAW] = 0.0
    vp, vy = v[VPITCH], v[VYAW]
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

