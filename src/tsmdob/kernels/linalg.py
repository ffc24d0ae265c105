"""Linear algebra of the Newton step: a tridiagonal matrix plus one corner entry."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def solve_tridiagonal2(lo, di, up, rhs, out, rhs2, out2, work):
    """Thomas algorithm for a tridiagonal system with two right-hand sides, sharing
    one factorisation (lo[0], up[n-1] unused)."""
    n = di.shape[0]
    cp = work
    ib = 1.0 / di[0]
    out[0] = rhs[0] * ib
    out2[0] = rhs2[0] * ib
    for j in range(1, n):
        cp[j - 1] = up[j - 1] * ib
        ib = 1.0 / (di[j] - lo[j] * cp[j - 1])
        out[j] = (rhs[j] - lo[j] * out[j - 1]) * ib
        out2[j] = (rhs2[j] - lo[j] * out2[j - 1]) * ib
    for j in range(n - 2, -1, -1):
        out[j] -= cp[j] * out[j + 1]
        out2[j] -= cp[j] * out2[j + 1]


@njit(cache=True, error_model="numpy")
def solve_bordered(lo, di, up, kappa, rhs, out, e0, w, work):
    """Solve (T + kappa e_0 e_{n-1}^T) out = rhs, T tridiagonal (lo, di, up), by one
    factorisation with two right-hand sides and the Sherman-Morrison formula.
    ``e0``, ``w`` and ``work`` are work arrays of length n (``e0`` all zero)."""
    n = di.shape[0]
    e0[0] = 1.0
    solve_tridiagonal2(lo, di, up, rhs, out, e0, w, work)
    e0[0] = 0.0
    if kappa != 0.0:
        corr = kappa * out[n - 1] / (1.0 + kappa * w[n - 1])
        for j in range(n):
            out[j] -= corr * w[j]
