"""A plain explicit peer for the benchmark: classical RK4 on the same right-hand side
as the numpy reference (``tsmdob.plant.model.PlantModel.rhs_factory``), compiled with
numba. It needs a step below the stability limit of the chain's top mode and of the
Dahl relaxation rate sigma |v| / mu_c; it is not used by ``simulate``."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def rhs(y, r, pars, phi, A, B, C, D, out):
    """dy/dt for y = [q, v, z, i_a, theta, omega, xc] at reference value r."""
    f = phi.shape[0]
    nc = A.shape[0]
    m, b, k = pars[0], pars[1], pars[2]
    sigma, mu_c = pars[3], pars[4]
    L, R, k_emf, k_tq = pars[5], pars[6], pars[7], pars[8]
    rho_l, Jm, Bm, c_y = pars[9], pars[10], pars[11], pars[12]
    dynamic = pars[13] > 0.5
    i_a = y[3 * f]
    th = y[3 * f + 1]
    om = y[3 * f + 2]
    T_in = k * (y[0] + rho_l * th) if dynamic else k_tq * i_a
    for i in range(f):
        qi = y[i]
        vi = y[f + i]
        zi = y[2 * f + i]
        Ti = k * (y[i + 1] - qi) if i < f - 1 else -k * qi
        left = T_in if i == 0 else k * (qi - y[i - 1])
        F = zi * 0.5 * phi[i] * (left + Ti)
        vl = vi if i == 0 else y[f + i - 1]
        vr = y[f + i + 1] if i < f - 1 else 0.0
        out[i] = vi
        out[f + i] = (b * (vr - 2.0 * vi + vl) + Ti - left - F) / m
        out[2 * f + i] = sigma * (vi - zi * abs(vi) / mu_c) if mu_c > 0.0 else 0.0
    yy = -c_y * k * y[f - 1]
    u = D[0, 0] * r + D[0, 1] * yy
    for a in range(nc):
        u += C[0, a] * y[3 * f + 3 + a]
    eb = k_emf * om if dynamic else -k_emf * y[f]
    out[3 * f] = (u - R * i_a - eb) / L
    out[3 * f + 1] = om if dynamic else 0.0
    out[3 * f + 2] = (k_tq * i_a - rho_l * T_in - Bm * om) / Jm if dynamic else 0.0
    for a in range(nc):
        acc = B[a, 0] * r + B[a, 1] * yy
        for c in range(nc):
            acc += A[a, c] * y[3 * f + 3 + c]
        out[3 * f + 3 + a] = acc


@njit(cache=True)
def run_rk4(y, h, n_steps, ref_half, pars, phi, A, B, C, D, record_every, out_force):
    """RK4 with the reference sampled at half steps (ref_half[2n], [2n+1], [2n+2]).
    Returns the number of steps done (fewer if the state became non-finite)."""
    n = y.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    f = phi.shape[0]
    row = 0
    for s in range(n_steps + 1):
        if s % record_every == 0 and row < out_force.shape[0]:
            out_force[row] = -pars[12] * pars[2] * y[f - 1]
            row += 1
        if s == n_steps:
            break
        r0, rm, r1 = ref_half[2 * s], ref_half[2 * s + 1], ref_half[2 * s + 2]
        rhs(y, r0, pars, phi, A, B, C, D, k1)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k1[j]
        rhs(tmp, rm, pars, phi, A, B, C, D, k2)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        rhs(tmp, rm, pars, phi, A, B, C, D, k3)
        for j in range(n):
            tmp[j] = y[j] + h * k3[j]
        rhs(tmp, r1, pars, phi, A, B, C, D, k4)
        bad = False
        for j in range(n):
            y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not np.isfinite(y[j]) or abs(y[j]) > 1e12:
                bad = True
        if bad:
            return s
    return n_steps
