"""How much could a lockstep batch (issue 25, item 1) gain? A measured bound.

    python benchmarks/lockstep_bound.py            # about 3 minutes
    python benchmarks/lockstep_bound.py --quick    # a smoke run

The question: advance N plants of the default set (the +-10 % box around the real and
nominal presets, seed 0) together on the fixed 1 us step, vectorised across plants
(numba, the plant axis innermost, AVX2: 4 doubles per lane register), and reach the
issue's target, 5x faster per plant than today's ``simulate_batch`` (one plant per
thread, ``prange`` over this machine's 2 cores), within 1e-12 of single runs.

Every figure is a ratio of two timings made in this one process, alternated and repeated
(the machine is shared; the spread of the repeats is printed):

(a) today's batch against single runs: ``simulate_batch`` on N plants (PI+DOB, stall
    coupling, paper_demo_reference, 1 us) against ``simulate`` on each in turn; and the
    share of the engine's time that is Newton iterations.
(b) the hot part in lockstep: one Newton iteration of the stall / Dahl / linear-spring /
    anchor plant (the step residual with the exact Dahl update, its norm, the tridiagonal
    Jacobian with the corner entry, the bordered Thomas solve, the update) for N plants,
    written with arrays (segment, plant), against N calls of the engine's own functions
    (``trapezoid.step_residual``, ``residual_norm``, ``step_jacobian``,
    ``linalg.solve_bordered``). The lockstep kernels are checked bit for bit against the
    engine's functions on states taken from real runs, and their machine code is searched
    for packed AVX2 instructions (ymm registers). Each part is also timed alone.
(c) the cost of divergence: an instrumented copy of the engine's loop (built here from
    ``run_segment_plant``'s source with two lines added; the library is not changed)
    records every step's Newton iteration count and every step's Dahl reversals (segments
    whose velocity changes sign inside the step). A lockstep step costs the largest
    iteration count of its lanes; lanes that stick, slip or reverse differently take
    different branches of the Dahl update.

The estimate at the end combines them; the conclusions are in
``benchmarks/lockstep-bound-2026-12-17.txt`` and the README's "Speed" section.
"""

from __future__ import annotations

import argparse
import inspect
import math
import os
import platform
import textwrap
import time

import numba
import numpy as np
from numba import njit

import tsmdob
from tsmdob.kernels import linalg, trapezoid
from tsmdob.kernels.friction import dahl_step
from tsmdob.robust import PhysicalUncertainty
from tsmdob.sim import PIDOB, paper_demo_reference, simulate, simulate_batch
from tsmdob.sim.engine import prepare

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
CTRL = PIDOB.from_params(NOM)
REF = paper_demo_reference()
SW = trapezoid.SW
N_SW = trapezoid.N_SW


def plants(n):
    return PhysicalUncertainty.around(REAL, NOM, margin=0.1).sample_params(np.random.default_rng(0), n)


def spread(xs):
    xs = np.asarray(xs)
    return f"{np.median(xs):.2f} (min {xs.min():.2f}, max {xs.max():.2f}, {xs.size} repeats)"


# ---- (c) the instrumented engine: the engine's own loop, two lines added -------------
def instrumented_engine():
    """``run_segment_plant`` compiled from its own source with three extra arguments:
    ``its[idx]`` gets the Newton iteration count of the step from base step idx,
    ``rev[idx]`` the number of segments whose Dahl update split at a reversal, and every
    ``snap_every`` steps ``snaps`` gets a row [q, v, z, G0, dq start, scalars] of the
    Newton's inputs (for the micro-benchmarks of (b))."""
    src = textwrap.dedent(inspect.getsource(trapezoid.run_segment_plant.py_func))
    src = src.replace("@njit(cache=True, error_model=\"numpy\")\n", "")
    src = src.replace("record_level,\n                 diag):",
                      "record_level,\n                 diag, its, rev, snaps, snap_every):")
    snap = ("            sc[SW.th], sc[SW.om], sc[SW.thr], sc[SW.omr] = th, om, thr, omr\n"
            "            if idx % snap_every == 0 and idx // snap_every < snaps.shape[0]:\n"
            "                srow = idx // snap_every\n"
            "                for j in range(f):\n"
            "                    snaps[srow, j] = q[j]\n"
            "                    snaps[srow, f + j] = v[j]\n"
            "                    snaps[srow, 2 * f + j] = z[j]\n"
            "                    snaps[srow, 3 * f + j] = G0[j]\n"
            "                for j in range(n):\n"
            "                    snaps[srow, 4 * f + j] = dq[j]\n"
            "                for j in range(sc.shape[0]):\n"
            "                    snaps[srow, 4 * f + n + j] = sc[j]\n")
    assert src.count("            sc[SW.th], sc[SW.om], sc[SW.thr], sc[SW.omr] = th, om, thr, omr\n") == 1
    src = src.replace("            sc[SW.th], sc[SW.om], sc[SW.thr], sc[SW.omr] = th, om, thr, omr\n", snap)
    cnt = ("            count_iterations(diag, it)\n"
           "            its[idx] = it\n"
           "            nrev = 0\n"
           "            for j in range(f):\n"
           "                if v[j] * (2.0 * dq[off + j] / h - v[j]) < 0.0:\n"
           "                    nrev += 1\n"
           "            rev[idx] = nrev\n")
    assert src.count("            count_iterations(diag, it)\n") == 1
    src = src.replace("            count_iterations(diag, it)\n", cnt)
    scope = dict(vars(trapezoid))
    exec(src, scope)  # noqa: S102 - the library's own source, two lines added
    return njit(error_model="numpy")(scope["run_segment_plant"])


