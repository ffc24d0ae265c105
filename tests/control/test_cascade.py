"""The velocity cascade (cascade_pi): pole placement and its loop against python-control,
the sampled loop against python-control's discrete closed loop, the sampled cascade
converging to the continuous-speed one as T_s shrinks, and a dynamic-coupling run with
the encoder and force noise that tracks."""

import dataclasses

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import CONTROLLERS, controller_from_name
from tsmdob.control.cascade import CascadePI, cascade_closed_loop, place_cascade_poles, reduced_shaft_model
from tsmdob.params.toml_io import params_from_dict, params_to_dict
from tsmdob.plant import plant_model
from tsmdob.sim import Step
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
FRICTIONLESS = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))
POLES = [-150 + 100j, -150 - 100j, -300.0, -420.0]
#: type 1 (proportional outer loop): a well-damped speed pair at 1000 rad/s, the force pole at 200 rad/s
POLES3 = [1000 * (-0.7 + 0.71414j), 1000 * (-0.7 - 0.71414j), -200.0]


def _force_and_speed(P, f):
    """The linear frictionless plant with outputs (F_ext, omega_l)."""
    C = np.zeros((2, P.nstates))
    C[0] = np.asarray(P.C)[0]
    C[1, 2 * f + 2] = 1.0
    return control.ss(P.A, P.B, C, np.zeros((2, 1)))


def test_pole_placement_puts_the_design_models_poles_where_asked():
    M = reduced_shaft_model(NOM)
    kpf, kif, kpw, kiw = place_cascade_poles(M, POLES)
    assert min(kpf, kif, kpw, kiw) > 0
    # the loop closed by python-control's transfer-function algebra, written apart from
    # cascade_closed_loop: 1 + C_w P_w + C_f C_w P_F = 0
    s = control.tf("s")
    P_F = control.tf([M.g * M.b], [M.J, M.c, M.K_th])
    P_w = control.tf([M.b, 0.0], [M.J, M.c, M.K_th])
    C_f, C_w = kpf + kif / s, kpw + kiw / s
    L = control.minreal(C_w * P_w + C_f * C_w * P_F, verbose=False)
    char = np.polyadd(np.asarray(L.den[0][0]), np.asarray(L.num[0][0]))
    np.testing.assert_allclose(np.sort_complex(np.roots(char)), np.sort_complex(POLES), rtol=1e-6)
    # and the interconnected state space has the same poles
    cl = cascade_closed_loop(M.plant(), (kpf, kif, kpw, kiw))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(cl.A)), np.sort_complex(POLES), rtol=1e-6)
    # with a unity DC gain from r to F (the outer integrator)
    assert control.dcgain(cl)[0] == pytest.approx(1.0, rel=1e-9)


def test_three_poles_give_a_proportional_outer_loop():
    M = reduced_shaft_model(NOM)
    kpf, kif, kpw, kiw = place_cascade_poles(M, POLES3)
    assert kif == 0.0 and min(kpf, kpw, kiw) > 0
    cl = cascade_closed_loop(M.plant(), (kpf, kif, kpw, kiw))
    ev = np.linalg.eigvals(cl.A)
    ev = ev[np.abs(ev) > 1e-6]  # the outer integrator's state is unused (K_If = 0): a pole at 0 it cannot move
    np.testing.assert_allclose(np.sort_complex(ev), np.sort_complex(POLES3), rtol=1e-6)
    assert abs(cl(1e-6j)[0, 0]) == pytest.approx(1.0, rel=1e-6)  # type 1: unity at DC
    # the binomial (s + w0)^3 needs the force pole below a quarter of the speed pair's: refused
    with pytest.raises(ValueError, match="no positive cascade gains"):
        place_cascade_poles(M, [-600.0] * 3)


def test_a_proportional_inner_loop_places_three_poles_uniquely():
    M = reduced_shaft_model(NOM)
    poles = [-300.0, -300.0, -300.0]
    kpf, kif, kpw, kiw = place_cascade_poles(M, poles, "pi_p")
    assert kiw == 0.0 and min(kpf, kif, kpw) > 0
    # python-control's transfer-function algebra: 1 + K_Pw P_w + C_f K_Pw P_F = 0
    s = control.tf("s")
    P_F = control.tf([M.g * M.b], [M.J, M.c, M.K_th])
    P_w = control.tf([M.b, 0.0], [M.J, M.c, M.K_th])
    L = control.minreal(kpw * P_w + (kpf + kif / s) * kpw * P_F, verbose=False)
    char = np.polyadd(np.asarray(L.den[0][0]), np.asarray(L.num[0][0]))
    np.testing.assert_allclose(char / char[0], np.poly(poles), rtol=1e-7)
    with pytest.raises(ValueError, match="structure 'pi_p' places 3 poles"):
        place_cascade_poles(M, POLES, "pi_p")
    with pytest.raises(ValueError, match="structure"):
        place_cascade_poles(M, poles, "pid")


