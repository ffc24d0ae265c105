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
    (F_ext - r, or any signal) over the last ``tail_fraction`` of the run: the tail's
    mean is removed, the amplitude is half its peak-to-peak, the frequency the peak of
    its Hann-windowed spectrum (DC excluded). ``error`` may be 2-D (runs x time);
    ``time`` is the shared, uniform grid. With fewer than 8 samples in the tail the
    frequency is NaN. (A least-squares trend is not removed: over N periods of a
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
    spec = np.abs(np.fft.rfft(tail * np.hanning(tail.shape[-1]), axis=-1))
    freqs = np.fft.rfftfreq(tail.shape[-1], t[1] - t[0])
    frequency = freqs[1 + np.argmax(spec[..., 1:], axis=-1)]
    return amplitude, frequency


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
