"""``simulate()``: the plant of :mod:`tsmdob.plant` under a controller, advanced by
the trapezoidal engine of :mod:`tsmdob.kernels.trapezoid`."""

from __future__ import annotations

import numbers
import time as _time
from dataclasses import dataclass

import numpy as np

from ..control.dob import ControllerSS
from ..kernels.trapezoid import COL, NCOL_FIXED, STATUS_MESSAGES, run_trapezoid
from ..params import _validate as v
from ..params.groups import TSMParams
from ..plant.model import PlantModel
from .controllers import PI, PIDOB, OpenLoop, controller_from_name
from .references import Reference, Step, paper_demo_reference
from .result import SimulationError, SimulationResult

__all__ = ["simulate", "DEFAULT_STEP_S", "controller_state_space", "trapezoid_matrices",
           "UNITS"]

#: Default engine step. Chosen from the convergence study in the tests and README:
#: at 1 us the engine agrees with tight solve_ivp runs to about 0.3-0.4 % of the peak
#: force on short windows (see README, "Numerical method").
DEFAULT_STEP_S = 1e-6
#: Default spacing of recorded samples.
DEFAULT_OUTPUT_DT_S = 5e-5

UNITS = {"time": "s", "reference": "N", "force": "N", "voltage": "V", "d_hat": "V",
         "current": "A", "tension_in": "N", "theta": "rad", "omega": "rad/s", "tension": "N",
         "friction": "N", "dahl": "-", "position": "m", "velocity": "m/s"}


def controller_state_space(controller, params: TSMParams, nominal: TSMParams | None = None
                           ) -> ControllerSS:
    if isinstance(controller, str):
        controller = controller_from_name(controller, params, nominal)
    if isinstance(controller, ControllerSS):
        return controller
    if isinstance(controller, OpenLoop | PI | PIDOB):
        return controller.state_space()
    raise ValueError(f"controller must be 'open_loop', 'pi', 'pi_dob', an OpenLoop, PI or PIDOB, "
                     f"or a ControllerSS, got {controller!r}")


def trapezoid_matrices(ctrl: ControllerSS, h: float):
    """x+ = M1 x + M2 (w + w+): the trapezoidal rule for x' = A x + B w."""
    n = ctrl.nstates
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 2))
    lhs = np.eye(n) - 0.5 * h * ctrl.A
    M1 = np.linalg.solve(lhs, np.eye(n) + 0.5 * h * ctrl.A)
    M2 = np.linalg.solve(lhs, 0.5 * h * ctrl.B)
    return M1, M2


def _as_reference(reference):
    if reference is None:
        return paper_demo_reference()
    if isinstance(reference, numbers.Real) and not isinstance(reference, bool):
        return Step(float(reference))
    if isinstance(reference, Reference) or callable(reference):
        return reference
    raise ValueError(f"reference must be a Reference, a callable r(t) or a number, got {reference!r}")


@dataclass(frozen=True)
class _Prepared:
    """Kernel inputs for one plant."""

    params: TSMParams
    coupling: str
    kind: str
    pars: np.ndarray
    phi: np.ndarray
    M1: np.ndarray
    M2: np.ndarray
    C: np.ndarray
    D: np.ndarray
    ref: np.ndarray
    n_steps: int
    every: int
    step_s: float

    @property
    def n_rec(self):
        return self.n_steps // self.every + 1

    @property
    def f(self):
        return self.phi.size

    @property
    def nc(self):
        return self.M1.shape[0]


