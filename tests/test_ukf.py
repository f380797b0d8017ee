"""robot_localization's UKF: the node-interface scenarios of tests/test_ekf.py on the UKF
(test_ukf.cpp, and the UKF runs of test_se_node_interfaces), and the sigma-point weights."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.estimation.robot_localization import UkfFilterNode
from core.estimation.robot_localization.ukf import Ukf
from core.parameters import ParameterError
from core.tf import Buffer
from core.topics import TopicBus
from test_ekf import (SCENARIOS, Harness, check_measurements, config, odom_twist,
                      scenario_imu_rates, scenario_odom_twist)


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: s.__name__[9:])
def test_scenario(scenario):
    scenario(UkfFilterNode)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_odom_twist_integration(axis):
    scenario_odom_twist(UkfFilterNode, axis)


@pytest.mark.parametrize("axis", [0, 2])
def test_imu_rates(axis):
    scenario_imu_rates(UkfFilterNode, axis)


def test_ukf_measurements():
    """test_ukf.cpp Measurements, as for the EKF."""
    check_measurements(Ukf)


def test_sigma_point_weights_follow_alpha_kappa_beta():
    """λ = α²(n + κ) − n; W₀ᵐ = λ/(n + λ), W₀ᶜ = W₀ᵐ + 1 − α² + β, Wᵢ = 1/(2(n + λ))."""
    for alpha, kappa, beta in ((0.001, 0.0, 2.0), (0.5, 1.0, 0.0)):
        f = Ukf(alpha, kappa, beta)
        n = 15
        lam = alpha * alpha * (n + kappa) - n
        wm, wc = f.weights
        assert len(wm) == 2 * n + 1
        assert wm[0] == pytest.approx(lam / (n + lam))
        assert wc[0] == pytest.approx(lam / (n + lam) + 1 - alpha * alpha + beta)
        assert np.allclose(wm[1:], 1 / (2 * (n + lam))) and wm.sum() == pytest.approx(1.0)


def test_prediction_moves_every_sigma_point_with_the_mean_transfer_matrix():
    """Quirk (ukf.cpp): χᵢ ← F(x̂)·χᵢ, so the UKF predicts x = F x̂ and P = F P Fᵀ + Δ·Q
    exactly, without the yaw–position terms of the EKF's Jacobian."""
    from core.estimation.robot_localization.ekf import Ekf
    from core.estimation.robot_localization.motion_model import transfer_function

    x = np.zeros(15)
    x[5], x[6], x[11] = 0.4, 1.0, 0.5
    p = np.diag(np.linspace(0.01, 0.05, 15))
    dt = 1 / 30
    f = Ukf()
    f.state, f.covariance = x.copy(), p.copy()
    f.predict(0.0, dt)
    big_f = transfer_function(x, dt)
    np.testing.assert_allclose(f.state, big_f @ x, atol=1e-9)
    np.testing.assert_allclose(f.covariance, big_f @ p @ big_f.T + dt * f.process_noise, atol=1e-7)
    ekf = Ekf()
    ekf.state, ekf.covariance = x.copy(), p.copy()
    ekf.predict(0.0, dt)
    assert abs(ekf.covariance[1, 5] - f.covariance[1, 5]) > 1e-4  # the EKF couples y and yaw


def test_correct_reuses_the_predicted_sigma_points():
    """Quirk: right after a prediction the correction uses the projected sigma points, whose
    spread lacks the Δ·Q just added; a second correction draws fresh ones from (x, P)."""
    f = Ukf(alpha=0.5)
    f.process_noise = np.eye(15)
    f.state, f.covariance = np.zeros(15), np.eye(15) * 0.01
    f.predict(0.0, 1.0)
    # F P Fᵀ: P_xx = 0.01 + 0.01 (vx·Δ) + 0.0025 (ax·Δ²/2); P itself adds Q: 1.0225
    assert f.covariance[0, 0] == pytest.approx(1.0225)
    from test_ekf import measurement
    f.correct(measurement(0, np.full(15, 1.0), 0.01, config("x")))
    assert f.state[0] == pytest.approx(0.0225 / (0.0225 + 0.01), rel=1e-6)  # the stale spread
    f.correct(measurement(0, np.full(15, 1.0), 0.01, config("y")))
    assert f.state[1] == pytest.approx(1.0225 / (1.0225 + 0.01), rel=1e-6)  # fresh points


def test_yaw_is_averaged_on_the_circle_across_pi():
    f = Ukf(alpha=0.5)
    x = np.zeros(15)
    x[5], x[11] = math.pi - 0.01, 0.3
    f.state, f.covariance = x, np.eye(15) * 0.01
    f.predict(0.0, 0.1)
    assert f.state[5] == pytest.approx(math.pi - 0.01 + 0.03 - 2 * math.pi, abs=1e-3)


def test_alpha_kappa_beta_parameters():
    h = Harness(UkfFilterNode, alpha=0.3, kappa=1.0, beta=2.0, odom0="/odom",
                odom0_config=config("vx"))
    assert h.node.filter.weights[0][0] == pytest.approx((0.09 * 16 - 15) / (0.09 * 16))
    result = h.node.parameters.set_parameters_atomically({"alpha": 0.5})
    assert result.successful and h.node.filter.weights[0][0] == pytest.approx((0.25 * 16 - 15) / 4)
    refused = h.node.parameters.set_parameters_atomically({"alpha": 0.0})
    assert not refused.successful and "doesn't comply with floating point range" in refused.reason
    assert h.node.parameters.get_parameter("alpha") == 0.5
    with pytest.raises(ParameterError, match="'kappa'.*range"):
        UkfFilterNode(TopicBus(), Buffer(), {"kappa": -20.0}, now_ns=lambda: 0)
    h.feed("/odom", lambda i, t: odom_twist(t, (1.0, 0, 0)), 20, 20)
    assert h.state[0] == pytest.approx(0.95, abs=0.1)


def test_reference_yaml_runs_with_every_input():
    from test_ekf import scenario_reference_yaml_runs_with_every_input

    scenario_reference_yaml_runs_with_every_input(UkfFilterNode, "ukf")
