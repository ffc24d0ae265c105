"""Disturbance inputs (d and v of Figure 2), starting from a given state, the
limit-cycle metric, and the linear models they are checked against."""

import dataclasses

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import compliance_aware_plant, stretch_inductance_H
from tsmdob.plant import plant_model
from tsmdob.scenario import load_scenario, scenario_from_dict, scenario_to_dict
from tsmdob.sim import PI, PIDOB, Disturbance, Sine, Step, as_state_space, simulate
from tsmdob.sim.ivp import simulate_ivp
from tsmdob.sim.metrics import limit_cycle
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
FRICTIONLESS = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["stall", "dynamic"])
def test_linear_frictionless_plant_is_the_numpy_reference(coupling):
    # the StateSpace against solve_ivp (tight) on the numpy right-hand side, open-loop step;
    # without friction the chain is not stiff over 1 ms, and the explicit DOP853 at rtol 1e-9
    # meets the linear model to about 1e-9 in a twentieth of Radau's time (measured)
    P = plant_model(FRICTIONLESS, coupling).linear_frictionless()
    iv = simulate_ivp(FRICTIONLESS, "open_loop", Step(1.0), 0.001, coupling=coupling, output_dt_s=1e-5,
                      method="DOP853", rtol=1e-9, atol=1e-13)
    y = control.forced_response(P, T=iv.time, U=np.ones_like(iv.time)).outputs
    assert np.max(np.abs(iv.force - y)) < 1e-8 * np.max(np.abs(y))


@pytest.mark.parametrize("controller", [PI.from_params(NOM), PIDOB.from_params(NOM)])
def test_step_in_d_matches_the_linear_closed_loop(controller):
    # y = T_d d with T_d from python-control: the frictionless segment plant (a StateSpace)
    # in positive feedback with the controller's u/y block; the engine at 0.1 us (at the
    # default 1 us the lightly damped chain modes give ~5 % pointwise, 1 % rms)
    d = 0.5
    res = simulate(FRICTIONLESS, controller, 0.0, 0.006, step_s=1e-7, output_dt_s=1e-5,
                   disturbance=Disturbance(input_V=Step(d)))
    P = plant_model(FRICTIONLESS).linear_frictionless()
    T_d = control.feedback(P, as_state_space(controller).ss()[0, 1], sign=1)
    y = control.forced_response(T_d, T=res.time, U=d * np.ones_like(res.time)).outputs
    assert np.max(np.abs(res.force - y)) < 0.02 * np.max(np.abs(y))
    np.testing.assert_allclose(res.input_disturbance, d)
    assert res.meta["disturbance"]["input_V"] == {"kind": "step", "amplitude": d, "time_s": 0.0, "initial": 0.0}


def test_the_stretch_adds_its_inductance_to_the_time_constant():
    # open-loop voltage step on the frictionless plant: F_ext rises with (L_a + L_s)/R_a,
    # not L_a/R_a; L_s = (K_e n_g/rho_l)(eta n_g K_t/rho_l) l/(E A) at lambda = 0
    m, t, ln = FRICTIONLESS.motor, FRICTIONLESS.tendon, FRICTIONLESS.link
    L_s = (m.back_emf_constant_Vs_per_rad * m.gear_ratio / ln.motor_pulley_radius_m
           * m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A / ln.motor_pulley_radius_m
           * t.length_m / (t.youngs_modulus_Pa * t.area_m2))
    assert stretch_inductance_H(FRICTIONLESS) == pytest.approx(L_s, rel=1e-12)
    res = simulate(FRICTIONLESS, "open_loop", Step(1.0), 0.006, output_dt_s=1e-6)
    final = FRICTIONLESS.dc_gain_N_per_V
    tau = res.time[np.argmax(res.force >= (1 - np.exp(-1)) * final)]
    assert tau == pytest.approx((m.inductance_H + L_s) / m.resistance_ohm, rel=0.01)
    P = compliance_aware_plant(FRICTIONLESS)
    assert control.dcgain(P) == pytest.approx(final, rel=1e-12)


