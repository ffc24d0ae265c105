"""Figures. Every function takes ``ax=`` (or ``axes=``) where that makes sense and
returns the figure; nothing here computes what the library computes."""

from .figure4 import REPRESENTATIVE_SEGMENTS, figure4, plot_run_column, plot_tracking

__all__ = ["figure4", "plot_tracking", "plot_run_column", "REPRESENTATIVE_SEGMENTS"]