# ---- (b) the lockstep kernels: stall drive, Dahl, linear spring, fixed anchor --------
# P[p, b]: plant b's parameter p, in this order
PARAMS = ("m", "b", "k", "T0", "sigma", "mu_c", "c_y", "k_torque")
PM, PB, PK, PT0, PSIG, PMU, PCY, PKT = range(len(PARAMS))


@njit(error_model="numpy")
def ls_dahl(P, q, v, z, dq, S, q1, v1, z1, dz1):
    """The end-of-step state for all lanes: the vectorisable part, then the exact Dahl
    update (a libm exp() per segment and lane: numba has no vector exp without SVML)."""
    f, nb = q.shape
    for j in range(f):
        for b in range(nb):
            q1[j, b] = q[j, b] + dq[j, b]
            v1[j, b] = 2.0 * dq[j, b] * (1.0 / S[SW.h, b]) - v[j, b]
    for j in range(f):
        for b in range(nb):
            zz, dzz = dahl_step(z[j, b], dq[j, b], v[j, b], S[SW.h, b], P[PMU, b], P[PSIG, b])
            z1[j, b] = zz
            dz1[j, b] = dzz


@njit(error_model="numpy")
def ls_forces(P, phi, q1, v1, z1, dq, S, res, v, G0, G1, T1, F1, kt1, norm):
    """Everything of the step residual after the Dahl update, for all lanes: the
    anchor's force, the current and T_in(n+1), the forces, the residual rows, the norm."""
    f, nb = q1.shape
    for b in range(nb):
        k = P[PK, b]
        T = P[PT0, b] - k * q1[f - 1, b]
        y1 = P[PCY, b] * T
        dy_q = -P[PCY, b] * k * 1.0
        gi = S[SW.gi, b]
        di_x = S[SW.di_x, b]
        di_f = gi * (dy_q + 0.0)
        i1 = S[SW.ic, b] + gi * y1 + di_x * dq[0, b]
        k_tq = P[PKT, b]
        S[SW.T_in1, b] = k_tq * i1
        S[SW.dTin_x, b] = 1.0 * k_tq * di_x
        S[SW.dTin_q1, b] = 1.0 * k_tq * di_x
        S[SW.dTin_f, b] = 1.0 * k_tq * di_f
        S[SW.di_f, b] = di_f
        S[SW.dF_th, b] = 0.0
    for i in range(f - 1):
        for b in range(nb):
            T1[i, b] = P[PT0, b] + P[PK, b] * (q1[i + 1, b] - q1[i, b])
            kt1[i, b] = 1.0 * P[PK, b]
    for b in range(nb):
        T1[f - 1, b] = P[PT0, b] + P[PK, b] * (0.0 - q1[f - 1, b])
        kt1[f - 1, b] = 1.0 * P[PK, b]
        norm[b] = 0.0
    for i in range(f):
        for b in range(nb):
            left = S[SW.T_in1, b] if i == 0 else T1[i - 1, b]
            N = 0.5 * phi[i, b] * (left + T1[i, b])
            F1[i, b] = z1[i, b] * N
            vl = v1[0, b] if i == 0 else v1[i - 1, b]
            vr = v1[i + 1, b] if i < f - 1 else 0.0
            G1[i, b] = P[PB, b] * (vr - 2.0 * v1[i, b] + vl) + T1[i, b] - left - F1[i, b]
            r = P[PM, b] * (1.0 / S[SW.h, b]) * (v1[i, b] - v[i, b]) - 0.5 * (G0[i, b] + G1[i, b])
            res[i, b] = r
            a = abs(r) * 1.0
            norm[b] = a if a > norm[b] else norm[b]


