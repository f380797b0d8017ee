"""robot_localization's UKF (ukf.cpp) on filterpy's UnscentedKalmanFilter.

Sigma points are van der Merwe's scaled points with robot_localization's ``alpha``, ``kappa``
and ``beta`` (defaults 0.001, 0, 2): λ = α²(n + κ) − n, W₀ᵐ = λ/(n + λ),
W₀ᶜ = W₀ᵐ + 1 − α² + β, Wᵢ = 1/(2(n + λ)), n = 15 — filterpy's MerweScaledSigmaPoints.

robot_localization's two departures from the textbook UKF are kept, on purpose:

* **predict** moves every sigma point with the transfer matrix F of the *mean* state
  (χᵢ ← F(x̂)·χᵢ), so the prediction is the linear one, x = F x̂ and P = F P Fᵀ, plus Δ·Q
  ("not strictly in the theoretical UKF formulation", ukf.cpp). The control term is applied to
  the state first.
* **correct** reuses the predicted sigma points when no correction happened since the
  prediction (``uncorrected_``), so S and P_xz do not see the Δ·Q just added; after a
  correction fresh points are drawn from (x, P). Then S = Σ Wᶜ Δz Δzᵀ + R, K = P_xz S⁻¹, the
  angle differences are wrapped, the measurement is refused when yᵀ S⁻¹ y ≥ threshold², else
  x += K y, P −= K S Kᵀ and the angles are wrapped.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from core.estimation.robot_localization.ekf import _ANGLE_MASK, wrap_angles
from core.estimation.robot_localization.filter_base import (FilterBase, measured_indices,
                                                            measurement_noise)
from core.estimation.robot_localization.motion_model import transfer_function
from core.estimation.robot_localization.state import STATE_SIZE, Measurement, wrap_state_angles

DEFAULT_ALPHA, DEFAULT_KAPPA, DEFAULT_BETA = 0.001, 0.0, 2.0


def matrix_sqrt(m: np.ndarray) -> np.ndarray:
    """U with Uᵀ U = m (Cholesky; an eigen-decomposition when rounding made m indefinite).

    numpy's LAPACK, not scipy's: scipy's OpenBLAS wakes its thread pool on every small call."""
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
        p = p + noise_cov
    return x, p


def _residual(is_angle: np.ndarray):
    """a − b with the ``is_angle`` entries (last axis) wrapped; rows of a 2-D ``a`` at once."""

    def residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = np.subtract(a, b)
        if is_angle.any():
            d[..., is_angle] = wrap_angles(d[..., is_angle])
        return d

    return residual


class _UnscentedKalmanFilter(UnscentedKalmanFilter):
    """filterpy's UKF with robot_localization's prediction and vectorised loops."""

    uncorrected = False

    def predict_with_transfer(self, dt: float) -> None:
        """Sigma points from (x, P), each moved by F(x̂); mean and covariance; + Q (= Δ·Q)."""
        sigmas = self.points_fn.sigma_points(self.x, self.P)
        f = transfer_function(self.x, dt)
        self.sigmas_f = sigmas @ f.T
        self.x, self.P = unscented_transform(self.sigmas_f, self.Wm, self.Wc, self.Q)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()
        self.uncorrected = True

    def update_selected(self, z: np.ndarray, r: np.ndarray, indices: np.ndarray) -> None:
        """filterpy's ``update`` for h(x) = x[indices] (a selection), with the measurement
        sigma points taken as one slice instead of 31 calls of h: the same steps (S, S⁻¹,
        Pxz, K, y, x += K y, P −= K S Kᵀ) and the same stored results."""
        self.sigmas_h = self.sigmas_f[:, indices]
        zp, self.S = unscented_transform(self.sigmas_h, self.Wm, self.Wc, r, self.z_mean,
                                         self.residual_z)
        self.SI = self.inv(self.S)
        pxz = self.cross_variance(self.x, zp, self.sigmas_f, self.sigmas_h)
        self.K = pxz @ self.SI
        self.y = self.residual_z(z, zp)
        self.x = self.state_add(self.x, self.K @ self.y)
        self.P = self.P - self.K @ (self.S @ self.K.T)
        self.z = z.copy()
        self.x_post, self.P_post = self.x.copy(), self.P.copy()
        self._log_likelihood = self._likelihood = self._mahalanobis = None

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        dx = self.residual_x(sigmas_f, x)
        dz = self.residual_z(sigmas_h, z)
        return (dx.T * self.Wc) @ dz


class Ukf(FilterBase):
    """The unscented Kalman filter of robot_localization."""

    def __init__(self, alpha: float = DEFAULT_ALPHA, kappa: float = DEFAULT_KAPPA,
                 beta: float = DEFAULT_BETA) -> None:
        self.ukf = _UnscentedKalmanFilter(
            dim_x=STATE_SIZE, dim_z=STATE_SIZE, dt=1.0 / 30.0, hx=lambda x: x, fx=None,
            points=self._points(alpha, kappa, beta), residual_x=_residual(_ANGLE_MASK))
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
        self.ukf.uncorrected = False

    @property
    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        return self.ukf.Wm, self.ukf.Wc

    def _set_state_storage(self, state: np.ndarray, covariance: np.ndarray) -> None:
        self.ukf.x, self.ukf.P = state, covariance
        self.ukf.uncorrected = False

    @property
    def state(self) -> np.ndarray:
        return self.ukf.x

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self._set_state_storage(np.array(value, dtype=float), self.ukf.P)

    @property
    def covariance(self) -> np.ndarray:
        return self.ukf.P

    @covariance.setter
    def covariance(self, value: np.ndarray) -> None:
        self._set_state_storage(self.ukf.x, np.array(value, dtype=float))

    def predict(self, reference_time: float, dt: float) -> None:
        """Ukf::predict: control, sigma points moved by F(x̂), mean, covariance + Δ·Q."""
        self.apply_control(reference_time, dt)
        ukf = self.ukf
        ukf.Q = dt * self.noise_for_prediction()
        ukf.predict_with_transfer(dt)
        wrap_state_angles(ukf.x)

    def correct(self, measurement: Measurement) -> bool:
        """Ukf::correct; returns False when nothing was fused (no valid entry, or gated out)."""
        indices = measured_indices(measurement)
        if indices.size == 0:
            return False
        ukf = self.ukf
        if not ukf.uncorrected:
            ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        r = measurement_noise(measurement, indices)
        z = measurement.values[indices]
        before = ukf.x.copy(), ukf.P.copy(), ukf.sigmas_f
        ukf.residual_z = _residual(_ANGLE_MASK[indices])
        ukf.update_selected(z, r, indices)
        threshold = measurement.mahalanobis_threshold
        if float(ukf.y @ ukf.SI @ ukf.y) >= threshold * threshold:
            ukf.x, ukf.P, ukf.sigmas_f = before
            self.rejected += 1
            return False
        wrap_state_angles(ukf.x)
        ukf.uncorrected = False
        return True
