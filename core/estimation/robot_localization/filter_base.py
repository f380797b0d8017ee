"""What robot_localization's filters share (filter_base.cpp): initialisation, predict-then-correct.

``process_measurement`` is FilterBase::processMeasurement:

* the **first** measurement initialises the filter: the measured entries of the state and their
  covariance block are copied in, and nothing is corrected;
* later ones predict from the last measurement time to the measurement's stamp (only forward;
  an out-of-sequence measurement from another topic is corrected without a prediction, and the
  last measurement time does not go back), then correct.

Subclasses (:class:`~.ekf.Ekf`, :class:`~.ukf.Ukf`) implement ``predict`` and ``correct``.
"""

from __future__ import annotations

import math

import numpy as np

from core.estimation.robot_localization.motion_model import ControlModel
from core.estimation.robot_localization.state import (DEFAULT_INITIAL_COVARIANCE_DIAGONAL,
                                                      DEFAULT_PROCESS_NOISE_DIAGONAL, POSE_SIZE,
                                                      STATE_SIZE, MIN_VARIANCE, Measurement)

# FilterBase::validateDelta: a jump this large (s) is a sim-time artefact, replaced by 0.01 s.
MAX_DELTA = 100000.0


class FilterBase:
    """State, covariance and the shared measurement logic of both filters."""

    def __init__(self) -> None:
        self.process_noise = np.diag(DEFAULT_PROCESS_NOISE_DIAGONAL)
        self.initial_covariance = np.diag(DEFAULT_INITIAL_COVARIANCE_DIAGONAL)
        self.sensor_timeout = 1.0 / 30.0
        self.use_dynamic_process_noise = False
        self.control: ControlModel | None = None
        self.initialized = False
        self.last_measurement_ns = 0  # integer nanoseconds, like rclcpp::Time
        self.predicted_state = np.zeros(STATE_SIZE)
        self.rejected = 0  # measurements refused by the Mahalanobis gate
        self._set_state_storage(np.zeros(STATE_SIZE), self.initial_covariance.copy())

    # --- storage (subclasses keep x and P inside their filterpy object) ------------------------

    def _set_state_storage(self, state: np.ndarray, covariance: np.ndarray) -> None:
        self._state, self._covariance = state, covariance

    @property
    def state(self) -> np.ndarray:
        return self._state

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self._set_state_storage(np.array(value, dtype=float), self.covariance)

    @property
    def covariance(self) -> np.ndarray:
        return self._covariance

    @covariance.setter
    def covariance(self, value: np.ndarray) -> None:
        self._set_state_storage(self.state, np.array(value, dtype=float))

    # --- FilterBase ---------------------------------------------------------------------------

    @property
    def last_measurement_time(self) -> float:
        """The stamp of the last measurement fused (or predicted to), in seconds."""
        return self.last_measurement_ns * 1e-9

    def reset(self) -> None:
        """Back to uninitialised: zero state, P = initial_estimate_covariance."""
        self._set_state_storage(np.zeros(STATE_SIZE), self.initial_covariance.copy())
        self.initialized = False
        self.last_measurement_ns = 0
        self.rejected = 0

    def process_measurement(self, measurement: Measurement) -> None:
        """Initialise from, or predict to and correct with, one measurement."""
        delta_ns = 0
        if self.initialized:
            delta_ns = measurement.time_ns - self.last_measurement_ns
            if delta_ns > 0:
                self.predict(measurement.time, validate_delta(delta_ns * 1e-9))
                self.predicted_state = self.state.copy()
            self.correct(measurement)
        else:
            self._initialise(measurement)
        if delta_ns >= 0:
            self.last_measurement_ns = measurement.time_ns

    def _initialise(self, measurement: Measurement) -> None:
        mask = measurement.update_vector
        state, covariance = self.state.copy(), self.covariance.copy()
        state[mask] = measurement.values[mask]
        both = np.outer(mask, mask)
        covariance[both] = measurement.covariance[both]
        self._set_state_storage(state, covariance)
        self.initialized = True

    def predict_to(self, time_ns: int) -> None:
        """Predict up to ``time_ns`` and make it the last measurement time (the sensor timeout
        and ``predict_to_current_time`` paths of RosFilter::integrateMeasurements)."""
        delta_ns = time_ns - self.last_measurement_ns
        if delta_ns > 0:
            self.predict(time_ns * 1e-9, validate_delta(delta_ns * 1e-9))
        self.last_measurement_ns = time_ns

    def noise_for_prediction(self) -> np.ndarray:
        """Q, or with ``dynamic_process_noise_covariance`` its pose block scaled by ‖twist‖²."""
        if not self.use_dynamic_process_noise:
            return self.process_noise
        speed2 = float(np.dot(self.state[6:12], self.state[6:12]))
        q = self.process_noise.copy()
        q[:POSE_SIZE, :POSE_SIZE] *= speed2
        return q

    def apply_control(self, reference_time: float, dt: float) -> None:
        if self.control is not None:
            self.control.apply(self.state, reference_time, dt)

    def predict(self, reference_time: float, dt: float) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def correct(self, measurement: Measurement) -> bool:  # pragma: no cover - interface
        raise NotImplementedError


def validate_delta(delta: float) -> float:
    """FilterBase::validateDelta: an absurd time step (> 100000 s) becomes 0.01 s."""
    return 0.01 if delta > MAX_DELTA else delta


def measured_indices(measurement: Measurement) -> np.ndarray:
    """The indices to fuse: update_vector set and the value finite (NaN/Inf are skipped)."""
    return np.flatnonzero(measurement.update_vector & np.isfinite(measurement.values))


def measurement_noise(measurement: Measurement, indices: np.ndarray) -> np.ndarray:
    """R for ``indices``: negative variances made positive, tiny ones raised to 1e-9."""
    r = measurement.covariance.take(indices, 0).take(indices, 1)
    diag = r.diagonal()
    if (diag < MIN_VARIANCE).any():
        k = np.arange(indices.size)
        r[k, k] = np.maximum(np.abs(diag), MIN_VARIANCE)
    return r


def passes_gate(innovation: np.ndarray, innovation_covariance: np.ndarray, threshold: float) -> bool:
    """The Mahalanobis gate: keep iff yᵀ S⁻¹ y < threshold² (threshold in σ)."""
    if math.isinf(threshold):
        return True
    squared = float(innovation @ np.linalg.solve(innovation_covariance, innovation))
    return squared < threshold * threshold
