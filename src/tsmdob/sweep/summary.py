"""The sweep's summary table."""

from __future__ import annotations

import numpy as np

from ..control.registry import controller_label
from .runner import METRICS

__all__ = ["summarize", "controllers_in", "finite_stats"]


def finite_stats(x) -> tuple[float, float, float]:
    """(median, 95th percentile, worst = max) of the finite values of ``x``; NaNs if none."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return (float(np.median(x)), float(np.percentile(x, 95)), float(np.max(x))) if x.size else (np.nan,) * 3


def controllers_in(df) -> list[str]:
    """The controller keys of a sweep table, in column order."""
    return [c[:-len("_status")] for c in df.columns if c.endswith("_status")]


def summarize(df) -> str:
    """Median, 95th percentile and worst of each metric per controller, and the share of
    samples where each controller tracks better than the first."""
    keys = controllers_in(df)
    labels = [controller_label(k) for k in keys]
    lines = [f"{len(df)} samples; diverged: " + ", ".join(
        f"{lab} {int((df[f'{k}_status'] != 'ok').sum())}" for k, lab in zip(keys, labels, strict=True))]
    # every cell starts with a space, so that wide numbers (0.0006098) never run together
    head = f"{'metric':<30s}" + "".join(f" {lab + ' median':>13s} {'p95':>9s} {'worst':>9s}" for lab in labels)
    lines += [head, "-" * len(head)]
    for m in METRICS:
        row = f"{m:<30s}"
        for key in keys:
            vals = finite_stats(df[f"{key}_{m}"].to_numpy(float))
            row += "".join(f" {val:>{w}.4g}" for val, w in zip(vals, (13, 9, 9), strict=True))
        lines.append(row)
    first, first_label = keys[0], labels[0]
    for key, lab in zip(keys[1:], labels[1:], strict=True):
        both = (df[f"{first}_status"] == "ok") & (df[f"{key}_status"] == "ok")
        better = float((df.loc[both, f"{key}_rms_error_N"] < df.loc[both, f"{first}_rms_error_N"]).mean()
                       ) if both.any() else 0.0
        lines.append(f"share of samples where {lab} has the lower rms error than {first_label}: "
                     f"{100 * better:.1f} %")
    for key, lab in zip(keys, labels, strict=True):
        col = df[f"{key}_rms_error_N"]
        if col.notna().any():
            worst = df.loc[col.idxmax()]
            lines.append(f"worst {lab} sample: {int(worst['sample_id'])} "
                         f"(rms error {worst[f'{key}_rms_error_N']:.4g} N)")
    return "\n".join(lines)
