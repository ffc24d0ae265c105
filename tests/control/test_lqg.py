"""The LQG servo (lqg): the design model's truncation against closed forms and the full
model's eigenvalues, its closed loop on the design model against python-control's dlqr and
dlqe (the separation principle), the sampled loop against python-control's discrete closed
loop on the full frictionless plant, a run on the real preset with the encoder and force
noise that tracks, and its refusals."""

import dataclasses
import math

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import CONTROLLERS
from tsmdob.control.lqg import LQG_DEFAULTS, LQGSampled, LQGServo, lqg_design_model, modal_truncation
from tsmdob.plant import plant_model
from tsmdob.scenario import scenario_from_dict
from tsmdob.scenario.config import scenario_to_dict
from tsmdob.scenario.model import Scenario
from tsmdob.sim import Ramp, Step
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
FRICTIONLESS = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))
TS = 1e-4
ENCODER_NOISE = 2 * math.pi / (4096 * 70) / math.sqrt(12)


def test_modal_truncation_keeps_the_slow_modes_of_a_known_system():
    # 1/(s+1) + 2/(s+2) + 3/(s+1000), seen through a random change of coordinates: the
    # truncation at 100 rad/s is 1/(s+1) + 2/(s+2) exactly
    rng = np.random.default_rng(1)
    T = rng.normal(size=(3, 3))
    A = T @ np.diag([-1.0, -2.0, -1000.0]) @ np.linalg.inv(T)
    sys = control.ss(A, T @ np.ones((3, 1)), np.array([[1.0, 2.0, 3.0]]) @ np.linalg.inv(T), [[0.0]])
    red = modal_truncation(sys, 100.0)
    assert red.nstates == 2
    for s in (0.0, 1j, 3.0 + 5j, 40j):
        assert complex(red(s)) == pytest.approx(1 / (s + 1) + 2 / (s + 2), rel=1e-9)
    # residualised: the fast mode's DC gain 3/1000 becomes a feedthrough
    res = modal_truncation(sys, 100.0, residualise=True)
    for s in (0.0, 1j, 3.0 + 5j, 40j):
        assert complex(res(s)) == pytest.approx(1 / (s + 1) + 2 / (s + 2) + 3 / 1000, rel=1e-9)
    with pytest.raises(ValueError, match="cutoff_rad_s = 0.5 keeps 0 of the 3 modes"):
        modal_truncation(sys, 0.5)
    with pytest.raises(ValueError, match="cutoff_rad_s"):
        modal_truncation(sys, -1.0)


def test_the_design_model_keeps_the_motor_on_tendon_mode():
    P = plant_model(NOM, "dynamic").linear_frictionless()
    ev = np.linalg.eigvals(P.A)
    slow = ev[np.abs(ev) < 3e4]
    M = lqg_design_model(NOM)
    assert M.nstates == 3 == len(slow)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(M.A)), np.sort_complex(slow), rtol=1e-6)
    pair = slow[np.abs(slow.imag) > 0]
    assert np.all(np.abs(pair) / (2 * np.pi) == pytest.approx(34.7, abs=1.0))  # the lightly damped mode
    # DC gains: the full model's, the force times e^-lambda; theta_l as it is
    f = NOM.tendon.segments
    full_dc = -np.asarray(P.C) @ np.linalg.solve(P.A, P.B)
    theta_dc = -np.linalg.solve(P.A, P.B)[2 * f + 1, 0]
    np.testing.assert_allclose(control.dcgain(M).ravel(),
                               [full_dc[0, 0] * math.exp(-NOM.friction_exponent), theta_dc], rtol=1e-5)


