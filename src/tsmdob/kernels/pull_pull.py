"""The pull-pull drive: two tendons, a and b, antagonistic on one motor pulley, each tied
to the joint (a fixed anchor at the distal end, as the paper's simulation), advanced by
the implicit trapezoidal rule like :func:`~tsmdob.kernels.trapezoid.run_trapezoid`.

The motor pulley turns by theta_l; it winds tendon a on and lets tendon b off:
    T_in,a = S(T_0,a + k_a (q_1,a + rho_l theta_l)),
    T_in,b = S(T_0,b + k_b (q_1,b - rho_l theta_l)),
    J theta_l'' + B theta_l' = eta n_g K_t i_a - rho_l (T_in,a - T_in,b)
(J = 0 for the stall reading: a massless pulley in torque balance; J_tot, B_tot of
eq. (2) for the dynamic coupling), L i' + R i = u - K_e n_g theta_l', and the joint's
torque is rho_r (T_out,a - T_out,b), so F_ext = c_y (T_out,a - T_out,b).

The Newton unknowns are ordered [dq_a reversed (f_a), dtheta, dq_b (f_b)], which keeps
the chains' and the pulley's coupling tridiagonal; the feedback path F_ext -> u -> i ->
torque adds the pulley's row entries in the first and last columns (the two distal
segments), a rank-one term solved by Sherman-Morrison.

State: [q_a, q_b (f_a + f_b), v_a, v_b, z_a, z_b, i_a, theta_l, omega_l, x_c], the
plant a tuple (plant_a, plant_b, f_a) of two kernel types with the same friction and
spring laws (each tendon's own parameters). The segments' wrap angles are phi_a, phi_b
concatenated.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .chain import segment_forces, segment_jacobian, segment_step_state
from .controller import controller_accept, controller_feedthrough, controller_outputs, controller_predict
from .friction import friction_coefficient
from .health import count_iterations, count_slack, reset_diagnostics, step_health
from .layout import DIAG, INP, STEP
from .linalg import solve_tridiagonal2
from .spring import spring_tension
from .trapezoid import record_row


# Each chain's helpers are called, not inlined, here: inlining the same friction step
# twice into one function trips numba's SSA checks (warnings). The pull-pull engine pays
# the call overhead for it.
@njit(cache=True, error_model="numpy")
def chain_step_state(plant, q, v, z, dq, h, q1, v1, z1, dz1):
    """:func:`~tsmdob.kernels.chain.segment_step_state` of one chain, called."""
    segment_step_state(plant, q, v, z, dq, 0, h, 1.0 / h, q1, v1, z1, dz1)


@njit(cache=True, error_model="numpy")
def chain_jacobian(plant, h, phi, T_in1, T1, z1, v1, dz1, kt1, dTin_q1, lo, di, up):
    """:func:`~tsmdob.kernels.chain.segment_jacobian` of one chain in its own order, called."""
    segment_jacobian(plant, h, phi, T_in1, T1, z1, v1, dz1, kt1, dTin_q1, 0, lo, di, up)


@njit(cache=True, error_model="numpy")
def pull_pull_residual(pa, pb, fa, phi, x, qa, va, za, qb, vb, zb, G0a, G0b, h, ic, di_x, gi, th, om, H0,
                       dqa, dqb, q1a, v1a, z1a, dz1a, G1a, T1a, F1a, kt1a, q1b, v1b, z1b, dz1b, G1b, T1b, F1b, kt1b,
                       res):
    """Residual at the unknowns x; fills both chains' end-of-step state. Returns
    (T_in,a, T_in,b, their slopes s_a, s_b, i1, dy/dq_f,a, dy/dq_f,b, y1)."""
    fb = qb.shape[0]
    inv_h = 1.0 / h
    rho = pa.rho_l
    for j in range(fa):
        dqa[j] = x[fa - 1 - j]
    for j in range(fb):
        dqb[j] = x[fa + 1 + j]
    dth = x[fa]
    chain_step_state(pa, qa, va, za, dqa, h, q1a, v1a, z1a, dz1a)
    chain_step_state(pb, qb, vb, zb, dqb, h, q1b, v1b, z1b, dz1b)
    th1 = th + dth
    om1 = 2.0 * dth * inv_h - om
    Ta, sa = spring_tension(pa, pa.T0 + pa.k * (q1a[0] + rho * th1))
    Tb, sb = spring_tension(pb, pb.T0 + pb.k * (q1b[0] - rho * th1))
    Toa, soa = spring_tension(pa, pa.T0 - pa.k * q1a[fa - 1])
    Tob, sob = spring_tension(pb, pb.T0 - pb.k * q1b[fb - 1])
    y1 = pa.c_y * (Toa - Tob)
    dya = -pa.c_y * pa.k * soa
    dyb = pa.c_y * pb.k * sob
    i1 = ic + gi * y1 + di_x * dth
    segment_forces(pa, q1a, v1a, z1a, Ta, phi[:fa], G1a, T1a, F1a, kt1a, 0.0, 0.0)
    segment_forces(pb, q1b, v1b, z1b, Tb, phi[fa:], G1b, T1b, F1b, kt1b, 0.0, 0.0)
    mha = pa.m * inv_h
    mhb = pb.m * inv_h
    for j in range(fa):
        res[fa - 1 - j] = mha * (v1a[j] - va[j]) - 0.5 * (G0a[j] + G1a[j])
    for j in range(fb):
        res[fa + 1 + j] = mhb * (v1b[j] - vb[j]) - 0.5 * (G0b[j] + G1b[j])
    H1 = pa.k_torque * i1 - rho * (Ta - Tb) - pa.B * om1
    res[fa] = pa.J * (om1 - om) * inv_h - 0.5 * (H0 + H1)
    return Ta, Tb, sa, sb, i1, dya, dyb, y1


@njit(cache=True, error_model="numpy")
def pull_pull_jacobian(pa, pb, fa, phi, h, Ta, Tb, sa, sb, di_x, gi, dya, dyb, z1a, v1a, dz1a, T1a, kt1a,
                       z1b, v1b, dz1b, T1b, kt1b, lo, di, up, loc, dic, upc):
    """The tridiagonal (lo, di, up) and the pulley row's entries in the first and last
    columns (w0, wn), returned."""
    fb = T1b.shape[0]
    n = fa + 1 + fb
    rho = pa.rho_l
    k_tq = pa.k_torque
    # chain a, in its own order, then reversed into place
    chain_jacobian(pa, h, phi[:fa], Ta, T1a, z1a, v1a, dz1a, kt1a, sa * pa.k, loc, dic, upc)
    for j in range(fa):
        g = fa - 1 - j
        di[g] = dic[j]
        if j < fa - 1:
            lo[g] = upc[j]  # d res_j / d dq_{j+1}: one column to the left
        if j > 0:
            up[g] = loc[j]
    # chain b in place after the pulley
    chain_jacobian(pb, h, phi[fa:], Tb, T1b, z1b, v1b, dz1b, kt1b, sb * pb.k, loc, dic, upc)
    for j in range(fb):
        g = fa + 1 + j
        di[g] = dic[j]
        if j < fb - 1:
            up[g] = upc[j]
        if j > 0:
            lo[g] = loc[j]
    # the first segments' rows through T_in (dT_in,a/d theta = s_a k_a rho, dT_in,b/d theta = -s_b k_b rho)
    ca = friction_coefficient(pa, z1a[0], v1a[0])
    cb = friction_coefficient(pb, z1b[0], v1b[0])
    up[fa - 1] = 0.5 * (1.0 + 0.5 * ca * phi[0]) * sa * pa.k * rho
    lo[fa + 1] = -0.5 * (1.0 + 0.5 * cb * phi[fa]) * sb * pb.k * rho
    # the pulley's row: J (om1 - om)/h - (k_tq i1 - rho (T_in,a - T_in,b) - B om1)/2
    di[fa] = 2.0 * pa.J / (h * h) - 0.5 * (k_tq * di_x - rho * rho * (sa * pa.k + sb * pb.k) - 2.0 * pa.B / h)
    lo[fa] = 0.5 * rho * sa * pa.k
    up[fa] = -0.5 * rho * sb * pb.k
    lo[0] = 0.0
    up[n - 1] = 0.0
    return -0.5 * k_tq * gi * dya, -0.5 * k_tq * gi * dyb


@njit(cache=True, error_model="numpy")
def run_pull_pull(plant, phi, M1, M2, Cc, Dc, inputs, state, settings, n_steps, record_every, rec, record_level,
                  diag):
    """Advance the pull-pull plant ``n_steps`` steps; the signature of
    :func:`~tsmdob.kernels.trapezoid.run_trapezoid` with ``plant`` = (plant_a, plant_b,
    f_a). Records T_in,a as ``tension_in`` and T_in,b in the ``tension_in_b`` column;
    the segment blocks hold tendon a's segments, then tendon b's."""
    pa, pb, fa = plant
    f = phi.shape[0]
    fb = f - fa
    nc = M1.shape[0]
    n = f + 1
    rho = pa.rho_l
    h, ftol, max_iter, t_lim = (settings[STEP.h], settings[STEP.force_tol], int(settings[STEP.max_iter]),
                                settings[STEP.tension_limit])
    qa = state[0:fa].copy()
    qb = state[fa:f].copy()
    va = state[f:f + fa].copy()
    vb = state[f + fa:2 * f].copy()
    za = state[2 * f:2 * f + fa].copy()
    zb = state[2 * f + fa:3 * f].copy()
    i_a, th, om = state[3 * f], state[3 * f + 1], state[3 * f + 2]
    xc = state[3 * f + 3:3 * f + 3 + nc].copy()

    G0a, T0a, F0a, kt0a = np.empty(fa), np.empty(fa), np.empty(fa), np.empty(fa)
    G0b, T0b, F0b, kt0b = np.empty(fb), np.empty(fb), np.empty(fb), np.empty(fb)
    q1a, v1a, z1a, dz1a = np.empty(fa), np.empty(fa), np.empty(fa), np.empty(fa)
    G1a, T1a, F1a, kt1a, dqa = np.empty(fa), np.empty(fa), np.empty(fa), np.empty(fa), np.empty(fa)
    q1b, v1b, z1b, dz1b = np.empty(fb), np.empty(fb), np.empty(fb), np.empty(fb)
    G1b, T1b, F1b, kt1b, dqb = np.empty(fb), np.empty(fb), np.empty(fb), np.empty(fb), np.empty(fb)
    va_prev, vb_prev = np.zeros(fa), np.zeros(fb)
    m_work = max(fa, fb)
    loc, dic, upc = np.empty(m_work), np.empty(m_work), np.empty(m_work)
    x, x_old, p_n, res = np.empty(n), np.zeros(n), np.empty(n), np.empty(n)
    lo, di, up = np.zeros(n), np.zeros(n), np.zeros(n)
    e_m, zsol, work = np.zeros(n), np.empty(n), np.empty(n)
    T_all, F_all, z_all, q_all, v_all, kt_all = (np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f),
                                                 np.empty(f))
    xpred = np.empty(nc)
    gu = controller_feedthrough(M1, M2, Cc, Dc)
    inv_a = 1.0 / (pa.L / h + 0.5 * pa.R)
    gi = inv_a * 0.5 * gu
    om_prev = 0.0

    y = pa.c_y * (spring_tension(pa, pa.T0 - pa.k * qa[fa - 1])[0] - spring_tension(pb, pb.T0 - pb.k * qb[fb - 1])[0])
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
        Ta0 = spring_tension(pa, pa.T0 + pa.k * (qa[0] + rho * th))[0]
        Tb0 = spring_tension(pb, pb.T0 + pb.k * (qb[0] - rho * th))[0]
        segment_forces(pa, qa, va, za, Ta0, phi[:fa], G0a, T0a, F0a, kt0a, 0.0, 0.0)
        segment_forces(pb, qb, vb, zb, Tb0, phi[fa:], G0b, T0b, F0b, kt0b, 0.0, 0.0)
        for j in range(fa):
            T_all[j], F_all[j], z_all[j], q_all[j], v_all[j], kt_all[j] = T0a[j], F0a[j], za[j], qa[j], va[j], kt0a[j]
        for j in range(fb):
            T_all[fa + j], F_all[fa + j], z_all[fa + j] = T0b[j], F0b[j], zb[j]
            q_all[fa + j], v_all[fa + j], kt_all[fa + j] = qb[j], vb[j], kt0b[j]
        status = max(step_health(diag, t, Ta0, T0a, i_a, y, u, t_lim), step_health(diag, t, Tb0, T0b, i_a, y, u, t_lim))
        if step % record_every == 0 or status != 0:
            if row < rec.shape[0]:
                record_row(rec, row, t, r, y, u, dh, i_a, Ta0, Tb0, th, om, rho * th, 0.0, T_all, F_all, z_all,
                           q_all, v_all, record_level)
                row += 1
        if status != 0:
            diag[DIAG.failure_time_s] = t
            break
        if step == n_steps:
            break
        count_slack(diag, T_all, kt_all, h)

        r1 = inputs[step + 1, INP.reference]
        m1 = inputs[step + 1, INP.measurement]
        u0 = controller_predict(M1, M2, Cc, Dc, xc, r, r1, ym, xpred) + inputs[step + 1, INP.voltage] + gu * m1
        eb = pa.k_emf * om
        ic = inv_a * ((pa.L / h - 0.5 * pa.R) * i_a + 0.5 * (u + u0) - 0.5 * eb) + inv_a * 0.5 * pa.k_emf * om
        di_x = -inv_a * pa.k_emf / h  # eb(n+1) = k_emf (2 dtheta/h - om)
        H0 = pa.k_torque * i_a - rho * (Ta0 - Tb0) - pa.B * om

        # Newton start: AB2 on the velocities
        x[fa] = h * om if step == 0 else 0.5 * h * (3.0 * om - om_prev)
        for j in range(fa):
            x[fa - 1 - j] = h * va[j] if step == 0 else 0.5 * h * (3.0 * va[j] - va_prev[j])
        for j in range(fb):
            x[fa + 1 + j] = h * vb[j] if step == 0 else 0.5 * h * (3.0 * vb[j] - vb_prev[j])
        it = 0
        converged = False
        norm_prev = np.inf
        alpha = 1.0
        while it < max_iter:
            it += 1
            Ta, Tb, sa, sb, _, dya, dyb, _ = pull_pull_residual(
                pa, pb, fa, phi, x, qa, va, za, qb, vb, zb, G0a, G0b, h, ic, di_x, gi, th, om, H0, dqa, dqb,
                q1a, v1a, z1a, dz1a, G1a, T1a, F1a, kt1a, q1b, v1b, z1b, dz1b, G1b, T1b, F1b, kt1b, res)
            norm = 0.0
            for j in range(n):
                a_r = abs(res[j]) / (rho if j == fa else 1.0)
                if a_r > norm:
                    norm = a_r
            if not math.isfinite(norm):
                break
            if norm <= ftol:
                converged = True
                break
            if norm > norm_prev and alpha > 1.0 / 1024.0:
                alpha *= 0.5
                for j in range(n):
                    x[j] = x_old[j] + alpha * p_n[j]
                continue
            alpha = 1.0
            norm_prev = norm
            for j in range(n):
                x_old[j] = x[j]
            w0, wn = pull_pull_jacobian(pa, pb, fa, phi, h, Ta, Tb, sa, sb, di_x, gi, dya, dyb, z1a, v1a, dz1a,
                                        T1a, kt1a, z1b, v1b, dz1b, T1b, kt1b, lo, di, up, loc, dic, upc)
            for j in range(n):
                res[j] = -res[j]
            # (T + e_m w^T) p = -res, w = w0 e_0 + wn e_{n-1}: Sherman-Morrison on two solves
            e_m[fa] = 1.0
            solve_tridiagonal2(lo, di, up, res, p_n, e_m, zsol, work)
            e_m[fa] = 0.0
            corr = (w0 * p_n[0] + wn * p_n[n - 1]) / (1.0 + w0 * zsol[0] + wn * zsol[n - 1])
            big = 0.0
            for j in range(n):
                p_n[j] -= corr * zsol[j]
                x[j] += p_n[j]
                scale = pa.k * (rho if j == fa else 1.0)
                if abs(p_n[j]) * scale > big:
                    big = abs(p_n[j]) * scale
            if not math.isfinite(big):
                break
            if big <= 1e-3 * ftol:
                converged = True
                break
        count_iterations(diag, it)
        if not converged:
            diag[DIAG.failure_time_s] = t
            status = 2
            break
        _, _, _, _, i1, _, _, y1 = pull_pull_residual(
            pa, pb, fa, phi, x, qa, va, za, qb, vb, zb, G0a, G0b, h, ic, di_x, gi, th, om, H0, dqa, dqb,
            q1a, v1a, z1a, dz1a, G1a, T1a, F1a, kt1a, q1b, v1b, z1b, dz1b, G1b, T1b, F1b, kt1b, res)
        om_prev = om
        for j in range(fa):
            va_prev[j] = va[j]
            qa[j], va[j], za[j] = q1a[j], v1a[j], z1a[j]
        for j in range(fb):
            vb_prev[j] = vb[j]
            qb[j], vb[j], zb[j] = q1b[j], v1b[j], z1b[j]
        th, om = th + x[fa], 2.0 * x[fa] / h - om
        i_a = i1
        ym = y1 + m1
        controller_accept(M2, xpred, ym, xc)
        r = r1
        y = y1
        u, dh = controller_outputs(Cc, Dc, xc, r, ym)
        u += inputs[step + 1, INP.voltage]
    state[0:fa] = qa
    state[fa:f] = qb
    state[f:f + fa] = va
    state[f + fa:2 * f] = vb
    state[2 * f:2 * f + fa] = za
    state[2 * f + fa:3 * f] = zb
    state[3 * f], state[3 * f + 1], state[3 * f + 2] = i_a, th, om
    state[3 * f + 3:3 * f + 3 + nc] = xc
    return status, step
