"""The Dahl reduced plant: the segment chain taken as massless but with each segment's
Dahl friction state kept, driven by the motor under the stall coupling, and a linear
controller; one scalar implicit equation per step.

The model. Eqs. (21)-(24) with m = 0 (and b = 0: b times the segments' relative speed
is 1e-5 N in the PI+DOB cycle) leave each segment's quasi-static force balance,

    T_i - T_(i-1) = F_i = z_i N_i,   N_i = (phi_i / 2) (T_(i-1) + T_i),   T_0 := T_in,

so with a_i = z_i phi_i / 2 the tension field follows from the friction states and the
proximal drive alone:

    T_(i-1) = T_i (1 - a_i) / (1 + a_i),   T_f = T_out.                            (B1)

The springs, T_i = k (q_(i+1) - q_i) with q_(f+1) = 0 at the anchor (the pretension T_0
of (A9) is zero here), give the positions back from the tensions:

    q_i = q_(i+1) - T_i / k.                                                      (B2)

Dahl's law z_i' = sigma (v_i - z_i |v_i| / mu_c) (the paper's friction state) does not
depend on the rate, only on the path: dz/dq = sigma (1 - z sgn(dq) / mu_c), whose exact
solution over a displacement dq of one sign is

    z+ = s mu_c + (z - s mu_c) exp(-sigma |dq| / mu_c),   s = sgn(dq)             (B3)

(:func:`tsmdob.kernels.friction.dahl_update`). Its slope at z = 0 is the pre-sliding
spring sigma N_i per segment (about 8e6 N/m at 5 N for Table 2), the stick that the
pure-play reduced plant (:mod:`.play`, the limit sigma -> infinity) drops. The motor is the
stall coupling of the full plant: T_in = k_torque i_a (eta n_g K_t / rho_l), and (1) with
the back-EMF from theta_l' = -v_1 / rho_l,

    L i' + R i = u + k_emf q_1'.                                                  (B4)

Masses gone, the chain has no modes; the only dynamics left are the current, the
controller and the friction states' hysteresis, so steps of tens to hundreds of us are
possible where the full plant's stiff chain needs about 1 us.

One step. The trapezoidal rule for (B4), with the back-EMF's exact average k_emf dq_1/h,
and the controller's u(n+1) = u0 + gu c_y T_f(n+1), gives i(n+1) = ic + di_x dq_1 + di_f
T_f(n+1). Each segment's friction state at the step's end is (B3) over its step
displacement dq_i = q_i(n+1) - q_i(n) (one sign over the step: a reversal is placed at a
step end). The unknowns are the step displacements dq_i, and the residual rows the
balances at the step's end,

    R_i = T_i(n+1) (1 - a_i(n+1)) - T_(i-1)(n+1) (1 + a_i(n+1)),   T_0(n+1) = k_torque i(n+1),

a tridiagonal Jacobian with one corner entry (row 1, column f: T_f's feedthrough into the
current), solved by the shared damped Newton (:mod:`.newton`) with the Sherman-Morrison
solve of :mod:`.linalg`. (A scalar unknown, T_f(n+1) with a sweep from the anchor, does
not work: while segments stick, their pre-sliding springs to the sheath make the sweep's
sensitivity grow by a factor of several per segment, and the step's tensions are lost to
rounding.)

It runs through the engine loop (:func:`tsmdob.kernels.loop.run_engine`: fixed or
adaptive steps, batches) with the hooks below; the state layout is the segment plant's
(q, v the last step's mean velocity dq/h, z the Dahl states). ``plant`` is a
:class:`MasslessDahlStallPlant` (the fields of ``SEGMENT_PARAMS``; m, b, J, B unused).
Its adaptive step's error estimate is the reduced plant's (:func:`.play.current_local_error`:
the trapezoidal rule's local error of the current, taken to T_in).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .friction import dahl_update
from .health import step_health
from .layout import REC, SEGMENT_BLOCKS_IN_STATE, SEGMENT_PARAMS, index
from .linalg import solve_tridiagonal2
from .loop import LOOP_HOOKS, PLANT_ENGINES, record_segments, run_engine
from .newton import NEWTON_HOOKS, damped_newton, new_newton_work
from .play import current_local_error

__all__ = ["MasslessDahlStallPlant", "massless_residual", "massless_jacobian", "DS"]

MasslessDahlStallPlant = namedtuple("MasslessDahlStallPlant", SEGMENT_PARAMS)

#: The Dahl reduced plant's scalars: the current i_a, the currents at the two step ends
#: before (i_prev, i_prev2), the step between those (h_prev2), the last step's size
#: (h_last), how many earlier step ends are known (0-2), the step's current coefficients
#: i(n+1) = ic + di_x dq_1 + di_f T_f(n+1), and the last residual's i(n+1) and T_f(n+1).
DS = index("DahlScalar", ("i_a", "i_prev", "i_prev2", "h_prev2", "h_last", "history", "ic", "di_x", "di_f", "i1",
                          "Tf1"))
N_DS = len(DS)
#: its workspace: tensions at the step start (T) and end (T1), frictions Fr, Dahl states
#: at the start (z) and end (z1, with dz1 = dz1/d dq), positions (q, q1), the last step's
#: mean velocities v, the Newton arrays (unknowns dq), the scalars :data:`DS`
DahlWork = namedtuple("DahlWork", ("T", "T1", "Fr", "z", "z1", "dz1", "q", "q1", "v", "newton", "s"))


@njit(cache=True, inline="always", error_model="numpy")
def massless_residual(k, mu_c, sigma, k_tq, phi, q, z, dq, ic, di_x, di_f, T1, q1, z1, dz1, res):
    """The step's end state from the displacements dq (q1 = q + dq, z1 by (B3) with dz1 =
    dz1/d dq, T1 by the springs, T_0(n+1) = k_tq (ic + di_x dq_1 + di_f T_f(n+1))) and the
    balances R_i into res. Returns (largest abs(R_i), N; T_0(n+1))."""
    f = q.shape[0]
    for j in range(f):
        q1[j] = q[j] + dq[j]
        zz, slope, _ = dahl_update(z[j], dq[j], mu_c, sigma)  # (B3)
        z1[j] = zz
        dz1[j] = slope
    for j in range(f - 1):
        T1[j] = k * (q1[j + 1] - q1[j])
    T1[f - 1] = -k * q1[f - 1]  # the anchor at q_(f+1) = 0
    T_in1 = k_tq * (ic + di_x * dq[0] + di_f * T1[f - 1])
    left = T_in1
    norm = 0.0
    for j in range(f):
        a = 0.5 * phi[j] * z1[j]
        res[j] = T1[j] * (1.0 - a) - left * (1.0 + a)
        if abs(res[j]) > norm:
            norm = abs(res[j])
        left = T1[j]
    return norm, T_in1


@njit(cache=True, inline="always", error_model="numpy")
def massless_jacobian(k, k_tq, phi, T_in1, T1, z1, dz1, di_x, di_f, lo, di, up):
    """dR/d dq at the last residual's state: the tridiagonal (lo, di, up) and the corner
    entry kappa = dR_1/d dq_f (returned; for f = 1 it is added to the diagonal, 0 returned)."""
    f = T1.shape[0]
    for j in range(f):
        a = 0.5 * phi[j] * z1[j]
        left = T_in1 if j == 0 else T1[j - 1]
        d_left = k_tq * di_x if j == 0 else k  # d T_(i-1)(n+1) / d dq_i
        di[j] = -k * (1.0 - a) - d_left * (1.0 + a) - (T1[j] + left) * 0.5 * phi[j] * dz1[j]
        if j < f - 1:
            up[j] = k * (1.0 - a)
        if j > 0:
            lo[j] = k * (1.0 + a)
    kappa = (1.0 + 0.5 * phi[0] * z1[0]) * k * k_tq * di_f  # T_in(n+1) through T_f's feedthrough
    if f == 1:
        di[0] += kappa
        kappa = 0.0
    return kappa


@njit(cache=True, error_model="numpy")
def massless_frictions(T, T_in, Fr):
    """The massless balance's frictions F_i = T_i - T_(i-1) (T_0 := T_in), into Fr."""
    left = T_in
    for j in range(T.shape[0]):
        Fr[j] = T[j] - left
        left = T[j]