def _reference_design(Ts=TS, angle_noise=ENCODER_NOISE):
    """python-control's dlqr and dlqe on the ZOH design model, the integrator appended here."""
    Pd = control.c2d(lqg_design_model(NOM), Ts, "zoh")
    A, B, C = np.asarray(Pd.A), np.asarray(Pd.B), np.asarray(Pd.C)
    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n], Aa[n, :n], Aa[n, n] = A, -Ts * C[0], 1.0
    Ba = np.vstack([B, [[0.0]]])
    Qa = np.zeros((n + 1, n + 1))
    Qa[:n, :n] = np.outer(C[0], C[0])
    Qa[n, n] = LQG_DEFAULTS["integral_weight_per_N2s2"]
    K, _, E = control.dlqr(Aa, Ba, Qa, [[LQG_DEFAULTS["voltage_weight_per_V2"]]])
    w, sf = LQG_DEFAULTS["process_noise_V"], LQG_DEFAULTS["force_noise_N"]
    L, _, Eo = control.dlqe(A, B, C, [[w * w]], np.diag([sf * sf, angle_noise ** 2]))
    return Pd, np.asarray(K), np.asarray(L), np.asarray(E), np.asarray(Eo)


def test_the_closed_loop_on_the_design_model_has_dlqrs_and_dlqes_poles():
    ctrl = LQGServo.from_params(NOM)
    d = ctrl.design(TS, ENCODER_NOISE)
    Pd, K, L, E, Eo = _reference_design()
    np.testing.assert_allclose(np.r_[d.K_x, d.K_I], K[0], rtol=1e-8)
    np.testing.assert_allclose(d.A @ d.M, L, rtol=1e-8, atol=1e-12)
    # the controller's state space closed on the model by python-control: u = K(r, y)
    Kss = d.controller_ss()
    G = control.ss(Pd.A, Pd.B, Pd.C, Pd.D, TS)
    # control.feedback closes y -> u with the controller's (F, theta) columns (negative feedback of -K_y)
    Ky = control.ss(Kss.A, Kss.B[:, 1:], Kss.C, Kss.D[:, 1:], TS)
    cl = control.feedback(G, -Ky, sign=-1)
    want = np.sort_complex(np.r_[E, Eo].astype(complex))
    np.testing.assert_allclose(np.sort_complex(control.poles(cl)), want, rtol=1e-5, atol=1e-9)
    # the loop with the reference: integral action gives a unity DC gain from r to F
    G = control.ss(Pd, inputs=["v_m"], outputs=["F_ext", "theta_l"])
    loop = control.interconnect([G, Kss], inputs=["r"], outputs=["F_ext"])
    np.testing.assert_allclose(np.sort_complex(control.poles(loop)), want, rtol=1e-5, atol=1e-9)
    assert control.dcgain(loop) == pytest.approx(1.0, rel=1e-9)


def test_the_sampled_step_is_the_controllers_state_space():
    d = LQGServo.from_params(NOM).design(TS, ENCODER_NOISE)
    rng = np.random.default_rng(3)
    n = 60
    w = np.vstack([np.linspace(0, 5, n), rng.normal(2.0, 0.5, n), rng.normal(1e-3, 2e-4, n)])
    want = np.asarray(control.forced_response(d.controller_ss(), np.arange(n) * TS, w).outputs).ravel()
    ctrl = LQGSampled(d)
    got = [ctrl.step(w[0, k], w[1:, k])[0] for k in range(n)]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))


def _discrete_full_loop(d, plant):
    """python-control: the full frictionless plant by ZOH at T_s, outputs (F, theta_l), with the servo."""
    f = plant.tendon.segments
    P = plant_model(plant, "dynamic").linear_frictionless()
    C = np.zeros((2, P.nstates))
    C[0], C[1, 2 * f + 1] = np.asarray(P.C)[0], 1.0
    Pd = control.c2d(control.ss(P.A, P.B, C, np.zeros((2, 1)), inputs=["v_m"], outputs=["F_ext", "theta_l"]),
                     d.sample_time_s, "zoh")
    return control.interconnect([Pd, d.controller_ss()], inputs=["r"], outputs=["F_ext"])


def test_the_sampled_loop_equals_python_controls_discrete_closed_loop():
    Ts, n = 2e-4, 100
    st = SampledSettings(sample_time_s=Ts, encoder_counts_per_rev=0)
    ctrl = LQGServo.from_params(NOM)
    res = simulate_sampled(FRICTIONLESS, ctrl, Step(1.0), n * Ts, settings=st, coupling="dynamic", output_dt_s=Ts)
    F_sim = np.interp(np.arange(n) * Ts, res.time, res.force)
    cl = _discrete_full_loop(ctrl.design_for(st), FRICTIONLESS)
    F_ref = np.asarray(control.forced_response(cl, np.arange(n) * Ts, np.ones(n)).outputs).ravel()
    assert np.max(np.abs(F_ref)) > 0.9  # the step got going
    np.testing.assert_allclose(F_sim, F_ref, atol=2e-3 * np.max(np.abs(F_ref)))
    assert res.meta["measurements"] == ["force_N", "motor_angle_rad"]


