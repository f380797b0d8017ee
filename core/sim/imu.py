"""A simulated IMU on ``/imu/data`` (sensor_msgs/Imu), as a MEMS IMU with on-board fusion.

What it measures, in ``base_link`` (the IMU sits at the robot's centre, axes as the body's):

- **gyro**: the body's true yaw rate (z) plus white noise of the preset's noise density and a
  bias: a constant turn-on offset (drawn once from the session's RNG) plus a slowly wandering
  part (first-order Gauss–Markov with the datasheet's bias instability as its σ, correlation
  time ``BIAS_CORRELATION_S``); x and y measure noise about zero (the floor is flat);
- **accelerometer**: the body-frame specific force: the robot's acceleration (forward and
  centripetal, from its velocity over the last sample period) in x and y, and +g in z, as REP
  145 and every real IMU report it (robot_localization subtracts it with
  ``imuN_remove_gravitational_acceleration``), each with noise and bias as the gyro;
- **orientation**: the yaw the IMU's own fusion integrates from its (noisy, biased) gyro, from 0
  at power-on, so it drifts as such an IMU's does without a magnetometer; its covariance grows
  with time: σ² = N²·t (angle random walk) + (σ_b·t)² (the bias integrated). Roll and pitch are
  0 (a flat floor) with a fixed variance.

Noise per sample is ``density × √rate`` (the continuous-to-discrete rule Kalibr's IMU noise
model documents). The covariances in the message are the noise the preset says, floored at
``MIN_VARIANCE``: a zero covariance makes robot_localization trust a sensor absolutely.

The presets name the part their numbers come from (typical values from the parts' datasheets;
the turn-on bias residuals are navlab's choice, marked so):

- ``ideal``: no noise, no bias (the covariance floor only);
- ``low``: Analog Devices ADIS16470 (industrial MEMS): gyro angle random walk 0.34 °/√h,
  in-run bias stability 8 °/h; accelerometer velocity random walk 0.037 m/s/√h, bias
  stability 13 µg;
- ``medium``: Bosch BMI088: gyro noise density 0.014 °/s/√Hz, bias stability 2 °/h;
  accelerometer noise density 175 µg/√Hz; turn-on residual after a stationary calibration
  0.05 °/s and 2 mg (navlab's choice);
- ``high``: TDK InvenSense MPU-6050 (consumer): gyro noise density 0.005 °/s/√Hz,
  accelerometer 400 µg/√Hz; its zero-rate output tolerance is ±20 °/s uncalibrated, navlab
  leaves a turn-on residual of 0.3 °/s and 10 mg and a bias wander of 0.01 °/s (navlab's
  choice: a cheap part warming up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.component import Component
from core.messages import Header, Imu, Quaternion, Time, Vector3
from core.topics import TopicBus

IMU_TOPIC = "/imu/data"
IMU_FRAME = "base_link"
IMU_RATE_HZ = 50.0
GRAVITY = 9.80665  # m/s², the standard gravity robot_localization subtracts
BIAS_CORRELATION_S = 100.0  # s: how slowly the bias wanders
MIN_VARIANCE = 1e-9  # robot_localization's own floor for a measurement variance
TILT_VARIANCE = 1e-4  # rad²: roll / pitch of the on-board fusion (from the accelerometer)

_DEG = math.pi / 180.0
_G = 9.80665e-3  # m/s² per mg


@dataclass(frozen=True)
class ImuNoise:
    """Error model of a MEMS IMU. Densities per √Hz; biases as 1σ."""

    name: str
    part: str  # the real part the numbers come from
    gyro_noise_density: float  # rad/s/√Hz
    gyro_bias_instability: float  # rad/s (σ of the wandering bias)
    gyro_turn_on_bias: float  # rad/s (σ of the constant offset at power-on)
    accel_noise_density: float  # m/s²/√Hz
    accel_bias_instability: float  # m/s²
    accel_turn_on_bias: float  # m/s²


IMU_NOISE_PRESETS: dict[str, ImuNoise] = {
    "ideal": ImuNoise("ideal", "perfect sensor", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    # ADIS16470: ARW 0.34 °/√h = 0.34/60 °/s/√Hz; VRW 0.037 m/s/√h = 0.037/60 m/s²/√Hz.
    "low": ImuNoise("low", "Analog Devices ADIS16470", 0.34 / 60 * _DEG, 8 / 3600 * _DEG, 0.0,
                    0.037 / 60, 0.013 * _G, 0.0),
    "medium": ImuNoise("medium", "Bosch BMI088", 0.014 * _DEG, 2 / 3600 * _DEG, 0.05 * _DEG,
                       175e-3 * _G, 0.02 * _G, 2 * _G),
    "high": ImuNoise("high", "TDK InvenSense MPU-6050", 0.005 * _DEG, 0.01 * _DEG, 0.3 * _DEG,
                     400e-3 * _G, 0.5 * _G, 10 * _G),
}
IMU_MODES = ("off", *IMU_NOISE_PRESETS)  # the scenario field ``imu``


class ImuPublisher(Component):
    """Publishes ``/imu/data`` from the simulator's robot at ``rate_hz``.

    ``robot`` needs ``pose()`` → (x, y, yaw) and a pymunk ``body`` (world-frame ``velocity``,
    ``angular_velocity``); ``rng`` is the session's one generator."""

    name = "imu"

    def __init__(self, topics: TopicBus, robot, noise: ImuNoise, rng: np.random.Generator,
                 rate_hz: float = IMU_RATE_HZ, frame_id: str = IMU_FRAME) -> None:
        self.rate_hz = rate_hz
        self._topics, self._robot, self._rng = topics, robot, rng
        self._frame = frame_id
        self.noise = noise
        self._gyro_bias = np.zeros(3)
        self._accel_bias = np.zeros(3)
        self._last_velocity: tuple[float, float] | None = None
        self._last_ns: int | None = None
        self._started_ns: int | None = None
        self.yaw = 0.0  # the on-board fusion's integrated heading (rad)
        self.set_noise(noise)

    def set_noise(self, noise: ImuNoise) -> None:
        """Switch the error model (a new part: new turn-on biases, drawn from the RNG)."""
        self.noise = noise
        draw = self._rng.standard_normal(6) if (noise.gyro_turn_on_bias or noise.accel_turn_on_bias) \
            else np.zeros(6)
        self._turn_on_gyro = draw[:3] * noise.gyro_turn_on_bias
        self._turn_on_accel = draw[3:] * noise.accel_turn_on_bias
        self._gyro_bias[:] = 0.0
        self._accel_bias[:] = 0.0

    @property
    def gyro_bias(self) -> np.ndarray:
        """The gyro's present total bias (rad/s), x y z: what the truth is off by."""
        return self._turn_on_gyro + self._gyro_bias

    def update(self, now_ns: int) -> None:
        n = self.noise
        body = self._robot.body
        _, _, yaw_true = self._robot.pose()
        vx, vy = float(body.velocity[0]), float(body.velocity[1])
        omega = float(body.angular_velocity)
        if self._started_ns is None:
            self._started_ns = now_ns
        dt = (now_ns - self._last_ns) * 1e-9 if self._last_ns is not None else 0.0
        if dt > 0.0 and self._last_velocity is not None:
            ax_w = (vx - self._last_velocity[0]) / dt
            ay_w = (vy - self._last_velocity[1]) / dt
        else:
            ax_w = ay_w = 0.0
        self._last_velocity, self._last_ns = (vx, vy), now_ns
        c, s = math.cos(yaw_true), math.sin(yaw_true)
        true_accel = np.array([c * ax_w + s * ay_w, -s * ax_w + c * ay_w, GRAVITY])
        true_rate = np.array([0.0, 0.0, omega])

        noisy = n.gyro_noise_density or n.accel_noise_density or n.gyro_bias_instability \
            or n.accel_bias_instability
        white = self._rng.standard_normal(12) if noisy else np.zeros(12)
        sample_sigma = math.sqrt(self.rate_hz)
        if dt > 0.0:  # the bias wanders: b ← b·e^(−dt/τ) + σ·√(1 − e^(−2dt/τ))·w
            decay = math.exp(-dt / BIAS_CORRELATION_S)
            step = math.sqrt(max(0.0, 1.0 - decay * decay))
            self._gyro_bias = self._gyro_bias * decay + n.gyro_bias_instability * step * white[6:9]
            self._accel_bias = self._accel_bias * decay + n.accel_bias_instability * step * white[9:12]
        rate = (true_rate + self._turn_on_gyro + self._gyro_bias
                + n.gyro_noise_density * sample_sigma * white[0:3])
        accel = (true_accel + self._turn_on_accel + self._accel_bias
                 + n.accel_noise_density * sample_sigma * white[3:6])
        if dt > 0.0:
            self.yaw = math.remainder(self.yaw + float(rate[2]) * dt, 2 * math.pi)

        t = (now_ns - self._started_ns) * 1e-9
        gyro_var = max(MIN_VARIANCE, (n.gyro_noise_density * sample_sigma) ** 2)
        accel_var = max(MIN_VARIANCE, (n.accel_noise_density * sample_sigma) ** 2)
        bias_sigma = math.hypot(n.gyro_turn_on_bias, n.gyro_bias_instability)
        yaw_var = max(MIN_VARIANCE, n.gyro_noise_density ** 2 * t + (bias_sigma * t) ** 2)
        self._topics.publish(IMU_TOPIC, Imu(
            header=Header(stamp=Time.from_nanoseconds(now_ns), frame_id=self._frame),
            orientation=Quaternion.from_yaw(self.yaw),
            orientation_covariance=_diag(TILT_VARIANCE, TILT_VARIANCE, yaw_var),
            angular_velocity=Vector3(*map(float, rate)),
            angular_velocity_covariance=_diag(gyro_var, gyro_var, gyro_var),
            linear_acceleration=Vector3(*map(float, accel)),
            linear_acceleration_covariance=_diag(accel_var, accel_var, accel_var)), self.name)


def _diag(a: float, b: float, c: float) -> list[float]:
    return [a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, c]
