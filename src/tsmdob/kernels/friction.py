"""Friction laws of one segment, as the engine and the explicit peer use them.

Dahl (the paper's law): z' = sigma (v - z |v| / mu_c), friction force F = z N with the
segment's normal force N. It is rate-independent, dz/dq = sigma (1 - z sgn(dq)/mu_c),
so over a step whose displacement dq keeps one sign it has the exact solution
    z+ = s mu_c + (z - s mu_c) exp(-sigma |dq| / mu_c),   s = sgn(dq),
stable for any sigma |v| / mu_c.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def dahl_rate(z, v, mu_c, sigma):
    """dz/dt of the Dahl state at velocity v."""
    if mu_c <= 0.0:
        return 0.0
    return sigma * (v - z * abs(v) / mu_c)


@njit(cache=True, inline="always", error_model="numpy")
def dahl_update(z, dq, mu_c, sigma):
    """Exact Dahl state after a displacement dq of one sign.

    Returns (z+, dz+/d dq, dz+/dz)."""
    if mu_c <= 0.0:
        return 0.0, 0.0, 0.0
    if dq > 0.0:
        e = math.exp(-sigma * dq / mu_c)
        return mu_c + (z - mu_c) * e, sigma * (1.0 - z / mu_c) * e, e
    if dq < 0.0:
        e = math.exp(sigma * dq / mu_c)
        return -mu_c + (z + mu_c) * e, sigma * (1.0 + z / mu_c) * e, e
    return z, sigma, 1.0  # the mean of the two one-sided slopes


@njit(cache=True, inline="always", error_model="numpy")
def dahl_step(z, dq, v0, h, mu_c, sigma):
    """Dahl state over one trapezoidal step: the velocity goes linearly from v0 to
    v1 = 2 dq/h - v0. If it changes sign inside the step, the motion is split at the
    reversal (d1 = v0^2 h / (2 (v0 - v1)) one way, dq - d1 the other) and each part
    is advanced exactly; this keeps z+ a smooth (C1) function of dq.

    Returns (z+, dz+/d dq)."""
    v1 = 2.0 * dq / h - v0
    if v0 * v1 < 0.0:
        d1 = v0 * v0 * h / (2.0 * (v0 - v1))
        g = v0 * v0 / ((v0 - v1) * (v0 - v1))  # d d1 / d dq
        zm, s1, _ = dahl_update(z, d1, mu_c, sigma)
        zp, s2, e2 = dahl_update(zm, dq - d1, mu_c, sigma)
        return zp, e2 * s1 * g + s2 * (1.0 - g)
    zp, s, _ = dahl_update(z, dq, mu_c, sigma)
    return zp, s
