"""The proximal tension loop (proximal_pi): its gains against python-control, its hold
against the capstan's closed form, the proximal load cell's bias, and its errors."""

import dataclasses
import math

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import ProximalTensionPI, SampledSettings
from tsmdob.sim import simulate
from tsmdob.sim.references import Ramp
from tsmdob.sim.result import SimulationError
from tsmdob.sim.sampled import simulate_sampled

REAL, NOM = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")


@pytest.mark.parametrize("bandwidth_Hz", [10.0, 200.0])
def test_the_gains_give_the_inner_loop_its_crossover(bandwidth_Hz):
    kp, ki = ProximalTensionPI.bandwidth_gains(NOM, bandwidth_Hz)
    m = NOM.motor
    # the stall reading's inner plant, voltage to T_in: k_t / (L s + R)
    P = control.tf([NOM.torque_to_tension_N_per_A], [m.inductance_H, m.resistance_ohm])
    L = control.tf([kp, ki], [1.0, 0.0]) * P
    _, _, _, wc = control.margin(L)[:4]
    assert wc == pytest.approx(2 * math.pi * bandwidth_Hz, rel=1e-6)


def _hold(settings=None, coupling="stall", bandwidth_Hz=200.0, step_s=1e-5):
    c = ProximalTensionPI.by_bandwidth(NOM, bandwidth_Hz)
    res = simulate_sampled(REAL, c, Ramp(5.0, 0.05), 0.3, settings=settings or SampledSettings(), coupling=coupling,
                           step_s=step_s, nominal=NOM)
    late = res.channels["time"] > 0.2
    return {k: res.channels[k][late] for k in ("force", "tension_in", "proximal_measurement", "reference")}


def test_the_hold_has_the_capstan_models_tension_and_its_error():
    h = _hold()
    # T_ref on the pulling branch after the ramp: (h / rho_r) r exp(lambda_n), (A16) with the nominal lambda
    t_ref = 5.0 / NOM.link.force_per_tension * math.exp(NOM.friction_exponent)
    np.testing.assert_allclose(h["tension_in"], t_ref, rtol=1e-3)
    # an ideal cell, read at the sample instants
    np.testing.assert_allclose(h["proximal_measurement"], h["tension_in"], rtol=1e-5)
    # the distal force is never measured: its error is the capstan model's (lambda_n = 0.36 > lambda = 0.236:
    # the model asks for too much tension). At rest the chain's friction lies inside its Coulomb cone, so
    # the force lies between the pulling and the loosening branches of (A16) for this T_in
    f_of = t_ref * REAL.link.force_per_tension
    lo, hi = f_of * math.exp(-REAL.friction_exponent), f_of * math.exp(REAL.friction_exponent)
    assert np.all(h["force"] > h["reference"])
    assert np.all((lo * (1 - 1e-3) <= h["force"]) & (h["force"] <= hi * (1 + 1e-3)))


def test_the_loop_holds_the_measured_tension_so_a_bias_moves_the_true_one():
    base = _hold()
    biased = _hold(SampledSettings(proximal_bias_N=0.5))
    np.testing.assert_allclose(biased["tension_in"], base["tension_in"] - 0.5, atol=5e-3)
    noisy = _hold(SampledSettings(proximal_noise_std_N=0.1, noise_seed=3))
    assert np.std(noisy["proximal_measurement"] - noisy["tension_in"]) == pytest.approx(0.1, rel=0.2)
    # the force sensor's noise stream is not the proximal cell's
    assert np.std(_hold(SampledSettings(noise_std_N=0.1))["proximal_measurement"]
                  - base["proximal_measurement"]) < 1e-3


def test_the_dynamic_coupling_needs_a_slow_tension_loop():
    # the motor's inertia on the tendon spring: at 200 Hz the loop diverges, at 10 Hz it holds (README)
    with pytest.raises(SimulationError):
        _hold(coupling="dynamic", step_s=2e-6)
    h = _hold(coupling="dynamic", bandwidth_Hz=10.0, step_s=2e-6)
    assert np.all(np.isfinite(h["force"]))


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="proximal_noise_std_N.*-1"):
        SampledSettings(proximal_noise_std_N=-1.0)
    with pytest.raises(ValueError, match="proximal_tension_proportional_gain_V_per_N"):
        ProximalTensionPI(-1.0, 1.0, ProximalTensionPI.by_bandwidth(NOM).model)
    with pytest.raises(ValueError, match="sampled-data loop"):
        simulate(REAL, ProximalTensionPI.by_bandwidth(NOM), 5.0, 0.01)


def test_the_scenario_gains_reach_the_controller_and_round_trip(tmp_path):
    from tsmdob.params import dumps_toml
    from tsmdob.scenario import load_scenario, paper_scenario, scenario_to_dict

    s = paper_scenario().replace_controller(("proximal_pi",))
    ctl = dataclasses.replace(s.params.controller, proximal_tension_proportional_gain_V_per_N=0.02,
                              proximal_tension_integral_gain_V_per_Ns=300.0)
    s = dataclasses.replace(s, params=s.params.replace(controller=ctl), sampling=SampledSettings(proximal_bias_N=0.1))
    (tmp_path / "p.toml").write_text(dumps_toml(scenario_to_dict(s)))
    back = load_scenario(tmp_path / "p.toml")
    c = back.controllers()["proximal_pi"]
    assert (c.kp_V_per_N, c.ki_V_per_Ns) == (0.02, 300.0) and back.sampling.proximal_bias_N == 0.1
