"""The reduced plant: the segment chain taken as massless, each segment a quasi-static
capstan element (the pure play limit of its friction), driven by the motor under the
stall coupling, and a linear controller; one scalar implicit equation per step.

Why it is valid: the chain's modes (11 kHz and up) are far above the loop, and Dahl's
pre-sliding displacement mu_c/sigma (7.5 nm for Table 2) is far below the stretch. With
m = 0 each segment's force balance is T_i - T_(i-1) = F_i, |F_i| <= mu_c N_i,
N_i = phi_i (T_(i-1) + T_i)/2, so T_i stays in the band
[T_(i-1) (1 - a_i)/(1 + a_i), T_(i-1) (1 + a_i)/(1 - a_i)], a_i = mu_c phi_i / 2, and
moves only when pushed to an edge: after a change of T_in the new profile is the old one
clipped to the bands, segment by segment from the motor end, until a segment does not
move (the discrete capstan's hysteresis). The stretch follows from the tensions
(q_1 = -(T_1 + ... + T_f)/k), and its back-EMF enters the motor's current:

    L i' + R i = u - (k_emf / k) d/dt (T_1 + ... + T_f),   T_in = k_torque i.

Over a step the trapezoidal rule for i, with the back-EMF's exact average
(k_emf/k)(S(n+1) - S(n))/h and the controller's y(n+1) = c_y T_f(n+1), gives one
monotone piecewise-linear equation for i(n+1), solved by a safeguarded Newton method.

It runs through the engine loop (:func:`tsmdob.kernels.loop.run_engine`: fixed or
adaptive steps, batches) with the hooks below; the state layout is the segment plant's
(v is zero, z_i = F_i/N_i the friction coefficient in use). ``plant`` is a
:class:`PlayStallPlant` (the fields of ``SEGMENT_PARAMS``; m, b and sigma unused).

Its adaptive step's error estimate is the trapezoidal rule's local error of the current,
(h^3/12) |d^3 i/dt^3|, the derivative from the third divided difference of i over the
last four step ends, taken to T_in (k_torque per A).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .health import step_health
from .layout import REC, SEGMENT_BLOCKS_IN_STATE, SEGMENT_PARAMS, index
from .loop import LOOP_HOOKS, PLANT_ENGINES, record_segments, run_engine

__all__ = ["PlayStallPlant", "play_profile", "current_local_error", "PS"]

PlayStallPlant = namedtuple("PlayStallPlant", SEGMENT_PARAMS)

#: The reduced plant's scalars: the current i_a, the tension sum S, the currents at the
#: two step ends before (i_prev, i_prev2), the step between those (h_prev2), the last
#: step's size (h_last), how many earlier step ends are known (0-2), and the solved
#: step's i(n+1), T_f(n+1) and S(n+1).
PS = index("PlayScalar", ("i_a", "S", "i_prev", "i_prev2", "h_prev2", "h_last", "history", "i1", "Tf1", "S1"))
N_PS = len(PS)
#: its workspace: tensions at the step start (T) and end (T1), frictions Fr, coefficients
#: z, positions q and (zero) velocities v, the segments' bands lo, hi, the scalars :data:`PS`
PlayWork = namedtuple("PlayWork", ("T", "T1", "Fr", "z", "q", "v", "lo", "hi", "s"))


@njit(cache=True, error_model="numpy")
def play_profile(T_old, T_in, lo, hi, T_new):
    """The tension profile after T_in changes: each T_i clipped to its band
    [lo_i T_(i-1), hi_i T_(i-1)], from the motor end, until one does not move.
    Returns (sum of T_i, T_f, d sum / d T_in, d T_f / d T_in)."""
    f = T_old.shape[0]
    left = T_in
    slope = 1.0  # d T_(i-1) / d T_in along the sliding front
    total = 0.0
    d_total = 0.0
    moving = True
    for i in range(f):
        if moving:
            if left >= 0.0:
                low, f_low, up, f_up = lo[i] * left, lo[i], hi[i] * left, hi[i]
            else:  # a negative tension flips the band
                low, f_low, up, f_up = hi[i] * left, hi[i], lo[i] * left, lo[i]
            x = T_old[i]
            if x < low:
                T_new[i] = low
                slope *= f_low
            elif x > up:
                T_new[i] = up
                slope *= f_up
            else:
                T_new[i] = x
                moving = False
                slope = 0.0
        else:
            T_new[i] = T_old[i]
        total += T_new[i]
        d_total += slope
        left = T_new[i]
    return total, T_new[f - 1], d_total, slope


@njit(cache=True, error_model="numpy")
def tension_positions(k, T, q):
    """q from the tensions T (the anchor fixed, springs of stiffness k), into q."""
    f = T.shape[0]
    for j in range(f - 1, -1, -1):
        q[j] = (q[j + 1] if j < f - 1 else 0.0) - T[j] / k


# ---- the engine loop's hooks for the reduced plant --------------------------------
@njit(cache=True, error_model="numpy")
def _create(plant, phi, state, nc):
    f = phi.shape[0]
    k, mu = plant.k, plant.mu_c
    lo = np.empty(f)
    hi = np.empty(f)
    for j in range(f):
        a = 0.5 * mu * phi[j]
        lo[j] = (1.0 - a) / (1.0 + a)
        hi[j] = (1.0 + a) / (1.0 - a)
    q = state[0:f].copy()
    T = np.empty(f)
    for j in range(f - 1):
        T[j] = k * (q[j + 1] - q[j])
    T[f - 1] = -k * q[f - 1]
    s = np.zeros(N_PS)
    s[PS.i_a] = state[SEGMENT_BLOCKS_IN_STATE * f]
    S = 0.0
    for j in range(f):
        S += T[j]
    s[PS.S] = S
    return PlayWork(T, np.empty(f), np.empty(f), np.zeros(f), q, np.zeros(f), lo, hi, s)


@njit(cache=True, inline="always", error_model="numpy")
def _force(plant, ws, h):
    return plant.c_y * ws.T[ws.T.shape[0] - 1]


@njit(cache=True, error_model="numpy")
def play_frictions(phi, T, T_in, Fr, z):
    """The massless balance's frictions F_i = T_i - T_(i-1) and the coefficients in use
    z_i = F_i / N_i, N_i = phi_i (T_(i-1) + T_i)/2, into Fr and z (arrays, called: see the
    kernel rules on workspace tuples)."""
    left = T_in
    for j in range(T.shape[0]):
        Fr[j] = T[j] - left
        N = 0.5 * phi[j] * (left + T[j])
        z[j] = Fr[j] / N if N != 0.0 else 0.0
        left = T[j]


@njit(cache=True, inline="always", error_model="numpy")
def _begin(plant, ws, phi, fresh, diag, t, y, u, t_lim):
    s = ws.s
    T = ws.T
    T_in = plant.k_torque * s[PS.i_a]
    play_frictions(phi, T, T_in, ws.Fr, ws.z)
    return step_health(diag, t, T_in, T, s[PS.i_a], y, u, t_lim)


@njit(cache=True, inline="always", error_model="numpy")
def _record(plant, ws, rec, row, record_level):
    tension_positions(plant.k, ws.T, ws.q)
    rec[row, REC.current] = ws.s[PS.i_a]
    rec[row, REC.tension_in] = plant.k_torque * ws.s[PS.i_a]
    rec[row, REC.tension_in_b] = 0.0
    rec[row, REC.theta] = 0.0
    rec[row, REC.omega] = 0.0
    rec[row, REC.proximal_displacement] = -ws.q[0]
    rec[row, REC.distal_displacement] = 0.0
    record_segments(rec, row, ws.T, ws.Fr, ws.z, ws.q, ws.v, record_level)


@njit(cache=True, inline="always", error_model="numpy")
def _electrics(plant):
    return plant.L, plant.R


@njit(cache=True, error_model="numpy")
def _solve(plant, ws, phi, h, h_prev, inv_a, gu, u_sum, y, first, ftol, it_cap):
    """i(n+1) from g(i1) = L (i1 - i)/h + R (i + i1)/2 + K_b (S(i1) - S)/h
    - (u + u0 + gu c_y T_f(i1))/2 = 0, a monotone piecewise-linear equation, by Newton's
    method safeguarded by bisection inside the bracket it has found."""
    k, c_y, L, R, k_tq = plant.k, plant.c_y, plant.L, plant.R, plant.k_torque
    s = ws.s
    i_a = s[PS.i_a]
    K_b = plant.k_emf / k  # back-EMF per unit rate of the tension sum
    c0 = -L * i_a / h + 0.5 * R * i_a - K_b * s[PS.S] / h - 0.5 * u_sum
    i1 = i_a
    lo_b, hi_b = -np.inf, np.inf
    it = 0
    converged = False
    while it < it_cap:
        it += 1
        S1, Tf1, dS, dTf = play_profile(ws.T, k_tq * i1, ws.lo, ws.hi, ws.T1)
        g = (L / h + 0.5 * R) * i1 + K_b * S1 / h - 0.5 * gu * c_y * Tf1 + c0
        dg = L / h + 0.5 * R + K_b * k_tq * dS / h - 0.5 * gu * c_y * k_tq * dTf
        if g > 0.0:
            hi_b = min(hi_b, i1)
        else:
            lo_b = max(lo_b, i1)
        # converged when the current's error is below what moves a force by ftol
        if abs(g) <= ftol * dg / k_tq:
            converged = True
            break
        nxt = i1 - g / dg
        if not (lo_b < nxt < hi_b) and math.isfinite(lo_b) and math.isfinite(hi_b):
            nxt = 0.5 * (lo_b + hi_b)  # a kink sent Newton out of the bracket: bisect
        if nxt == i1:
            converged = True
            break
        i1 = nxt
    if converged:
        S1, Tf1, _, _ = play_profile(ws.T, k_tq * i1, ws.lo, ws.hi, ws.T1)
        s[PS.i1], s[PS.Tf1], s[PS.S1] = i1, Tf1, S1
    return converged, False, it


@njit(cache=True, error_model="numpy")
def current_local_error(k_tq, i_prev2, i_prev, i_0, i_1, h_2, h_1, h):
    """The trapezoidal rule's local error of a step of the current, taken to T_in, N:
    k_tq (h^3/12) |d^3 i/dt^3|, the derivative being 6 times the third divided difference
    of the currents i_prev2, i_prev, i_0, i_1 at the step ends t_-2 .. t_1 (steps h_2, h_1,
    h between them; exact for a cubic)."""
    d1a = (i_prev - i_prev2) / h_2
    d1b = (i_0 - i_prev) / h_1
    d1c = (i_1 - i_0) / h
    d3 = ((d1c - d1b) / (h_1 + h) - (d1b - d1a) / (h_2 + h_1)) / (h_2 + h_1 + h)
    return k_tq * h * h * h / 12.0 * 6.0 * abs(d3)


@njit(cache=True, inline="always", error_model="numpy")
def _error(plant, ws, h_prev, h):
    s = ws.s
    if s[PS.history] < 2.0:
        return np.inf
    return current_local_error(plant.k_torque, s[PS.i_prev2], s[PS.i_prev], s[PS.i_a], s[PS.i1], s[PS.h_prev2],
                               h_prev, h)


@njit(cache=True, inline="always", error_model="numpy")
def _accept(plant, ws, diag, h):
    s = ws.s
    T = ws.T
    T1 = ws.T1
    for j in range(T.shape[0]):
        T[j] = T1[j]
    s[PS.i_prev2], s[PS.i_prev] = s[PS.i_prev], s[PS.i_a]
    s[PS.h_prev2], s[PS.h_last] = s[PS.h_last], h
    s[PS.history] = min(s[PS.history] + 1.0, 2.0)
    s[PS.i_a] = s[PS.i1]
    s[PS.S] = s[PS.S1]
    return plant.c_y * s[PS.Tf1]


@njit(cache=True, inline="always", error_model="numpy")
def _store(plant, ws, state, nc):
    f = ws.T.shape[0]
    tension_positions(plant.k, ws.T, ws.q)
    state[0:f] = ws.q
    state[f:2 * f] = 0.0
    state[2 * f:3 * f] = ws.z
    state[SEGMENT_BLOCKS_IN_STATE * f] = ws.s[PS.i_a]


PLAY_FAMILY = {"work_create": _create, "work_force": _force, "work_begin": _begin, "work_record": _record,
               "work_electrics": _electrics, "work_solve": _solve, "work_error": _error, "work_accept": _accept,
               "work_store": _store}
for _name, _table in LOOP_HOOKS.items():
    _table[PlayStallPlant] = PLAY_FAMILY[_name]
PLANT_ENGINES[PlayStallPlant] = run_engine
