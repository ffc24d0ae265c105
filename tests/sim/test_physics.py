"""The engine against independent references: the exact discrete-chain capstan
ratio, the frictionless chain's linear modal solution, energy balance, python-control
for linear loops, and tight solve_ivp runs of the numpy right-hand side."""

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import tsmdob
from tsmdob.control import first_order_plant, pi_controller
from tsmdob.sim import PI, PIDOB, OpenLoop, PiecewiseLinear, Step, paper_demo_reference, simulate
from tsmdob.sim.ivp import simulate_ivp

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def _frictionless(p):
    return p.replace(friction=dataclasses.replace(p.friction, coulomb_coefficient=0.0))


# ---- quasi-static capstan ---------------------------------------------------------
def _discrete_ratio(p, direction):
    # Static balance of segment i while all slide (z_i = -mu pulling, +mu loosening):
    #   T_i - T_{i-1} = z_i (phi/2)(T_{i-1} + T_i)
    # => T_i / T_{i-1} = (1 - a)/(1 + a) pulling, (1 + a)/(1 - a) loosening, a = mu phi/2.
    a = p.friction.coulomb_coefficient * p.segment_wrap_rad[0] / 2
    r = (1 - a) / (1 + a)
    return r ** (p.tendon.segments * direction)


def test_slow_pulling_and_loosening_give_the_capstan_ratio():
    # open loop: the voltage ramps up slowly, then part of the way back down
    volts = PiecewiseLinear((0.0, 0.2, 0.4), (0.0, 10.0, 5.0))
    res = simulate(REAL, OpenLoop(), volts, 0.4, step_s=2e-6)
    t = res.time
    with np.errstate(invalid="ignore"):
        ratio = res.tension_out / res.tension_in
    pull = ratio[np.argmin(np.abs(t - 0.19))]
    loose = ratio[np.argmin(np.abs(t - 0.39))]
    assert pull == pytest.approx(_discrete_ratio(REAL, +1), rel=2e-3)
    assert loose == pytest.approx(_discrete_ratio(REAL, -1), rel=2e-3)
    lam = REAL.friction_exponent
    # the discrete chain approaches exp(-lambda) as f grows: here within (mu phi)^3 f / 12
    assert _discrete_ratio(REAL, +1) == pytest.approx(math.exp(-lam), rel=1e-3)
    assert pull == pytest.approx(math.exp(-lam), rel=3e-3)
    assert loose == pytest.approx(math.exp(lam), rel=3e-3)


def test_multi_arc_route_gives_each_segment_its_own_capstan_ratio():
    # three arcs (r = 5 cm, straight, 2 cm): the exact discrete ratio is the product of
    # (1 - a_i)/(1 + a_i) with a_i = mu phi_i / 2, phi_i each segment's own wrap (A7)-(A8)
    route = tsmdob.SheathRoute(((0.05, 0.05), (0.1, math.inf), (0.05, 0.02)))
    p = REAL.replace(route=route)
    a = p.friction.coulomb_coefficient * p.segment_wrap_rad / 2
    exact = float(np.prod((1 - a) / (1 + a)))
    res = simulate(p, OpenLoop(), PiecewiseLinear((0.0, 0.2), (0.0, 8.0)), 0.2, step_s=2e-6)
    assert res.tension_out[-1] / res.tension_in[-1] == pytest.approx(exact, rel=2e-3)
    assert exact == pytest.approx(math.exp(-p.friction_exponent), rel=2e-3)


