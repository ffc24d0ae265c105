"""Capstan feedforward: its voltage against the closed form, open-loop tracking on an
exactly known plant, PI plus feedforward, the sampled-data form, and what it refuses."""

import math

import numpy as np
import pytest

import tsmdob
from tsmdob.sim import PI, PiecewiseLinear, paper_demo_reference, simulate
from tsmdob.sim.feedforward import CapstanFeedforward
from tsmdob.sim.sampled import DiscreteController, SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def test_feedforward_voltage_is_the_inverted_capstan_and_motor():
    # r = a t: T_in = (h/rho_r) a t exp(lambda tanh(a / r'_s)), i = T_in / k_t,
    # u = R i + L a exp(...) (h/rho_r) / k_t, closed form with the nominal values
    ff = CapstanFeedforward(NOM, reversal_rate_N_per_s=2.0)
    a = 10.0
    t = np.linspace(0.0, 0.1, 1001)
    g = math.exp(NOM.friction_exponent * math.tanh(a / 2.0)) / (NOM.link.force_per_tension
                                                                 * NOM.torque_to_tension_N_per_A)
    expected = NOM.motor.resistance_ohm * a * t * g + NOM.motor.inductance_H * a * g
    np.testing.assert_allclose(ff.feedforward_voltage(t, a * t)[1:-1], expected[1:-1], rtol=1e-12)
    # loosening uses exp(-lambda)
    down = ff.feedforward_voltage(t, 5.0 - a * t)
    g_down = g * math.exp(-2 * NOM.friction_exponent * math.tanh(a / 2.0))
    assert down[500] == pytest.approx((NOM.motor.resistance_ohm * (5.0 - a * t[500]) - NOM.motor.inductance_H * a)
                                      * g_down, rel=1e-9)


def test_feedforward_alone_tracks_a_slow_ramp_on_an_exactly_known_plant():
    # designed on the plant itself, the static inversion leaves the discrete chain's
    # capstan ratio against exp(-lambda) (0.1 %) and Dahl's transition: measured 0.12 %
    r = simulate(REAL, CapstanFeedforward(REAL), PiecewiseLinear((0.0, 0.5), (0.0, 5.0)), 0.5)
    tail = r.time > 0.1
    assert np.max(np.abs(r.reference[tail] - r.force[tail])) < 0.01 * 5.0


def test_pi_plus_feedforward_beats_pi_when_the_model_is_right_and_not_when_it_is_wrong():
    # a finding, measured: on the reproduce scenario PI gives 0.053 N rms; PI + the
    # feedforward designed on the plant itself 0.044 N, designed on lee2025-nominal
    # (beta_0 off by the box's mismatch) 0.20 N
    pi = simulate(REAL, PI.from_params(NOM), paper_demo_reference(), 1.0)
    rms = {}
    for design in (REAL, NOM):
        res = simulate(REAL, CapstanFeedforward(design, PI.from_params(NOM)), paper_demo_reference(), 1.0)
        rms[design.name] = np.sqrt(np.mean((res.reference - res.force) ** 2))
    rms_pi = np.sqrt(np.mean((pi.reference - pi.force) ** 2))
    assert rms["lee2025-real"] < rms_pi < rms["lee2025-nominal"]


def test_feedforward_by_name_in_the_sampled_loop_and_not_in_c(tmp_path):
    ctrl = CapstanFeedforward(REAL, PI.from_params(REAL))
    assert ctrl.kind == "pi_capstan_ff"
    cont = simulate(REAL, "pi_capstan_ff", paper_demo_reference(), 0.3, nominal=REAL)
    samp = simulate_sampled(REAL, ctrl, paper_demo_reference(), 0.3, settings=SampledSettings(sample_time_s=1e-5))
    e_c = np.sqrt(np.mean((cont.reference - cont.force) ** 2))
    e_s = np.sqrt(np.mean((samp.reference - samp.force) ** 2))
    assert e_s < 1.5 * e_c  # 100 kHz sampling: close to the continuous loop (measured 1.25x)
    with pytest.raises(ValueError, match="discrete blocks"):
        DiscreteController.build(ctrl, SampledSettings())
