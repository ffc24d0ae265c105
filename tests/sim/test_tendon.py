"""The tendons users build: other friction laws against tight solve_ivp runs,
tension-only (slack) springs under a release of the force, and a real pretension
against Appendix A's closed forms (A14), (A15)."""

import dataclasses
import math

import numpy as np
import pytest

import tsmdob
from tsmdob.kernels.chain import segment_forces
from tsmdob.plant import plant_model
from tsmdob.sim import CONTROLLERS, PI, PIDOB, OpenLoop, PiecewiseLinear, SimulationError, Step, simulate
from tsmdob.sim.ivp import simulate_ivp

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")

LUGRE = dataclasses.replace(REAL.friction, model="lugre", static_coefficient=0.25, stribeck_velocity_m_per_s=2e-3,
                            microdamping_s_per_m=1e-2, viscous_coefficient_s_per_m=0.5)
COULOMB = dataclasses.replace(REAL.friction, model="coulomb", viscous_coefficient_s_per_m=0.5,
                              regularization_velocity_m_per_s=1e-3)


def _with(p=REAL, *, friction=None, **tendon):
    return p.replace(friction=friction or p.friction, tendon=dataclasses.replace(p.tendon, **tendon))


# ---- the kernel's forces against the numpy reference -------------------------------
@pytest.mark.parametrize("friction,slack,T0", [(LUGRE, False, 0.0), (COULOMB, True, 0.0), (REAL.friction, True, 3.0),
                                               (LUGRE, True, 2.0)])