# ---- the engine loop's hooks for the Dahl reduced plant ----------------------------
@njit(cache=True, error_model="numpy")
def _create(plant, phi, state, nc):
    f = phi.shape[0]
    k = plant.k
    q = state[0:f].copy()
    v = state[f:2 * f].copy()
    z = state[2 * f:3 * f].copy()
    T = np.empty(f)
    for j in range(f - 1):
        T[j] = k * (q[j + 1] - q[j])
    T[f - 1] = -k * q[f - 1]
    s = np.zeros(N_DS)
    s[DS.i_a] = state[SEGMENT_BLOCKS_IN_STATE * f]
    return DahlWork(T, np.empty(f), np.empty(f), z, np.empty(f), np.empty(f), q, np.empty(f), v, new_newton_work(f),
                    s)


@njit(cache=True, inline="always", error_model="numpy")
def _force(plant, ws, h):
    return plant.c_y * ws.T[ws.T.shape[0] - 1]


@njit(cache=True, inline="always", error_model="numpy")
def _begin(plant, ws, phi, fresh, diag, t, y, u, t_lim):
    s = ws.s
    T = ws.T
    T_in = plant.k_torque * s[DS.i_a]
    massless_frictions(T, T_in, ws.Fr)
    return step_health(diag, t, T_in, T, s[DS.i_a], y, u, t_lim)


