"""Joint torque control against a spring environment (tsmdob.control.joint_control.JointTorqueLoop)
in the sampled joint loop: the outer integral's closed-form first-order correction of a
mis-modelled environment (frictionless), the exact hold with a sensor at the joint through the
sheaths' friction, and the refusals."""

import dataclasses
import math

import numpy as np
import pytest

from tsmdob.control.joint_control import JointTorqueLoop, joint_controller
from tsmdob.params.groups import Environment
from tsmdob.params.joints import planar_wrist
from tsmdob.sim.joint_control import JointHold, simulate_joint_control

TAU = np.array([0.01, -0.008])  # N m: 2.5 N and 2.7 N of tension difference on the 4 mm and 3 mm pulleys


def wrist_env(stiffness_N_per_m=1000.0, coulomb_coefficient=None):
    """planar_wrist() with a spring (and 1 N s/m) at 2 cm on each joint: K_q = 0.4 N m/rad."""
    w = planar_wrist(coulomb_coefficient=coulomb_coefficient)
    joints = tuple(dataclasses.replace(j, environment=Environment(stiffness_N_per_m, 1.0), contact_length_m=0.02)
                   for j in w.chain.joints)
    return w.replace(chain=dataclasses.replace(w.chain, joints=joints))


def test_the_integral_corrects_a_stiffer_environment_as_a_first_order_lag():
    """Designed on K, run on 1.5 K, frictionless, a smoothstep of 0.1 s to tau_r. With the inner
    loop following q_r = tau_r / K_q + K_I int (tau_r - tau) (q = q_r), the tendons' torque on the
    joint is tau = K' q_r + B_t q_r' (K' = 1.5 K_q, B_t the joint's and the environment's damping;
    its inertia's J q'' left out, 0.2 % here), so q_r' = (tau_r' / K_q + K_I (tau_r - K' q_r)) /
    (1 + K_I B_t): a first-order lag, solved by tight solve_ivp."""
    from scipy.integrate import solve_ivp

    # the closed form takes the inner loop as fast (q = q_r): 250 rad/s, 8x the torque loop's 30 rad/s
    # (measured 2.2 % of tau_r off the lag; at 150 rad/s, 5x, the inner loop's own lag makes it 3.3 %)
    ctrl = joint_controller("joint_torque", wrist_env(), 1e-3, bandwidth_rad_s=250.0)
    assert np.allclose(ctrl.env_stiffness_Nm_per_rad, 0.4) and ctrl.torque_bandwidth_rad_s == 30.0
    hold = JointHold(tuple(TAU), 0.1)
    res = simulate_joint_control(wrist_env(1500.0, 0.0), ctrl, hold, 0.3, motor_encoder_counts=0, rtol=1e-9,
                                 atol=1e-12)
    t, tau = res.channels["time"], res.channels["joint_torque"]
    assert res.units["joint_reference"] == "N m"
    Kq, K1, KI = 0.4, 0.6, 30.0 / 0.4
    Bt = 5e-3 + 1.0 * 0.02 ** 2

    def rate(s, q):
        return (hold.rate(s) / Kq + KI * (hold.value(s) - K1 * q)) / (1.0 + KI * Bt)

    lag = solve_ivp(rate, (0.0, 0.3), np.zeros(2), t_eval=t, rtol=1e-10, atol=1e-14, max_step=1e-3)
    ref = np.array([K1 * q + Bt * rate(s, q) for s, q in zip(t, lag.y.T, strict=True)])
    # the plain feedforward would hold 1.5 tau_r: the integral brings it back as the lag says
    assert ref[:, 0].max() > 1.03 * TAU[0] and abs(ref[-1, 0] - TAU[0]) < 0.01 * TAU[0]
    err = np.abs(tau - ref).max()
    print(f"torque against the closed-form lag: {err / np.abs(TAU).max():.3g} of tau_r")
    assert err <= 0.03 * np.abs(TAU).max()


@pytest.mark.parametrize("sensor", ["proximal", "distal"])
def test_the_hold_is_exact_on_the_sensors_torque_and_the_sheaths_friction_shows_at_the_joint(sensor):
    res = simulate_joint_control(wrist_env(), "joint_torque", JointHold(tuple(TAU), 0.1), 0.6,
                                 controller_options={"torque_sensor": sensor})
    t = res.channels["time"]
    w = t >= 0.4
    true_err = np.abs(res.channels["joint_torque"] - res.channels["joint_reference"])[w].max()
    if sensor == "distal":  # a sensor at the joint: the torque the joint gets, to 1 % of the reference
        assert true_err <= 0.01 * np.abs(TAU).max()
    else:  # load cells at the motors read T_in: through the capstan the loop hunts (stick-slip with the integral)
        assert true_err > 0.2 * np.abs(TAU).max()


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="joint_torque needs an environment with stiffness > 0 on every joint"):
        joint_controller("joint_torque", planar_wrist(), 1e-3)
    with pytest.raises(ValueError, match="torque_sensor must be one of 'proximal', 'distal'"):
        joint_controller("joint_torque", wrist_env(), 1e-3, torque_sensor="motor")
    with pytest.raises(ValueError, match="torque_bandwidth_rad_s"):
        joint_controller("joint_torque", wrist_env(), 1e-3, torque_bandwidth_rad_s=-1.0)
    ctrl = JointTorqueLoop(wrist_env())
    with pytest.raises(ValueError, match="needs the tendons' tension_in"):
        ctrl.step(0.0, TAU, 0 * TAU, 0 * TAU, np.zeros(2), np.zeros(2))
    assert math.isclose(ctrl.torque_integral_gain[0], 30.0 / 0.4)
