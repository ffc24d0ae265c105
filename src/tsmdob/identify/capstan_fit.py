"""The capstan parameters of Appendix A from a pulling-and-loosening experiment.

From a log of the proximal tension T_in, the distal tension T_out (or the contact force,
T_out = F_ext h / rho_r) and, optionally, the proximal displacement delta(l) (or the motor
angle, delta = rho_l theta_l):

* lambda, by an output-error fit of the quasi-static hysteresis loop (A16) both ways
  (:func:`tsmdob.capstan.hysteresis_loop`: T_out = T_in exp(-lambda) while pulling,
  T_in exp(+lambda) while loosening, flat after each reversal) to the logged T_out;
  mu = lambda / (wrap angle of the route), (A13);
* the pretension T_0, the mean T_out of the first pull while the distal end has not
  moved yet (T_in exp(-lambda) <= T_0, (A14));
* the effective stiffness k_e and the backlash xi_B, by a fit of
  T_out - T_0 = k_e (delta(l) - xi_B), (A19)-(A20), to the first pull above the backlash;
  hence E A = k_e l (exp(lambda) - 1) / lambda, the inverse of (A20).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..capstan import hysteresis_loop
from .estimate import DEFAULT_CONFIDENCE, Estimate, IdentificationError, check_determined, fit_least_squares
from .log import RigLog

__all__ = ["CapstanFit", "fit_capstan", "first_pull"]


@dataclass(frozen=True)
class CapstanFit:
    """Appendix A's parameters fitted to one log.

    Attributes
    ----------
    friction_exponent : lambda = mu l / r (A13), -.
    coulomb_coefficient : mu = lambda / wrap, -; None without a route.
    pretension_N : T_0 (A9), N.
    effective_stiffness_N_per_m : k_e (A20), N/m; None without a displacement column.
    backlash_m : xi_B (A15), m; None without a displacement column.
    axial_stiffness_N : E A from k_e and lambda, N; None without a displacement column.
    rms_residual_N : rms of measured minus fitted T_out of the hysteresis-loop fit, N.
    tension_in, tension_out, fitted_tension_out : the loop as logged and as fitted (plots), N.
    displacement_m : delta(l) from the log's start, m (None without it).
    source : the log.
    """

    friction_exponent: Estimate
    coulomb_coefficient: Estimate | None
    pretension_N: Estimate
    effective_stiffness_N_per_m: Estimate | None
    backlash_m: Estimate | None
    axial_stiffness_N: Estimate | None
    rms_residual_N: float
    tension_in: np.ndarray
    tension_out: np.ndarray
    fitted_tension_out: np.ndarray
    displacement_m: np.ndarray | None
    source: str

    def to_dict(self) -> dict:
        """The estimates as JSON-ready dicts (without the arrays)."""
        keys = ("friction_exponent", "coulomb_coefficient", "pretension_N", "effective_stiffness_N_per_m",
                "backlash_m", "axial_stiffness_N")
        out = {k: getattr(self, k).to_dict() for k in keys if getattr(self, k) is not None}
        out["rms_residual_N"] = self.rms_residual_N
        return out


def first_pull(tension_in) -> int:
    """Index one past the end of the first pull: where T_in first falls clearly below its
    running maximum (by 1 % of the range), or the log's length.

    Parameters
    ----------
    tension_in : T_in samples, N.

    Returns
    -------
    int
    """
    T = np.asarray(tension_in, float)
    run = np.maximum.accumulate(T)
    drop = np.flatnonzero(run - T > 0.01 * max(np.ptp(T), 1e-300))
    return int(drop[0]) if drop.size else T.size


def fit_capstan(log: RigLog, *, force_per_tension: float | None = None, motor_pulley_radius_m: float | None = None,
                length_m: float | None = None, wrap_rad: float | None = None,
                confidence: float = DEFAULT_CONFIDENCE) -> CapstanFit:
    """Fit lambda, T_0, k_e and xi_B of Appendix A to a pull-and-loosen log.

    Parameters
    ----------
    log : a log with ``tension_in_N``, and ``tension_out_N`` or ``force_N``; for k_e and
        xi_B also ``proximal_displacement_m`` or ``motor_angle_rad``.
    force_per_tension : rho_r / h, to read T_out = F_ext / (rho_r / h) from ``force_N``
        when ``tension_out_N`` is absent.
    motor_pulley_radius_m : rho_l, m, to read delta = rho_l theta_l from ``motor_angle_rad``
        when ``proximal_displacement_m`` is absent.
    length_m : the tendon's free length l, m (for E A); None: E A not given.
    wrap_rad : the route's total wrap angle, rad (for mu = lambda / wrap); None: mu not given.
    confidence : the intervals' confidence level.

    Returns
    -------
    CapstanFit

    Raises
    ------
    LogError
        If a needed column is missing (or its conversion factor is not given).
    IdentificationError
        If T_in never rises, the loop does not determine lambda, or the first pull has too
        few points above the backlash for k_e and xi_B.
    """
    src = log.source
    log.require("tension_in_N", ("tension_out_N", "force_N"), purpose="the capstan fit")
    T_in = np.asarray(log["tension_in_N"], float)
    if "tension_out_N" in log:
        T_out = np.asarray(log["tension_out_N"], float)
    else:
        if force_per_tension is None:
            raise IdentificationError(f"{src}: reading T_out from 'force_N' needs rho_r/h (the base parameters' link)")
        T_out = np.asarray(log["force_N"], float) / force_per_tension
    if np.ptp(T_in) <= 0.0 or first_pull(T_in) < 3 or T_in[first_pull(T_in) - 1] <= T_in[0]:
        raise IdentificationError(f"{src}: 'tension_in_N' must rise first (a pull, then a release: "
                                  f"tsmdob identify --plan pull_release); it does not")
    T_out0 = float(T_out[0])
    scale = max(float(np.std(T_out)), 1e-12)

    def residual(x):
        return (hysteresis_loop(T_in, math.exp(x[0]), T_out0) - T_out) / scale

    # start from the spread of the logged ratio (pulling below, loosening above)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = T_out / T_in
    ratio = ratio[np.isfinite(ratio) & (ratio > 0) & (T_in > 0.1 * np.max(T_in))]
    lam0 = 0.5 * math.log(np.max(ratio) / np.min(ratio)) if ratio.size > 2 and np.max(ratio) > np.min(ratio) else 0.1
    fit = fit_least_squares(residual, [math.log(max(lam0, 1e-3))], ["lambda"], source=src, confidence=confidence,
                            diff_step=1e-4)
    lam = check_determined(fit.positive(0, "-", confidence), "lambda", src)
    rms = fit.rms_residual * scale
    fitted = hysteresis_loop(T_in, lam.value, T_out0)
    mu = None if wrap_rad is None else lam.scaled(1.0 / wrap_rad)

    from scipy import stats

    end = first_pull(T_in)
    pull_in, pull_out = T_in[:end], T_out[:end]
    flat = np.flatnonzero(pull_in * math.exp(-lam.value) <= T_out0)
    flat = flat if flat.size else np.array([0])
    T0 = float(np.mean(pull_out[flat]))
    h0 = float(stats.t.ppf(0.5 + 0.5 * confidence, max(fit.dof, 1))) * rms / math.sqrt(flat.size)
    T0_est = Estimate(T0, T0 - h0, T0 + h0, "N", confidence)

    disp = None
    if "proximal_displacement_m" in log:
        disp = np.asarray(log["proximal_displacement_m"], float)
    elif "motor_angle_rad" in log:
        if motor_pulley_radius_m is None:
            raise IdentificationError(f"{src}: reading delta(l) from 'motor_angle_rad' needs rho_l (the base "
                                      f"parameters' link)")
        disp = motor_pulley_radius_m * np.asarray(log["motor_angle_rad"], float)
    if disp is None:
        return CapstanFit(lam, mu, T0_est, None, None, None, rms, T_in, T_out, fitted, None, src)
    disp = disp - disp[0]
    # above the backlash on the first pull: the distal end has moved clearly (3 rms above T_0)
    moved = np.flatnonzero(pull_out > T0 + 3.0 * rms + 0.02 * (np.max(pull_out) - T0))
    if moved.size < 5:
        raise IdentificationError(f"{src}: the first pull has {moved.size} samples above the backlash; k_e and "
                                  f"xi_B need a pull that moves the distal end (pull harder or sample faster)")
    d, y = disp[:end][moved], pull_out[moved] - T0
    ke0 = float(np.polyfit(d, y, 1)[0])
    if not ke0 > 0.0:
        raise IdentificationError(f"{src}: T_out does not rise with the displacement on the first pull (slope "
                                  f"{ke0:.3g} N/m); check the sign of the displacement column")
    xb0 = float(np.mean(d - y / ke0))
    dscale = max(float(np.ptp(d)), 1e-300)
    sfit = fit_least_squares(lambda x: (math.exp(x[0]) * (d - x[1] * dscale) - y) / scale,
                             [math.log(ke0), xb0 / dscale], ["effective stiffness", "backlash"], source=src,
                             confidence=confidence)
    ke = check_determined(sfit.positive(0, "N/m", confidence), "the effective stiffness k_e", src)
    xb_lin = sfit.linear(1, "m", confidence)
    xb = Estimate(xb_lin.value * dscale, xb_lin.lower * dscale, xb_lin.upper * dscale, "m", confidence)
    EA = None
    if length_m is not None:
        factor = length_m * math.expm1(lam.value) / lam.value  # (A20) inverted: E A = k_e l (e^lambda - 1)/lambda
        EA = ke.scaled(factor, "N")
    return CapstanFit(lam, mu, T0_est, ke, xb, EA, rms, T_in, T_out, fitted, disp, src)
