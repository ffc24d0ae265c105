"""Figures of ``tsmdob identify``: measured against fitted responses, and the hysteresis
loop. Each function takes ``ax=`` and returns the figure; nothing is computed here."""

from __future__ import annotations

__all__ = ["plot_first_order_fit", "plot_hysteresis_fit", "identification_figure"]


def _axes(ax, **kw):
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(**kw)
        return fig, ax
    return ax.figure, ax


def plot_first_order_fit(time_s, measured, fit, ax=None):
    """Measured output and the fitted first-order model's response against time.

    Parameters
    ----------
    time_s : the log's times, s.
    measured : the logged output (``fit.output``).
    fit : a :class:`~tsmdob.identify.FirstOrderFit` of that log.
    ax : matplotlib axes to draw in (None: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    ax.plot(time_s, measured, lw=0.8, color="0.5", label=f"measured {fit.output}")
    ax.plot(time_s, fit.fitted, lw=1.2, color="C0",
            label=f"fit: K = {fit.gain.value:.4g}, tau = {1e3 * fit.time_constant_s.value:.4g} ms")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(fit.output)
    ax.set_title(f"{fit.input} -> {fit.output}, rms residual {fit.rms_residual:.3g}", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def plot_hysteresis_fit(fit, ax=None):
    """The capstan loop: T_out against T_in, measured and fitted (A16 both ways).

    Parameters
    ----------
    fit : a :class:`~tsmdob.identify.CapstanFit`.
    ax : matplotlib axes to draw in (None: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    ax.plot(fit.tension_in, fit.tension_out, lw=0.8, color="0.5", label="measured")
    ax.plot(fit.tension_in, fit.fitted_tension_out, lw=1.2, color="C1",
            label=f"fit: lambda = {fit.friction_exponent.value:.4g}")
    ax.set_xlabel("T_in [N]")
    ax.set_ylabel("T_out [N]")
    ax.set_title(f"capstan loop, rms residual {fit.rms_residual_N:.3g} N", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def identification_figure(ident, logs):
    """One panel per fit of every log: first-order responses and capstan loops.

    Parameters
    ----------
    ident : a :class:`~tsmdob.identify.Identification`.
    logs : the :class:`~tsmdob.identify.RigLog` objects it was made from, in order.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    panels = []
    for lg, log in zip(ident.logs, logs, strict=True):
        for fit in (lg.force, lg.current):
            if fit is not None:
                panels.append(("fo", log, fit))
        if lg.capstan is not None:
            panels.append(("cap", log, lg.capstan))
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 3 * len(panels)), squeeze=False)
    for (kind, log, fit), ax in zip(panels, axes[:, 0], strict=True):
        if kind == "fo":
            plot_first_order_fit(log.time, log[fit.output], fit, ax=ax)
        else:
            plot_hysteresis_fit(fit, ax=ax)
    fig.tight_layout()
    return fig
