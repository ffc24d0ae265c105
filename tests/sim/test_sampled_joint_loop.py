"""The sampled joint loop of issue 27 (tsmdob.sim.joint_control): the motor and joint PIDs on a
frictionless wrist against python-control's discretised linear closed loop, the compensated
motor loop against the uncompensated one on the sine, the lumped plant's steady sliding lag
against the compensation's closed form (a tight solve_ivp run), the compiled right-hand side
against the numpy one, and a diverging loop raising SimulationError."""

import math

import control
import numpy as np
import pytest

from tsmdob.control.joint_control import hysteresis_offset
from tsmdob.params.joints import Joint, JointChain, JointMotor, JointTendon, planar_wrist
from tsmdob.plant.joints import JointDynamicPlant
from tsmdob.sim.joint_control import (
    JointHold,
    JointSines,
    joint_reference,
    joint_tracking_metrics,
    simulate_joint_control,
)
from tsmdob.sim.joints import MotorInput, simulate_joint_chain
from tsmdob.sim.result import SimulationError

RHO, R_P, R_I, R_G = 0.01, 0.004, 0.003, 0.003
T_S = 1e-3


def frictionless_wrist(ideal_joint_encoders=True):
    w = planar_wrist(coulomb_coefficient=0.0)
    w = w.replace(tendon=w.tendon.__class__(**{**w.tendon.__dict__, "slack": False}))
    if ideal_joint_encoders:
        joints = tuple(j.__class__(**{**j.__dict__, "encoder_counts": None}) for j in w.chain.joints)
        w = w.replace(chain=w.chain.__class__(joints, w.chain.motors, w.chain.tendons))
    return w


def linear_wrist_ss(p):
    """The frictionless, taut wrist as a linear state space from the motor voltages, written
    from the physics with the routing's closed-form matrices (not from tsmdob's plant):
    x = [q (2), q' (2), i (2), theta (2), omega (2)], outputs [q, theta]."""
    Rm = np.array([[RHO, 0], [-RHO, 0], [0, RHO], [0, -RHO]])
    Rq = np.array([[R_P, 0], [-R_P, 0], [R_I, R_G], [-R_I, -R_G]])
    k = p.tendon.axial_stiffness_N / p.tendon.length_m
    m = p.motor
    J, B = 2e-6, 5e-3
    k_t = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    k_e = m.back_emf_constant_Vs_per_rad * m.gear_ratio
    A = np.zeros((10, 10))
    Bm = np.zeros((10, 2))
    I2 = np.eye(2)
    # T = T0 + k (Rm theta - Rq q); the pretensions cancel in R^T T (pairs)
    A[0:2, 2:4] = I2
    A[2:4, 0:2] = -k * Rq.T @ Rq / J
    A[2:4, 6:8] = k * Rq.T @ Rm / J
    A[2:4, 2:4] = -B / J * I2
    A[4:6, 4:6] = -m.resistance_ohm / m.inductance_H * I2
    A[4:6, 8:10] = -k_e / m.inductance_H * I2
    Bm[4:6, :] = I2 / m.inductance_H
    A[6:8, 8:10] = I2
    A[8:10, 4:6] = k_t / m.inertia_kg_m2 * I2
    A[8:10, 8:10] = -m.damping_Nms_per_rad / m.inertia_kg_m2 * I2
    A[8:10, 6:8] = -k * Rm.T @ Rm / m.inertia_kg_m2
    A[8:10, 0:2] = k * Rm.T @ Rq / m.inertia_kg_m2
    C = np.zeros((4, 10))
    C[0:2, 0:2] = I2
    C[2:4, 6:8] = I2
    return control.ss(A, Bm, C, np.zeros((4, 2)))


