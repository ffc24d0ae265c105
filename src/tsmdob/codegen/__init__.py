"""Controllers exported as dependency-free C99, as FMI 2.0 co-simulation FMUs, and the
processor-in-the-loop harness around them."""

from .c import export_c, render_c
from .fmu import build_fmu, render_fmu
from .pil import PilProcess, ToolchainError, build_pil, render_harness

__all__ = ["export_c", "render_c", "PilProcess", "ToolchainError", "build_pil", "render_harness", "build_fmu",
           "render_fmu"]