@njit(error_model="numpy")
def ls_jacobian(P, phi, T1, z1, v1, dz1, kt, S, lo, di, up, kappa):
    f, nb = T1.shape
    for j in range(f):
        for b in range(nb):
            h = S[SW.h, b]
            bb = 2.0 * P[PB, b] / h
            left = S[SW.T_in1, b] if j == 0 else T1[j - 1, b]
            N1 = 0.5 * phi[j, b] * (left + T1[j, b])
            c1 = z1[j, b]
            if j == 0:
                dleft = S[SW.dTin_q1, b]
                dG_dd = -bb - kt[0, b] - dleft - dz1[0, b] * N1 - c1 * 0.5 * phi[0, b] * (dleft - kt[0, b])
            else:
                dG_dd = (-2.0 * bb - kt[j, b] - kt[j - 1, b] - dz1[j, b] * N1
                         - c1 * 0.5 * phi[j, b] * (kt[j - 1, b] - kt[j, b]))
            di[j, b] = 2.0 * P[PM, b] / (h * h) - 0.5 * dG_dd
            if j < f - 1:
                up[j, b] = -0.5 * (bb + kt[j, b] - c1 * 0.5 * phi[j, b] * kt[j, b])
            if j > 0:
                lo[j, b] = -0.5 * (bb + kt[j - 1, b] + c1 * 0.5 * phi[j, b] * kt[j - 1, b])
    for b in range(nb):
        kappa[b] = 0.5 * (1.0 + 0.5 * z1[0, b] * phi[0, b]) * S[SW.dTin_f, b]


@njit(error_model="numpy")
def ls_solve(lo, di, up, kappa, rhs, out, w, cp, ib):
    """solve_bordered for all lanes: Thomas with the two right-hand sides (rhs, e_0),
    then Sherman-Morrison; the same operations in the same order per lane."""
    n, nb = di.shape
    for b in range(nb):
        ib[b] = 1.0 / di[0, b]
        out[0, b] = rhs[0, b] * ib[b]
        w[0, b] = 1.0 * ib[b]
    for j in range(1, n):
        for b in range(nb):
            cp[j - 1, b] = up[j - 1, b] * ib[b]
            ib[b] = 1.0 / (di[j, b] - lo[j, b] * cp[j - 1, b])
            out[j, b] = (rhs[j, b] - lo[j, b] * out[j - 1, b]) * ib[b]
            w[j, b] = (0.0 - lo[j, b] * w[j - 1, b]) * ib[b]
    for j in range(n - 2, -1, -1):
        for b in range(nb):
            out[j, b] -= cp[j, b] * out[j + 1, b]
            w[j, b] -= cp[j, b] * w[j + 1, b]
    for b in range(nb):
        ib[b] = kappa[b] * out[n - 1, b] / (1.0 + kappa[b] * w[n - 1, b]) if kappa[b] != 0.0 else 0.0
    for j in range(n):
        for b in range(nb):
            out[j, b] = out[j, b] - ib[b] * w[j, b] if kappa[b] != 0.0 else out[j, b]


@njit(error_model="numpy")
def ls_update(P, dq, dq_old, p, res, big):
    n, nb = dq.shape
    for b in range(nb):
        big[b] = 0.0
    for j in range(n):
        for b in range(nb):
            dq_old[j, b] = dq[j, b]
            res[j, b] = -res[j, b]
    return 0


@njit(error_model="numpy")
def ls_apply(P, dq, p, big):
    n, nb = dq.shape
    for j in range(n):
        for b in range(nb):
            dq[j, b] += p[j, b]
            a = abs(p[j, b]) * P[PK, b]
            big[b] = a if a > big[b] else big[b]


@njit(error_model="numpy")
def ls_iteration(P, phi, W, S, norm, kappa, big, ib, reps):
    """``reps`` Newton iterations' work for all lanes (W[name] the (f, N) arrays), from
    the same start each time (the timing of (b))."""
    q, v, z, G0, dq0 = W[0], W[1], W[2], W[3], W[4]
    dq, q1, v1, z1, dz1, G1, T1, F1, kt1 = W[5], W[6], W[7], W[8], W[9], W[10], W[11], W[12], W[13]
    res, lo, di, up, p, w, cp, dq_old = W[14], W[15], W[16], W[17], W[18], W[19], W[20], W[21]
    for _ in range(reps):
        dq[:, :] = dq0
        ls_dahl(P, q, v, z, dq, S, q1, v1, z1, dz1)
        ls_forces(P, phi, q1, v1, z1, dq, S, res, v, G0, G1, T1, F1, kt1, norm)
        ls_jacobian(P, phi, T1, z1, v1, dz1, kt1, S, lo, di, up, kappa)
        ls_update(P, dq, dq_old, p, res, big)
        ls_solve(lo, di, up, kappa, res, p, w, cp, ib)
        ls_apply(P, dq, p, big)
    return norm[0]


