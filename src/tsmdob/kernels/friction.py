"""Friction laws of one segment, as the engine and the explicit peer use them.

A law is three hooks, dispatched on the plant's kernel type like the drive's
(:mod:`tsmdob.kernels.variants`):

* ``friction_coefficient(plant, z, v) -> c``: the friction coefficient in use at state
  z and velocity v; the friction force is F = c N with the segment's normal force N
  (the capstan's proportionality);
* ``friction_step(plant, z, dq, v0, h) -> (z+, dc+/d dq)``: the state after one
  trapezoidal step of displacement dq from velocity v0 (v1 = 2 dq/h - v0), and the
  derivative of the end-of-step coefficient c(z+, v1) with respect to dq;
* ``friction_rate(plant, z, v) -> dz/dt`` for the explicit peer.

:data:`DAHL`, :data:`LUGRE` and :data:`COULOMB` hold the implementations, and
:data:`FRICTION_LAWS` the hooks by the law's name (:func:`register_friction_hooks` adds
one); :func:`~tsmdob.kernels.registry.register_variant` pairs a law with a drive.

Dahl (the paper's law): z' = sigma (v - z |v| / mu_c), friction force F = z N with the
segment's normal force N. It is rate-independent, dz/dq = sigma (1 - z sgn(dq)/mu_c),
so over a step whose displacement dq keeps one sign it has the exact solution
    z+ = s mu_c + (z - s mu_c) exp(-sigma |dq| / mu_c),   s = sgn(dq),
stable for any sigma |v| / mu_c. Its coefficient is its state, c = z.

LuGre (Canudas de Wit et al. 1995) with a Stribeck curve, normalised by N like Dahl's
(zeta = sigma_0 times the bristle deflection, a friction coefficient):
    g(v)    = mu_c + (mu_s - mu_c) exp(-(v / v_s)^2)
    zeta'   = sigma_0 (v - zeta |v| / g(v))
    c       = zeta + sigma_1 (v - zeta |v| / g(v)) + sigma_2 v
so steady sliding at v gives c = sgn(v) g(v) + sigma_2 v. The law is rate-dependent
(g depends on v), so the exact Dahl step no longer applies; the engine uses the same
exponential step with g frozen at the step's mean velocity dq/h (on each side of a
reversal inside the step: the velocity is linear, so the means are v0/2 and v1/2).
That step keeps |zeta| <= g for any step and is second order in h; the sigma_1 and
sigma_2 terms enter implicitly through v1.

Regularised Coulomb plus viscous friction (no state; z stays as it is):
    c = mu_c tanh(v / v_reg) + sigma_2 v.
It enters implicitly through v1; the trapezoidal rule keeps it bounded but rings at a
step above about 2 m v_reg / (mu_c N) (a steep damper), so resolve v_reg or use Dahl.
"""

from __future__ import annotations

import math

from numba import njit

from .variants import variant_hook

