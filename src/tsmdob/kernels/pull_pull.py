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

State: [q_a, q_b (f_a + f_b), v_a, v_b, z_a, z_b, i_a, theta_l, omega_l, x_c]; the plant is a
:class:`PullPullPair` (plant_a, plant_b, f_a) of two kernel types with the same friction and
spring laws (each tendon's own parameters). The segments' wrap angles are phi_a, phi_b
concatenated. It runs through the engine loop (:func:`tsmdob.kernels.loop.run_engine`:
fixed or adaptive steps, batches) with the hooks below.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .chain import (
    chain_accept,
    chain_predict,
    new_chain_work,
    segment_forces,
    segment_jacobian,
    segment_step_state,
)
from .friction import friction_coefficient
from .health import count_slack, step_health
from .layout import REC, SEGMENT_BLOCKS_IN_STATE, index
from .linalg import solve_tridiagonal2
from .loop import LOOP_HOOKS, PLANT_ENGINES, record_segments, run_engine
from .newton import NEWTON_HOOKS, damped_newton, new_newton_work
from .spring import spring_tension
from .trapezoid import local_error

__all__ = ["PullPullPair", "pull_pull_residual", "pull_pull_jacobian", "PW"]

#: The pull-pull plant: tendon a's and tendon b's kernel types (each its own parameters;
#: the drive's are tendon a's) and f_a, the number of tendon a's segments.
PullPullPair = namedtuple("PullPullPair", ("a", "b", "fa"))

#: The pull-pull scalars: the drive's state (i_a, th, om, om_prev), T_in,a and T_in,b at
#: the step start, the step's constants (h; i(n+1) = ic + di_x dtheta + gi F_ext(n+1);
#: the pulley's torque at n, H0) and the last residual's T_in,a/b(n+1) with their slopes
#: sa, sb, i(n+1), dF_ext/dq_f of each tendon (dya, dyb) and F_ext(n+1) (y1).
PW = index("PullPullScalar", ("i_a", "th", "om", "om_prev", "Ta0", "Tb0", "h", "ic", "di_x", "gi", "H0", "Ta", "Tb",
                              "sa", "sb", "i1", "dya", "dyb", "y1"))
N_PW = len(PW)
#: the pull-pull pair's work arrays: both chains' step displacements, one chain's
#: Jacobian in its own order (loc, dic, upc), the second solve's vector, and the
#: concatenated per-segment blocks the record and the slack count read
PairTemps = namedtuple("PairTemps", ("dqa", "dqb", "loc", "dic", "upc", "zsol", "T_all", "F_all", "z_all", "q_all",
                                     "v_all", "kt_all"))
#: its workspace: the chains a and b, the Newton arrays, the temporaries, the scalars :data:`PW`
PullPullWork = namedtuple("PullPullWork", ("a", "b", "newton", "tmp", "s"))


# Each chain's helpers are called, not inlined, here: inlining the same friction step
# twice into one function trips numba's SSA checks (warnings). The pull-pull engine pays
# the call overhead for it.
@njit(cache=True, error_model="numpy")
def chain_step_state(plant, cw, dq, h):
    """:func:`~tsmdob.kernels.chain.segment_step_state` of one chain, called."""
    segment_step_state(plant, cw.q, cw.v, cw.z, dq, 0, h, 1.0 / h, cw.q1, cw.v1, cw.z1, cw.dz1)


@njit(cache=True, error_model="numpy")
def chain_jacobian(plant, h, phi, T_in1, cw, dTin_q1, lo, di, up):
    """:func:`~tsmdob.kernels.chain.segment_jacobian` of one chain in its own order, called."""
    segment_jacobian(plant, h, phi, T_in1, cw.T1, cw.z1, cw.v1, cw.dz1, cw.kt1, dTin_q1, 0, lo, di, up)


@njit(cache=True, error_model="numpy")
def pull_pull_residual(system, phi, ws):
    """Residual at the unknowns ws.newton.x into ws.newton.res; fills both chains'
    end-of-step state and, in ws.s, T_in,a/b(n+1), their slopes, i(n+1), dF_ext/dq_f of each
    tendon and F_ext(n+1)."""
    pa = system.a
    pb = system.b
    fa = system.fa
    wa = ws.a
    wb = ws.b
    xs = ws.newton.x
    rs = ws.newton.res
    tp = ws.tmp
    sc = ws.s
    fb = wb.q.shape[0]
    h = sc[PW.h]
    inv_h = 1.0 / h
    rho = pa.rho_l
    for j in range(fa):
        tp.dqa[j] = xs[fa - 1 - j]
    for j in range(fb):
        tp.dqb[j] = xs[fa + 1 + j]
    dth = xs[fa]
    chain_step_state(pa, wa, tp.dqa, h)
    chain_step_state(pb, wb, tp.dqb, h)
    th1 = sc[PW.th] + dth
    om1 = 2.0 * dth * inv_h - sc[PW.om]
    Ta, sa = spring_tension(pa, pa.T0 + pa.k * (wa.q1[0] + rho * th1))
    Tb, sb = spring_tension(pb, pb.T0 + pb.k * (wb.q1[0] - rho * th1))
    Toa, soa = spring_tension(pa, pa.T0 - pa.k * wa.q1[fa - 1])
    Tob, sob = spring_tension(pb, pb.T0 - pb.k * wb.q1[fb - 1])
    y1 = pa.c_y * (Toa - Tob)
    i1 = sc[PW.ic] + sc[PW.gi] * y1 + sc[PW.di_x] * dth
    segment_forces(pa, wa.q1, wa.v1, wa.z1, Ta, phi[:fa], wa.G1, wa.T1, wa.F1, wa.kt1, 0.0, 0.0)
    segment_forces(pb, wb.q1, wb.v1, wb.z1, Tb, phi[fa:], wb.G1, wb.T1, wb.F1, wb.kt1, 0.0, 0.0)
    mha = pa.m * inv_h
    mhb = pb.m * inv_h
    for j in range(fa):
        rs[fa - 1 - j] = mha * (wa.v1[j] - wa.v[j]) - 0.5 * (wa.G0[j] + wa.G1[j])
    for j in range(fb):
        rs[fa + 1 + j] = mhb * (wb.v1[j] - wb.v[j]) - 0.5 * (wb.G0[j] + wb.G1[j])
    H1 = pa.k_torque * i1 - rho * (Ta - Tb) - pa.B * om1
    rs[fa] = pa.J * (om1 - sc[PW.om]) * inv_h - 0.5 * (sc[PW.H0] + H1)
    sc[PW.Ta], sc[PW.Tb], sc[PW.sa], sc[PW.sb], sc[PW.i1], sc[PW.y1] = Ta, Tb, sa, sb, i1, y1
    sc[PW.dya] = -pa.c_y * pa.k * soa
    sc[PW.dyb] = pa.c_y * pb.k * sob


@njit(cache=True, error_model="numpy")
def pull_pull_jacobian(system, phi, ws):
    """The tridiagonal (lo, di, up) of ws.newton at the last residual's state, and the
    pulley row's entries in the first and last columns (w0, wn), returned."""
    pa = system.a
    pb = system.b
    fa = system.fa
    a = ws.a
    b = ws.b
    nw = ws.newton
    tmp = ws.tmp
    s = ws.s
    lo = nw.lo
    di = nw.di
    up = nw.up
    loc = tmp.loc
    dic = tmp.dic
    upc = tmp.upc
    fb = b.T1.shape[0]
    n = fa + 1 + fb
    h = s[PW.h]
    rho = pa.rho_l
    k_tq = pa.k_torque
    sa, sb = s[PW.sa], s[PW.sb]
    # chain a, in its own order, then reversed into place
    chain_jacobian(pa, h, phi[:fa], s[PW.Ta], a, sa * pa.k, loc, dic, upc)
    for j in range(fa):
        g = fa - 1 - j
        di[g] = dic[j]
        if j < fa - 1:
            lo[g] = upc[j]  # d res_j / d dq_{j+1}: one column to the left
        if j > 0:
            up[g] = loc[j]
    # chain b in place after the pulley
    chain_jacobian(pb, h, phi[fa:], s[PW.Tb], b, sb * pb.k, loc, dic, upc)
    for j in range(fb):
        g = fa + 1 + j
        di[g] = dic[j]
        if j < fb - 1:
            up[g] = upc[j]
        if j > 0:
            lo[g] = loc[j]
    # the first segments' rows through T_in (dT_in,a/d theta = s_a k_a rho, dT_in,b/d theta = -s_b k_b rho)
    ca = friction_coefficient(pa, a.z1[0], a.v1[0])
    cb = friction_coefficient(pb, b.z1[0], b.v1[0])
    up[fa - 1] = 0.5 * (1.0 + 0.5 * ca * phi[0]) * sa * pa.k * rho
    lo[fa + 1] = -0.5 * (1.0 + 0.5 * cb * phi[fa]) * sb * pb.k * rho
    # the pulley's row: J (om1 - om)/h - (k_tq i1 - rho (T_in,a - T_in,b) - B om1)/2
    di[fa] = 2.0 * pa.J / (h * h) - 0.5 * (k_tq * s[PW.di_x] - rho * rho * (sa * pa.k + sb * pb.k) - 2.0 * pa.B / h)
    lo[fa] = 0.5 * rho * sa * pa.k
    up[fa] = -0.5 * rho * sb * pb.k
    lo[0] = 0.0
    up[n - 1] = 0.0
    return -0.5 * k_tq * s[PW.gi] * s[PW.dya], -0.5 * k_tq * s[PW.gi] * s[PW.dyb]


# ---- the engine loop's hooks for the pull-pull pair ---------------------------------
@njit(cache=True, error_model="numpy")
def _create(system, phi, state, nc):
    fa = system.fa
    f = phi.shape[0]
    fb = f - fa
    s = np.zeros(N_PW)
    d0 = SEGMENT_BLOCKS_IN_STATE * f
    s[PW.i_a], s[PW.th], s[PW.om] = state[d0], state[d0 + 1], state[d0 + 2]
    a = new_chain_work(state[0:fa], state[f:f + fa], state[2 * f:2 * f + fa])
    b = new_chain_work(state[fa:f], state[f + fa:2 * f], state[2 * f + fa:3 * f])
    m = max(fa, fb)
    tmp = PairTemps(np.empty(fa), np.empty(fb), np.empty(m), np.empty(m), np.empty(m), np.empty(f + 1),
                    np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f))
    return PullPullWork(a, b, new_newton_work(f + 1), tmp, s)


