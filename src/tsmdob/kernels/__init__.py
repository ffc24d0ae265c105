"""Numba engine: plain arrays, floats and named tuples of arrays in and out. Nothing
from the layers above is imported here; kernels compile on first call
(``cache=True``), never at import.

* :mod:`.layout`: named positions in the parameter, settings, input and record vectors;
* :mod:`.friction`: the friction laws of one segment (Dahl, LuGre, Coulomb), as hooks;
* :mod:`.spring`: the tendon's spring law (linear, tension-only), as a hook;
* :mod:`.distal`: the distal end (fixed anchor, or a moving joint against an environment), as hooks;
* :mod:`.chain`: the segment forces, step state and the chain's Jacobian rows, once;
* :mod:`.drives`: how the motor meets the chain (stall, dynamic coupling), as hooks;
* :mod:`.registry`: a kernel type = a drive + a friction law + a spring law + a distal
  end (:func:`register_variant`, :func:`kernel_type`);
* :mod:`.controller`: a linear controller inside the implicit step;
* :mod:`.linalg`: the tridiagonal-plus-corner solve;
* :mod:`.loop`: the engine's one step loop (health, recording, controller, adaptive
  accept/reject, write-back), which every plant family runs through its hooks;
  :mod:`.newton`: the one damped Newton iteration;
* the plant families: :mod:`.trapezoid` (the segment plants), :mod:`.pull_pull` (the
  pull-pull pair), :mod:`.play` (the reduced plant);
* :mod:`.batch`: many plants in parallel, any family; :mod:`.rk4`: the explicit peer.
* :mod:`.joints`: the voltage-driven joint chain's right-hand side for ``solve_ivp`` (issue 27).

Two rules keep the hot loop as fast as one hand-written function (measured: without
them the engine ran 1.8x slower). Kernels use ``error_model="numpy"`` (a float division
by zero gives inf/nan, caught by the divergence checks, instead of an exception path).
A function called once per Newton iteration that takes arrays calls nothing compiled
apart: its helpers are ``inline="always"``; otherwise numba keeps atomic reference
counts on every array argument of every call.
"""

from .cache_guard import engine_cache_is_warm, invalidate_stale_cache

invalidate_stale_cache()

from .controller import LinearController  # noqa: E402
from .drives import DYNAMIC_HOOKS, STALL_HOOKS, DynamicPlant, StallPlant  # noqa: E402
from .friction import (  # noqa: E402
    COULOMB,
    DAHL,
    FRICTION_LAWS,
    LUGRE,
    dahl_rate,
    dahl_step,
    dahl_update,
    register_friction_hooks,
)
from .layout import (  # noqa: E402
    COL,
    DIAG,
    INP,
    NCOL_FIXED,
    REC,
    SEG,
    SEGMENT_PARAMS,
    STATUS,
    STATUS_MESSAGES,
    STEP,
    diag_size,
    record_width,
)
from .loop import run_engine, run_trapezoid  # noqa: E402
from .registry import DRIVES, HOOKS, SPRINGS, kernel_type, register_variant  # noqa: E402
from .spring import LINEAR, TENSION_ONLY  # noqa: E402
from .trapezoid import run_adaptive  # noqa: E402

__all__ = ["engine_cache_is_warm", "run_engine",
           "run_trapezoid", "run_adaptive", "dahl_update", "dahl_step", "dahl_rate", "LinearController", "StallPlant",
           "DynamicPlant", "register_variant", "kernel_type", "HOOKS", "STALL_HOOKS", "DYNAMIC_HOOKS", "DRIVES", "DAHL",
           "LUGRE", "COULOMB", "FRICTION_LAWS", "register_friction_hooks",
           "LINEAR", "TENSION_ONLY", "SPRINGS", "SEG", "SEGMENT_PARAMS",
           "diag_size", "STEP", "INP", "DIAG", "COL", "REC", "NCOL_FIXED", "STATUS", "STATUS_MESSAGES", "record_width"]
