"""Sweeps: identical under serial, process pool and Dask; resumable; failures kept."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

import tsmdob
from tsmdob.cli import main
from tsmdob.scenario import paper_scenario
from tsmdob.sim import Step
from tsmdob.sweep import load_sweep, replay, summarize, sweep

pytest.importorskip("pyarrow")


def _scenario(duration=0.01, kp=None):
    s = dataclasses.replace(paper_scenario(), duration_s=duration, reference=Step(5.0))
    if kp is not None:
        s = dataclasses.replace(s, params=s.params.replace(
            controller=dataclasses.replace(s.params.controller, proportional_gain_V_per_N=kp)))
    return s


def _table(df):
    return df.drop(columns=[c for c in df.columns if c == "chunk"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return sweep(_scenario(), 6, out_dir=out, workers=1, seed=3, chunk_size=2, echo=lambda *a: None)


@pytest.mark.slow
def test_serial_process_pool_and_dask_agree(serial, tmp_path):
    pool = sweep(_scenario(), 6, out_dir=tmp_path / "pool", workers=2, seed=3, chunk_size=2)
    pd.testing.assert_frame_equal(_table(serial), _table(pool))
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        dk = sweep(_scenario(), 6, out_dir=tmp_path / "dask", seed=3, chunk_size=2, scheduler=client)
    pd.testing.assert_frame_equal(_table(serial), _table(dk))
    assert len(serial) == 6 and list(serial["sample_id"]) == list(range(6))
    assert (serial["pi_status"] == "ok").all()
    # seeds differ per sample, parameters too
    assert serial["seed"].nunique() == 6 and serial["param_efficiency"].nunique() == 6


def test_interrupted_sweep_resumes_to_the_same_rows(serial, tmp_path):
    out = tmp_path / "r"
    sweep(_scenario(), 6, out_dir=out, workers=1, seed=3, chunk_size=2, stop_after_chunks=1)
    # an unfinished sweep is kept beside the target, never in it
    assert not out.exists() and len(load_sweep(tmp_path / ".r.partial")) == 2
    with pytest.raises(ValueError, match="unfinished run is kept"):
        sweep(_scenario(), 6, out_dir=out, workers=1, seed=3, chunk_size=2)
    with pytest.raises(ValueError, match="other settings"):
        sweep(_scenario(), 6, out_dir=out, workers=1, seed=4, chunk_size=2, resume=True)
    done = sweep(_scenario(), 6, out_dir=out, workers=1, seed=3, chunk_size=2, resume=True)
    pd.testing.assert_frame_equal(_table(done), _table(serial))
    assert not list(out.glob(".*tmp")) and [p.name for p in tmp_path.iterdir()] == ["r"]


def test_diverging_samples_are_recorded_not_fatal(tmp_path):
    df = sweep(_scenario(0.02, kp=50.0), 2, out_dir=tmp_path / "d", workers=1, chunk_size=1)
    assert (df["pi_status"] == "diverged").all()
    assert df["pi_message"].str.contains("simulation stopped").all()
    assert df["pi_rms_error_N"].isna().all()
    assert "diverged: PI 2" in summarize(df)


def test_latin_hypercube_stratifies(tmp_path):
    df = sweep(_scenario(0.002), 8, out_dir=tmp_path / "l", workers=1, method="lhs", chunk_size=4)
    unc = tsmdob.robust.PhysicalUncertainty.around(tsmdob.load_preset("lee2025-real"),
                                                   tsmdob.load_preset("lee2025-nominal"))
    lo, hi = unc.bounds("efficiency")
    strata = np.floor((df["param_efficiency"] - lo) / (hi - lo) * 8).astype(int)
    assert sorted(strata) == list(range(8))


def test_replay_reproduces_recorded_metrics(serial, tmp_path):
    out = tmp_path / "rp"
    sweep(_scenario(), 6, out_dir=out, workers=1, seed=3, chunk_size=2)
    metrics, row = replay(out, 4, echo=lambda *a: None)
    for key in ("pi", "pi_dob"):
        assert metrics[key]["rms_error_N"] == pytest.approx(row[f"{key}_rms_error_N"], rel=1e-12)
        assert metrics[key]["peak_current_A"] == pytest.approx(row[f"{key}_peak_current_A"], rel=1e-12)
    assert (out / "replay-4.png").exists()
    with pytest.raises(ValueError, match="sample_id 99 is not in the sweep"):
        replay(out, 99)


def test_cli_sweep_and_bad_config(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\nduration_s = 0.003\n'
                   '[reference]\nkind = "step"\namplitude = 5.0\n[sweep]\nmargin = 0.05\nchunk_size = 2\n')
    out = tmp_path / "o"
    assert main(["sweep", str(cfg), "--samples", "3", "--workers", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "share of samples where PI+DOB" in text
    assert {"summary.txt", "cdf_rms_error.png", "error_vs_parameters.png", "sweep.json"} <= {
        p.name for p in out.iterdir()}
    assert main(["sweep", "replay", str(out), "1"]) == 0
    bad = tmp_path / "b.toml"
    bad.write_text('[simulation]\nplant = "lee2025-real"\n[sweep]\nmargins = 0.1\n')
    assert main(["sweep", str(bad), "--samples", "2", "--out", str(tmp_path / "x")]) == 2
    assert "unknown key sweep.margins" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
