"""Numba engine: plain arrays, floats and named tuples of arrays in and out. Nothing
from the layers above is imported here; kernels compile on first call
(``cache=True``), never at import.

* :mod:`.layout`: named positions in the parameter, settings, input and record vectors;
* :mod:`.friction`: the friction law of one segment (Dahl);
* :mod:`.chain`: the segment forces, step state and the chain's Jacobian rows, once;
* :mod:`.drives`: the plant variants (stall, dynamic coupling) as hook implementations;
* :mod:`.controller`: a linear controller inside the implicit step;
* :mod:`.linalg`: the tridiagonal-plus-corner solve;
* :mod:`.trapezoid`: the engine; :mod:`.batch`: many plants in parallel;
  :mod:`.rk4`: the explicit peer.
"""

from .controller import LinearController
from .drives import DynamicPlant, StallPlant, register_drive
from .friction import dahl_rate, dahl_step, dahl_update
from .layout import COL, DIAG, INP, NCOL_FIXED, SEG, STATUS_MESSAGES, STEP, record_width
from .trapezoid import run_trapezoid

__all__ = ["run_trapezoid", "dahl_update", "dahl_step", "dahl_rate", "LinearController", "StallPlant",
           "DynamicPlant", "register_drive", "SEG", "STEP", "INP", "DIAG", "COL", "NCOL_FIXED",
           "STATUS_MESSAGES", "record_width"]