@njit(error_model="numpy")
def scalar_iteration(plant_list, phi, snap, reps, out):
    """The same work through the engine's own functions, one plant after another (each
    plant's arrays its own, as in the engine loop)."""
    nb, f = phi.shape
    n = f
    total = 0.0
    for b in range(nb):
        plant = plant_list[b]
        ph = phi[b].copy()
        q = snap[b, 0:f].copy()
        v = snap[b, f:2 * f].copy()
        z = snap[b, 2 * f:3 * f].copy()
        G0 = snap[b, 3 * f:4 * f].copy()
        dq0 = snap[b, 4 * f:4 * f + n].copy()
        sc = snap[b, 4 * f + n:].copy()
        dq = np.empty(n)
        q1, v1, z1, dz1 = np.empty(f), np.empty(f), np.empty(f), np.empty(f)
        G1, T1, F1, kt1 = np.empty(f), np.empty(f), np.empty(f), np.empty(f)
        res, lo, di, up = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        p_n, w, work, e_0, dq_old = np.empty(n), np.empty(n), np.empty(n), np.zeros(n), np.empty(n)
        k = plant.k
        for _ in range(reps):
            for j in range(n):
                dq[j] = dq0[j]
            trapezoid.step_residual(plant, ph, dq, res, q, v, z, G0, q1, v1, z1, dz1, G1, T1, F1, kt1, sc)
            norm = trapezoid.residual_norm(plant, res)
            for j in range(n):
                dq_old[j] = dq[j]
            kappa = trapezoid.step_jacobian(plant, ph, lo, di, up, T1, z1, v1, dz1, kt1, sc)
            for j in range(n):
                res[j] = -res[j]
            linalg.solve_bordered(lo, di, up, kappa, res, p_n, e_0, w, work)
            big = 0.0
            for j in range(n):
                dq[j] += p_n[j]
                if abs(p_n[j]) * k > big:
                    big = abs(p_n[j]) * k
            total += norm + big
        out[b, 0:n] = dq
        out[b, n:n + f] = z1
        out[b, n + f:n + 2 * f] = G1
    return total


@njit(error_model="numpy")
def exp_only(x, reps):
    acc = 0.0
    for _ in range(reps):
        for j in range(x.shape[0]):
            acc += math.exp(-x[j])
    return acc


# ---- helpers ------------------------------------------------------------------------
def run_instrumented(eng, prep, n_steps, snap_every, n_snaps):
    f = prep.f
    n = f
    rec = prep.record_buffer(0)
    diag = prep.diag_buffer()
    its = np.zeros(n_steps + 1, np.int64)
    rev = np.zeros(n_steps + 1, np.int64)
    snaps = np.full((n_snaps, 4 * f + n + N_SW), np.nan)
    state = prep.initial_state()
    c = prep.kernel_controller
    st, _ = eng(prep.kernel_plant, prep.phi, c.M1.reshape((1,) + c.M1.shape), c.M2.reshape((1,) + c.M2.shape), c.C,
                c.D, prep.inputs, state, prep.settings, n_steps, prep.every, rec, 0, diag, its, rev, snaps, snap_every)
    return st, its[:n_steps], rev[:n_steps], snaps, state, diag


def lockstep_arrays(preps, snaps):
    """The (f, N) arrays of the lockstep kernels from the plants' snapshot rows."""
    nb = len(preps)
    f = preps[0].f
    n = f
    P = np.array([[getattr(pr.kernel_plant, name) for pr in preps] for name in PARAMS])
    phi = np.ascontiguousarray(np.stack([pr.phi for pr in preps]).T)
    blocks = [snaps[:, 0:f], snaps[:, f:2 * f], snaps[:, 2 * f:3 * f], snaps[:, 3 * f:4 * f],
              snaps[:, 4 * f:4 * f + n]]
    W = np.zeros((22, f, nb))
    for i, blk in enumerate(blocks):
        W[i] = blk.T
    S = np.ascontiguousarray(snaps[:, 4 * f + n:].T)
    return P, phi, W, S


ARITH = ("vaddpd", "vsubpd", "vmulpd", "vdivpd", "vmaxpd", "vminpd", "vandpd", "vblendvpd", "vcmppd")


