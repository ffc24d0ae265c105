"""The voltage-driven joint chain's right-hand side (issue 27) compiled: the same equations
as :meth:`tsmdob.plant.joints.JointChainModel.rhs_factory` for ``joint_dynamic`` (the
lumped Dahl tendon per tendon, the joints, each motor's electrics and shaft), written as
loops over plain arrays for ``solve_ivp``'s many calls (about 60 us a call in numpy,
about 2 us here). ``tests/plant/test_joint_plant.py`` checks it against the numpy reference.

State y = [q (n_j), q' (n_j), z (n_t), i (n_m), theta (n_m), omega (n_m)]; ``tendon`` holds
per tendon the rows k, T_0, phi, mu_c, sigma, tension_only (0/1); ``joint`` per joint
J, B, K_env, D_env; ``motor`` per motor L, R, k_emf, k_torque, J_m, B_m.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["joint_dynamic_rhs"]


@njit(cache=True, error_model="numpy")
def joint_dynamic_rhs(y, u, R_m, R_q, tendon, joint, motor):  # pragma: no cover - compiled
    """dy/dt of the voltage-driven chain at state ``y`` under motor voltages ``u`` (module docstring)."""
    n_t, n_j = R_q.shape
    n_m = R_m.shape[1]
    dy = np.empty_like(y)
    oz, oi = 2 * n_j, 2 * n_j + n_t
    ot, oo = oi + n_m, oi + 2 * n_m
    tau = np.zeros(n_j)
    torque = np.zeros(n_m)
    for j in range(n_t):
        up, upd, ud, udd = 0.0, 0.0, 0.0, 0.0
        for m in range(n_m):
            up += R_m[j, m] * y[ot + m]
            upd += R_m[j, m] * y[oo + m]
        for k in range(n_j):
            ud += R_q[j, k] * y[k]
            udd += R_q[j, k] * y[n_j + k]
        k_e, T0, phi, mu, sigma = tendon[0, j], tendon[1, j], tendon[2, j], tendon[3, j], tendon[4, j]
        z = y[oz + j]
        E = math.exp(-phi * z)
        base = T0 + k_e * (up - ud)
        Tp = 2.0 * base / (1.0 + E)
        w = (E * upd + udd) / (1.0 + E)
        beta = Tp * phi * E / (2.0 * k_e * (1.0 + E))
        sgn = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
        a = sigma * (1.0 - z * sgn / mu) if mu > 0.0 else 0.0
        zdot = a * w / (1.0 + beta * a)
        if tendon[5, j] != 0.0 and base <= 0.0:
            Tp = 0.0
            zdot = 0.0
        Td = E * Tp
        dy[oz + j] = zdot
        for k in range(n_j):
            tau[k] += R_q[j, k] * Td
        for m in range(n_m):
            torque[m] += R_m[j, m] * Tp
    for k in range(n_j):
        q, qd = y[k], y[n_j + k]
        dy[k] = qd
        dy[n_j + k] = (tau[k] - joint[1, k] * qd - joint[2, k] * q - joint[3, k] * qd) / joint[0, k]
    for m in range(n_m):
        i, om = y[oi + m], y[oo + m]
        dy[oi + m] = (u[m] - motor[1, m] * i - motor[2, m] * om) / motor[0, m]
        dy[ot + m] = om
        dy[oo + m] = (motor[3, m] * i - motor[5, m] * om - torque[m]) / motor[4, m]
    return dy