@njit(cache=True, inline="always", error_model="numpy")
def _force(system, ws, h):
    pa = system.a
    pb = system.b
    fa = system.fa
    fb = ws.b.q.shape[0]
    return pa.c_y * (spring_tension(pa, pa.T0 - pa.k * ws.a.q[fa - 1])[0]
                     - spring_tension(pb, pb.T0 - pb.k * ws.b.q[fb - 1])[0])


@njit(cache=True, error_model="numpy")
def _begin(system, ws, phi, fresh, diag, t, y, u, t_lim):
    pa = system.a
    pb = system.b
    fa = system.fa
    a = ws.a
    b = ws.b
    s = ws.s
    rho = pa.rho_l
    Ta0 = spring_tension(pa, pa.T0 + pa.k * (a.q[0] + rho * s[PW.th]))[0]
    Tb0 = spring_tension(pb, pb.T0 + pb.k * (b.q[0] - rho * s[PW.th]))[0]
    s[PW.Ta0], s[PW.Tb0] = Ta0, Tb0
    segment_forces(pa, a.q, a.v, a.z, Ta0, phi[:fa], a.G0, a.T0, a.F0, a.kt0, 0.0, 0.0)
    segment_forces(pb, b.q, b.v, b.z, Tb0, phi[fa:], b.G0, b.T0, b.F0, b.kt0, 0.0, 0.0)
    return max(step_health(diag, t, Ta0, a.T0, s[PW.i_a], y, u, t_lim),
               step_health(diag, t, Tb0, b.T0, s[PW.i_a], y, u, t_lim))


