"""The MuJoCo cross-check of the 2-DOF wrist (issue 27): the same chain built in MJCF from
tsmdob's description, frictionless and stiff; needs the optional extra tsmdob[mujoco]."""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the MuJoCo cross-check needs the optional extra tsmdob[mujoco]")

from tsmdob.params.joints import planar_wrist  # noqa: E402
from tsmdob.routing import joint_matrix, static_joint_angles  # noqa: E402
from tsmdob.sim.joints import MotorSines, simulate_joint_chain  # noqa: E402
from tsmdob.sim.mujoco_peer import (  # noqa: E402
    chain_mjcf,
    mujoco_static_joint_angles,
    mujoco_tendon_lengths,
    simulate_mujoco,
)

WRIST = planar_wrist(coulomb_coefficient=0.0)


def test_tendon_lengths_are_the_routings_over_the_joints_range():
    q = np.random.default_rng(0).uniform(-0.7, 0.7, (200, 2))  # +/- 40 degrees
    L = mujoco_tendon_lengths(WRIST, q)
    assert np.max(np.abs(L + q @ joint_matrix(WRIST).T)) < 1e-15


def test_static_coupling_is_the_routings():
    for th in ([0.05, -0.08], [-0.1, 0.1], [0.1, 0.1]):
        assert np.allclose(mujoco_static_joint_angles(WRIST, th), static_joint_angles(WRIST, th), rtol=0, atol=1e-12)


def test_joint_motion_under_the_same_motor_motion_agrees_within_one_percent_of_the_range():
    sig = MotorSines((0.1, 0.1), (1.0, 1.5))
    mj = simulate_mujoco(WRIST, sig, 0.5, timestep_s=1e-5, output_dt_s=1e-3)
    ts = simulate_joint_chain(WRIST, sig, 0.5, output_dt_s=1e-3)
    q_ts = ts.channels["joint_angle"]
    err = np.max(np.abs(mj.channels["joint_angle"] - q_ts), axis=0) / np.ptp(q_ts, axis=0)
    assert np.all(err < 1e-2)  # the target
    assert np.all(err < 1e-4)  # measured 1.2e-5 (pitch) and 2.3e-6 (grip) of the range at 10 us steps
    assert np.max(np.abs(mj.channels["tension"] - ts.channels["tension_out"])) < 0.05  # N, of 5 N +/- 4 N


def test_the_mjcf_says_what_it_holds():
    xml = chain_mjcf(WRIST)
    assert xml.count("<spatial") == 4 and xml.count('type="hinge"') == 2 and 'armature="2e-06"' in xml
