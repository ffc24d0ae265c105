"""Peers for the benchmark, above the kernel layer: RK4 on the plant's right-hand side."""

from __future__ import annotations

import numpy as np

from ..kernels.rk4 import run_rk4
from ..plant.model import StateLayout

__all__ = ["rk4_force"]


def rk4_force(prepared_model, ctrl, reference, duration_s, step_s, output_dt_s):
    """Run RK4 and return (time, F_ext) or raise RuntimeError if it blew up."""
    model = prepared_model
    lay = StateLayout(model.f, ctrl.nstates)
    n_steps = int(round(duration_s / step_s))
    every = max(1, int(round(output_dt_s / step_s)))
    t_half = np.arange(2 * n_steps + 1) * (0.5 * step_s)
    ref_half = np.asarray(reference(t_half), float)
    y = np.zeros(lay.size)
    out = np.full(n_steps // every + 1, np.nan)
    done = run_rk4(y, step_s, n_steps, ref_half, model.pars(step_s), model.phi, ctrl.A,
                   np.ascontiguousarray(ctrl.B), np.ascontiguousarray(ctrl.C), np.ascontiguousarray(ctrl.D),
                   every, out)
    if done < n_steps:
        raise RuntimeError(f"RK4 diverged at t = {done * step_s:.6g} s with step {step_s:g} s")
    return np.arange(out.size) * every * step_s, out
