"""The pull-pull drive: two pretensioned tendons on one motor pulley, against symmetry,
the discrete capstan ratios of pulling and loosening, the pair's dead band built from
(A6) and (A9), a tight solve_ivp run, and its TOML and CLI path."""

import dataclasses

import numpy as np
import pytest

import tsmdob
from tsmdob.params import Drive
from tsmdob.plant import plant_model
from tsmdob.sim import PI, OpenLoop, PiecewiseLinear, Step, simulate
from tsmdob.sim.ivp import simulate_ivp

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
T0 = 3.0


def _pair(sigma=None, **tendon):
    p = REAL.replace(drive=Drive("pull_pull"), tendon=dataclasses.replace(REAL.tendon, pretension_N=T0, **tendon))
    if sigma is not None:
        p = p.replace(friction=dataclasses.replace(p.friction, dahl_stiffness_per_m=sigma))
    return p


def _ratio(p):
    """r = (1 - a)/(1 + a), a = mu phi / 2: the exact static ratio T_i / T_(i-1) of a
    segment sliding toward the motor (its inverse when loosening; test_physics)."""
    a = p.friction.coulomb_coefficient * p.segment_wrap_rad[0] / 2
    return (1 - a) / (1 + a)


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["stall", "dynamic"])
def test_at_rest_both_tendons_hold_the_pretension(coupling):
    p = _pair()
    assert plant_model(p, coupling).name == f"pull_pull_{coupling}"
    r = simulate(p, OpenLoop(), 0.0, 0.01, coupling=coupling)
    np.testing.assert_allclose(r.tension, T0, rtol=1e-12)
    np.testing.assert_allclose(r.tension_in, T0, rtol=1e-12)
    np.testing.assert_allclose(r.tension_in_b, T0, rtol=1e-12)
    assert np.all(np.abs(r.force) < 1e-9) and np.all(r.current == 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["stall", "dynamic"])