@njit(cache=True, error_model="numpy")
def _gather(a, b, tmp):
    """Both chains' start-of-step blocks, a's then b's, into the temporaries."""
    fa = a.q.shape[0]
    for src, dst in ((a.T0, tmp.T_all), (a.F0, tmp.F_all), (a.z, tmp.z_all), (a.q, tmp.q_all), (a.v, tmp.v_all),
                     (a.kt0, tmp.kt_all)):
        dst[:fa] = src
    for src, dst in ((b.T0, tmp.T_all), (b.F0, tmp.F_all), (b.z, tmp.z_all), (b.q, tmp.q_all), (b.v, tmp.v_all),
                     (b.kt0, tmp.kt_all)):
        dst[fa:] = src


@njit(cache=True, inline="always", error_model="numpy")
def _record(system, ws, rec, row, record_level):
    s = ws.s
    tmp = ws.tmp
    _gather(ws.a, ws.b, tmp)
    rec[row, REC.current] = s[PW.i_a]
    rec[row, REC.tension_in] = s[PW.Ta0]
    rec[row, REC.tension_in_b] = s[PW.Tb0]
    rec[row, REC.theta] = s[PW.th]
    rec[row, REC.omega] = s[PW.om]
    rec[row, REC.proximal_displacement] = system.a.rho_l * s[PW.th]
    rec[row, REC.distal_displacement] = 0.0
    record_segments(rec, row, tmp.T_all, tmp.F_all, tmp.z_all, tmp.q_all, tmp.v_all, record_level)