def test_the_full_frictionless_loop_is_marginal_on_the_chains_first_mode():
    # a finding, not a design goal: the design model drops the chain's modes; its first
    # (74.7e3 rad/s = 11.9 kHz, damping 1.4e-6) aliases to 1.89 kHz at 10 kHz sampling, and
    # the default weights push it just outside the unit circle on the frictionless plant
    # (growth 0.085 rad/s on the real preset); every other pole is inside. The weaker
    # weights q_I = 1e4, rho = 1e-4 keep it inside.
    d = LQGServo.from_params(NOM).design(TS, ENCODER_NOISE)
    weak = LQGServo(NOM, 1e4, 1e-4, 0.3).design(TS, ENCODER_NOISE)
    for p in (REAL, NOM):
        plant = p.replace(friction=dataclasses.replace(p.friction, coulomb_coefficient=0.0))
        z = control.poles(_discrete_full_loop(d, plant))
        f_hz = np.abs(np.angle(z)) / (2 * np.pi * TS)
        chain = np.abs(f_hz - 1893.8) < 1.0
        assert chain.sum() == 2 and np.all(np.abs(z[chain]) > 1.0) and np.all(np.abs(z[chain]) < 1.0 + 2e-5)
        assert np.max(np.abs(z[~chain])) < 1.0
        assert np.max(np.abs(control.poles(_discrete_full_loop(weak, plant)))) < 1.0


def test_the_servo_tracks_on_the_real_preset_with_the_encoder_and_noise():
    st = SampledSettings(sample_time_s=TS, encoder_counts_per_rev=4096, noise_std_N=0.02)
    res = simulate_sampled(REAL, LQGServo.from_params(NOM), Ramp(5.0, 0.05), 0.25, settings=st, coupling="dynamic")
    e = res.force - res.channels["reference"]
    assert np.all(np.isfinite(res.force))
    assert np.sqrt(np.mean(e[res.time > 0.1] ** 2)) < 0.05  # the hold, with 0.02 N of noise
    assert np.max(np.abs(res.force)) < 6.0


def test_weights_come_from_the_controller_table_and_bad_ones_are_named():
    p = NOM.replace(controller=dataclasses.replace(NOM.controller, lqg_integral_weight_per_N2s2=5e5))
    c = CONTROLLERS["lqg"].factory(p)
    assert c.integral_weight_per_N2s2 == 5e5
    assert c.voltage_weight_per_V2 == LQG_DEFAULTS["voltage_weight_per_V2"]  # 0: the default
    with pytest.raises(ValueError, match="controller 'lqg' has no option 'nominal_model'.*none"):
        CONTROLLERS["lqg"].factory(NOM, None, nominal_model="dynamic")
    with pytest.raises(ValueError, match="controller.lqg_voltage_weight_per_V2.*-1"):
        LQGServo(NOM, voltage_weight_per_V2=-1.0)
    with pytest.raises(ValueError, match="controller.lqg_integral_weight_per_N2s2"):
        dataclasses.replace(NOM.controller, lqg_integral_weight_per_N2s2=-3.0)
    with pytest.raises(ValueError, match="sampling.drive must be 'voltage', got 'current'"):
        LQGServo(NOM).sampled_controller(SampledSettings(drive="current"))
    with pytest.raises(ValueError, match="sampled-data loop only"):
        LQGServo(NOM).state_space()


