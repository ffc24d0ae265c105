"""The joint loops of issue 27 (tsmdob.control.joint_control) against closed forms: the
routing's inverse for the wrist, the motors' inertia reflected to the joints, the gains'
triple pole, the pull-pull backlash (T_0 / k) tanh(lambda / 2) and the loaded pair's
stretch solved by hand; bad options raise naming the known ones."""

import math

import numpy as np
import pytest

from tsmdob.control.joint_control import (
    JOINT_CONTROLLERS,
    HysteresisCompensatedMotorPID,
    JointEncoderPID,
    MotorPID,
    backlash_half_width_m,
    hysteresis_offset,
    hysteresis_offset_rate,
    joint_controller,
    pid_gains,
)
from tsmdob.params.joints import Joint, JointChain, JointMotor, JointTendon, planar_wrist
from tsmdob.plant.joints import JointDynamicPlant

RHO, R_P, R_I, R_G = 0.01, 0.004, 0.003, 0.003  # planar_wrist's pulleys (its docstring)


def single_joint(**joint):
    """One pull-pull joint on one motor, the wrist's groups."""
    w = planar_wrist()
    ch = JointChain((Joint("q", inertia_kg_m2=2e-6, pulley_radius_m=R_P, damping_Nms_per_rad=5e-3, **joint),),
                    (JointMotor("m", RHO),),
                    (JointTendon("a", "m", 1, "q", 1), JointTendon("b", "m", -1, "q", -1)))
    return w.replace(chain=ch)


def test_the_motor_reference_is_the_routings_closed_form_inverse():
    # q_pitch = rho th_p / r_p, q_grip = (rho th_g - r_i q_pitch) / r_g  =>  th = C^-1 q
    ctrl = MotorPID(planar_wrist())
    q = np.array([0.3, -0.2])
    expected = np.array([R_P * q[0] / RHO, (R_G * q[1] + R_I * q[0]) / RHO])
    th, th_rate, th_acc = ctrl.motor_reference(q, 2 * q, 3 * q)
    np.testing.assert_allclose(th, expected, rtol=1e-14)
    np.testing.assert_allclose(th_rate, 2 * expected, rtol=1e-14)
    np.testing.assert_allclose(th_acc, 3 * expected, rtol=1e-14)