@njit(cache=True, inline="always", error_model="numpy")
def _electrics(system):
    return system.a.L, system.a.R


@njit(cache=True, error_model="numpy")
def _solve(system, ws, phi, h, h_prev, inv_a, gu, u_sum, y, first, ftol, it_cap):
    pa = system.a
    fa = system.fa
    a = ws.a
    b = ws.b
    nw = ws.newton
    s = ws.s
    rho = pa.rho_l
    i_a, om = s[PW.i_a], s[PW.om]
    eb = pa.k_emf * om
    s[PW.h] = h
    s[PW.gi] = inv_a * 0.5 * gu
    s[PW.ic] = inv_a * ((pa.L / h - 0.5 * pa.R) * i_a + 0.5 * u_sum - 0.5 * eb) + inv_a * 0.5 * pa.k_emf * om
    s[PW.di_x] = -inv_a * pa.k_emf / h  # eb(n+1) = k_emf (2 dtheta/h - om)
    s[PW.H0] = pa.k_torque * i_a - rho * (s[PW.Ta0] - s[PW.Tb0]) - pa.B * om
    # Newton start: AB2 on the velocities (linear across a change of step size)
    om_b = s[PW.om_prev] if h == h_prev else om - (om - s[PW.om_prev]) * (h / h_prev)
    nw.x[fa] = h * om if first else 0.5 * h * (3.0 * om - om_b)
    chain_predict(a.v, a.v_prev, a.v_back, nw.x, 0, h, h_prev, first, True)
    chain_predict(b.v, b.v_prev, b.v_back, nw.x, fa + 1, h, h_prev, first, False)
    converged, fresh, it = damped_newton(system, ws, phi, nw, ftol, it_cap)
    if converged and not fresh:  # the end state belongs to an earlier iterate
        pull_pull_residual(system, phi, ws)
    return converged, fresh, it