def _prepare(params, controller, reference, duration_s, coupling, step_s, output_dt_s, nominal,
             force_tol_N, tension_limit_N) -> _Prepared:
    if not isinstance(params, TSMParams):
        raise ValueError(f"params must be a TSMParams, got {type(params).__name__}")
    duration_s = v.positive("duration_s", duration_s)
    step_s = v.positive("step_s", step_s)
    if step_s > duration_s:
        raise ValueError(f"step_s must be <= duration_s ({duration_s}), got {step_s}")
    out_dt = DEFAULT_OUTPUT_DT_S if output_dt_s is None else v.positive("output_dt_s", output_dt_s)
    if tension_limit_N is None:
        tension_limit_N = 0.05 * params.tendon.axial_stiffness_N
    tension_limit_N = v.positive("tension_limit_N", tension_limit_N)
    model = PlantModel(params, coupling)
    ctrl = controller_state_space(controller, params, nominal)
    ref = _as_reference(reference)
    n_steps = int(round(duration_s / step_s))
    every = max(1, int(round(out_dt / step_s)))
    t_grid = np.arange(n_steps + 1) * step_s
    r = np.asarray(ref(t_grid), float)
    if r.shape != t_grid.shape or not np.all(np.isfinite(r)):
        raise ValueError("reference must give one finite value per time point")
    M1, M2 = trapezoid_matrices(ctrl, step_s)
    pars = model.pars(step_s, force_tol_N=force_tol_N, tension_limit_N=tension_limit_N)
    return _Prepared(params, coupling, ctrl.kind, pars, model.phi, M1, M2,
                     np.ascontiguousarray(ctrl.C), np.ascontiguousarray(ctrl.D), r, n_steps, every,
                     step_s)


def _check_status(status, rec, diag, q=None, vel=None, z=None, xc=None):
    if status == 0:
        return
    rows = rec[~np.isnan(rec[:, 0])]
    last = rows[-1]
    state = {"current_A": last[COL["current"]], "tension_in_N": last[COL["tension_in"]],
             "force_N": last[COL["force"]], "voltage_V": last[COL["voltage"]]}
    for name, val in (("q_m", q), ("v_m_per_s", vel), ("z", z), ("controller_state", xc)):
        if val is not None:
            state[name] = val.copy()
    hint = ""
    if diag[1] < 0.0:
        hint += (f"; tensions had gone negative (min {diag[1]:.4g} N, first at "
                 f"t = {diag[0]:.6g} s): the segment springs push and a negative normal force "
                 "makes the friction feed energy in, so the loop is most likely unstable")
    elif status == 2:
        hint += "; try a smaller step_s"
    raise SimulationError(f"simulation stopped: {STATUS_MESSAGES[int(status)]}", float(diag[4]),
                          state, hint)


def _to_result(prep: _Prepared, rec, diag, wall, record_level) -> SimulationResult:
    rows = int(np.sum(~np.isnan(rec[:, 0])))
    rec = rec[:rows]
    f = prep.f
    b = NCOL_FIXED
    ch = {name: rec[:, j].copy() for name, j in COL.items()}
    if record_level >= 1:
        ch["tension"] = rec[:, b:b + f].copy()
        ch["friction"] = rec[:, b + f:b + 2 * f].copy()
        ch["dahl"] = rec[:, b + 2 * f:b + 3 * f].copy()
    if record_level >= 2:
        ch["position"] = rec[:, b + 3 * f:b + 4 * f].copy()
        ch["velocity"] = rec[:, b + 4 * f:b + 5 * f].copy()
    if prep.coupling == "stall":
        del ch["theta"], ch["omega"]
    meta = {
        "params": prep.params.name, "controller": prep.kind, "coupling": prep.coupling,
        "step_s": prep.step_s, "output_dt_s": prep.every * prep.step_s,
        "duration_s": prep.n_steps * prep.step_s, "wall_time_s": wall,
        "first_negative_tension_s": None if diag[0] < 0 else float(diag[0]),
        "min_tension_N": float(diag[1]),
        "newton_iterations_max": int(diag[2]),
        "newton_iterations_mean": float(diag[3] / max(prep.n_steps, 1)),
    }
    return SimulationResult(ch, {k: UNITS[k] for k in ch}, meta)


def _ncol(f, record_level):
    return NCOL_FIXED + (0, 3, 5)[record_level] * f


