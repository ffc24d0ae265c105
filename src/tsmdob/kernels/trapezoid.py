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

This module is the segment plants' step: the hooks of the engine loop
(:func:`tsmdob.kernels.loop.run_engine`, which every plant family runs) and of the damped
Newton (:mod:`tsmdob.kernels.newton`) for every segment variant, registered by
:func:`register_segment_family`. Its workspace is a :class:`SegmentWork`: the chain's
arrays (:class:`~tsmdob.kernels.chain.ChainWork`), the Newton arrays and the scalars
:data:`SW` (the drive's and the distal end's state, and the step's constants).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .chain import (
    chain_accept,
    chain_predict,
    chain_reuse_end_forces,
    new_chain_work,
    segment_forces,
    segment_forces_inline,
    segment_jacobian,
    segment_step_state,
)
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
from .layout import DIAG, DRIVE_STATES, INP, REC, SEGMENT_BLOCKS_IN_STATE, STATUS, STEP, index
from .linalg import solve_bordered
from .loop import LOOP_HOOKS, PLANT_ENGINES, input_jumps, interpolate_rows, record_segments, record_signals
from .newton import NEWTON_HOOKS, damped_newton, new_newton_work

__all__ = ["run_segment_plant", "run_adaptive", "register_segment_family", "SegmentWork", "SW", "local_error",
           "step_residual", "step_jacobian", "residual_norm"]


#: The segment plant's scalars in its workspace: the drive's state (current i_a [A],
#: shaft angle and speed th, om, om at the step before), the distal end's (thr, omr,
#: omr_prev), T_in at the step start, the step's constants (size h; the current's
#: i(n+1) = ic + di_x dq[0] + gi F_ext(n+1); the shaft's and the joint's torque at n, H0,
#: H0r) and what the last residual found for the Jacobian (T_in(n+1) and its slopes
#: dTin_x, dTin_q1, dTin_f; di_f = di(n+1)/d dq[-1]; dF_th = dF_ext/d theta_r).
SW = index("SegmentScalar", ("i_a", "th", "om", "om_prev", "thr", "omr", "omr_prev", "T_in", "h", "ic", "di_x",
                             "gi", "H0", "H0r", "T_in1", "dTin_x", "dTin_q1", "dTin_f", "di_f", "dF_th"))
N_SW = len(SW)
#: a segment plant's workspace: the chain's arrays, the Newton arrays, the scalars :data:`SW`
SegmentWork = namedtuple("SegmentWork", ("chain", "newton", "s"))


@njit(cache=True, error_model="numpy")
def step_residual(plant, phi, dq, res, q, v, z, G0, q1, v1, z1, dz1, G1, T1, F1, kt1, s):
    """Residual of the trapezoidal step at the unknowns dq into res (the chain's arrays of
    :class:`~tsmdob.kernels.chain.ChainWork` passed one by one: a call per Newton iteration
    that takes a named tuple of arrays costs numba a reference count per member, 3x the
    engine's time):
    m (v1 - v)/h - (G0 + G1)/2 per segment, the drive's rows and the distal end's. The
    current is i(n+1) = ic + di_x dq[0] + gi F_ext(n+1) (the controller's feedthrough of
    the measured force). Fills the end-of-step state (q1, v1, z1 with dz1 = d c(n+1)/d dq,
    forces G1, T1, F1, tangent stiffness kt1) and, in ``s``, T_in(n+1) and the slopes
    the Jacobian needs."""
    f = q.shape[0]
    off = drive_unknowns(plant)
    h = s[SW.h]
    inv_h = 1.0 / h
    segment_step_state(plant, q, v, z, dq, off, h, inv_h, q1, v1, z1, dz1)
    thr1, omr1 = distal_accept(plant, dq, s[SW.thr], s[SW.omr], h)
    qd1, vd1 = distal_position(plant, thr1, omr1)
    y1, dy_q, dy_th = distal_force(plant, q1, thr1, omr1, h)
    gi = s[SW.gi]
    di_x = s[SW.di_x]
    di_f = gi * (dy_q + dy_th)  # the last unknown is q_f (anchor) or the joint's angle
    i1 = s[SW.ic] + gi * y1 + di_x * dq[0]
    T_in1, dTin_x, dTin_q1, dTin_f = drive_end_tension(plant, dq, q1, i1, s[SW.th], di_x, di_f)
    segment_forces_inline(plant, q1, v1, z1, T_in1, phi, G1, T1, F1, kt1, qd1, vd1)
    m_h = plant.m * inv_h
    for j in range(f):
        res[off + j] = m_h * (v1[j] - v[j]) - 0.5 * (G0[j] + G1[j])
    drive_residual(plant, dq, res, i1, T_in1, s[SW.om], s[SW.H0], h)
    distal_residual(plant, dq, res, T1[f - 1], y1, s[SW.thr], s[SW.omr], s[SW.H0r], h)
    s[SW.T_in1], s[SW.dTin_x], s[SW.dTin_q1], s[SW.dTin_f] = T_in1, dTin_x, dTin_q1, dTin_f
    s[SW.di_f], s[SW.dF_th] = di_f, dy_th