def discrete_pid_ss(p, ctrl, measure):
    """The sampled PID of tsmdob.control.joint_control written as a discrete state space from
    its equations (gains and the maps C^-1, M_q, C^T from the closed forms), inputs [r (2),
    y (2)] in the loop's coordinates, output v (2). States per axis: I (the integral), W (the
    filtered rate), P (the previous measurement)."""
    kp, ki, kd, a = ctrl.kp, ctrl.ki, ctrl.kd, ctrl._a
    m = p.motor
    k_t = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    g = m.resistance_ohm * m.inertia_kg_m2 / k_t
    Cinv = np.array([[R_P / RHO, 0], [R_I / RHO, R_G / RHO]])
    out_map = g * (Cinv if measure == "joint" else np.eye(2))  # accelerations -> volts
    I2, Z = np.eye(2), np.zeros((2, 2))
    # W+ = a W + (1-a)/T (y - P), P+ = y, I+ = I + T (r - y)
    Ad = np.block([[I2, Z, Z], [Z, a * I2, -(1 - a) / T_S * I2], [Z, Z, Z]])
    Bd = np.block([[T_S * I2, -T_S * I2], [Z, (1 - a) / T_S * I2], [Z, I2]])
    # acc = kp (r - y) + ki I - kd (a W + (1-a)/T (y - P))
    Cd = np.hstack([ki * I2, -kd * a * I2, kd * (1 - a) / T_S * I2])
    Dd = np.hstack([kp * I2, -kp * I2 - kd * (1 - a) / T_S * I2])
    return control.ss(Ad, Bd, out_map @ Cd, out_map @ Dd, T_S)


@pytest.mark.parametrize("loop", ["motor_pid", "joint_pid"])
def test_the_pid_on_a_frictionless_wrist_matches_the_linear_closed_loop(loop):
    p = frictionless_wrist()
    step = np.radians([0.5, -0.25])  # small enough for every tendon to stay taut
    res = simulate_joint_control(p, loop, step, 0.15, sample_time_s=T_S, motor_encoder_counts=0,
                                 controller_options={"feedforward": False, "v_max_V": 1e6}, rtol=1e-10, atol=1e-13)
    assert res.channels["tension_in"].min() > 0.0  # taut throughout: the linear model holds
    from tsmdob.control.joint_control import joint_controller

    ctrl = joint_controller(loop, p, T_S, feedforward=False, v_max_V=1e6)
    plant = control.sample_system(linear_wrist_ss(p), T_S, method="zoh")
    K = discrete_pid_ss(p, ctrl, "joint" if loop == "joint_pid" else "motor")
    Cinv = np.array([[R_P / RHO, 0], [R_I / RHO, R_G / RHO]])
    r_loop = step if loop == "joint_pid" else Cinv @ step
    # close the loop by hand: y = the plant's q or theta (no feedthrough), v = K(r, y)
    sel = slice(0, 2) if loop == "joint_pid" else slice(2, 4)
    Ap, Bp, Cp = plant.A, plant.B, plant.C
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    Cy = Cp[sel]
    Acl = np.block([[Ap + Bp @ Dk[:, 2:] @ Cy, Bp @ Ck], [Bk[:, 2:] @ Cy, Ak]])
    Bcl = np.vstack([Bp @ Dk[:, :2], Bk[:, :2]])
    Ccl = np.hstack([Cp[0:2], np.zeros((2, Ak.shape[0]))])
    cl = control.ss(Acl, Bcl, Ccl, np.zeros((2, 2)), T_S)
    n = res.channels["time"].size
    resp = control.forced_response(cl, np.arange(n) * T_S, np.tile(r_loop[:, None], (1, n)))
    q_ref = np.asarray(resp.outputs).T
    q = res.channels["joint_angle"]
    assert np.max(np.abs(q - q_ref)) < 1e-9 * np.max(np.abs(step))  # measured: 2e-12 of the step
    assert np.max(np.abs(q[-1] - step)) < 0.02 * np.max(np.abs(step))  # and it settles (a check of the test)


def test_the_compensated_motor_loop_beats_the_other_two_on_the_sine():
    # issue 27's targets on a shorter run (one period after 0.5 s): c <= b / 3 and c <= a
    p = planar_wrist()
    ref = JointSines((math.radians(30.0),) * 2, (1.0, 1.0), (0.0, -math.pi / 2))
    rms = {}
    for c in ("joint_pid", "motor_pid", "motor_pid_hysteresis"):
        res = simulate_joint_control(p, c, ref, 1.5)
        rms[c] = joint_tracking_metrics(res, settle_s=0.5)["rms_error_rad"]
    assert np.all(rms["motor_pid_hysteresis"] <= rms["motor_pid"] / 3)
    assert np.all(rms["motor_pid_hysteresis"] <= rms["joint_pid"])