# ---- frictionless chain: linear modal solution -----------------------------------
def _linear_model(p):
    """x = [q_1..q_f, v_1..v_f, i_a] for the stall coupling without friction, from
    eqs. (1), (21)-(24) written out here independently of the package."""
    f, k, b, m = p.tendon.segments, p.tendon.segment_stiffness_N_per_m, p.tendon.segment_damping_Ns_per_m, \
        p.tendon.segment_mass_kg
    mo, ln = p.motor, p.link
    cT = mo.efficiency * mo.gear_ratio * mo.torque_constant_Nm_per_A / ln.motor_pulley_radius_m
    K = np.zeros((f, f))
    Bd = np.zeros((f, f))
    for i in range(f):
        K[i, i] = -2 * k
        if i > 0:
            K[i, i - 1] = k
        if i < f - 1:
            K[i, i + 1] = k
        Bd[i, i] = -2 * b
        if i > 0:
            Bd[i, i - 1] = b
        if i < f - 1:
            Bd[i, i + 1] = b
    K[0, 0] = -k  # first segment: T_1 - T_in
    Bd[0, 0] = -b  # b (v_2 - v_1)
    n = 2 * f + 1
    A = np.zeros((n, n))
    A[:f, f:2 * f] = np.eye(f)
    A[f:2 * f, :f] = K / m
    A[f:2 * f, f:2 * f] = Bd / m
    A[f, 2 * f] = -cT / m  # -T_in on segment 1
    kemf = mo.back_emf_constant_Vs_per_rad * mo.gear_ratio / ln.motor_pulley_radius_m
    A[2 * f, f] = kemf / mo.inductance_H  # back-EMF = -kemf v_1
    A[2 * f, 2 * f] = -mo.resistance_ohm / mo.inductance_H
    B = np.zeros(n)
    B[2 * f] = 1 / mo.inductance_H
    C = np.zeros(n)
    C[f - 1] = -k * ln.force_per_tension  # F_ext = (rho_r/h) T_out, T_out = -k q_f
    return A, B, C


def test_frictionless_chain_matches_modal_solution():
    p = _frictionless(REAL)
    A, B, C = _linear_model(p)
    u = 1.0
    lam, V = scipy.linalg.eig(A)
    x_ss = np.linalg.solve(A, -B * u)
    c0 = np.linalg.solve(V, -x_ss)  # x(0) = 0
    t = np.arange(0.0, 0.004 + 5e-7, 1e-6)
    x = (V @ (c0[:, None] * np.exp(lam[:, None] * t[None, :]))).real + x_ss[:, None]
    F_ref = C @ x
    peak = np.max(np.abs(F_ref))
    err = {}
    for h in (1e-7, 5e-8):
        res = simulate(p, OpenLoop(), Step(u), 0.004, step_s=h, output_dt_s=1e-6)
        err[h] = np.max(np.abs(res.force - F_ref))
    # second order once the top chain mode (1e6 rad/s) is resolved, and close
    assert err[1e-7] / err[5e-8] > 3.0
    assert err[5e-8] < 1e-3 * peak
    # at the default step the barely damped top modes drift in phase (the trapezoidal
    # rule keeps their amplitude but warps their frequency): rms error under 1 % of peak
    res = simulate(p, OpenLoop(), Step(u), 0.004, output_dt_s=1e-6)
    assert np.sqrt(np.mean((res.force - F_ref) ** 2)) < 1e-2 * peak
    assert np.max(np.abs(res.force - F_ref)) < 3e-2 * peak


# ---- energy ------------------------------------------------------------------------
def test_energy_balance_and_friction_never_adds_energy():
    p = REAL
    h = 2e-7
    volts = PiecewiseLinear((0.0, 0.002, 0.004, 0.006), (0.0, 4.0, 1.0, 3.0))
    res = simulate(p, OpenLoop(), volts, 0.006, step_s=h, output_dt_s=h, record_states=True)
    k, b, m = p.tendon.segment_stiffness_N_per_m, p.tendon.segment_damping_Ns_per_m, p.tendon.segment_mass_kg
    q, v, t = res.position, res.velocity, res.time
    strain = np.column_stack([np.diff(q, axis=1), -q[:, -1]])  # T_i / k
    stored = 0.5 * k * np.sum(strain**2, axis=1) + 0.5 * m * np.sum(v**2, axis=1)
    p_in = res.tension_in * (-v[:, 0])  # T_in pulls segment 1 toward the motor
    rel = np.column_stack([np.diff(v, axis=1), -v[:, -1]])
    p_damp = b * np.sum(rel**2, axis=1)
    p_fric = np.sum(res.friction * v, axis=1)

    def cumint(y):
        return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])

    W, D_damp, D_fric = cumint(p_in), cumint(p_damp), cumint(p_fric)
    balance = W - stored - D_damp - D_fric
    assert np.max(np.abs(balance)) < 1e-3 * W[-1]
    # friction dissipates: beyond the Dahl pre-sliding store (N mu^2/sigma per segment,
    # far below 1e-6 J here) the cumulative friction work never goes negative
    assert D_fric.min() > -1e-6
    assert D_fric[-1] > 0.05 * W[-1]


