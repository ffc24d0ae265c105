"""tsmdob compare: the three tests' metrics against closed forms, common random numbers,
resume, and the command line."""

import json

import numpy as np
import pytest

from tsmdob.cli import main
from tsmdob.scenario import paper_scenario
from tsmdob.sim import simulate
from tsmdob.sweep.compare import (
    COMPARE_DEFAULTS,
    TESTS,
    compare,
    compare_summary,
    format_compare,
    inputs_for,
    metrics_for,
)
from tsmdob.sweep.sampling import draw_samples, sample_plant
from tsmdob.sweep.store import read_spec

SETTINGS = {**COMPARE_DEFAULTS, "hold_N": 5.0}


def test_hold_metrics_against_closed_forms():
    # a sine of amplitude A at f Hz before the step, a deviation bump of height D after it
    t = np.arange(0.0, SETTINGS["hold_duration_s"], 1e-5)
    A, f, D = 0.03, 250.0, 0.4
    r = np.full_like(t, 5.0)
    force = r + A * np.sin(2 * np.pi * f * t) + D * np.exp(-((t - 0.6) / 0.01) ** 2)
    m = metrics_for("disturbance", t, r, force, np.zeros_like(t), np.zeros_like(t), SETTINGS)
    # sampled sine: half its peak-to-peak is A to within the sampling of the crest (f t_s)
    assert m["limit_cycle_amplitude_N"] == pytest.approx(A, rel=1e-3)
    # 0.25 s window: spectral resolution 4 Hz
    assert m["limit_cycle_frequency_Hz"] == pytest.approx(f, abs=4.0)
    assert m["peak_deviation_N"] == pytest.approx(D + A, abs=A)
    assert m["peak_deviation_N"] > D - A


def test_noise_and_tracking_metrics_against_closed_forms():
    t = np.arange(0.0, SETTINGS["noise_duration_s"], 1e-5)
    u = 2.0 + 0.1 * (-1.0) ** np.floor(40 * t + 0.5)  # 20 Hz square wave: std 0.1 over whole periods
    r = np.full_like(t, 5.0)
    m = metrics_for("noise", t, r, r + 0.01, u, np.zeros_like(t), SETTINGS)
    assert m["voltage_noise_V"] == pytest.approx(0.1, rel=1e-3)
    assert m["noise_rms_error_N"] == pytest.approx(0.01, rel=1e-12)
    m = metrics_for("tracking", t, r, r - 0.2 * np.sin(2 * np.pi * 10 * t), u, -3 * np.ones_like(t), SETTINGS)
    # rms of a sine over whole periods: amplitude / sqrt(2)
    assert m["rms_error_N"] == pytest.approx(0.2 / np.sqrt(2), rel=1e-4)
    assert m["max_error_N"] == pytest.approx(0.2, rel=1e-6)
    assert m["peak_current_A"] == 3.0


def test_sensor_noise_is_held_at_its_rate_with_its_std():
    s = paper_scenario()
    _, T, dist = inputs_for(s, SETTINGS, "noise", seed=3)
    t = np.arange(0.0, T, 1e-6)
    v = dist.measurement(t)
    held = np.floor(t * SETTINGS["noise_rate_Hz"])
    # constant within each sensor period
    assert np.all(np.diff(v)[np.diff(held) == 0] == 0.0)
    per = v[np.r_[True, np.diff(held) > 0]]
    n = per.size
    # the sample std of n normal draws has standard error std / sqrt(2 (n - 1)); 5 of them
    assert np.std(per) == pytest.approx(SETTINGS["noise_std_N"], abs=5 * SETTINGS["noise_std_N"] / np.sqrt(2 * n))
    # the same seed, the same sequence (common random numbers)
    assert np.array_equal(v, inputs_for(s, SETTINGS, "noise", seed=3)[2].measurement(t))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp") / "run"
    df = compare(None, ("pi", "p_dob"), samples=2, out_dir=out, workers=1, step_s=1e-5, chunk_size=1)
    return out, df


