"""The proximal tension loop with a speed loop inside (proximal_cascade): its poles against
python-control on the design model, its gains against the force cascade's by the closed
form g / g_T, its first sample by hand, its hold on the dynamic coupling against the
capstan's closed form where proximal_pi diverges, the current-mode drive, and its errors."""

import math

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import CascadePI, ProximalCascade, ProximalTensionPI, SampledSettings
from tsmdob.control.proximal_cascade import DEFAULT_POLES, proximal_shaft_model
from tsmdob.sim.references import Ramp
from tsmdob.sim.result import SimulationError
from tsmdob.sim.sampled import simulate_sampled

REAL, NOM = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
RIG = SampledSettings(sample_time_s=1e-4, encoder_counts_per_rev=4096, speed_filter_time_constant_s=5e-4)


def _closed_loop_poles(model, gains):
    """python-control: the design model (v -> T_in, omega) under the tension P or PI and the speed P or PI."""
    kpt, kit, kpw, kiw = gains
    P = model.plant()
    P = control.ss(P.A, P.B, P.C, P.D, inputs=["v_m"], outputs=["T_in", "omega_l"], name="P")
    outer = control.tf2ss(control.tf([kpt, kit], [1.0, 0.0])) if kit else control.ss([], [], [], [[kpt]])
    inner = control.tf2ss(control.tf([kpw, kiw], [1.0, 0.0])) if kiw else control.ss([], [], [], [[kpw]])
    Co = control.ss(outer.A, outer.B, outer.C, outer.D, inputs=["e_T"], outputs=["w_ref"], name="Co")
    Ci = control.ss(inner.A, inner.B, inner.C, inner.D, inputs=["e_w"], outputs=["v_m"], name="Ci")
    sT = control.summing_junction(inputs=["T_ref", "-T_in"], output="e_T", name="sT")
    sw = control.summing_junction(inputs=["w_ref", "-omega_l"], output="e_w", name="sw")
    cl = control.interconnect([P, Co, Ci, sT, sw], inputs=["T_ref"], outputs=["T_in"])
    return np.sort_complex(cl.poles())


@pytest.mark.parametrize("drive", ["voltage", "current"])
def test_the_default_gains_place_the_default_poles_on_the_tension_model(drive):
    c = ProximalCascade.from_params(NOM).for_drive(drive)
    m = proximal_shaft_model(NOM, drive)
    # the model's output gain by hand: T_in = K rho_l theta_l on the tendon's one spring K = k / (f + 1)
    t = NOM.tendon
    K = t.youngs_modulus_Pa * t.area_m2 * t.segments / t.length_m / (t.segments + 1)
    assert m.g == pytest.approx(K * NOM.link.motor_pulley_radius_m, rel=1e-12)
    np.testing.assert_allclose(_closed_loop_poles(m, c.gains), np.sort_complex(np.array(DEFAULT_POLES)), rtol=1e-8)
    assert c.tension_feedforward_rad_per_N == pytest.approx(1.0 / m.g, rel=1e-12)


def test_the_speed_gains_are_the_force_cascades_and_the_tension_gains_scale_by_g_over_g_T():
    # the characteristic polynomial has g K_Pt where the force cascade has g K_Pf: same speed loop,
    # outer gains in the ratio of the output gains (distal g = e^-lambda (rho_r/h) K rho_l, g_T = K rho_l)
    prox = ProximalCascade.by_pole_placement(NOM, DEFAULT_POLES, "pi_p")
    force = CascadePI.by_pole_placement(NOM, DEFAULT_POLES, "pi_p")
    ratio = math.exp(-NOM.friction_exponent) * NOM.link.force_per_tension
    assert prox.speed_kp_Vs_per_rad == pytest.approx(force.speed_kp_Vs_per_rad, rel=1e-12)
    assert prox.tension_kp_rad_per_Ns == pytest.approx(force.force_kp_rad_per_Ns * ratio, rel=1e-9)
    assert prox.tension_ki_rad_per_Ns2 == pytest.approx(force.force_ki_rad_per_Ns2 * ratio, rel=1e-9)


def test_the_first_samples_by_hand():
    c = ProximalCascade.from_params(NOM)
    s = c.sampled_controller(SampledSettings(sample_time_s=1e-4, method="zoh"))
    kpt, kit, kpw, _ = c.gains
    Ts = 1e-4
    # sample 0: no previous reference, so no branch (s = 0) and no rate: T_ref = (h / rho_r) r
    u0, d0 = s.step(1.0, [0.5, 0.2])
    t_ref0 = 1.0 / NOM.link.force_per_tension
    assert s.last_tension_reference_N == pytest.approx(t_ref0, rel=1e-12)
    assert u0 == pytest.approx(kpw * (kpt * (t_ref0 - 0.5) - 0.2), rel=1e-12) and d0 == 0.0
    # sample 1: r rises by 2 N, 40 transition widths: the pulling branch, T_ref = (h / rho_r) r exp(lambda_n);
    # ZOH's PI: the integrator adds K_It T_s e_T(0) to the speed command; the rate feedforward K_fft dT_ref/dt
    u1, _ = s.step(3.0, [1.0, -0.1])
    t_ref1 = 3.0 / NOM.link.force_per_tension * math.exp(NOM.friction_exponent)
    assert s.last_tension_reference_N == pytest.approx(t_ref1, rel=1e-12)
    w_ref = kpt * (t_ref1 - 1.0) + kit * Ts * (t_ref0 - 0.5) + c.tension_feedforward_rad_per_N * (t_ref1 - t_ref0) / Ts
    assert u1 == pytest.approx(kpw * (w_ref + 0.1), rel=1e-9)
    s.reset()
    assert s.step(1.0, [0.5, 0.2])[0] == pytest.approx(u0, rel=1e-15)


