"""Numba engine: plain arrays and floats in and out. Nothing from the layers above
is imported here; kernels compile on first call (``cache=True``), never at import."""

from .trapezoid import (
    COL,
    NPAR,
    PAR,
    STATUS_MESSAGES,
    dahl_step,
    dahl_update,
    run_trapezoid,
)

__all__ = ["run_trapezoid", "dahl_update", "dahl_step", "PAR", "NPAR", "COL", "STATUS_MESSAGES"]
