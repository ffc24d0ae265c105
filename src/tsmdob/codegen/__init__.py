"""Controllers exported as dependency-free C99, and the processor-in-the-loop harness around them."""

from .c import export_c, render_c
from .pil import PilProcess, ToolchainError, build_pil, render_harness

__all__ = ["export_c", "render_c", "PilProcess", "ToolchainError", "build_pil", "render_harness"]
