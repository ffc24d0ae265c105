"""The segment chain of eqs. (21)-(24): forces, the step state, the distal force, and
the chain's part of the Newton Jacobian. Written once, used by the implicit engine and
the explicit peer (the numpy reference in :mod:`tsmdob.plant` is tested against it
point by point).

Positions are displacements from the rest state (x_i = (i-1) l/f + q_i, the tendon
pretensioned to T_0 there), the distal end at q_{f+1} (0 at the paper's fixed anchor,
:mod:`tsmdob.kernels.distal`): the springs carry T_i = S(T_0 + k (q_{i+1} - q_i)),
T_f = T_out with the spring law S
(:mod:`tsmdob.kernels.spring`), normal force N_i = phi_i (T_{i-1} + T_i)/2 with
T_0 := T_in, friction F_i = c_i N_i with the friction law's coefficient c_i
(:mod:`tsmdob.kernels.friction`), and the net force
G_i = b (v_{i+1} - 2 v_i + v_{i-1}) + T_i - T_{i-1} - F_i (first segment: b (v_2 - v_1),
last: v_{f+1} the distal end's).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .friction import friction_coefficient, friction_step
from .spring import spring_tension

#: One chain's arrays in an implicit step (f entries each): its state at the step start
#: (q, v, z), the forces there (G0 net, T0 tensions, F0 frictions, kt0 tangent
#: stiffnesses) and at the end (G1, T1, F1, kt1, from the last residual), the end state
#: (q1, v1, z1, with dz1 = dz1/d dq), and the velocities of the step before (v_prev), with
#: v_back the ones that make the Newton start's 0.5 h (3 v - v_back) extrapolate linearly
#: over a step of another size.
ChainWork = namedtuple("ChainWork", ("q", "v", "z", "G0", "G1", "T0", "T1", "F0", "F1", "kt0", "kt1", "q1", "v1",
                                     "z1", "dz1", "v_prev", "v_back"))


@njit(cache=True, error_model="numpy")
def new_chain_work(q, v, z):
    """A :class:`ChainWork` starting from copies of q, v, z (v_prev, v_back zeroed)."""
    f = q.shape[0]
    return ChainWork(q.copy(), v.copy(), z.copy(), np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f),
                     np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f), np.empty(f),
                     np.zeros(f), np.zeros(f))


@njit(cache=True, inline="always", error_model="numpy")
def chain_accept(q, v, z, q1, v1, z1, v_prev):
    """The end state of a solved step (q1, v1, z1) becomes the start state (v_prev keeps
    the old v). (Arrays, not a :class:`ChainWork`: see the architecture doc's kernel rules.)"""
    for j in range(q.shape[0]):
        v_prev[j] = v[j]
        z[j] = z1[j]
        v[j] = v1[j]
        q[j] = q1[j]


@njit(cache=True, inline="always", error_model="numpy")
def chain_reuse_end_forces(G0, T0, F0, kt0, G1, T1, F1, kt1):
    """The forces at the end of the last step as this step's start forces (the last
    residual was evaluated at exactly the accepted state)."""
    for j in range(G0.shape[0]):
        G0[j] = G1[j]
        T0[j] = T1[j]
        F0[j] = F1[j]
        kt0[j] = kt1[j]


@njit(cache=True, inline="always", error_model="numpy")
def chain_predict(v, v_prev, v_back, x, off, h, h_prev, first, reverse):
    """The Newton start for the chain's step displacements x[off + j] (x[off + f - 1 - j]
    with ``reverse``): h v_j on the first step, else the Adams-Bashforth extrapolation
    0.5 h (3 v_j - v_back_j), v_back taken so that it is linear across a change of step size."""
    f = v.shape[0]
    if h == h_prev:
        for j in range(f):
            v_back[j] = v_prev[j]
    else:
        ratio = h / h_prev
        for j in range(f):
            v_back[j] = v[j] - (v[j] - v_prev[j]) * ratio
    for j in range(f):
        g = off + (f - 1 - j if reverse else j)
        x[g] = 0.5 * h * (3.0 * v[j] - v_back[j]) if not first else h * v[j]


@njit(cache=True, inline="always", error_model="numpy")
def segment_forces_inline(plant, q, v, z, T_in, phi, G, T, F, kt, qd, vd):
    """Net force G_i on each segment, tensions T_i (T_f = T_out), friction F_i = c_i N_i
    and the springs' tangent stiffness kt_i = dT_i/d(stretch), with the distal end at
    displacement qd and velocity vd (0, 0 at a fixed anchor; :mod:`tsmdob.kernels.distal`)
    (inlined where it is called; :func:`segment_forces` is the same, called)."""
    f = q.shape[0]
    k, b, T0 = plant.k, plant.b, plant.T0
    for i in range(f - 1):
        Ti, s = spring_tension(plant, T0 + k * (q[i + 1] - q[i]))
        T[i] = Ti
        kt[i] = s * k
    Ti, s = spring_tension(plant, T0 + k * (qd - q[f - 1]))
    T[f - 1] = Ti
    kt[f - 1] = s * k
    for i in range(f):
        left = T_in if i == 0 else T[i - 1]
        N = 0.5 * phi[i] * (left + T[i])
        F[i] = friction_coefficient(plant, z[i], v[i]) * N
        vl = v[0] if i == 0 else v[i - 1]  # first segment: b (v_2 - v_1)
        vr = v[i + 1] if i < f - 1 else vd
        G[i] = b * (vr - 2.0 * v[i] + vl) + T[i] - left - F[i]


@njit(cache=True, error_model="numpy")
def segment_forces(plant, q, v, z, T_in, phi, G, T, F, kt, qd, vd):
    """Net force G_i on each segment, tensions T_i (T_f = T_out), friction F_i = c_i N_i
    and tangent stiffness kt_i, the distal end at (qd, vd)."""
    segment_forces_inline(plant, q, v, z, T_in, phi, G, T, F, kt, qd, vd)


@njit(cache=True, inline="always", error_model="numpy")
def segment_step_state(plant, q, v, z, dq, off, h, inv_h, q1, v1, z1, dz1):
    """End-of-step positions, velocities (trapezoidal: v1 = 2 dq/h - v) and friction
    states, with dz1 = d c(n+1) / d dq the derivative of the end-of-step friction
    coefficient, for step displacements dq[off:]."""
    for j in range(q.shape[0]):
        q1[j] = q[j] + dq[off + j]
        v1[j] = 2.0 * dq[off + j] * inv_h - v[j]
        zz, dzz = friction_step(plant, z[j], dq[off + j], v[j], h)
        z1[j] = zz
        dz1[j] = dzz


@njit(cache=True, inline="always", error_model="numpy")
def segment_jacobian(plant, h, phi, T_in1, T1, z1, v1, dz1, kt, dTin_q1, off, lo, di, up):
    """The chain's rows of J = 2m/h^2 I - (1/2) dG(n+1)/d dq: diagonal and off-diagonals
    of rows off..off+f-1. ``kt``: the springs' tangent stiffness at n+1; ``dTin_q1``:
    dT_in(n+1)/d dq_1 from the drive."""
    f = T1.shape[0]
    m = plant.m
    bb = 2.0 * plant.b / h
    for j in range(f):
        left = T_in1 if j == 0 else T1[j - 1]
        N1 = 0.5 * phi[j] * (left + T1[j])
        c1 = friction_coefficient(plant, z1[j], v1[j])
        if j == 0:
            dleft = dTin_q1
            dG_dd = -bb - kt[0] - dleft - dz1[0] * N1 - c1 * 0.5 * phi[0] * (dleft - kt[0])
        else:
            dG_dd = -2.0 * bb - kt[j] - kt[j - 1] - dz1[j] * N1 - c1 * 0.5 * phi[j] * (kt[j - 1] - kt[j])
        di[off + j] = 2.0 * m / (h * h) - 0.5 * dG_dd
        if j < f - 1:
            up[off + j] = -0.5 * (bb + kt[j] - c1 * 0.5 * phi[j] * kt[j])
        if j > 0:
            lo[off + j] = -0.5 * (bb + kt[j - 1] + c1 * 0.5 * phi[j] * kt[j - 1])
