"""The tendon's spring law, as a hook dispatched on the plant's kernel type like the
drive's and the friction law's (:mod:`tsmdob.kernels.variants`).

``spring_tension(plant, lin) -> (T, dT/dlin)`` maps the linear spring's tension
``lin = T_0 + k * stretch`` (T_0 the pretension, the stretch measured from the
pretensioned rest state) to the tension the spring carries:

* :data:`LINEAR`, the paper's spring (22): T = lin, it can push;
* :data:`TENSION_ONLY`, a tendon that cannot push: T = max(lin, 0) (zero force and zero
  stiffness while the segment is compressed, i.e. slack). The motor end of a tension-only tendon uses
  the same law (a tendon cannot push the motor pulley).
"""

from __future__ import annotations

from numba import njit

from .variants import variant_hook

_SPRING = {}
#: (plant, lin) -> (T, dT/dlin)
spring_tension = variant_hook("spring_tension", "plant, lin", _SPRING)
#: the spring hooks, by name
SPRING_HOOKS = {"spring_tension": _SPRING}


@njit(cache=True, inline="always", error_model="numpy")
def _linear(plant, lin):
    return lin, 1.0


@njit(cache=True, inline="always", error_model="numpy")
def _tension_only(plant, lin):
    s = (lin >= 0.0) * 1.0  # no branch: an inlined branch here trips numba's SSA checks (warnings)
    return s * lin, s


#: the paper's linear spring, by hook name
LINEAR = {"spring_tension": _linear}
#: a spring that carries tension only, by hook name
TENSION_ONLY = {"spring_tension": _tension_only}
