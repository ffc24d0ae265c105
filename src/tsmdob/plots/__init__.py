"""Figures. Every function takes ``ax=`` (or ``axes=``) where that makes sense and
returns the figure; nothing here computes what the library computes."""

from .figure4 import (
    REPRESENTATIVE_SEGMENTS,
    comparison_figure,
    figure4,
    plot_run_column,
    plot_tracking,
    results_figure,
)

__all__ = ["figure4", "comparison_figure", "results_figure", "plot_tracking", "plot_run_column",
           "REPRESENTATIVE_SEGMENTS"]
