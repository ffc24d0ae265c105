"""Figures. Every function takes ``ax=`` (or ``axes=``) where that makes sense and
returns the figure; nothing here computes what the library computes."""

from ..sim.result import set_result_plotter
from .analysis import analysis_figures, analysis_plots
from .figure4 import (
    REPRESENTATIVE_SEGMENTS,
    comparison_figure,
    figure4,
    plot_run_column,
    plot_tracking,
    results_figure,
)

set_result_plotter(plot_tracking)  # SimulationResult.plot draws with it

__all__ = ["analysis_plots", "analysis_figures", "figure4", "comparison_figure", "results_figure", "plot_tracking",
           "plot_run_column",
           "REPRESENTATIVE_SEGMENTS"]