def _warm_up(prep: _Prepared):
    """Compile (or load from cache) the kernel outside the timed region, so that
    ``meta["wall_time_s"]`` is the simulation alone."""
    f = prep.f
    run_trapezoid(prep.pars, prep.phi, prep.M1, prep.M2, prep.C, prep.D, prep.ref[:2], np.zeros(f), np.zeros(f),
                  np.zeros(f), np.zeros(3), np.zeros(prep.nc), 1, 1, np.full((3, _ncol(f, 0)), np.nan), 0,
                  np.zeros(5))


def _run_one(prep: _Prepared, record_level: int) -> SimulationResult:
    _warm_up(prep)
    f = prep.f
    rec = np.full((prep.n_rec + 1, _ncol(f, record_level)), np.nan)
    q, vel, z = np.zeros(f), np.zeros(f), np.zeros(f)
    sc, xc = np.zeros(3), np.zeros(prep.nc)
    diag = np.zeros(5)
    t0 = _time.perf_counter()
    status, _ = run_trapezoid(prep.pars, prep.phi, prep.M1, prep.M2, prep.C, prep.D, prep.ref, q, vel,
                              z, sc, xc, prep.n_steps, prep.every, rec, record_level, diag)
    wall = _time.perf_counter() - t0
    _check_status(status, rec, diag, q, vel, z, xc)
    return _to_result(prep, rec, diag, wall, record_level)


def simulate(params: TSMParams, controller="pi", reference=None, duration_s: float = 1.0, *,
             coupling: str = "stall", step_s: float = DEFAULT_STEP_S,
             output_dt_s: float | None = None, nominal: TSMParams | None = None,
             record_states: bool = False, error_estimate: bool = False,
             force_tol_N: float = 1e-9, tension_limit_N: float | None = None) -> SimulationResult:
    """Simulate the motor-driven TSM of eqs. (1), (21)-(24) in closed loop.

    Parameters
    ----------
    params : the real plant.
    controller : ``"open_loop"`` (reference read as volts), ``"pi"`` (18), ``"pi_dob"``
        (Figure 2 with Q of (20)), an :class:`OpenLoop`, :class:`PI`, :class:`PIDOB`, or a
        :class:`~tsmdob.control.ControllerSS`. Named controllers take their gains and P_n
        from ``nominal`` (default: ``params`` itself).
    reference : a :mod:`~tsmdob.sim.references` signal, any vectorised ``r(t)`` in N, or a
        number (a step). Default: :func:`paper_demo_reference`.
    duration_s : simulated time.
    coupling : ``"stall"`` (paper) or ``"dynamic"`` (see :mod:`tsmdob.plant.model`).
    step_s : the engine's fixed step (default 1 us).
    output_dt_s : spacing of recorded samples (rounded to a whole number of steps;
        default 50 us or the step if larger).
    record_states : also record positions and velocities.
    error_estimate : also run at twice the step and report, in ``meta``, the largest and
        the rms difference of F_ext between the two (``error_estimate_N``,
        ``error_estimate_rms_N``), at half again the cost. For a run in the asymptotic
        regime this bounds the error for any order of convergence >= 1; friction runs
        with stick-slip are sensitive to perturbations (pointwise differences of ~0.1 %
        of the peak after a few ms at any step), and there it is an indicator only.
    force_tol_N : Newton tolerance on each segment's force balance.
    tension_limit_N : |T_in| or |T_out| beyond this stops the run as diverged; default
        0.05 E A (5 % strain, ten times the yield strain of steel).

    Raises :class:`SimulationError` with the time and state if the run diverges.
    """
    prep = _prepare(params, controller, reference, duration_s, coupling, step_s, output_dt_s, nominal,
                    force_tol_N, tension_limit_N)
    res = _run_one(prep, 2 if record_states else 1)
    if error_estimate:
        coarse = _run_one(_prepare(params, controller, reference, duration_s, coupling, 2 * step_s,
                                   prep.every * step_s, nominal, force_tol_N, tension_limit_N), 0)
        diff = res.force - np.interp(res.time, coarse.time, coarse.force)
        res.meta["error_estimate_N"] = float(np.max(np.abs(diff)))
        res.meta["error_estimate_rms_N"] = float(np.sqrt(np.mean(diff**2)))
    return res
