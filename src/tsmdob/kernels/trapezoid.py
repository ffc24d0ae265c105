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
from .health import count_slack, step_health
from .layout import DRIVE_STATES, REC, SEGMENT_BLOCKS_IN_STATE, index
from .linalg import solve_bordered
from .loop import LOOP_HOOKS, record_segments, run_engine, run_trapezoid
from .newton import NEWTON_HOOKS, damped_newton, new_newton_work

__all__ = ["run_trapezoid", "run_adaptive", "register_segment_family", "SegmentWork", "SW", "local_error",
           "step_residual", "step_jacobian", "residual_norm"]

#: the adaptive engine is the engine loop (kept under its earlier name)
run_adaptive = run_engine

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
def step_residual(plant, phi, cw, nw, s):
    """Residual of the trapezoidal step at the unknowns dq = nw.x into nw.res:
    m (v1 - v)/h - (G0 + G1)/2 per segment, the drive's rows and the distal end's. The
    current is i(n+1) = ic + di_x dq[0] + gi F_ext(n+1) (the controller's feedthrough of
    the measured force). Fills the end-of-step state (q1, v1, z1 with dz1 = d c(n+1)/d dq,
    forces G1, T1, F1, tangent stiffness kt1) and, in ``s``, T_in(n+1) and the slopes
    the Jacobian needs."""
    dq = nw.x
    res = nw.res
    f = cw.q.shape[0]
    off = drive_unknowns(plant)
    h = s[SW.h]
    inv_h = 1.0 / h
    segment_step_state(plant, cw.q, cw.v, cw.z, dq, off, h, inv_h, cw.q1, cw.v1, cw.z1, cw.dz1)
    thr1, omr1 = distal_accept(plant, dq, s[SW.thr], s[SW.omr], h)
    qd1, vd1 = distal_position(plant, thr1, omr1)
    y1, dy_q, dy_th = distal_force(plant, cw.q1, thr1, omr1, h)
    gi = s[SW.gi]
    di_x = s[SW.di_x]
    di_f = gi * (dy_q + dy_th)  # the last unknown is q_f (anchor) or the joint's angle
    i1 = s[SW.ic] + gi * y1 + di_x * dq[0]
    T_in1, dTin_x, dTin_q1, dTin_f = drive_end_tension(plant, dq, cw.q1, i1, s[SW.th], di_x, di_f)
    segment_forces_inline(plant, cw.q1, cw.v1, cw.z1, T_in1, phi, cw.G1, cw.T1, cw.F1, cw.kt1, qd1, vd1)
    m_h = plant.m * inv_h
    for j in range(f):
        res[off + j] = m_h * (cw.v1[j] - cw.v[j]) - 0.5 * (cw.G0[j] + cw.G1[j])
    drive_residual(plant, dq, res, i1, T_in1, s[SW.om], s[SW.H0], h)
    distal_residual(plant, dq, res, cw.T1[f - 1], y1, s[SW.thr], s[SW.omr], s[SW.H0r], h)
    s[SW.T_in1], s[SW.dTin_x], s[SW.dTin_q1], s[SW.dTin_f] = T_in1, dTin_x, dTin_q1, dTin_f
    s[SW.di_f], s[SW.dF_th] = di_f, dy_th


@njit(cache=True, error_model="numpy")
def step_jacobian(plant, phi, cw, nw, s):
    """d res / d dq at the last residual's state, as a tridiagonal (nw.lo, nw.di, nw.up) and
    the corner kappa (returned) in row ``off``, column n-1."""
    off = drive_unknowns(plant)
    f = cw.T1.shape[0]
    h = s[SW.h]
    lo = nw.lo
    di = nw.di
    up = nw.up
    segment_jacobian(plant, h, phi, s[SW.T_in1], cw.T1, cw.z1, cw.v1, cw.dz1, cw.kt1, s[SW.dTin_q1], off, lo, di, up)
    c_f = friction_coefficient(plant, cw.z1[f - 1], cw.v1[f - 1])
    distal_jacobian(plant, lo, di, up, c_f, phi[f - 1], cw.kt1[f - 1], s[SW.dF_th], h)
    c1 = friction_coefficient(plant, cw.z1[0], cw.v1[0])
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
        chain_reuse_end_forces(cw)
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
    chain_predict(cw, nw.x, drive_unknowns(plant), h, h_prev, first, False)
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
    chain_accept(cw)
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
    step_residual(plant, phi, ws.chain, ws.newton, ws.s)
    return residual_norm(plant, ws.newton.res)


@njit(cache=True, inline="always", error_model="numpy")
def _newton_solve(plant, ws, phi):
    nw = ws.newton
    kappa = step_jacobian(plant, phi, ws.chain, nw, ws.s)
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
