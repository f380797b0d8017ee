"""nav2_amcl's motion models: DifferentialMotionModel and OmniMotionModel (reference §2.3).

Both sample Probabilistic Robotics' ``sample_motion_model_odometry`` (p. 136) for every particle
at once, with the filter's numpy Generator. ``pose`` is the odom pose of the base at the new
scan, ``delta`` = pose − pose at the last filter update (x, y in the odom frame, θ wrapped).
The α values multiply **variances**; θ is not wrapped after the update (as in nav2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.estimation.amcl.pf_kernels import apply_steps, differential_steps

DIFFERENTIAL = "nav2_amcl::DifferentialMotionModel"
OMNI = "nav2_amcl::OmniMotionModel"
# pluginlib names, plus the strings foxy's robot_model_type took
MOTION_MODEL_NAMES = {DIFFERENTIAL: DIFFERENTIAL, OMNI: OMNI,
                      "differential": DIFFERENTIAL, "omnidirectional": OMNI}


def normalize(z: float | np.ndarray) -> float | np.ndarray:
    """angleutils::normalize: atan2(sin z, cos z)."""
    return np.arctan2(np.sin(z), np.cos(z))


def _angle_diff_scalar(a: float, b: float) -> float:
    a, b = math.atan2(math.sin(a), math.cos(a)), math.atan2(math.sin(b), math.cos(b))
    d1 = a - b
    d2 = 2 * math.pi - abs(d1)
    if d1 > 0:
        d2 = -d2
    return d1 if abs(d1) < abs(d2) else d2


def angle_diff(a: float | np.ndarray, b: float | np.ndarray) -> float | np.ndarray:
    """angleutils::angle_diff: the signed difference a − b wrapped to [−π, π] (scalars in
    plain math, arrays in numpy: the same arithmetic)."""
    if isinstance(a, (float, int)) and isinstance(b, (float, int)):
        return _angle_diff_scalar(float(a), float(b))
    a, b = normalize(a), normalize(b)
    d1 = a - b
    d2 = 2 * math.pi - np.abs(d1)
    d2 = np.where(d1 > 0, -d2, d2)
    out = np.where(np.abs(d1) < np.abs(d2), d1, d2)
    return float(out) if np.ndim(out) == 0 else out


@dataclass
class MotionNoise:
    alpha1: float = 0.2  # rotation noise from rotation
    alpha2: float = 0.2  # rotation noise from translation
    alpha3: float = 0.2  # translation noise from translation
    alpha4: float = 0.2  # translation noise from rotation
    alpha5: float = 0.2  # strafe noise from translation (omni only)


class DifferentialMotionModel:
    """nav2_amcl::DifferentialMotionModel::odometryUpdate."""

    name = DIFFERENTIAL

    def __init__(self, noise: MotionNoise) -> None:
        self.noise = noise

    def decompose(self, pose: np.ndarray, delta: np.ndarray) -> tuple[float, float, float, float, float]:
        """(δrot1, δtrans, δrot2, δrot1_noise, δrot2_noise) of an odometry step."""
        old_yaw = pose[2] - delta[2]
        trans = math.hypot(delta[0], delta[1])
        rot1 = 0.0 if trans < 0.01 else angle_diff(math.atan2(delta[1], delta[0]), old_yaw)
        rot2 = angle_diff(delta[2], rot1)
        # backward motion is treated like forward motion for the noise
        rot1_noise = min(abs(angle_diff(rot1, 0.0)), abs(angle_diff(rot1, math.pi)))
        rot2_noise = min(abs(angle_diff(rot2, 0.0)), abs(angle_diff(rot2, math.pi)))
        return rot1, trans, rot2, rot1_noise, rot2_noise

    def sigmas(self, pose: np.ndarray, delta: np.ndarray) -> tuple[float, float, float]:
        """Standard deviations of the rot1, trans and rot2 samples."""
        return self._sigmas_of(self.decompose(pose, delta))

    def _sigmas_of(self, steps: tuple[float, float, float, float, float]
                   ) -> tuple[float, float, float]:
        a = self.noise
        _, trans, _, n1, n2 = steps
        return (math.sqrt(a.alpha1 * n1 * n1 + a.alpha2 * trans * trans),
                math.sqrt(a.alpha3 * trans * trans + a.alpha4 * n1 * n1 + a.alpha4 * n2 * n2),
                math.sqrt(a.alpha1 * n2 * n2 + a.alpha2 * trans * trans))

    def odometry_update(self, poses: np.ndarray, pose: np.ndarray, delta: np.ndarray,
                        rng: np.random.Generator) -> None:
        """Move every particle (rows x, y, θ of ``poses``, in place) by a sampled step."""
        steps = self.decompose(pose, delta)
        rot1, trans, rot2, _, _ = steps
        s_rot1, s_trans, s_rot2 = self._sigmas_of(steps)
        e = rng.standard_normal((3, len(poses)))
        # angle_diff(rot1, s_rot1·e₀) and angle_diff(rot2, s_rot2·e₂): the angles normalised
        # by numpy here, the rest of its arithmetic per particle in a compiled loop
        heading, trans_hat, turn = differential_steps(
            float(normalize(rot1)), float(normalize(rot2)), normalize(s_rot1 * e[0]),
            normalize(s_rot2 * e[2]), trans, s_trans, e[1], np.ascontiguousarray(poses[:, 2]))
        # any memory layout (numba compiles one per layout); θ is not wrapped, as in nav2
        apply_steps(poses, trans_hat, np.cos(heading), np.sin(heading), turn)


class OmniMotionModel:
    """nav2_amcl::OmniMotionModel::odometryUpdate."""

    name = OMNI

    def __init__(self, noise: MotionNoise) -> None:
        self.noise = noise

    def sigmas(self, pose: np.ndarray, delta: np.ndarray) -> tuple[float, float, float]:
        """Standard deviations of the trans, rot and strafe samples."""
        a = self.noise
        t, r = math.hypot(delta[0], delta[1]), float(delta[2])
        return (math.sqrt(a.alpha3 * t * t + a.alpha4 * r * r),
                math.sqrt(a.alpha1 * r * r + a.alpha2 * t * t),
                math.sqrt(a.alpha4 * r * r + a.alpha5 * t * t))

    def odometry_update(self, poses: np.ndarray, pose: np.ndarray, delta: np.ndarray,
                        rng: np.random.Generator) -> None:
        trans, rot = math.hypot(delta[0], delta[1]), float(delta[2])
        s_trans, s_rot, s_strafe = self.sigmas(pose, delta)
        old_yaw = pose[2] - delta[2]
        e = rng.standard_normal((3, len(poses)))
        bearing = angle_diff(math.atan2(delta[1], delta[0]), old_yaw) + poses[:, 2]
        cb, sb = np.cos(bearing), np.sin(bearing)
        trans_hat = trans + s_trans * e[0]
        rot_hat = rot + s_rot * e[1]
        strafe_hat = s_strafe * e[2]
        poses[:, 0] += trans_hat * cb + strafe_hat * sb
        poses[:, 1] += trans_hat * sb - strafe_hat * cb
        poses[:, 2] += rot_hat


def create_motion_model(name: str, noise: MotionNoise):
    """The model named by ``robot_model_type``; KeyError for an unknown name."""
    plugin = MOTION_MODEL_NAMES[name]
    return DifferentialMotionModel(noise) if plugin == DIFFERENTIAL else OmniMotionModel(noise)
