"""The Dahl stiffness sigma from the plateaus after the reversals of a pull-and-release log.

Dahl's law (the paper's eq. (21), :mod:`tsmdob.kernels.friction`) has
dz/dq = sigma (1 - z sgn(dq) / mu_c): right after a reversal a segment's friction
coefficient swings from +mu_c to -mu_c over a displacement of about mu_c / sigma (the
pre-sliding zone) instead of at once. Along the quasi-static loop of (A16) the output is
flat after a reversal until T_in reaches the other branch; on the segment chain this
plateau is rounded and tilted by an amount set by sigma (0.1 N of a 56 N loop at
sigma = 6e6 1/m against 2e7 1/m on lee2025-real's chain). Away from the reversals the
segments slide and sigma does not matter.

So sigma is fitted by output error on the full stall segment plant
(:func:`tsmdob.sim.simulate` with ``coupling="stall"``), driven open-loop by the logged
voltage (the ``open_loop`` controller reads its reference as volts). The log must start
at rest at the pretension T_0: its first voltage is what holds T_0 there, and the drive
adds its own holding voltage, so the reference is the logged voltage minus the first.

* c, a gain on the voltage above the first (rest) voltage that absorbs a small error of
  the motor's torque-to-tension gain: the least-squares ratio of the logged T_in - T_in(0)
  to the simulated one (one simulation; T_in is linear in the voltage, eq. (7));
* sigma: the misfit of T_out (or F_ext h / rho_r) in the windows after each reversal
  where the quasi-static loop of (A16) is flat, each lengthened by half its length, with
  each window's mean misfit taken off (the plateau's level moves with the gain and lambda
  as much as with sigma; sigma sets its shape), scaled by the noise level (from the
  column's second differences). T_out is a rough function of sigma at the 0.01 N level
  (single segments switch between sticking and slipping), so a local finite-difference
  Jacobian (scipy.optimize.least_squares) measures the roughness, not the slope: the
  misfit is evaluated on a coarse grid (sigma0/30 .. 30 sigma0, 17 points) and a fine one
  (11 points 0.1 apart in log sigma) around its best point, and a parabola through the
  fine grid's best 7 points gives log sigma;
* interval: cov = s^2 (J^T J)^-1 on log sigma with J^T J the parabola's curvature (the
  secant form of :mod:`.estimate`'s formula).

Measured limits (tests/identify/test_identify_friction_fit.py): with the rest of the plant
right, sigma = 6e6 1/m is recovered within -4 .. +10 % over four noise seeds; with lambda
0.9 % off or the efficiency 5 % off the misfit has no minimum and the fit refuses. So
sigma is only as good as mu, E and the motor gain it is fitted with.

Every evaluation is one simulation of the whole log (the friction state carries the
history); keep logs short (0.1 s is 0.1-0.2 s of computing at a 2 us step).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..capstan import hysteresis_loop
from ..params.groups import TSMParams
from .capstan_fit import first_pull
from .estimate import DEFAULT_CONFIDENCE, Estimate, IdentificationError, check_determined
from .log import RigLog

__all__ = ["DahlFit", "fit_dahl_stiffness", "reversal_windows", "DEFAULT_FRICTION_STEP_S"]

#: The engine step of the fit's simulations, s (the exact Dahl update is stable at any step).
DEFAULT_FRICTION_STEP_S = 2e-6
#: The coarse grid: sigma0 exp(+-COARSE_SPAN_LOG) in COARSE_POINTS points.
COARSE_SPAN_LOG = math.log(30.0)
COARSE_POINTS = 17
#: The fine grid: 2 FINE_HALF_POINTS + 1 points FINE_STEP_LOG apart in log sigma.
FINE_HALF_POINTS = 5
FINE_STEP_LOG = 0.1
#: The parabola through the fine grid's best point and FIT_HALF_POINTS either side.
FIT_HALF_POINTS = 3


@dataclass(frozen=True)
class DahlFit:
    """The Dahl stiffness fitted to one log.

    Attributes
    ----------
    dahl_stiffness_per_m : sigma, 1/m (``friction.dahl_stiffness_per_m``).
    voltage_gain : c, the fitted gain on the voltage above the holding voltage, -
        (1 when the given parameters' torque-to-tension gain is right).
    rms_residual_N : rms of measured minus simulated T_out in the windows, N.
    window : boolean mask of the log's samples whose T_out was fitted.
    tension_out, fitted_tension_out : T_out as logged and as simulated at the fit, N.
    evaluations : number of simulations the fit took.
    source : the log.
    """

    dahl_stiffness_per_m: Estimate
    voltage_gain: Estimate
    rms_residual_N: float
    window: np.ndarray
    tension_out: np.ndarray
    fitted_tension_out: np.ndarray
    evaluations: int
    source: str

    def to_dict(self) -> dict:
        """The estimates as JSON-ready dicts (without the arrays)."""
        return {"dahl_stiffness_per_m": self.dahl_stiffness_per_m.to_dict(),
                "voltage_gain": self.voltage_gain.to_dict(), "rms_residual_N": self.rms_residual_N,
                "evaluations": self.evaluations}


def reversal_windows(tension_in, tension_out0: float, lam: float) -> np.ndarray:
    """The samples after each reversal where the quasi-static loop (A16) holds T_out flat,
    each window lengthened by half its length (the rounded plateau's end).

    Parameters
    ----------
    tension_in : T_in samples, N.
    tension_out0 : T_out at the first sample, N.
    lam : lambda of (A13), -.

    Returns
    -------
    numpy.ndarray
        Boolean mask, True in the windows; the initial backlash (before the first
        reversal) is not in it.
    """
    T = np.asarray(tension_in, float)
    loop = hysteresis_loop(T, lam, tension_out0)
    flat = np.r_[False, np.diff(loop) == 0.0]
    flat[:first_pull(T)] = False
    mask = np.zeros(T.size, bool)
    edges = np.flatnonzero(np.diff(np.r_[0, flat.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        mask[a:min(T.size, b + (b - a) // 2)] = True
    return mask


def _noise_level(x) -> float:
    """The white-noise std of a piecewise-smooth signal: 1.4826 x the median absolute
    second difference over sqrt(6) (the second difference of white noise has variance
    6 s^2; the median ignores the corners); at least 1e-6 of the signal's range."""
    d2 = np.diff(np.asarray(x, float), 2)
    return max(1.4826 * float(np.median(np.abs(d2 - np.median(d2)))) / math.sqrt(6.0), 1e-6 * float(np.ptp(x)))


def fit_dahl_stiffness(log: RigLog, params: TSMParams, *, tension_noise_N: float | None = None,
                       step_s: float = DEFAULT_FRICTION_STEP_S,
                       confidence: float = DEFAULT_CONFIDENCE) -> DahlFit:
    """Fit the Dahl stiffness sigma (eq. (21)) to the plateaus after the reversals of a
    pull-and-release log, by output error on the full stall segment plant.

    Parameters
    ----------
    log : a log with ``voltage_V``, ``tension_in_N`` and ``tension_out_N`` or ``force_N``,
        whose T_in rises and then falls at least once (``tsmdob identify --plan
        pull_release``).
    params : the plant except sigma: mu (lambda), E, T_0 from the capstan fit of the same
        log, the motor (an error of its torque-to-tension gain is absorbed by c); its
        ``friction.dahl_stiffness_per_m`` is the starting point; Dahl friction.
    tension_noise_N : std of the T_in and T_out noise, N, the residuals' scale (None:
        estimated from each column's second differences).
    step_s : the engine step of the simulations, s.
    confidence : the interval's confidence level.

    Returns
    -------
    DahlFit

    Raises
    ------
    LogError
        If a needed column is missing.
    IdentificationError
        If the log has no reversal (T_in never falls after rising), the plant's friction
        is not Dahl's, or the log does not determine sigma (rank-deficient Jacobian or an
        interval wider than the value: sigma so large that the plateaus are pure play).
    """
    from ..sim import OpenLoop, PiecewiseLinear, simulate

    src = log.source
    log.require("voltage_V", "tension_in_N", ("tension_out_N", "force_N"), purpose="the Dahl stiffness fit")
    if params.friction.model != "dahl":
        raise IdentificationError(f"{src}: the Dahl stiffness fit needs friction.model = 'dahl', got "
                                  f"{params.friction.model!r}")
    t = np.asarray(log.time, float) - float(log.time[0])
    T_in = np.asarray(log["tension_in_N"], float)
    if "tension_out_N" in log:
        T_out = np.asarray(log["tension_out_N"], float)
    else:
        T_out = np.asarray(log["force_N"], float) / params.link.force_per_tension
    end = first_pull(T_in)
    if end >= T_in.size or end < 3:
        raise IdentificationError(f"{src}: T_in has no reversal (it never falls after rising), so nothing "
                                  f"determines the Dahl stiffness sigma; log a pull and a release (tsmdob identify "
                                  f"--plan pull_release)")
    lam = params.friction_exponent
    window = reversal_windows(T_in, float(T_out[0]), lam)
    if np.count_nonzero(window) < 5:
        raise IdentificationError(f"{src}: only {np.count_nonzero(window)} samples after the reversals; the Dahl "
                                  f"stiffness sigma needs the plateaus after them (sample faster or pull slower)")
    if tension_noise_N is None:
        noise_out = _noise_level(T_out)
    else:
        if not tension_noise_N > 0.0:
            raise ValueError(f"tension_noise_N must be > 0, got {tension_noise_N!r}")
        noise_out = float(tension_noise_N)
    dt = float(np.median(np.diff(t)))
    n_rec = max(1, int(round(dt / step_s)))
    out_dt = n_rec * step_s
    volts = np.asarray(log["voltage_V"], float)
    u = volts - volts[0]  # the log starts at rest: its first voltage holds T_0 (the drive adds its own)
    duration = float(t[-1])
    state = {"n": 0}

    def run(sigma, c):
        p = params.replace(friction=dataclasses.replace(params.friction, dahl_stiffness_per_m=sigma))
        ref = PiecewiseLinear(tuple(t), tuple(c * u))
        res = simulate(p, OpenLoop(), ref, duration, coupling="stall", step_s=step_s, output_dt_s=out_dt)
        state["n"] += 1
        ts = np.asarray(res.time, float)
        return np.interp(t, ts, res.tension_in), np.interp(t, ts, res.tension_out)

    # c: T_in - T_0 is linear in the voltage (the electrical part, eq. (7)); one simulation
    sigma0 = params.friction.dahl_stiffness_per_m
    sim_in, _ = run(sigma0, 1.0)
    x_in, y_in = sim_in - sim_in[0], T_in - T_in[0]
    if not float(x_in @ x_in) > 0.0:
        raise IdentificationError(f"{src}: the logged voltage does not move T_in in the model; check 'voltage_V'")
    c = float(x_in @ y_in) / float(x_in @ x_in)
    if not c > 0.0:
        raise IdentificationError(f"{src}: T_in falls where the model's rises with the logged voltage (gain "
                                  f"{c:.3g}); check the sign of 'voltage_V'")
    from scipy import stats

    e_in = y_in - c * x_in
    h_c = float(stats.t.ppf(0.5 + 0.5 * confidence, x_in.size - 1)) * math.sqrt(
        float(e_in @ e_in) / (x_in.size - 1) / float(x_in @ x_in))
    gain = Estimate(c, c - h_c, c + h_c, "-", confidence)

    x0 = math.log(sigma0)

    # each window's mean misfit is taken off: the plateau's level is the peak T_in times
    # e^-lambda, which a 0.05 % error of the gain or lambda moves as much as sigma does;
    # sigma sets the plateau's shape
    labels = np.cumsum(np.r_[True, np.diff(np.flatnonzero(window)) > 1]) - 1
    counts = np.bincount(labels)

    def misfit(x):
        e = (run(math.exp(x), c)[1] - T_out)[window]
        return e - (np.bincount(labels, e) / counts)[labels]

    def cost(x):
        r = misfit(x) / noise_out
        return float(r @ r)

    # T_out is a rough function of sigma at the 0.01 N level (single segments switch
    # between sticking and slipping), so a local derivative measures the roughness, not
    # the slope: a coarse grid over sigma0 / 30 .. 30 sigma0, a fine one around its best
    # point, and a parabola through the fine grid's best points
    coarse = x0 + np.linspace(-COARSE_SPAN_LOG, COARSE_SPAN_LOG, COARSE_POINTS)
    cc = np.array([cost(x) for x in coarse])
    kc = int(np.argmin(cc))
    if kc == coarse.size - 1 or np.ptp(cc) <= 1e-3 * cc.min():
        raise IdentificationError(f"{src}: the log does not determine the Dahl stiffness sigma: T_out after the "
                                  f"reversals fits best at the grid's largest sigma {math.exp(coarse[-1]):.3g} 1/m "
                                  f"or not at all (sigma so large that the plateaus after the reversals are pure "
                                  f"play, which does not depend on it)")
    fine = coarse[kc] + np.arange(-FINE_HALF_POINTS, FINE_HALF_POINTS + 1) * FINE_STEP_LOG
    fc = np.array([cost(x) for x in fine])
    kf = int(np.argmin(fc))
    sel = slice(max(0, kf - FIT_HALF_POINTS), kf + FIT_HALF_POINTS + 1)
    a2, a1, _ = np.polyfit(fine[sel] - fine[kf], fc[sel], 2)
    n = int(np.count_nonzero(window)) - counts.size  # one mean per window
    if not a2 > 0.0:
        raise IdentificationError(f"{src}: the log does not determine the Dahl stiffness sigma: the misfit of T_out "
                                  f"after the reversals has no minimum in sigma near {math.exp(fine[kf]):.3g} 1/m "
                                  f"(curvature {a2:.3g}; pure play?)")
    xs = float(np.clip(fine[kf] - a1 / (2.0 * a2), fine[sel][0], fine[sel][-1]))
    s2 = float(fc.min()) / (n - 1)  # residuals in units of the noise: s^2 ~ 1 for a model that fits
    half = float(stats.t.ppf(0.5 + 0.5 * confidence, n - 1)) * math.sqrt(s2 / a2)  # J^T J = a2, the curvature
    sigma = Estimate(math.exp(xs), math.exp(xs - half), math.exp(xs + half), "1/m", confidence)
    try:
        check_determined(sigma, "the Dahl stiffness sigma (friction.dahl_stiffness_per_m)", src)
    except IdentificationError as exc:
        raise IdentificationError(f"{exc}; sigma that large leaves the plateaus after the reversals pure play, "
                                  f"which does not depend on it") from None
    _, fitted = run(sigma.value, c)
    rms = float(np.sqrt(np.mean(misfit(xs) ** 2)))
    return DahlFit(sigma, gain, rms, window, T_out, fitted, state["n"], src)
