"""A plain explicit peer for the benchmark: classical RK4 on the continuous plant,
built from the same chain and drive routines as the engine, compiled with numba. It
needs a step below the stability limit of the chain's top mode and of the Dahl
relaxation rate sigma |v| / mu_c; it is not used by ``simulate``. Fixed anchor only."""

from __future__ import annotations

import numpy as np
from numba import njit

from .chain import segment_forces_inline
from .distal import distal_force
from .drives import drive_back_emf, drive_shaft_rates, drive_tension
from .friction import friction_rate


@njit(cache=True, error_model="numpy")
def rhs(plant, phi, A, B, C, D, y, r, out):
    """dy/dt for y = [q, v, z, i_a, theta, omega, xc] at reference value r; the
    controller `x' = A x + B [r, y]`, `u = C[0] x + D[0] [r, y]`."""
    f = phi.shape[0]
    rhs_into(plant, phi, A, B, C, D, y, r, out, np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f),
             np.empty(f), np.empty(f))


@njit(cache=True, inline="always", error_model="numpy")
def rhs_into(plant, phi, A, B, C, D, y, r, out, q, v, z, G, T, F, kt):
    """:func:`rhs` with work arrays (q, v, z, G, T, F, kt of length f) from the caller."""
    f = phi.shape[0]
    nc = A.shape[0]
    for i in range(f):
        q[i] = y[i]
        v[i] = y[f + i]
        z[i] = y[2 * f + i]
    i_a, th, om = y[3 * f], y[3 * f + 1], y[3 * f + 2]
    T_in = drive_tension(plant, q, i_a, th)
    segment_forces_inline(plant, q, v, z, T_in, phi, G, T, F, kt, 0.0, 0.0)
    for i in range(f):
        out[i] = v[i]
        out[f + i] = G[i] / plant.m
        out[2 * f + i] = friction_rate(plant, z[i], v[i])
    yy = distal_force(plant, q, 0.0, 0.0, 1.0)[0]
    u = D[0, 0] * r + D[0, 1] * yy
    for a in range(nc):
        u += C[0, a] * y[3 * f + 3 + a]
    eb = drive_back_emf(plant, v, om)
    out[3 * f] = (u - plant.R * i_a - eb) / plant.L
    out[3 * f + 1], out[3 * f + 2] = drive_shaft_rates(plant, i_a, om, T_in)
    for a in range(nc):
        acc = B[a, 0] * r + B[a, 1] * yy
        for c in range(nc):
            acc += A[a, c] * y[3 * f + 3 + c]
        out[3 * f + 3 + a] = acc


@njit(cache=True, error_model="numpy")
def run_rk4(plant, phi, A, B, C, D, y, h, n_steps, ref_half, record_every, out_force):
    """RK4 with the reference sampled at half steps (ref_half[2n], [2n+1], [2n+2]).
    Returns the number of steps done (fewer if the state became non-finite)."""
    n = y.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    f = phi.shape[0]
    q, v, z, G, T, F, kt = np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f)
    row = 0
    for s in range(n_steps + 1):
        if s % record_every == 0 and row < out_force.shape[0]:
            out_force[row] = distal_force(plant, y[:f], 0.0, 0.0, 1.0)[0]
            row += 1
        if s == n_steps:
            break
        r0, rm, r1 = ref_half[2 * s], ref_half[2 * s + 1], ref_half[2 * s + 2]
        rhs_into(plant, phi, A, B, C, D, y, r0, k1, q, v, z, G, T, F, kt)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k1[j]
        rhs_into(plant, phi, A, B, C, D, tmp, rm, k2, q, v, z, G, T, F, kt)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        rhs_into(plant, phi, A, B, C, D, tmp, rm, k3, q, v, z, G, T, F, kt)
        for j in range(n):
            tmp[j] = y[j] + h * k3[j]
        rhs_into(plant, phi, A, B, C, D, tmp, r1, k4, q, v, z, G, T, F, kt)
        bad = False
        for j in range(n):
            y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not np.isfinite(y[j]) or abs(y[j]) > 1e12:
                bad = True
        if bad:
            return s
    return n_steps
