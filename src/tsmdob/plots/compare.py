"""Figures of a controller comparison (:mod:`tsmdob.sweep.compare`): the CDF of each
table metric over the plants, and one trace figure per test."""

from __future__ import annotations

import numpy as np

__all__ = ["compare_cdf_figure", "compare_trace_figure", "cdf_axes"]


def cdf_axes(ax, curves: dict, xlabel: str, title: str):
    """Draw on ``ax`` the fraction of plants at or below each value, one line per label of
    ``curves`` (label -> values; NaN left out), log x, and label the axes."""
    for label, values in curves.items():
        x = np.asarray(values, float)
        x = np.sort(x[np.isfinite(x)])
        if x.size:
            ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=label)
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_title(title, fontsize="small")
    ax.grid(True, which="both", lw=0.3)


def compare_cdf_figure(df, metrics):
    """One panel per (test, metric, heading) of ``metrics`` (the comparison's are
    :data:`tsmdob.sweep.compare.SUMMARY_METRICS`, which ``tsmdob compare`` passes): the
    fraction of plants at or below each value, a line per controller. Returns the figure."""
    import matplotlib.pyplot as plt

    from ..control.registry import controller_label

    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.2), squeeze=False)
    for ax, (test, metric, head) in zip(axes[0], metrics, strict=True):
        cdf_axes(ax, {controller_label(name): df.loc[(df["controller"] == name) & (df["test"] == test), metric]
                      for name in dict.fromkeys(df["controller"])}, head, test)
    axes[0, 0].set_ylabel("fraction of plants")
    axes[0, -1].legend(fontsize="x-small")
    fig.tight_layout()
    return fig


def compare_trace_figure(results: dict, test: str, ax=None):
    """F_ext and r (tracking) or F_ext - r (the hold tests) on top and the voltage below,
    for each controller's run in one test
    (``results``: controller -> SimulationResult or the error of a run that diverged).
    With ``ax`` (two axes), draws there. Returns the figure."""
    import matplotlib.pyplot as plt

    from ..control.registry import controller_label

    if ax is None:
        fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    else:
        fig = ax[0].figure
    ref_drawn = False
    for name, res in results.items():
        if isinstance(res, Exception):
            ax[0].plot([], [], label=f"{controller_label(name)}: diverged")
            continue
        if test == "tracking" and not ref_drawn:
            ax[0].plot(res.time, res.reference, "k--", lw=1, label="r")
            ref_drawn = True
        y = res.force if test == "tracking" else res.force - res.reference
        ax[0].plot(res.time, y, lw=0.8, label=controller_label(name))
        ax[1].plot(res.time, res.voltage, lw=0.8)
    ax[0].set_ylabel("F_ext [N]" if test == "tracking" else "F_ext - r [N]")
    ax[0].set_title(f"{test} test (the scenario's own plant)", fontsize="small")
    ax[0].legend(fontsize="x-small", ncol=2)
    ax[1].set_ylabel("voltage [V]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, lw=0.3)
    fig.tight_layout()
    return fig
