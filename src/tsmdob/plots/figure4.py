"""The layout of the paper's Figure 4: (a)-(d) without DOB, (e)-(h) with."""

from __future__ import annotations

import matplotlib.pyplot as plt

#: Which T_i and F_d,i the tension and friction panels show (1-based; f = 20).
REPRESENTATIVE_SEGMENTS = (1, 7, 14, 20)


def _segments(result, segments):
    f = result.segments
    if segments is None:
        segments = REPRESENTATIVE_SEGMENTS if f == 20 else sorted({1, max(1, f // 3),
                                                                   max(1, 2 * f // 3), f})
    return [s for s in segments if 1 <= s <= f]


def plot_tracking(result, ax=None, label="F_ext"):
    """r(t) and F_ext(t)."""
    if ax is None:
        _, ax = plt.subplots()
    ax.plot(result.time, result.reference, "k--", lw=1.0, label="r")
    ax.plot(result.time, result.force, lw=1.0, label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.legend(loc="best", fontsize="small")
    return ax.figure


def plot_run_column(result, axes, letters="abcd", title="", segments=None, inset=None):
    """Four panels for one run: tracking, voltage (and d_hat), tensions, frictions.
    ``inset``: (t0, t1) to zoom the tracking panel into (e.g. where a limit cycle
    renders as a solid band); time is labelled on the bottom panel only."""
    segs = _segments(result, segments)
    a, b, c, d = axes
    plot_tracking(result, ax=a)
    b.plot(result.time, result.voltage, lw=1.0, label="u")
    if result.meta.get("controller") == "pi_dob":
        b.plot(result.time, result.d_hat, lw=1.0, label="d_hat")
    b.set_ylabel("voltage [V]")
    b.legend(loc="best", fontsize="small")
    for s in segs:
        c.plot(result.time, result.tension[:, s - 1], lw=1.0,
               label="T_out" if s == result.segments else f"T_{s}")
        d.plot(result.time, result.friction[:, s - 1], lw=1.0, label=f"F_d,{s}")
    c.set_ylabel("tension [N]")
    d.set_ylabel("friction [N]")
    c.legend(loc="best", fontsize="small")
    d.legend(loc="best", fontsize="small")
    for ax, letter in zip(axes, letters, strict=True):
        ax.set_title(f"({letter}) {title}", fontsize="small", loc="left")
        ax.set_xlabel("")
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel("time [s]")
    a.annotate("F_ext = (rho_r / h) T_out", xy=(0.01, 0.03), xycoords="axes fraction", fontsize="x-small")
    if inset is not None:
        t0, t1 = inset
        m = (result.time >= t0) & (result.time <= t1)
        if m.any():
            ins = a.inset_axes([0.55, 0.08, 0.42, 0.4])
            ins.plot(result.time[m], result.reference[m], "k--", lw=0.8)
            ins.plot(result.time[m], result.force[m], lw=0.8)
            ins.set_xlim(t0, t1)
            ins.tick_params(labelsize="xx-small")
            ins.set_title(f"zoom {1e3 * t0:.0f}-{1e3 * t1:.0f} ms", fontsize="xx-small")
    return a.figure


def figure4(pi_result, dob_result, segments=None, fig=None):
    """8 panels: PI in the left column (a-d), PI+DOB in the right (e-h); the tracking
    panels zoom into 300-320 ms, where the DOB's limit cycle is a solid band at full scale.
    Panel (c)/(g) shows tensions; F_ext = (rho_r / h) T_out, eq. (3)."""
    if fig is None:
        fig = plt.figure(figsize=(11, 12))
    axes = fig.subplots(4, 2, sharex=True)
    zoom = (0.30, 0.32) if dob_result.time[-1] >= 0.32 else None  # a few cycles of the DOB's limit cycle
    plot_run_column(pi_result, axes[:, 0], "abcd", "PI", segments, inset=zoom)
    plot_run_column(dob_result, axes[:, 1], "efgh", "PI+DOB", segments, inset=zoom)
    fig.tight_layout()
    return fig


def comparison_figure(results: dict, segments=None, fig=None):
    """One column of four panels (:func:`plot_run_column`) per run, titled by its key."""
    n = len(results)
    if fig is None:
        fig = plt.figure(figsize=(7 if n == 1 else 5.5 * n, 12))
    axes = fig.subplots(4, n, sharex=True, squeeze=False)
    letters = "abcdefghijklmnopqrstuvwxyz"
    for j, (key, res) in enumerate(results.items()):
        panel = "".join(letters[(4 * j + i) % 26] for i in range(4))
        plot_run_column(res, axes[:, j], panel, key, segments)
    fig.tight_layout()
    return fig


def results_figure(results: dict, segments=None):
    """Figure 4's layout for the paper's pair (``pi``, ``pi_dob``), else one column per run."""
    if tuple(results) == ("pi", "pi_dob"):
        return figure4(results["pi"], results["pi_dob"], segments)
    return comparison_figure(results, segments)
