"""The certificates of the rig's structures (issue 23 item 5), against python-control.

The plant of every check here is the test's own state space of the dynamic model, written
from (1) and (2) with the tendon as one spring K = k/(f + 1) (T_in = rho_l K theta_l,
F_ext = e^-lambda (rho_r/h) T_in), and checked first against python-control's modal
truncation of the full linear chain. The closed loops are python-control interconnections
of the controllers' blocks (PI, the speed filter, the DOB's Q and Q/P_n, the amplifier's
PI); their poles are the reference for the characteristic polynomials."""

import math

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control.cascade import CascadePI, cascade_feedback
from tsmdob.control.cascade_dob import CascadePIDOB, cascade_dob_feedback
from tsmdob.control.discrete import SampledSettings
from tsmdob.control.lqg import LQGServo, lqg_design_model
from tsmdob.control.plant_tf import dynamic_model_outputs
from tsmdob.control.qfilter import QFilter
from tsmdob.robust.certify import Certificate, motor_extras
from tsmdob.robust.structures import box_plants, certify_measurement_loop, not_applicable, sampled_check, with_drive
from tsmdob.robust.uncertainty import PhysicalUncertainty
from tsmdob.scenario.analysis import controller_certificate, scenario_certificates
from tsmdob.scenario.config import load_scenario

REAL, NOM = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
#: docs/examples/rig_cascade.toml's gains (K_Pf, K_If, K_Pw, K_Iw) and speed filter tau_w = 0.5 ms
RIG = (0.21697588283890448, 0.0, 39.90591836734694, 19110.0373955232)
TAU_W = 5e-4


