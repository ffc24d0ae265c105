"""The joint torque loop's sampled check (tsmdob.robust.joints with
tsmdob.control.joint_control.JointTorqueLoop): the linear chain's tension outputs against the
plant's own tendon model, the loop's feedback form against its step, the closed loop's poles
against python-control, and the verdicts (a sensor at the joint passes at the default
bandwidth; load cells at the motors fail on the sticking sheath, where the sampled loop hunts)."""

import dataclasses

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tsmdob.control.joint_control import joint_controller
from tsmdob.params.groups import Environment
from tsmdob.params.joints import planar_wrist
from tsmdob.plant.joints import JointDynamicPlant
from tsmdob.robust.joints import (
    LINEARISATIONS,
    certify_joint_loop,
    closed_loop_radius,
    joint_closed_loop,
    joint_linear_model,
    joint_uncertainty,
)

FACTORS = {"gear_ratio": 0.95, "tendon_stiffness_N_per_m": 1.08, "joint_pulley_radius_m": 0.93,
           "environment_stiffness": 1.07, "wrap_rad": 1.1}


def wrist_env(stiffness_N_per_m=1000.0, coulomb_coefficient=None):
    """planar_wrist() with a spring (and 1 N s/m) at 2 cm on each joint: K_q = 0.4 N m/rad."""
    w = planar_wrist(coulomb_coefficient=coulomb_coefficient)
    joints = tuple(dataclasses.replace(j, environment=Environment(stiffness_N_per_m, 1.0), contact_length_m=0.02)
                   for j in w.chain.joints)
    return w.replace(chain=dataclasses.replace(w.chain, joints=joints))


@pytest.mark.parametrize("lin", LINEARISATIONS)
def test_the_linear_tensions_are_the_plants_tendon_model_for_a_small_slow_move(lin):
    """From rest, the motors and joints move at constant tiny rates for 1 s; the Dahl states
    integrate the plant's own z' (solve_ivp, tight) and the tensions are the plant's
    tendon_forces: the linear outputs C_in x and C_out x must give them (presliding, about z = 0)."""
    params = wrist_env(coulomb_coefficient=0.0 if lin == "frictionless" else None)
    plant = JointDynamicPlant(params)
    om, qd = np.array([2e-7, -1e-7]), np.array([3e-8, 5e-8])
    nt = len(params.chain.tendons)

    def zdot(t, z):
        return plant.tendon_forces(qd * t, qd, z, om * t, om)[2]

    z = solve_ivp(zdot, (0.0, 1.0), np.zeros(nt), rtol=1e-12, atol=1e-18).y[:, -1]
    Tp, Td, _, _ = plant.tendon_forces(qd, qd, z, om, om)
    A, _, _, _, Cin, Cout = joint_linear_model(params, None, lin, tensions=True)
    x = np.zeros(A.shape[0])
    x[0:2], x[2:4], x[6:8], x[8:10] = qd, qd, om, om  # [q, q', i, theta, omega] at t = 1 s
    T0 = plant.T0
    # the remainder is second order in the move (Dahl's z / mu_c term): 10x this move left 2.8e-4 of the
    # tensions' change at the motors, this one 2.8e-5 (sticking; frictionless it is exact). At the joint the
    # sticking sheath passes only (K - S) / (K + S) of it, so both are measured against the motors' change
    scale = np.abs(Tp - T0).max()
    for got, ref in ((Cin @ x, Tp - T0), (Cout @ x, Td - T0)):
        assert np.abs(got - ref).max() <= 1e-4 * scale + 1e-12, (got, ref)
    # and the chain's dynamics take the same tensions: the joints' torque is R_q^T T_out, the motors' load R_m^T T_in
    J, Jm = plant.J, plant.J_m
    assert np.allclose(A[2:4, :] * J[:, None], plant.R_q.T @ Cout - np.c_[np.diag(plant.env_stiffness_Nm_per_rad),
                                                                         np.zeros((2, 8))] - np.c_[
        np.zeros((2, 2)), np.diag(plant.B + plant.env_damping_Nms_per_rad), np.zeros((2, 6))], rtol=1e-12, atol=1e-9)
    om_rows = A[8:10, :] * Jm[:, None]
    assert np.allclose(om_rows[:, 0:2], -(plant.R_m.T @ Cin)[:, 0:2], rtol=1e-12)
    assert np.allclose(om_rows[:, 6:8], -(plant.R_m.T @ Cin)[:, 6:8], rtol=1e-12)


