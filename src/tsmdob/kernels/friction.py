"""Friction laws of one segment, as the engine and the explicit peer use them.

A law is two hooks, dispatched on the plant's kernel type like the drive's
(:mod:`tsmdob.kernels.variants`):

* ``friction_step(plant, z, dq, v0, h) -> (z+, dz+/d dq)``: the friction state after
  one trapezoidal step of displacement dq from velocity v0 (v1 = 2 dq/h - v0);
* ``friction_rate(plant, z, v) -> dz/dt`` for the explicit peer.

The friction force is F = z N with the segment's normal force N (the capstan's
proportionality), so a law is fully described by its state z. :data:`DAHL` holds the
Dahl implementations; :func:`~tsmdob.kernels.registry.register_variant` pairs a law
with a drive.

Dahl (the paper's law): z' = sigma (v - z |v| / mu_c), friction force F = z N with the
segment's normal force N. It is rate-independent, dz/dq = sigma (1 - z sgn(dq)/mu_c),
so over a step whose displacement dq keeps one sign it has the exact solution
    z+ = s mu_c + (z - s mu_c) exp(-sigma |dq| / mu_c),   s = sgn(dq),
stable for any sigma |v| / mu_c.
"""

from __future__ import annotations

import math

from numba import njit

from .variants import variant_hook

_STEP, _RATE = {}, {}
#: the friction state over one step: (plant, z, dq, v0, h) -> (z+, dz+/d dq)
friction_step = variant_hook("friction_step", "plant, z, dq, v0, h", _STEP)
#: dz/dt: (plant, z, v)
friction_rate = variant_hook("friction_rate", "plant, z, v", _RATE)
#: the friction hooks, by name
FRICTION_HOOKS = {"friction_step": _STEP, "friction_rate": _RATE}


@njit(cache=True, error_model="numpy")
def dahl_rate(z, v, mu_c, sigma):
    """dz/dt of the Dahl state at velocity v (zero without friction)."""
    rate = 0.0
    if mu_c > 0.0:
        rate = sigma * (v - z * abs(v) / mu_c)
    return rate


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


@njit(cache=True, inline="always", error_model="numpy")
def _dahl_step_hook(plant, z, dq, v0, h):
    return dahl_step(z, dq, v0, h, plant.mu_c, plant.sigma)


@njit(cache=True, error_model="numpy")  # scalars only, used by the explicit peer: no need to inline
def _dahl_rate_hook(plant, z, v):
    return dahl_rate(z, v, plant.mu_c, plant.sigma)


#: Dahl's law (parameters ``mu_c``, ``sigma`` of the plant tuple), by hook name
DAHL = {"friction_step": _dahl_step_hook, "friction_rate": _dahl_rate_hook}
