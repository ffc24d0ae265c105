"""Seeded sensor noise on noise-free simulated runs (shared by the identify tests)."""

import numpy as np


def noisy(run, names, std, seed):
    """Log columns of a run with seeded white noise of the given std per column."""
    rng = np.random.default_rng(seed)
    src = {"voltage_V": run.voltage, "current_A": run.current, "force_N": run.force, "tension_in_N": run.tension_in,
           "tension_out_N": run.tension_out, "proximal_displacement_m": run.proximal_displacement}
    cols = {"time_s": np.asarray(run.time)}
    for name in names:
        cols[name] = np.asarray(src[name]) + rng.normal(0.0, std.get(name, 0.0), run.time.size)
    return cols


NOISE = {"force_N": 0.01, "current_A": 1e-3, "tension_in_N": 0.05, "tension_out_N": 0.05,
         "proximal_displacement_m": 2e-8}