@pytest.mark.parametrize("sensor", ["proximal", "distal"])
def test_the_torque_loops_feedback_form_is_its_step(sensor):
    ctrl = joint_controller("joint_torque", wrist_env(), 1e-3, torque_sensor=sensor)
    K = ctrl.feedback()
    assert K.measures == ("motor+tension_in" if sensor == "proximal" else "motor+tension_out")
    rng = np.random.default_rng(4)
    ths, Ts = 1e-6 * rng.standard_normal((40, 2)), 1e-2 * rng.standard_normal((40, 4))
    ctrl.reset()
    x = np.zeros(K.A.shape[0])
    x[4:6] = ths[0]  # the first step has no previous reading: its difference is 0
    for k, (th, T) in enumerate(zip(ths, Ts, strict=True)):
        u = ctrl.step(k * 1e-3, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), th, tension_in=T, tension_out=T)
        y = np.r_[th, T]
        assert np.abs(u).max() < 24.0
        assert np.allclose(u, K.C @ x + K.D @ y, rtol=1e-11, atol=1e-14)
        x = K.A @ x + K.B @ y


@pytest.mark.parametrize("sensor", ["proximal", "distal"])
@pytest.mark.parametrize("lin", LINEARISATIONS)
def test_the_torque_loops_poles_are_python_controls_feedback(sensor, lin):
    params = wrist_env()
    ctrl = joint_controller("joint_torque", params, 1e-3, torque_sensor=sensor)
    A, B, _, Cth, Cin, Cout = joint_linear_model(params, FACTORS, lin, tensions=True)
    Cy = np.vstack([Cth, Cin if sensor == "proximal" else Cout])
    K = ctrl.feedback()
    plant = control.c2d(control.ss(A, B, Cy, np.zeros((Cy.shape[0], 2))), 1e-3, "zoh")
    loop = control.feedback(plant, control.ss(K.A, K.B, K.C, K.D, 1e-3), sign=1)
    ref = np.asarray(loop.poles())
    got = np.linalg.eigvals(joint_closed_loop(ctrl, params, FACTORS, lin))
    assert got.size == ref.size
    dist = np.abs(got[:, None] - ref[None, :]).min(axis=1)
    assert dist.max() <= 1e-8
    assert abs(np.abs(got).max() - np.abs(ref).max()) <= 1e-9


def test_the_check_passes_a_sensor_at_the_joint_and_fails_load_cells_at_the_motors():
    """The environments' stiffness is a factor of the torque loop's box (2^14 vertices). At the
    motors the sticking sheath's presliding spring puts the tendon's stiffness, not the
    environment's, in the loop: its gain is far above the design's and the loop is unstable
    even on the design chain (the sampled loop hunts instead: tests/sim/test_joint_torque_loop.py);
    frictionless, where T_in = T_out, both sensors are the same loop."""
    params = wrist_env()
    unc = joint_uncertainty(environment=True)
    assert "environment_stiffness" in unc.factors and len(unc.vertices()) == 2 ** 14
    distal = certify_joint_loop("joint_torque", params, samples=20, torque_sensor="distal")
    assert distal.conditions == {"nominal_stable": True, "stable_on_checked_plants": True}, distal.message
    assert distal.plants_checked == 2 ** 14 + 20 and not distal.ok
    # at the motors the design wrist itself fails (the check's nominal condition): its sticking linearisation
    ctrls = [joint_controller("joint_torque", params, 1e-3, torque_sensor=s) for s in ("proximal", "distal")]
    radii = [closed_loop_radius(c, params, {}, "frictionless") for c in ctrls]
    assert radii[0] == pytest.approx(radii[1], rel=1e-12) and radii[0] < 1.0
    assert closed_loop_radius(ctrls[0], params, {}, "sticking") > 1.0
    # a faster torque loop at the joint fails on the design wrist too (w_t = 300 rad/s against the inner 190)
    fast = joint_controller("joint_torque", params, 1e-3, torque_sensor="distal", torque_bandwidth_rad_s=300.0)
    assert max(closed_loop_radius(fast, params, {}, lin) for lin in LINEARISATIONS) > 1.0