# ---- linear loops against python-control --------------------------------------------
def _loop_with_chain(plant, with_dob):
    """The closed loop with the frictionless chain plant of :func:`_linear_model`, wired up
    from primitive blocks with python-control (Figure 2), independently of tsmdob.control."""
    A, B, C = _linear_model(plant)
    P = control.ss(A, B[:, None], C[None, :], 0, inputs="u", outputs="y", name="P")
    Cpi = control.tf([0.1, 1000.0], [1, 0], inputs="e", outputs="uc", name="C")
    Pn = tsmdob.first_order_plant(NOM)
    Qtf = control.tf([1.0], [1e-3, 1.0])
    err = control.summing_junction(["r", "-y"], "e", name="err")
    if not with_dob:
        sys = control.interconnect([P, Cpi, err, control.summing_junction(["uc"], "u", name="pass")],
                                   inputs="r", outputs="y")
    else:
        F1 = control.tf(control.minreal(Qtf / Pn, verbose=False), inputs="y", outputs="a", name="F1")
        F2 = control.tf(Qtf, inputs="u", outputs="b", name="F2")
        dh = control.summing_junction(["a", "-b"], "dhat", name="dh")
        uu = control.summing_junction(["uc", "-dhat"], "u", name="uu")
        sys = control.interconnect([P, Cpi, err, F1, F2, dh, uu], inputs="r", outputs="y")
    return sys


@pytest.mark.parametrize("with_dob", [False, True])
def test_frictionless_loops_follow_python_control(with_dob):
    plant = _frictionless(NOM)
    loop = _loop_with_chain(plant, with_dob)
    ctrl = PIDOB.from_params(NOM) if with_dob else PI.from_params(NOM)
    res = simulate(plant, ctrl, Step(5.0), 0.01, step_s=2e-7, output_dt_s=1e-6)
    y = control.forced_response(loop, T=res.time, U=res.reference).outputs
    assert np.max(np.abs(res.force - y)) < 0.01 * 5.0
    res = simulate(plant, ctrl, Step(5.0), 0.01, output_dt_s=1e-6)
    assert np.sqrt(np.mean((res.force - y) ** 2)) < 0.01 * 5.0
    if with_dob:
        # nominal performance recovery, eq. (14): beta = beta_n e^0.36 here, yet the DOB loop
        # stays near P_n C/(1 + P_n C); what remains is the chain's own 6-160 kHz ringing
        Pn, C = first_order_plant(NOM), pi_controller(0.1, 1000.0)
        y_n = control.forced_response(control.feedback(Pn * C, 1), T=res.time, U=res.reference).outputs
        y_pi = control.forced_response(_loop_with_chain(plant, False), T=res.time,
                                       U=res.reference).outputs
        dev_dob = np.sqrt(np.mean((res.force - y_n) ** 2))
        assert dev_dob < np.sqrt(np.mean((y_pi - y_n) ** 2))


# ---- against tight solve_ivp runs ----------------------------------------------------
CASES = [
    ("stall", PI.from_params(NOM), Step(5.0), 0.002),
    ("stall", PIDOB.from_params(NOM), Step(5.0), 0.002),
    ("stall", PI.from_params(NOM), paper_demo_reference(), 0.003),
    ("stall", PIDOB.from_params(NOM), paper_demo_reference(), 0.003),
    ("dynamic", OpenLoop(), Step(1.0), 0.003),
    ("dynamic", PI.from_params(NOM), Step(5.0), 0.003),
]