@pytest.mark.slow
def test_no_loop_limit_cycles_above_a_tenth_of_a_degree_at_a_hold():
    p = planar_wrist()
    ref = JointHold((math.radians(20.0), math.radians(-15.0)), 0.2)
    for c in ("joint_pid", "motor_pid", "motor_pid_hysteresis"):
        res = simulate_joint_control(p, c, ref, 1.5)
        m = joint_tracking_metrics(res, settle_s=0.8)
        assert np.all(m["limit_cycle_rad"] < math.radians(0.1)), (c, np.degrees(m["limit_cycle_rad"]))
        assert np.all(m["max_error_rad"] < math.radians(0.1)), c


@pytest.mark.slow
def test_the_tracking_error_is_converged_in_the_integrators_tolerance():
    """With ideal encoders one halving of rtol and atol moves the rms error by a tiny part of
    itself (measured 3e-8). The encoders' counts make the loop discontinuous in its state: a
    tolerance can flip one reading by a count, and the run then differs by that count's effect
    (measured at the defaults: 0.6 % on the grip from 1e-7 to 5e-8, then under 2e-7 for every
    halving down to 6e-9), so there the bound is the 1 % that the design gate uses."""
    p = planar_wrist()
    ref = JointSines((math.radians(30.0),) * 2, (1.0, 1.0), (0.0, -math.pi / 2))
    for counts, bound in ((0, 1e-6), (4096, 1e-2)):
        rms = [joint_tracking_metrics(simulate_joint_control(p, "motor_pid_hysteresis", ref, 1.0, rtol=rtol, atol=atol,
                                                             motor_encoder_counts=counts),
                                      settle_s=0.5)["rms_error_rad"] for rtol, atol in ((1e-7, 1e-10), (5e-8, 5e-11))]
        np.testing.assert_allclose(rms[1], rms[0], rtol=bound, err_msg=f"{counts} counts")


def test_the_lumped_plants_sliding_lag_is_the_compensations_offset():
    # one pull-pull joint driven at a constant motor rate under a tight solve_ivp: once
    # sliding, theta - C^-1 q is the offset the compensation predicts for that joint rate
    w = planar_wrist()
    ch = JointChain((Joint("q", inertia_kg_m2=2e-6, pulley_radius_m=R_P, damping_Nms_per_rad=5e-3),),
                    (JointMotor("m", RHO),), (JointTendon("a", "m", 1, "q", 1), JointTendon("b", "m", -1, "q", -1)))
    p = w.replace(chain=ch)
    rate = 0.5  # rad/s of the motor
    sig = MotorInput(lambda t: np.array([rate * t]), lambda t: np.array([rate]))
    res = simulate_joint_chain(p, sig, 0.05, coupling="joint_angle", rtol=1e-11, atol=1e-15, method="Radau")
    lead = res.channels["motor_angle"][-1, 0] - R_P / RHO * res.channels["joint_angle"][-1, 0]
    qd = res.channels["joint_rate"][-1, 0]
    expected = hysteresis_offset(JointDynamicPlant(p), [qd], [0.0], smoothing_rad_s=1e-6)[0]
    assert lead == pytest.approx(expected, rel=1e-6)  # with the joint damping's load: 2.3x the bare backlash


def test_the_compiled_right_hand_side_is_the_numpy_one():
    model = JointDynamicPlant(planar_wrist())

    class Hold:
        def value(self, t):
            return np.array([0.3, -1.2])

    f, g = model.rhs_factory(Hold()), model.compiled_rhs_factory(Hold())
    rng = np.random.default_rng(3)
    lay = model.layout()
    for _ in range(20):
        y = rng.normal(size=lay.size) * 1e-3
        y[lay.z] = rng.uniform(-0.15, 0.15, lay.n_tendons)
        np.testing.assert_allclose(g(0.0, y), f(0.0, y), rtol=1e-12, atol=1e-300)
    y = model.rest_state()
    y[lay.theta] = [-1.0, 1.0]  # slack tendons
    np.testing.assert_allclose(g(0.0, y), f(0.0, y), rtol=1e-12, atol=0)


