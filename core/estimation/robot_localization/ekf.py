"""robot_localization's EKF (ekf.cpp) on filterpy's ExtendedKalmanFilter.

* **predict**: x ← F(x)·x with the angles wrapped, P ← J P Jᵀ + Δ·Q (Q scaled by the time step,
  not added per step); the control term first, when ``use_control`` is on.
* **correct**: H selects the measured entries (NaN/Inf skipped); variances are clamped to
  ≥ 1e-9; angle innovations are wrapped; the measurement is refused when the squared Mahalanobis
  distance yᵀ S⁻¹ y reaches threshold²; else filterpy's update (K = P Hᵀ S⁻¹, x += K y, and the
  Joseph form P = (I − KH) P (I − KH)ᵀ + K R Kᵀ), then the angles are wrapped.

Both steps run compiled (:mod:`.ekf_kernels`, numba) on filterpy's x and P, in place: the
numpy path below (``Ekf(compiled=False)``) is the reference they are tested against and costs
about 100 µs a measurement in call overhead; the kernels about 10.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from core.estimation.robot_localization import ekf_kernels
from core.estimation.robot_localization.filter_base import (FilterBase, measured_indices,
                                                            measurement_noise)
from core.estimation.robot_localization.motion_model import transfer_function, transfer_jacobian
from core.estimation.robot_localization.state import (ANGLES, STATE_SIZE, Measurement,
                                                      wrap_state_angles)

_ANGLE_MASK = np.zeros(STATE_SIZE, dtype=bool)
_ANGLE_MASK[list(ANGLES)] = True
_TWO_PI = 2.0 * np.pi


def wrap_angles(angles: np.ndarray) -> np.ndarray:
    """Angles (any shape) wrapped to [-π, π)."""
    return np.remainder(angles + np.pi, _TWO_PI) - np.pi


def wrap_innovation(innovation: np.ndarray, is_angle: np.ndarray) -> np.ndarray:
    """Wrap the angle entries of an innovation vector to [-π, π) (in place; returned)."""
    if is_angle.any():
        innovation[is_angle] = wrap_angles(innovation[is_angle])
    return innovation


class _ExtendedKalmanFilter(ExtendedKalmanFilter):
    """filterpy's EKF, with an update for a measurement that selects state entries.

    H is a selection matrix (robot_localization's state_to_measurement_mapping), so P Hᵀ and
    H P Hᵀ are slices of P and I − KH is I with K subtracted from the measured columns; the
    result is filterpy's update (K = P Hᵀ S⁻¹, x += K y, the Joseph form for P) without the
    15×15 products by H. S is inverted with numpy: filterpy's ``scipy.linalg.inv`` costs about
    1.4 ms for a 7×7 matrix here (scipy's OpenBLAS wakes its thread pool on every call)."""

    def innovation(self, z: np.ndarray, indices: np.ndarray, r: np.ndarray,
                   is_angle: np.ndarray) -> float:
        """Set y, S, S⁻¹ for measuring ``indices``; return the squared Mahalanobis distance."""
        self.y = wrap_innovation(z - self.x.take(indices), is_angle)
        self.S = self.P.take(indices, 0).take(indices, 1) + r
        self.SI = np.linalg.inv(self.S)
        self.z = z
        return float(self.y @ self.SI @ self.y)

    def update_selected(self, indices: np.ndarray, r: np.ndarray) -> None:
        """The update after ``innovation``: gain, state, Joseph-form covariance."""
        self.K = self.P.take(indices, 1) @ self.SI
        self.x = self.x + self.K @ self.y
        i_kh = self._I.copy()
        i_kh[:, indices] -= self.K
        self.P = i_kh @ self.P @ i_kh.T + self.K @ r @ self.K.T
        self._log_likelihood = self._likelihood = self._mahalanobis = None


class Ekf(FilterBase):
    """The extended Kalman filter of robot_localization.

    ``compiled`` (default): predict and correct in :mod:`.ekf_kernels`; False: the numpy
    reference path on filterpy's update (the same numbers to rounding)."""

    def __init__(self, compiled: bool = True) -> None:
        self.compiled = compiled
        self.kf = _ExtendedKalmanFilter(dim_x=STATE_SIZE, dim_z=STATE_SIZE)
        self.kf.x = np.zeros(STATE_SIZE)
        self.singular = 0  # measurements not fused because S could not be inverted
        super().__init__()

    def _set_state_storage(self, state: np.ndarray, covariance: np.ndarray) -> None:
        self.kf.x = np.ascontiguousarray(state, dtype=np.float64)
        self.kf.P = np.ascontiguousarray(covariance, dtype=np.float64)

    @property
    def state(self) -> np.ndarray:
        return self.kf.x

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self.kf.x = np.array(value, dtype=np.float64)  # a C-contiguous copy for the kernels

    @property
    def covariance(self) -> np.ndarray:
        return self.kf.P

    @covariance.setter
    def covariance(self, value: np.ndarray) -> None:
        self.kf.P = np.array(value, dtype=np.float64)

    def _storage(self) -> tuple[np.ndarray, np.ndarray]:
        """filterpy's x and P as the kernels need them (float64, C order; in place)."""
        kf = self.kf
        x, p = kf.x, kf.P
        if not (x.dtype == np.float64 and x.flags.c_contiguous and x.flags.writeable):
            x = kf.x = np.array(x, dtype=np.float64)
        if not (p.dtype == np.float64 and p.flags.c_contiguous and p.flags.writeable):
            p = kf.P = np.array(p, dtype=np.float64)
        return x, p

    def predict(self, reference_time: float, dt: float) -> None:
        """Ekf::predict: control, x ← F x (angles wrapped), P ← J P Jᵀ + Δ·Q."""
        self.apply_control(reference_time, dt)
        if self.compiled:
            x, p = self._storage()
            q = np.asarray(self.noise_for_prediction(), dtype=np.float64)
            ekf_kernels.predict(x, p, q, float(dt))
            return
        kf = self.kf
        f = transfer_function(kf.x, dt)
        j = transfer_jacobian(kf.x, dt, f)
        kf.F = j
        kf.x = f @ kf.x
        wrap_state_angles(kf.x)
        kf.P = j @ kf.P @ j.T + dt * self.noise_for_prediction()

    def correct(self, measurement: Measurement) -> bool:
        """Ekf::correct; returns False when nothing was fused (no valid entry, or gated out)."""
        if self.compiled:
            x, p = self._storage()
            fused = ekf_kernels.correct(
                x, p, np.asarray(measurement.values, dtype=np.float64),
                np.asarray(measurement.covariance, dtype=np.float64),
                np.asarray(measurement.update_vector, dtype=np.bool_),
                float(measurement.mahalanobis_threshold))
            if fused == -2:  # S singular: numpy's inv raises or returns garbage; fuse nothing
                self.singular += 1
            elif fused < 0:
                self.rejected += 1
            return fused > 0
        indices = measured_indices(measurement)
        if indices.size == 0:
            return False
        kf = self.kf
        r = measurement_noise(measurement, indices)
        squared = kf.innovation(measurement.values[indices], indices, r, _ANGLE_MASK[indices])
        threshold = measurement.mahalanobis_threshold
        if squared >= threshold * threshold:
            self.rejected += 1
            return False
        kf.update_selected(indices, r)
        wrap_state_angles(kf.x)
        return True