@pytest.mark.parametrize("coupling,ctrl,ref,T", CASES, ids=[
    f"{c}-{k.kind}-{type(r).__name__}" for c, k, r, _ in CASES])
@pytest.mark.slow
def test_engine_agrees_with_solve_ivp(coupling, ctrl, ref, T):
    # Radau, rtol 1e-7: the reference runs take a few seconds each for these windows
    a = simulate_ivp(REAL, ctrl, ref, T, coupling=coupling, method="Radau", rtol=1e-7, atol=1e-9,
                     output_dt_s=1e-5)
    b = simulate(REAL, ctrl, ref, T, coupling=coupling, output_dt_s=1e-5)
    n = min(len(a.time), len(b.time))
    peak = np.max(np.abs(a.force))
    assert np.max(np.abs(a.force[:n] - b.force[:n])) < 0.01 * peak
    assert np.max(np.abs(a.tension_in[:n] - b.tension_in[:n])) < 0.01 * np.max(np.abs(a.tension_in))


# ---- stability over the admissible range -----------------------------------------
@settings(max_examples=15, deadline=None)
@given(log_mu=st.floats(-2.0, math.log10(0.5)), log_sigma=st.floats(6.0, 8.0), log_m=st.floats(-6.0, -3.0),
       b=st.floats(0.0, 1e-2))
def test_default_step_is_stable_over_the_admissible_range(log_mu, log_sigma, log_m, b):
    # Explicit RK4 at 1 us blows up for some of these (EQUATIONS.md: mu_c = 0.05); the
    # trapezoidal engine with the exact Dahl step must not, and halving its step must
    # change the force little.
    p = REAL.replace(
        friction=dataclasses.replace(REAL.friction, coulomb_coefficient=10**log_mu,
                                     dahl_stiffness_per_m=10**log_sigma),
        tendon=dataclasses.replace(REAL.tendon, mass_kg=10**log_m * REAL.tendon.segments,
                                   damping_Ns=b * REAL.tendon.segment_length_m))
    # simulate raises SimulationError on any non-finite state, so finishing is the
    # stability check. Accuracy: within 3 % of the 5 N step of a 0.25 us run (twice the
    # README's stated sensitivity of stick-slip runs, 1.5 % of the peak, which no step
    # removes), or, where the default step is not that accurate, visibly converging
    # (halving the step at least halves the difference). The corner of this range is such
    # a case: sigma = 1e6 /m, m = 1e-6 kg (top chain mode far beyond 1/h) is 11 % off at
    # 1 us and converges at second order (README). On a 216-point grid over the range
    # every case meets one of the two; the largest non-converging difference is 2.3 %.
    a = simulate(p, PI.from_params(NOM), Step(5.0), 0.005)
    c = simulate(p, PI.from_params(NOM), Step(5.0), 0.005, step_s=5e-7)
    fine = simulate(p, PI.from_params(NOM), Step(5.0), 0.005, step_s=2.5e-7)
    d1 = np.max(np.abs(a.force - np.interp(a.time, fine.time, fine.force)))
    d2 = np.max(np.abs(c.force - np.interp(c.time, fine.time, fine.force)))
    # third case, found by hypothesis: high friction on that light, soft chain
    # (mu_c = 0.49, sigma = 1e6 /m, m = 1e-6 kg) stick-slips, and the slips' timing moves
    # with the step: 4 % pointwise at every step size, 2.2 % rms; the rms stays within 3 %
    rms = np.sqrt(np.mean((a.force - np.interp(a.time, fine.time, fine.force)) ** 2))
    assert d1 < 0.03 * 5.0 or d2 < 0.5 * d1 or rms < 0.03 * 5.0