@njit(cache=True, error_model="numpy")
def step_jacobian(plant, phi, lo, di, up, T1, z1, v1, dz1, kt1, s):
    """d res / d dq at the last residual's state (its end-of-step arrays and ``s``), as a
    tridiagonal (lo, di, up) and the corner kappa (returned) in row ``off``, column n-1."""
    off = drive_unknowns(plant)
    f = T1.shape[0]
    h = s[SW.h]
    segment_jacobian(plant, h, phi, s[SW.T_in1], T1, z1, v1, dz1, kt1, s[SW.dTin_q1], off, lo, di, up)
    c_f = friction_coefficient(plant, z1[f - 1], v1[f - 1])
    distal_jacobian(plant, lo, di, up, c_f, phi[f - 1], kt1[f - 1], s[SW.dF_th], h)
    c1 = friction_coefficient(plant, z1[0], v1[0])
    return drive_jacobian(plant, phi[0], lo, di, up, c1, s[SW.di_x], s[SW.di_f], s[SW.dTin_x], s[SW.dTin_f], h)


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
def segment_record_row(rec, row, t, r, y, u, dh, i_a, T_in, T_in_b, th, om, prox, dist, T0, F0, z, q, v,
                       record_level):
    """One recorded sample of :func:`run_segment_plant` into row ``row`` of ``rec``, by the
    column names of :data:`~tsmdob.kernels.layout.REC`."""
    record_signals(rec, row, t, r, y, u, dh)
    rec[row, REC.current] = i_a
    rec[row, REC.tension_in] = T_in
    rec[row, REC.tension_in_b] = T_in_b
    rec[row, REC.theta] = th
    rec[row, REC.omega] = om
    rec[row, REC.proximal_displacement] = prox
    rec[row, REC.distal_displacement] = dist
    record_segments(rec, row, T0, F0, z, q, v, record_level)


