"""The first-order fit (8)/(17): exact on a first-order truth, close to the closed form on
the segment plant, honest intervals, and a refusal when the log cannot tell."""

import math

import numpy as np
import pytest
from scipy import signal
from synthetic_logs import NOISE, noisy

from tsmdob.control import stretch_inductance_H
from tsmdob.identify import (
    IdentificationError,
    RigLog,
    first_order_response,
    fit_first_order,
    fit_static_gain,
    identify,
    plan_excitation,
)

# an exactly first-order truth (not a preset): K = 2.3 N/V, tau = 0.8 ms, offset 0.05 N
K_TRUE, TAU_TRUE, OFFSET_TRUE, R_TRUE = 2.3, 8e-4, 0.05, 2.9


def _scipy_zoh(t, u, K, tau):
    """The truth's response by scipy alone: cont2discrete (ZOH) and dlsim from rest at u[0]."""
    dt = t[1] - t[0]
    ss = tuple(np.array([[x]]) for x in (-1.0 / tau, K / tau, 1.0, 0.0))
    A, B, C, D, _ = signal.cont2discrete(ss, dt, method="zoh")
    _, y, _ = signal.dlsim((A, B, C, D, dt), u - u[0])
    return y[:, 0] + K * u[0]


@pytest.fixture(scope="module")
def prbs_truth(truth):
    plan = plan_excitation("prbs", truth, duration_s=0.04, bit_s=1e-3, seed=5)
    t, u = plan.time, plan["voltage_V"]
    return t, u, _scipy_zoh(t, u, K_TRUE, TAU_TRUE) + OFFSET_TRUE


def test_zoh_response_matches_scipy():
    t = np.arange(400) * 5e-5
    u = np.sin(2 * np.pi * 60 * t) + 0.3 * (t > 0.005)
    np.testing.assert_allclose(first_order_response(t, u, 1.7, 3e-4), _scipy_zoh(t, u, 1.7, 3e-4), rtol=1e-10,
                               atol=1e-12)
    # non-uniform sampling takes the per-step path; on a uniform grid given as such it must agree
    t2 = t.copy()
    t2[1:] += 1e-15 * np.arange(1, t.size) ** 2
    np.testing.assert_allclose(first_order_response(t2, u, 1.7, 3e-4), _scipy_zoh(t, u, 1.7, 3e-4), rtol=1e-6,
                               atol=1e-8)


def test_intervals_cover_the_truth_in_90_percent_of_seeded_trials(prbs_truth):
    t, u, y = prbs_truth
    trials, hits_k, hits_tau = 50, 0, 0
    for seed in range(trials):
        log = RigLog({"time_s": t, "voltage_V": u,
                      "force_N": y + np.random.default_rng(seed).normal(0.0, 0.05, t.size)})
        fit = fit_first_order(log, R_TRUE)
        hits_k += fit.gain.covers(K_TRUE)
        hits_tau += fit.time_constant_s.covers(TAU_TRUE)
        # beta_0 = K R_a and alpha_1 = tau R_a with alpha_0 fixed to R_a (17)
        assert fit.beta0.value == pytest.approx(fit.gain.value * R_TRUE, rel=1e-12)
        assert fit.alpha0.value == R_TRUE
    assert hits_k >= 0.9 * trials and hits_tau >= 0.9 * trials, (hits_k, hits_tau)


def test_noise_free_first_order_truth_is_recovered_exactly(prbs_truth):
    t, u, y = prbs_truth
    fit = fit_first_order(RigLog({"time_s": t, "voltage_V": u, "force_N": y}), R_TRUE)
    assert fit.gain.value == pytest.approx(K_TRUE, rel=1e-6)
    assert fit.time_constant_s.value == pytest.approx(TAU_TRUE, rel=1e-6)
    assert fit.offset.value == pytest.approx(OFFSET_TRUE, abs=1e-6)


def test_segment_plant_staircase_matches_the_closed_form(truth, staircase_run):
    """The reduced stall plant on a rising staircase (pulling only). References, from the
    truth's parameters: beta_0 of (17); the time constant of the compliance-aware model,
    (L_a + L_s) / R_a, L_s the stretch's back-EMF inductance (tsmdob.control)."""
    log = RigLog(noisy(staircase_run, ["voltage_V", "current_A", "force_N"], NOISE, seed=1))
    res = identify(log, truth)
    fit = res.logs[0].force
    assert fit.beta0.value == pytest.approx(truth.beta0, rel=0.02)
    tau_ref = (truth.motor.inductance_H + stretch_inductance_H(truth)) / truth.motor.resistance_ohm
    assert fit.time_constant_s.value == pytest.approx(tau_ref, rel=0.05)
    # the stretch's back-EMF makes it ten times the data sheet's L_a / R_a
    assert fit.time_constant_s.value > 5 * truth.motor.inductance_H / truth.motor.resistance_ohm
    # voltage -> current: at stall the DC gain is 1/R_a; current -> force: beta_0 itself (7)
    assert res.values()["resistance_from_current_ohm"] == pytest.approx(truth.motor.resistance_ohm, rel=0.02)
    assert res.values()["beta0_from_current"] == pytest.approx(truth.beta0, rel=0.02)


def test_a_constant_input_is_refused(truth):
    t = np.arange(200) * 5e-5
    log = RigLog({"time_s": t, "voltage_V": np.full(t.size, 2.0), "force_N": np.full(t.size, 4.0)}, source="flat.csv")
    with pytest.raises(IdentificationError, match="flat.csv: column 'voltage_V' is constant"):
        fit_first_order(log, 2.9)
    with pytest.raises(IdentificationError, match="flat.csv: column 'current_A' is constant"):
        fit_static_gain(RigLog({"time_s": t, "current_A": np.ones(t.size), "force_N": np.ones(t.size)},
                               source="flat.csv"))


def test_a_log_too_short_for_the_time_constant_is_refused():
    """One step, logged for a twentieth of the time constant and noisy: the log cannot
    tell the gain from the time constant (the response is still a ramp K t / tau)."""
    t = np.arange(30) * 1e-6
    u = np.where(t > 0, 1.0, 0.0)
    y = first_order_response(t, u, K_TRUE, 6e-4) + np.random.default_rng(0).normal(0.0, 0.02, t.size)
    with pytest.raises(IdentificationError, match="does not determine"):
        fit_first_order(RigLog({"time_s": t, "voltage_V": u, "force_N": y}, source="short.csv"), R_TRUE)


def test_reversals_bias_the_first_order_fit(truth):
    """What the model does: a chirp reverses the tendon, and a first-order fit averages
    the pulling and loosening branches: its fit is poor (rms well above the noise)."""
    from tsmdob.sim import Chirp, OpenLoop, simulate

    run = simulate(truth, OpenLoop(), Chirp(2.0, 20.0, 1000.0, 0.03, offset=3.0), 0.03, coupling="stall_reduced",
                   step_s=2e-6, output_dt_s=5e-5)
    fit = fit_first_order(RigLog(noisy(run, ["voltage_V", "force_N"], NOISE, seed=2)), truth.motor.resistance_ohm)
    assert fit.rms_residual > 10 * NOISE["force_N"]
    assert not math.isclose(fit.beta0.value, truth.beta0, rel_tol=0.02)
