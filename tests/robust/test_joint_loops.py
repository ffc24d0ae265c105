"""The joint loops' robust-stability checks (tsmdob.robust.joints): the linear chain against
the plant's own numpy right-hand side, the closed loop's poles against python-control's
c2d and feedback(), the controller's feedback form against its step, and the verdicts
against tight solve_ivp runs of the nonlinear plant (it does not settle where the check says unstable)."""

import math

import control
import numpy as np
import pytest

from tsmdob.control.joint_control import JOINT_CONTROLLERS, joint_controller
from tsmdob.params.joints import planar_wrist
from tsmdob.plant.joints import JointDynamicPlant
from tsmdob.robust.joints import (
    LINEARISATIONS,
    JointUncertainty,
    certify_joint_loop,
    chain_at_factors,
    closed_loop_radius,
    joint_closed_loop,
    joint_linear_model,
    joint_plants,
    joint_uncertainty,
)
from tsmdob.sim.joint_control import JointHold, simulate_joint_control

FACTORS = {"efficiency": 1.05, "gear_ratio": 0.95, "torque_constant_Nm_per_A": 1.1, "resistance_ohm": 0.9,
           "inductance_H": 1.2, "motor_inertia_kg_m2": 0.9, "motor_damping_Nms_per_rad": 1.1, "wrap_rad": 1.3,
           "motor_pulley_radius_m": 1.05, "joint_pulley_radius_m": 0.92, "tendon_stiffness_N_per_m": 1.1,
           "joint_inertia_kg_m2": 0.9, "joint_damping_Nms_per_rad": 1.1}


class _Hold:
    def __init__(self, u):
        self.u = u

    def value(self, t):
        return self.u


def _jacobian(plant, y0, u0, h=1e-7):
    """Central differences of the plant's numpy right-hand side (the reference) about (y0, u0)."""
    sig = _Hold(u0.copy())
    f = plant.rhs_factory(sig)
    n, m = y0.size, u0.size
    A, B = np.zeros((n, n)), np.zeros((n, m))
    for j in range(n):
        d = np.zeros(n)
        d[j] = h
        A[:, j] = (f(0.0, y0 + d) - f(0.0, y0 - d)) / (2 * h)
    for j in range(m):
        d = np.zeros(m)
        d[j] = h
        sig.u = u0 + d
        fp = f(0.0, y0)
        sig.u = u0 - d
        fm = f(0.0, y0)
        B[:, j] = (fp - fm) / (2 * h)
    return A, B


def _reduced_order(plant):
    """The plant's state indices in the linear model's order [q, q', i, theta, omega] (no z)."""
    lay = plant.layout()
    return np.r_[np.arange(lay.size)[lay.q], np.arange(lay.size)[lay.qd], np.arange(lay.size)[lay.i],
                 np.arange(lay.size)[lay.theta], np.arange(lay.size)[lay.omega]]


def test_the_frictionless_linear_chain_is_the_plants_jacobian_at_rest():
    params = chain_at_factors(planar_wrist(coulomb_coefficient=0.0), FACTORS)
    plant = JointDynamicPlant(params)
    A_ref, B_ref = _jacobian(plant, plant.rest_state(), np.zeros(2))
    keep = _reduced_order(plant)
    A, B, Cq, Cth = joint_linear_model(params)
    scale = np.abs(A_ref).max(axis=1, keepdims=True)[keep]
    assert np.abs(A - A_ref[np.ix_(keep, keep)]).max() <= 1e-6 * np.abs(A_ref).max()
    assert np.all(np.abs(A - A_ref[np.ix_(keep, keep)]) <= 1e-6 * scale + 1e-9)
    assert np.allclose(B, B_ref[keep], rtol=1e-7, atol=0.0)
    assert np.array_equal(Cq @ np.arange(A.shape[0]), [0, 1]) and np.array_equal(Cth @ np.arange(A.shape[0]), [6, 7])


