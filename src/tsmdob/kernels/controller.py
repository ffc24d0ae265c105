"""A linear controller inside the implicit step.

The controller x' = A x + B [r, y], [u, d_hat] = C x + D [r, y] is advanced by the
trapezoidal rule together with the plant: x+ = M1 x + M2 (w + w+), with M1, M2 from
the layer above. The kernels take the four matrices M1 (n x n), M2 (n x 2),
C (2 x n), D (2 x 2) as separate float64 arrays (:class:`LinearController` bundles
them for the layer above). Only y(n+1) is unknown inside a step, and it enters x+ and u(n+1)
linearly, which keeps the Newton system tridiagonal plus one corner.
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

#: M1 (n x n), M2 (n x 2), C (2 x n), D (2 x 2), all float64, C-contiguous.
LinearController = namedtuple("LinearController", ["M1", "M2", "C", "D"])


@njit(cache=True, error_model="numpy")
def controller_feedthrough(M1, M2, C, D):
    """d u(n+1) / d y(n+1) through D and the trapezoidal update."""
    gu = D[0, 1]
    for a in range(M1.shape[0]):
        gu += C[0, a] * M2[a, 1]
    return gu


@njit(cache=True, error_model="numpy")
def controller_outputs(C, D, xc, r, y):
    """(u, d_hat) at state xc and inputs (r, y)."""
    u = D[0, 0] * r + D[0, 1] * y
    dh = D[1, 0] * r + D[1, 1] * y
    for a in range(xc.shape[0]):
        u += C[0, a] * xc[a]
        dh += C[1, a] * xc[a]
    return u, dh


@njit(cache=True, error_model="numpy")
def controller_predict(M1, M2, C, D, xc, r, r1, y, xpred):
    """The part of x(n+1) known before the step (all but M2[:, 1] y(n+1)); returns the
    matching part of u(n+1) (without D[0, 1] y(n+1) and its path through x)."""
    nc = xc.shape[0]
    for a in range(nc):
        acc = M2[a, 0] * (r + r1) + M2[a, 1] * y
        for c in range(nc):
            acc += M1[a, c] * xc[c]
        xpred[a] = acc
    u0 = D[0, 0] * r1
    for a in range(nc):
        u0 += C[0, a] * xpred[a]
    return u0


@njit(cache=True, error_model="numpy")
def controller_accept(M2, xpred, y1, xc):
    """x(n+1) once y(n+1) is known."""
    for a in range(xc.shape[0]):
        xc[a] = xpred[a] + M2[a, 1] * y1
