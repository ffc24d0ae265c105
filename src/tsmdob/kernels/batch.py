"""Many plants at once: :func:`run_trapezoid` for each, in parallel over plants."""

from __future__ import annotations

from numba import njit, prange
from numba.extending import overload

from .controller import LinearController
from .trapezoid import run_trapezoid


def with_parameters(proto, pars, phi):
    """A plant of ``proto``'s variant with other parameters (njit code only)."""
    raise NotImplementedError("with_parameters is callable from numba-compiled code only")


@overload(with_parameters)
def _with_parameters(proto, pars, phi):
    cls = proto.instance_class
    return lambda proto, pars, phi: cls(pars, phi)


@njit(parallel=True, cache=True)
def run_batch(proto, pars, phi, M1, M2, Cc, Dc, inputs, states, settings, n_steps, record_every, rec,
              record_level, status, steps_done, diag):
    """Plant b is ``proto``'s variant with pars[b], phi[b], controller M1[b], M2[b],
    Cc[b], Dc[b], initial state states[b] (updated), settings[b]; it writes rec[b],
    status[b], diag[b]. All plants share the input rows ``inputs``."""
    nb = pars.shape[0]
    for b in prange(nb):
        plant = with_parameters(proto, pars[b], phi[b])
        ctrl = LinearController(M1[b], M2[b], Cc[b], Dc[b])
        st, done = run_trapezoid(plant, ctrl, inputs, states[b], settings[b], n_steps, record_every, rec[b],
                                 record_level, diag[b])
        status[b] = st
        steps_done[b] = done
