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


@pytest.mark.slow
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


def test_branch_state_is_rate_independent_and_follows_its_closed_form():
    from tsmdob.sim.feedforward import branch_state

    w, s0, delta = 0.05, -1.0, 0.08
    for n in (3, 30, 3000):  # however finely the same rise is sampled
        s = branch_state(np.linspace(1.0, 1.0 + delta, n), w, s0)
        # ds/dr = (1 - s)/w from s0: s = 1 - (1 - s0) exp(-delta / w)
        assert s[-1] == pytest.approx(1.0 - (1.0 - s0) * math.exp(-delta / w), rel=1e-12)
    held = branch_state(np.r_[np.linspace(0, 5, 100), np.full(50, 5.0)], w)
    assert np.all(held[100:] == held[99])  # a hold keeps the branch
    down = branch_state(np.r_[np.linspace(0, 5, 100), np.linspace(5, 4, 100)], w)
    assert down[-1] == pytest.approx(-1.0, abs=1e-6)


def test_inverse_hysteresis_voltage_on_the_pulling_branch():
    from tsmdob.sim.feedforward import HysteresisInverse

    ff = HysteresisInverse(NOM, transition_N=0.01)
    t = np.linspace(0.0, 0.5, 5001)
    a = 10.0
    u = ff.feedforward_voltage(t, a * t)
    # once past a few transition widths: R_n (h/rho_r) r e^lambda / k_t + L_n a (h/rho_r) e^lambda / k_t
    g = math.exp(NOM.friction_exponent) / NOM.link.force_per_tension / NOM.torque_to_tension_N_per_A
    k = 3000
    assert u[k] == pytest.approx((NOM.motor.resistance_ohm * a * t[k] + NOM.motor.inductance_H * a) * g, rel=1e-9)


def test_pi_plus_inverse_hysteresis_when_the_model_is_right():
    # measured on the reproduce scenario, designed on the plant itself: PI 0.053 N rms,
    # PI + capstan FF 0.044 N, PI + inverse hysteresis (w = 0.05 N) 0.030 N; the memory
    # keeps the branch through holds where tanh(r'/r'_s) falls back to the band's middle
    from tsmdob.sim.feedforward import HysteresisInverse

    rms = {}
    for name, ctrl in (("pi", PI.from_params(NOM)), ("capstan", CapstanFeedforward(REAL, PI.from_params(NOM))),
                       ("hysteresis", HysteresisInverse(REAL, PI.from_params(NOM)))):
        res = simulate(REAL, ctrl, paper_demo_reference(), 1.0)
        rms[name] = np.sqrt(np.mean((res.reference - res.force) ** 2))
    assert rms["hysteresis"] < rms["capstan"] < rms["pi"]


@pytest.mark.slow
def test_inverse_hysteresis_in_the_sampled_loop_matches_its_branch_state():
    from tsmdob.sim.feedforward import HysteresisInverse, branch_state

    ff = HysteresisInverse(REAL, PI.from_params(REAL))
    assert ff.kind == "pi_hysteresis_ff"
    r = np.r_[np.linspace(0, 5, 200), np.linspace(5, 3, 100)]
    s_prev, r_prev, got = 0.0, None, []
    for x in r:
        s_prev = ff.branch_step(s_prev, r_prev, x, 1e-5)
        r_prev = x
        got.append(s_prev)
    np.testing.assert_allclose(got, branch_state(r, ff.transition_N), rtol=0, atol=1e-12)
    # at 500 kHz the sampled loop is the continuous one (measured 1.06x the rms error); at
    # 100 kHz Table 4's PI itself hunts at the hold in the sampled loop (0.2 N, measured)
    samp = simulate_sampled(REAL, ff, paper_demo_reference(), 0.3, settings=SampledSettings(sample_time_s=2e-6))
    cont = simulate(REAL, ff, paper_demo_reference(), 0.3)
    e_c = np.sqrt(np.mean((cont.reference - cont.force) ** 2))
    e_s = np.sqrt(np.mean((samp.reference - samp.force) ** 2))
    assert e_s < 1.2 * e_c


def test_a_dob_with_capstan_feedforward_sees_it_as_applied_voltage():
    from tsmdob.sim.controllers import CONTROLLERS

    ctrl = CONTROLLERS["pi_dob_capstan_ff"].factory(REAL)
    with pytest.raises(ValueError, match="sampled-data loop"):
        simulate(REAL, ctrl, paper_demo_reference(), 0.01)
    # the DOB sees the feedforward as part of the voltage it applies: at DC (Q(0) = 1)
    # d_hat = y / P_n(0) - u with u the whole applied voltage; a DOB blind to it would
    # estimate y / P_n(0) - (u - u_ff), u_ff (1.5 V here) more. Means over the last 40 ms
    # (PI+DOB hunts around the hold, so single samples would not do)
    ref = PiecewiseLinear((0.0, 0.05, 0.2), (0.0, 5.0, 5.0))
    res = simulate_sampled(REAL, ctrl, ref, 0.2, settings=SampledSettings(sample_time_s=1e-5))
    late = res.time > 0.16
    inv_pn0 = 1.0 / tsmdob.first_order_plant(REAL).dcgain()
    u_ff = float(ctrl.feedforward_voltage(np.array([0.19, 0.2]), np.array([5.0, 5.0]))[-1])
    want = inv_pn0 * res.force[late].mean() - res.voltage[late].mean()
    assert res.d_hat[late].mean() == pytest.approx(want, abs=0.05 * u_ff)
