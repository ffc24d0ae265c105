"""Regression tests for the defects of issue 28 ("what a newcomer trusts")."""

import re
from pathlib import Path

import pytest

from tsmdob.cli import main

ROOT = Path(__file__).resolve().parents[1]
SWEEP_CFG = ('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\nduration_s = 0.002\n'
             '[reference]\nkind = "step"\namplitude = 5.0\n[sweep]\nchunk_size = 1\n')


def _cfg(tmp_path, text=SWEEP_CFG, name="s.toml"):
    cfg = tmp_path / name
    cfg.write_text(text)
    return cfg


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A finished two-sample sweep made by the command line, in <tmp>/sw."""
    where = tmp_path_factory.mktemp("sweep")
    assert main(["sweep", str(_cfg(where)), "--samples", "2", "--workers", "1", "--out", str(where / "sw")]) == 0
    return where


def test_the_documented_read_parquet_line_reads_a_sweep(swept, monkeypatch):
    """Defect 1: the tutorial's line pd.read_parquet("sw/data") reads the sweep (figures beside it)."""
    text = (ROOT / "docs" / "tutorials" / "sweeps.md").read_text()
    block = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "read_parquet" in b)
    assert (swept / "sw" / "cdf_rms_error.png").exists()
    monkeypatch.chdir(swept)
    ns = {}
    exec(block, ns)
    assert sorted(ns["df"]["sample_id"]) == [0, 1]
    dask_line = re.search(r"dask\.dataframe\.read_parquet\(\"([^\"]+)\"\)", block).group(1)
    import dask.dataframe as dd

    assert sorted(dd.read_parquet(dask_line).compute()["sample_id"]) == [0, 1]
    readme = (ROOT / "README.md").read_text()
    assert 'pandas.read_parquet("tsmdob-sweep/data")' in readme


def test_replay_reads_the_data_subfolder(swept, capsys):
    assert main(["sweep", "replay", str(swept / "sw"), "1"]) == 0
    assert "recorded" in capsys.readouterr().out
