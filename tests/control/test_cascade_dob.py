"""The cascade with a DOB on the inner closed loop's nominal model (cascade_pi_dob): the
nominal model against python-control's inner closed loop with J = 0, the continuous loop
against python-control's transfer-function algebra, the sampled loop against
python-control's discrete closed loop on the full frictionless plant, and a run on the real
preset with the encoder and force noise."""

import dataclasses
import math

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import CONTROLLERS
from tsmdob.control.cascade import CascadePI, place_cascade_poles, reduced_shaft_model
from tsmdob.control.cascade_dob import CascadePIDOB, cascade_dob_closed_loop, inner_nominal_model
from tsmdob.control.qfilter import QFilter
from tsmdob.plant import plant_model
from tsmdob.sim import Ramp, Step
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
FRICTIONLESS = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))
W = 1000.0
#: docs/make_rig_cascade.py's design: p_pi, a pair at 1000 rad/s (zeta 0.7) and the force pole at 250 rad/s
GAINS = place_cascade_poles(reduced_shaft_model(NOM), [W * complex(-0.7, math.sqrt(0.51)),
                                                       W * complex(-0.7, -math.sqrt(0.51)), -250.0], "p_pi")
Q20 = QFilter.first_order(0.02)
FREQS = 1j * np.array([0.3, 3.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4])


def _inner_tf(M, kpw, kiw, J):
    """F/omega_ref of the PI speed loop on J theta'' + c theta' + K_th theta = b v, F = g theta,
    by python-control: theta/omega_ref = feedback(C_w G_theta, s)."""
    s = control.tf("s")
    G_theta = control.tf([M.b], [J, M.c, M.K_th])
    return M.g * control.feedback((kpw + kiw / s) * G_theta, s)


@pytest.mark.parametrize("kiw", [GAINS[3], 0.0])
def test_the_nominal_model_is_the_inner_closed_loop_without_the_shafts_inertia(kiw):
    M = reduced_shaft_model(NOM)
    kpw = GAINS[2]
    Pn = control.tf(*inner_nominal_model(NOM, (GAINS[0], 0.0, kpw, kiw)))
    ref = _inner_tf(M, kpw, kiw, 0.0)
    for s in FREQS:
        assert complex(Pn(s)) == pytest.approx(complex(ref(s)), rel=1e-9)
    # and the inner closed loop with J is close to it below the inner loop's pair
    assert abs(complex(_inner_tf(M, kpw, kiw, M.J)(30j)) / complex(Pn(30j)) - 1) < 0.05
    with pytest.raises(ValueError, match="K_Pw > 0 or K_Iw > 0"):
        inner_nominal_model(NOM, (1.0, 0.0, 0.0, 0.0))


def test_the_continuous_loop_is_python_controls_transfer_function_algebra():
    M = reduced_shaft_model(NOM)
    polys = inner_nominal_model(NOM, GAINS)
    cl = cascade_dob_closed_loop(M.plant(), GAINS, polys, Q20)
    # omega_ref = K_r r - K_y F, K_r = C/(1 - Q), K_y = (C + Q P_n^-1)/(1 - Q) (Figure 2's
    # equivalent), F = G omega_ref with G the inner loop on the shaft model
    Q, Pn, C = Q20.tf(), control.tf(*polys), control.tf([GAINS[0]], [1.0])
    G = _inner_tf(M, GAINS[2], GAINS[3], M.J)
    K_r, K_y = C / (1 - Q), (C + Q / Pn) / (1 - Q)
    for s in FREQS:
        g, kr, ky = complex(G(s)), complex(K_r(s)), complex(K_y(s))
        assert complex(cl(s)[0, 0]) == pytest.approx(kr * g / (1 + ky * g), rel=1e-7)
    ev = np.linalg.eigvals(cl.A)
    assert np.all(ev.real < 0)
    assert control.dcgain(cl)[0] == pytest.approx(1.0, rel=1e-9)
    # the closed loop's poles are the roots of 1 + K_y G over python-control's polynomials
    L = K_y * G
    char = np.polyadd(np.asarray(L.den[0][0]), np.asarray(L.num[0][0]))
    roots = np.roots(char)
    for z in roots:  # each a pole of the interconnection (which may hold more, cancelled in L)
        assert np.min(np.abs(ev - z)) < 1e-6 * max(1.0, abs(z))


def _discrete_loop(Ts, ctrl, plant=FRICTIONLESS, tau_w=0.0):
    """python-control's discrete loop: the full frictionless plant by ZOH, the speed as the
    backward difference of theta_l through the estimator's low-pass (tau_w; 0: the bare
    difference), every block by sample_system (ZOH)."""
    f = plant.tendon.segments
    P = plant_model(plant, "dynamic").linear_frictionless()
    C = np.zeros((2, P.nstates))
    C[0], C[1, 2 * f + 1] = np.asarray(P.C)[0], 1.0
    Pd = control.c2d(control.ss(P.A, P.B, C, np.zeros((2, 1)), inputs=["v_m"], outputs=["F", "th"]), Ts, "zoh")
    kpf, kif, kpw, kiw = ctrl.cascade.gains
    Nn, Dn = ctrl.nominal_polys()
    NQ, DQ = ctrl.q.polynomials()
    a = math.exp(-Ts / tau_w) if tau_w else 0.0

    def zoh(num, den, u, y):
        return control.ss(control.sample_system(control.tf(num, den), Ts, "zoh"), inputs=[u], outputs=[y])

    blocks = [control.ss(Pd, name="P"),
              control.ss(control.tf([1 - a, a - 1], [Ts, -a * Ts], Ts), inputs=["th"], outputs=["w"]),
              control.ss([], [], [], [[kpf]], Ts, inputs=["eF"], outputs=["wc"]),
              zoh([kpw, kiw], [1, 0], "ew", "v_m"),
              zoh(np.polymul(NQ, Dn), np.polymul(DQ, Nn), "F", "a"),
              zoh(NQ, DQ, "wr", "b"),
              control.summing_junction(["r", "-F"], "eF", dt=Ts),
              control.summing_junction(["wc", "-a", "b"], "wr", dt=Ts),
              control.summing_junction(["wr", "-w"], "ew", dt=Ts)]
    return control.interconnect(blocks, inputs=["r"], outputs=["F"])


