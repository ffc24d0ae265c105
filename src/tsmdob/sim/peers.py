"""Peers for the benchmark, above the kernel layer: RK4 on the plant's right-hand side."""

from __future__ import annotations

import numpy as np

from ..kernels.rk4 import run_rk4

__all__ = ["rk4_force"]


def rk4_force(model, ctrl, reference, duration_s, step_s, output_dt_s):
    """Run RK4 on a :class:`~tsmdob.plant.PlantModel` under the continuous controller
    ``ctrl`` (a ControllerSS) and return (time, F_ext), or raise RuntimeError if it blew up."""
    lay = model.layout(ctrl.nstates)
    n_steps = int(round(duration_s / step_s))
    every = max(1, int(round(output_dt_s / step_s)))
    t_half = np.arange(2 * n_steps + 1) * (0.5 * step_s)
    ref_half = np.asarray(reference(t_half), float)
    y = np.zeros(lay.size)
    out = np.full(n_steps // every + 1, np.nan)
    A, B, C, D = (np.ascontiguousarray(x) for x in (ctrl.A, ctrl.B, ctrl.C, ctrl.D))
    done = run_rk4(model.kernel_plant(), model.phi, A, B, C, D, y, step_s, n_steps, ref_half, every, out)
    if done < n_steps:
        raise RuntimeError(f"RK4 diverged at t = {done * step_s:.6g} s with step {step_s:g} s")
    return np.arange(out.size) * every * step_s, out