def test_the_current_drive_model_has_no_back_emf_damping():
    v_model, i_model = reduced_shaft_model(NOM), reduced_shaft_model(NOM, "current")
    m = NOM.motor
    kt = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    assert i_model.b == pytest.approx(kt) and i_model.c == m.damping_Nms_per_rad
    assert v_model.b == pytest.approx(kt / m.resistance_ohm)
    assert v_model.c == pytest.approx(m.damping_Nms_per_rad + kt * m.gear_ratio * m.back_emf_constant_Vs_per_rad
                                      / m.resistance_ohm)
    cl = cascade_closed_loop(i_model.plant(), place_cascade_poles(i_model, POLES))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(cl.A)), np.sort_complex(POLES), rtol=1e-6)
    with pytest.raises(ValueError, match="drive"):
        reduced_shaft_model(NOM, "torque")


def test_pole_placement_refuses_what_it_cannot_place():
    M = reduced_shaft_model(NOM)
    with pytest.raises(ValueError, match="left half plane"):
        place_cascade_poles(M, [-100, -100, -100, 5.0])
    with pytest.raises(ValueError, match="conjugate"):
        place_cascade_poles(M, [-100 + 5j, -100, -100, -100])
    with pytest.raises(ValueError, match="no positive cascade gains"):
        place_cascade_poles(M, [-1.0, -1.0, -1.0, -1.0])  # slower than the open loop's damping


def test_the_cascade_damps_the_motor_on_tendon_mode_of_the_full_linear_model():
    # the frictionless 20-segment chain with the shaft: a 33 Hz mode with damping 0.08 in
    # open loop; the cascade designed on the nominal plant's 2-state model makes every
    # slow pole (below 10 kHz) of the real plant's loop well damped
    P = plant_model(REAL, "dynamic").linear_frictionless()
    ev = np.linalg.eigvals(cascade_closed_loop(_force_and_speed(P, REAL.tendon.segments),
                                               place_cascade_poles(reduced_shaft_model(NOM), POLES)).A)
    slow = ev[np.abs(ev) < 2 * np.pi * 1e4]
    assert len(slow) == 5  # four of the design and the armature's
    assert np.all(-slow.real / np.abs(slow) > 0.5)


def _discrete_loop(Ts, gains, plant=FRICTIONLESS, tau_w=0.0):
    """python-control's discrete closed loop: the frictionless full plant by ZOH at T_s, the
    speed as the backward difference of theta_l through the estimator's low-pass, the
    cascade's PIs by ZOH; input r, output F_ext."""
    f = plant.tendon.segments
    P = plant_model(plant, "dynamic").linear_frictionless()
    C = np.zeros((2, P.nstates))
    C[0] = np.asarray(P.C)[0]
    C[1, 2 * f + 1] = 1.0
    Pd = control.c2d(control.ss(P.A, P.B, C, np.zeros((2, 1)), inputs=["v_m"], outputs=["F", "th"]), Ts, "zoh")
    kpf, kif, kpw, kiw = gains
    a = np.exp(-Ts / tau_w) if tau_w else 0.0
    # (1 - a)(1 - z^-1) / (T_s (1 - a z^-1))
    diff = control.ss(control.tf([(1 - a), -(1 - a)], [Ts, -a * Ts], Ts))
    Co = control.sample_system(control.tf([kpf, kif], [1, 0]), Ts, "zoh")
    Ci = control.sample_system(control.tf([kpw, kiw], [1, 0]), Ts, "zoh")
    blocks = [control.ss(Pd, name="P"),
              control.ss(diff, inputs=["th"], outputs=["w"], name="D"),
              control.ss(Co, inputs=["eF"], outputs=["wr"], name="Co"),
              control.ss(Ci, inputs=["ew"], outputs=["v_m"], name="Ci"),
              control.summing_junction(["r", "-F"], "eF", dt=Ts), control.summing_junction(["wr", "-w"], "ew", dt=Ts)]
    return control.interconnect(blocks, inputs=["r"], outputs=["F"])


def _linear_discrete_step(Ts, gains, n, r=1.0):
    cl = _discrete_loop(Ts, gains)
    return np.asarray(control.forced_response(cl, np.arange(n) * Ts, r * np.ones(n)).outputs).ravel()


def test_the_readme_design_is_stable_in_the_discrete_linear_loop_of_both_presets():
    # docs/make_rig_cascade.py's design, at 10 kHz with its 0.5 ms speed filter, on the
    # frictionless 20-segment chain with the shaft: every pole inside the unit circle but
    # the unused outer integrator's (K_If = 0: z = 1, neither driven nor seen); the same
    # gains with a 5 times stiffer inner loop are unstable (near 750 Hz, the filter's lag)
    z = 0.7
    poles = [1000 * complex(-z, np.sqrt(1 - z * z)), 1000 * complex(-z, -np.sqrt(1 - z * z)), -250.0]
    gains = place_cascade_poles(reduced_shaft_model(NOM), poles, "p_pi")
    for p in (REAL, NOM):
        plant = p.replace(friction=dataclasses.replace(p.friction, coulomb_coefficient=0.0))
        z_cl = control.poles(_discrete_loop(1e-4, gains, plant, 5e-4))
        # the unused integrator's z = 1 is there unless python-control realises the outer PI
        # minimally (it does with slycot installed, the [hinf] extra)
        assert np.sum(np.abs(z_cl - 1.0) < 1e-9) <= 1
        assert np.max(np.abs(z_cl[np.abs(z_cl - 1.0) > 1e-9])) < 1.0
    kpf, kif, kpw, kiw = gains
    assert np.max(np.abs(control.poles(_discrete_loop(1e-4, (kpf, kif, 5 * kpw, kiw), FRICTIONLESS, 5e-4)))) > 1.0