def test_the_sticking_linear_chain_has_the_plants_modes_with_its_dahl_states():
    """With friction the plant's Jacobian at rest has the Dahl states too; they integrate the
    take-ups' rates (one conserved combination each, eigenvalue 0), and its other eigenvalues
    are the sticking model's."""
    params = planar_wrist()
    plant = JointDynamicPlant(params)
    A_ref, _ = _jacobian(plant, plant.rest_state(), np.zeros(2), h=1e-9)
    A, _, _, _ = joint_linear_model(params, linearisation="sticking")
    ev_ref = np.linalg.eigvals(A_ref)
    ev = np.linalg.eigvals(A)
    order = np.argsort(np.abs(ev_ref))
    assert np.all(np.abs(ev_ref[order[:4]]) <= 1e-9 * np.abs(ev_ref).max())  # the 4 Dahl states' combinations
    # (the sticking sheaths hold the chain: no free rigid motion left, unlike the frictionless chain's)
    assert np.abs(ev).min() > 10.0
    big_ref = np.sort_complex(ev_ref[order[4:]])
    big = np.sort_complex(ev)
    assert big.size == big_ref.size
    assert np.allclose(big, big_ref, rtol=1e-5)


def test_a_factor_set_is_the_chain_it_stands_for():
    params = planar_wrist()
    for lin in LINEARISATIONS:
        a = joint_linear_model(params, FACTORS, lin)
        b = joint_linear_model(chain_at_factors(params, FACTORS), None, lin)
        for x, y in zip(a, b, strict=True):
            assert np.allclose(x, y, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("name", list(JOINT_CONTROLLERS))
def test_the_feedback_form_is_the_controllers_step(name):
    # the linear feedback is the loop outside the integrators' deadband (joint_pid's default: half a count)
    ctrl = joint_controller(name, planar_wrist(), 1e-3, integrator_deadband_rad=0.0)
    K = ctrl.feedback()
    rng = np.random.default_rng(3)
    ys = 1e-6 * rng.standard_normal((40, 2))  # small: the voltage is never clipped
    ctrl.reset()
    x = np.zeros(K.A.shape[0])
    x[4:6] = ys[0]  # the first step has no previous reading: its difference is 0
    for k, y in enumerate(ys):
        q, th = (y, np.zeros(2)) if K.measures == "joint" else (np.zeros(2), y)
        u = ctrl.step(k * 1e-3, np.zeros(2), np.zeros(2), np.zeros(2), q, th)
        assert np.abs(u).max() < 24.0
        assert np.allclose(u, K.C @ x + K.D @ y, rtol=1e-11, atol=1e-14)
        x = K.A @ x + K.B @ y


@pytest.mark.parametrize("name", list(JOINT_CONTROLLERS))
@pytest.mark.parametrize("lin", LINEARISATIONS)
def test_the_closed_loops_poles_are_python_controls_feedback(name, lin):
    params = planar_wrist()
    ctrl = joint_controller(name, params, 1e-3)
    A, B, Cq, Cth = joint_linear_model(params, FACTORS, lin)
    K = ctrl.feedback()
    plant = control.c2d(control.ss(A, B, Cq if K.measures == "joint" else Cth, np.zeros((2, 2))), 1e-3, "zoh")
    loop = control.feedback(plant, control.ss(K.A, K.B, K.C, K.D, 1e-3), sign=1)
    ref = np.sort_complex(np.asarray(loop.poles()))
    got = np.sort_complex(np.linalg.eigvals(joint_closed_loop(ctrl, params, FACTORS, lin)))
    assert got.size == ref.size == A.shape[0] + K.A.shape[0]
    # each pole against its nearest python-control pole (the two axes' repeated poles pair either way)
    dist = np.abs(got[:, None] - ref[None, :]).min(axis=1)
    assert dist.max() <= 1e-9
    assert math.isclose(np.abs(got).max(), np.abs(ref).max(), rel_tol=1e-10)


def test_the_check_is_never_a_certificate_and_passes_the_default_gains():
    params = planar_wrist()
    for name in ("joint_pid", "motor_pid", "motor_pid_hysteresis"):
        c = certify_joint_loop(name, params, samples=50)
        assert c.conditions == {"nominal_stable": True, "stable_on_checked_plants": True}, c.message
        assert not c.ok and c.method == "sampled_check" and c.plants_checked == 8192 + 50
        assert c.status == "not certified: checked on 8242 plants"
        assert "certified" not in c.message.replace("not certified", "")


#: the bandwidths that track best on the design wrist (the defaults of an earlier version), rad/s
TRACKING_TUNED = {"joint_pid": 150.0, "motor_pid": 250.0, "motor_pid_hysteresis": 250.0}


def test_faster_loops_are_stable_nominally_and_unstable_at_box_corners_as_the_nonlinear_plant_is():
    """The bandwidths tuned for tracking alone (150 and 250 rad/s) are stable on the design
    chain but not at the corners where the loop gain is highest (the check's verdict), and the
    frictionless nonlinear plant at the worst corner diverges under solve_ivp while the design
    chain holds."""
    params = planar_wrist()
    unc = joint_uncertainty()
    sets = joint_plants(unc, 0)
    for name in JOINT_CONTROLLERS:
        c = certify_joint_loop(name, params, unc, samples=0, bandwidth_rad_s=TRACKING_TUNED[name])
        assert c.conditions["nominal_stable"] and not c.conditions["stable_on_checked_plants"]
        assert "unstable on" in c.message and c.status == "not certified: checked on 8192 plants"
    ctrl = joint_controller("motor_pid", params, 1e-3, bandwidth_rad_s=250.0)
    r = closed_loop_radius(ctrl, params, sets, "frictionless")
    worst = sets[int(np.argmax(r))]
    assert 1.01 < r.max() < 1.05  # the sticking linearisation's worst corner is 1.07
    hold = JointHold((0.05, -0.05), 0.05)
    runs = {}
    for key, plant in (("worst", chain_at_factors(planar_wrist(coulomb_coefficient=0.0), worst)),
                       ("design", planar_wrist(coulomb_coefficient=0.0))):
        loop = joint_controller("motor_pid", params, 1e-3, bandwidth_rad_s=250.0)
        res = simulate_joint_control(plant, loop, hold, 0.5, motor_encoder_counts=0, rtol=1e-9, atol=1e-12)
        e = res.channels["joint_angle"] - res.channels["joint_reference"]
        runs[key] = np.abs(e[res.channels["time"] > 0.4]).max()
    # the worst corner does not settle (it grows into a sustained oscillation, measured 0.0147 rad, held
    # there by the tension-only tendons and the voltage limit); the design chain settles
    assert runs["worst"] > 5e-3 and runs["design"] < 1e-4, runs


def test_a_bandwidth_that_destabilises_the_joint_loop_fails_and_the_plant_oscillates():
    params = planar_wrist(coulomb_coefficient=0.0)
    ctrl = joint_controller("joint_pid", params, 1e-3, bandwidth_rad_s=250.0)
    c = certify_joint_loop(ctrl, params, samples=0)
    assert not c.conditions["nominal_stable"] and not c.conditions["stable_on_checked_plants"]
    z = np.linalg.eigvals(joint_closed_loop(ctrl, params))
    assert np.abs(z).max() > 1.05
    tails = {}
    for bw in (250.0, 150.0):
        res = simulate_joint_control(params, "joint_pid", JointHold((0.05, -0.05), 0.05), 0.25,
                                     controller_options={"bandwidth_rad_s": bw}, rtol=1e-9, atol=1e-12)
        e = res.channels["joint_angle"] - res.channels["joint_reference"]
        tails[bw] = np.abs(e[res.channels["time"] >= 0.15]).max()
    # 250 rad/s oscillates (measured 0.024 rad over the last 0.1 s: grown, then held by the slack tendons and the
    # voltage limit); 150 rad/s holds within its joint encoder's hunting (0.00096 rad)
    assert tails[250.0] > 0.01 and tails[150.0] < 2e-3, tails


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="joint uncertainty factor must be one of .*got 'mass'"):
        JointUncertainty({"mass": (0.9, 1.1)})
    with pytest.raises(ValueError, match="wrap_rad must have lower <= upper, got \\(1.2, 1.1\\)"):
        JointUncertainty({"wrap_rad": (1.2, 1.1)})
    with pytest.raises(ValueError, match="linearisation must be one of"):
        joint_linear_model(planar_wrist(), linearisation="slipping")
    with pytest.raises(ValueError, match="margin must be < 1"):
        joint_uncertainty(1.5)
    with pytest.raises(ValueError, match="factors must name .*got 'stiffness'"):
        chain_at_factors(planar_wrist(), {"stiffness": 1.1})
