"""Figures of a sweep table: the CDF of rms tracking error per controller, and the
error against each uncertain parameter."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["sweep_plots"]


def sweep_plots(df, out_dir=None):
    """The two figures (CDF; error against each parameter), returned as matplotlib
    figures; with ``out_dir`` also saved there as ``cdf_rms_error.png`` and
    ``error_vs_parameters.png``. Returns (cdf figure, parameter figure, paths)."""
    import matplotlib.pyplot as plt

    from ..control.registry import controller_label

    keys = [c[:-len("_status")] for c in df.columns if c.endswith("_status")]
    fig, ax = plt.subplots(figsize=(6, 4))
    for key in keys:
        x = np.sort(df[f"{key}_rms_error_N"].dropna().to_numpy())
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=controller_label(key))
    ax.set_xscale("log")
    ax.set_xlabel("rms tracking error [N]")
    ax.set_ylabel("fraction of plants")
    ax.legend()
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    cdf = fig
    params = [c for c in df.columns if c.startswith("param_")]
    ncol = 3
    nrow = math.ceil(len(params) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(12, 3 * nrow), squeeze=False)
    from matplotlib.ticker import MaxNLocator

    for ax, p in zip(axes.ravel(), params, strict=False):
        for key in keys:
            ax.plot(df[p], df[f"{key}_rms_error_N"], ".", ms=3, label=controller_label(key))
        ax.set_xlabel(p[6:])
        ax.set_ylabel("rms error [N]")
        ax.set_yscale("log")
        ax.xaxis.set_major_locator(MaxNLocator(4))  # readable ticks on narrow panels
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3), useOffset=False)
        ax.legend(fontsize="x-small")
    for ax in axes.ravel()[len(params):]:
        ax.set_visible(False)
    fig.tight_layout()
    paths = []
    if out_dir is not None:
        out_dir = Path(out_dir)
        for f, name in ((cdf, "cdf_rms_error.png"), (fig, "error_vs_parameters.png")):
            f.savefig(out_dir / name, dpi=110)
            paths.append(out_dir / name)
    return cdf, fig, paths