def _sampled_force(Ts, gains, duration_s, r=1.0):
    st = SampledSettings(sample_time_s=Ts, encoder_counts_per_rev=0, speed_filter_time_constant_s=0.0)
    res = simulate_sampled(FRICTIONLESS, CascadePI(*gains), Step(r), duration_s, settings=st,
                           coupling="dynamic", output_dt_s=Ts)
    k = np.arange(int(round(duration_s / Ts)))
    return np.interp(k * Ts, res.time, res.force), res


def test_the_sampled_loop_equals_python_controls_discrete_closed_loop():
    gains = place_cascade_poles(reduced_shaft_model(NOM), POLES)
    Ts, n = 2e-4, 100
    F_sim, _ = _sampled_force(Ts, gains, n * Ts)
    F_ref = _linear_discrete_step(Ts, gains, n)
    assert np.max(np.abs(F_ref)) > 0.9  # the step got going
    np.testing.assert_allclose(F_sim, F_ref, atol=2e-3 * np.max(np.abs(F_ref)))


def test_the_sampled_cascade_converges_to_the_continuous_speed_one():
    gains = place_cascade_poles(reduced_shaft_model(NOM), POLES)
    f = REAL.tendon.segments
    P = _force_and_speed(plant_model(FRICTIONLESS, "dynamic").linear_frictionless(), f)
    cl = cascade_closed_loop(P, gains)
    T = 0.03
    errors = []
    for Ts in (4e-4, 2e-4, 1e-4):
        F_sim, _ = _sampled_force(Ts, gains, T)
        t = np.arange(len(F_sim)) * Ts
        F_ct = np.asarray(control.forced_response(cl, t, np.ones_like(t)).outputs)[0]
        errors.append(np.max(np.abs(F_sim - F_ct)))
    # the sample-and-hold and the difference each lag by about T_s/2: first order in T_s
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.35)
    assert errors[2] < 0.05


def test_a_dynamic_coupling_run_with_encoder_and_noise_tracks():
    # Table 4's PI diverges on this plant (README); the cascade, designed on the nominal
    # plant, tracks the reproduce reference on the real one with a 4096-count encoder and
    # 0.02 N of force noise, and its reference-rate feedforward is what makes it track
    st = SampledSettings(sample_time_s=1e-4, encoder_counts_per_rev=4096, speed_filter_time_constant_s=2e-4,
                         noise_std_N=0.02)
    rms = {}
    for ff in (True, False):
        ctrl = CascadePI.by_pole_placement(NOM, POLES3, feedforward=ff)
        res = simulate_sampled(REAL, ctrl, tsmdob.sim.references.paper_demo_reference(), 0.3, settings=st,
                               coupling="dynamic")
        e = res.force - res.channels["reference"]
        late = res.time > 0.15  # the sine
        rms[ff] = np.sqrt(np.mean(e[late] ** 2))
        assert np.max(np.abs(res.voltage)) < 24.0
    assert rms[True] < 0.2
    assert rms[True] < 0.6 * rms[False]


def test_the_gains_come_from_controller_params_and_toml():
    gains = dict(force_to_speed_proportional_gain_rad_per_Ns=0.1, force_to_speed_integral_gain_rad_per_Ns2=20.0,
                 speed_proportional_gain_Vs_per_rad=19.0, speed_integral_gain_V_per_rad=1400.0,
                 speed_feedforward_rad_per_N=6e-4)
    p = NOM.replace(controller=dataclasses.replace(NOM.controller, **gains))
    c = controller_from_name("cascade_pi", p)
    assert c.gains == (0.1, 20.0, 19.0, 1400.0) and c.speed_feedforward_rad_per_N == 6e-4
    assert "cascade_pi" in CONTROLLERS
    d = params_to_dict(p)
    assert d["controller"]["speed_integral_gain_V_per_rad"] == 1400.0
    assert params_from_dict(d).controller == p.controller
    assert "speed_integral_gain_V_per_rad" not in params_to_dict(NOM)["controller"]  # unset: not written
    with pytest.raises(ValueError, match="controller.speed_proportional_gain_Vs_per_rad.*-1"):
        dataclasses.replace(NOM.controller, speed_proportional_gain_Vs_per_rad=-1.0)
    with pytest.raises(ValueError, match="sampled-data loop only"):
        c.state_space()
