"""Reference runs: the numpy right-hand side of :mod:`tsmdob.plant.model` under
``scipy.integrate.solve_ivp`` (stiff solvers, Jacobian sparsity given). Slow, for
tests and benchmarks; results have the same channels as :func:`simulate`."""

from __future__ import annotations

import time as _time

import numpy as np
from scipy.integrate import solve_ivp

from ..kernels.trapezoid import PAR
from ..params.groups import TSMParams
from ..plant.model import PlantModel
from .result import SimulationError, SimulationResult
from .simulate import UNITS, _as_reference, controller_state_space

__all__ = ["simulate_ivp"]


def simulate_ivp(params: TSMParams, controller="pi", reference=None, duration_s: float = 0.01, *,
                 coupling: str = "stall", nominal: TSMParams | None = None,
                 method: str = "Radau", rtol: float = 1e-8, atol: float = 1e-12,
                 output_dt_s: float = 5e-5, max_step: float = np.inf) -> SimulationResult:
    model = PlantModel(params, coupling)
    ctrl = controller_state_space(controller, params, nominal)
    ref = _as_reference(reference)
    rhs, lay = model.rhs_factory(ctrl.A, ctrl.B, ctrl.C, ctrl.D, lambda t: float(ref(t)))
    y0 = np.zeros(lay.size)
    t_eval = np.arange(0.0, duration_s + 0.5 * output_dt_s, output_dt_s)
    t_eval = t_eval[t_eval <= duration_s]
    kw = {}
    if method in ("Radau", "BDF"):
        kw["jac_sparsity"] = model.jac_sparsity(ctrl.nstates)
    # solve_ivp's atol applies to every component: scale it per state kind
    f = model.f
    scale = np.ones(lay.size)
    scale[lay.q] = 1e-7  # m
    scale[lay.v] = 1e-4  # m/s
    scale[lay.z] = 1e-2
    t0 = _time.perf_counter()
    sol = solve_ivp(rhs, (0.0, duration_s), y0, method=method, t_eval=t_eval, rtol=rtol,
                    atol=atol * scale,
                    max_step=max_step, **kw)
    wall = _time.perf_counter() - t0
    if not sol.success:
        raise SimulationError(f"solve_ivp failed: {sol.message}", float(sol.t[-1]), {})
    Y = sol.y.T
    q, vel, z = Y[:, lay.q], Y[:, lay.v], Y[:, lay.z]
    i_a, th = Y[:, lay.i], Y[:, lay.theta]
    p = model.pars(1.0)
    k = p[PAR["k"]]
    T_in = k * (q[:, 0] + p[PAR["rho_l"]] * th) if coupling == "dynamic" else p[PAR["k_torque"]] * i_a
    T = np.empty_like(q)
    T[:, :-1] = k * (q[:, 1:] - q[:, :-1])
    T[:, -1] = -k * q[:, -1]
    left = np.column_stack([T_in, T[:, :-1]])
    F = z * 0.5 * model.phi * (left + T)
    r = np.asarray(ref(sol.t), float)
    y = p[PAR["c_y"]] * T[:, -1]
    W = np.column_stack([r, y])
    xc = Y[:, lay.xc]
    U = xc @ ctrl.C.T + W @ ctrl.D.T
    ch = {"time": sol.t, "reference": r, "force": y, "voltage": U[:, 0], "d_hat": U[:, 1],
          "current": i_a, "tension_in": T_in, "tension": T, "friction": F, "dahl": z,
          "position": q, "velocity": vel}
    if coupling == "dynamic":
        ch["theta"], ch["omega"] = th, Y[:, lay.omega]
    meta = {"params": params.name, "controller": ctrl.kind, "coupling": coupling,
            "method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev),
            "wall_time_s": wall, "duration_s": duration_s, "f": f}
    return SimulationResult(ch, {k_: UNITS[k_] for k_ in ch}, meta)
