"""The fixed-step engine: a plant model variant (:mod:`tsmdob.kernels.drives`), its
chain (:mod:`tsmdob.kernels.chain`) and a linear controller
(:mod:`tsmdob.kernels.controller`), advanced together by the implicit trapezoidal rule.

Why this scheme
---------------
* The chain's top mode is near 2 sqrt(k/m) (1e6 rad/s for Table 2) and is barely
  damped; the trapezoidal rule is A-stable and adds no numerical damping, so the
  step is set by the dynamics of interest, not by that mode.
* The friction state is advanced by the law's own step
  (:mod:`tsmdob.kernels.friction`; Dahl's rate-independent equation exactly); the
  friction force enters the trapezoidal average through that z+.
* Everything else (springs, dampers, current, controller) is linear, so the only
  unknowns are the step displacements dq (and the drive's own, e.g. the motor angle
  step of the dynamic coupling). Newton's method on them sees a tridiagonal Jacobian
  plus one corner entry from the feedback path y -> u -> i -> T_in, solved by the
  Thomas algorithm and Sherman-Morrison (:func:`~tsmdob.kernels.linalg.solve_bordered`):
  O(f) work per iteration.

The contract every plant variant meets (one signature for all)::

    run_trapezoid(plant, phi, M1, M2, C, D, inputs, state, settings, n_steps,
                  record_every, rec, record_level, diag) -> (status, steps done)

``plant``: the variant's named tuple of parameters; ``phi``: the segments' wrap
angles; ``M1, M2, C, D``: the linear controller (:mod:`tsmdob.kernels.controller`);
``inputs``: rows [r, voltage, measurement] per step (:data:`~tsmdob.kernels.layout.INP`);
``state``: [q (f), v (f), z (f), i_a, theta_l, omega_l, x_c], updated in place;
``settings``: indexed by :data:`~tsmdob.kernels.layout.STEP`; ``rec`` rows as
:data:`~tsmdob.kernels.layout.COL`; ``diag`` as :data:`~tsmdob.kernels.layout.DIAG`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .chain import segment_forces, segment_forces_inline, segment_jacobian, segment_step_state
from .controller import controller_accept, controller_feedthrough, controller_outputs, controller_predict
from .distal import (
    distal_accept,
    distal_force,
    distal_jacobian,
    distal_load,
    distal_position,
    distal_predict,
    distal_residual,
    distal_residual_weight,
    distal_store,
    distal_unknown_weight,
    distal_unknowns,
)
from .drives import (
    drive_accept,
    drive_begin,
    drive_end_tension,
    drive_jacobian,
    drive_predict,
    drive_proximal,
    drive_residual,
    drive_residual_weight,
    drive_tension,
    drive_unknown_weight,
    drive_unknowns,
)
from .friction import friction_coefficient
from .health import count_iterations, count_slack, reset_diagnostics, step_health
from .layout import DIAG, INP, NCOL_FIXED, STEP
from .linalg import solve_bordered

#: state entries after the three per-segment blocks: i_a, theta_l, omega_l
DRIVE_STATES = 3


@njit(cache=True, error_model="numpy")
def step_residual(plant, phi, dq, q, v, z, G0, h, ic, di_x, gi, th, om, H0, thr, omr, H0r, q1, v1, z1, dz1, G1, T1,
                  F1, kt1, res):
    """Residual of the trapezoidal step at the unknowns dq: m (v1 - v)/h - (G0 + G1)/2
    per segment, the drive's rows and the distal end's. The current is
    i(n+1) = ic + di_x dq[0] + gi F_ext(n+1) (the controller's feedthrough of the
    measured force). Fills the end-of-step state (q1, v1, z1 with dz1 = d c(n+1)/d dq,
    forces G1, T1, F1, tangent stiffness kt1). Returns (T_in1, dT_in/d dq[0],
    dT_in/d dq_1, dT_in/d dq[n-1], i1, di1/d dq[n-1], dF_ext/d theta_r)."""
    f = q.shape[0]
    off = drive_unknowns(plant)
    inv_h = 1.0 / h
    segment_step_state(plant, q, v, z, dq, off, h, inv_h, q1, v1, z1, dz1)
    thr1, omr1 = distal_accept(plant, dq, thr, omr, h)
    qd1, vd1 = distal_position(plant, thr1, omr1)
    y1, dy_q, dy_th = distal_force(plant, q1, thr1, omr1, h)
    di_f = gi * (dy_q + dy_th)  # the last unknown is q_f (anchor) or the joint's angle
    i1 = ic + gi * y1 + di_x * dq[0]
    T_in1, dTin_x, dTin_q1, dTin_f = drive_end_tension(plant, dq, q1, i1, th, di_x, di_f)
    segment_forces_inline(plant, q1, v1, z1, T_in1, phi, G1, T1, F1, kt1, qd1, vd1)
    m_h = plant.m * inv_h
    for j in range(f):
        res[off + j] = m_h * (v1[j] - v[j]) - 0.5 * (G0[j] + G1[j])
    drive_residual(plant, dq, res, i1, T_in1, om, H0, h)
    distal_residual(plant, dq, res, T1[f - 1], y1, thr, omr, H0r, h)
    return T_in1, dTin_x, dTin_q1, dTin_f, i1, di_f, dy_th


@njit(cache=True, error_model="numpy")
def step_jacobian(plant, phi, h, T_in1, T1, z1, v1, dz1, kt1, dTin_x, dTin_q1, dTin_f, di_x, di_f, dF_th, lo, di,
                  up):
    """d res / d dq at the last residual's state, as a tridiagonal (lo, di, up) and
    the corner kappa (returned) in row ``off``, column n-1."""
    off = drive_unknowns(plant)
    f = T1.shape[0]
    segment_jacobian(plant, h, phi, T_in1, T1, z1, v1, dz1, kt1, dTin_q1, off, lo, di, up)
    c_f = friction_coefficient(plant, z1[f - 1], v1[f - 1])
    distal_jacobian(plant, lo, di, up, c_f, phi[f - 1], kt1[f - 1], dF_th, h)
    c1 = friction_coefficient(plant, z1[0], v1[0])
    return drive_jacobian(plant, phi[0], lo, di, up, c1, di_x, di_f, dTin_x, dTin_f, h)


@njit(cache=True, error_model="numpy")
def residual_norm(plant, res):
    """Largest residual, each row in N."""
    norm = 0.0
    n = res.shape[0]
    nd = distal_unknowns(plant)
    for j in range(n):
        a_r = abs(res[j]) * (distal_residual_weight(plant) if j >= n - nd else drive_residual_weight(plant, j))
        if a_r > norm:
            norm = a_r
    return norm


@njit(cache=True, error_model="numpy")
def record_row(rec, row, t, r, y, u, dh, i_a, T_in, T_in_b, th, om, prox, dist, T0, F0, z, q, v, record_level):
    """Write one recorded sample (time, signals and, at ``record_level`` >= 1, the per-segment
    states) into row ``row`` of ``rec``."""
    rec[row, 0] = t
    rec[row, 1] = r
    rec[row, 2] = y
    rec[row, 3] = u
    rec[row, 4] = dh
    rec[row, 5] = i_a
    rec[row, 6] = T_in
    rec[row, 7] = T_in_b
    rec[row, 8] = th
    rec[row, 9] = om
    rec[row, 10] = prox
    rec[row, 11] = dist
    f = q.shape[0]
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


@njit(cache=True, error_model="numpy")
def run_trapezoid(plant, phi, M1, M2, Cc, Dc, inputs, state, settings, n_steps, record_every, rec, record_level,
                  diag):
    """Advance ``n_steps`` steps of size settings[STEP.h]; ``state`` is updated in place.

    Rows of ``rec`` are written every ``record_every`` steps (row 0 is the initial
    state): the fixed columns, then for ``record_level`` >= 1 the tensions, frictions
    and Dahl states, for ``record_level`` >= 2 also q and v.
    Returns (status, steps done); status codes in ``layout.STATUS_MESSAGES``.
    This is :func:`run_adaptive` with one step size (settings[STEP.max_level] is ignored).
    """
    nc = M1.shape[0]
    fixed = settings.copy()
    fixed[STEP.max_level] = 0.0
    return run_adaptive(plant, phi, M1.reshape((1, nc, nc)), M2.reshape((1, nc, 2)), Cc, Dc, inputs, state, fixed,
                        n_steps, record_every, rec, record_level, diag)


@njit(cache=True, error_model="numpy")
def local_error(plant, v_prev, v, v1, h_prev, h):
    """Estimated local error of the step, in N: the trapezoidal rule's position error
    e_j = (h^3 / 12) v_j'' (v'' from the divided difference of v at the last three step
    ends), taken to the springs' tensions, max over k |e_1|, k |e_{j+1} - e_j|, k |e_f|."""
    f = v.shape[0]
    c = plant.k * h * h * h / 12.0 * 2.0 / (h + h_prev)
    worst = 0.0
    e_left = 0.0
    for j in range(f):
        e = c * ((v1[j] - v[j]) / h - (v[j] - v_prev[j]) / h_prev)
        d = abs(e - e_left)
        if d > worst:
            worst = d
        e_left = e
    if abs(e_left) > worst:
        worst = abs(e_left)
    return worst