def packed_avx2(fn, sig_index=0):
    """Counts in ``fn``'s machine code (AT&T syntax, numba's ``inspect_asm``): packed
    double arithmetic on ymm registers (4 lanes, AVX2), on xmm (2 lanes), scalar double
    arithmetic (..sd), FMA instructions (vfmadd...), packed divides on ymm, and calls."""
    asm = list(fn.inspect_asm().values())[sig_index]
    ops = [ln.split() for ln in asm.splitlines() if ln.strip() and not ln.strip().startswith((".", "#"))]
    ops = [(o[0], " ".join(o[1:])) for o in ops if o]

    def count(pred):
        return sum(1 for op, arg in ops if pred(op, arg))

    return dict(ymm_pd=count(lambda op, a: op.startswith(ARITH) and "%ymm" in a),
                xmm_pd=count(lambda op, a: op.startswith(ARITH) and "%ymm" not in a),
                scalar_sd=count(lambda op, a: op in ("vaddsd", "vsubsd", "vmulsd", "vdivsd", "vmaxsd", "vminsd")),
                fma=count(lambda op, a: op.startswith(("vfmadd", "vfmsub", "vfnmadd", "vfnmsub"))),
                vdivpd_ymm=count(lambda op, a: op == "vdivpd" and "%ymm" in a),
                calls=count(lambda op, a: op.startswith("call")))


@njit(error_model="numpy")
def time_ls_parts(P, phi, W, S, norm, kappa, big, ib, reps, which):
    """One lockstep part ``reps`` times inside compiled code (0: end state with the Dahl
    update, 1: forces, residual and norm, 2: Jacobian, 3: bordered solve, 4: the
    vectorisable half of the end state alone)."""
    q, v, z, G0, dq0 = W[0], W[1], W[2], W[3], W[4]
    dq, q1, v1, z1, dz1, G1, T1, F1, kt1 = W[5], W[6], W[7], W[8], W[9], W[10], W[11], W[12], W[13]
    res, lo, di, up, p, w, cp = W[14], W[15], W[16], W[17], W[18], W[19], W[20]
    dq[:, :] = dq0
    ls_dahl(P, q, v, z, dq, S, q1, v1, z1, dz1)
    ls_forces(P, phi, q1, v1, z1, dq, S, res, v, G0, G1, T1, F1, kt1, norm)
    ls_jacobian(P, phi, T1, z1, v1, dz1, kt1, S, lo, di, up, kappa)
    for _ in range(reps):
        if which == 0:
            ls_dahl(P, q, v, z, dq, S, q1, v1, z1, dz1)
        elif which == 1:
            ls_forces(P, phi, q1, v1, z1, dq, S, res, v, G0, G1, T1, F1, kt1, norm)
        elif which == 2:
            ls_jacobian(P, phi, T1, z1, v1, dz1, kt1, S, lo, di, up, kappa)
        elif which == 3:
            ls_solve(lo, di, up, kappa, res, p, w, cp, ib)
    return norm[0]


@njit(error_model="numpy")
def time_scalar_parts(plant_list, phi, snap, reps, which):
    """The engine's functions, part by part, one plant after another (0: step_residual
    and residual_norm, 1: step_jacobian, 2: solve_bordered, 3: the Dahl update alone)."""
    nb, f = phi.shape
    n = f
    total = 0.0
    for b in range(nb):
        plant = plant_list[b]
        ph = phi[b].copy()
        q = snap[b, 0:f].copy()
        v = snap[b, f:2 * f].copy()
        z = snap[b, 2 * f:3 * f].copy()
        G0 = snap[b, 3 * f:4 * f].copy()
        dq = snap[b, 4 * f:4 * f + n].copy()
        sc = snap[b, 4 * f + n:].copy()
        q1, v1, z1, dz1 = np.empty(f), np.empty(f), np.empty(f), np.empty(f)
        G1, T1, F1, kt1 = np.empty(f), np.empty(f), np.empty(f), np.empty(f)
        res, lo, di, up = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        p_n, w, work, e_0 = np.empty(n), np.empty(n), np.empty(n), np.zeros(n)
        trapezoid.step_residual(plant, ph, dq, res, q, v, z, G0, q1, v1, z1, dz1, G1, T1, F1, kt1, sc)
        kappa = trapezoid.step_jacobian(plant, ph, lo, di, up, T1, z1, v1, dz1, kt1, sc)
        h = sc[SW.h]
        for _ in range(reps):
            if which == 0:
                trapezoid.step_residual(plant, ph, dq, res, q, v, z, G0, q1, v1, z1, dz1, G1, T1, F1, kt1, sc)
                total += trapezoid.residual_norm(plant, res)
            elif which == 1:
                total += trapezoid.step_jacobian(plant, ph, lo, di, up, T1, z1, v1, dz1, kt1, sc)
            elif which == 2:
                linalg.solve_bordered(lo, di, up, kappa, res, p_n, e_0, w, work)
                total += p_n[0]
            elif which == 3:
                for j in range(f):
                    zz, dzz = dahl_step(z[j], dq[j], v[j], h, plant.mu_c, plant.sigma)
                    total += zz + dzz
    return total


