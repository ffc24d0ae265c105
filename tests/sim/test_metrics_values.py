"""run_metrics, limit_cycle and nominal_response against values known in closed form:
the rms of a sampled sine over whole periods (A / sqrt 2), the half peak-to-peak of a tail,
the step response of the nominal closed loop P_n C / (1 + P_n C) written out from (17)
and (18) and integrated by scipy, not by python-control."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal

import tsmdob
from tsmdob.sim import PI
from tsmdob.sim.metrics import DEFAULT_TAIL_FRACTION, limit_cycle, nominal_response, run_metrics, spectral_peak_Hz

DT = 1e-4
T = np.arange(10000) * DT  # 1 s: 50 periods of 50 Hz, 200 samples each


def _result(**over):
    """A run whose force error is 0.1 sin(2 pi 50 t) for t < 0.6 s and 0.05 sin(...) after,
    on a ramp reference, with one 0.5 N spike at t = 0 (where the sine is 0)."""
    s = np.sin(2 * np.pi * 50.0 * T)
    wave = np.where(T < 0.6 - DT / 2, 0.1, 0.05) * s
    reference = 1.0 + T  # a ramp: F + r is no oscillation around the mean, F - r is
    force = reference + wave
    force[0] = reference[0] + 0.5
    voltage = 2.0 * np.cos(2 * np.pi * 10.0 * T)  # rms sqrt(2) over 10 whole periods
    current = 0.1 * s
    current[123] = -3.0  # the peak is the largest |i|, here a negative one
    fields = dict(time=T, reference=reference, force=force, voltage=voltage, current=current,
                  meta={"wall_time_s": 1.25})
    fields.update(over)
    return SimpleNamespace(**fields)


def test_run_metrics_values():
    res = _result()
    m = run_metrics(res)
    # sum of sin^2 over whole periods of uniform samples is half the sample count:
    # 6000 samples at 0.1, 4000 at 0.05, plus the 0.5 spike
    mean_sq = (0.1**2 * 3000 + 0.05**2 * 2000 + 0.5**2) / 10000
    assert m["rms_error_N"] == pytest.approx(np.sqrt(mean_sq), rel=1e-9)
    assert m["max_error_N"] == pytest.approx(0.5, rel=1e-12)  # |e| at the spike, e = -0.5 there
    assert m["rms_deviation_from_nominal_N"] is None
    assert m["rms_voltage_V"] == pytest.approx(np.sqrt(2.0), rel=1e-9)
    assert m["peak_current_A"] == 3.0
    assert m["wall_time_s"] == 1.25
    # the default tail is the last 0.2 s: amplitude 0.05 N, 50 Hz
    assert m["limit_cycle_amplitude_N"] == pytest.approx(0.05, rel=1e-9)
    assert m["limit_cycle_frequency_Hz"] == pytest.approx(50.0, rel=1e-4)
    assert all(type(m[k]) is float for k in m if k != "rms_deviation_from_nominal_N")
    # a longer tail reaches back into the 0.1 N part
    m5 = run_metrics(res, tail_fraction=0.5)
    assert m5["limit_cycle_amplitude_N"] == pytest.approx(0.1, rel=1e-9)


def test_run_metrics_deviation_from_nominal():
    res = _result()
    y_n = res.force - 0.2 + 0.2 * np.sign(np.sin(2 * np.pi * 7.0 * T + 0.1))  # 0 or -0.4 off
    dev = res.force - y_n
    m = run_metrics(res, y_nominal=y_n)
    assert m["rms_deviation_from_nominal_N"] == pytest.approx(np.sqrt(np.mean(dev**2)), rel=1e-12)
    assert m["rms_deviation_from_nominal_N"] == pytest.approx(np.sqrt(0.5 * 0.4**2), rel=2e-2)
    m0 = run_metrics(res, y_nominal=res.force - 0.2)
    assert m0["rms_deviation_from_nominal_N"] == pytest.approx(0.2, rel=1e-9)


def test_limit_cycle_tail_boundaries():
    assert DEFAULT_TAIL_FRACTION == 0.2
    e = 0.5 + np.sin(2 * np.pi * 50.0 * T)
    amp, freq = limit_cycle(T, e)
    assert amp == pytest.approx(1.0, rel=1e-9) and freq == pytest.approx(50.0, rel=1e-4)
    # the whole run is a tail too
    amp, freq = limit_cycle(T, e, 1.0)
    assert amp == pytest.approx(1.0, rel=1e-9) and freq == pytest.approx(50.0, rel=1e-4)
    for bad in (0.0, -0.1, 1.5):
        with pytest.raises(ValueError) as err:
            limit_cycle(T, e, bad)
        assert str(err.value) == f"tail_fraction must be in (0, 1], got {bad}"
    # a tail of one sample: no oscillation, no frequency
    ramp = np.arange(10.0) ** 2
    amp, freq = limit_cycle(np.arange(10.0), ramp, 1e-9)
    assert amp == 0.0 and np.isnan(freq)
    # 8 samples in the tail give a frequency, 7 do not
    x = np.cos(np.pi * np.arange(32) / 2)  # period 4 samples: 0.25 per sample
    _, f8 = limit_cycle(np.arange(32.0), x, 0.25)
    assert f8 == pytest.approx(0.25, abs=0.5 / 8)  # within half a bin: two periods only
    _, f7 = limit_cycle(np.arange(28.0), x[:28], 0.25)
    assert np.isnan(f7)
    # the tail's amplitude is half its peak-to-peak about its own mean
    amp, _ = limit_cycle(np.arange(32.0), np.r_[np.zeros(24), [3.0, 1.0] * 4], 0.25)
    assert amp == pytest.approx(1.0)


def test_limit_cycle_on_runs_and_a_late_time_grid():
    t = 5.0 + T  # the grid's spacing, not its origin, sets the frequency
    rows = np.stack([0.3 * np.sin(2 * np.pi * 50.0 * t), 0.7 * np.sin(2 * np.pi * 125.0 * t)])
    amp, freq = limit_cycle(t, rows)
    np.testing.assert_allclose(amp, [0.3, 0.7], rtol=1e-4)
    np.testing.assert_allclose(freq, [50.0, 125.0], rtol=1e-4)
    assert np.shape(limit_cycle(t[:10], rows[:, :10])[1]) == (2,)
    assert np.isnan(limit_cycle(t[:10], rows[:, :10])[1]).all()


def test_spectral_peak_between_bins_on_both_sides():
    # tones a quarter bin below and above bin 20 of a 1000-sample record (bin = 1 Hz at dt = 1 ms)
    n, dt = 1000, 1e-3
    tt = np.arange(n) * dt
    for f0 in (19.75, 20.25, 20.0):
        assert spectral_peak_Hz(np.sin(2 * np.pi * f0 * tt + 0.4), dt) == pytest.approx(f0, abs=2e-3)
    # zero variance: bin 1
    assert spectral_peak_Hz(np.zeros(64), 1.0) == pytest.approx(1.0 / 64)
    # a tone on the last bin but one, with the last bin the larger neighbour
    k = np.arange(64)
    x = np.cos(2 * np.pi * 31.25 / 64 * k)
    assert spectral_peak_Hz(x, 1.0) == pytest.approx(31.25 / 64, abs=0.3 / 64)


def test_nominal_response_is_the_closed_loop_step_response():
    nom = tsmdob.load_preset("lee2025-nominal")
    pi = PI.from_params(nom)
    b, a1, a0 = nom.beta0, nom.alpha1, nom.alpha0
    kp, ki = pi.kp_V_per_N, pi.ki_V_per_Ns
    # T = P C / (1 + P C) with P = b / (a1 s + a0), eq. (17), and C = kp + ki / s, eq. (18)
    Tcl = signal.lti([b * kp, b * ki], [a1, a0 + b * kp, b * ki])
    t = np.linspace(0.0, 0.02, 2001)
    r = np.where(t >= 0.005, 2.0, 0.0) + 0.5 * np.sin(2 * np.pi * 60.0 * t)
    _, y_ref, _ = signal.lsim(Tcl, r, t)
    y = nominal_response(nom, pi, list(t), list(r))
    assert y.shape == t.shape
    np.testing.assert_allclose(y, y_ref, atol=2e-3 * np.max(np.abs(y_ref)))


def test_limit_cycle_removes_each_rows_own_mean():
    # rows far apart in level: a mean over all rows would leave each row's offset, whose
    # window leakage in bin 1 would swamp the 50 Hz tone
    t = T[:2000]
    rows = np.stack([100.0 + 0.1 * np.sin(2 * np.pi * 50.0 * t), -100.0 + 0.1 * np.sin(2 * np.pi * 50.0 * t)])
    amp, freq = limit_cycle(t, rows, 1.0)
    np.testing.assert_allclose(amp, [0.1, 0.1], rtol=1e-6)
    np.testing.assert_allclose(freq, [50.0, 50.0], rtol=1e-4)


def test_limit_cycle_of_a_vanishing_tail_is_its_last_sample():
    # 1 - 1e-17 rounds to 1: the tail is still the last sample, not empty
    amp, freq = limit_cycle(np.arange(10.0), np.arange(10.0) ** 2, 1e-17)
    assert amp == 0.0 and np.isnan(freq)


def test_spectral_peak_near_nyquist_and_near_dc():
    n = 64
    k = np.arange(n)
    # tones just below Nyquist (bin 32 is the last): the estimate stays within 0.15 bin
    for f in (31.35, 31.65):
        assert spectral_peak_Hz(np.cos(2 * np.pi * f / n * k), 1.0) * n == pytest.approx(f, abs=0.15)
    # all power in the last bin, at any amplitude: exactly Nyquist
    for a in (1.0, 1e-4):
        assert spectral_peak_Hz(a * np.cos(np.pi * k), 1.0) * n == pytest.approx(32.0, abs=0.05)
    # one period of a cosine: bin 1 exactly, whatever the window leaks into bin 0
    for a in (1.0, 1e-4):
        assert spectral_peak_Hz(a * np.cos(2 * np.pi * k / n), 1.0) * n == pytest.approx(1.0, abs=0.05)
    # 1.75 bins: between bins 1 and 2, not on bin 2
    assert spectral_peak_Hz(np.cos(2 * np.pi * 1.75 / 256 * np.arange(256) + 0.3), 1.0) * 256 == pytest.approx(
        1.75, abs=0.1)


def test_spectral_peak_of_a_small_tone_is_still_between_bins():
    tt = np.arange(1000) * 1e-3
    assert spectral_peak_Hz(1e-6 * np.sin(2 * np.pi * 20.25 * tt + 0.4), 1e-3) == pytest.approx(20.25, abs=2e-3)


def test_spectral_peak_keeps_a_lone_bin_on_its_bin():
    # windowed, this is a cosine on bin 10 alone (neighbours near 0, alpha < 1/2): no tone's
    # ratio, so no offset
    n = 128
    w = np.hanning(n)
    x = np.zeros(n)
    x[1:-1] = np.cos(2 * np.pi * 10 * np.arange(1, n - 1) / n) / w[1:-1]
    assert spectral_peak_Hz(x, 1.0) * n == pytest.approx(10.0, abs=1e-6)


def test_spectral_peak_of_silence_is_bin_1_without_warnings():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert spectral_peak_Hz(np.zeros(64), 1.0) == pytest.approx(1.0 / 64)
        np.testing.assert_allclose(spectral_peak_Hz(np.zeros((2, 64)), 0.5), [1.0 / 32, 1.0 / 32])
