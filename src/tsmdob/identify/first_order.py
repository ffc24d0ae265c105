"""The first-order model (8)-(9)/(17), P(s) = beta_0 / (alpha_1 s + alpha_0), fitted to a log.

Output-error fit: the model's exact zero-order-hold response to the logged input (the
input held between samples, as a DAQ replays it) is compared with the logged output,
and :func:`scipy.optimize.least_squares` moves the DC gain K = beta_0/alpha_0 and the
time constant tau = alpha_1/alpha_0 (both as logarithms) and an output offset (the
sensor's zero). A first-order fit determines only these two ratios; alpha_0 is fixed to
the known armature resistance R_a (the paper's normalisation, alpha_0 = R_a in (17)),
so beta_0 = K R_a and alpha_1 = tau R_a.

What the fit measures is the plant's real first-order behaviour, not the data sheet's
L_a: with a compliant tendon the stretch turns the motor, whose back-EMF acts like an
extra inductance (``tsmdob.control.plant_tf.stretch_inductance_H``), so on the segment
plant alpha_1 is close to L_a + L_s while the tendon slides one way, and friction's
hysteresis (reversals) makes the fit a compromise between the pulling and loosening
gains when the excitation reverses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .estimate import DEFAULT_CONFIDENCE, Estimate, IdentificationError, check_determined, fit_least_squares
from .log import RigLog

__all__ = ["FirstOrderFit", "StaticGainFit", "first_order_response", "fit_first_order", "fit_static_gain"]


def first_order_response(time_s, u, gain: float, time_constant_s: float, offset: float = 0.0) -> np.ndarray:
    """Exact zero-order-hold response of K/(tau s + 1) to samples of its input.

    The input is held at ``u[k]`` over ``[t_k, t_{k+1})``; the state starts at the steady
    state of the first input, ``K u[0]``. Over a step of length dt the state goes
    ``x <- a x + (1 - a) K u`` with ``a = exp(-dt/tau)`` (the ZOH discretisation, as
    :func:`scipy.signal.cont2discrete` gives it).

    Parameters
    ----------
    time_s : 1-D array of strictly increasing sample times, s.
    u : the input at those times (V for voltage, A for current).
    gain : K, the DC gain (output unit per input unit).
    time_constant_s : tau > 0, s.
    offset : constant added to the output (the sensor's zero), output unit.

    Returns
    -------
    numpy.ndarray
        The output at the sample times.

    Raises
    ------
    ValueError
        If ``time_constant_s`` is not > 0.
    """
    from scipy import signal

    if not time_constant_s > 0.0:
        raise ValueError(f"time_constant_s must be > 0, got {time_constant_s!r}")
    t = np.asarray(time_s, float)
    u = np.asarray(u, float)
    dt = np.diff(t)
    du = u - u[0]
    if np.ptp(dt) <= 1e-9 * dt.mean():  # uniform sampling: one linear filter
        a = math.exp(-dt.mean() / time_constant_s)
        x = signal.lfilter([0.0, (1.0 - a) * gain], [1.0, -a], du)
    else:
        a = np.exp(-dt / time_constant_s)
        x = np.empty_like(du)
        x[0] = 0.0
        for k in range(dt.size):
            x[k + 1] = a[k] * x[k] + (1.0 - a[k]) * gain * du[k]
    return x + gain * u[0] + offset


@dataclass(frozen=True)
class FirstOrderFit:
    """A first-order model fitted to one log.

    Attributes
    ----------
    beta0, alpha1, alpha0 : the coefficients of (17) (alpha0 fixed to the given R_a,
        its interval a point); units output-unit ohm per input-unit... for voltage to
        force N/A, H and ohm.
    gain : K = beta0/alpha0 (e.g. N/V).
    time_constant_s : tau = alpha1/alpha0, s.
    offset : the fitted output offset.
    rms_residual : rms of measured minus fitted output.
    input, output : the log columns fitted.
    fitted : the model's response at the log's times (for plots).
    source : the log.
    """

    beta0: Estimate
    alpha1: Estimate
    alpha0: Estimate
    gain: Estimate
    time_constant_s: Estimate
    offset: Estimate
    rms_residual: float
    input: str
    output: str
    fitted: np.ndarray
    source: str

    def to_dict(self) -> dict:
        """The estimates as JSON-ready dicts (without the fitted response)."""
        return {"input": self.input, "output": self.output,
                **{k: getattr(self, k).to_dict() for k in ("beta0", "alpha1", "alpha0", "gain", "time_constant_s",
                                                           "offset")},
                "rms_residual": self.rms_residual}


_UNITS = {"voltage_V": "V", "current_A": "A", "force_N": "N"}


def fit_first_order(log: RigLog, resistance_ohm: float, *, input: str = "voltage_V", output: str = "force_N",
                    confidence: float = DEFAULT_CONFIDENCE) -> FirstOrderFit:
    """Fit P(s) = beta_0/(alpha_1 s + alpha_0) of (8)/(17) from ``input`` to ``output``.

    Parameters
    ----------
    log : the rig log.
    resistance_ohm : R_a, ohm: alpha_0 is fixed to it (a first-order fit identifies only
        K = beta_0/alpha_0 and tau = alpha_1/alpha_0).
    input, output : log columns, e.g. ``voltage_V`` to ``force_N`` (the paper's P) or
        ``voltage_V`` to ``current_A``.
    confidence : the intervals' confidence level.

    Returns
    -------
    FirstOrderFit

    Raises
    ------
    LogError
        If a column is missing.
    IdentificationError
        If the input does not move, the Jacobian is rank-deficient, or the interval of K
        or tau is wider than its value (too short or too poorly excited a log).
    """
    from ..params import validate as v

    R = v.positive("resistance_ohm", resistance_ohm)
    log.require(input, output, purpose=f"the first-order fit {input} -> {output}")
    t, u, y = log.time, log[input], log[output]
    src = log.source
    if np.ptp(u) <= 0.0:
        raise IdentificationError(f"{src}: column {input!r} is constant ({float(u[0])!r}); the first-order fit "
                                  f"needs an excitation (tsmdob identify --plan chirp)")
    dt_min = float(np.min(np.diff(t)))
    # variable projection on a grid of tau for a start: for fixed tau the model is linear in K, offset
    best = None
    for tau in np.geomspace(dt_min, max(log.duration_s / 3, 2 * dt_min), 25):
        basis = np.column_stack([first_order_response(t, u, 1.0, tau), np.ones_like(t)])
        coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
        ssr = float(np.sum((basis @ coef - y) ** 2))
        if best is None or ssr < best[0]:
            best = (ssr, tau, coef)
    _, tau0, (k0, c0) = best
    if not k0 > 0.0:
        raise IdentificationError(f"{src}: {output!r} does not follow {input!r} with a positive gain (best static "
                                  f"gain {k0:.3g}); check the signs and the columns")
    scale = max(float(np.std(y)), 1e-12)

    def residual(x):
        return (first_order_response(t, u, math.exp(x[0]), math.exp(x[1]), x[2] * scale) - y) / scale

    fit = fit_least_squares(residual, [math.log(k0), math.log(tau0), c0 / scale], ["gain", "time constant",
                                                                                    "offset"],
                            source=src, confidence=confidence)
    unit_in, unit_out = _UNITS.get(input, "-"), _UNITS.get(output, "-")
    gain = check_determined(fit.positive(0, f"{unit_out}/{unit_in}", confidence), f"the gain {output}/{input}", src)
    tau = check_determined(fit.positive(1, "s", confidence), f"the time constant {input} -> {output}", src)
    off = fit.linear(2, unit_out, confidence)
    off = Estimate(off.value * scale, off.lower * scale, off.upper * scale, unit_out, confidence)
    fitted = first_order_response(t, u, gain.value, tau.value, off.value)
    return FirstOrderFit(
        beta0=gain.scaled(R, f"{unit_out} ohm/{unit_in}" if unit_in != "V" else f"{unit_out}/A"),
        alpha1=tau.scaled(R, "H"), alpha0=Estimate(R, R, R, "ohm", confidence), gain=gain, time_constant_s=tau,
        offset=off, rms_residual=fit.rms_residual * scale, input=input, output=output, fitted=fitted, source=src)


@dataclass(frozen=True)
class StaticGainFit:
    """A static gain ``output = gain input + offset`` fitted to one log.

    Attributes
    ----------
    gain, offset : the estimates.
    rms_residual : rms of measured minus fitted output.
    input, output : the log columns fitted.
    source : the log.
    """

    gain: Estimate
    offset: Estimate
    rms_residual: float
    input: str
    output: str
    source: str

    def to_dict(self) -> dict:
        """The estimates as JSON-ready dicts."""
        return {"input": self.input, "output": self.output, "gain": self.gain.to_dict(),
                "offset": self.offset.to_dict(), "rms_residual": self.rms_residual}


def fit_static_gain(log: RigLog, *, input: str = "current_A", output: str = "force_N",
                    confidence: float = DEFAULT_CONFIDENCE) -> StaticGainFit:
    """Fit ``output = gain input + offset``: at stall, F_ext = beta_0 i_a (eq. (7)), so the
    current-to-force gain is beta_0 itself, N/A, with no resistance needed.

    Parameters
    ----------
    log : the rig log.
    input, output : log columns.
    confidence : the intervals' confidence level.

    Returns
    -------
    StaticGainFit

    Raises
    ------
    LogError
        If a column is missing.
    IdentificationError
        If the input does not move or the gain's interval is wider than its value.
    """
    log.require(input, output, purpose=f"the static gain {input} -> {output}")
    u, y, src = log[input], log[output], log.source
    if np.ptp(u) <= 0.0:
        raise IdentificationError(f"{src}: column {input!r} is constant ({float(u[0])!r}); the gain needs it to move")
    basis = np.column_stack([u, np.ones_like(u)])
    fit = fit_least_squares(lambda x: basis @ x - y, np.linalg.lstsq(basis, y, rcond=None)[0], ["gain", "offset"],
                            source=src, confidence=confidence)
    unit = f"{_UNITS.get(output, '-')}/{_UNITS.get(input, '-')}"
    gain = check_determined(fit.linear(0, unit, confidence), f"the gain {output}/{input}", src)
    return StaticGainFit(gain, fit.linear(1, _UNITS.get(output, "-"), confidence), fit.rms_residual, input, output,
                         src)
