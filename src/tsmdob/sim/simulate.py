"""``simulate()``: the plant of :mod:`tsmdob.plant` under a controller, advanced by
the trapezoidal engine of :mod:`tsmdob.kernels.trapezoid`."""

from __future__ import annotations

import numbers
import time as _time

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


def simulate(params: TSMParams, controller="pi", reference=None, duration_s: float = 1.0, *,
             coupling: str = "stall", step_s: float = DEFAULT_STEP_S,
             output_dt_s: float | None = None, nominal: TSMParams | None = None,
             record_states: bool = False, force_tol_N: float = 1e-9,
             tension_limit_N: float | None = None) -> SimulationResult:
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
    step_s : the engine's fixed step.
    output_dt_s : spacing of recorded samples (rounded to a whole number of steps;
        default 50 us or the step if larger).
    record_states : also record positions and velocities.
    force_tol_N : Newton tolerance on each segment's force balance.
    tension_limit_N : |T_in| or |T_out| beyond this stops the run as diverged; default
        0.05 E A (5 % strain, ten times the yield strain of steel).

    Raises :class:`SimulationError` with the time and state if the run diverges.
    """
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
    n_rec = n_steps // every + 1
    t_grid = np.arange(n_steps + 1) * step_s
    r = np.asarray(ref(t_grid), float)
    if r.shape != t_grid.shape or not np.all(np.isfinite(r)):
        raise ValueError("reference must give one finite value per time point")

    f = model.f
    ncol = NCOL_FIXED + (5 if record_states else 3) * f
    rec = np.full((n_rec + 1, ncol), np.nan)
    q, vel, z = np.zeros(f), np.zeros(f), np.zeros(f)
    sc, xc = np.zeros(3), np.zeros(ctrl.nstates)
    M1, M2 = trapezoid_matrices(ctrl, step_s)
    diag = np.zeros(5)
    pars = model.pars(step_s, force_tol_N=force_tol_N, tension_limit_N=tension_limit_N)
    t0 = _time.perf_counter()
    status, done = run_trapezoid(pars, model.phi, M1, M2, np.ascontiguousarray(ctrl.C),
                                 np.ascontiguousarray(ctrl.D), r, q, vel, z, sc, xc, n_steps, every,
                                 rec, record_states, diag)
    wall = _time.perf_counter() - t0
    rows = int(np.sum(~np.isnan(rec[:, 0])))
    rec = rec[:rows]
    if status != 0:
        last = rec[-1]
        state = {"current_A": last[COL["current"]], "tension_in_N": last[COL["tension_in"]],
                 "force_N": last[COL["force"]], "voltage_V": last[COL["voltage"]],
                 "q_m": q.copy(), "v_m_per_s": vel.copy(), "z": z.copy(),
                 "controller_state": xc.copy()}
        hint = ""
        if diag[1] < 0.0:
            hint += (f"; tensions had gone negative (min {diag[1]:.4g} N, first at "
                     f"t = {diag[0]:.6g} s): the segment springs push and a negative normal force "
                     "makes the friction feed energy in, so the loop is most likely unstable")
        elif status == 2:
            hint += "; try a smaller step_s"

        raise SimulationError(f"simulation stopped: {STATUS_MESSAGES[int(status)]}",
                              float(diag[4]), state, hint)

    b = NCOL_FIXED
    ch = {name: rec[:, j].copy() for name, j in COL.items()}
    ch["tension"] = rec[:, b:b + f].copy()
    ch["friction"] = rec[:, b + f:b + 2 * f].copy()
    ch["dahl"] = rec[:, b + 2 * f:b + 3 * f].copy()
    if record_states:
        ch["position"] = rec[:, b + 3 * f:b + 4 * f].copy()
        ch["velocity"] = rec[:, b + 4 * f:b + 5 * f].copy()
    if coupling == "stall":
        del ch["theta"], ch["omega"]
    meta = {
        "params": params.name, "controller": ctrl.kind, "coupling": coupling,
        "step_s": step_s, "output_dt_s": every * step_s, "duration_s": n_steps * step_s,
        "wall_time_s": wall,
        "first_negative_tension_s": None if diag[0] < 0 else float(diag[0]),
        "min_tension_N": float(diag[1]),
        "newton_iterations_max": int(diag[2]),
        "newton_iterations_mean": float(diag[3] / max(n_steps, 1)),
    }
    return SimulationResult(ch, {k: UNITS[k] for k in ch}, meta)