@njit(cache=True, error_model="numpy")
def run_adaptive(plant, phi, M1s, M2s, Cc, Dc, inputs, state, settings, n_steps, record_every, rec, record_level,
                 diag):
    """Advance the run over ``n_steps`` base steps of settings[STEP.h] with steps of
    h 2^l, l = 0 .. settings[STEP.max_level], chosen by the local error estimate
    (:func:`local_error`, bounded by settings[STEP.error_tol] in N); ``M1s[l]``,
    ``M2s[l]`` are the controller's trapezoidal matrices for the step h 2^l.

    A step is rejected and retried at half the size when its error estimate exceeds the
    tolerance, its Newton iteration fails (at l > 0 after 12 iterations), or an input
    row is not linear across it (its midpoint row differs from the mean of its end rows
    by more than the tolerance, in the inputs' own units: a step or a jump in r, the
    voltage or the measured-force input); it is doubled after two steps below 1/16 of
    the tolerance. ``inputs`` has one row per base step; rows of ``rec`` are written
    every ``record_every`` base steps, linearly interpolated between the ends of a step
    that spans them (the reference column is the input's own value). With max_level 0
    every step is h and nothing is interpolated.
    Returns (status, base steps done); status codes in ``layout.STATUS_MESSAGES``.
    """
    f = phi.shape[0]
    nc = M1s.shape[1]
    k = plant.k
    L, R = plant.L, plant.R
    h0, ftol, max_iter, t_lim = (settings[STEP.h], settings[STEP.force_tol], int(settings[STEP.max_iter]),
                                 settings[STEP.tension_limit])
    max_level = min(int(settings[STEP.max_level]), M1s.shape[0] - 1)
    etol = settings[STEP.error_tol]
    q = state[0:f].copy()
    v = state[f:2 * f].copy()
    z = state[2 * f:3 * f].copy()
    xc = state[3 * f + DRIVE_STATES:3 * f + DRIVE_STATES + nc].copy()
    i_a, th, om = state[3 * f], state[3 * f + 1], state[3 * f + 2]
    joint_base = 3 * f + DRIVE_STATES + nc  # the distal end's state, if it has one
    thr, omr = distal_load(plant, state, joint_base)
    omr_prev = 0.0

    off = drive_unknowns(plant)
    nd = distal_unknowns(plant)
    n = f + off + nd
    G0 = np.empty(f)
    G1 = np.empty(f)
    T0 = np.empty(f)
    T1 = np.empty(f)
    F0 = np.empty(f)
    F1 = np.empty(f)
    kt0 = np.empty(f)
    kt1 = np.empty(f)
    z1 = np.empty(f)
    dz1 = np.empty(f)
    v1 = np.empty(f)
    q1 = np.empty(f)
    dq = np.empty(n)
    dq_old = np.zeros(n)
    v_prev = np.zeros(f)
    v_back = np.zeros(f)  # v_prev as the predictor needs it for a step of another size
    om_prev = 0.0
    fresh = False
    res = np.empty(n)
    lo = np.empty(n)
    di = np.empty(n)
    up = np.empty(n)
    p_n = np.empty(n)
    w = np.empty(n)
    work = np.empty(n)
    e_0 = np.zeros(n)
    xpred = np.empty(nc)
    # per level: the feedthrough from y(n+1) into u(n+1) and i(n+1), and 1 / (L/h + R/2)
    gu_l = np.empty(max_level + 1)
    inv_a_l = np.empty(max_level + 1)
    for lv in range(max_level + 1):
        gu_l[lv] = controller_feedthrough(M1s[lv], M2s[lv], Cc, Dc)
        inv_a_l[lv] = 1.0 / (L / (h0 * 2.0**lv) + 0.5 * R)
    adaptive = max_level > 0
    width = rec.shape[1]
    rows = np.empty((2, width))  # the record rows at the last two step ends (adaptive runs)

    y = distal_force(plant, q, thr, omr, h0)[0]
    ym = y + inputs[0, INP.measurement]  # what the controller sees
    r = inputs[0, INP.reference]
    u, dh = controller_outputs(Cc, Dc, xc, r, ym)
    u += inputs[0, INP.voltage]

    reset_diagnostics(diag)
    row = 0
    status = 0
    idx = 0  # base steps done
    idx_last = 0  # where the last step began
    level = 0
    calm = 0  # steps in a row far below the tolerance
    h_prev = h0
    have_prev = False
    cur = 0
    while True:
        t = idx * h0
        T_in = drive_tension(plant, q, i_a, th)
        if fresh:
            # the last Newton residual was evaluated at exactly this state: reuse its forces
            G0, G1 = G1, G0
            T0, T1 = T1, T0
            F0, F1 = F1, F0
            kt0, kt1 = kt1, kt0
        else:
            qd, vd = distal_position(plant, thr, omr)
            segment_forces(plant, q, v, z, T_in, phi, G0, T0, F0, kt0, qd, vd)
        status = step_health(diag, t, T_in, T0, i_a, y, u, t_lim)
        if adaptive:
            record_row(rows, cur, t, r, y, u, dh, i_a, T_in, 0.0, th, om, drive_proximal(plant, q, th),
                       -distal_position(plant, thr, omr)[0], T0, F0, z, q, v, record_level)
            j_rec = (idx_last // record_every + 1) * record_every  # record points the last step spanned
            while j_rec < idx and row < rec.shape[0]:
                a = (j_rec - idx_last) / (idx - idx_last)
                for c in range(width):
                    rec[row, c] = (1.0 - a) * rows[1 - cur, c] + a * rows[cur, c]
                rec[row, 0] = j_rec * h0
                rec[row, 1] = inputs[j_rec, INP.reference]
                row += 1
                j_rec += record_every
        if idx % record_every == 0 or status != 0:
            if row < rec.shape[0]:
                if adaptive:
                    for c in range(width):
                        rec[row, c] = rows[cur, c]
                else:
                    record_row(rec, row, t, r, y, u, dh, i_a, T_in, 0.0, th, om, drive_proximal(plant, q, th),
                               -distal_position(plant, thr, omr)[0], T0, F0, z, q, v, record_level)
                row += 1
        cur = 1 - cur
        if status != 0:
            diag[DIAG.failure_time_s] = t
            break
        if idx >= n_steps:
            break

        # ---- the step: the largest allowed size, halved until it is accepted -------
        lv = level
        while lv > 0 and (idx + (1 << lv) > n_steps):
            lv -= 1
        while True:
            m = 1 << lv
            if lv > 0:  # an input that is not linear across the step: take a smaller one
                mid = idx + m // 2
                jump = False
                for c in range(inputs.shape[1]):
                    if abs(inputs[mid, c] - 0.5 * (inputs[idx, c] + inputs[idx + m, c])) > etol:
                        jump = True
                if jump:
                    lv -= 1
                    diag[DIAG.steps_rejected] += 1
                    continue
            h = h0 * m
            inv_h = 1.0 / h
            M1 = M1s[lv]
            M2 = M2s[lv]
            gu = gu_l[lv]
            inv_a = inv_a_l[lv]
            gi = inv_a * 0.5 * gu  # from y(n+1) into i(n+1)
            # ---- quantities at n that the step needs ---------------------------
            r1 = inputs[idx + m, INP.reference]
            m1 = inputs[idx + m, INP.measurement]
            u0 = controller_predict(M1, M2, Cc, Dc, xc, r, r1, ym, xpred) + inputs[idx + m, INP.voltage] + gu * m1
            ic, di_x, H0 = drive_begin(plant, v, i_a, om, T_in, inv_a, h, u + u0)
            H0r = plant.rho_r * T0[f - 1] - plant.h_c * y - plant.B_r * omr  # the joint's torque (3), if any

            # ---- Newton on the step displacements, from the extrapolated velocities --
            first = not have_prev
            if h == h_prev:
                om_b, omr_b = om_prev, omr_prev
                for j in range(f):
                    v_back[j] = v_prev[j]
            else:  # the previous velocities that make the hooks' 0.5 h (3 v - v_b) extrapolate linearly
                ratio = h / h_prev
                om_b = om - (om - om_prev) * ratio
                omr_b = omr - (omr - omr_prev) * ratio
                for j in range(f):
                    v_back[j] = v[j] - (v[j] - v_prev[j]) * ratio
            drive_predict(plant, dq, om, om_b, h, first)
            distal_predict(plant, dq, omr, omr_b, h, first)
            for j in range(f):
                dq[off + j] = 0.5 * h * (3.0 * v[j] - v_back[j]) if not first else h * v[j]
            it = 0
            converged = False
            fresh = False
            norm_prev = np.inf
            alpha = 1.0
            it_cap = max_iter if lv == 0 else min(max_iter, 12)
            while it < it_cap:
                it += 1
                T_in1, dTin_x, dTin_q1, dTin_f, _, di_f, dF_th = step_residual(
                    plant, phi, dq, q, v, z, G0, h, ic, di_x, gi, th, om, H0, thr, omr, H0r, q1, v1, z1, dz1, G1, T1,
                    F1, kt1, res)
                norm = residual_norm(plant, res)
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
                        dq[j] = dq_old[j] + alpha * p_n[j]
                    continue
                alpha = 1.0
                norm_prev = norm
                for j in range(n):
                    dq_old[j] = dq[j]
                kappa = step_jacobian(plant, phi, h, T_in1, T1, z1, v1, dz1, kt1, dTin_x, dTin_q1, dTin_f, di_x,
                                      di_f, dF_th, lo, di, up)
                for j in range(n):
                    res[j] = -res[j]
                solve_bordered(lo, di, up, kappa, res, p_n, e_0, w, work)
                big = 0.0
                for j in range(n):
                    dq[j] += p_n[j]
                    scale = k * (distal_unknown_weight(plant) if j >= n - nd else drive_unknown_weight(plant, j))
                    if abs(p_n[j]) * scale > big:
                        big = abs(p_n[j]) * scale
                if not math.isfinite(big):
                    break
                if big <= 1e-3 * ftol:
                    converged = True  # the update is below what the residual can resolve
                    break
            count_iterations(diag, it)
            if converged and not fresh:  # z1, v1, q1 belong to an earlier iterate: advance to the accepted dq
                segment_step_state(plant, q, v, z, dq, off, h, inv_h, q1, v1, z1, dz1)
            err = np.inf
            if converged and adaptive and have_prev:
                err = local_error(plant, v_prev, v, v1, h_prev, h)
            if lv == 0 or (converged and err <= etol):  # accepted (at the smallest step, whatever its error)
                calm = calm + 1 if err <= etol / 16.0 else 0
                break
            lv -= 1  # rejected: halve the step
            calm = 0
            fresh = False
            diag[DIAG.steps_rejected] += 1
        if not converged:
            diag[DIAG.failure_time_s] = t
            status = 2
            break
        level = lv
        if adaptive and calm >= 2 and level < max_level:
            level += 1
            calm = 0

        # ---- accept the step --------------------------------------------------
        om_prev = om
        for j in range(f):
            v_prev[j] = v[j]
            z[j] = z1[j]
            v[j] = v1[j]
            q[j] = q1[j]
        th, om = drive_accept(plant, dq, th, om, h)
        omr_prev = omr
        thr, omr = distal_accept(plant, dq, thr, omr, h)
        y1 = distal_force(plant, q, thr, omr, h)[0]
        i_a = ic + gi * y1 + di_x * dq[0]
        ym = y1 + m1
        controller_accept(M2, xpred, ym, xc)
        r = r1
        y = y1
        u, dh = controller_outputs(Cc, Dc, xc, r, ym)
        u += inputs[idx + m, INP.voltage]
        count_slack(diag, T0, kt0, h)
        diag[DIAG.steps] += 1
        h_prev = h
        have_prev = True
        idx_last = idx
        idx += m
    state[0:f] = q
    state[f:2 * f] = v
    state[2 * f:3 * f] = z
    state[3 * f], state[3 * f + 1], state[3 * f + 2] = i_a, th, om
    state[3 * f + DRIVE_STATES:3 * f + DRIVE_STATES + nc] = xc
    distal_store(plant, state, joint_base, thr, omr)
    return status, idx