def test_the_joint_loop_decouples_through_the_reflected_inertia():
    p = planar_wrist()
    ctrl = JointEncoderPID(p, feedforward=False)
    Jm = p.motor.inertia_kg_m2
    # M_q = C^-T J_m C^-1 = J_m / rho^2 [[r_p^2 + r_i^2, r_i r_g], [r_i r_g, r_g^2]]
    expected = Jm / RHO ** 2 * np.array([[R_P ** 2 + R_I ** 2, R_I * R_G], [R_I * R_G, R_G ** 2]])
    np.testing.assert_allclose(ctrl.joint_inertia, expected, rtol=1e-13)
    # the first sample (no rate yet, no integral): v = (R_a / k_t) J_m C^-1 (K_p e)
    e = np.array([1e-3, -2e-3])
    u = ctrl.step(0.0, e, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    m = p.motor
    k_t = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    th_err = np.array([R_P * e[0] / RHO, (R_G * e[1] + R_I * e[0]) / RHO])
    np.testing.assert_allclose(u, m.resistance_ohm / k_t * Jm * ctrl.kp * th_err, rtol=1e-12)


def test_the_motor_pid_commands_the_same_on_the_motor_error():
    p = planar_wrist()
    a, b = JointEncoderPID(p, feedforward=False, bandwidth_rad_s=200.0), MotorPID(p, feedforward=False,
                                                                                  bandwidth_rad_s=200.0)
    q = np.array([2e-3, 1e-3])
    ua = a.step(0.0, q, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    ub = b.step(0.0, q, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(ua, ub, rtol=1e-12)  # same error, one in joint, one in motor coordinates


def test_the_gains_place_a_triple_pole():
    alpha = 32.0
    kp, ki, kd = pid_gains(150.0, alpha)
    np.testing.assert_allclose(np.sort_complex(np.roots([1.0, alpha + kd, kp, ki])), [-150.0] * 3, rtol=1e-4)
    with pytest.raises(ValueError, match="bandwidth_rad_s must be at least alpha / 3"):
        pid_gains(5.0, alpha)


def test_each_loop_has_its_default_bandwidth_and_a_given_one_sets_the_gains():
    p = planar_wrist()
    # the defaults are the ones the sampled check finds stable over the box (tests/robust/test_joint_loops.py)
    for loop in (JointEncoderPID(p), MotorPID(p), HysteresisCompensatedMotorPID(p)):
        assert loop.bandwidth_rad_s == type(loop).default_bandwidth_rad_s
        assert loop.kp == pytest.approx(3 * loop.bandwidth_rad_s ** 2, rel=1e-15)
    assert MotorPID(p, bandwidth_rad_s=100.0).ki == pytest.approx(100.0 ** 3, rel=1e-15)


def test_alpha_is_the_motors_damping_with_its_back_emf():
    p = planar_wrist()
    m = p.motor
    k_t = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    k_e = m.back_emf_constant_Vs_per_rad * m.gear_ratio
    alpha = m.damping_Nms_per_rad / m.inertia_kg_m2 + k_t * k_e / (m.resistance_ohm * m.inertia_kg_m2)
    assert MotorPID(p).alpha == pytest.approx([alpha, alpha], rel=1e-14)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_the_backlash_of_an_unloaded_pair_is_T0_over_k_tanh_half_lambda(direction):
    p = single_joint()
    plant = JointDynamicPlant(p)
    lam = p.friction.coulomb_coefficient * p.route.wrap_rad
    k = p.tendon.axial_stiffness_N / p.tendon.length_m
    # fast enough for tanh(rate / w_s) = 1 to double precision, no load
    d = hysteresis_offset(plant, [direction * 100.0], [0.0], smoothing_rad_s=1e-3, load_compensation=False)
    half = p.tendon.pretension_N / k * math.tanh(lam / 2)
    assert d[0] * RHO == pytest.approx(direction * half, rel=1e-12)
    assert backlash_half_width_m(p.tendon.pretension_N, k, lam) == pytest.approx(half, rel=1e-15)
    # frictionless: no lead at all
    plant0 = JointDynamicPlant(single_joint().replace(friction=planar_wrist(coulomb_coefficient=0.0).friction))
    assert hysteresis_offset(plant0, [1.0], [0.0], load_compensation=False)[0] == pytest.approx(0.0, abs=1e-20)


def test_the_loaded_pairs_stretch_solves_the_capstan_balance():
    # tendon a pulled (z = +mu_c: T_d = e^-lam T_p), b paid out (T_d = e^lam T_p);
    # T0 + k d = g_a T_da, T0 - k d = g_b T_db, r (T_da - T_db) = tau, g = (1 + E) / (2 E)
    p = single_joint()
    plant = JointDynamicPlant(p)
    lam = p.friction.coulomb_coefficient * p.route.wrap_rad
    k, T0 = p.tendon.axial_stiffness_N / p.tendon.length_m, p.tendon.pretension_N
    qd, qdd = 3.0, 40.0
    tau = 2e-6 * qdd + 5e-3 * qd
    g_a, g_b = (1 + math.exp(-lam)) / (2 * math.exp(-lam)), (1 + math.exp(lam)) / (2 * math.exp(lam))
    T_da = (2 * T0 + g_b * tau / R_P) / (g_a + g_b)
    d = (g_a * T_da - T0) / k
    got = hysteresis_offset(plant, [qd], [qdd], smoothing_rad_s=1e-4)
    assert got[0] * RHO == pytest.approx(d, rel=1e-10)


def test_the_compensated_reference_leads_by_the_offset():
    p = planar_wrist()
    c = HysteresisCompensatedMotorPID(p)
    q, qd, qdd = np.array([0.1, 0.2]), np.array([1.0, -0.5]), np.array([3.0, 2.0])
    th, th_rate, _ = c.motor_reference(q, qd, qdd)
    np.testing.assert_allclose(th, c.C_inv @ q + c.offset(qd, qdd), rtol=1e-14)
    h = 1e-5  # its rate: d_theta' by the chain rule through q' (a finite difference of the offset in time)
    fd = (c.offset(qd + h * qdd, qdd) - c.offset(qd - h * qdd, qdd)) / (2 * h)
    np.testing.assert_allclose(th_rate, c.C_inv @ qd + fd, rtol=1e-6)


@pytest.mark.parametrize("qd", [(1.0, -0.5), (1e-3, -2e-3), (0.0, 0.04)])
@pytest.mark.parametrize("load", [True, False])
def test_the_offsets_rate_is_its_derivative_along_the_reference(qd, load):
    """hysteresis_offset_rate's closed form against Richardson-extrapolated central differences of
    hysteresis_offset (fourth order), including where the tanh switch is steep (q' near 0)."""
    plant = JointDynamicPlant(planar_wrist())
    qd, qa = np.array(qd), np.array([3.0, -2.0])
    d0, rate = hysteresis_offset_rate(plant, qd, qa, load_compensation=load)
    np.testing.assert_array_equal(d0, hysteresis_offset(plant, qd, qa, load_compensation=load))

    def central(h):
        return (hysteresis_offset(plant, qd + h * qa, qa, load_compensation=load)
                - hysteresis_offset(plant, qd - h * qa, qa, load_compensation=load)) / (2 * h)

    h = 2e-5
    ref = (4 * central(h / 2) - central(h)) / 3
    assert np.abs(rate - ref).max() <= 1e-7 * np.abs(ref).max() + 1e-13  # rad/s (a saturated switch: ~1e-11)


def test_unknown_controllers_and_options_raise_naming_the_known_ones():
    p = planar_wrist()
    assert set(JOINT_CONTROLLERS) == {"joint_pid", "motor_pid", "motor_pid_hysteresis"}
    with pytest.raises(ValueError, match=r"joint controller must be one of joint_pid, motor_pid, "
                                         r"motor_pid_hysteresis, joint_torque, got 'pid'"):
        joint_controller("pid", p)
    with pytest.raises(ValueError, match=r"controller 'motor_pid' has no option 'bandwith_rad_s' "
                                         r"\(got bandwith_rad_s = 100\.0\); its options: bandwidth_rad_s, "
                                         r"derivative_filter_s, feedforward, v_max_V"):
        joint_controller("motor_pid", p, bandwith_rad_s=100.0)
    with pytest.raises(ValueError, match="controller 'motor_pid' has no option 'smoothing_rad_s'"):
        joint_controller("motor_pid", p, smoothing_rad_s=0.1)
    c = joint_controller("motor_pid_hysteresis", p, 1e-3, smoothing_rad_s=0.1, load_compensation=False)
    assert c.smoothing_rad_s == 0.1 and c.load_compensation is False
    with pytest.raises(ValueError, match="load_compensation must be true or false"):
        joint_controller("motor_pid_hysteresis", p, load_compensation="yes")
    with pytest.raises(ValueError, match="options are for a controller named by a string"):
        joint_controller(c, p, bandwidth_rad_s=1.0)
    assert joint_controller(c, p) is c


def test_the_integrator_deadband_holds_the_integrators_inside_the_band():
    p = planar_wrist()
    band = 1e-3
    ctrl = JointEncoderPID(p, integrator_deadband_rad=band)
    ctrl.reset()
    z = np.zeros(2)
    ctrl.step(0.0, np.array([0.5 * band, -2.0 * band]), z, z, z, z)
    # the first axis is inside the band (held), the second outside (integrated by e T_s)
    np.testing.assert_array_equal(ctrl._int, [0.0, -2.0 * band * 1e-3])
    with pytest.raises(ValueError, match="integrator_deadband_rad"):
        JointEncoderPID(p, integrator_deadband_rad=-1.0)