def test_a_scenario_names_the_servo_and_round_trips_its_weights():
    plant = REAL.replace(controller=dataclasses.replace(REAL.controller, lqg_process_noise_V=0.2))
    s = Scenario(params=plant, reference=Ramp(5.0, 0.02), controller="lqg", coupling="dynamic", nominal=NOM,
                 sampling=SampledSettings(noise_std_N=0.02), duration_s=0.03)
    data = scenario_to_dict(s)
    assert data["controller"]["lqg_process_noise_V"] == 0.2 and "lqg_voltage_weight_per_V2" not in data["controller"]
    back = scenario_from_dict(data)
    ctrl = back.controllers()["lqg"]
    assert isinstance(ctrl, LQGServo) and ctrl.process_noise_V == 0.2 and ctrl.nominal.motor == NOM.motor


def _branch_closed_form(r, width):
    """The branch state along a reference from 0, each monotone run in closed form: from s0 at
    the run's start, a run of total change D in direction sg gives s = sg - (sg - s0) exp(-D /
    width) (the product of each sample's exp(-abs(dr) / width)); s = +1 before the first sample."""
    s, out, s0, start, prev, sg_run = 1.0, [], 1.0, 0.0, 0.0, 1.0
    for x in r:
        dr = x - prev
        sg = math.copysign(1.0, dr) if dr != 0.0 else sg_run
        if sg != sg_run:  # a reversal: a new run from here
            s0, start, sg_run = s, prev, sg
        s = sg - (sg - s0) * math.exp(-abs(x - start) / width)
        out.append(s)
        prev = x
    return np.array(out)