def test_the_runs_record_quantised_encoders_and_the_numpy_path_agrees():
    p = planar_wrist()
    ref = JointHold((math.radians(5.0), math.radians(-3.0)), 0.05)
    res = simulate_joint_control(p, "joint_pid", ref, 0.08)
    step = 2 * np.pi / 4096
    enc = res.channels["joint_encoder"]
    np.testing.assert_allclose(enc / step, np.round(enc / step), atol=1e-9)
    assert np.max(np.abs(enc - res.channels["joint_angle"])) <= step / 2 + 1e-15
    res_np = simulate_joint_control(p, "joint_pid", ref, 0.08, rhs="numpy")
    np.testing.assert_allclose(res_np.channels["joint_angle"], res.channels["joint_angle"], atol=1e-7)
    assert res.meta["controller"] == "joint_pid" and res.meta["rhs"] == "compiled"


def test_a_diverging_loop_raises_with_the_time_and_state():
    # a triple pole at 4000 rad/s sampled at 1 kHz is far beyond the sampled loop's reach
    with pytest.raises(SimulationError, match=r"diverged.* at t = .*; state: joint_angle=") as err:
        simulate_joint_control(planar_wrist(), "motor_pid", np.radians([10.0, 0.0]), 1.0,
                               controller_options={"bandwidth_rad_s": 4000.0, "v_max_V": 1e9})
    assert 0.0 < err.value.time_s < 1.0 and "motor_angle" in err.value.state


def test_bad_references_and_settings_raise():
    with pytest.raises(ValueError, match="one value per joint"):
        joint_reference([0.1, 0.2, 0.3], 2)
    with pytest.raises(ValueError, match="rhs must be"):
        simulate_joint_control(planar_wrist(), "motor_pid", None, 0.01, rhs="fortran")
    with pytest.raises(ValueError, match="has no option 'gain'"):
        simulate_joint_control(planar_wrist(), "motor_pid", None, 0.01, controller_options={"gain": 1.0})


def test_simulate_runs_a_joint_loop_on_a_joint_chain():
    from tsmdob.sim import simulate

    p = planar_wrist()
    res = simulate(p, "motor_pid", np.radians([2.0, 1.0]), 0.02)
    direct = simulate_joint_control(p, "motor_pid", np.radians([2.0, 1.0]), 0.02)
    np.testing.assert_array_equal(res.channels["joint_angle"], direct.channels["joint_angle"])
    with pytest.raises(ValueError, match="a joint chain runs open loop .* or under a joint loop .*got 'pi'"):
        simulate(p, "pi", [0.0, 0.0], 0.01)


def test_half_a_count_of_integrator_deadband_stops_the_joint_loops_hunting_at_a_hold():
    """joint_pid at a hold hunts across its encoder's counts without a deadband (the integral
    winds until the joint slips a count); with its default, the integrators held inside half a
    count, it settles (README: measured 0 half peak-to-peak on the nominal wrist and 20 draws,
    against up to 0.105 degrees), within one count of the reference."""
    p = planar_wrist()
    hold = JointHold((math.radians(20.0), math.radians(-15.0)), 0.2)
    count = 2 * math.pi / 4096
    tails = {}
    for band in (0.0, count / 2):
        res = simulate_joint_control(p, "joint_pid", hold, 1.5, controller_options={"integrator_deadband_rad": band})
        m = joint_tracking_metrics(res, settle_s=1.0)
        tails[band] = (m["limit_cycle_rad"], m["max_error_rad"])
    assert np.all(tails[0.0][0] > 0.1 * count)  # it hunts without the band
    assert np.all(tails[count / 2][0] < 1e-3 * count) and np.all(tails[count / 2][1] <= count)
