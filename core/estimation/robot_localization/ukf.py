"""robot_localization's UKF (ukf.cpp) on filterpy's UnscentedKalmanFilter.

Sigma points are van der Merwe's scaled points with robot_localization's ``alpha``, ``kappa``
and ``beta`` (defaults 0.001, 0, 2): λ = α²(n + κ) − n, W₀ᵐ = λ/(n + λ),
W₀ᶜ = W₀ᵐ + 1 − α² + β, Wᵢ = 1/(2(n + λ)), n = 15.

* **predict**: the control term on the state, then every sigma point through the motion model,
  x = the weighted mean (angles averaged on the circle), P = Σ Wᶜ (χ − x)(χ − x)ᵀ + Δ·Q.
* **correct**: fresh sigma points from (x, P), projected by the selection H; S = P_zz + R,
  K = P_xz S⁻¹, angle differences wrapped, refused when yᵀ S⁻¹ y ≥ threshold², else x += K y,
  P −= K S Kᵀ, angles wrapped.

Where robot_localization projects every sigma point with the transfer matrix F of the *mean*
state, we pass each point through the nonlinear model itself (the unscented transform as
filterpy does it); for planar motion at 30 Hz the two agree to well below the noise.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from core.estimation.robot_localization.ekf import _ANGLE_MASK, wrap_angles
from core.estimation.robot_localization.filter_base import (FilterBase, measured_indices,
                                                            measurement_noise, passes_gate)
from core.estimation.robot_localization.motion_model import propagate, propagate_batch
from core.estimation.robot_localization.state import STATE_SIZE, Measurement, wrap_state_angles

DEFAULT_ALPHA, DEFAULT_KAPPA, DEFAULT_BETA = 0.001, 0.0, 2.0


def matrix_sqrt(m: np.ndarray) -> np.ndarray:
    """U with Uᵀ U = m (Cholesky; an eigen-decomposition when rounding made m indefinite)."""
    try:
        return np.linalg.cholesky(m).T
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(0.5 * (m + m.T))
        return (v * np.sqrt(np.clip(w, 0.0, None))).T


def unscented_transform(sigmas: np.ndarray, wm: np.ndarray, wc: np.ndarray,
                        noise_cov: np.ndarray | None = None, mean_fn=None, residual_fn=None):
    """filterpy's unscented transform, vectorised also for a custom residual (angles)."""
    x = mean_fn(sigmas, wm) if mean_fn is not None else wm @ sigmas
    y = residual_fn(sigmas, x) if residual_fn is not None else sigmas - x
    p = (y.T * wc) @ y
    if noise_cov is not None:
        p += noise_cov
    return x, p


class _UnscentedKalmanFilter(UnscentedKalmanFilter):
    """filterpy's UKF with its per-sigma-point Python loops done on whole arrays."""

    def compute_process_sigmas(self, dt, fx=None, **fx_args):
        sigmas = self.points_fn.sigma_points(self.x, self.P)
        self.sigmas_f = propagate_batch(sigmas, dt)

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        dx = self.residual_x(sigmas_f, x)
        dz = self.residual_z(sigmas_h, z)
        return (dx.T * self.Wc) @ dz


def _mean(is_angle: np.ndarray):
    """A weighted mean of sigma points that averages the ``is_angle`` columns on the circle."""

    def mean(sigmas: np.ndarray, weights: np.ndarray) -> np.ndarray:
        out = weights @ sigmas
        if is_angle.any():
            ref = sigmas[0, is_angle]
            diff = wrap_angles(sigmas[:, is_angle] - ref)
            out[is_angle] = wrap_angles(ref + weights @ diff)
        return out

    return mean


def _residual(is_angle: np.ndarray):
    """a − b with the ``is_angle`` entries (last axis) wrapped; rows of a 2-D ``a`` at once."""

    def residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = np.subtract(a, b)
        if is_angle.any():
            d[..., is_angle] = wrap_angles(d[..., is_angle])
        return d

    return residual


class Ukf(FilterBase):
    """The unscented Kalman filter of robot_localization."""

    def __init__(self, alpha: float = DEFAULT_ALPHA, kappa: float = DEFAULT_KAPPA,
                 beta: float = DEFAULT_BETA) -> None:
        self.ukf = _UnscentedKalmanFilter(
            dim_x=STATE_SIZE, dim_z=STATE_SIZE, dt=1.0 / 30.0, hx=lambda x: x, fx=propagate,
            points=self._points(alpha, kappa, beta), x_mean_fn=_mean(_ANGLE_MASK),
            residual_x=_residual(_ANGLE_MASK))
        super().__init__()

    @staticmethod
    def _points(alpha: float, kappa: float, beta: float) -> MerweScaledSigmaPoints:
        return MerweScaledSigmaPoints(STATE_SIZE, alpha=alpha, beta=beta, kappa=kappa,
                                      sqrt_method=matrix_sqrt)

    def set_weights(self, alpha: float, kappa: float, beta: float) -> None:
        """New ``alpha``, ``kappa``, ``beta`` (the sigma-point spread and weights)."""
        points = self._points(alpha, kappa, beta)
        self.ukf.points_fn = points
        self.ukf.Wm, self.ukf.Wc = points.Wm, points.Wc

    @property
    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        return self.ukf.Wm, self.ukf.Wc

    def _set_state_storage(self, state: np.ndarray, covariance: np.ndarray) -> None:
        self.ukf.x, self.ukf.P = state, covariance

    @property
    def state(self) -> np.ndarray:
        return self.ukf.x

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self.ukf.x = np.array(value, dtype=float)

    @property
    def covariance(self) -> np.ndarray:
        return self.ukf.P

    @covariance.setter
    def covariance(self, value: np.ndarray) -> None:
        self.ukf.P = np.array(value, dtype=float)

    def predict(self, reference_time: float, dt: float) -> None:
        """Ukf::predict: control, sigma points through the model, mean and P + Δ·Q."""
        self.apply_control(reference_time, dt)
        ukf = self.ukf
        ukf.P = 0.5 * (ukf.P + ukf.P.T)
        ukf.Q = dt * self.noise_for_prediction()
        ukf.predict(dt=dt, UT=unscented_transform)
        wrap_state_angles(ukf.x)

    def correct(self, measurement: Measurement) -> bool:
        """Ukf::correct; returns False when nothing was fused (no valid entry, or gated out)."""
        indices = measured_indices(measurement)
        if indices.size == 0:
            return False
        ukf = self.ukf
        is_angle = _ANGLE_MASK[indices]
        r = measurement_noise(measurement, indices)
        z = measurement.values[indices]
        before = ukf.x.copy(), ukf.P.copy()
        ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        ukf.z_mean = _mean(is_angle)
        ukf.residual_z = _residual(is_angle)
        ukf.update(z, R=r, UT=unscented_transform, hx=lambda x: x[indices])
        if not passes_gate(ukf.y, ukf.S, measurement.mahalanobis_threshold):
            ukf.x, ukf.P = before
            self.rejected += 1
            return False
        wrap_state_angles(ukf.x)
        return True
