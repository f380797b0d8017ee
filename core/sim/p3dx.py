"""The Pioneer 3-DX differential drive, as RosAria drives a real one.

cmd_vel (linear.x, angular.z) is clamped to the robot's limits, rate-limited by the ARCOS
acceleration limits and stopped by RosAria's 0.6 s watchdog. The resulting body velocity is
applied inside pymunk's ``velocity_func``, so the contact solver still acts after it and the
robot stops at walls instead of sinking into them (p3dx.md §4: 1.7 mm penetration with this
method, 84 mm when overwriting the velocity before ``step``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk
from pymunk._chipmunk import lib as _chipmunk  # the C calls Body's properties make (pymunk pinned)

# Collision categories (pymunk ShapeFilter bits).
CAT_WORLD = 0b001
CAT_ROBOT = 0b010
CAT_PERSON = 0b100
COLLISION_ROBOT = 1
COLLISION_WORLD = 2
COLLISION_PERSON = 3


@dataclass
class P3DXParams:
    """Drive parameters. Sources: p3dx.md §2 and §6 (Webots PROTO, ARIA p3dx-sh.p, AMRISim)."""

    wheel_radius: float = 0.0975  # m, Webots PROTO
    wheel_separation: float = 0.33  # m (track), Webots PROTO
    mass: float = 9.0  # kg, Webots guide
    max_vel_x: float = 1.2  # m/s, Webots table
    max_vel_theta: float = math.radians(300.0)  # rad/s
    trans_accel: float = 0.3  # m/s^2, ARCOS TransAccel 300 mm/s^2 (RosAria trans_accel)
    trans_decel: float = 0.3  # m/s^2, ARCOS TransDecel
    rot_accel: float = math.radians(100.0)  # rad/s^2, ARCOS RotAccel 100 deg/s^2
    rot_decel: float = math.radians(100.0)
    cmd_vel_timeout: float = 0.6  # s, RosAria's watchdog
    caster_x: float = -0.185  # m, swivel axis behind the axle (p3dx.md §1)
    caster_radius: float = 0.0375  # m


def _ramp(current: float, target: float, accel: float, decel: float, dt: float) -> float:
    """Move ``current`` toward ``target`` with separate limits for speeding up and slowing down."""
    speeding_up = abs(target) > abs(current) and current * target >= 0.0
    step = (accel if speeding_up else decel) * dt
    if abs(target - current) <= step:
        return target
    return current + math.copysign(step, target - current)


class P3DX:
    """The robot body in pymunk plus its motor controller state."""

    def __init__(self, space: pymunk.Space, footprint: list[tuple[float, float]],
                 params: P3DXParams, x: float, y: float, yaw: float) -> None:
        self.params = params
        moment = pymunk.moment_for_poly(params.mass, footprint)
        self.body = pymunk.Body(params.mass, moment)
        self.body.position = (x, y)
        self.body.angle = yaw
        self.shape = pymunk.Poly(self.body, footprint)
        self.shape.friction = 0.6
        self.shape.elasticity = 0.0
        self.shape.collision_type = COLLISION_ROBOT
        self.shape.filter = pymunk.ShapeFilter(categories=CAT_ROBOT,
                                               mask=CAT_WORLD | CAT_PERSON)
        self.body.velocity_func = self._velocity_func
        space.add(self.body, self.shape)
        self.cmd_linear = 0.0
        self.cmd_angular = 0.0
        self.last_cmd_ns: int | None = None
        self.linear = 0.0  # rate-limited commanded body speeds (what the motors do)
        self.angular = 0.0
        self.left_wheel_angle = 0.0
        self.right_wheel_angle = 0.0
        self.caster_swivel_angle = 0.0  # the trailing caster turns to where its axis moves
        self.caster_wheel_angle = 0.0

    def command(self, linear_x: float, angular_z: float, now_ns: int) -> None:
        """Accept a cmd_vel (clamped to the limits, like ARIA's setVel / setRotVel)."""
        p = self.params
        if not (math.isfinite(linear_x) and math.isfinite(angular_z)):
            return  # RosAria would pass NaN to ARIA; we refuse it and keep the last command
        self.cmd_linear = max(-p.max_vel_x, min(p.max_vel_x, linear_x))
        self.cmd_angular = max(-p.max_vel_theta, min(p.max_vel_theta, angular_z))
        self.last_cmd_ns = now_ns

    def stop(self) -> None:
        """Emergency stop: command zero and drop the speeds at once."""
        self.cmd_linear = self.cmd_angular = 0.0
        self.linear = self.angular = 0.0

    def before_step(self, now_ns: int, dt: float) -> None:
        """Watchdog and acceleration limits; called once per physics step."""
        p = self.params
        if self.last_cmd_ns is not None and now_ns - self.last_cmd_ns > p.cmd_vel_timeout * 1e9:
            self.cmd_linear = self.cmd_angular = 0.0
        if self.linear != self.cmd_linear:
            self.linear = _ramp(self.linear, self.cmd_linear, p.trans_accel, p.trans_decel, dt)
        if self.angular != self.cmd_angular:
            self.angular = _ramp(self.angular, self.cmd_angular, p.rot_accel, p.rot_decel, dt)
        if self.linear or self.angular:
            half = p.wheel_separation / 2.0
            self.left_wheel_angle += (self.linear - self.angular * half) / p.wheel_radius * dt
            self.right_wheel_angle += (self.linear + self.angular * half) / p.wheel_radius * dt
            # the swivel axis moves at (v, ω·x) in base_link; the caster wheel rolls along it
            vx, vy = self.linear, self.angular * p.caster_x
            speed = math.hypot(vx, vy)
            if speed > 1e-6:
                self.caster_swivel_angle = math.atan2(vy, vx)
                self.caster_wheel_angle += speed / p.caster_radius * dt

    def wheel_speeds(self) -> tuple[float, float]:
        """Left and right wheel surface speeds (m/s) the motor controller is driving."""
        half = self.params.wheel_separation / 2.0
        return self.linear - self.angular * half, self.linear + self.angular * half

    def _velocity_func(self, body: pymunk.Body, gravity, damping: float, dt: float) -> None:
        # Heading at mid-step, so the straight Euler step follows the chord of the true arc.
        # Called every physics step: straight to chipmunk, what body.angle / .velocity /
        # .angular_velocity do behind pymunk's attribute and type-check layers.
        cp_body = body._body
        heading = _chipmunk.cpBodyGetAngle(cp_body) + 0.5 * self.angular * dt
        _chipmunk.cpBodySetVelocity(cp_body, (self.linear * math.cos(heading),
                                              self.linear * math.sin(heading)))
        _chipmunk.cpBodySetAngularVelocity(cp_body, self.angular)

    def pose(self) -> tuple[float, float, float]:
        x, y = self.body.position
        return float(x), float(y), float(self.body.angle)

    def teleport(self, x: float, y: float, yaw: float) -> None:
        self.body.position = (x, y)
        self.body.angle = yaw
        self.body.velocity = (0.0, 0.0)
        self.body.angular_velocity = 0.0
        self.stop()
