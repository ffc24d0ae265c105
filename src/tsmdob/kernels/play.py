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

Same signature and state layout as :func:`~tsmdob.kernels.trapezoid.run_trapezoid`
(v is zero, z_i = F_i/N_i the friction coefficient in use); ``plant`` is a
:class:`PlayStallPlant` (the fields of ``SEGMENT_PARAMS``; m, b and sigma unused).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .controller import controller_accept, controller_feedthrough, controller_outputs, controller_predict
from .health import count_iterations, reset_diagnostics, step_health
from .layout import DIAG, INP, SEGMENT_PARAMS, STEP
from .trapezoid import record_row

PlayStallPlant = namedtuple("PlayStallPlant", SEGMENT_PARAMS)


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
def run_play_chain(plant, phi, M1, M2, Cc, Dc, inputs, state, settings, n_steps, record_every, rec, record_level,
                   diag):
    """Advance the reduced plant ``n_steps`` steps (see the module docstring); the state
    (q from the tensions, z from the frictions, i_a, controller) is updated in place.
    Returns (status, steps done)."""
    f = phi.shape[0]
    nc = M1.shape[0]
    k, c_y, L, R = plant.k, plant.c_y, plant.L, plant.R
    k_tq, k_emf, mu = plant.k_torque, plant.k_emf, plant.mu_c
    h, ftol, max_iter, t_lim = (settings[STEP.h], settings[STEP.force_tol], int(settings[STEP.max_iter]),
                                settings[STEP.tension_limit])
    lo = np.empty(f)
    hi = np.empty(f)
    for j in range(f):
        a = 0.5 * mu * phi[j]
        lo[j] = (1.0 - a) / (1.0 + a)
        hi[j] = (1.0 + a) / (1.0 - a)
    q = state[0:f].copy()
    z = np.zeros(f)
    v = np.zeros(f)
    xc = state[3 * f + 3:3 * f + 3 + nc].copy()
    i_a = state[3 * f]
    T = np.empty(f)
    T1 = np.empty(f)
    Fr = np.empty(f)
    for j in range(f - 1):
        T[j] = k * (q[j + 1] - q[j])
    T[f - 1] = -k * q[f - 1]
    S = 0.0
    for j in range(f):
        S += T[j]
    xpred = np.empty(nc)
    gu = controller_feedthrough(M1, M2, Cc, Dc)
    K_b = k_emf / k  # back-EMF per unit rate of the tension sum
    y = c_y * T[f - 1]
    ym = y + inputs[0, INP.measurement]
    r = inputs[0, INP.reference]
    u, dh = controller_outputs(Cc, Dc, xc, r, ym)
    u += inputs[0, INP.voltage]
    reset_diagnostics(diag)
    row = 0
    status = 0
    step = 0
    for step in range(n_steps + 1):
        t = step * h
        T_in = k_tq * i_a
        left = T_in
        for j in range(f):
            Fr[j] = T[j] - left  # massless balance: F_i = T_i - T_(i-1)
            N = 0.5 * phi[j] * (left + T[j])
            z[j] = Fr[j] / N if N != 0.0 else 0.0
            left = T[j]
        status = step_health(diag, t, T_in, T, i_a, y, u, t_lim)
        if step % record_every == 0 or status != 0:
            if row < rec.shape[0]:
                for j in range(f - 1, -1, -1):  # positions from the tensions (anchor fixed)
                    q[j] = (q[j + 1] if j < f - 1 else 0.0) - T[j] / k
                record_row(rec, row, t, r, y, u, dh, i_a, T_in, 0.0, 0.0, 0.0, -q[0], 0.0, T, Fr, z, q, v,
                           record_level)
                row += 1
        if status != 0:
            diag[DIAG.failure_time_s] = t
            break
        if step == n_steps:
            break

        r1 = inputs[step + 1, INP.reference]
        m1 = inputs[step + 1, INP.measurement]
        u0 = controller_predict(M1, M2, Cc, Dc, xc, r, r1, ym, xpred) + inputs[step + 1, INP.voltage] + gu * m1
        # g(i1) = L (i1 - i)/h + R (i + i1)/2 + K_b (S(i1) - S)/h - (u + u0 + gu c_y T_f(i1))/2 = 0
        c0 = -L * i_a / h + 0.5 * R * i_a - K_b * S / h - 0.5 * (u + u0)
        i1 = i_a
        lo_b, hi_b = -np.inf, np.inf
        it = 0
        converged = False
        while it < max_iter:
            it += 1
            S1, Tf1, dS, dTf = play_profile(T, k_tq * i1, lo, hi, T1)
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
        count_iterations(diag, it)
        if not converged:
            diag[DIAG.failure_time_s] = t
            status = 2
            break
        S, Tf1, _, _ = play_profile(T, k_tq * i1, lo, hi, T1)
        for j in range(f):
            T[j] = T1[j]
        i_a = i1
        y = c_y * Tf1
        ym = y + m1
        controller_accept(M2, xpred, ym, xc)
        r = r1
        u, dh = controller_outputs(Cc, Dc, xc, r, ym)
        u += inputs[step + 1, INP.voltage]
    for j in range(f - 1, -1, -1):
        q[j] = (q[j + 1] if j < f - 1 else 0.0) - T[j] / k
    state[0:f] = q
    state[f:2 * f] = 0.0
    state[2 * f:3 * f] = z
    state[3 * f] = i_a
    state[3 * f + 3:3 * f + 3 + nc] = xc
    return status, step
