"""Controller design over the uncertainty set (``tsmdob design``): :mod:`.tune`."""

from .tune import (
    DESIGN_DEFAULTS,
    STRUCTURES,
    DesignResult,
    Structure,
    design,
    design_figures,
    format_design,
    write_design,
)

__all__ = ["design", "DesignResult", "Structure", "STRUCTURES", "DESIGN_DEFAULTS", "format_design", "write_design",
           "design_figures"]