def assert_same_linear_loop(a, b):
    """The loop the sampled check sees (u = K(z) [F, theta_l]) is the same for servos a and b."""
    st = SampledSettings()
    Ka, Kb = a.loop(st).discrete, b.loop(st).discrete
    for x, y in zip((Ka.A, Ka.B, Ka.C, Ka.D), (Kb.A, Kb.B, Kb.C, Kb.D), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_the_capstan_branch_moves_the_reference_input_only():
    # r_eq = r exp(c lambda_n (s - 1)) with the branch state of a rise, a fall and a rise in closed
    # form; the first step from reset differs from c = 0's by C_R (r_eq - r) alone (the same
    # estimate, integrator and feedback), C_R = N_u + K_x N_x
    d = LQGServo.from_params(NOM).design(TS, ENCODER_NOISE)
    kappa = 0.2 * NOM.friction_exponent
    r = np.r_[np.linspace(0.0, 5.0, 40), np.linspace(5.0, 4.0, 30)[1:], np.linspace(4.0, 4.03, 4)[1:]]
    ctrl = LQGSampled(d, capstan_exponent=kappa)
    got = np.array([ctrl.reference_input(x) for x in r])
    s = _branch_closed_form(r, 0.05)
    np.testing.assert_allclose(got, r * np.exp(kappa * (s - 1.0)), rtol=1e-12)
    np.testing.assert_array_equal(got[:40], r[:40])  # the rise from rest: the pulling branch, r itself
    assert got[68] == pytest.approx(4.0 * math.exp(-2 * kappa), rel=1e-8)  # the loosening branch
    assert got[68] < got[-1] < r[-1]  # back towards the pulling branch after the reversal
    plain, branch = LQGSampled(d), LQGSampled(d, capstan_exponent=kappa)
    y = np.array([0.3, 1e-4])
    r1 = -0.04  # a fall from rest
    s1 = -1.0 + 2.0 * math.exp(-0.04 / 0.05)
    C_R = d.N_u + float(d.K_x @ d.N_x)
    du = branch.step(r1, y)[0] - plain.step(r1, y)[0]
    assert du == pytest.approx(C_R * r1 * (math.exp(kappa * (s1 - 1.0)) - 1.0), rel=1e-9)
    # 0 (the default) is r itself, and the loop the sampled check sees does not change
    assert LQGSampled(d).reference_input(-3.0) == -3.0
    assert_same_linear_loop(LQGServo(NOM), LQGServo(NOM, capstan_ff_fraction=0.2))
    with pytest.raises(ValueError, match="controller.lqg_capstan_ff_fraction"):
        LQGServo(NOM, capstan_ff_fraction=-0.1)


def lqg_from_a_round_trip(field: str, value: float):
    """The lqg of a scenario whose [controller] ``field`` is ``value``, written to its dict and
    read back; the field is written only when set."""
    plant = REAL.replace(controller=dataclasses.replace(REAL.controller, **{field: value}))
    s = Scenario(params=plant, reference=Ramp(5.0, 0.02), controller="lqg", coupling="dynamic", nominal=NOM,
                 sampling=SampledSettings(noise_std_N=0.02), duration_s=0.03)
    data = scenario_to_dict(s)
    assert data["controller"][field] == value
    assert field not in scenario_to_dict(Scenario(
        params=REAL, reference=Ramp(5.0, 0.02), controller="lqg", coupling="dynamic", nominal=NOM,
        sampling=SampledSettings(), duration_s=0.03))["controller"]
    return scenario_from_dict(data).controllers()["lqg"]


def test_the_capstan_fraction_comes_from_the_controller_table_and_round_trips():
    ctrl = lqg_from_a_round_trip("lqg_capstan_ff_fraction", 0.2)
    assert ctrl.capstan_ff_fraction == 0.2
    sc = ctrl.sampled_controller(SampledSettings())
    assert sc.capstan_exponent == pytest.approx(0.2 * NOM.friction_exponent, rel=1e-12)
    assert LQGServo.from_params(NOM).sampled_controller(SampledSettings()).capstan_exponent == 0.0


def test_the_integral_dead_zone_holds_the_integrator_inside_the_band():
    # with abs(r - F) <= d from reset the integrator never moves, so u is that of the same servo
    # with K_I = 0 (the estimate and the feedback only) sample for sample; one sample outside the
    # band (e = r - F) makes x_I = T_s e, so the next u differs from K_I = 0's by -K_I T_s e; the
    # servo without the dead zone integrates from the first sample
    d = LQGServo.from_params(NOM).design(TS, ENCODER_NOISE)
    band = 0.02
    rng = np.random.default_rng(3)
    r = 5.0
    inside = [(r + rng.uniform(-band, band), 1e-3 + rng.normal(0.0, 1e-6)) for _ in range(10)]
    outside, after = (r - 0.05, 1e-3), (r - 0.01, 1e-3)
    dead = LQGSampled(d, integral_deadband_N=band)
    no_int = LQGSampled(dataclasses.replace(d, K_I=0.0))
    plain = LQGSampled(d)
    u_dead = [dead.step(r, y)[0] for y in (*inside, outside, after)]
    u_none = [no_int.step(r, y)[0] for y in (*inside, outside, after)]
    u_plain = [plain.step(r, y)[0] for y in (*inside, outside, after)]
    assert u_dead[:11] == u_none[:11]
    assert u_dead[11] - u_none[11] == pytest.approx(-d.K_I * TS * 0.05, rel=1e-6)
    assert abs(u_plain[1] - u_dead[1]) > 0  # without the band x_I moves from the first sample
    # 0 (the default) is the plain servo, bit for bit; the band at the edge holds (abs(e) <= d)
    zero = LQGSampled(d, integral_deadband_N=0.0)
    plain.reset()
    ys = [(r + x, 1e-3) for x in rng.normal(0.0, 0.05, 50)]
    assert [zero.step(r, y)[0] for y in ys] == [plain.step(r, y)[0] for y in ys]
    edge, ref = LQGSampled(d, integral_deadband_N=0.25), LQGSampled(dataclasses.replace(d, K_I=0.0))
    ys = [(4.75, 0.0), (5.0, 0.0)]  # e = 0.25 exactly on the first sample
    assert [edge.step(5.0, y)[0] for y in ys] == [ref.step(5.0, y)[0] for y in ys]


def test_the_dead_zone_comes_from_the_controller_table_and_leaves_the_linear_loop():
    ctrl = lqg_from_a_round_trip("lqg_integral_deadband_N", 0.02)
    assert ctrl.integral_deadband_N == 0.02
    assert ctrl.sampled_controller(SampledSettings()).integral_deadband_N == 0.02
    assert_same_linear_loop(LQGServo(NOM), LQGServo(NOM, integral_deadband_N=0.02))
    with pytest.raises(ValueError, match="controller.lqg_integral_deadband_N"):
        LQGServo(NOM, integral_deadband_N=-0.01)
    with pytest.raises(ValueError, match="lqg_integral_deadband_N"):
        dataclasses.replace(REAL.controller, lqg_integral_deadband_N=float("nan"))