@njit(cache=True, error_model="numpy")
def _error(system, ws, h_prev, h):
    a = ws.a
    b = ws.b
    return max(local_error(system.a, a.v_prev, a.v, a.v1, h_prev, h),
               local_error(system.b, b.v_prev, b.v, b.v1, h_prev, h))


@njit(cache=True, inline="always", error_model="numpy")
def _accept(system, ws, diag, h):
    s = ws.s
    dth = ws.newton.x[system.fa]
    _gather(ws.a, ws.b, ws.tmp)
    count_slack(diag, ws.tmp.T_all, ws.tmp.kt_all, h)
    s[PW.om_prev] = s[PW.om]
    a = ws.a
    b = ws.b
    chain_accept(a.q, a.v, a.z, a.q1, a.v1, a.z1, a.v_prev)
    chain_accept(b.q, b.v, b.z, b.q1, b.v1, b.z1, b.v_prev)
    s[PW.th], s[PW.om] = s[PW.th] + dth, 2.0 * dth / h - s[PW.om]
    s[PW.i_a] = s[PW.i1]
    return s[PW.y1]


@njit(cache=True, inline="always", error_model="numpy")
def _store(system, ws, state, nc):
    a = ws.a
    b = ws.b
    s = ws.s
    fa = system.fa
    f = fa + b.q.shape[0]
    state[0:fa] = a.q
    state[fa:f] = b.q
    state[f:f + fa] = a.v
    state[f + fa:2 * f] = b.v
    state[2 * f:2 * f + fa] = a.z
    state[2 * f + fa:3 * f] = b.z
    d0 = SEGMENT_BLOCKS_IN_STATE * f
    state[d0], state[d0 + 1], state[d0 + 2] = s[PW.i_a], s[PW.th], s[PW.om]


# ---- the damped Newton's hooks ---------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def _newton_residual(pair, work, wrap):
    pull_pull_residual(pair, wrap, work)
    res, fa, rho = work.newton.res, pair.fa, pair.a.rho_l
    norm = 0.0
    for j in range(res.shape[0]):
        a_r = abs(res[j]) / (rho if j == fa else 1.0)
        if a_r > norm:
            norm = a_r
    return norm


@njit(cache=True, inline="always", error_model="numpy")
def _newton_solve(system, ws, phi):
    nw = ws.newton
    fa = system.fa
    n = nw.x.shape[0]
    w0, wn = pull_pull_jacobian(system, phi, ws)
    # (T + e_m w^T) p = -res, w = w0 e_0 + wn e_{n-1}: Sherman-Morrison on two solves
    zsol = ws.tmp.zsol
    p = nw.p
    nw.e[fa] = 1.0
    solve_tridiagonal2(nw.lo, nw.di, nw.up, nw.res, p, nw.e, zsol, nw.work)
    nw.e[fa] = 0.0
    corr = (w0 * p[0] + wn * p[n - 1]) / (1.0 + w0 * zsol[0] + wn * zsol[n - 1])
    for j in range(n):
        p[j] -= corr * zsol[j]


@njit(cache=True, inline="always", error_model="numpy")
def _newton_scale(system, ws, j):
    return system.a.k * (system.a.rho_l if j == system.fa else 1.0)


PULL_PULL_FAMILY = {"work_create": _create, "work_force": _force, "work_begin": _begin, "work_record": _record,
                    "work_electrics": _electrics, "work_solve": _solve, "work_error": _error, "work_accept": _accept,
                    "work_store": _store, "newton_residual": _newton_residual, "newton_solve": _newton_solve,
                    "newton_scale": _newton_scale}
for _name, _table in {**LOOP_HOOKS, **NEWTON_HOOKS}.items():
    _table[PullPullPair] = PULL_PULL_FAMILY[_name]
PLANT_ENGINES[PullPullPair] = run_engine
