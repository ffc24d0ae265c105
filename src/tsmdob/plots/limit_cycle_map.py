"""The limit-cycle map's figure."""

from __future__ import annotations

import numpy as np

__all__ = ["limit_cycle_map_figure"]


def limit_cycle_map_figure(df, p1, p2, values1, values2, operating_point_N, fig=None):
    """Simulated amplitude (colour) over the two parameters, the reduced orbit's 10 mN
    boundary (dashed) and its amplitude contours (thin)."""
    import matplotlib.pyplot as plt

    from ..sim.limit_cycle import NO_CYCLE_BELOW_N

    shape = (len(values1), len(values2))
    sim = df["full_orbit_amplitude_N"].to_numpy(float).reshape(shape)
    pred = df["reduced_orbit_amplitude_N"].to_numpy(float).reshape(shape)
    if fig is None:
        fig = plt.figure(figsize=(7, 5.5))
    ax = fig.subplots()
    X, Y = np.meshgrid(values1, values2, indexing="ij")
    mesh = ax.pcolormesh(X, Y, sim, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="simulated limit-cycle amplitude [N] (full plant)")
    if np.nanmax(pred) > NO_CYCLE_BELOW_N > np.nanmin(pred):
        ax.contour(X, Y, pred, levels=[NO_CYCLE_BELOW_N], colors="w", linestyles="--", linewidths=1.5)
    finite = pred[np.isfinite(pred)]
    if finite.size and finite.max() > NO_CYCLE_BELOW_N:
        levels = np.linspace(max(finite.min(), NO_CYCLE_BELOW_N), finite.max(), 6)[1:-1]
        cs = ax.contour(X, Y, pred, levels=levels, colors="w", linewidths=0.6)
        ax.clabel(cs, fmt="%.2f N", fontsize="x-small")
    for vals, setter in ((values1, ax.set_xscale), (values2, ax.set_yscale)):
        if np.all(vals > 0) and vals.max() / vals.min() > 20:
            setter("log")
    ax.set_xlabel(p1)
    ax.set_ylabel(p2)
    ax.set_title(f"limit cycle at {operating_point_N:.3g} N: simulated (colour), reduced-orbit prediction "
                 "(contours; dashed: 10 mN)", fontsize="small")
    fig.tight_layout()
    return fig
