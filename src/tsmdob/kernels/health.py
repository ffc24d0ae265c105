"""What every engine records about a run and checks at every step, in one place."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .layout import DIAG, N_DIAG, STATUS


@njit(cache=True, inline="always", error_model="numpy")
def reset_diagnostics(diag):
    """Reset the diagnostics vector ``diag`` in place to its start-of-run values."""
    diag[DIAG.first_negative_tension_s] = -1.0
    diag[DIAG.min_tension_N] = np.inf
    diag[DIAG.newton_max] = 0.0
    diag[DIAG.newton_total] = 0.0
    diag[DIAG.failure_time_s] = -1.0
    diag[DIAG.steps] = 0.0
    diag[DIAG.steps_rejected] = 0.0
    for j in range(N_DIAG, diag.shape[0]):
        diag[j] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def step_health(diag, t, T_in, T, i_a, y, u, t_lim):
    """Track the lowest tension (and when one first went negative) and return the step's
    status (:data:`~tsmdob.kernels.layout.STATUS`): ok, a non-finite state, or a tension beyond the
    divergence limit."""
    tmin = T_in
    for j in range(T.shape[0]):
        if T[j] < tmin:
            tmin = T[j]
    if tmin < diag[DIAG.min_tension_N]:
        diag[DIAG.min_tension_N] = tmin
    if tmin < 0.0 and diag[DIAG.first_negative_tension_s] < 0.0:
        diag[DIAG.first_negative_tension_s] = t
    if not (math.isfinite(i_a) and math.isfinite(y) and math.isfinite(u)):
        return STATUS.non_finite
    if abs(T_in) > t_lim or abs(T[T.shape[0] - 1]) > t_lim:
        return STATUS.tension_limit
    return STATUS.ok


@njit(cache=True, inline="always", error_model="numpy")
def count_slack(diag, T, kt, h):
    """Add h to the slack time of every spring that is slack (zero tangent stiffness)
    or pushing (negative tension) at this step."""
    base = N_DIAG
    for j in range(T.shape[0]):
        if kt[j] == 0.0 or T[j] < 0.0:
            diag[base + j] += h


@njit(cache=True, inline="always", error_model="numpy")
def count_iterations(diag, it):
    """Add one step's Newton iteration count ``it`` to the total and the maximum in ``diag``."""
    diag[DIAG.newton_total] += it
    if it > diag[DIAG.newton_max]:
        diag[DIAG.newton_max] = it