@njit(cache=True, error_model="numpy")
def run_segment_plant(plant, phi, M1s, M2s, Cc, Dc, inputs, state, settings, n_steps, record_every, rec, record_level,
                 diag):
    """The segment plants' own loop: :func:`tsmdob.kernels.loop.run_engine`'s algorithm
    (the same steps, checks, records and results, bit for bit: the engine-loop tests
    compare the two) written out for the segment chain with its arrays as local variables.
    numba counts a reference on every array it takes out of a workspace tuple inside the
    step loop (247 reference-count calls in run_engine's compiled loop against 38 here),
    which made the shared loop 2.3x slower on this, the default engine
    (``benchmarks/engine_loop.py``); until the workspace is laid out so that numba need
    not count, the default engine keeps this loop.

    Advance the run over ``n_steps`` base steps of settings[STEP.h] with steps of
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
    sc = np.zeros(N_SW)  # the step's scalars as step_residual and step_jacobian take them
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
            segment_record_row(rows, cur, t, r, y, u, dh, i_a, T_in, 0.0, th, om, drive_proximal(plant, q, th),
                       -distal_position(plant, thr, omr)[0], T0, F0, z, q, v, record_level)
            row = interpolate_rows(rec, row, rows, cur, inputs, idx_last, idx, record_every, h0)
        if idx % record_every == 0 or status != 0:
            if row < rec.shape[0]:
                if adaptive:
                    for c in range(width):
                        rec[row, c] = rows[cur, c]
                else:
                    segment_record_row(rec, row, t, r, y, u, dh, i_a, T_in, 0.0, th, om, drive_proximal(plant, q, th),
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
            if lv > 0 and input_jumps(inputs, idx, m, etol):  # not linear across the step: a smaller one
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
            sc[SW.h], sc[SW.ic], sc[SW.di_x], sc[SW.gi], sc[SW.H0], sc[SW.H0r] = h, ic, di_x, gi, H0, H0r
            sc[SW.th], sc[SW.om], sc[SW.thr], sc[SW.omr] = th, om, thr, omr
            it = 0
            converged = False
            fresh = False
            norm_prev = np.inf
            alpha = 1.0
            it_cap = max_iter if lv == 0 else min(max_iter, 12)
            while it < it_cap:
                it += 1
                step_residual(plant, phi, dq, res, q, v, z, G0, q1, v1, z1, dz1, G1, T1, F1, kt1, sc)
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
                kappa = step_jacobian(plant, phi, lo, di, up, T1, z1, v1, dz1, kt1, sc)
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
            status = STATUS.newton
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


# ---- the engine loop's hooks for a segment plant ------------------------------------
@njit(cache=True, error_model="numpy")
def _create(plant, phi, state, nc):
    f = phi.shape[0]
    s = np.zeros(N_SW)
    d0 = SEGMENT_BLOCKS_IN_STATE * f
    s[SW.i_a], s[SW.th], s[SW.om] = state[d0], state[d0 + 1], state[d0 + 2]
    s[SW.thr], s[SW.omr] = distal_load(plant, state, d0 + DRIVE_STATES + nc)  # the distal end's state, if any
    cw = new_chain_work(state[0:f], state[f:2 * f], state[2 * f:3 * f])
    return SegmentWork(cw, new_newton_work(f + drive_unknowns(plant) + distal_unknowns(plant)), s)


@njit(cache=True, inline="always", error_model="numpy")
def _force(plant, ws, h):
    return distal_force(plant, ws.chain.q, ws.s[SW.thr], ws.s[SW.omr], h)[0]


@njit(cache=True, inline="always", error_model="numpy")
def _begin(plant, ws, phi, fresh, diag, t, y, u, t_lim):
    cw = ws.chain
    s = ws.s
    T_in = drive_tension(plant, cw.q, s[SW.i_a], s[SW.th])
    s[SW.T_in] = T_in
    if fresh:
        chain_reuse_end_forces(cw.G0, cw.T0, cw.F0, cw.kt0, cw.G1, cw.T1, cw.F1, cw.kt1)
    else:
        qd, vd = distal_position(plant, s[SW.thr], s[SW.omr])
        segment_forces(plant, cw.q, cw.v, cw.z, T_in, phi, cw.G0, cw.T0, cw.F0, cw.kt0, qd, vd)
    return step_health(diag, t, T_in, cw.T0, s[SW.i_a], y, u, t_lim)


@njit(cache=True, inline="always", error_model="numpy")
def _record(plant, ws, rec, row, record_level):
    cw = ws.chain
    s = ws.s
    rec[row, REC.current] = s[SW.i_a]
    rec[row, REC.tension_in] = s[SW.T_in]
    rec[row, REC.tension_in_b] = 0.0
    rec[row, REC.theta] = s[SW.th]
    rec[row, REC.omega] = s[SW.om]
    rec[row, REC.proximal_displacement] = drive_proximal(plant, cw.q, s[SW.th])
    rec[row, REC.distal_displacement] = -distal_position(plant, s[SW.thr], s[SW.omr])[0]
    record_segments(rec, row, cw.T0, cw.F0, cw.z, cw.q, cw.v, record_level)


@njit(cache=True, inline="always", error_model="numpy")
def _electrics(plant):
    return plant.L, plant.R


@njit(cache=True, error_model="numpy")
def _solve(plant, ws, phi, h, h_prev, inv_a, gu, u_sum, y, first, ftol, it_cap):
    cw = ws.chain
    nw = ws.newton
    s = ws.s
    f = cw.q.shape[0]
    gi = inv_a * 0.5 * gu  # from y(n+1) into i(n+1)
    ic, di_x, H0 = drive_begin(plant, cw.v, s[SW.i_a], s[SW.om], s[SW.T_in], inv_a, h, u_sum)
    s[SW.h], s[SW.gi], s[SW.ic], s[SW.di_x], s[SW.H0] = h, gi, ic, di_x, H0
    s[SW.H0r] = plant.rho_r * cw.T0[f - 1] - plant.h_c * y - plant.B_r * s[SW.omr]  # the joint's torque (3), if any
    # Newton from the extrapolated velocities
    if h == h_prev:
        om_b, omr_b = s[SW.om_prev], s[SW.omr_prev]
    else:  # the previous velocities that make the hooks' 0.5 h (3 v - v_b) extrapolate linearly
        ratio = h / h_prev
        om_b = s[SW.om] - (s[SW.om] - s[SW.om_prev]) * ratio
        omr_b = s[SW.omr] - (s[SW.omr] - s[SW.omr_prev]) * ratio
    drive_predict(plant, nw.x, s[SW.om], om_b, h, first)
    distal_predict(plant, nw.x, s[SW.omr], omr_b, h, first)
    chain_predict(cw.v, cw.v_prev, cw.v_back, nw.x, drive_unknowns(plant), h, h_prev, first, False)
    converged, fresh, it = damped_newton(plant, ws, phi, nw, ftol, it_cap)
    if converged and not fresh:  # z1, v1, q1 belong to an earlier iterate: advance to the accepted dq
        segment_step_state(plant, cw.q, cw.v, cw.z, nw.x, drive_unknowns(plant), h, 1.0 / h, cw.q1, cw.v1, cw.z1,
                           cw.dz1)
    return converged, fresh, it


@njit(cache=True, inline="always", error_model="numpy")
def _error(plant, ws, h_prev, h):
    cw = ws.chain
    return local_error(plant, cw.v_prev, cw.v, cw.v1, h_prev, h)


@njit(cache=True, inline="always", error_model="numpy")
def _accept(plant, ws, diag, h):
    cw = ws.chain
    s = ws.s
    dq = ws.newton.x
    s[SW.om_prev] = s[SW.om]
    chain_accept(cw.q, cw.v, cw.z, cw.q1, cw.v1, cw.z1, cw.v_prev)
    s[SW.th], s[SW.om] = drive_accept(plant, dq, s[SW.th], s[SW.om], h)
    s[SW.omr_prev] = s[SW.omr]
    s[SW.thr], s[SW.omr] = distal_accept(plant, dq, s[SW.thr], s[SW.omr], h)
    y1 = distal_force(plant, cw.q, s[SW.thr], s[SW.omr], h)[0]
    s[SW.i_a] = s[SW.ic] + s[SW.gi] * y1 + s[SW.di_x] * dq[0]
    count_slack(diag, cw.T0, cw.kt0, h)
    return y1


@njit(cache=True, inline="always", error_model="numpy")
def _store(plant, ws, state, nc):
    cw = ws.chain
    s = ws.s
    f = cw.q.shape[0]
    state[0:f] = cw.q
    state[f:2 * f] = cw.v
    state[2 * f:3 * f] = cw.z
    d0 = SEGMENT_BLOCKS_IN_STATE * f
    state[d0], state[d0 + 1], state[d0 + 2] = s[SW.i_a], s[SW.th], s[SW.om]
    distal_store(plant, state, d0 + DRIVE_STATES + nc, s[SW.thr], s[SW.omr])


# ---- the damped Newton's hooks ---------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def _newton_residual(plant, ws, phi):
    cw = ws.chain
    nw = ws.newton
    step_residual(plant, phi, nw.x, nw.res, cw.q, cw.v, cw.z, cw.G0, cw.q1, cw.v1, cw.z1, cw.dz1, cw.G1, cw.T1, cw.F1,
                  cw.kt1, ws.s)
    return residual_norm(plant, nw.res)


@njit(cache=True, inline="always", error_model="numpy")
def _newton_solve(plant, ws, phi):
    nw = ws.newton
    cw = ws.chain
    kappa = step_jacobian(plant, phi, nw.lo, nw.di, nw.up, cw.T1, cw.z1, cw.v1, cw.dz1, cw.kt1, ws.s)
    solve_bordered(nw.lo, nw.di, nw.up, kappa, nw.res, nw.p, nw.e, nw.w, nw.work)


@njit(cache=True, inline="always", error_model="numpy")
def _newton_scale(plant, ws, j):
    n = ws.newton.x.shape[0]
    return plant.k * (distal_unknown_weight(plant) if j >= n - distal_unknowns(plant) else
                      drive_unknown_weight(plant, j))


SEGMENT_FAMILY = {"work_create": _create, "work_force": _force, "work_begin": _begin, "work_record": _record,
                  "work_electrics": _electrics, "work_solve": _solve, "work_error": _error, "work_accept": _accept,
                  "work_store": _store, "newton_residual": _newton_residual, "newton_solve": _newton_solve,
                  "newton_scale": _newton_scale}


def register_segment_family(cls):
    """Make the segment variant ``cls`` (registered with its drive, friction, spring and
    distal hooks, :func:`tsmdob.kernels.registry.register_variant`) a plant family of the
    engine loop and the damped Newton."""
    for name, table in {**LOOP_HOOKS, **NEWTON_HOOKS}.items():
        table[cls] = SEGMENT_FAMILY[name]
    PLANT_ENGINES[cls] = run_segment_plant


#: the segment plants' engine under its earlier name
run_adaptive = run_segment_plant
