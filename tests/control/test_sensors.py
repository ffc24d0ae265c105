"""The motor-side sensors: the encoder's quantisation and the filtered-difference speed
estimator against closed forms, and the contract's declared measurements."""

import math

import numpy as np
import pytest

from tsmdob.control import Capabilities
from tsmdob.control.sensors import SpeedEstimator, encoder_resolution_rad, quantise_angle


def test_one_count_is_two_pi_over_counts_times_gear_ratio():
    assert encoder_resolution_rad(4096, 70.0) == pytest.approx(2 * math.pi / (4096 * 70))
    assert encoder_resolution_rad(0, 70.0) == 0.0
    with pytest.raises(ValueError, match="encoder_counts_per_rev.*whole"):
        encoder_resolution_rad(4096.0, 70.0)
    with pytest.raises(ValueError, match="encoder_counts_per_rev.*>= 0"):
        encoder_resolution_rad(-1, 70.0)


def test_the_encoder_floors_to_whole_counts():
    d = 0.25
    assert quantise_angle(0.99, d) == 0.75
    assert quantise_angle(1.0, d) == 1.0
    assert quantise_angle(-0.01, d) == -0.25
    assert quantise_angle(0.123, 0.0) == 0.123


def _ramp_closed_form(k, a, c0, c1):
    """w_hat[k] = (1 - a) sum_{j=1..k} a^(k-j) (c0 + c1 j), summed in closed form."""
    k = np.asarray(k, float)
    s0 = (1 - a ** k) / (1 - a)
    s1 = k * s0 - a * (1 - k * a ** (k - 1) + (k - 1) * a ** k) / (1 - a) ** 2
    return (1 - a) * (c0 * s0 + c1 * s1)


@pytest.mark.parametrize("tau_s", [0.0, 2e-4, 1e-3])
def test_the_estimator_on_a_constant_acceleration_matches_its_closed_form(tau_s):
    Ts, alpha, w0 = 1e-4, 300.0, 2.0  # rad/s^2, rad/s
    est = SpeedEstimator(Ts, tau_s)
    k = np.arange(200)
    theta = w0 * k * Ts + 0.5 * alpha * (k * Ts) ** 2
    w_hat = np.array([est.update(x) for x in theta])
    assert w_hat[0] == 0.0
    # the difference of a parabola is exact: w_raw[k] = w0 + alpha T_s (k - 1/2)
    c0, c1 = w0 - 0.5 * alpha * Ts, alpha * Ts
    a = math.exp(-Ts / tau_s) if tau_s else 0.0
    expected = (c0 + c1 * k[1:]) if a == 0.0 else _ramp_closed_form(k[1:], a, c0, c1)
    np.testing.assert_allclose(w_hat[1:], expected, rtol=1e-10, atol=1e-10)
    # settled, it lags the true speed w0 + alpha t by T_s/2 + T_s a/(1 - a)
    lag = Ts / 2 + (Ts * a / (1 - a) if a else 0.0)
    if tau_s <= 2e-4:
        assert w_hat[-1] == pytest.approx(w0 + alpha * (k[-1] * Ts - lag), rel=1e-6)


def test_the_quantised_estimate_resolves_one_count_per_sample():
    Ts, d = 1e-4, encoder_resolution_rad(4096, 70.0)
    est = SpeedEstimator(Ts, 0.0)
    w_true = 0.37 * d / Ts  # a third of a count per sample
    w = [est.update(quantise_angle(w_true * j * Ts, d)) for j in range(1000)]
    assert set(np.round(np.array(w[1:]) / (d / Ts), 9)) <= {0.0, 1.0}
    assert np.mean(w[1:]) == pytest.approx(w_true, rel=0.01)  # on average it is right
    est.reset()
    assert est.update(5.0) == 0.0


def test_the_estimator_refuses_a_negative_time_constant():
    with pytest.raises(ValueError, match="speed_filter_time_constant_s"):
        SpeedEstimator(1e-4, -1e-3)


def test_capabilities_declare_known_measurements_only():
    assert Capabilities().measurements == ("force_N",) and Capabilities().force_only
    c = Capabilities(measurements=("force_N", "motor_speed_rad_per_s"))
    assert not c.force_only
    with pytest.raises(ValueError, match="unknown measurement 'speed'"):
        Capabilities(measurements=("force_N", "speed"))
    with pytest.raises(ValueError, match="repeat"):
        Capabilities(measurements=("force_N", "force_N"))
    with pytest.raises(ValueError, match="non-empty"):
        Capabilities(measurements=())
