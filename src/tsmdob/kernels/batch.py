"""Many plants at once: :func:`run_trapezoid` for each, in parallel over plants."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .trapezoid import run_trapezoid


@njit(parallel=True, cache=True)
def run_batch(pars, phi, M1, M2, Cc, Dc, ref, n_steps, record_every, rec, record_level, status,
              steps_done, diag):
    """Plant b uses pars[b], phi[b], M1[b], ... and writes rec[b], status[b], diag[b].
    All plants start at rest and share the reference samples ``ref``."""
    nb = pars.shape[0]
    f = phi.shape[1]
    nc = M1.shape[1]
    for b in prange(nb):
        q = np.zeros(f)
        v = np.zeros(f)
        z = np.zeros(f)
        sc = np.zeros(3)
        xc = np.zeros(nc)
        st, done = run_trapezoid(pars[b], phi[b], M1[b], M2[b], Cc[b], Dc[b], ref, q, v, z, sc, xc,
                                 n_steps, record_every, rec[b], record_level, diag[b])
        status[b] = st
        steps_done[b] = done
