"""Zero-order-hold discretisation of many linear models at once, for the sampled checks
(:mod:`tsmdob.robust.joints`, :mod:`tsmdob.robust.structures`), which discretise thousands
of small models (the box's vertices and draws) at one sample time.

:func:`expm_batch` is the scaling-and-squaring method with the degree-13 Padé approximant
of N. J. Higham, "The scaling and squaring method for the matrix exponential revisited",
SIAM J. Matrix Anal. Appl. 26 (2005) 1179-1193 (Algorithm 2.3, its theta_13 and b_k), over a
stack of matrices with numpy's batched products and solves, after one diagonal similarity
D^-1 M D for the whole stack (LAPACK's balancing, ``scipy.linalg.matrix_balance``, of the
entrywise largest magnitudes over the stack; powers of 2, so exact; exp(D^-1 M D) =
D^-1 exp(M) D). The balancing matters here: the chains' models mix amperes, radians and
rad/s, their 1-norm times T_s is about 6e4 (14 squarings), balanced about 15 (2), and
without it the result was 1e-9 off a tight ODE solution where balanced it is 3e-14, as
scipy's. ``scipy.linalg.expm`` runs the same method with more care per matrix (a lower
degree where the norm allows it) and loops over a stack one matrix at a time; on 2000 of the
wrist's 12-state models this is 9.4x faster (``benchmarks/wrist_loops.py``, saved run) and
agrees with it to about 1e-13 of the result's largest entry
(``tests/robust/test_discretise.py``). Matrices that need the same number of squarings are
done together.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

__all__ = ["expm_batch", "zoh_batch"]

#: the Padé-13 coefficients b_0..b_13 (Higham 2005, Table 2.3's companion values)
_B13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0, 129060195264000.0,
        10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0,
        1.0)
#: the largest 1-norm for which the degree-13 approximant is accurate to double precision (Higham 2005)
_THETA13 = 5.371920351148152


def _pade13(A: np.ndarray) -> np.ndarray:
    b = _B13
    eye = np.broadcast_to(np.eye(A.shape[-1]), A.shape)
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * eye)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye
    return np.linalg.solve(V - U, V + U)


def expm_batch(M) -> np.ndarray:
    """exp(M) of each matrix of a stack ``M`` (..., n, n) (module docstring)."""
    M = np.asarray(M, dtype=float)
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ValueError(f"M must be a stack of square matrices (..., n, n), got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError("M must be finite")
    flat = M.reshape(-1, M.shape[-1], M.shape[-1])
    _, (d, _) = sl.matrix_balance(np.abs(flat).max(axis=0), permute=False, separate=True)
    flat = flat / d[:, None] * d[None, :]  # D^-1 M D, d powers of 2
    norm = np.abs(flat).sum(axis=-2).max(axis=-1)  # the 1-norm of each
    with np.errstate(divide="ignore"):
        s = np.where(norm > _THETA13, np.ceil(np.log2(norm / _THETA13)), 0.0).astype(int)
    out = np.empty_like(flat)
    for k in np.unique(s):
        pick = s == k
        R = _pade13(flat[pick] / 2.0 ** k)
        for _ in range(int(k)):
            R = R @ R
        out[pick] = R
    return (out * d[:, None] / d[None, :]).reshape(M.shape)


def zoh_batch(A, B, sample_time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d) of x' = A x + B u under a zero-order hold of ``sample_time_s``, for stacks
    ``A`` (N, n, n) and ``B`` (N, n, m): the blocks of exp([[A, B], [0, 0]] T)."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    if A.ndim != 3 or B.ndim != 3 or A.shape[:2] != B.shape[:2] or A.shape[1] != A.shape[2]:
        raise ValueError(f"A must be (N, n, n) and B (N, n, m), got {A.shape} and {B.shape}")
    N, n, m = B.shape
    M = np.zeros((N, n + m, n + m))
    M[:, :n, :n], M[:, :n, n:] = A, B
    E = expm_batch(M * float(sample_time_s))
    return E[:, :n, :n], E[:, :n, n:]
