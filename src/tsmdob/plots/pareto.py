"""The Pareto front of a design search (:func:`tsmdob.design.tune.pareto_designs`):
tracking against disturbance rejection, coloured by the voltage noise, with the designs
that passed the verification gate filled and those that failed hollow."""

from __future__ import annotations

__all__ = ["pareto_figure"]


def pareto_figure(front: list, ax=None):
    """The front ``front`` (dicts with ``tracking``, ``disturbance``, ``noise`` and,
    after the gate, ``verified``) on ``ax`` (a new figure if None). Returns the figure."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(5.0, 3.8))
    else:
        fig = ax.figure
    x = [m["tracking"] for m in front]
    y = [m["disturbance"] for m in front]
    c = [m["noise"] for m in front]
    ok = [bool(m.get("verified", False)) for m in front]
    sc = ax.scatter(x, y, c=c, cmap="viridis", s=48, zorder=3)
    ax.scatter([xi for xi, o in zip(x, ok, strict=True) if not o], [yi for yi, o in zip(y, ok, strict=True) if not o],
               s=120, facecolors="none", edgecolors="tab:red", linewidths=1.5, zorder=4,
               label="failed the gate")
    fig.colorbar(sc, ax=ax, label="voltage noise [V]")
    ax.set_xlabel("rms tracking error [N]")
    ax.set_ylabel("peak deviation after d [N]")
    ax.set_title("Pareto front of the search (search plants)")
    if not all(ok):
        ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig
