"""The engine's one step loop, which every plant family runs: health checks, recording,
the linear controller inside the implicit step, adaptive accept/reject and the state's
write-back, written once (:func:`run_engine`).

A plant family (the segment plants of :mod:`.trapezoid`, the pull-pull pair of
:mod:`.pull_pull`, the reduced plant of :mod:`.play`) is a named-tuple class of its
parameters and one implementation of each hook below, registered in ``LOOP_HOOKS``
(numba resolves them per family at compile time, :mod:`.variants`). Its workspace
``ws`` is its own named tuple of arrays (the plant's state at the step start and end,
and its solver's arrays); the loop never looks inside it.

The contract every family meets (one signature for all)::

    run_engine(system, phi, M1s, M2s, C, D, inputs, state, settings, n_steps,
               record_every, rec, record_level, diag) -> (status, base steps done)

``system``: the family's named tuple; ``phi``: the segments' wrap angles;
``M1s[l], M2s[l], C, D``: the linear controller (:mod:`.controller`) for the step
h 2^l; ``inputs``: rows [r, voltage, measurement] per base step (:data:`.layout.INP`);
``state``: the layout of :mod:`.layout` (``SEGMENT_STATES``, ``DRIVE_STATE_NAMES``, the
controller's states, the distal end's), updated in place; ``settings``: indexed by
:data:`.layout.STEP`; ``rec`` rows as :data:`.layout.REC`; ``diag`` as :data:`.layout.DIAG`.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .controller import controller_accept, controller_feedthrough, controller_outputs, controller_predict
from .health import count_iterations, reset_diagnostics
from .layout import DIAG, DRIVE_STATES, INP, NCOL_FIXED, REC, SEGMENT_BLOCKS_IN_STATE, STATUS, STEP
from .variants import variant_hook

__all__ = ["run_engine", "run_trapezoid", "run_plant", "run_plant_engine", "PLANT_ENGINES", "LOOP_HOOKS",
           "record_signals", "record_segments"]

_CREATE, _FORCE, _BEGIN, _RECORD, _ELECTRICS, _SOLVE, _ERROR, _ACCEPT, _STORE = ({} for _ in range(9))
#: the family's workspace, loaded from ``state``: (system, phi, state, nc) -> ws
work_create = variant_hook("work_create", "system, phi, state, nc", _CREATE)
#: F_ext at the step start, N: (system, ws, h) -> y
work_force = variant_hook("work_force", "system, ws, h", _FORCE)
#: forces at the step start and the health check (:func:`.health.step_health`); ``fresh``:
#: the last residual was evaluated at exactly this state: (system, ws, phi, fresh, diag,
#: t, y, u, t_lim) -> status
work_begin = variant_hook("work_begin", "system, ws, phi, fresh, diag, t, y, u, t_lim", _BEGIN)
#: the family's record columns of row ``row`` (after :func:`record_signals`):
#: (system, ws, rec, row, record_level)
work_record = variant_hook("work_record", "system, ws, rec, row, record_level", _RECORD)
#: the armature's inductance and resistance: (system) -> (L [H], R [ohm])
work_electrics = variant_hook("work_electrics", "system", _ELECTRICS)
#: one trapezoidal step of size h with the controller's voltage sum u(n) + u(n+1)
#: (without its feedthrough of F_ext(n+1), which the family adds through gu):
#: (system, ws, phi, h, h_prev, inv_a, gu, u_sum, y, first, ftol, it_cap) ->
#: (converged, fresh, iterations)
work_solve = variant_hook("work_solve", "system, ws, phi, h, h_prev, inv_a, gu, u_sum, y, first, ftol, it_cap", _SOLVE)
#: the step's local error estimate, N: (system, ws, h_prev, h) -> error
work_error = variant_hook("work_error", "system, ws, h_prev, h", _ERROR)
#: accept the solved step: the end state becomes the start state: (system, ws, diag, h) -> F_ext(n+1)
work_accept = variant_hook("work_accept", "system, ws, diag, h", _ACCEPT)
#: write the plant's part of the state back: (system, ws, state, nc)
work_store = variant_hook("work_store", "system, ws, state, nc", _STORE)
#: the engine a family runs (its kernel type -> an njit function with run_engine's
#: signature): run_engine for the pull-pull pair and the reduced plant; the segment plants
#: register their own written-out loop (:func:`tsmdob.kernels.trapezoid.run_segment_plant`)
PLANT_ENGINES = {}
run_plant = variant_hook("run_plant", "system, phi, M1s, M2s, Cc, Dc, inputs, state, settings, n_steps, record_every, "
                         "rec, record_level, diag", PLANT_ENGINES)
#: every hook a plant family implements, by name
LOOP_HOOKS = {"work_create": _CREATE, "work_force": _FORCE, "work_begin": _BEGIN, "work_record": _RECORD,
              "work_electrics": _ELECTRICS, "work_solve": _SOLVE, "work_error": _ERROR, "work_accept": _ACCEPT,
              "work_store": _STORE}


@njit(cache=True, inline="always", error_model="numpy")
def record_signals(rec, row, t, r, y, u, dh):
    """The loop's own columns of a record row: time, reference, F_ext, voltage, d_hat."""
    rec[row, REC.time] = t
    rec[row, REC.reference] = r
    rec[row, REC.force] = y
    rec[row, REC.voltage] = u
    rec[row, REC.d_hat] = dh


@njit(cache=True, inline="always", error_model="numpy")
def record_segments(rec, row, T, F, z, q, v, record_level):
    """The per-segment blocks of a record row: at ``record_level`` >= 1 the tensions,
    frictions and friction states, at >= 2 also the positions and velocities."""
    f = q.shape[0]
    base = NCOL_FIXED
    if record_level >= 1:
        for j in range(f):
            rec[row, base + j] = T[j]
            rec[row, base + f + j] = F[j]
            rec[row, base + 2 * f + j] = z[j]
    if record_level >= 2:
        for j in range(f):
            rec[row, base + 3 * f + j] = q[j]
            rec[row, base + 4 * f + j] = v[j]


@njit(cache=True, error_model="numpy")
def run_plant_engine(system, phi, M1s, M2s, Cc, Dc, inputs, state, settings, n_steps, record_every, rec,
                     record_level, diag):
    """The family's engine (:data:`PLANT_ENGINES`) with adaptive steps: :func:`run_engine`'s
    signature and contract, callable from Python."""
    return run_plant(system, phi, M1s, M2s, Cc, Dc, inputs, state, settings, n_steps, record_every, rec,
                     record_level, diag)


@njit(cache=True, error_model="numpy")
def run_trapezoid(system, phi, M1, M2, Cc, Dc, inputs, state, settings, n_steps, record_every, rec, record_level,
                  diag):
    """The family's engine (:data:`PLANT_ENGINES`, e.g. :func:`run_engine`) with one step
    size, settings[STEP.h]; ``M1``, ``M2`` the controller's matrices for it
    (settings[STEP.max_level] is ignored)."""
    nc = M1.shape[0]
    fixed = settings.copy()
    fixed[STEP.max_level] = 0.0
    return run_plant(system, phi, M1.reshape((1, nc, nc)), M2.reshape((1, nc, 2)), Cc, Dc, inputs, state, fixed,
                     n_steps, record_every, rec, record_level, diag)


@njit(cache=True, error_model="numpy")
def input_jumps(inputs, idx, m, tol):
    """Whether an input row is not linear across base steps idx .. idx + m: its midpoint
    differs from the mean of its ends by more than ``tol`` (in the inputs' own units)."""
    mid = idx + m // 2
    for c in range(inputs.shape[1]):
        if abs(inputs[mid, c] - 0.5 * (inputs[idx, c] + inputs[idx + m, c])) > tol:
            return True
    return False


@njit(cache=True, error_model="numpy")
def interpolate_rows(rec, row, rows, cur, inputs, idx_last, idx, record_every, h0):
    """Fill the record points strictly inside the last step (idx_last .. idx) linearly
    between its end rows ``rows[1 - cur]`` and ``rows[cur]``; the reference column is the
    input's own value. Returns the next free row."""
    j_rec = (idx_last // record_every + 1) * record_every
    while j_rec < idx and row < rec.shape[0]:
        a = (j_rec - idx_last) / (idx - idx_last)
        for c in range(rec.shape[1]):
            rec[row, c] = (1.0 - a) * rows[1 - cur, c] + a * rows[cur, c]
        rec[row, REC.time] = j_rec * h0
        rec[row, REC.reference] = inputs[j_rec, INP.reference]
        row += 1
        j_rec += record_every
    return row


#: The linear controller as the loop runs it: the trapezoidal matrices per step level
#: (M1s, M2s), the output matrices C, D, per level its feedthrough from F_ext(n+1) into
#: u(n+1) (gu) and 1 / (L/h + R/2) (inv_a), its state xc and the predicted state xpred.
LoopController = namedtuple("LoopController", ("M1s", "M2s", "C", "D", "gu", "inv_a", "xc", "xpred"))
#: What the loop records: the record rows ``rec``, the rows at the last two step ends
#: (``ends``, for interpolation inside long steps), every how many base steps a row is
#: written and the record level.
Recording = namedtuple("Recording", ("rec", "ends", "every", "level"))


@njit(cache=True, error_model="numpy")
def loop_controller(system, M1s, M2s, Cc, Dc, xc, h0, max_level):
    """The :class:`LoopController` for levels 0 .. max_level of the base step h0."""
    L, R = work_electrics(system)
    gu = np.empty(max_level + 1)
    inv_a = np.empty(max_level + 1)
    for lv in range(max_level + 1):
        gu[lv] = controller_feedthrough(M1s[lv], M2s[lv], Cc, Dc)
        inv_a[lv] = 1.0 / (L / (h0 * 2.0**lv) + 0.5 * R)
    return LoopController(M1s, M2s, Cc, Dc, gu, inv_a, xc, np.empty(xc.shape[0]))


@njit(cache=True, error_model="numpy")
def record_step(system, ws, rc, row, cur, inputs, idx, idx_last, h0, adaptive, due, t, r, y, u, dh):
    """Record the step start at base step idx (row ``row`` if ``due``) and, in an adaptive
    run, the record points the last step spanned; returns the next free row."""
    rec = rc.rec
    if adaptive:
        record_signals(rc.ends, cur, t, r, y, u, dh)
        work_record(system, ws, rc.ends, cur, rc.level)
        row = interpolate_rows(rec, row, rc.ends, cur, inputs, idx_last, idx, rc.every, h0)
    if due and row < rec.shape[0]:
        if adaptive:
            rec[row, :] = rc.ends[cur, :]
        else:
            record_signals(rec, row, t, r, y, u, dh)
            work_record(system, ws, rec, row, rc.level)
        row += 1
    return row


@njit(cache=True, error_model="numpy")
def attempt_step(system, ws, phi, ctl, inputs, settings, diag, idx, lv, r, ym, u, y, h_prev, have_prev):
    """The step from base step idx: the size h 2^lv, halved until it is accepted (its error
    estimate within settings[STEP.error_tol], or at the smallest size whatever its error)
    or its Newton fails at the smallest size. Returns (converged, fresh, level taken,
    error estimate, whether a try was rejected for its error or its Newton)."""
    h0, ftol, max_iter, etol = (settings[STEP.h], settings[STEP.force_tol], int(settings[STEP.max_iter]),
                                settings[STEP.error_tol])
    adaptive = ctl.gu.shape[0] > 1
    rejected = False
    while True:
        m = 1 << lv
        if lv > 0 and input_jumps(inputs, idx, m, etol):  # take a smaller step
            lv -= 1
            diag[DIAG.steps_rejected] += 1
            continue
        u0 = (controller_predict(ctl.M1s[lv], ctl.M2s[lv], ctl.C, ctl.D, ctl.xc, r, inputs[idx + m, INP.reference], ym,
                                 ctl.xpred)
              + inputs[idx + m, INP.voltage] + ctl.gu[lv] * inputs[idx + m, INP.measurement])
        it_cap = max_iter if lv == 0 else min(max_iter, 12)
        converged, fresh, it = work_solve(system, ws, phi, h0 * m, h_prev, ctl.inv_a[lv], ctl.gu[lv], u + u0, y,
                                          not have_prev, ftol, it_cap)
        count_iterations(diag, it)
        err = np.inf
        if converged and adaptive and have_prev:
            err = work_error(system, ws, h_prev, h0 * m)
        if lv == 0 or (converged and err <= etol):  # accepted (at the smallest step, whatever its error)
            return converged, fresh, lv, err, rejected
        lv -= 1  # rejected: halve the step
        rejected = True
        diag[DIAG.steps_rejected] += 1


@njit(cache=True, error_model="numpy")
def run_engine(system, phi, M1s, M2s, Cc, Dc, inputs, state, settings, n_steps, record_every, rec, record_level,
               diag):
    """Advance the run over ``n_steps`` base steps of settings[STEP.h] with steps of h 2^l,
    l = 0 .. settings[STEP.max_level], chosen by the family's local error estimate
    (bounded by settings[STEP.error_tol], N); ``M1s[l]``, ``M2s[l]`` are the controller's
    trapezoidal matrices for the step h 2^l.

    A step is rejected and retried at half the size when its error estimate exceeds the
    tolerance, its Newton iteration fails (at l > 0 after 12 iterations), or an input
    row is not linear across it (:func:`input_jumps`; :func:`attempt_step`); it is doubled
    after two steps below 1/16 of the tolerance. Rows of ``rec`` are written every
    ``record_every`` base steps, linearly interpolated between the ends of a step that
    spans them (:func:`record_step`). With max_level 0 every step is h and nothing is
    interpolated. Returns (status, base steps done); status codes in
    ``layout.STATUS_MESSAGES``.
    """
    nc = M1s.shape[1]
    h0, t_lim, etol = settings[STEP.h], settings[STEP.tension_limit], settings[STEP.error_tol]
    max_level = min(int(settings[STEP.max_level]), M1s.shape[0] - 1)
    x0 = SEGMENT_BLOCKS_IN_STATE * phi.shape[0] + DRIVE_STATES  # the controller's states in ``state``
    ctl = loop_controller(system, M1s[:max_level + 1], M2s[:max_level + 1], Cc, Dc, state[x0:x0 + nc].copy(), h0,
                          max_level)
    ws = work_create(system, phi, state, nc)
    rc = Recording(rec, np.empty((2, rec.shape[1])), record_every, record_level)
    adaptive = max_level > 0

    y = work_force(system, ws, h0)
    ym = y + inputs[0, INP.measurement]  # what the controller sees
    r = inputs[0, INP.reference]
    u, dh = controller_outputs(Cc, Dc, ctl.xc, r, ym)
    u += inputs[0, INP.voltage]
    reset_diagnostics(diag)
    row, status, idx, idx_last, level, calm, cur = 0, STATUS.ok, 0, 0, 0, 0, 0
    h_prev = h0
    have_prev = False
    fresh = False
    while True:
        t = idx * h0
        status = work_begin(system, ws, phi, fresh, diag, t, y, u, t_lim)
        row = record_step(system, ws, rc, row, cur, inputs, idx, idx_last, h0, adaptive,
                          idx % record_every == 0 or status != STATUS.ok, t, r, y, u, dh)
        cur = 1 - cur
        if status != STATUS.ok or idx >= n_steps:
            if status != STATUS.ok:
                diag[DIAG.failure_time_s] = t
            break
        lv = level  # the largest allowed step that ends within the run
        while lv > 0 and (idx + (1 << lv) > n_steps):
            lv -= 1
        converged, fresh, lv, err, rejected = attempt_step(system, ws, phi, ctl, inputs, settings, diag, idx, lv, r,
                                                           ym, u, y, h_prev, have_prev)
        if not converged:
            diag[DIAG.failure_time_s] = t
            status = STATUS.newton
            break
        if rejected:
            calm = 0
        calm = calm + 1 if err <= etol / 16.0 else 0
        level = lv
        if adaptive and calm >= 2 and level < max_level:
            level += 1
            calm = 0
        # ---- accept the step --------------------------------------------------
        m = 1 << lv
        h = h0 * m
        y = work_accept(system, ws, diag, h)
        ym = y + inputs[idx + m, INP.measurement]
        controller_accept(ctl.M2s[lv], ctl.xpred, ym, ctl.xc)
        r = inputs[idx + m, INP.reference]
        u, dh = controller_outputs(Cc, Dc, ctl.xc, r, ym)
        u += inputs[idx + m, INP.voltage]
        diag[DIAG.steps] += 1
        h_prev = h
        have_prev = True
        idx_last = idx
        idx += m
    state[x0:x0 + nc] = ctl.xc
    work_store(system, ws, state, nc)
    return status, idx
