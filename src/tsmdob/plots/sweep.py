"""Figures of a sweep table: the CDF of rms tracking error per controller, and the
error against each uncertain parameter."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["sweep_plots"]


def sweep_plots(df, out_dir) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from ..sim.controllers import controller_label

    keys = [c[:-len("_status")] for c in df.columns if c.endswith("_status")]
    out_dir = Path(out_dir)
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
    fig.savefig(out_dir / "cdf_rms_error.png", dpi=110)
    plt.close(fig)
    params = [c for c in df.columns if c.startswith("param_")]
    ncol = 3
    nrow = math.ceil(len(params) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(12, 3 * nrow), squeeze=False)
    for ax, p in zip(axes.ravel(), params, strict=False):
        for key in keys:
            ax.plot(df[p], df[f"{key}_rms_error_N"], ".", ms=3, label=controller_label(key))
        ax.set_xlabel(p[6:])
        ax.set_yscale("log")
    for ax in axes.ravel()[len(params):]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize="small")
    axes[0, 0].set_ylabel("rms error [N]")
    fig.tight_layout()
    fig.savefig(out_dir / "error_vs_parameters.png", dpi=110)
    plt.close(fig)
    return [out_dir / "cdf_rms_error.png", out_dir / "error_vs_parameters.png"]