def test_segment_forces_match_the_numpy_reference(friction, slack, T0):
    model = plant_model(_with(friction=friction, slack=slack, pretension_N=T0), "stall")
    plant = model.kernel_plant()
    rng = np.random.default_rng(3)
    f = model.f
    for _ in range(5):
        q = 3e-7 * rng.standard_normal(f)  # tensions of +-10 N: some springs compressed
        v = 5e-3 * rng.standard_normal(f)
        z = 0.15 * rng.uniform(-1, 1, f)
        T_in = float(rng.uniform(-2, 8))
        G, T, F, kt = (np.empty(f) for _ in range(4))
        segment_forces(plant, q, v, z, T_in, model.phi, G, T, F, kt, 0.0, 0.0)
        G_np, T_np, F_np = model.forces_np(q, v, z, T_in)
        np.testing.assert_allclose(T, T_np, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(F, F_np, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(G, G_np, rtol=1e-10, atol=1e-9)
        if slack:
            assert T.min() >= 0.0 and (T == 0).any()


# ---- other friction laws against tight solve_ivp runs ------------------------------
# LuGre without a Stribeck bump (mu_s = mu_c) but with both rate-dependent terms
LUGRE_FLAT = dataclasses.replace(LUGRE, static_coefficient=None)


@pytest.mark.slow
@pytest.mark.parametrize("friction", [LUGRE_FLAT, COULOMB], ids=["lugre", "coulomb"])
@pytest.mark.parametrize("ctrl", [PI.from_params(NOM), PIDOB.from_params(NOM)], ids=["pi", "pi_dob"])
def test_friction_laws_agree_with_solve_ivp(friction, ctrl):
    # the same 1 % of the peak as the Dahl cases of test_physics (Radau, rtol 1e-7)
    p = _with(friction=friction)
    a = simulate_ivp(p, ctrl, Step(5.0), 0.002, method="Radau", rtol=1e-7, atol=1e-9, output_dt_s=1e-5)
    b = simulate(p, ctrl, Step(5.0), 0.002, output_dt_s=1e-5)
    n = min(len(a.time), len(b.time))
    peak = np.max(np.abs(a.force))
    assert np.max(np.abs(a.force[:n] - b.force[:n])) < 0.01 * peak
    np.testing.assert_allclose(b.tension_in[:n], a.tension_in[:n], atol=0.01 * np.max(np.abs(a.tension_in)))


@pytest.mark.slow
def test_lugre_with_a_stribeck_bump_converges_to_solve_ivp():
    # mu_s > mu_c gives the friction a falling branch at low speed, and the chain
    # stick-slips: at the default 1 us step the force is off by about 2 % of the peak on
    # this window and halving the step does not fix it (README); resolving the slips
    # (0.1 us) meets the solve_ivp reference to 0.1 %
    p = _with(friction=LUGRE)
    ctrl = PI.from_params(NOM)
    a = simulate_ivp(p, ctrl, Step(5.0), 0.001, method="Radau", rtol=1e-8, atol=1e-10, output_dt_s=1e-5)
    b = simulate(p, ctrl, Step(5.0), 0.001, output_dt_s=1e-5, step_s=1e-7)
    n = min(len(a.time), len(b.time))
    assert np.max(np.abs(a.force[:n] - b.force[:n])) < 1e-3 * np.max(np.abs(a.force))


def test_lugre_without_rate_terms_is_dahl():
    # mu_s = mu_c and sigma_1 = sigma_2 = 0: the LuGre equations are Dahl's, and the
    # engine's LuGre step (g frozen, here constant) is the exact Dahl step
    p = _with(friction=dataclasses.replace(LUGRE, static_coefficient=None, microdamping_s_per_m=0.0,
                                           viscous_coefficient_s_per_m=0.0))
    a = simulate(p, "pi_dob", Step(5.0), 0.01, nominal=NOM)
    b = simulate(REAL, "pi_dob", Step(5.0), 0.01, nominal=NOM)
    np.testing.assert_allclose(a.force, b.force, rtol=0, atol=1e-6)


# ---- tension-only tendons --------------------------------------------------------------
RELEASES = {"fast": PiecewiseLinear((0.0, 0.02, 0.05, 0.0505, 0.1), (0.0, 5.0, 5.0, 0.0, 0.0)),
            "slow": PiecewiseLinear((0.0, 0.02, 0.05, 0.08, 0.1), (0.0, 5.0, 5.0, 0.0, 0.0))}


@pytest.mark.slow
@pytest.mark.parametrize("release", list(RELEASES))
@pytest.mark.parametrize("ctrl", list(CONTROLLERS))  # every registered controller
def test_a_slack_tendon_releases_to_zero_without_negative_tension(ctrl, release):
    from tsmdob.sim.sampled import SampledSettings, simulate_sampled

    p = _with(slack=True)
    from tsmdob.control.contract import capabilities_of
    from tsmdob.control.hinf import slycot_available

    caps = capabilities_of(CONTROLLERS[ctrl].factory(NOM))
    if ctrl == "hinf":
        # designed on the dynamic coupling's model (its 34 V/N high-frequency gain diverges
        # on this stall-coupling plant within 4 ms; docs/rig_structures_table.md)
        pytest.skip("hinf is a dynamic-coupling design" if slycot_available()
                    else "hinf needs slycot (the [hinf] extra: pip install 'tsmdob[hinf]')")
    if {"motor_angle_rad", "motor_speed_rad_per_s"} & set(caps.measurements):
        # the stall coupling's motor shaft does not move: the sampled loop refuses a
        # controller that reads it, naming the coupling (tests/sim/test_sampled_measurements.py)
        pytest.skip(f"{ctrl} reads the motor shaft, which the stall coupling of this test does not have")
    if caps.continuous:
        r = simulate(p, ctrl, RELEASES[release], 0.1, nominal=NOM, record_states=True)
        assert r.tension.min() >= 0.0
    else:  # a DOB with feedforward, or a cascade on the motor's speed: the sampled-data loop at 100 kHz
        r = simulate_sampled(p, CONTROLLERS[ctrl].factory(NOM), RELEASES[release], 0.1,
                             settings=SampledSettings(sample_time_s=1e-5))
    assert r.time[-1] == pytest.approx(0.1)  # ran to the end
    assert r.meta["min_tension_N"] >= 0.0 and r.tension_in.min() >= 0.0
    assert len(r.meta["slack_time_s"]) == p.tendon.segments
    assert all(0.0 <= s <= 0.1 for s in r.meta["slack_time_s"])


def test_slack_time_is_recorded_and_linear_springs_push():
    # the fast release under PI drives the paper's linear springs far into compression
    # (the run stops, or tensions go negative); a tension-only tendon goes slack instead
    # and the result says which segments did, and for how long
    p_lin = REAL
    try:
        r_lin = simulate(p_lin, "pi", RELEASES["fast"], 0.1, nominal=NOM)
        assert r_lin.meta["min_tension_N"] < 0.0
    except SimulationError as exc:
        assert "negative" in str(exc)
    r = simulate(_with(slack=True), "pi", RELEASES["fast"], 0.1, nominal=NOM, record_states=True)
    slack = np.array(r.meta["slack_time_s"])
    assert (slack > 0).any()
    # cross-check with the recorded tensions (every 50 us): the time a spring spent at zero
    dt = r.meta["output_dt_s"]
    at_zero = (r.tension == 0.0).sum(axis=0) * dt
    np.testing.assert_allclose(slack, at_zero, atol=20 * dt)


def test_default_tendon_is_the_papers_linear_spring():
    r = simulate(REAL, "pi", Step(5.0), 0.01, nominal=NOM)
    assert plant_model(REAL).kernel_type.__name__ == "StallPlant"
    assert r.meta["slack_time_s"] == [0.0] * REAL.tendon.segments


# ---- pretension ---------------------------------------------------------------------
T0 = 4.0


@pytest.mark.parametrize("coupling", ["stall", "dynamic"])
def test_pretensioned_rest_is_an_equilibrium_with_the_motor_bias(coupling):
    p = _with(pretension_N=T0)
    model = plant_model(p, coupling)
    r = simulate(p, OpenLoop(), 0.0, 0.01, coupling=coupling)
    np.testing.assert_allclose(r.tension, T0, rtol=1e-9)
    np.testing.assert_allclose(r.tension_in, T0, rtol=1e-9)
    np.testing.assert_allclose(r.force, p.link.force_per_tension * T0, rtol=1e-9)
    np.testing.assert_allclose(r.current, model.holding_current(), rtol=1e-12)
    # i_0 = rho_l T_0 / (eta n_g K_t): the stall torque balance of (2)/(4)
    m = p.motor
    assert model.holding_current() == pytest.approx(
        p.link.motor_pulley_radius_m * T0 / (m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A))


def test_pretension_held_by_the_controller_relaxes_in_open_loop():
    p = _with(pretension_N=T0, pretension_hold="controller")
    r = simulate(p, OpenLoop(), 0.0, 0.01)
    assert r.tension_in[-1] < 0.1 * T0  # L/R = 0.5 ms: the current has decayed


def _discrete_backlash(p):
    """Closed form of the discrete chain's backlash, from Appendix A's argument applied to
    the f segments: while all segments slide toward the motor, each one's static balance
    gives T_i = T_{i-1} r, r = (1 - a)/(1 + a), a = mu phi / 2 (the exact discrete capstan
    ratio, test_physics). T_out leaves T_0 when T_in = T_0 r^-f (A14 with exp(lambda_d) =
    r^-f), and the proximal displacement then is the chain's stretch,
    xi_B = sum_i (T_i - T_0) / k = (T_in r (1 - r^f) / (1 - r) - f T_0) / k (A15)."""
    f, k = p.tendon.segments, p.tendon.segment_stiffness_N_per_m
    a = p.friction.coulomb_coefficient * p.segment_wrap_rad[0] / 2
    r = (1 - a) / (1 + a)
    T_in = T0 * r ** -f
    return T_in, (T_in * r * (1 - r**f) / (1 - r) - f * T0) / k


def test_backlash_from_the_pretensioned_rest_matches_appendix_a():
    # The closed forms are the play limit of the friction (no pre-sliding). Table 2's Dahl
    # sigma gives 7.5 nm of pre-sliding per segment against about 25 nm of stretch per
    # segment here, which rounds the corner (T_out starts to rise at T_in = 4.74 N instead
    # of 5.06 N: a finding in the README); sigma = 2e9 /m (0.075 nm) is the play limit.
    p = _with(pretension_N=T0).replace(friction=dataclasses.replace(REAL.friction, dahl_stiffness_per_m=2e9))
    model = plant_model(p)
    # open loop: a slow voltage ramp on top of the holding voltage (the bias is added by
    # the drive), T_in rising at about 20 N/s: quasi-static for the chain
    r = simulate(p, OpenLoop(), PiecewiseLinear((0.0, 0.4), (0.0, 1.0)), 0.4, output_dt_s=1e-4, record_states=True)
    T_out = r.tension[:, -1]
    j = np.argmax(T_out > T0 * (1 + 1e-3))  # T_out starts to rise above T_0
    assert j > 0
    T_in_rise, xi_d = _discrete_backlash(p)
    proximal = r.proximal_displacement[j]  # the motor end pulled toward the motor
    assert proximal == pytest.approx(-r.position[j, 0])
    # tolerance: the sampled detection (1e-4 s of a 20 N/s ramp) and the 0.1 % threshold;
    # measured 0.02 % (T_in) and 0.3 % (displacement)
    assert r.tension_in[j] == pytest.approx(T_in_rise, rel=0.01)
    assert proximal == pytest.approx(xi_d, rel=0.01)
    # and the continuous (A14), (A15): the chain's threshold ratio r^-f = exp(2 f atanh(a))
    # is exp(lambda) to O(a^2); its stretch is a right-endpoint sum of (A11)'s integral, so
    # its backlash tends to xi_B at first order in 1/f (5.2 % below it at f = 20)
    lam = p.friction_exponent
    xi_B = T0 * p.tendon.length_m / p.tendon.axial_stiffness_N * (math.exp(lam) - lam - 1) / lam
    assert T_in_rise == pytest.approx(T0 * math.exp(lam), rel=1e-3)
    gaps = [xi_B - _discrete_backlash(_with(p, segments=f))[1] for f in (20, 40, 80, 160)]
    assert 0 < gaps[-1] < 0.01 * xi_B
    assert all(1.8 < a / b < 2.2 for a, b in zip(gaps[:-1], gaps[1:], strict=True))  # halves with the segment length
    assert model.holding_voltage() > 0
    assert np.all(r.distal_displacement == 0.0)  # the fixed anchor


# ---- from TOML, the CLI and sweeps ------------------------------------------------------
@pytest.mark.slow
def test_tendon_features_from_a_scenario_file_and_the_cli(tmp_path, capsys):
    import json

    from tsmdob.cli import main
    from tsmdob.params import dumps_toml
    from tsmdob.scenario import load_scenario, paper_scenario, scenario_to_dict

    d = scenario_to_dict(paper_scenario())
    d["simulation"].update(duration_s=0.005, controller="pi")
    d["reference"] = {"kind": "step", "amplitude": 5.0}
    d["friction"].update(model="lugre", static_coefficient=0.2, stribeck_velocity_m_per_s=3e-3)
    d["tendon"].update(slack=True, pretension_N=1.0)
    path = tmp_path / "scn.toml"
    path.write_text(dumps_toml(d))
    s = load_scenario(path)
    assert s.params.friction.model == "lugre" and s.params.tendon.slack and s.params.tendon.pretension_N == 1.0
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    head = (out / "pi.csv").read_text().splitlines()[0].split(",")
    assert "proximal_displacement_m" in head and "distal_displacement_m" in head
    assert json.loads((out / "metrics.json").read_text())
    # a key the law does not use, and a bad value, are refused with the field named
    d["friction"].update(model="dahl")
    path.write_text(dumps_toml(d))
    assert main(["simulate", str(path), "--out", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err
    assert "friction.static_coefficient is not used by friction.model = 'dahl'" in err
    d["friction"].update(model="lugre", static_coefficient=0.1)
    path.write_text(dumps_toml(d))
    assert main(["simulate", str(path), "--out", str(tmp_path / "o3")]) == 2
    assert "friction.static_coefficient must be >= friction.coulomb_coefficient" in capsys.readouterr().err
    d["friction"].update(static_coefficient=0.2)
    d["tendon"].update(slack=1)
    path.write_text(dumps_toml(d))
    assert main(["simulate", str(path), "--out", str(tmp_path / "o4")]) == 2
    assert "tendon.slack must be true or false" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists() and not (tmp_path / "o4").exists()


def test_sweeps_vary_plant_parameters_where_plant_and_nominal_differ():
    from tsmdob.robust.uncertainty import PhysicalUncertainty

    plant = _with(friction=LUGRE, pretension_N=2.0)
    nominal = _with(friction=dataclasses.replace(LUGRE, static_coefficient=0.3), pretension_N=0.0)
    box = PhysicalUncertainty.around(plant, nominal, margin=0.0)
    assert box.bounds("pretension_N") == (0.0, 2.0)
    assert box.bounds("static_coefficient") == (0.25, 0.3)
    assert "stribeck_velocity_m_per_s" not in box.intervals  # equal in both: not varied
    drawn = box.sample_params(np.random.default_rng(0), 4)
    assert all(0.0 <= p.tendon.pretension_N <= 2.0 and 0.25 <= p.friction.mu_s <= 0.3 for p in drawn)
    # the first-order box ignores them
    assert PhysicalUncertainty.around(REAL, NOM).coefficients() == PhysicalUncertainty.around(
        _with(REAL, pretension_N=1.0), NOM).coefficients()


# ---- refining the mesh keeps the tendon --------------------------------------------------
def test_refining_the_mesh_describes_the_same_tendon():
    # the lowest mode of the frictionless chain (stall coupling: a free end pulled by T_in,
    # the anchor fixed) tends to the continuous fixed-free rod's,
    # omega_1 = (pi / 2) sqrt(E A / (M l)) (6.25 kHz for Table 2), at first order in 1/f
    # (the lumped end mass; 2.5 % low at f = 20)
    t = REAL.tendon
    omega_rod = math.pi / 2 * math.sqrt(t.axial_stiffness_N / (t.mass_kg * t.length_m))
    errors = []
    for f in (10, 20, 40, 80):
        p = _with(segments=f)
        tf = p.tendon
        assert tf.segment_mass_kg * f == pytest.approx(t.mass_kg, rel=1e-12)
        assert tf.segment_stiffness_N_per_m / f == pytest.approx(t.axial_stiffness_N / t.length_m, rel=1e-12)
        assert tf.segment_damping_Ns_per_m / f == pytest.approx(t.damping_Ns / t.length_m, rel=1e-12)
        assert p.segment_wrap_rad.sum() == pytest.approx(REAL.route.wrap_rad, rel=1e-12)
        M, _, K = plant_model(p).mass_damping_stiffness()
        omega = math.sqrt(np.linalg.eigvalsh(np.linalg.solve(M, K)).min())
        errors.append(abs(omega - omega_rod) / omega_rod)
    assert errors[-1] < 1e-2
    assert all(1.8 < a / b < 2.2 for a, b in zip(errors[:-1], errors[1:], strict=True))  # halves with 1/f


def test_older_files_get_the_renamed_tendon_keys(tmp_path):
    from tsmdob.params import ConfigError, dumps_toml, load_config, params_to_dict

    d = params_to_dict(REAL)
    d["tendon"]["segment_mass_kg"] = d["tendon"].pop("mass_kg") / 20
    path = tmp_path / "old.toml"
    path.write_text(dumps_toml(d))
    with pytest.raises(ConfigError, match=r"tendon\.segment_mass_kg is now tendon\.mass_kg"):
        load_config(path)


# ---- a moving joint against an environment -----------------------------------------------
def _contact(K, D=20.0, J_r=1e-6, B_r=1e-4, p=REAL):
    from tsmdob.params import Environment

    return p.replace(environment=Environment(K, D),
                     link=dataclasses.replace(p.link, joint_inertia_kg_m2=J_r, joint_damping_Nms_per_rad=B_r))


OPEN_LOOP_PULL = PiecewiseLinear((0.0, 0.01, 0.015, 0.025), (0.0, 0.5, 0.2, 0.2))


@pytest.mark.slow
def test_contact_run_agrees_with_solve_ivp():
    p = _contact(1e6)
    ctrl = PI.from_params(NOM)
    a = simulate_ivp(p, ctrl, Step(5.0), 0.002, method="Radau", rtol=1e-7, atol=1e-9, output_dt_s=1e-5)
    b = simulate(p, ctrl, Step(5.0), 0.002, output_dt_s=1e-5)
    n = min(len(a.time), len(b.time))
    assert np.max(np.abs(a.force[:n] - b.force[:n])) < 0.01 * np.max(np.abs(a.force))
    assert np.max(np.abs(a.distal_displacement[:n] - b.distal_displacement[:n])) < 0.01 * np.max(
        np.abs(a.distal_displacement))


def test_contact_static_balance_and_the_stiff_limit_is_the_anchor():
    anchor = simulate(REAL, OpenLoop(), OPEN_LOOP_PULL, 0.025)
    gaps = []
    for K in (1e5, 1e6, 1e7, 1e8):
        p = _contact(K)
        r = simulate(p, OpenLoop(), OPEN_LOOP_PULL, 0.025, record_states=True)
        # static force balance at the end of the run (the voltage held for 10 ms):
        # rho_r T_out = h F_ext, and the contact's displacement x_c = h theta_r = F_ext / K
        tail = slice(-40, None)
        np.testing.assert_allclose(r.force[tail], p.link.force_per_tension * r.tension[tail, -1], rtol=1e-3)
        x_c = r.distal_displacement[tail] * p.link.contact_length_m / p.link.joint_pulley_radius_m
        np.testing.assert_allclose(r.force[tail], K * x_c, rtol=1e-2)
        gaps.append(np.max(np.abs(r.force - anchor.force)))
    # the run converges to the fixed-anchor run as the environment stiffens
    assert all(a > b for a, b in zip(gaps[:-1], gaps[1:], strict=True))
    assert gaps[-1] < 1e-3 * np.max(np.abs(anchor.force))


def test_a_free_joint_moves_by_the_kinematics():
    # zero stiffness: F_ext = 0, the joint turns as the tendon pulls it; (5):
    # rho_l theta_l - delta(l) = rho_r theta_r, with the stall drive's rho_l theta_l the
    # proximal displacement and delta(l) the tendon's stretch sum (T_i - T_0)/k
    p = _contact(0.0, D=0.0, B_r=1e-3)
    r = simulate(p, OpenLoop(), PiecewiseLinear((0.0, 0.01), (0.0, 0.2)), 0.01, output_dt_s=1e-5, record_states=True)
    assert np.all(r.force == 0.0)
    stretch = (r.tension - p.tendon.pretension_N).sum(axis=1) / p.tendon.segment_stiffness_N_per_m
    np.testing.assert_allclose(r.proximal_displacement - stretch, r.distal_displacement, atol=1e-12)
    assert r.distal_displacement[-1] > 10 * stretch[-1] > 0  # the joint moved, far more than the stretch
    # and the joint's torque balance (3) without a contact force: rho_r T_out = J_r theta_r'' + B_r theta_r'
    # (derivatives by central differences of the recorded angle, 10 us apart)
    omega_r = np.gradient(r.distal_displacement, r.time) / p.link.joint_pulley_radius_m
    accel = np.gradient(omega_r, r.time)
    sl = slice(-30, -5)
    np.testing.assert_allclose(p.link.joint_pulley_radius_m * r.tension[sl, -1], 1e-6 * accel[sl] + 1e-3 * omega_r[sl],
                               rtol=0.01)


def test_environment_from_toml_and_the_bad_inputs(tmp_path):
    from tsmdob.params import ConfigError, dumps_toml, load_config, params_to_dict

    p = _contact(2e5, D=5.0)
    path = tmp_path / "contact.toml"
    path.write_text(dumps_toml(params_to_dict(p)))
    assert "[environment]" in path.read_text()
    assert load_config(path) == p
    assert "[environment]" not in dumps_toml(params_to_dict(REAL))  # the anchor writes no table
    d = params_to_dict(p)
    d["environment"]["stiffness_N_per_m"] = -1.0
    path.write_text(dumps_toml(d))
    with pytest.raises(ConfigError, match=r"environment\.stiffness_N_per_m must be >= 0, got -1\.0"):
        load_config(path)
    d = params_to_dict(p)
    d["link"]["joint_inertia_kg_m2"] = 0.0
    path.write_text(dumps_toml(d))
    with pytest.raises(ConfigError, match=r"link\.joint_inertia_kg_m2 must be > 0 with an \[environment\]"):
        load_config(path)


def test_a_sweep_draw_keeps_the_static_coefficient_above_the_coulomb_one():
    from tsmdob.robust.uncertainty import with_physical_values

    p = with_physical_values(_with(friction=LUGRE), {"coulomb_coefficient": 0.3, "static_coefficient": 0.2})
    assert p.friction.coulomb_coefficient == 0.3 and p.friction.mu_s == 0.3
    p = with_physical_values(_with(friction=LUGRE), {"coulomb_coefficient": 0.1, "static_coefficient": 0.2})
    assert p.friction.mu_s == 0.2