def test_rows_are_tidy_and_plants_common(small):
    out, df = small
    assert len(df) == 2 * len(TESTS) * 2
    assert set(df["test"]) == set(TESTS) and set(df["controller"]) == {"pi", "p_dob"}
    params = [c for c in df.columns if c.startswith("param_")]
    for _, g in df.groupby("sample_id"):
        assert (g[params].nunique() == 1).all()  # every controller and test saw the same plant
    assert read_spec(out)["kind"] == "compare"


def test_a_row_is_the_run_of_its_drawn_plant(small):
    out, df = small
    spec = read_spec(out)
    s = paper_scenario()
    (i, vals, _), = draw_samples(spec, [1])
    ref, T, dist = inputs_for(s, spec["compare"], "disturbance")
    ctrl = s.replace_controller(("p_dob",)).controllers()["p_dob"]
    res = simulate(sample_plant(s.params, vals), ctrl, ref, T, step_s=1e-5, output_dt_s=s.output_dt_s,
                   disturbance=dist)
    want = metrics_for("disturbance", res.time, res.reference, res.force, res.voltage, res.current,
                        spec["compare"])
    row = df[(df.sample_id == 1) & (df.test == "disturbance") & (df.controller == "p_dob")].iloc[0]
    for k, val in want.items():
        assert row[k] == pytest.approx(val, rel=1e-12)
    # the step of d shows: the deviation after it exceeds the residual cycle before it
    assert row["peak_deviation_N"] > 2 * row["limit_cycle_amplitude_N"]


def test_resume_finishes_without_duplicates(small, tmp_path):
    _, full = small
    out = tmp_path / "part"
    compare(None, ("pi", "p_dob"), samples=2, out_dir=out, workers=1, step_s=1e-5, chunk_size=1,
            stop_after_chunks=1)
    df = compare(None, ("pi", "p_dob"), samples=2, out_dir=out, workers=1, step_s=1e-5, chunk_size=1,
                 resume=True)
    key = ["sample_id", "test", "controller"]
    a, b = (x.sort_values(key).reset_index(drop=True) for x in (df, full))
    assert a[key].equals(b[key])
    assert np.array_equal(a["rms_error_N"].to_numpy(), b["rms_error_N"].to_numpy(), equal_nan=True)


def test_summary_table_is_the_rows_statistics(small):
    _, df = small
    table = compare_summary(df)
    x = df.loc[(df.controller == "pi") & (df.test == "tracking"), "rms_error_N"].to_numpy()
    assert table.loc["pi", ("rms error [N]", "worst")] == x.max()
    assert table.loc["pi", ("rms error [N]", "median")] == pytest.approx(np.median(x))
    text = format_compare(table, 2)
    assert "| PI |" in text and "| P+DOB |" in text


def test_bad_input_is_named(tmp_path):
    with pytest.raises(ValueError, match="compare.controllers.*nope"):
        compare(None, ("pi", "nope"), samples=1, out_dir=tmp_path / "a")
    with pytest.raises(ValueError, match="open_loop"):
        compare(None, ("open_loop",), samples=1, out_dir=tmp_path / "b")
    cfg = tmp_path / "c.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\n[reference]\nkind = "step"\namplitude = 1.0\n'
                   '[compare]\nhold_n = 2.0\n')
    with pytest.raises(ValueError, match="compare.hold_n"):
        compare(cfg, ("pi",), samples=1, out_dir=tmp_path / "d")
    cfg.write_text('[simulation]\nplant = "lee2025-real"\n[reference]\nkind = "step"\namplitude = 1.0\n'
                   '[compare]\ndisturbance_time_s = 2.0\n')
    with pytest.raises(ValueError, match="disturbance_time_s < hold_duration_s"):
        compare(cfg, ("pi",), samples=1, out_dir=tmp_path / "e")
    assert not (tmp_path / "e").exists()  # nothing written before the settings are valid


def test_cli_writes_table_and_figures(tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["compare", "--samples", "1", "--controllers", "pi", "--workers", "1", "--step", "1e-5",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| PI |" in text
    for name in ("summary.md", "summary.csv", "compare_cdf.png", "trace_tracking.png", "trace_disturbance.png",
                 "trace_noise.png"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "sweep.json").read_text())["samples"] == 1
    assert main(["compare", "--controllers", "bogus", "--out", str(tmp_path / "x")]) == 2
    assert "bogus" in capsys.readouterr().err
