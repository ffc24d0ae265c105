"""Figures of the joint loops compared over a chain's uncertainty set
(:func:`tsmdob.sweep.joints.joint_compare`)."""

from __future__ import annotations

from .compare import cdf_axes

__all__ = ["joint_compare_figure"]


def joint_compare_figure(df):
    """One panel per joint: the fraction of plants at or below each rms error, a line per
    loop (the runs that finished; log scale). Returns the figure."""
    import matplotlib.pyplot as plt

    joints = list(dict.fromkeys(df["joint"]))
    fig, axes = plt.subplots(1, len(joints), figsize=(4.2 * len(joints), 3.4), squeeze=False)
    unit = df.attrs.get("unit", "deg")
    for ax, j in zip(axes[0], joints, strict=True):
        cdf_axes(ax, {c: df.loc[(df["controller"] == c) & (df["joint"] == j) & (df["status"] == "ok"), "rms_error"]
                      for c in dict.fromkeys(df["controller"])}, f"rms error [{unit}]", j)
    axes[0, 0].set_ylabel("fraction of plants")
    axes[0, -1].legend(fontsize="small")
    fig.tight_layout()
    return fig