@njit(cache=True, inline="always", error_model="numpy")
def _record(plant, ws, rec, row, record_level):
    rec[row, REC.current] = ws.s[DS.i_a]
    rec[row, REC.tension_in] = plant.k_torque * ws.s[DS.i_a]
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
    """The step's displacements by the damped Newton, from the last step's velocities."""
    s = ws.s
    nw = ws.newton
    v = ws.v
    x = nw.x
    # i(n+1) = ic + di_x dq_1 + di_f T_f(n+1): trapezoidal (B4), the back-EMF's exact average
    s[DS.ic] = inv_a * ((plant.L / h - 0.5 * plant.R) * s[DS.i_a] + 0.5 * u_sum)
    s[DS.di_x] = inv_a * plant.k_emf / h
    s[DS.di_f] = inv_a * 0.5 * gu * plant.c_y
    for j in range(x.shape[0]):
        x[j] = h * v[j]  # the last step's velocity held
    converged, fresh, it = damped_newton(plant, ws, phi, nw, ftol, it_cap)
    if converged and not fresh:  # the end state belongs to an earlier iterate
        _residual(plant, ws, phi)
    return converged, fresh, it


@njit(cache=True, inline="always", error_model="numpy")
def _error(plant, ws, h_prev, h):
    s = ws.s
    if s[DS.history] < 2.0:
        return np.inf
    return current_local_error(plant.k_torque, s[DS.i_prev2], s[DS.i_prev], s[DS.i_a], s[DS.i1], s[DS.h_prev2],
                               h_prev, h)


@njit(cache=True, inline="always", error_model="numpy")
def _accept(plant, ws, diag, h):
    s = ws.s
    T = ws.T
    T1 = ws.T1
    q = ws.q
    q1 = ws.q1
    z = ws.z
    z1 = ws.z1
    v = ws.v
    for j in range(T.shape[0]):
        T[j] = T1[j]
        v[j] = (q1[j] - q[j]) / h
        q[j] = q1[j]
        z[j] = z1[j]
    s[DS.i_prev2] = s[DS.i_prev]
    s[DS.i_prev] = s[DS.i_a]
    s[DS.h_prev2] = s[DS.h_last]
    s[DS.h_last] = h
    s[DS.history] = min(s[DS.history] + 1.0, 2.0)
    s[DS.i_a] = s[DS.i1]
    return plant.c_y * s[DS.Tf1]


@njit(cache=True, inline="always", error_model="numpy")
def _store(plant, ws, state, nc):
    f = ws.T.shape[0]
    state[0:f] = ws.q
    state[f:2 * f] = ws.v
    state[2 * f:3 * f] = ws.z
    state[SEGMENT_BLOCKS_IN_STATE * f] = ws.s[DS.i_a]


# ---- the damped Newton's hooks -----------------------------------------------------
@njit(cache=True, error_model="numpy")
def _residual(plant, ws, phi):
    s = ws.s
    norm, T_in1 = massless_residual(plant.k, plant.mu_c, plant.sigma, plant.k_torque, phi, ws.q, ws.z, ws.newton.x,
                                    s[DS.ic], s[DS.di_x], s[DS.di_f], ws.T1, ws.q1, ws.z1, ws.dz1, ws.newton.res)
    s[DS.i1] = T_in1 / plant.k_torque
    s[DS.Tf1] = ws.T1[ws.T1.shape[0] - 1]
    return norm


@njit(cache=True, inline="always", error_model="numpy")
def _newton_residual(plant, ws, phi):
    return _residual(plant, ws, phi)


@njit(cache=True, inline="always", error_model="numpy")
def _newton_solve(plant, ws, phi):
    nw = ws.newton
    s = ws.s
    kappa = massless_jacobian(plant.k, plant.k_torque, phi, plant.k_torque * s[DS.i1], ws.T1, ws.z1, ws.dz1,
                              s[DS.di_x], s[DS.di_f], nw.lo, nw.di, nw.up)
    # (T + kappa e_1 e_f^T) p = -res: Sherman-Morrison on one factorisation with two right-hand sides
    p = nw.p
    w = nw.w
    e = nw.e
    n = p.shape[0]
    e[0] = 1.0
    solve_tridiagonal2(nw.lo, nw.di, nw.up, nw.res, p, e, w, nw.work)
    e[0] = 0.0
    corr = kappa * p[n - 1] / (1.0 + kappa * w[n - 1])
    for j in range(n):
        p[j] -= corr * w[j]


@njit(cache=True, inline="always", error_model="numpy")
def _newton_scale(plant, ws, j):
    return plant.k


DAHL_MASSLESS_FAMILY = {"work_create": _create, "work_force": _force, "work_begin": _begin, "work_record": _record,
                        "work_electrics": _electrics, "work_solve": _solve, "work_error": _error,
                        "work_accept": _accept, "work_store": _store, "newton_residual": _newton_residual,
                        "newton_solve": _newton_solve, "newton_scale": _newton_scale}
for _name, _table in {**LOOP_HOOKS, **NEWTON_HOOKS}.items():
    _table[MasslessDahlStallPlant] = DAHL_MASSLESS_FAMILY[_name]
PLANT_ENGINES[MasslessDahlStallPlant] = run_engine
