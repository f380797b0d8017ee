"""Wheel encoders: quantised ticks with systematic and random errors, as real wheels drift.

The systematic part is a per-wheel scale error (the real wheel radius differs from the nominal
one the odometry assumes: tyre wear, load) and a track error (the contact points are not where
the nominal wheel separation says); both make dead reckoning drift consistently, the way
Borenstein's UMBmark shows real robots do. The random part is slip: Gaussian noise on each
wheel's travel whose variance grows with the distance that wheel rolled, more so the faster it
rolls, plus a slip of the two wheels against each other that grows with how much the robot
turned (skidding on turns in place is where a real P3DX loses its heading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EncoderNoise:
    """Error model of the wheels and encoders."""

    name: str
    left_scale_error: float  # fraction: the left wheel really rolls (1 + e) × nominal
    right_scale_error: float
    track_error: float  # fraction: the effective track is (1 + e) × nominal
    slip_sigma: float  # m of noise per sqrt(m) rolled, per wheel, at low speed
    slip_speed_gain: float = 0.0  # s/m: slip variance × (1 + gain × |wheel speed|)
    turn_slip_sigma: float = 0.0  # m per sqrt(m) of differential (turning) travel, wheels opposed


ENCODER_NOISE_PRESETS: dict[str, EncoderNoise] = {
    "ideal": EncoderNoise("ideal", 0.0, 0.0, 0.0, 0.0),
    # MobileSim's default odom_error is 0.75 % of distance and rotation (p3dx.md §2). A turn in
    # place rolls each wheel 0.52 m per revolution: turn_slip_sigma 0.004 gives ≈ 1° of heading
    # noise per revolution (medium).
    "low": EncoderNoise("low", 0.002, -0.001, 0.005, 0.001, 0.5, 0.002),
    "medium": EncoderNoise("medium", 0.005, -0.003, 0.015, 0.003, 1.0, 0.004),
    "high": EncoderNoise("high", 0.012, -0.008, 0.04, 0.008, 2.0, 0.010),
}

# 500-tick encoder, ×4 quadrature, 38.3:1 gearbox ≈ 76 600 counts per wheel revolution
# (p3dx.md §2, marked unverified there; the real value is ARCOS's TicksMM per robot).
TICKS_PER_REVOLUTION = 76_600


class WheelEncoders:
    """Integer tick counters for the left and right wheels.

    ``advance`` takes how far each wheel's surface moved (m) according to the motor (the
    commanded, rate-limited wheel speed × dt), so a robot pushing a wall spins its wheels and
    the encoders count travel that never happened, as on a real robot.
    """

    def __init__(self, wheel_radius: float, noise: EncoderNoise, rng: np.random.Generator,
                 ticks_per_revolution: int = TICKS_PER_REVOLUTION) -> None:
        self.wheel_radius = wheel_radius
        self.noise = noise
        self.rng = rng
        self.ticks_per_revolution = ticks_per_revolution
        self._left_travel = 0.0  # m, continuous, before quantisation
        self._right_travel = 0.0
        self._left_unsampled = 0.0  # slip variance weight since the noise was last drawn
        self._right_unsampled = 0.0
        self._turn_unsampled = 0.0  # |differential travel| since the noise was last drawn

    @property
    def metres_per_tick(self) -> float:
        return 2 * math.pi * self.wheel_radius / self.ticks_per_revolution

    def advance(self, left_m: float, right_m: float, dt: float = 0.0) -> None:
        """Count ``left_m`` / ``right_m`` of wheel-surface travel over ``dt`` seconds (``dt``
        scales the slip with speed; 0 means "speed unknown": no speed term)."""
        n = self.noise
        # A wider real track means more wheel travel for the same body rotation.
        mean, half_diff = (left_m + right_m) / 2.0, (right_m - left_m) / 2.0 * (1.0 + n.track_error)
        left_m, right_m = mean - half_diff, mean + half_diff
        self._left_travel += left_m * (1.0 + n.left_scale_error)
        self._right_travel += right_m * (1.0 + n.right_scale_error)
        gain = n.slip_speed_gain / dt if dt > 0.0 else 0.0
        self._left_unsampled += abs(left_m) * (1.0 + gain * abs(left_m))
        self._right_unsampled += abs(right_m) * (1.0 + gain * abs(right_m))
        self._turn_unsampled += abs(half_diff)

    def _draw_slip(self) -> None:
        # Slip noise over a stretch is Gaussian with variance ∝ distance rolled, so one draw per
        # reading equals the sum of one draw per physics step, at a fraction of the cost.
        sigma = self.noise.slip_sigma
        if sigma > 0.0 and (self._left_unsampled > 0.0 or self._right_unsampled > 0.0):
            noise = self.rng.normal(0.0, 1.0, 2)
            self._left_travel += sigma * math.sqrt(self._left_unsampled) * noise[0]
            self._right_travel += sigma * math.sqrt(self._right_unsampled) * noise[1]
        turn = self.noise.turn_slip_sigma
        if turn > 0.0 and self._turn_unsampled > 0.0:
            skid = turn * math.sqrt(self._turn_unsampled) * self.rng.normal()
            self._left_travel -= skid
            self._right_travel += skid
        self._left_unsampled = self._right_unsampled = self._turn_unsampled = 0.0

    def ticks(self) -> tuple[int, int]:
        """(left, right) encoder counts, quantised toward zero like a counter."""
        self._draw_slip()
        return (int(self._left_travel / self.metres_per_tick),
                int(self._right_travel / self.metres_per_tick))

    def reset(self) -> None:
        self._left_travel = self._right_travel = 0.0
        self._left_unsampled = self._right_unsampled = self._turn_unsampled = 0.0
