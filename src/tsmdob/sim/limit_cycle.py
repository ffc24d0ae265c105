"""Limit-cycle prediction for a force loop around the sheath's hysteresis.

Three methods, all on the stall reading:

* ``full_orbit``: the full segment plant (Dahl friction, the chain's dynamics) at a
  5 us step, stepped to the operating point until its orbit settles: the most
  accurate, about 0.2 s per prediction;
* ``reduced_orbit``: the reduced plant (massless segments, pure-play friction,
  :mod:`tsmdob.plant.reduced`) stepped to the operating point and run until its orbit
  settles; the cycle's amplitude and frequency are measured by
  :func:`~tsmdob.sim.metrics.limit_cycle`. It can say "no limit cycle".
* ``describing_function``: harmonic balance with the play chain's two describing
  functions, T_in -> T_out (what the sensor sees) and T_in -> T_1 + ... + T_f (whose
  rate is the stretch's back-EMF), computed numerically for a biased sine T_in
  (the bias set so that the mean force is the operating point, as integral action
  makes it), closed through the motor's electrics and the controller's y -> u block:

      (L j w + R)/k_T + (k_emf/k) j w N_S(A) - c_y G_uy(j w) N_out(A) = 0.

:func:`predict_limit_cycle` returns all three and names the one it trusts most (the full
orbit). The reduced orbit misses what the play limit drops: Dahl's pre-sliding (a soft
sigma removes cycles that the play chain keeps) and the hunting of a slow integrator
that the play chain lets settle; the describing function runs 25-35 % low in amplitude
(README, "Why the DOB hunts").
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from ..control.registry import as_state_space
from ..kernels.play import play_profile
from ..plant.model import plant_model
from .metrics import limit_cycle
from .references import Step
from .simulate import simulate

__all__ = ["LimitCyclePrediction", "predict_limit_cycle", "linear_stability", "loop_transfers", "full_orbit",
           "reduced_orbit", "describing_function_cycle", "NO_CYCLE_BELOW_N"]

#: An oscillation of F_ext below this amplitude counts as no limit cycle.
NO_CYCLE_BELOW_N = 0.01


@dataclass(frozen=True)
class LimitCyclePrediction:
    """Whether a limit cycle is predicted at ``operating_point_N`` (N), with its amplitude (N),
    frequency (Hz) and the method used."""
    predicted: bool
    amplitude_N: float
    frequency_Hz: float
    method: str
    operating_point_N: float
    detail: str = ""

    def to_dict(self) -> dict:
        """The prediction as a JSON-ready dict (non-finite numbers as None)."""
        return {k: (None if isinstance(x, float) and not math.isfinite(x) else x) for k, x in asdict(self).items()}


def _orbit(params, controller, operating_point_N, nominal, duration_s, step_s, coupling, method, label):
    res = simulate(params, controller, Step(operating_point_N), duration_s, coupling=coupling, step_s=step_s,
                   output_dt_s=step_s, nominal=nominal)
    e = res.force - res.reference
    amp, freq = limit_cycle(res.time, e, 0.25)
    amp_before, _ = limit_cycle(res.time[: int(0.75 * res.time.size)], e[: int(0.75 * res.time.size)], 1 / 3)
    settled = abs(amp - amp_before) <= 0.05 * max(amp, NO_CYCLE_BELOW_N)
    predicted = bool(amp >= NO_CYCLE_BELOW_N)
    detail = f"{label}, {duration_s} s at {step_s:g} s; " + ("orbit settled" if settled else
                                                            f"orbit still changing ({amp_before:.3g} N before)")
    return LimitCyclePrediction(predicted, float(amp), float(freq) if predicted else float("nan"), method,
                                float(operating_point_N), detail)


def reduced_orbit(params, controller, operating_point_N: float, *, nominal=None, duration_s: float = 0.4,
                  step_s: float = 2e-5) -> LimitCyclePrediction:
    """The settled orbit of the reduced plant after a step to the operating point."""
    return _orbit(params, controller, operating_point_N, nominal, duration_s, step_s, "stall_reduced",
                  "reduced_orbit", "reduced plant")


def full_orbit(params, controller, operating_point_N: float, *, nominal=None, duration_s: float = 0.4,
               step_s: float = 5e-6) -> LimitCyclePrediction:
    """The settled orbit of the full segment plant after a step to the operating point
    (at 5 us the engine's limit-cycle amplitude is within 0.1 % of a converged run)."""
    return _orbit(params, controller, operating_point_N, nominal, duration_s, step_s, "stall", "full_orbit",
                  "full segment plant")


def _play_harmonics(T_in0, A, lo, hi, f, n_per=256, periods=3):
    """For T_in = T_in0 + A sin(theta), after settling periods: the mean and the half
    peak-to-peak of T_out, and the fundamentals (complex, per unit of T_in's sine) of
    T_out and of the tension sum."""
    T = np.full(f, T_in0 * np.prod(lo))  # any start: the first period forgets it
    T_new = np.empty(f)
    th = 2 * np.pi * np.arange(n_per) / n_per
    out = np.empty(n_per)
    tot = np.empty(n_per)
    for p in range(periods):
        for j in range(n_per):
            s, tf, _, _ = play_profile(T, T_in0 + A * math.sin(th[j]), lo, hi, T_new)
            T[:] = T_new
            if p == periods - 1:
                out[j], tot[j] = tf, s
    # x = a cos + b sin gives sum(x e^{-j th}) 2/N = a - j b; the gain on sin is (b + j a)/A
    basis = np.exp(-1j * th) * 2.0 / n_per
    return (float(np.mean(out)), 0.5 * float(out.max() - out.min()), 1j * np.sum(out * basis) / A,
            1j * np.sum(tot * basis) / A)


def describing_function_cycle(params, controller, operating_point_N: float, *, nominal=None,
                              n_amplitudes: int = 40) -> LimitCyclePrediction:
    """Harmonic balance with the play chain's describing functions (module docstring):
    for T_in's amplitude A the bias that puts the mean force at the operating point;
    the (A, w) that best balance F on a grid, refined by ``scipy.optimize.fsolve``. The
    amplitude reported is c_y times T_out's half peak-to-peak at the balance."""
    model = plant_model(params, "stall_reduced")
    g = dict(zip(model.param_names(), model.par_vector, strict=True))
    a = 0.5 * g["mu_c"] * model.phi
    lo, hi = (1 - a) / (1 + a), (1 + a) / (1 - a)
    G_uy = as_state_space(controller, params, nominal).ss()[0, 1]
    k_T, K_b, c_y = g["k_torque"], g["k_emf"] / g["k"], g["c_y"]
    target = operating_point_N / c_y  # mean T_out
    f = model.f

    def bias_for(A):
        # the mean of T_out rises with T_in0: bisect for the operating point
        lo_b, hi_b = target * 0.5, target / np.prod(lo) * 2.0
        for _ in range(30):
            mid = 0.5 * (lo_b + hi_b)
            if _play_harmonics(mid, A, lo, hi, f, 64, 2)[0] < target:
                lo_b = mid
            else:
                hi_b = mid
        return 0.5 * (lo_b + hi_b)

    def balance(A, w):
        """F(A, w) and the force amplitude at T_in amplitude A."""
        T0 = bias_for(A)
        _, half_pp, N_out, N_S = _play_harmonics(T0, A, lo, hi, f)
        F = (g["L"] * 1j * w + g["R"]) / k_T + K_b * 1j * w * N_S - c_y * complex(G_uy(1j * w)) * N_out
        return F, c_y * half_pp

    # coarse grid: |F| relative to the electrical impedance, over T_in amplitude and w
    w_grid = 2 * np.pi * np.geomspace(5.0, 5000.0, 300)
    Gw = np.array([complex(G_uy(1j * w)) for w in w_grid])
    Z = np.abs((g["L"] * 1j * w_grid + g["R"]) / k_T)
    T_mid = target / np.sqrt(np.prod(lo))
    best = (np.inf, None, None)
    for A in np.geomspace(0.01, 0.9, n_amplitudes) * T_mid:
        T0 = bias_for(A)
        _, half_pp, N_out, N_S = _play_harmonics(T0, A, lo, hi, f)
        if c_y * half_pp < NO_CYCLE_BELOW_N:
            continue
        F = (g["L"] * 1j * w_grid + g["R"]) / k_T + K_b * 1j * w_grid * N_S - c_y * Gw * N_out
        j = int(np.argmin(np.abs(F) / Z))
        if abs(F[j]) / Z[j] < best[0]:
            best = (abs(F[j]) / Z[j], A, w_grid[j])
    if best[1] is None:
        return LimitCyclePrediction(False, 0.0, float("nan"), "describing_function", float(operating_point_N),
                                    "the force does not move within the scanned T_in amplitudes")
    from scipy.optimize import fsolve

    def eqs(x):
        F, _ = balance(math.exp(x[0]), math.exp(x[1]))
        scale = abs((g["L"] * 1j * math.exp(x[1]) + g["R"]) / k_T)
        return [F.real / scale, F.imag / scale]

    x, info, ok, _ = fsolve(eqs, [math.log(best[1]), math.log(best[2])], full_output=True, xtol=1e-6)
    F, amp = balance(math.exp(x[0]), math.exp(x[1]))
    residual = float(np.max(np.abs(info["fvec"])))
    if ok != 1 or residual > 1e-3 or amp < NO_CYCLE_BELOW_N:
        return LimitCyclePrediction(False, 0.0, float("nan"), "describing_function", float(operating_point_N),
                                    f"no balance found (best relative residual {min(best[0], residual):.2g})")
    return LimitCyclePrediction(True, float(amp), float(math.exp(x[1]) / (2 * np.pi)), "describing_function",
                                float(operating_point_N), "harmonic balance on the play chain with the back-EMF path")


def predict_limit_cycle(params, controller, operating_point_N: float, *, nominal=None) -> dict:
    """{"limit_cycle": the most accurate prediction (the full orbit), "limit_cycle_methods":
    every method's} as dicts, plus the wall time each took."""
    out = {}
    for fn in (full_orbit, reduced_orbit, describing_function_cycle):
        t0 = time.perf_counter()
        p = fn(params, controller, operating_point_N, nominal=nominal)
        out[p.method] = {**p.to_dict(), "wall_time_s": time.perf_counter() - t0}
    return {"limit_cycle": out["full_orbit"], "limit_cycle_methods": out}


def linear_stability(params, controller, coupling: str = "dynamic", *, nominal=None) -> dict:
    """Is the frictionless segment plant (``linear_frictionless``) stable in closed loop with
    the controller's y -> u block? The unstable modes, if any, as frequency and growth rate."""
    import control

    model = plant_model(params, coupling)
    if not model.linear_chain:
        raise ValueError(f"coupling {model.name!r} has no linear chain model (linear_frictionless is for one "
                         f"tendon, a SingleTendonPlant)")
    P = model.linear_frictionless()
    loop = control.feedback(P, as_state_space(controller, params, nominal).ss()[0, 1], sign=1)
    poles = np.asarray(loop.poles())
    bad = poles[(poles.real > 0) & (poles.imag >= 0)]
    return {"coupling": coupling, "stable": bool(bad.size == 0),
            "unstable_modes": [{"frequency_Hz": float(abs(z.imag) / (2 * np.pi)), "growth_rate_per_s": float(z.real)}
                               for z in bad]}


def loop_transfers(params, controller, operating_point_N: float, *, nominal=None) -> dict:
    """The loop transfer -G_uy(s) P(s) (python-control) against the plant's linearisation
    in its two friction states, stall coupling: ``sliding``, the compliance-aware
    first-order model (capstan ratio e^-lambda, the stretch's back-EMF); ``sticking``,
    the segment plant with every segment held by Dahl's pre-sliding stiffness at the
    operating tension; and the controller's ``K_y`` = -G_uy."""
    from ..control import compliance_aware_plant

    model = plant_model(params, "stall")
    K_y = -as_state_space(controller, params, nominal).ss()[0, 1]
    T_op = operating_point_N / model.params.link.force_per_tension
    return {"K_y": K_y, "sliding": K_y * compliance_aware_plant(model.params),
            "sticking": K_y * model.linear_sticking(T_op)}
