"""Many plants at once: :func:`run_trapezoid` for each, in parallel over plants."""

from __future__ import annotations

from numba import njit, prange
from numba.extending import overload

from .play import run_play_chain
from .trapezoid import run_adaptive, run_trapezoid


def from_vector(proto, pars):
    """A plant of ``proto``'s variant whose fields are ``pars`` (njit code only)."""
    raise NotImplementedError("from_vector is callable from numba-compiled code only")


@overload(from_vector)
def _from_vector(proto, pars):
    cls = proto.instance_class
    n = len(cls._fields)
    # cls(pars[0], ..., pars[n-1]), written out for this variant
    src = f"def build(proto, pars):\n    return cls({', '.join(f'pars[{j}]' for j in range(n))})\n"
    scope = {"cls": cls}
    exec(src, scope)  # noqa: S102 - generated from the field count only
    return scope["build"]


@njit(parallel=True, cache=True, error_model="numpy")
def run_batch(proto, pars, phi, M1, M2, Cc, Dc, inputs, states, settings, n_steps, record_every, rec,
              record_level, status, steps_done, diag):
    """Plant b is ``proto``'s variant with parameters pars[b] (in field order), wrap
    angles phi[b], controller M1[b], M2[b], Cc[b], Dc[b], initial state states[b]
    (updated) and settings[b]; it writes rec[b], status[b], diag[b]. All plants share
    the input rows ``inputs``."""
    nb = pars.shape[0]
    for b in prange(nb):
        st, done = run_trapezoid(from_vector(proto, pars[b]), phi[b], M1[b], M2[b], Cc[b], Dc[b], inputs, states[b],
                                 settings[b], n_steps, record_every, rec[b], record_level, diag[b])
        status[b] = st
        steps_done[b] = done


@njit(parallel=True, cache=True, error_model="numpy")
def run_batch_adaptive(proto, pars, phi, M1, M2, Cc, Dc, inputs, states, settings, n_steps, record_every, rec,
                       record_level, status, steps_done, diag):
    """:func:`run_batch` with adaptive steps (:func:`~tsmdob.kernels.trapezoid.run_adaptive`): M1[b], M2[b]
    hold plant b's controller matrices for each step size."""
    nb = pars.shape[0]
    for b in prange(nb):
        st, done = run_adaptive(from_vector(proto, pars[b]), phi[b], M1[b], M2[b], Cc[b], Dc[b], inputs, states[b],
                                settings[b], n_steps, record_every, rec[b], record_level, diag[b])
        status[b] = st
        steps_done[b] = done


@njit(parallel=True, cache=True, error_model="numpy")
def run_batch_play(proto, pars, phi, M1, M2, Cc, Dc, inputs, states, settings, n_steps, record_every, rec,
                   record_level, status, steps_done, diag):
    """:func:`run_batch` for the reduced plant (:func:`~tsmdob.kernels.play.run_play_chain`)."""
    nb = pars.shape[0]
    for b in prange(nb):
        st, done = run_play_chain(from_vector(proto, pars[b]), phi[b], M1[b], M2[b], Cc[b], Dc[b], inputs, states[b],
                                  settings[b], n_steps, record_every, rec[b], record_level, diag[b])
        status[b] = st
        steps_done[b] = done
