"""The segment chain of eqs. (21)-(24): forces, the step state, and the chain's part
of the Newton Jacobian. Written once, used by the implicit engine and the explicit
peer (the numpy reference in :mod:`tsmdob.plant` is tested against it point by point).

Positions are displacements from rest (x_i = (i-1) l/f + q_i), the distal anchor is
fixed (q_{f+1} = 0): T_i = k (q_{i+1} - q_i), T_f = T_out = -k q_f, normal force
N_i = phi_i (T_{i-1} + T_i)/2 with T_0 := T_in, friction F_i = z_i N_i, and the net
force G_i = b (v_{i+1} - 2 v_i + v_{i-1}) + T_i - T_{i-1} - F_i (first segment:
b (v_2 - v_1), last: v_{f+1} = 0).
"""

from __future__ import annotations

from numba import njit

from .friction import friction_step


@njit(cache=True, inline="always", error_model="numpy")
def segment_forces_inline(q, v, z, T_in, phi, k, b, G, T, F):
    """Net force G_i on each segment, tensions T_i (T_f = T_out) and friction F_i = z_i N_i
    (inlined where it is called; :func:`segment_forces` is the same, called)."""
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


@njit(cache=True, error_model="numpy")
def segment_forces(q, v, z, T_in, phi, k, b, G, T, F):
    """Net force G_i on each segment, tensions T_i (T_f = T_out) and friction F_i = z_i N_i."""
    segment_forces_inline(q, v, z, T_in, phi, k, b, G, T, F)


@njit(cache=True, inline="always", error_model="numpy")
def segment_step_state(plant, q, v, z, dq, off, h, inv_h, q1, v1, z1, dz1):
    """End-of-step positions, velocities (trapezoidal: v1 = 2 dq/h - v) and friction
    states (with dz1/d dq) for step displacements dq[off:]."""
    for j in range(q.shape[0]):
        q1[j] = q[j] + dq[off + j]
        v1[j] = 2.0 * dq[off + j] * inv_h - v[j]
        zz, dzz = friction_step(plant, z[j], dq[off + j], v[j], h)
        z1[j] = zz
        dz1[j] = dzz


@njit(cache=True, inline="always", error_model="numpy")
def segment_jacobian(m, b, k, h, phi, T_in1, T1, z1, dz1, dTin_q1, off, lo, di, up):
    """The chain's rows of J = 2m/h^2 I - (1/2) dG(n+1)/d dq: diagonal and off-diagonals
    of rows off..off+f-1. ``dTin_q1`` is dT_in(n+1)/d dq_1 from the drive."""
    f = T1.shape[0]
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
