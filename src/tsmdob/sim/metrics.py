"""Tracking metrics of a run, including the deviation from the nominal closed loop
P_n C / (1 + P_n C) (computed with python-control on the same reference)."""

from __future__ import annotations

import numpy as np

from ..control.controllers import PI
from ..params.groups import TSMParams


def nominal_response(nominal: TSMParams, pi: PI, time, reference) -> np.ndarray:
    """y_n(t): the nominal closed loop driven by the sampled reference (linear interpolation)."""
    import control  # python-control stays out of the simulate import path (start-up time)

    from ..control import first_order_plant, nominal_closed_loop

    T = nominal_closed_loop(first_order_plant(nominal), pi.tf())
    return control.forced_response(T, T=np.asarray(time), U=np.asarray(reference)).outputs


#: Share of the run, at its end, that the limit-cycle metrics look at.
DEFAULT_TAIL_FRACTION = 0.2


def limit_cycle(time, error, tail_fraction: float = DEFAULT_TAIL_FRACTION):
    """Amplitude [N] and dominant frequency [Hz] of a sustained oscillation of ``error``
    (F_ext - r, or any signal) over the last ``tail_fraction`` of the run.

    The tail's mean is removed and the amplitude is half its peak-to-peak. The frequency
    is the peak of the tail's Hann-windowed spectrum (DC excluded), placed between bins:
    for a tone at bin k + delta the Hann window gives abs(X[k+1]) / abs(X[k]) = (1 + delta) /
    (2 - delta) exactly (Grandke's interpolation), so the estimate is not limited to the
    1 / T_tail grid of the bins (:func:`spectral_peak_Hz`). ``error`` may be 2-D
    (runs x time); ``time`` is the shared, uniform grid. With fewer than 8 samples in the
    tail the frequency is NaN. (A least-squares trend is not removed: over N periods of a
    square-wave cycle it would inflate the amplitude by about 3/N.)"""
    time = np.asarray(time, float)
    e = np.asarray(error, float)
    if not 0.0 < tail_fraction <= 1.0:
        raise ValueError(f"tail_fraction must be in (0, 1], got {tail_fraction}")
    n = e.shape[-1]
    start = min(int(n * (1.0 - tail_fraction)), n - 1)
    t, tail = time[start:], e[..., start:]
    tail = tail - tail.mean(axis=-1, keepdims=True)
    amplitude = 0.5 * (tail.max(axis=-1) - tail.min(axis=-1))
    if tail.shape[-1] < 8:
        return amplitude, np.full(np.shape(amplitude), np.nan)
    return amplitude, spectral_peak_Hz(tail, t[1] - t[0])


def spectral_peak_Hz(signal, dt_s: float):
    """Frequency [Hz] of the largest peak (DC excluded) of ``signal``'s Hann-windowed
    spectrum, interpolated between bins along the last axis.

    With the peak bin k and its larger neighbour k +/- 1, alpha = abs(X[k+/-1]) / abs(X[k])
    and the offset is delta = +/-(2 alpha - 1) / (alpha + 1), which is exact for a pure
    tone whose window images do not overlap (Grandke 1983, IEEE Trans. Instrum. Meas.
    32(2), 350-355); with fewer than about 3 periods in the signal the images overlap and
    the estimate is a few % off. A peak in bin 1 is not moved toward DC (bin 0 holds the
    window's leakage of the mean, not the tone). A signal of zero variance gives bin 1."""
    x = np.asarray(signal, float)
    n = x.shape[-1]
    spec = np.abs(np.fft.rfft(x * np.hanning(n), axis=-1))
    k = 1 + np.argmax(spec[..., 1:], axis=-1)
    last = spec.shape[-1] - 1
    take = lambda j: np.take_along_axis(spec, np.asarray(j)[..., None], axis=-1)[..., 0]  # noqa: E731
    peak, below, above = take(k), take(k - 1), take(np.minimum(k + 1, last))
    above = np.where(k == last, 0.0, above)
    below = np.where(k == 1, 0.0, below)  # bin 0 holds the window's DC leakage, not the tone's
    side = np.where(above >= below, 1.0, -1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = np.where(side > 0, above, below) / peak
        # a tone gives alpha in [1/2, 1], delta in [0, 1/2] toward the larger neighbour; a
        # ratio outside that is no tone's, and the peak stays on its bin
        delta = np.where(peak > 0, side * np.clip((2.0 * alpha - 1.0) / (alpha + 1.0), 0.0, 0.5), 0.0)
    return (k + delta) / (n * dt_s)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def run_metrics(result, y_nominal=None, tail_fraction: float = DEFAULT_TAIL_FRACTION) -> dict:
    """Tracking metrics of one run, with the limit-cycle amplitude and frequency of
    F_ext - r (:func:`limit_cycle`)."""
    e = result.reference - result.force
    amp, freq = limit_cycle(result.time, result.force - result.reference, tail_fraction)
    out = {
        "rms_error_N": _rms(e),
        "max_error_N": float(np.max(np.abs(e))),
        "rms_deviation_from_nominal_N": (None if y_nominal is None
                                         else _rms(result.force - y_nominal)),
        "rms_voltage_V": _rms(result.voltage),
        "peak_current_A": float(np.max(np.abs(result.current))),
        "wall_time_s": float(result.meta["wall_time_s"]),
        "limit_cycle_amplitude_N": float(amp),
        "limit_cycle_frequency_Hz": float(freq),
    }
    return out