def test_slow_pulling_either_way_is_symmetric_and_follows_the_capstan(coupling):
    p = _pair()
    f = p.tendon.segments
    runs = {V: simulate(p, OpenLoop(), PiecewiseLinear((0.0, 0.2), (0.0, V)), 0.2, coupling=coupling,
                        output_dt_s=1e-3) for V in (0.5, -0.5)}
    up, down = runs[0.5], runs[-0.5]
    # mirror symmetry of identical tendons: F_ext(+V) = -F_ext(-V), a and b swap
    np.testing.assert_allclose(up.force, -down.force, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(up.tension_in, down.tension_in_b, rtol=1e-6)
    # the loaded tendon a slides toward the motor: T_out / T_in = r^f; the unloaded b
    # slides away from it: T_out / T_in = r^-f (each within 0.5 %: Dahl's pre-sliding)
    r = _ratio(p)
    assert up.tension[-1, f - 1] / up.tension_in[-1] == pytest.approx(r**f, rel=5e-3)
    assert up.tension[-1, -1] / up.tension_in_b[-1] == pytest.approx(r**-f, rel=5e-3)
    assert up.force[-1] == pytest.approx(p.link.force_per_tension * (up.tension[-1, f - 1] - up.tension[-1, -1]))


@pytest.mark.slow
def test_the_unloaded_tendon_goes_slack_when_it_cannot_push():
    volts = PiecewiseLinear((0.0, 0.1), (0.0, 2.0))
    slack = simulate(_pair(slack=True), OpenLoop(), volts, 0.1, record_states=True)
    assert slack.tension_in_b.min() == 0.0 and slack.meta["min_tension_N"] >= 0.0
    f = REAL.tendon.segments
    assert max(slack.meta["slack_time_s"][f:]) > 0.0  # tendon b's segments went slack
    linear = simulate(_pair(), OpenLoop(), volts, 0.1)
    assert linear.tension_in_b.min() < 0.0  # the paper's springs push instead


@pytest.mark.slow
def test_the_dead_band_of_the_pair_matches_the_closed_form():
    # From the pretensioned rest, turning the pulley by rho theta winds a on and lets b
    # off. In the play limit (sigma = 2e9 /m, as in test_tendon's backlash test) each
    # tendon's tension profile follows (A6) segment by segment from its proximal end and
    # equals T_0 beyond the sliding front (A9); F_ext stays 0 until a front reaches a
    # distal end: tendon a's when T_in,a = T_0 r^-f, tendon b's when T_in,b = T_0 r^f.
    # rho theta is the stretch change of the pulley spring plus that of the f segments:
    #   a: rho theta_a = (T_in,a - T_0)/k + sum_i (T_in,a r^i - T_0)/k,
    #   b: rho theta_b = (T_0 - T_in,b)/k - sum_i (T_in,b r^-i - T_0)/k.
    p = _pair(sigma=2e9)
    f, k = p.tendon.segments, p.tendon.segment_stiffness_N_per_m
    r = _ratio(p)
    i = np.arange(1, f + 1)
    Ta, Tb = T0 * r**-f, T0 * r**f
    theta_a = ((Ta - T0) + np.sum(Ta * r**i - T0)) / k
    theta_b = ((T0 - Tb) - np.sum(Tb * r**-i - T0)) / k
    band = min(theta_a, theta_b)
    res = simulate(p, OpenLoop(), PiecewiseLinear((0.0, 0.4), (0.0, 0.3)), 0.4, output_dt_s=1e-4)
    j = np.argmax(np.abs(res.force) > 1e-3 * p.link.force_per_tension * T0)
    assert j > 0
    # tolerance: the 0.1 % detection threshold and the 1e-4 s sampling of a slow ramp
    assert res.proximal_displacement[j] == pytest.approx(band, rel=0.02)
    assert np.all(np.abs(res.force[:j]) <= 1e-3 * p.link.force_per_tension * T0)


@pytest.mark.slow
def test_pull_pull_agrees_with_solve_ivp():
    # the dynamic coupling (the stall reading's massless pulley has no ODE form)
    p = _pair()
    ctrl = PI.from_params(NOM)
    a = simulate_ivp(p, ctrl, Step(1.0), 0.002, coupling="dynamic", method="Radau", rtol=1e-7, atol=1e-9,
                     output_dt_s=1e-5)
    b = simulate(p, ctrl, Step(1.0), 0.002, coupling="dynamic", output_dt_s=1e-5)
    n = min(len(a.time), len(b.time))
    peak = np.max(np.abs(a.force))
    assert peak > 0.1
    assert np.max(np.abs(a.force[:n] - b.force[:n])) < 0.01 * peak
    np.testing.assert_allclose(b.tension_in_b[:n], a.tension_in_b[:n], atol=0.01 * np.max(np.abs(a.tension_in)))


def test_pull_pull_from_a_scenario_file_and_its_errors(tmp_path, capsys):
    from tsmdob.cli import main
    from tsmdob.params import ConfigError, dumps_toml, load_config, params_to_dict
    from tsmdob.scenario import paper_scenario, scenario_to_dict

    d = scenario_to_dict(paper_scenario())
    d["simulation"].update(duration_s=0.005, controller="pi")
    d["reference"] = {"kind": "step", "amplitude": 1.0}
    d["tendon"].update(pretension_N=T0, slack=True)
    d["drive"] = {"kind": "pull_pull"}
    d["tendon_b"] = {**d["tendon"], "pretension_N": 2.0}
    path = tmp_path / "pp.toml"
    path.write_text(dumps_toml(d))
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    assert (out / "pi.csv").exists()
    # a parameter file round-trips, with tendon b's own table
    p = _pair().replace(tendon_b=dataclasses.replace(REAL.tendon, pretension_N=2.0))
    f = tmp_path / "p.toml"
    f.write_text(dumps_toml(params_to_dict(p)))
    assert load_config(f) == p
    # tendon b's pretension differs: the motor holds the difference at rest
    assert plant_model(p).holding_current() == pytest.approx(
        p.link.motor_pulley_radius_m * (T0 - 2.0)
        / (p.motor.efficiency * p.motor.gear_ratio * p.motor.torque_constant_Nm_per_A))
    bad = params_to_dict(REAL)
    bad["tendon_b"] = params_to_dict(REAL)["tendon"]
    f.write_text(dumps_toml(bad))
    with pytest.raises(ConfigError, match=r"\[tendon_b\] needs drive.kind = 'pull_pull'"):
        load_config(f)
    bad = params_to_dict(_pair())
    bad["friction_b"] = {**bad["friction"], "model": "coulomb", "dahl_stiffness_per_m": 1.0}
    f.write_text(dumps_toml(bad))
    with pytest.raises(ConfigError, match=r"friction_b.model must equal friction.model"):
        load_config(f)
