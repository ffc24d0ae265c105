"""The current-mode drive of the sampled loop: the amplifier's PI current loop against
python-control's discrete closed loop and the first-order closed form it is tuned for."""

import dataclasses
import math

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control.amplifier import CurrentAmplifier
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
#: no back-EMF, so the armature alone is the current loop's plant: L di/dt = v - R i
NO_EMF = REAL.replace(motor=dataclasses.replace(REAL.motor, back_emf_constant_Vs_per_rad=0.0))


class ConstantCommand:
    """A force-only sampled controller that commands a fixed value."""

    kind = "constant"

    def __init__(self, value):
        self.value = value

    def sampled_controller(self, settings):
        outer = self

        class Sampled:
            kind = "constant"

            def reset(self):
                pass

            def step(self, r, y):
                return outer.value, 0.0

        return Sampled()


def test_the_amplifiers_gains_cancel_the_armature_pole():
    amp = CurrentAmplifier(1.8e-4, 2.6, 2000.0, 1e-5)
    kp, ki = amp.gains
    assert kp == pytest.approx(2 * math.pi * 2000 * 1.8e-4) and ki / kp == pytest.approx(2.6 / 1.8e-4)
    with pytest.raises(ValueError, match="current_loop_bandwidth_Hz"):
        CurrentAmplifier(1.8e-4, 2.6, 0.0, 1e-5)


def test_a_current_step_follows_the_discrete_loop_and_the_first_order_closed_form():
    Ta, i_cmd, n = 1e-5, 0.5, 60
    st = SampledSettings(sample_time_s=1e-4, drive="current", current_loop_bandwidth_Hz=2000.0,
                         current_loop_sample_time_s=Ta)
    res = simulate_sampled(NO_EMF, ConstantCommand(i_cmd), 0.0, n * Ta, settings=st, output_dt_s=Ta)
    t = np.arange(n) * Ta
    i_sim = np.interp(t, res.time, res.current)
    # python-control: the armature by ZOH at T_a, the PI (forward-Euler integrator) by ZOH
    L, R = REAL.motor.inductance_H, REAL.motor.resistance_ohm
    w = 2 * math.pi * 2000.0
    G = control.c2d(control.tf([1.0], [L, R]), Ta, "zoh")
    C = control.sample_system(control.tf([w * L, w * R], [1.0, 0.0]), Ta, "zoh")
    i_ref = np.asarray(control.forced_response(control.feedback(C * G, 1), t, i_cmd * np.ones(n)).outputs).ravel()
    np.testing.assert_allclose(i_sim, i_ref, atol=2e-3 * i_cmd)
    # and close to the continuous omega_c/(s + omega_c) it is tuned for (omega_c T_a = 0.13)
    i_ct = i_cmd * (1 - np.exp(-w * t))
    assert np.max(np.abs(i_sim - i_ct)) < 0.05 * i_cmd
    assert res.meta["drive"] == "current" and np.all(res.channels["current_command"] == i_cmd)


def test_the_supply_and_the_current_limit_bound_the_drive():
    st = SampledSettings(sample_time_s=1e-4, drive="current", v_max_V=3.0, current_limit_A=0.4)
    res = simulate_sampled(NO_EMF, ConstantCommand(2.0), 0.0, 2e-3, settings=st)
    assert np.max(np.abs(res.voltage)) <= 3.0 + 1e-12
    assert np.max(res.channels["current_command"]) == 0.4
    assert res.current[-1] == pytest.approx(0.4, rel=0.02)
    with pytest.raises(ValueError, match="current_loop_sample_time_s must divide"):
        simulate_sampled(NO_EMF, ConstantCommand(0.1), 0.0, 1e-3,
                         settings=SampledSettings(drive="current", current_loop_sample_time_s=3e-5))
    with pytest.raises(ValueError, match="sampling.drive"):
        SampledSettings(drive="torque")