def ulp_sensitivity(prep):
    """Largest |F_ext difference| (N) between a run and the same run with mu_c moved by
    one ulp: how far a one-ulp difference in one operation travels over the run."""
    from dataclasses import replace

    from tsmdob.kernels.layout import REC
    from tsmdob.sim.engine import run
    kp = prep.kernel_plant
    moved = replace(prep, kernel_plant=kp._replace(mu_c=float(np.nextafter(kp.mu_c, np.inf))))
    fa = run(prep, 0).rec[:, REC.force]
    fb = run(moved, 0).rec[:, REC.force]
    return float(np.nanmax(np.abs(fa - fb)))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plants", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    nb = args.plants
    T_a = 0.02 if args.quick else 0.05
    T_c = 0.05 if args.quick else 0.4
    reps = args.repeat
    print(f"lockstep bound: {nb} plants of the +-10 % box (seed 0), PI+DOB, stall coupling, fixed 1 us; "
          f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, numba {numba.__version__}, "
          f"SVML {numba.config.USING_SVML}")
    ps = plants(nb)

    # ---- (a) today's batch against single runs ------------------------------------
    simulate_batch(ps[:2], CTRL, REF, 2e-3, step_s=1e-6)
    simulate(ps[0], CTRL, REF, 2e-3, step_s=1e-6)
    ratios, per_single, per_batch = [], [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        for p in ps:
            simulate(p, CTRL, REF, T_a, step_s=1e-6)
        ts = (time.perf_counter() - t0) / nb
        t0 = time.perf_counter()
        b = simulate_batch(ps, CTRL, REF, T_a, step_s=1e-6)
        tb = (time.perf_counter() - t0) / nb
        assert np.all(b.status == 0)
        ratios.append(ts / tb)
        per_single.append(ts / T_a)
        per_batch.append(tb / T_a)
    print(f"\n(a) today: single run {spread(per_single)} s per simulated s; simulate_batch per plant "
          f"{spread(per_batch)} s per simulated s; batch speed-up per plant over single runs {spread(ratios)}")

    # ---- (c) first: the instrumented loop gives the iteration counts and the snapshots
    eng = instrumented_engine()
    preps = [prepare(p, CTRL, REF, T_c, step_s=1e-6) for p in ps]
    n_steps = preps[0].n_steps
    n_snaps = 64
    snap_every = n_steps // n_snaps
    runs = [run_instrumented(eng, pr, n_steps, snap_every, n_snaps) for pr in preps]
    # the copy is the engine: same end state as the library's own kernel
    ref_state = preps[0].initial_state()
    c = preps[0].kernel_controller
    trapezoid.run_segment_plant(preps[0].kernel_plant, preps[0].phi, c.M1[None], c.M2[None], c.C, c.D,
                                preps[0].inputs, ref_state, preps[0].settings, n_steps, preps[0].every,
                                preps[0].record_buffer(0), 0, preps[0].diag_buffer())
    same = np.array_equal(ref_state, runs[0][4])
    its = np.stack([r[1] for r in runs])  # plants x steps
    rev = np.stack([r[2] for r in runs])
    mean_it = its.mean()
    max_it = its.max(axis=0).mean()
    hist = {int(k): float(np.mean(its == k)) for k in np.unique(its)}
    lc = slice(int(0.3 / 1e-6), None) if not args.quick else slice(n_steps // 2, None)
    rev_any = np.mean(rev > 0, axis=1)
    lanes_rev = np.mean(rev > 0, axis=0)  # per step: the share of lanes with a reversal
    print(f"\n(c) divergence over {T_c:g} s x {nb} plants (instrumented copy of the engine loop; its end state equals "
          f"the library kernel's bit for bit: {same})")
    print(f"    Newton iterations per step: mean {mean_it:.3f} per plant, histogram "
          + ", ".join(f"{k}: {v * 100:.1f} %" for k, v in hist.items()))
    print(f"    lockstep of all {nb}: a step costs the lanes' largest count, mean {max_it:.3f} -> divergence factor "
          f"{max_it / mean_it:.3f}")
    for g in (4, 2):
        grp = its.reshape(nb // g, g, -1).max(axis=1).mean()
        print(f"    in groups of {g} lanes: mean largest count {grp:.3f} -> factor {grp / mean_it:.3f}")
    lim = its[:, lc]
    print(f"    limit-cycle part only: mean {lim.mean():.3f}, lockstep {lim.max(axis=0).mean():.3f} -> factor "
          f"{lim.max(axis=0).mean() / lim.mean():.3f}")
    print(f"    Dahl reversals inside a step: share of steps with one, per plant {np.round(rev_any, 3).tolist()}; "
          f"share of steps where some lane has one {np.mean(rev.max(axis=0) > 0):.3f} and all lanes do "
          f"{np.mean(rev.min(axis=0) > 0):.3f}; share of lanes reversing when any does "
          f"{(lanes_rev[lanes_rev > 0].mean() if np.any(lanes_rev > 0) else 0.0):.3f}")

    d_ulp = ulp_sensitivity(preps[0])
    print(f"    one ulp of mu_c in plant 0 moves F_ext by up to {d_ulp:.2e} N over the {T_c:g} s run: 'within 1e-12 of "
          "single runs' needs the same operations in the same order (no FMA contraction, the same exp()), i.e. "
          "bit for bit")

    # ---- (b) the hot part in lockstep ---------------------------------------------
    P, phi, W, S = lockstep_arrays(preps, np.stack([r[3][n_snaps // 2] for r in runs]))
    f = preps[0].f
    plant_list = numba.typed.List([pr.kernel_plant for pr in preps])
    snap_rows = np.stack([r[3][n_snaps // 2] for r in runs])
    phis = np.stack([pr.phi for pr in preps])
    out = np.zeros((nb, 3 * f))
    # correctness: one iteration each way, bit for bit
    norm, kappa, big, ib = np.zeros(nb), np.zeros(nb), np.zeros(nb), np.zeros(nb)
    scalar_iteration(plant_list, phis, snap_rows, 1, out)
    ls_iteration(P, phi, W, S, norm, kappa, big, ib, 1)
    bit = (np.array_equal(out[:, :f], W[5].T) and np.array_equal(out[:, f:2 * f], W[8].T)
           and np.array_equal(out[:, 2 * f:], W[10].T))
    # on every snapshot of every plant
    worst = 0.0
    for s in range(n_snaps):
        rows = np.stack([r[3][s] for r in runs])
        if not np.all(np.isfinite(rows)):
            continue
        P_, phi_, W_, S_ = lockstep_arrays(preps, rows)
        scalar_iteration(plant_list, phis, rows, 1, out)
        ls_iteration(P_, phi_, W_, S_, norm, kappa, big, ib, 1)
        d = np.max(np.abs(out[:, :f] - W_[5].T))
        worst = max(worst, d)
        bit = bit and np.array_equal(out[:, :f], W_[5].T) and np.array_equal(out[:, f:2 * f], W_[8].T)
    print(f"\n(b) one Newton iteration (residual with the Dahl update, norm, Jacobian, bordered Thomas solve, update), "
          f"f = {f}, {nb} lanes; lockstep equals the engine's functions bit for bit on {n_snaps} snapshots x {nb} "
          f"plants: {bit} (largest difference {worst:.1e} m)")
    n_it = 2000 if args.quick else 20000
    r_iter, t_scalar, t_lock = [], [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        scalar_iteration(plant_list, phis, snap_rows, n_it, out)
        a = (time.perf_counter() - t0) / (n_it * nb)
        t0 = time.perf_counter()
        ls_iteration(P, phi, W, S, norm, kappa, big, ib, n_it)
        bl = (time.perf_counter() - t0) / (n_it * nb)
        r_iter.append(a / bl)
        t_scalar.append(a * 1e9)
        t_lock.append(bl * 1e9)
    print(f"    per plant and iteration: engine's functions {spread(t_scalar)} ns, lockstep {spread(t_lock)} ns; "
          f"lockstep speed-up {spread(r_iter)}")
    # the parts alone, each timed inside compiled code
    names = ("step residual with the Dahl update + norm", "Jacobian", "bordered Thomas solve", "Dahl update alone")
    ls_which = (None, 2, 3, 0)
    parts = {k: ([], []) for k in names}
    time_ls_parts(P, phi, W, S, norm, kappa, big, ib, 1, 0)
    for w_ in range(4):
        time_scalar_parts(plant_list, phis, snap_rows, 1, w_)
    for _ in range(reps):
        for i, name in enumerate(names):
            t0 = time.perf_counter()
            time_scalar_parts(plant_list, phis, snap_rows, n_it, i)
            parts[name][0].append((time.perf_counter() - t0) / (n_it * nb) * 1e9)
            t0 = time.perf_counter()
            if ls_which[i] is None:  # the residual is the end state (with Dahl) plus the forces
                time_ls_parts(P, phi, W, S, norm, kappa, big, ib, n_it, 0)
                time_ls_parts(P, phi, W, S, norm, kappa, big, ib, n_it, 1)
            else:
                time_ls_parts(P, phi, W, S, norm, kappa, big, ib, n_it, ls_which[i])
            parts[name][1].append((time.perf_counter() - t0) / (n_it * nb) * 1e9)
    exp_only(np.ones(f), 1)
    t_exp = []
    xs = np.abs(np.random.default_rng(2).standard_normal(f))
    for _ in range(reps):
        t0 = time.perf_counter()
        exp_only(xs, n_it * nb)
        t_exp.append((time.perf_counter() - t0) / (n_it * nb) * 1e9)
    print(f"    {f} libm exp() calls alone: {spread(t_exp)} ns")
    best_lanes = {nb: float(np.median(r_iter))}
    # more lanes: the 8 plants' arrays repeated along the plant axis
    for lanes in (4, 16, 32, 64):
        idx = np.arange(lanes) % nb
        P2, phi2, W2, S2 = (np.ascontiguousarray(x[..., idx]) for x in (P, phi, W, S))
        z2 = [np.zeros(lanes) for _ in range(4)]
        ls_iteration(P2, phi2, W2, S2, *z2, 1)
        tl = []
        for _ in range(reps):
            t0 = time.perf_counter()
            ls_iteration(P2, phi2, W2, S2, *z2, n_it)
            tl.append((time.perf_counter() - t0) / (n_it * lanes) * 1e9)
        best_lanes[lanes] = np.median(t_scalar) / np.median(tl)
        print(f"    whole iteration with {lanes:2d} lanes: lockstep {spread(tl)} ns per plant; speed-up "
              f"{np.median(t_scalar) / np.median(tl):.2f} over the engine's {np.median(t_scalar):.0f} ns")
    for name, (sc_, ls_) in parts.items():
        r = np.array(sc_) / np.array(ls_)
        print(f"    {name:42s}: engine's {spread(sc_)} ns, lockstep {spread(ls_)} ns per plant; speed-up {spread(r)}")

    # ---- SIMD evidence ----------------------------------------------------------------
    print("\n    machine code (numba inspect_asm): packed double arithmetic on ymm (4 lanes) / xmm (2) / scalar sd; "
          "FMA; calls")
    for name, fn in (("ls_solve", ls_solve), ("ls_forces", ls_forces), ("ls_jacobian", ls_jacobian),
                     ("ls_dahl", ls_dahl), ("ls_apply", ls_apply)):
        print(f"      {name:12s} {packed_avx2(fn)}")
    for name, fn in (("step_residual", trapezoid.step_residual), ("solve_bordered", linalg.solve_bordered)):
        fresh = njit(error_model="numpy")(fn.py_func)  # a fresh compile: numba does not inspect cached code
        if name == "step_residual":
            fresh(preps[0].kernel_plant, preps[0].phi, *[np.zeros(f) for _ in range(14)], np.zeros(N_SW))
        else:
            fresh(*[np.ones(f) for _ in range(3)], 0.0, np.ones(f), np.zeros(f), np.zeros(f), np.zeros(f), np.zeros(f))
        print(f"      engine {name:14s} {packed_avx2(fresh)}")

    # ---- the estimate -------------------------------------------------------------------
    lock_speed = max(best_lanes.values())
    div = max_it / mean_it
    batch_eff = np.median(ratios)
    best = lock_speed / div
    print(f"\nestimate: the best lockstep iteration ({max(best_lanes, key=best_lanes.get)} lanes) is "
          f"{lock_speed:.2f}x the engine's per plant on one core; with the divergence factor {div:.2f} and the rest "
          f"of the step assumed to vectorise as well (it does not: it is scalar bookkeeping), a lockstep step is at "
          f"most {best:.2f}x faster per plant. Lockstep keeps today's parallelism across cores (groups of lanes per "
          f"thread; today's batch gives {batch_eff:.2f}x over single runs here), so the bound over today's batch per "
          f"plant is {best:.2f}x (target 5x)")

if __name__ == "__main__":
    main()