_STEP, _RATE, _COEF = {}, {}, {}
#: the friction state over one step: (plant, z, dq, v0, h) -> (z+, dc+/d dq)
friction_step = variant_hook("friction_step", "plant, z, dq, v0, h", _STEP)
#: dz/dt: (plant, z, v)
friction_rate = variant_hook("friction_rate", "plant, z, v", _RATE)
#: the coefficient c of F = c N: (plant, z, v)
friction_coefficient = variant_hook("friction_coefficient", "plant, z, v", _COEF)
#: the friction hooks, by name
FRICTION_HOOKS = {"friction_step": _STEP, "friction_rate": _RATE, "friction_coefficient": _COEF}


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

    Returns (z+, dz+/d dq, dz+/dz) (at dq = 0 the slope is sigma, the mean of the two
    one-sided slopes): :func:`bounded_update` with the bound mu_c."""
    zp, dz, e, _ = bounded_update(z, dq, mu_c, sigma)
    return zp, dz, e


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


@njit(cache=True, inline="always", error_model="numpy")
def _state_coefficient(plant, z, v):
    return z


#: Dahl's law (parameters ``mu_c``, ``sigma`` of the plant tuple), by hook name
DAHL = {"friction_step": _dahl_step_hook, "friction_rate": _dahl_rate_hook,
        "friction_coefficient": _state_coefficient}


# ---- LuGre ------------------------------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def stribeck(v, mu_c, mu_s, v_s):
    """g(v) = mu_c + (mu_s - mu_c) exp(-(v/v_s)^2) and dg/dv."""
    x = v / v_s
    e = math.exp(-x * x)
    return mu_c + (mu_s - mu_c) * e, -2.0 * (mu_s - mu_c) * e * x / v_s


@njit(cache=True, inline="always", error_model="numpy")
def bounded_update(z, dq, g, sigma):
    """The Dahl-form step z+ = s g + (z - s g) exp(-sigma |dq| / g) with the bound g
    frozen. Returns (z+, dz+/d dq, dz+/dz, dz+/dg)."""
    zp, dz, e, dg = 0.0, 0.0, 0.0, 0.0
    if g > 0.0:
        if dq == 0.0:
            zp, dz, e = z, sigma, 1.0
        else:
            s = 1.0 if dq > 0.0 else -1.0
            a = sigma * abs(dq) / g
            e = math.exp(-a)
            zp = s * g + (z - s * g) * e
            dz = sigma * (1.0 - s * z / g) * e
            dg = s * (1.0 - e) + (z - s * g) * e * a / g
    return zp, dz, e, dg


@njit(cache=True, inline="always", error_model="numpy")
def lugre_coefficient(z, v, mu_c, mu_s, v_s, sigma_1, sigma_2):
    """c = zeta + sigma_1 (v - zeta |v| / g(v)) + sigma_2 v, with (dc/dzeta, dc/dv)."""
    g, dg = stribeck(v, mu_c, mu_s, v_s)
    # written without branches (an inlined branch here trips numba's SSA checks); without
    # friction (g = 0) the state stays 0, and the floor on g keeps 0/0 out
    on = (g > 0.0) * 1.0
    g = max(g, 1e-12)
    av = abs(v)
    sv = (v > 0.0) * 1.0 - (v < 0.0) * 1.0
    c = sigma_2 * v + on * (z + sigma_1 * (v - z * av / g))
    c_z = on * (1.0 - sigma_1 * av / g)
    c_v = sigma_2 + on * sigma_1 * (1.0 - z * sv / g + z * av * dg / (g * g))
    return c, c_z, c_v


@njit(cache=True, inline="always", error_model="numpy")
def lugre_step(z, dq, v0, h, mu_c, mu_s, v_s, sigma, sigma_1, sigma_2):
    """The LuGre state over one trapezoidal step (g frozen at the mean velocity of each
    one-signed part) and the derivative of the end-of-step coefficient.

    Returns (zeta+, dc+/d dq)."""
    v1 = 2.0 * dq / h - v0
    if v0 * v1 < 0.0:
        d1 = v0 * v0 * h / (2.0 * (v0 - v1))
        gd = v0 * v0 / ((v0 - v1) * (v0 - v1))  # d d1 / d dq
        ga, _ = stribeck(0.5 * v0, mu_c, mu_s, v_s)
        zm, s1, _, _ = bounded_update(z, d1, ga, sigma)
        gb, dgb = stribeck(0.5 * v1, mu_c, mu_s, v_s)  # d(v1/2)/d dq = 1/h
        zp, s2, e2, zg = bounded_update(zm, dq - d1, gb, sigma)
        dz = e2 * s1 * gd + s2 * (1.0 - gd) + zg * dgb / h
    else:
        g, dg = stribeck(dq / h, mu_c, mu_s, v_s)
        zp, s, _, zg = bounded_update(z, dq, g, sigma)
        dz = s + zg * dg / h
    _, c_z, c_v = lugre_coefficient(zp, v1, mu_c, mu_s, v_s, sigma_1, sigma_2)
    return zp, c_z * dz + c_v * 2.0 / h


@njit(cache=True, inline="always", error_model="numpy")
def _lugre_step_hook(plant, z, dq, v0, h):
    return lugre_step(z, dq, v0, h, plant.mu_c, plant.mu_s, plant.v_s, plant.sigma, plant.sigma_1, plant.sigma_2)


@njit(cache=True, inline="always", error_model="numpy")
def _lugre_coefficient_hook(plant, z, v):
    return lugre_coefficient(z, v, plant.mu_c, plant.mu_s, plant.v_s, plant.sigma_1, plant.sigma_2)[0]


@njit(cache=True, error_model="numpy")
def _lugre_rate_hook(plant, z, v):
    g, _ = stribeck(v, plant.mu_c, plant.mu_s, plant.v_s)
    rate = 0.0
    if g > 0.0:
        rate = plant.sigma * (v - z * abs(v) / g)
    return rate


#: LuGre with a Stribeck curve (``mu_c``, ``mu_s``, ``v_s``, ``sigma`` = sigma_0,
#: ``sigma_1``, ``sigma_2``), by hook name
LUGRE = {"friction_step": _lugre_step_hook, "friction_rate": _lugre_rate_hook,
         "friction_coefficient": _lugre_coefficient_hook}


# ---- regularised Coulomb ---------------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def coulomb_coefficient(v, mu_c, v_reg, sigma_2):
    """c = mu_c tanh(v / v_reg) + sigma_2 v and dc/dv."""
    t = math.tanh(v / v_reg)
    return mu_c * t + sigma_2 * v, mu_c * (1.0 - t * t) / v_reg + sigma_2


@njit(cache=True, inline="always", error_model="numpy")
def _coulomb_step_hook(plant, z, dq, v0, h):
    v1 = 2.0 * dq / h - v0
    _, dc = coulomb_coefficient(v1, plant.mu_c, plant.v_reg, plant.sigma_2)
    return z, dc * 2.0 / h


@njit(cache=True, inline="always", error_model="numpy")
def _coulomb_coefficient_hook(plant, z, v):
    return coulomb_coefficient(v, plant.mu_c, plant.v_reg, plant.sigma_2)[0]


@njit(cache=True, error_model="numpy")
def _no_rate(plant, z, v):
    return 0.0


#: regularised Coulomb plus viscous friction (``mu_c``, ``v_reg``, ``sigma_2``), by hook name
COULOMB = {"friction_step": _coulomb_step_hook, "friction_rate": _no_rate,
           "friction_coefficient": _coulomb_coefficient_hook}

#: the laws' hooks by name (``[friction] model``; the laws themselves, with their fields and
#: numpy reference, are :data:`tsmdob.params.friction_laws.FRICTION_MODELS`)
FRICTION_LAWS = {"dahl": DAHL, "lugre": LUGRE, "coulomb": COULOMB}


def register_friction_hooks(name: str, hooks: dict) -> dict:
    """Add the kernel hooks ``hooks`` (exactly the names of :data:`FRICTION_HOOKS`, njit
    functions with ``inline="always"`` and ``error_model="numpy"``) of the friction law
    ``name`` to :data:`FRICTION_LAWS`; the registry makes its kernel types when first asked
    (:func:`tsmdob.kernels.kernel_type`). A name taken by other hooks raises."""
    hooks = dict(hooks)
    missing, unknown = sorted(set(FRICTION_HOOKS) - set(hooks)), sorted(set(hooks) - set(FRICTION_HOOKS))
    if missing or unknown:
        raise ValueError(f"the friction law {name!r} needs exactly the hooks {sorted(FRICTION_HOOKS)}; missing "
                         f"{missing}, unknown {unknown}")
    if name in FRICTION_LAWS and FRICTION_LAWS[name] != hooks:
        raise ValueError(f"friction law {name!r} already has hooks (known laws: {', '.join(FRICTION_LAWS)})")
    FRICTION_LAWS[name] = hooks
    return hooks
