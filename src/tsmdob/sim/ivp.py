"""Reference runs: the numpy right-hand side of the plant model
(:meth:`~tsmdob.plant.PlantModel.rhs_factory`) under ``scipy.integrate.solve_ivp``
(stiff solvers, Jacobian sparsity given). Slow, for tests and benchmarks; results
have the same channels as :func:`simulate`."""

from __future__ import annotations

import time as _time

import numpy as np
from scipy.integrate import solve_ivp

from ..control.registry import as_state_space
from ..kernels.layout import SEG
from ..params.groups import TSMParams
from ..plant.model import plant_model
from .engine import as_reference
from .result import SimulationError, SimulationResult

__all__ = ["simulate_ivp"]


def simulate_ivp(params: TSMParams, controller="pi", reference=None, duration_s: float = 0.01, *,
                 coupling: str = "stall", nominal: TSMParams | None = None,
                 method: str = "Radau", rtol: float = 1e-8, atol: float = 1e-12,
                 output_dt_s: float = 5e-5, max_step: float = np.inf) -> SimulationResult:
    """Simulate the plant model's numpy right-hand side with ``scipy.integrate.solve_ivp``.

    A reference for tests and benchmarks: slow, with the same channels as
    :func:`~tsmdob.sim.simulate`.

    Parameters
    ----------
    params : TSMParams or PlantModel
        The real plant, as for :func:`~tsmdob.sim.simulate`.
    controller : str or object, default "pi"
        As for :func:`~tsmdob.sim.simulate`.
    reference : Reference, callable or float, optional
        The force reference r(t), N, as for :func:`~tsmdob.sim.simulate`.
    duration_s : float, default 0.01
        Simulated time, s. Keep it short: the stiff chain costs minutes per simulated 10 ms.
    coupling : str, default "stall"
        The plant model's name (``tsmdob.plant.PLANT_MODELS``).
    nominal : TSMParams, optional
        The nominal plant that named controllers are designed on (P_n of eq. (9)).
    method : str, default "Radau"
        A ``solve_ivp`` method; for ``"Radau"`` and ``"BDF"`` the Jacobian's sparsity pattern
        is given.
    rtol : float, default 1e-8
        ``solve_ivp``'s relative tolerance.
    atol : float, default 1e-12
        ``solve_ivp``'s absolute tolerance, scaled per state kind (positions by 1e-7 m,
        velocities by 1e-4 m/s, Dahl states by 1e-2).
    output_dt_s : float, default 5e-5
        Spacing of the returned samples, s.
    max_step : float, default inf
        ``solve_ivp``'s largest step, s.

    Returns
    -------
    SimulationResult
        The channels of :func:`~tsmdob.sim.simulate`, with ``meta["nfev"]``.

    Raises
    ------
    SimulationError
        If ``solve_ivp`` fails.
    ValueError
        If the plant model has no smooth right-hand side (the reduced and pull-pull stall
        models).
    """
    model = plant_model(params, coupling)
    if not model.ode_reference:
        instead = f"coupling = {model.full_model!r}" if model.full_model else "a plant model that has one"
        raise ValueError(f"coupling {model.name!r} has no smooth right-hand side for solve_ivp (its plant model "
                         f"{type(model).__name__} is not an ODEReference); check its engine against {instead}")
    ctrl = as_state_space(controller, model.params, nominal)
    ref = as_reference(reference)
    rhs, lay = model.rhs_factory(ctrl.A, ctrl.B, ctrl.C, ctrl.D, lambda t: float(ref(t)))
    y0 = model.rest_state(ctrl.nstates)
    t_eval = np.arange(0.0, duration_s + 0.5 * output_dt_s, output_dt_s)
    t_eval = t_eval[t_eval <= duration_s]
    kw = {}
    if method in ("Radau", "BDF"):
        kw["jac_sparsity"] = model.jac_sparsity(ctrl.nstates)
    # solve_ivp's atol applies to every component: scale it per state kind
    scale = np.ones(lay.size)
    scale[lay.q] = 1e-7  # m
    scale[lay.v] = 1e-4  # m/s
    scale[lay.z] = 1e-2
    t0 = _time.perf_counter()
    sol = solve_ivp(rhs, (0.0, duration_s), y0, method=method, t_eval=t_eval, rtol=rtol,
                    atol=atol * scale, max_step=max_step, **kw)
    wall = _time.perf_counter() - t0
    if not sol.success:
        raise SimulationError(f"solve_ivp failed: {sol.message}", float(sol.t[-1]), {})
    Y = sol.y.T
    q, vel, z = Y[:, lay.q], Y[:, lay.v], Y[:, lay.z]
    i_a, th = Y[:, lay.i], Y[:, lay.theta]
    p = model.par_vector
    T_in = model.tension_in_states(q, i_a, th)
    thr, omr = (Y[:, lay.theta_r], Y[:, lay.omega_r]) if lay.joint else (np.zeros_like(th), np.zeros_like(th))
    _, T, F = model.forces_np(q, vel, z, T_in, thr, omr)
    r = np.asarray(ref(sol.t), float)
    y = model.distal_force_np(q, thr, omr)
    W = np.column_stack([r, y])
    U = Y[:, lay.xc] @ ctrl.C.T + W @ ctrl.D.T
    U[:, 0] += model.holding_voltage()
    ch = {"time": sol.t, "reference": r, "force": y, "voltage": U[:, 0], "d_hat": U[:, 1],
          "current": i_a, "tension_in": T_in[0] if isinstance(T_in, tuple) else T_in,
          "tension_in_b": T_in[1] if isinstance(T_in, tuple) else np.zeros_like(i_a),
          "proximal_displacement": model.proximal_displacement_np(q[:, 0], th),
          "distal_displacement": p[SEG.rho_r] * thr, "tension": T, "friction": F, "dahl": z,
          "position": q, "velocity": vel, "theta": th, "omega": Y[:, lay.omega]}
    ch = {k: val for k, val in ch.items() if k in model.channels}
    meta = {"params": model.params.name, "controller": ctrl.kind, "coupling": model.name,
            "method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev),
            "wall_time_s": wall, "duration_s": duration_s, "f": model.f}
    return SimulationResult(ch, {k: model.channels[k] for k in ch}, meta)
