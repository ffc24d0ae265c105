"""Figures: what a reader needs is on them (labels, the force-tension relation, a zoom
where the limit cycle is a solid band), and plot functions return figures."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import tsmdob  # noqa: E402
from tsmdob.plots import figure4  # noqa: E402
from tsmdob.sim import PI, PIDOB, Step, simulate  # noqa: E402

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def test_figure4_labels_time_once_per_column_and_zooms_into_the_cycle():
    a = simulate(REAL, PI.from_params(NOM), Step(5.0), 0.33, step_s=1e-5)
    b = simulate(REAL, PIDOB.from_params(NOM), Step(5.0), 0.33, step_s=1e-5)
    fig = figure4(a, b)
    main_axes = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert len(main_axes) == 8
    labelled = [ax for ax in main_axes if ax.get_xlabel() == "time [s]"]
    assert len(labelled) == 2  # the bottom row only
    texts = [t.get_text() for ax in main_axes for t in ax.texts]
    assert texts.count("F_ext = (rho_r / h) T_out") == 2
    insets = [c for ax in main_axes for c in ax.child_axes]
    assert len(insets) == 2 and all(ax.get_xlim() == (0.30, 0.32) for ax in insets)


def test_sweep_plots_return_figures_with_labels_on_every_panel(tmp_path):
    from tsmdob.sweep import sweep_plots

    rng = np.random.default_rng(0)
    df = pd.DataFrame({"param_efficiency": rng.uniform(0.5, 0.7, 20), "param_gear_ratio": rng.uniform(20, 30, 20),
                       "pi_status": "ok", "pi_rms_error_N": rng.uniform(0.05, 0.1, 20),
                       "pi_dob_status": "ok", "pi_dob_rms_error_N": rng.uniform(0.5, 1.0, 20)})
    cdf, par, paths = sweep_plots(df, tmp_path)
    assert {p.name for p in paths} == {"cdf_rms_error.png", "error_vs_parameters.png"}
    panels = [ax for ax in par.axes if ax.get_visible()]
    assert len(panels) == 2
    for ax in panels:
        assert ax.get_ylabel() == "rms error [N]" and ax.get_legend() is not None
        assert len(ax.xaxis.get_major_locator()()) <= 6  # few enough ticks not to overlap
    assert sweep_plots(df)[2] == []  # figures only, nothing written
