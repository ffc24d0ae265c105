"""The sampled loop's measurement vector: a controller that declares the motor
measurements gets the encoder's floor-quantised angle at the sample instants, the
filtered difference of it, and the current; force-only controllers keep step(r, y)."""

import math

import numpy as np
import pytest

import tsmdob
from tsmdob.control import Capabilities
from tsmdob.control.sensors import encoder_resolution_rad
from tsmdob.sim import Step
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")


class Probe:
    """Applies a fixed voltage and keeps every measurement vector it is given."""

    kind = "probe"

    def __init__(self, measurements, volts=1.0):
        self.capabilities = Capabilities(continuous=False, sampled=True, measurements=measurements)
        self.volts, self.seen = volts, []

    def sampled_controller(self, settings):
        outer = self

        class Sampled:
            kind = "probe"

            def reset(self):
                outer.seen.clear()

            def step(self, r, y):
                outer.seen.append(np.array(y, float, copy=True))
                return outer.volts, 0.0

        return Sampled()


def test_the_encoder_angle_speed_and_current_reach_the_controller():
    Ts, n = 1e-4, 40
    probe = Probe(("motor_speed_rad_per_s", "force_N", "motor_angle_rad", "current_A"))
    st = SampledSettings(sample_time_s=Ts, encoder_counts_per_rev=4096, speed_filter_time_constant_s=3e-4)
    res = simulate_sampled(REAL, probe, 0.0, n * Ts, settings=st, coupling="dynamic", output_dt_s=Ts)
    seen = np.array(probe.seen)
    assert seen.shape == (n, 4)
    t = res.time
    k = np.arange(n)
    theta = np.interp(k * Ts, t, res.channels["theta"])  # the true angle at the sample instants
    d = encoder_resolution_rad(4096, REAL.motor.gear_ratio)
    np.testing.assert_allclose(seen[:, 2], d * np.floor(theta / d + 1e-9), atol=1e-15)
    assert np.ptp(seen[:, 2]) > 10 * d  # the shaft turned through many counts
    # the speed is the filtered difference of the read angle, not the true speed
    a = math.exp(-Ts / 3e-4)
    w = 0.0
    for j in range(1, n):
        w = a * w + (1 - a) * (seen[j, 2] - seen[j - 1, 2]) / Ts
        assert seen[j, 0] == pytest.approx(w, rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(seen[:, 3], np.interp(k * Ts, t, res.current), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(seen[:, 1], np.interp(k * Ts, t, res.force), atol=1e-12)
    assert res.channels["encoder_angle"].shape == t.shape and res.meta["encoder_counts_per_rev"] == 4096


def test_a_delay_delays_every_measurement_alike():
    Ts = 1e-4
    probe = Probe(("force_N", "motor_angle_rad"))
    simulate_sampled(REAL, probe, 0.0, 30 * Ts, settings=SampledSettings(sample_time_s=Ts, encoder_counts_per_rev=0),
                     coupling="dynamic")
    now = np.array(probe.seen)
    probe2 = Probe(("force_N", "motor_angle_rad"))
    simulate_sampled(REAL, probe2, 0.0, 30 * Ts, coupling="dynamic",
                     settings=SampledSettings(sample_time_s=Ts, encoder_counts_per_rev=0, delay_samples=2))
    late = np.array(probe2.seen)
    np.testing.assert_array_equal(late[2:], now[:-2])


def test_the_stall_coupling_has_no_shaft_to_read():
    with pytest.raises(ValueError, match="reads motor_angle_rad.*'stall' coupling.*dynamic"):
        simulate_sampled(REAL, Probe(("force_N", "motor_angle_rad")), 0.0, 1e-3)


def test_a_force_only_controller_still_gets_a_float():
    probe = Probe(("force_N",))
    simulate_sampled(REAL, probe, Step(1.0), 1e-3)
    assert all(np.ndim(y) == 0 for y in probe.seen)