def test_the_sampled_loop_equals_python_controls_discrete_closed_loop():
    ctrl = CascadePIDOB(CascadePI(*GAINS), NOM, Q20)
    Ts, n = 2e-4, 150
    st = SampledSettings(sample_time_s=Ts, encoder_counts_per_rev=0, speed_filter_time_constant_s=0.0)
    res = simulate_sampled(FRICTIONLESS, ctrl, Step(1.0), n * Ts, settings=st, coupling="dynamic", output_dt_s=Ts)
    F_sim = np.interp(np.arange(n) * Ts, res.time, res.force)
    F_ref = np.asarray(control.forced_response(_discrete_loop(Ts, ctrl), np.arange(n) * Ts, np.ones(n)).outputs)
    F_ref = F_ref.ravel()
    assert np.max(np.abs(F_ref)) > 0.9
    np.testing.assert_allclose(F_sim, F_ref, atol=2e-3 * np.max(np.abs(F_ref)))
    assert np.max(np.abs(res.d_hat)) > 0  # the DOB's estimate is recorded


def test_a_fast_q_destabilises_the_loop_the_slow_one_does_not():
    # the nominal model neglects the speed estimator's low-pass (the rig's tau_w = 0.5 ms)
    # and the inner loop's pair near 1000 rad/s: at 10 kHz a Q of 1 ms (the paper's tau, the
    # rig scenario's q_time_constant_s) or 2 ms puts a pair near 350-415 Hz outside the unit
    # circle on both frictionless presets; 5 ms and 20 ms keep every pole inside
    Ts = 1e-4
    for plant in (FRICTIONLESS, NOM.replace(friction=dataclasses.replace(NOM.friction, coulomb_coefficient=0.0))):
        for tau, stable in ((1e-3, False), (2e-3, False), (5e-3, True), (2e-2, True)):
            ctrl = CascadePIDOB(CascadePI(*GAINS), NOM, QFilter.first_order(tau))
            assert (np.max(np.abs(control.poles(_discrete_loop(Ts, ctrl, plant, 5e-4)))) < 1.0) == stable, tau
        # without the low-pass (the bare difference) the 1 ms Q is stable
        fast = CascadePIDOB(CascadePI(*GAINS), NOM, QFilter.first_order(1e-3))
        assert np.max(np.abs(control.poles(_discrete_loop(Ts, fast, plant)))) < 1.0


def test_the_cascade_with_the_dob_tracks_on_the_real_preset():
    ctrl = CascadePIDOB(CascadePI(*GAINS, speed_feedforward_rad_per_N=1 / reduced_shaft_model(NOM).g), NOM, Q20)
    st = SampledSettings(encoder_counts_per_rev=4096, noise_std_N=0.02, speed_filter_time_constant_s=5e-4)
    res = simulate_sampled(REAL, ctrl, Ramp(5.0, 0.05), 0.25, settings=st, coupling="dynamic")
    e = res.force - res.channels["reference"]
    assert np.all(np.isfinite(res.force)) and np.max(np.abs(res.force)) < 6.0
    assert np.sqrt(np.mean(e[res.time > 0.1] ** 2)) < 0.15


def test_the_registered_factory_reads_the_cascade_gains_and_the_scenarios_q():
    gains = dict(zip(("force_to_speed_proportional_gain_rad_per_Ns", "force_to_speed_integral_gain_rad_per_Ns2",
                      "speed_proportional_gain_Vs_per_rad", "speed_integral_gain_V_per_rad"), GAINS, strict=True))
    p = NOM.replace(controller=dataclasses.replace(NOM.controller, **gains))
    c = CONTROLLERS["cascade_pi_dob"].factory(p, Q20)
    assert c.cascade.gains == pytest.approx(GAINS) and c.q is Q20
    assert CONTROLLERS["cascade_pi_dob"].factory(p).q == QFilter.first_order(NOM.controller.q_time_constant_s)
    with pytest.raises(ValueError, match="controller 'cascade_pi_dob' has no option 'nominal_model'"):
        CONTROLLERS["cascade_pi_dob"].factory(p, None, nominal_model="dynamic")
    with pytest.raises(ValueError, match="controller.q must be a QFilter"):
        CascadePIDOB(CascadePI(*GAINS), NOM, 0.02)
    with pytest.raises(ValueError, match="controller.cascade must be a CascadePI"):
        CascadePIDOB(GAINS, NOM)
    with pytest.raises(ValueError, match="sampled-data loop only"):
        c.state_space()
