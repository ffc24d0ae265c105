"""The figures of ``tsmdob analyze --plots``: S_DOB and T_DOB over plants of the set, and the
root locus of delta(s; tau) against tau (the curves come from
:func:`tsmdob.robust.analyze.analysis_curves`)."""

from __future__ import annotations

__all__ = ["analysis_plots", "analysis_figures"]


def analysis_figures(curves):
    """(Bode figure, root-locus figure) of an :class:`~tsmdob.robust.analyze.AnalysisCurves`."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for S, T in zip(curves.S_dB, curves.T_dB, strict=True):
        for ax, mag in zip(axes, (S, T), strict=True):
            ax.semilogx(curves.w, mag, lw=0.6, color="C0", alpha=0.6)
    axes[0].set_ylabel("|S_DOB| [dB]")
    axes[1].set_ylabel("|T_DOB| [dB]")
    axes[1].set_xlabel("frequency [rad/s]")
    for ax in axes:
        ax.grid(True, which="both", lw=0.3)
    fig.suptitle(f"S_DOB and T_DOB over {curves.samples} plants of the set, tau = {curves.tau_s} s")
    fig.tight_layout()

    fig2, ax = plt.subplots(figsize=(6, 5))
    for label, pts in curves.roots.items():
        ax.plot(pts.real.ravel(), pts.imag.ravel(), ".", ms=2, label=f"{label} plant")
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xscale("symlog", linthresh=10)
    ax.set_xlabel("Re s [rad/s]")
    ax.set_ylabel("Im s [rad/s]")
    ax.set_title("roots of delta(s; tau), tau from 1e-5 to 0.1 s")
    ax.legend()
    fig2.tight_layout()
    return fig, fig2


def analysis_plots(result, out_dir, samples=30, seed=0, *, overwrite: bool = False):
    """Bode plots of S_DOB and T_DOB over ``samples`` plants drawn from an
    :class:`~tsmdob.robust.analyze.AnalysisResult`'s coefficient box, and the root locus of
    delta(s; tau) against tau, saved as ``bode_dob.png`` and ``root_locus_tau.png`` in
    ``out_dir`` (a folder, refused if it holds another run's outputs unless ``overwrite``,
    or an open :class:`tsmdob.outputs.OutputFolder`). Returns the paths written."""
    import matplotlib.pyplot as plt

    from ..outputs import staged
    from ..robust.analyze import analysis_curves

    with staged(out_dir, option="--plots", overwrite=overwrite, command="analyze --plots") as out:
        for fig, name in zip(analysis_figures(analysis_curves(result, samples, seed)),
                             ("bode_dob.png", "root_locus_tau.png"), strict=True):
            fig.savefig(out.path / name, dpi=110)
            plt.close(fig)
    return out.files
