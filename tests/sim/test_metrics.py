"""The limit-cycle frequency estimate is sub-bin: against tones of known frequency and
against zero crossings of a simulated limit cycle, independent of the run length."""

import numpy as np
import pytest

import tsmdob
from tsmdob.control import QFilter
from tsmdob.sim import PI, PIDOB, Step, simulate
from tsmdob.sim.metrics import limit_cycle, spectral_peak_Hz


def _zero_crossing_Hz(t, e, tail_fraction):
    """Reference: whole periods between the first and last upward mean crossings, each
    crossing placed by linear interpolation (an estimator independent of the spectrum)."""
    start = int(t.size * (1.0 - tail_fraction))
    t, e = t[start:], e[start:] - e[start:].mean()
    up = np.nonzero((e[:-1] < 0.0) & (e[1:] >= 0.0))[0]
    tc = t[up] - e[up] * (t[up + 1] - t[up]) / (e[up + 1] - e[up])
    return (tc.size - 1) / (tc[-1] - tc[0])


@pytest.mark.parametrize("duration_s", [0.3, 0.45, 0.6, 1.0])
@pytest.mark.parametrize("f0", [263.0, 140.8, 41.3])
@pytest.mark.parametrize("shape", ["sine", "square", "noisy"])
def test_frequency_of_a_known_tone_is_not_binned(duration_s, f0, shape):
    t = np.arange(0.0, duration_s, 1e-5)
    phase = 2 * np.pi * f0 * t + 0.3
    e = {"sine": np.sin(phase), "square": np.sign(np.sin(phase)),
         "noisy": np.sin(phase) + 0.2 * np.random.default_rng(1).standard_normal(t.size)}[shape]
    bin_Hz = 1.0 / (0.25 * duration_s)
    _, freq = limit_cycle(t, 0.5 + e, 0.25)
    # the bins are 13-4 Hz wide here: a binned peak would miss by up to half of that
    assert abs(freq - f0) < 0.02 * bin_Hz
    assert freq == pytest.approx(f0, rel=2e-3)


def test_spectral_peak_on_runs_and_on_the_last_bin():
    t = np.arange(0.0, 0.2, 1e-4)
    rows = np.stack([np.sin(2 * np.pi * f * t) for f in (101.3, 257.9, 612.4)])
    np.testing.assert_allclose(spectral_peak_Hz(rows, 1e-4), [101.3, 257.9, 612.4], rtol=1e-4)
    # one period of a tone in the tail (PI's tracking error of the 5 Hz reference over a
    # 0.2 s tail): bin 1, not pulled toward DC
    one = np.sin(2 * np.pi * 5.0 * np.arange(0.0, 0.2, 1e-4))
    assert spectral_peak_Hz(one, 1e-4) == pytest.approx(5.0, rel=1e-3)
    nyquist = np.cos(np.pi * np.arange(64))  # all power in the last bin: no neighbour above
    assert spectral_peak_Hz(nyquist, 1.0) == pytest.approx(0.5, abs=1.0 / 64)


@pytest.mark.slow
def test_a_simulated_cycle_has_one_frequency_for_every_run_length():
    """PI+DOB, tau = 3 ms, 5 N step at 1 us: the peak bin of the 0.2 tail is 16.7 Hz wide
    at 0.3 s and 11.1 Hz at 0.45 s; the estimate must agree with zero crossings and with
    itself far inside a bin."""
    real, nom = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
    ctrl = PIDOB(PI.from_params(nom), nom, QFilter.first_order(3e-3))
    freqs = []
    for duration_s in (0.3, 0.45):
        res = simulate(real, ctrl, Step(5.0), duration_s, step_s=1e-6)
        e = res.force - res.reference
        _, freq = limit_cycle(res.time, e, 0.2)
        assert freq == pytest.approx(_zero_crossing_Hz(res.time, e, 0.2), rel=3e-3)
        freqs.append(freq)
    assert freqs[0] == pytest.approx(freqs[1], rel=3e-3)
