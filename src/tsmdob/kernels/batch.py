"""Many plants at once: :func:`run_batch` runs each plant's engine
(:func:`~tsmdob.kernels.loop.run_plant`) in parallel over plants, for every
plant family (the segment plants, the pull-pull pair, the reduced plant) and for fixed
and adaptive steps alike."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange
from numba.extending import overload

from .friction import FRICTION_LAWS
from .loop import run_plant
from .pull_pull import PullPullPair
from .registry import SPRINGS, kernel_type

__all__ = ["run_batch", "from_vector", "plant_vector", "batch_prototype"]

# numba's parallel loop cannot take a named tuple of named tuples (a PullPullPair) as an
# argument, so a batch of pull-pull plants passes a flat prototype: one named tuple of
# floats per tendon kernel type (tendon a's fields, tendon b's, f_a), which
# ``from_vector`` turns back into the pair inside the loop. Made here for every type a
# pull-pull tendon can have, at module level so numba's cache finds them by name.
_PAIR_FLAT = {}
_FLAT_TENDON = {}
for _law in FRICTION_LAWS:
    for _spring in SPRINGS:
        _cls = kernel_type("stall", _law, _spring, "anchor")
        _name = f"PullPullFlat{_cls.__name__}"
        _flat = namedtuple(_name, [f"a_{n}" for n in _cls._fields] + [f"b_{n}" for n in _cls._fields] + ["fa"])
        globals()[_name] = _flat
        _PAIR_FLAT[_cls] = _flat
        _FLAT_TENDON[_flat] = _cls


def batch_prototype(plant):
    """What :func:`run_batch` takes as ``proto`` for plants like ``plant`` (the plant
    itself, or a pull-pull pair's flat form)."""
    if isinstance(plant, PullPullPair):
        return _PAIR_FLAT[type(plant.a)](*plant.a, *plant.b, float(plant.fa))
    return plant


def plant_vector(plant) -> np.ndarray:
    """The plain float vector a batch passes for ``plant`` (a kernel type's named tuple,
    or a :class:`~tsmdob.kernels.pull_pull.PullPullPair`: tendon a's fields, tendon b's,
    then f_a), the inverse of :func:`from_vector`."""
    if isinstance(plant, PullPullPair):
        return np.array([*plant.a, *plant.b, plant.fa], float)
    return np.array(plant, float)


def from_vector(proto, pars):
    """A plant of ``proto``'s variant whose fields are ``pars`` (njit code only)."""
    raise NotImplementedError("from_vector is callable from numba-compiled code only")


def _constructor(cls, first: int):
    """Source of ``cls(pars[first], ...)`` for a named tuple class of floats."""
    return f"{cls.__name__}({', '.join(f'pars[{first + j}]' for j in range(len(cls._fields)))})"


@overload(from_vector)
def _from_vector(proto, pars):
    cls = proto.instance_class
    scope = {cls.__name__: cls}
    if cls in _FLAT_TENDON:  # a pull-pull pair's flat prototype: build the pair
        tendon = _FLAT_TENDON[cls]
        scope.update({"PullPullPair": PullPullPair, tendon.__name__: tendon})
        na = len(tendon._fields)
        expr = f"PullPullPair({_constructor(tendon, 0)}, {_constructor(tendon, na)}, int(pars[{2 * na}]))"
    else:
        expr = _constructor(cls, 0)
    exec(f"def build(proto, pars):\n    return {expr}\n", scope)  # noqa: S102 - generated from field counts only
    return scope["build"]


@njit(parallel=True, cache=True, error_model="numpy")
def run_batch(proto, pars, phi, M1, M2, Cc, Dc, inputs, states, settings, n_steps, record_every, rec,
              record_level, status, steps_done, diag):
    """Plant b is ``proto``'s variant with parameters pars[b] (:func:`plant_vector`), wrap
    angles phi[b], controller M1[b], M2[b] (one matrix per step level, as
    :func:`~tsmdob.kernels.loop.run_engine` takes them), Cc[b], Dc[b], initial state
    states[b] (updated) and settings[b]; it writes rec[b], status[b], steps_done[b],
    diag[b]. All plants share the input rows ``inputs``."""
    nb = pars.shape[0]
    for b in prange(nb):
        st, done = run_plant(from_vector(proto, pars[b]), phi[b], M1[b], M2[b], Cc[b], Dc[b], inputs, states[b],
                              settings[b], n_steps, record_every, rec[b], record_level, diag[b])
        status[b] = st
        steps_done[b] = done
