"""Controllers exported as dependency-free C99."""

from .c import export_c, render_c

__all__ = ["export_c", "render_c"]
