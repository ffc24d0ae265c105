"""Tracking metrics of a run, including the deviation from the nominal closed loop
P_n C / (1 + P_n C) (computed with python-control on the same reference)."""

from __future__ import annotations

import control
import numpy as np

from ..control import first_order_plant, nominal_closed_loop
from ..params.groups import TSMParams
from .controllers import PI


def nominal_response(nominal: TSMParams, pi: PI, time, reference) -> np.ndarray:
    """y_n(t): the nominal closed loop driven by the sampled reference (linear interpolation)."""
    T = nominal_closed_loop(first_order_plant(nominal), pi.tf())
    return control.forced_response(T, T=np.asarray(time), U=np.asarray(reference)).outputs


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def run_metrics(result, y_nominal=None) -> dict:
    e = result.reference - result.force
    out = {
        "rms_error_N": _rms(e),
        "max_error_N": float(np.max(np.abs(e))),
        "rms_deviation_from_nominal_N": (None if y_nominal is None
                                         else _rms(result.force - y_nominal)),
        "rms_voltage_V": _rms(result.voltage),
        "peak_current_A": float(np.max(np.abs(result.current))),
        "wall_time_s": float(result.meta["wall_time_s"]),
    }
    return out
