"""One fixed-step engine for the segment plant (21)-(24), the motor (1)-(2) and a
linear controller, advanced together by the implicit trapezoidal rule.

Why this scheme
---------------
* The chain's top mode is near 2 sqrt(k/m) (1e6 rad/s for Table 2) and is barely
  damped; the trapezoidal rule is A-stable and adds no numerical damping, so the
  step is set by the dynamics of interest, not by that mode.
* Dahl's equation z' = sigma (v - z |v| / mu_c) is rate-independent:
  dz/dq = sigma (1 - z sgn(dq)/mu_c). Over a step whose displacement dq keeps one
  sign it has the exact solution
      z+ = s mu_c + (z - s mu_c) exp(-sigma |dq| / mu_c),   s = sgn(dq),
  stable for any sigma |v| / mu_c. The friction force enters the trapezoidal
  average through that z+.
* Everything else (springs, dampers, current, controller) is linear, so the only
  unknowns are the step displacements dq (and the motor angle step in the dynamic
  coupling). Newton's method on them sees a tridiagonal Jacobian plus one corner
  entry from the feedback path y -> u -> i -> T_in, solved by the Thomas algorithm
  and the Sherman-Morrison formula: O(f) work per iteration.

State (displacements from rest, so x_i = (i-1) l/f + q_i):
  q, v, z  (f each); sc = [i_a, theta_l, omega_l]; xc (controller states).
Parameters: ``pars`` indexed by :data:`PAR`. Output rows: columns in :data:`COL`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PAR = {name: j for j, name in enumerate((
    "m", "b", "k", "sigma", "mu_c", "L", "R", "k_emf", "k_torque", "rho_l", "J", "B",
    "c_y", "coupling", "h", "force_tol", "max_iter", "tension_limit"))}
NPAR = len(PAR)
# fixed leading columns of a record row; then T_1..T_f, F_1..F_f, z_1..z_f, q_1..q_f, v_1..v_f
COL = {name: j for j, name in enumerate(
    ("time", "reference", "force", "voltage", "d_hat", "current", "tension_in", "theta",
     "omega"))}
NCOL_FIXED = len(COL)

STATUS_MESSAGES = {
    0: "ok",
    1: "state became non-finite",
    2: "Newton iteration did not converge",
    3: "a tension exceeded the divergence limit",
}


@njit(cache=True)
def dahl_update(z, dq, mu_c, sigma):
    """Exact Dahl state after a displacement dq of one sign.

    Returns (z+, dz+/d dq, dz+/dz)."""
    if mu_c <= 0.0:
        return 0.0, 0.0, 0.0
    if dq > 0.0:
        e = math.exp(-sigma * dq / mu_c)
        return mu_c + (z - mu_c) * e, sigma * (1.0 - z / mu_c) * e, e
    if dq < 0.0:
        e = math.exp(sigma * dq / mu_c)
        return -mu_c + (z + mu_c) * e, sigma * (1.0 + z / mu_c) * e, e
    return z, sigma, 1.0  # the mean of the two one-sided slopes


@njit(cache=True)
def dahl_step(z, dq, v0, h, mu_c, sigma):
    """Dahl state over one trapezoidal step: the velocity goes linearly from v0 to
    v1 = 2 dq/h - v0. If it changes sign inside the step, the motion is split at the
    reversal (d1 = v0^2 h / (2 (v0 - v1)) one way, dq - d1 the other) and each part
    is advanced exactly; this keeps z+ a smooth (C1) function of dq.

    Returns (z+, dz+/d dq)."""
    v1 = 2.0 * dq / h - v0
    if v0 * v1 < 0.0:
        d1 = v0 * v0 * h / (2.0 * (v0 - v1))
        g = v0 * v0 / ((v0 - v1) * (v0 - v1))  # d d1 / d dq
        zm, s1, _ = dahl_update(z, d1, mu_c, sigma)
        zp, s2, e2 = dahl_update(zm, dq - d1, mu_c, sigma)
        return zp, e2 * s1 * g + s2 * (1.0 - g)
    zp, s, _ = dahl_update(z, dq, mu_c, sigma)
    return zp, s


@njit(cache=True)
def _forces(q, v, z, T_in, phi, k, b, G, T, F):
    """Net force G_i on each segment, tensions T_i (T_f = T_out) and friction F_i = z_i N_i."""
    f = q.shape[0]
    for i in range(f - 1):
        T[i] = k * (q[i + 1] - q[i])
    T[f - 1] = -k * q[f - 1]
    for i in range(f):
        left = T_in if i == 0 else T[i - 1]
        N = 0.5 * phi[i] * (left + T[i])
        F[i] = z[i] * N
        vl = v[0] if i == 0 else v[i - 1]  # first segment: b (v_2 - v_1)
        vr = v[i + 1] if i < f - 1 else 0.0
        G[i] = b * (vr - 2.0 * v[i] + vl) + T[i] - left - F[i]


@njit(cache=True)
def _solve2(lo, di, up, rhs, out, rhs2, out2, work):
    """Thomas algorithm for a tridiagonal system with two right-hand sides, sharing
    one factorisation (lo[0], up[n-1] unused)."""
    n = di.shape[0]
    cp = work
    ib = 1.0 / di[0]
    out[0] = rhs[0] * ib
    out2[0] = rhs2[0] * ib
    for j in range(1, n):
        cp[j - 1] = up[j - 1] * ib
        ib = 1.0 / (di[j] - lo[j] * cp[j - 1])
        out[j] = (rhs[j] - lo[j] * out[j - 1]) * ib
        out2[j] = (rhs2[j] - lo[j] * out2[j - 1]) * ib
    for j in range(n - 2, -1, -1):
        out[j] -= cp[j] * out[j + 1]
        out2[j] -= cp[j] * out2[j + 1]


@njit(cache=True)
def run_trapezoid(pars, phi, M1, M2, Cc, Dc, ref, q, v, z, sc, xc, n_steps, record_every,
                  rec, record_level, diag):
    """Advance ``n_steps`` steps of size pars[h]; state arrays are updated in place.

    Rows of ``rec`` are written every ``record_every`` steps (row 0 is the initial
    state): the fixed columns of :data:`COL`, then for ``record_level`` >= 1 the
    tensions, frictions and Dahl states, for ``record_level`` >= 2 also q and v.
    ``diag`` receives [first time a tension < 0 (or -1), minimum tension,
    max Newton iterations, total Newton iterations, time of failure].
    Returns (status, steps done).
    """
    f = q.shape[0]
    nc = xc.shape[0]
    m, b, k = pars[0], pars[1], pars[2]
    sigma, mu_c = pars[3], pars[4]
    L, R, k_emf, k_tq = pars[5], pars[6], pars[7], pars[8]
    rho_l, Jm, Bm, c_y = pars[9], pars[10], pars[11], pars[12]
    dynamic = pars[13] > 0.5
    h, ftol, max_iter, t_lim = pars[14], pars[15], int(pars[16]), pars[17]

    off = 1 if dynamic else 0  # unknown 0 is d theta in the dynamic coupling
    n = f + off
    G0 = np.empty(f)
    G1 = np.empty(f)
    T0 = np.empty(f)
    T1 = np.empty(f)
    F0 = np.empty(f)
    F1 = np.empty(f)
    z1 = np.empty(f)
    dz1 = np.empty(f)
    v1 = np.empty(f)
    q1 = np.empty(f)
    dq = np.empty(n)
    dq_old = np.zeros(n)
    v_prev = np.zeros(f)
    om_prev = 0.0
    fresh = False
    res = np.empty(n)
    lo = np.empty(n)
    di = np.empty(n)
    up = np.empty(n)
    p = np.empty(n)
    w = np.empty(n)
    work = np.empty(n)
    e_r = np.zeros(n)
    xpred = np.empty(nc)
    # controller feedthrough from y(n+1) into u(n+1)
    gu = Dc[0, 1]
    for a in range(nc):
        gu += Cc[0, a] * M2[a, 1]
    gy = -c_y * k
    inv_a = 1.0 / (L / h + 0.5 * R)
    inv_h = 1.0 / h
    m_h = m * inv_h

    i_a, th, om = sc[0], sc[1], sc[2]
    y = -c_y * k * q[f - 1]
    r = ref[0]
    u = Dc[0, 0] * r + Dc[0, 1] * y
    dh = Dc[1, 0] * r + Dc[1, 1] * y
    for a in range(nc):
        u += Cc[0, a] * xc[a]
        dh += Cc[1, a] * xc[a]

    diag[0] = -1.0
    diag[1] = np.inf
    diag[2] = 0.0
    diag[3] = 0.0
    diag[4] = -1.0
    row = 0
    status = 0
    step = 0
    for step in range(n_steps + 1):
        t = step * h
        T_in = k_tq * i_a if not dynamic else k * (q[0] + rho_l * th)
        if fresh:
            # the last Newton residual was evaluated at exactly this state: reuse its forces
            G0, G1 = G1, G0
            T0, T1 = T1, T0
            F0, F1 = F1, F0
        else:
            _forces(q, v, z, T_in, phi, k, b, G0, T0, F0)
        # flag and check
        tmin = T_in
        for j in range(f):
            if T0[j] < tmin:
                tmin = T0[j]
        if tmin < diag[1]:
            diag[1] = tmin
        if tmin < 0.0 and diag[0] < 0.0:
            diag[0] = t
        if not (math.isfinite(i_a) and math.isfinite(y) and math.isfinite(u)):
            status = 1
        elif abs(T_in) > t_lim or abs(T0[f - 1]) > t_lim:
            status = 3
        if step % record_every == 0 or status != 0:
            if row < rec.shape[0]:
                rec[row, 0] = t
                rec[row, 1] = r
                rec[row, 2] = y
                rec[row, 3] = u
                rec[row, 4] = dh
                rec[row, 5] = i_a
                rec[row, 6] = T_in
                rec[row, 7] = th
                rec[row, 8] = om
                base = NCOL_FIXED
                if record_level >= 1:
                    for j in range(f):
                        rec[row, base + j] = T0[j]
                        rec[row, base + f + j] = F0[j]
                        rec[row, base + 2 * f + j] = z[j]
                if record_level >= 2:
                    for j in range(f):
                        rec[row, base + 3 * f + j] = q[j]
                        rec[row, base + 4 * f + j] = v[j]
                row += 1
        if status != 0:
            diag[4] = t
            return status, step
        if step == n_steps:
            break

        # ---- quantities at n that the step needs ---------------------------
        r1 = ref[step + 1]
        for a in range(nc):
            acc = M2[a, 0] * (r + r1) + M2[a, 1] * y
            for c in range(nc):
                acc += M1[a, c] * xc[c]
            xpred[a] = acc
        u0 = Dc[0, 0] * r1
        for a in range(nc):
            u0 += Cc[0, a] * xpred[a]
        y0 = -c_y * k * q[f - 1]
        eb = k_emf * om if dynamic else -k_emf * v[0]
        H0 = k_tq * i_a - rho_l * T_in - Bm * om
        # i(n+1) = ic + di_x * dq_x + di_f * dq_f   (x: theta or q_1)
        ic = inv_a * ((L / h - 0.5 * R) * i_a + 0.5 * (u + u0 + gu * y0) - 0.5 * eb)
        if dynamic:
            ic -= inv_a * 0.5 * (-k_emf * om)  # eb(n+1) = k_emf (2 dth/h - om)
            di_x = -inv_a * k_emf / h
        else:
            ic -= inv_a * 0.5 * (k_emf * v[0])  # eb(n+1) = -k_emf (2 dq_1/h - v_1)
            di_x = inv_a * k_emf / h
        di_f = inv_a * 0.5 * gu * gy

        # ---- Newton on the step displacements --------------------------------
        if dynamic:
            dq[0] = 0.5 * h * (3.0 * om - om_prev) if step > 0 else h * om
        for j in range(f):
            dq[off + j] = 0.5 * h * (3.0 * v[j] - v_prev[j]) if step > 0 else h * v[j]
        it = 0
        converged = False
        fresh = False
        norm_prev = np.inf
        alpha = 1.0
        while it < max_iter:
            it += 1
            for j in range(f):
                q1[j] = q[j] + dq[off + j]
                v1[j] = 2.0 * dq[off + j] * inv_h - v[j]
                zz, dzz = dahl_step(z[j], dq[off + j], v[j], h, mu_c, sigma)
                z1[j] = zz
                dz1[j] = dzz
            i1 = ic + di_f * dq[n - 1] + di_x * dq[0]
            if dynamic:
                th1 = th + dq[0]
                T_in1 = k * (q1[0] + rho_l * th1)
                dTin_x = k * rho_l  # d T_in / d dtheta
                dTin_q1 = k
            else:
                T_in1 = k_tq * i1
                dTin_x = k_tq * di_x  # d T_in / d dq_1
                dTin_q1 = dTin_x
            dTin_f = 0.0 if dynamic else k_tq * di_f
            _forces(q1, v1, z1, T_in1, phi, k, b, G1, T1, F1)
            for j in range(f):
                res[off + j] = m_h * (v1[j] - v[j]) - 0.5 * (G0[j] + G1[j])
            if dynamic:
                om1 = 2.0 * dq[0] / h - om
                H1 = k_tq * i1 - rho_l * T_in1 - Bm * om1
                res[0] = Jm * (om1 - om) / h - 0.5 * (H0 + H1)
            norm = 0.0
            for j in range(n):
                a_r = abs(res[j]) * (1.0 / rho_l if (dynamic and j == 0) else 1.0)
                if a_r > norm:
                    norm = a_r
            if not math.isfinite(norm):
                break
            if norm <= ftol:
                converged = True
                fresh = True
                break
            if norm > norm_prev and alpha > 1.0 / 1024.0:
                # no decrease: back-track along the last Newton step
                alpha *= 0.5
                for j in range(n):
                    dq[j] = dq_old[j] + alpha * p[j]
                continue
            alpha = 1.0
            norm_prev = norm
            for j in range(n):
                dq_old[j] = dq[j]
            # Jacobian: J = 2m/h^2 I - dG1/d dq / 2
            bb = 2.0 * b / h
            for j in range(f):
                left = T_in1 if j == 0 else T1[j - 1]
                N1 = 0.5 * phi[j] * (left + T1[j])
                if j == 0:
                    dG_dd = -bb - k - dTin_q1 - dz1[0] * N1 - z1[0] * 0.5 * phi[0] * (dTin_q1 - k)
                else:
                    dG_dd = -2.0 * bb - 2.0 * k - dz1[j] * N1
                di[off + j] = 2.0 * m / (h * h) - 0.5 * dG_dd
                if j < f - 1:
                    up[off + j] = -0.5 * (bb + k - z1[j] * 0.5 * phi[j] * k)
                if j > 0:
                    lo[off + j] = -0.5 * (bb + k + z1[j] * 0.5 * phi[j] * k)
            if dynamic:
                di[0] = 2.0 * Jm / (h * h) - 0.5 * (k_tq * di_x - rho_l * dTin_x - Bm * 2.0 / h)
                up[0] = 0.5 * rho_l * k  # d res_0 / d dq_1
                lo[1] = 0.5 * k * rho_l * (1.0 + 0.5 * z1[0] * phi[0])  # d res_1 / d dtheta
                kappa = -0.5 * k_tq * di_f  # d res_0 / d dq_f
            else:
                kappa = 0.5 * (1.0 + 0.5 * z1[0] * phi[0]) * dTin_f  # d res_1 / d dq_f
            # solve (T + kappa e_0 e_{n-1}^T) p = -res by Sherman-Morrison
            for j in range(n):
                res[j] = -res[j]
            e_r[0] = 1.0
            _solve2(lo, di, up, res, p, e_r, w, work)
            e_r[0] = 0.0
            if kappa != 0.0:
                corr = kappa * p[n - 1] / (1.0 + kappa * w[n - 1])
                for j in range(n):
                    p[j] -= corr * w[j]
            big = 0.0
            for j in range(n):
                dq[j] += p[j]
                scale = k * (rho_l if (dynamic and j == 0) else 1.0)
                if abs(p[j]) * scale > big:
                    big = abs(p[j]) * scale
            if not math.isfinite(big):
                break
            if big <= 1e-3 * ftol:
                converged = True  # the update is below what the residual can resolve
                break
        diag[3] += it
        if it > diag[2]:
            diag[2] = it
        if not converged:
            diag[4] = t
            return 2, step

        # ---- accept the step --------------------------------------------------
        om_prev = om
        for j in range(f):
            v_prev[j] = v[j]
            if fresh:  # z1, v1, q1 belong to the accepted dq
                z[j] = z1[j]
                v[j] = v1[j]
                q[j] = q1[j]
            else:
                zz, dzz = dahl_step(z[j], dq[off + j], v[j], h, mu_c, sigma)
                z[j] = zz
                v[j] = 2.0 * dq[off + j] * inv_h - v[j]
                q[j] += dq[off + j]
        if dynamic:
            th += dq[0]
            om = 2.0 * dq[0] / h - om
        y1 = -c_y * k * q[f - 1]
        i_a = ic + di_f * dq[n - 1] + di_x * dq[0]
        for a in range(nc):
            xc[a] = xpred[a] + M2[a, 1] * y1
        r = r1
        y = y1
        u = Dc[0, 0] * r + Dc[0, 1] * y
        dh = Dc[1, 0] * r + Dc[1, 1] * y
        for a in range(nc):
            u += Cc[0, a] * xc[a]
            dh += Cc[1, a] * xc[a]
        sc[0], sc[1], sc[2] = i_a, th, om
    sc[0], sc[1], sc[2] = i_a, th, om
    return status, step


