"""The coupling of a tendon-driven chain derived from its routing (issue 27), against the
hand-derived closed form of the 2-DOF wrist and, on a random 3-joint chain, against a
finite difference of MuJoCo's geometric tendon path lengths (an independent path-length
function: tangent lines and arcs over the pulleys)."""

import numpy as np
import pytest

from tsmdob.params.joints import IdlerWrap, Joint, JointChain, JointChainParams, JointMotor, JointTendon, planar_wrist
from tsmdob.routing import (
    coupling_matrix,
    joint_matrix,
    joint_torques,
    motor_matrix,
    routing_residual,
    static_joint_angles,
    tendon_elongations,
)


def test_the_wrist_matches_its_hand_derived_closed_form():
    p = planar_wrist()
    rho, rp, ri, rg = 0.01, 0.004, 0.003, 0.003  # planar_wrist's pulleys
    # tendons pitch_a, pitch_b, grip_a, grip_b; the grip pair wraps the pitch idler on opposite sides
    assert np.array_equal(motor_matrix(p), [[rho, 0], [-rho, 0], [0, rho], [0, -rho]])
    assert np.array_equal(joint_matrix(p), [[rp, 0], [-rp, 0], [ri, rg], [-ri, -rg]])
    # l = 0 for every tendon: q_p = rho th_1 / r_p, q_g = (rho th_2 - r_i q_p) / r_g
    C = np.array([[rho / rp, 0.0], [-ri * rho / (rp * rg), rho / rg]])
    assert np.allclose(coupling_matrix(p), C, rtol=1e-14, atol=1e-15)
    assert routing_residual(p) < 1e-15
    th = np.array([0.1, -0.2])
    assert np.allclose(tendon_elongations(p, th, static_joint_angles(p, th)), 0.0, atol=1e-16)
    # virtual work: tau = R_q^T T
    T = np.array([1.0, 2.0, 3.0, 4.0])
    assert np.allclose(joint_torques(p, T), [rp * (1 - 2) + ri * (3 - 4), rg * (3 - 4)])


def test_an_inconsistent_routing_is_reported():
    p = planar_wrist()
    t = p.chain.tendons
    # both grip tendons over the idler on the same side: the pitch stretches one and slackens none
    bad = JointTendon("grip_b", "m_grip", -1, "grip", -1, wraps=(IdlerWrap("pitch", 1),))
    q = p.replace(chain=JointChain(p.chain.joints, p.chain.motors, (*t[:3], bad)))
    assert routing_residual(q) > 1e-3


def random_chain(seed):
    """Three parallel-axis joints, three motors, six tendons in pull-pull pairs; the tendons
    of joint k wrap the idlers of every joint before it, radii and motor sides at random."""
    rng = np.random.default_rng(seed)
    joints = tuple(Joint(f"j{k}", 1e-6, rng.uniform(0.0025, 0.004), idler_radii_m=(rng.uniform(0.0015, 0.0025),))
                   for k in range(3))
    motors = tuple(JointMotor(f"m{k}", rng.uniform(0.005, 0.015)) for k in range(3))
    tendons = []
    for k in range(3):
        wrapped = range(k)
        for side in (1, -1):
            tendons.append(JointTendon(f"t{k}{'ab'[side < 0]}", f"m{k}", side * int(rng.choice([1, -1]) if k else 1),
                                       f"j{k}", side, wraps=tuple(IdlerWrap(f"j{i}", side) for i in wrapped)))
    base = planar_wrist()
    return JointChainParams(JointChain(joints, motors, tuple(tendons)), base.motor, base.tendon, base.route,
                            base.friction, name=f"random{seed}")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_random_three_joint_chain_against_the_path_lengths_finite_difference(seed):
    pytest.importorskip("mujoco", reason="the path-length reference needs the optional extra tsmdob[mujoco]")
    from tsmdob.sim.mujoco_peer import mujoco_tendon_lengths

    p = random_chain(seed)
    rng = np.random.default_rng(100 + seed)
    h = 1e-6
    for q in rng.uniform(-0.3, 0.3, (5, 3)):
        steps = np.vstack([q + h * e for e in np.eye(3)] + [q - h * e for e in np.eye(3)])
        L = mujoco_tendon_lengths(p, steps, link_length_m=0.012)
        dL_dq = (L[:3] - L[3:]).T / (2 * h)  # tendons x joints
        # the path lengthens by dl = -R_q dq (the routing's sign convention); central
        # difference of an affine function: rounding only, ~1e-17 / 1e-6
        assert np.allclose(dL_dq, -joint_matrix(p), rtol=0, atol=1e-9)