def physical_ss(p):
    """(1), (2): states (i_a, theta_l, omega_l), input v_m, outputs (F_ext, theta_l, omega_l, i_a)."""
    m, ln = p.motor, p.link
    K = p.tendon.segment_stiffness_N_per_m / (p.tendon.segments + 1)
    kt = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    A = [[-m.resistance_ohm / m.inductance_H, 0.0, -m.back_emf_constant_Vs_per_rad * m.gear_ratio / m.inductance_H],
         [0.0, 0.0, 1.0],
         [kt / m.inertia_kg_m2, -ln.motor_pulley_radius_m ** 2 * K / m.inertia_kg_m2,
          -m.damping_Nms_per_rad / m.inertia_kg_m2]]
    g = math.exp(-p.friction_exponent) * ln.joint_pulley_radius_m / ln.contact_length_m * K * ln.motor_pulley_radius_m
    C = [[0.0, g, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
    return control.ss(A, [[1.0 / m.inductance_H], [0.0], [0.0]], C, np.zeros((4, 1)), inputs=["v_m"],
                      outputs=["F_ext", "theta_l", "omega_l", "i_a"], name="P")


def block(num, den, u, y, name):
    if len(den) == 1:
        return control.ss([], [], [], [[num[0] / den[0]]], inputs=[u], outputs=[y], name=name)
    s = control.tf2ss(control.tf(num, den))
    return control.ss(s.A, s.B, s.C, s.D, inputs=[u], outputs=[y], name=name)


def pi_block(kp, ki, u, y, name):
    return block([kp, ki], [1.0, 0.0], u, y, name) if ki else block([kp], [1.0], u, y, name)


def cascade_poles(p, gains, tau, q=None, polys=None, amplifier=None):
    """Poles of the python-control interconnection of the cascade (with the DOB for ``q``)."""
    kpf, kif, kpw, kiw = gains
    out = "i_cmd" if amplifier else "v_m"
    blocks = [physical_ss(p), pi_block(kpf, kif, "e_F", "w_c", "Co"), pi_block(kpw, kiw, "e_w", out, "Ci"),
              block([1.0], [tau, 1.0], "omega_l", "w_hat", "Fw"),
              control.summing_junction(inputs=["r", "-F_ext"], output="e_F", name="sF"),
              control.summing_junction(inputs=["w_ref", "-w_hat"], output="e_w", name="sw")]
    if q is None:
        blocks.append(control.summing_junction(inputs=["w_c"], output="w_ref", name="sr"))
    else:
        NQ, DQ = q.polynomials()
        Nn, Dn = polys
        blocks += [block(np.polymul(NQ, Dn), np.polymul(DQ, Nn), "F_ext", "a", "F1"), block(NQ, DQ, "w_ref", "b", "F2"),
                   control.summing_junction(inputs=["a", "-b"], output="d_hat", name="sd"),
                   control.summing_junction(inputs=["w_c", "-d_hat"], output="w_ref", name="sr")]
    if amplifier:
        blocks += [pi_block(*amplifier, "e_i", "v_m", "Amp"),
                   control.summing_junction(inputs=["i_cmd", "-i_a"], output="e_i", name="si")]
    return control.interconnect(blocks, inputs=["r"], outputs=["F_ext"], check_unused=False).poles()


def char_roots(p, outputs, nums, den):
    D, N = dynamic_model_outputs(p)
    ch = np.polymul(D, den)
    for o, n in zip(outputs, nums, strict=True):
        ch = np.polyadd(ch, np.polymul(N[o], n))
    return np.roots(ch)


def same_roots(a, b, rtol=1e-6):
    a, b = np.sort_complex(np.asarray(a)), np.sort_complex(np.asarray(b))
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=rtol, atol=1e-6 * np.max(np.abs(b)))


def box():
    unc = PhysicalUncertainty.around(REAL, NOM, margin=0.1)
    return unc, motor_extras(REAL, NOM, margin=0.1)


def some_plants():
    unc, ex = box()
    return [REAL, NOM, *box_plants(unc, ex, 3, seed=4)[-3:]]


@pytest.mark.parametrize("p", [REAL, NOM])
def test_the_dynamic_models_outputs_are_the_slow_modes_of_the_linear_chain(p):
    # python-control's modal truncation of plant_model(p, "dynamic").linear_frictionless():
    # outputs F_ext times e^-lambda and theta_l, its three slow modes kept
    M = control.ss2tf(lqg_design_model(p))
    D, N = dynamic_model_outputs(p)
    for w in (1.0, 30.0, 200.0, 1000.0):  # the chain's mass shows above (0.7 % at 5000 rad/s)
        s = 1j * w
        for k, name in enumerate(("force_N", "motor_angle_rad")):
            assert np.polyval(N[name], s) / np.polyval(D, s) == pytest.approx(M(s)[k, 0], rel=2e-3), (name, w)
    # the third output, i_a, against the test's own state space
    G = physical_ss(p)
    for s in (3j, 300j):
        assert np.polyval(N["current_A"], s) / np.polyval(D, s) == pytest.approx(G(s)[3, 0], rel=1e-9)
    # the motor-on-tendon pair of the issue: -16 +/- 209j rad/s on the real preset
    if p is REAL:
        pair = [r for r in np.roots(D) if r.imag > 0][0]
        assert pair == pytest.approx(-16.2 + 208.6j, abs=0.5)


@pytest.mark.parametrize("p", some_plants())
@pytest.mark.parametrize("gains,tau", [(RIG, TAU_W), ((0.3, 20.0, 10.0, 4000.0), 2e-4), ((0.2, 0.0, 5.0, 0.0), 0.0)])
def test_the_cascades_characteristic_polynomial_has_the_interconnections_poles(p, gains, tau):
    nums, den = cascade_feedback(gains, tau)
    want = cascade_poles(p, gains, tau if tau > 0 else 1e-12)
    got = char_roots(p, ("force_N", "motor_angle_rad"), nums, den)
    if tau == 0.0:  # the test's filter at 1e-12 s: one far pole more
        want = want[np.abs(want) < 1e9]
    same_roots(got, want)


@pytest.mark.parametrize("p", some_plants()[:3])
@pytest.mark.parametrize("q", [QFilter.first_order(0.005), QFilter.binomial(2, 1, 0.02)])
def test_the_dob_cascades_characteristic_polynomial_has_the_interconnections_poles(p, q):
    ctrl = CascadePIDOB(CascadePI(*RIG), NOM, q)
    nums, den = cascade_dob_feedback(RIG, ctrl.nominal_polys(), q, TAU_W)
    same_roots(char_roots(p, ("force_N", "motor_angle_rad"), nums, den),
               cascade_poles(p, RIG, TAU_W, q, ctrl.nominal_polys()))


@pytest.mark.parametrize("p", some_plants()[:3])
def test_a_current_mode_drive_puts_the_amplifiers_pi_in_the_loop(p):
    # the current-mode cascade of docs/make_rig_cascade_current.py's kind (gains in A per rad/s),
    # the amplifier's PI K_p = w_c L, K_i = w_c R at 2 kHz on the nominal's L_a, R_a
    w = 2 * math.pi * 2000.0
    amp = (w * NOM.motor.inductance_H, w * NOM.motor.resistance_ohm)
    c = CascadePI.by_pole_placement(NOM, [-700 + 700j, -700 - 700j, -250.0], "p_pi", drive="current")
    loop = c.loop(SampledSettings(speed_filter_time_constant_s=TAU_W))
    outs, nums, den = with_drive(loop.outputs, loop.numerators, loop.denominator, "current", amp)
    assert outs == ["force_N", "motor_angle_rad", "current_A"]
    same_roots(char_roots(p, outs, nums, den), cascade_poles(p, c.gains, TAU_W, amplifier=amp))


def test_a_gain_that_destabilises_the_motor_on_tendon_mode_is_refused():
    # an inner integral gain with too little proportional speed gain: python-control's
    # closed loop on the real preset has the motor-on-tendon pair in the right half plane
    gains = (0.5, 0.0, 0.1, 100.0)
    po = cascade_poles(REAL, gains, TAU_W)
    bad = po[po.real > 0]
    assert len(bad) == 2 and np.all(np.abs(np.abs(bad) - 210.0) < 60.0)  # near the 209 rad/s mode
    unc, ex = box()
    cert = certify_measurement_loop(CascadePI(*gains).loop(SampledSettings(speed_filter_time_constant_s=TAU_W)),
                                    unc, ex, NOM)
    assert not cert.ok and cert.status == "not certified"
    assert cert.conditions == {"nominal_stable": False, "robustly_stable": False,
                               "stable_at_physical_vertices": False}
    # the same gains' force-only counterpart, Table 4's PI, fails on the dynamic model too (README)
    scn = load_scenario("docs/examples/rig_cascade.toml")
    assert not controller_certificate(scn, tsmdob.control.PI(0.1, 1000.0), "dynamic").ok


def test_the_shipped_rig_cascade_is_honestly_not_certified():
    # docs/examples/rig_cascade.toml: stable on its nominal and at every vertex of the physical
    # box (python-control on a few of them below), but the coefficient box, which treats the
    # coefficients as independent, holds unstable members: not certified
    scn = load_scenario("docs/examples/rig_cascade.toml")
    cert = controller_certificate(scn, scn.controllers()["cascade_pi"], "dynamic")
    assert cert.method == "edge_theorem" and cert.status == "not certified"
    assert cert.conditions == {"nominal_stable": True, "robustly_stable": False, "stable_at_physical_vertices": True}
    assert "continuous equivalent" in cert.equivalent
    unc, ex = box()
    for p in box_plants(unc, ex, 0)[::1023]:
        assert np.max(cascade_poles(p, RIG, TAU_W).real) < 0
    assert controller_certificate(scn, scn.controllers()["cascade_pi"], "first_order").status == "not applicable"


def test_a_robust_cascade_is_certified():
    # slower poles (a pair at 300 rad/s, a real one at 60 rad/s) leave room for the box
    c = CascadePI.by_pole_placement(NOM, [-300 + 300j, -300 - 300j, -60.0], "p_pi")
    unc, ex = box()
    cert = certify_measurement_loop(c.loop(SampledSettings(speed_filter_time_constant_s=TAU_W)), unc, ex, NOM)
    assert cert.ok and cert.status == "certified", cert.message
    for p in box_plants(unc, ex, 5, seed=1)[-5:]:
        assert np.max(cascade_poles(p, c.gains, TAU_W).real) < 0


def test_the_dob_cascade_gets_theorem_1_on_its_part_and_the_whole_loop():
    scn = load_scenario("docs/examples/rig_structures.toml")
    cert = controller_certificate(scn, scn.controllers()["cascade_pi_dob"], "dynamic")
    assert cert.method == "edge_theorem+theorem1"
    assert {k for k in cert.conditions if k.startswith("dob_")} == {
        "dob_assumption1", "dob_nominal_stable", "dob_minimum_phase", "dob_q_admissible",
        "dob_fast_polynomial_stable", "dob_robustly_stable"}
    assert all(v for k, v in cert.conditions.items() if k.startswith("dob_"))  # Q at 50 ms
    assert cert.status == "not certified" and not cert.conditions["robustly_stable"]


def _lqg_radius(p, K):
    """The largest |z| of python-control's discrete closed loop (ZOH plant, the servo's feedback)."""
    G = physical_ss(p)
    Pd = control.c2d(control.ss(G.A, G.B, np.asarray(G.C)[:2], np.zeros((2, 1))), K.dt, "zoh")
    cl = control.feedback(Pd, K, sign=1)
    return float(np.max(np.abs(cl.poles())))


def test_lqg_is_checked_on_plants_and_never_certified():
    settings = SampledSettings(encoder_counts_per_rev=4096)
    loop = LQGServo.from_params(NOM).loop(settings)
    unc, ex = box()
    corners = box_plants(unc, ex, 0)
    # the high-gain corner (n_g, eta, K_t at their tops): python-control finds it unstable
    hot = [p for p in corners if p.motor.gear_ratio == max(c.motor.gear_ratio for c in corners)
           and p.motor.efficiency == max(c.motor.efficiency for c in corners)
           and p.motor.torque_constant_Nm_per_A == max(c.motor.torque_constant_Nm_per_A for c in corners)]
    radii = [_lqg_radius(p, loop.discrete) for p in hot[:8]]
    verdict = sampled_check(loop, hot[:8])
    assert verdict.conditions["stable_on_checked_plants"] == (max(radii) < 1.0)
    assert f"largest |z| = {max(radii):.6f}" in verdict.message
    assert verdict.largest_abs_z == pytest.approx(max(radii), rel=1e-9)  # the field, not only the message
    assert verdict.to_dict()["largest_abs_z"] == verdict.largest_abs_z
    nom = sampled_check(loop, [NOM, REAL])
    assert nom.conditions["stable_on_checked_plants"] and max(_lqg_radius(p, loop.discrete) for p in (NOM, REAL)) < 1
    for v in (verdict, nom):
        assert not v.ok and v.method == "sampled_check"
        assert v.status == f"not certified: checked on {v.plants_checked} plants"
        assert v.message.startswith("not certified: checked on") and v.to_dict()["status"] == v.status
    with pytest.raises(ValueError, match="certifies nothing"):
        Certificate(True, "dynamic", {}, "", "sampled_check", plants_checked=3)


@pytest.mark.slow
def test_the_rig_structures_scenario_reports_every_structure():
    scn = load_scenario("docs/examples/rig_structures.toml")
    certs = scenario_certificates(scn)
    assert set(certs) == {"cascade_pi", "lqg", "cascade_pi_dob"}
    for per in certs.values():
        assert [per[m]["status"] for m in ("first_order", "compliance_aware")] == ["not applicable"] * 2
        assert per["dynamic"]["status"] != "certified" or per["dynamic"]["method"] != "sampled_check"
    assert certs["lqg"]["dynamic"]["status"].startswith("not certified: checked on ")
    assert not_applicable("first_order", ("force_N", "motor_angle_rad")).method == "not_applicable"
