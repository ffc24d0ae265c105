"""The damped Newton iteration every implicit step solves its unknowns with, once.

A plant family gives three hooks (resolved per family at compile time,
:mod:`tsmdob.kernels.variants`) and a :class:`NewtonWork` of arrays:

* ``newton_residual(system, ws, phi) -> norm``: the step's residual at ``nw.x`` into
  ``nw.res`` (each row in N, so ``norm`` is the largest force imbalance, N); it may
  keep what the Jacobian needs in its workspace;
* ``newton_solve(system, ws, phi)``: the Newton direction ``nw.p`` from
  J p = ``nw.res`` (the residual negated), J at the last residual's state;
* ``newton_scale(system, ws, j) -> N per unit``: what one unit of unknown j moves a
  force by, for the update test.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .variants import variant_hook

__all__ = ["NewtonWork", "new_newton_work", "damped_newton", "NEWTON_HOOKS"]

#: The Newton iteration's arrays, n unknowns each: the unknowns x, the last accepted iterate
#: x_old, the direction p, the residual res, and the tridiagonal (lo, di, up) with three
#: work vectors (e, w, work) for the bordered or Sherman-Morrison solves.
NewtonWork = namedtuple("NewtonWork", ("x", "x_old", "p", "res", "lo", "di", "up", "e", "w", "work"))

_RESIDUAL, _SOLVE, _SCALE = {}, {}, {}
#: the residual at nw.x and its norm (N): (system, ws, phi) -> norm
newton_residual = variant_hook("newton_residual", "system, ws, phi", _RESIDUAL)
#: the Newton direction into nw.p from nw.res: (system, ws, phi)
newton_solve = variant_hook("newton_solve", "system, ws, phi", _SOLVE)
#: the force per unit of unknown j (N/m, or N/rad): (system, ws, j) -> float
newton_scale = variant_hook("newton_scale", "system, ws, j", _SCALE)
#: every hook a plant family that uses :func:`damped_newton` implements, by name
NEWTON_HOOKS = {"newton_residual": _RESIDUAL, "newton_solve": _SOLVE, "newton_scale": _SCALE}


@njit(cache=True, error_model="numpy")
def new_newton_work(n):
    """A :class:`NewtonWork` for n unknowns (x_old, lo, di, up, e zeroed)."""
    return NewtonWork(np.empty(n), np.zeros(n), np.empty(n), np.empty(n), np.zeros(n), np.zeros(n), np.zeros(n),
                      np.zeros(n), np.empty(n), np.empty(n))


@njit(cache=True, inline="always", error_model="numpy")
def damped_newton(system, ws, phi, nw, ftol, it_cap):
    """Newton's method on ``nw.x`` from its start value, at most ``it_cap`` iterations.

    Converged when the residual norm is at most ``ftol`` (N; the last residual was then
    evaluated at the solution: ``fresh``), or when an update moves no force by more than
    1e-3 ftol (below what the residual resolves). Where the norm grows, the step is
    halved back along the last direction (down to 1/1024) before a new direction is
    taken. Returns (converged, fresh, iterations)."""
    n = nw.x.shape[0]
    x = nw.x
    x_old = nw.x_old
    p = nw.p
    res = nw.res
    it = 0
    converged = False
    fresh = False
    norm_prev = np.inf
    alpha = 1.0
    while it < it_cap:
        it += 1
        norm = newton_residual(system, ws, phi)
        if not math.isfinite(norm):
            break
        if norm <= ftol:
            converged = True
            fresh = True
            break
        if norm > norm_prev and alpha > 1.0 / 1024.0:
            # no decrease: back-track along the last Newton step
            alpha *= 0.5
            for j in range(n):
                x[j] = x_old[j] + alpha * p[j]
            continue
        alpha = 1.0
        norm_prev = norm
        for j in range(n):
            x_old[j] = x[j]
            res[j] = -res[j]
        newton_solve(system, ws, phi)
        big = 0.0
        for j in range(n):
            x[j] += p[j]
            a = abs(p[j]) * newton_scale(system, ws, j)
            if a > big:
                big = a
        if not math.isfinite(big):
            break
        if big <= 1e-3 * ftol:
            converged = True  # the update is below what the residual can resolve
            break
    return converged, fresh, it
