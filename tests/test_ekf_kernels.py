"""The EKF's compiled predict and correct (core.estimation.robot_localization.ekf_kernels) give
the numbers of the numpy reference path (``Ekf(compiled=False)``), gate and wrap as it does,
and cost a fraction of it."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from core.estimation.robot_localization.ekf import Ekf
from core.estimation.robot_localization.ekf_kernels import invert, transfer_matrices
from core.estimation.robot_localization.motion_model import transfer_function, transfer_jacobian
from core.estimation.robot_localization.state import STATE_SIZE, Measurement

NS = 1_000_000_000


def random_measurements(seed: int, count: int = 300) -> list[Measurement]:
    """Pose and twist sub-measurements as the node makes them: random masks, correlated
    covariances, angles beyond ±π, now and then a NaN, a negative or zero variance, a gate."""
    rng = np.random.default_rng(seed)
    out, t = [], NS
    for i in range(count):
        t += int(rng.integers(5, 60)) * 1_000_000
        mask = rng.random(STATE_SIZE) < 0.5
        if not mask.any():
            mask[int(rng.integers(STATE_SIZE))] = True
        values = rng.normal(0.0, 1.0, STATE_SIZE)
        values[3:5] = rng.uniform(-0.5, 0.5, 2)  # roll, pitch away from ±90° (1/cos(pitch))
        values[5] = rng.uniform(-4.0, 4.0)  # yaw beyond ±π: the innovations wrap
        a = rng.normal(0.0, 0.1, (STATE_SIZE, STATE_SIZE))
        cov = a @ a.T + np.eye(STATE_SIZE) * 1e-3
        if i % 17 == 3:
            values[int(rng.integers(STATE_SIZE))] = math.nan
        if i % 13 == 5:
            k = int(rng.integers(STATE_SIZE))
            cov[k, k] = -abs(cov[k, k])  # made positive
        if i % 11 == 7:
            k = int(rng.integers(STATE_SIZE))
            cov[k, :] = cov[:, k] = 0.0  # raised to 1e-9
        threshold = float(rng.uniform(1.0, 6.0)) if i % 5 == 0 else math.inf
        out.append(Measurement(t, i, "m", values, cov, mask, threshold))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_filter_follows_the_numpy_path(seed):
    compiled, reference = Ekf(), Ekf(compiled=False)
    for f in (compiled, reference):
        f.process_noise = np.diag(np.linspace(0.01, 0.1, STATE_SIZE))
        f.initial_covariance = np.eye(STATE_SIZE) * 0.5
        f.reset()
    for m in random_measurements(seed):
        compiled.process_measurement(m)
        reference.process_measurement(m)
        assert np.allclose(compiled.state, reference.state, rtol=1e-9, atol=1e-12)
        assert np.allclose(compiled.covariance, reference.covariance, rtol=1e-9, atol=1e-12)
        assert compiled.rejected == reference.rejected
    assert compiled.rejected > 0  # the gate was exercised
    assert np.all(np.abs(compiled.state[3:6]) <= math.pi)


def test_transfer_matrices_are_the_motion_models():
    rng = np.random.default_rng(7)
    for _ in range(10):
        x = rng.normal(size=STATE_SIZE)
        x[4] = rng.uniform(-1.2, 1.2)
        dt = float(rng.uniform(0.001, 0.2))
        f, j = transfer_matrices(x, dt)
        assert np.allclose(f, transfer_function(x, dt), rtol=0, atol=1e-14)
        assert np.allclose(j, transfer_jacobian(x, dt), rtol=0, atol=1e-14)


def test_inverse_and_singular_innovation_covariance():
    rng = np.random.default_rng(4)
    for m in (1, 3, 7, 15):
        a = rng.normal(size=(m, m))
        s = a @ a.T + np.eye(m) * 1e-6
        inv, ok = invert(s)
        assert ok and np.allclose(inv, np.linalg.inv(s), rtol=1e-8, atol=1e-10)
    _, ok = invert(np.zeros((2, 2)))
    assert not ok
    f = Ekf()  # a singular S is not fused (numpy's inv would raise, or return garbage)
    f.covariance = np.zeros((STATE_SIZE, STATE_SIZE))
    f.initialized = True
    mask = np.zeros(STATE_SIZE, bool)
    mask[:2] = True
    cov = np.zeros((STATE_SIZE, STATE_SIZE))
    cov[0, 1] = cov[1, 0] = 1e-9  # with the zero variances raised to 1e-9: S singular
    assert f.correct(Measurement(NS, 0, "m", np.ones(STATE_SIZE), cov, mask)) is False
    assert f.singular == 1 and np.array_equal(f.state, np.zeros(STATE_SIZE))


def test_a_gated_measurement_changes_nothing():
    f = Ekf()
    f.process_measurement(Measurement(NS, 0, "m", np.zeros(STATE_SIZE), np.eye(STATE_SIZE) * 0.01,
                                      np.ones(STATE_SIZE, bool)))
    x, p = f.state.copy(), f.covariance.copy()
    far = Measurement(NS, 1, "m", np.full(STATE_SIZE, 5.0), np.eye(STATE_SIZE) * 0.01,
                      np.ones(STATE_SIZE, bool), 3.0)
    assert f.correct(far) is False and f.rejected == 1
    assert np.array_equal(f.state, x) and np.array_equal(f.covariance, p)


def test_compiled_update_is_several_times_cheaper():
    """CPU time per measurement (predict + correct): the kernels against the numpy path."""
    measurements = random_measurements(5, 400)
    cost = {}
    for compiled in (True, False):
        best = math.inf
        for _ in range(3):
            f = Ekf(compiled=compiled)
            start = time.process_time()
            for m in measurements:
                f.process_measurement(m)
            best = min(best, time.process_time() - start)
        cost[compiled] = best / len(measurements)
    assert cost[True] < 0.5 * cost[False], cost
