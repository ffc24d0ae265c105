"""The lumped tendon-sheath joint plant (issue 27) against closed forms: Hooke's law without
friction, the capstan ratio (A6)/(A13) in steady sliding, the stiff-limit coupling under
slow motor motion, and friction that never adds energy (a hysteresis loop that is walked
around against the motion)."""

import numpy as np
import pytest

from tsmdob.params.joints import planar_wrist
from tsmdob.plant.joints import JOINT_MODELS, joint_model, lumped_tendon_np
from tsmdob.routing import static_joint_angles
from tsmdob.sim.joints import MotorSines, simulate_joint_chain

K, T0, PHI, MU, SIGMA = 1e6, 5.0, np.pi / 2, 0.15, 2e7  # Table 2: E A / l, a pretension, one arc of pi/2


def test_frictionless_tendon_is_a_spring_at_its_pretension():
    Tp, Td, zdot = lumped_tendon_np(1e-6, 1e-3, 0.0, 0.0, k=K, T0=T0, phi=PHI, mu_c=0.0, sigma=SIGMA,
                                    tension_only=True)
    assert Tp == pytest.approx(T0 + K * 1e-6, rel=1e-15) and Td == Tp and zdot == 0.0


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_steady_sliding_gives_the_capstan_ratio(direction):
    # Dahl's steady state z = mu_c sgn(x'): T_out = T_in exp(-mu_c phi sgn) (A6, A13)
    z = direction * MU
    Tp, Td, zdot = lumped_tendon_np(2e-6, direction * 1e-3, 0.0, z, k=K, T0=T0, phi=PHI, mu_c=MU, sigma=SIGMA,
                                    tension_only=True)
    assert Td / Tp == pytest.approx(np.exp(-direction * MU * PHI), rel=1e-14)
    assert zdot == pytest.approx(0.0, abs=1e-9)
    # the two tensions' mean-free form: T_p (1 + E) = 2 (T_0 + k delta)
    assert Tp * (1 + np.exp(-z * PHI)) == pytest.approx(2 * (T0 + K * 2e-6), rel=1e-14)


def test_a_slack_tendon_carries_nothing():
    Tp, Td, zdot = lumped_tendon_np(-1e-5, -1.0, 0.0, 0.0, k=K, T0=T0, phi=PHI, mu_c=MU, sigma=SIGMA,
                                    tension_only=True)
    assert Tp == 0.0 and Td == 0.0 and zdot == 0.0


def test_slow_frictionless_motion_follows_the_stiff_coupling():
    p = planar_wrist(coulomb_coefficient=0.0)
    res = simulate_joint_chain(p, MotorSines((0.1, 0.1), (0.5, 0.7)), 1.0, output_dt_s=1e-2)
    q, th = res.channels["joint_angle"], res.channels["motor_angle"]
    # the damping's lag B q' / (2 k_e r^2), largest on the grip (r = 3 mm, 18 N m/rad)
    lag = 5e-3 * np.max(np.abs(res.channels["joint_rate"])) / (2 * 1e6 * 0.003**2)
    assert np.max(np.abs(q - static_joint_angles(p, th))) < 1.5 * lag < 2e-3 * np.ptp(q)
    assert res.units["joint_angle"] == "rad" and res.meta["joints"] == ["pitch", "grip"]


def test_friction_opens_a_hysteresis_loop_and_takes_energy():
    p = planar_wrist()  # Dahl mu_c = 0.15
    res = simulate_joint_chain(p, MotorSines((0.1, 0.0), (2.0, 1.0)), 1.0, output_dt_s=1e-3)
    t = res.channels["time"]
    late = t >= 0.5
    Tin, th = res.channels["tension_in"][late, 0], res.channels["motor_angle"][late, 0]
    # the proximal tension over the motor angle: a loop walked so that the motor does work on
    # the tendon (the enclosed area rho_m int T_in d theta > 0 over whole cycles of pitch_a)
    work = np.trapezoid(Tin * 0.01, th)
    assert work > 0
    Tout = res.channels["tension_out"][late, 0]
    ratio = Tout / Tin
    assert ratio.min() == pytest.approx(np.exp(-MU * PHI), rel=2e-2)  # pulling: exp(-lambda)
    assert ratio.max() == pytest.approx(np.exp(MU * PHI), rel=2e-2)  # releasing: exp(+lambda)


def test_voltage_driven_motors_and_the_registry():
    assert set(JOINT_MODELS) == {"joint_angle", "joint_dynamic"}
    p = planar_wrist(coulomb_coefficient=0.0)
    res = simulate_joint_chain(p, [1.0, -1.0], 0.05, coupling="joint_dynamic", output_dt_s=1e-3)
    q, th = res.channels["joint_angle"][-1], res.channels["motor_angle"][-1]
    assert th[0] > 0 and th[1] < 0  # 1 V turns the motor positive
    assert np.allclose(q, static_joint_angles(p, th), rtol=3e-2)  # moving: the damping's lag, as above
    with pytest.raises(ValueError, match="coupling of a joint chain must be one of joint_angle, joint_dynamic"):
        joint_model(p, "stall")


def test_simulate_runs_a_joint_chain():
    from tsmdob.sim import simulate

    p = planar_wrist(coulomb_coefficient=0.0)
    res = simulate(p, "open_loop", MotorSines((0.05, 0.0), (1.0, 1.0)), 0.01, coupling="joint_angle")
    assert res.channels["joint_angle"].shape == (201, 2)
    with pytest.raises(ValueError, match="coupling of a joint chain"):
        simulate(p, "open_loop", [0.0, 0.0], 0.01)