def _hold(ctrl, step_s=1e-6, duration_s=0.3):
    res = simulate_sampled(REAL, ctrl, Ramp(5.0, 0.1), duration_s, settings=RIG, coupling="dynamic", step_s=step_s,
                           nominal=NOM)
    late = res.channels["time"] > 0.2
    return {k: res.channels[k][late] for k in ("force", "tension_in", "reference")}


def test_on_the_dynamic_coupling_it_holds_the_capstan_models_tension_where_proximal_pi_diverges():
    # README, "Force control without a distal sensor": proximal_pi's 200 Hz tension loop diverges on the
    # dynamic coupling (the motor's inertia on the tendon spring)
    with pytest.raises(SimulationError):
        _hold(ProximalTensionPI.by_bandwidth(NOM, 200.0))
    h = _hold(ProximalCascade.from_params(NOM))
    # T_ref on the pulling branch after the ramp, (A16) with the nominal lambda: the mean of T_in holds it
    # (the encoder's counts and the sticking chain leave a hunt of some tenths of a newton about it)
    t_ref = 5.0 / NOM.link.force_per_tension * math.exp(NOM.friction_exponent)
    assert np.mean(h["tension_in"]) == pytest.approx(t_ref, abs=0.02)
    assert 0.5 * np.ptp(h["tension_in"]) < 1.0
    # the distal force carries the capstan model's error: between the plant's branches for this T_in
    f_of = t_ref * REAL.link.force_per_tension
    lo, hi = f_of * math.exp(-REAL.friction_exponent), f_of * math.exp(REAL.friction_exponent)
    assert lo < np.mean(h["force"]) < hi and np.mean(h["force"]) > 5.0


def test_the_current_mode_drive_runs_the_loop_it_was_placed_for():
    c = ProximalCascade.from_params(NOM)
    cur = c.for_drive("current")
    assert cur.speed_kp_Vs_per_rad != c.speed_kp_Vs_per_rad  # A s/rad, placed on the current-mode model
    # the sampled form with a current-mode drive runs those gains (the speed P is the inner block's feedthrough)
    inner = c.sampled_controller(SampledSettings(sample_time_s=1e-4, drive="current")).cascade.inner
    assert inner[3][0, 0] == pytest.approx(cur.speed_kp_Vs_per_rad, rel=1e-12)
    inner_v = c.sampled_controller(SampledSettings(sample_time_s=1e-4)).cascade.inner
    assert inner_v[3][0, 0] == pytest.approx(c.speed_kp_Vs_per_rad, rel=1e-12)
    # gains the user set are used as given, on any drive
    own = ProximalCascade(*c.gains, c.tension_feedforward_rad_per_N, c.model)
    assert own.for_drive("current") is own
    # a placement in another structure is placed again in that structure (p_pi: the outer loop a P)
    pp = ProximalCascade.by_pole_placement(NOM, [-900 + 900j, -900 - 900j, -300.0], "p_pi").for_drive("current")
    assert pp.tension_ki_rad_per_Ns2 == 0.0 and pp.speed_ki_V_per_rad > 0.0
    np.testing.assert_allclose(_closed_loop_poles(proximal_shaft_model(NOM, "current"), pp.gains),
                               np.sort_complex(np.array([-900 + 900j, -900 - 900j, -300.0])), rtol=1e-8)


def test_bad_input_names_the_field():
    m = ProximalCascade.from_params(NOM).model
    with pytest.raises(ValueError, match="speed_proportional_gain_Vs_per_rad"):
        ProximalCascade(0.01, 1.0, 0.0, 0.0, 0.0, m)
    with pytest.raises(ValueError, match="tension_to_speed_integral_gain_rad_per_Ns2"):
        ProximalCascade(0.01, -1.0, 5.0, 0.0, 0.0, m)
    with pytest.raises(ValueError, match="needs a tension loop"):
        ProximalCascade(0.0, 0.0, 5.0, 0.0, 0.0, m)
    with pytest.raises(ValueError, match="has no option 'bandwidth'"):
        ProximalCascade.from_params(NOM, bandwidth=3.0)
    with pytest.raises(ValueError, match="sampled-data loop only"):
        ProximalCascade.from_params(NOM).state_space()