def test_a_measurement_offset_moves_the_force_by_minus_the_offset():
    # with integral action the controller drives the *measured* force to r: F_ext -> r - v
    res = simulate(FRICTIONLESS, PI.from_params(NOM), 3.0, 0.05, disturbance=Disturbance(measurement_N=0.5))
    assert res.force[-1] == pytest.approx(2.5, abs=1e-3)
    np.testing.assert_allclose(res.measurement, res.force + 0.5)


def test_noise_is_seeded_and_reaches_the_controller():
    dist = Disturbance(noise_std_N=0.05, noise_seed=7)
    a = simulate(REAL, PI.from_params(NOM), 2.0, 0.003, disturbance=dist)
    b = simulate(REAL, PI.from_params(NOM), 2.0, 0.003, disturbance=dist)
    c = simulate(REAL, PI.from_params(NOM), 2.0, 0.003)
    np.testing.assert_array_equal(a.force, b.force)
    assert np.max(np.abs(a.voltage - c.voltage)) > 1e-3
    assert np.std(a.measurement - a.force) == pytest.approx(0.05, rel=0.2)


def test_a_run_continues_from_another_runs_final_state():
    ctrl = PIDOB.from_params(NOM)
    first = simulate(REAL, ctrl, Step(3.0), 0.01)
    rest = simulate(REAL, ctrl, Step(3.0), 0.005, initial_state=first)
    whole = simulate(REAL, ctrl, Step(3.0), 0.015)
    # the same trajectory up to Newton's tolerance (the predictor restarts)
    np.testing.assert_allclose(rest.force, whole.force[-rest.force.size:], atol=1e-6)
    assert rest.force[0] == first.force[-1]
    with pytest.raises(ValueError, match="initial_state must have 66 entries"):
        simulate(REAL, ctrl, 1.0, 0.001, initial_state=np.zeros(5))


def test_disturbances_in_the_sampled_loop():
    d = Disturbance(input_V=Step(0.3), measurement_N=Step(0.2))
    res = simulate_sampled(FRICTIONLESS, PI.from_params(NOM), 2.0, 0.04, disturbance=d,
                           settings=SampledSettings(sample_time_s=1e-4))
    assert res.force[-1] == pytest.approx(1.8, abs=5e-3)
    with pytest.raises(ValueError, match="sampling.noise_std_N"):
        simulate_sampled(REAL, "pi", 1.0, 0.001, disturbance=Disturbance(noise_std_N=0.1), nominal=NOM)


def test_disturbance_tables_round_trip_and_bad_keys_are_named(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\ncontroller = "pi_dob"\nnominal = "lee2025-nominal"\n'
                    'duration_s = 0.004\n[reference]\nkind = "step"\namplitude = 2.0\n'
                    '[disturbance]\nnoise_std_N = 0.01\n[disturbance.input_V]\nkind = "step"\namplitude = 0.2\n'
                    'time_s = 0.002\n')
    s = load_scenario(path)
    assert s.disturbance == Disturbance(input_V=Step(0.2, 0.002), noise_std_N=0.01)
    assert scenario_from_dict(scenario_to_dict(s)) == s
    path.write_text(path.read_text().replace("noise_std_N", "noise_N"))
    with pytest.raises(ValueError, match="unknown key disturbance.noise_N"):
        load_scenario(path)


def test_limit_cycle_metric_on_closed_forms():
    t = np.arange(0, 1.0, 1e-5)
    e = 0.7 * np.sin(2 * np.pi * 263.0 * t) + 2.0  # a cycle on an offset
    amp, freq = limit_cycle(t, e, 0.2)
    assert amp == pytest.approx(0.7, rel=1e-3) and freq == pytest.approx(263.0, rel=1e-4)  # sub-bin (5 Hz bins)
    square = np.sign(np.sin(2 * np.pi * 40.0 * t))
    amp, freq = limit_cycle(t, square, 0.5)
    assert amp == pytest.approx(1.0, rel=1e-3) and freq == pytest.approx(40.0, rel=1e-4)
    amps, _ = limit_cycle(t, np.stack([e, 2 * e]), 0.2)
    np.testing.assert_allclose(amps, [0.7, 1.4], rtol=1e-3)
    assert limit_cycle(t, Sine(amplitude=0.0, frequency_Hz=1.0)(t), 0.2)[0] == 0.0
    with pytest.raises(ValueError, match="tail_fraction must be in"):
        limit_cycle(t, e, 0.0)
