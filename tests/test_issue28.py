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


SIM_CFG = ('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\ncontroller = {c}\n'
           'duration_s = 0.002\n[reference]\nkind = "step"\namplitude = 5.0\n')


def _entries(folder):
    return sorted(p.name for p in folder.iterdir())


def test_a_reused_out_folder_is_refused_then_replaced_with_overwrite(tmp_path, capsys):
    """Defect 2: stale files of an older run stayed and were listed as written."""
    out = tmp_path / "o"
    two = _cfg(tmp_path, SIM_CFG.format(c='["pi", "p_dob"]'), "two.toml")
    one = _cfg(tmp_path, SIM_CFG.format(c='"pi"'), "one.toml")
    assert main(["simulate", str(two), "--out", str(out)]) == 0
    assert "p_dob.csv" in _entries(out)
    capsys.readouterr()
    assert main(["simulate", str(one), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(out) in err and "--overwrite" in err and "p_dob.csv" in err
    assert "p_dob.csv" in _entries(out)  # refused: left as it was
    assert main(["simulate", str(one), "--out", str(out), "--overwrite"]) == 0
    printed = capsys.readouterr().out
    assert "p_dob.csv" not in _entries(out)
    wrote = next(line for line in printed.splitlines() if line.startswith("wrote "))
    assert "p_dob" not in wrote and "pi.csv" in wrote and "metrics.json" in wrote
    assert _entries(tmp_path) == ["o", "one.toml", "two.toml"]  # no temporary folder left


def test_overwrite_never_clears_a_folder_tsmdob_did_not_write(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"'))
    assert main(["simulate", str(cfg), "--out", str(mine), "--overwrite"]) == 2
    assert "did not write" in capsys.readouterr().err
    assert _entries(mine) == ["notes.txt"]


def test_ctrl_c_during_reproduce_leaves_no_partial_folder(tmp_path, monkeypatch, capsys):
    """Defect 2: Ctrl-C left pi.csv and pi_dob.csv.tmp and no metrics."""
    import tsmdob.scenario.runner as runner

    def interrupted(out_dir, results, metrics):
        (out_dir / "pi.csv").write_text("half")
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "run_controllers", lambda s: ({"pi": None}, {"pi": {"status": "ok"}}))
    monkeypatch.setattr(runner, "write_outputs", interrupted)
    assert main(["reproduce", "--out", str(tmp_path / "r")]) == 130
    assert _entries(tmp_path) == []


def test_a_failed_sweep_or_compare_leaves_no_folder(tmp_path, capsys):
    """Defect 2: a failing sweep left a folder holding only sweep.json."""
    cfg = _cfg(tmp_path, SWEEP_CFG + "[sampling]\nsample_time_s = 1e-4\n")
    assert main(["sweep", str(cfg), "--samples", "2", "--workers", "1", "--out", str(tmp_path / "sw")]) == 2
    assert "remove [sampling]" in capsys.readouterr().err
    assert main(["compare", str(cfg), "--samples", "2", "--workers", "1", "--out", str(tmp_path / "c")]) == 2
    assert _entries(tmp_path) == ["s.toml"]


def test_a_finished_sweep_folder_is_refused_and_replaced_with_overwrite(swept, capsys):
    cfg = swept / "s.toml"
    out = swept / "sw"
    assert main(["sweep", str(cfg), "--samples", "2", "--workers", "1", "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    (out / "stale.png").write_bytes(b"old")
    assert main(["sweep", str(cfg), "--samples", "2", "--workers", "1", "--out", str(out), "--overwrite"]) == 0
    wrote = [line for line in capsys.readouterr().out.splitlines() if line.startswith("wrote ")]
    assert len(wrote) == 1 and "summary.txt" in wrote[0] and "2 Parquet chunks in data/" in wrote[0]
    assert "stale.png" not in _entries(out)


def test_plan_does_not_overwrite_a_rig_log(tmp_path, capsys):
    """Defect 3: identify --plan --out victim.csv overwrote an existing log."""
    victim = tmp_path / "victim.csv"
    victim.write_text("time_s,voltage_V\n0,1\n")
    assert main(["identify", "--plan", "staircase", "--out", str(victim)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "already exists" in err and "--overwrite" in err
    assert victim.read_text() == "time_s,voltage_V\n0,1\n"
    assert main(["identify", "--plan", "staircase", "--out", str(victim), "--overwrite"]) == 0
    assert victim.read_text() != "time_s,voltage_V\n0,1\n"
    import tsmdob
    from tsmdob.identify import plan_excitation, write_log

    with pytest.raises(ValueError, match="already exists"):
        write_log(plan_excitation("staircase", tsmdob.load_preset("lee2025-real")), victim)


@pytest.mark.parametrize("argv", [["reproduce"], ["export-c", "CFG"], ["analyze", "--plots", "/proc/x/plots"]])
def test_an_unwritable_out_names_the_option_before_any_work(tmp_path, capsys, argv):
    """Defect 8: raw [Errno 2] for --out /proc/x, --plots and export-c --out."""
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"'))
    argv = [str(cfg) if a == "CFG" else a for a in argv]
    if "--plots" not in argv:
        argv += ["--out", "/proc/x/out"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert ("--plots '/proc/x/plots'" in err or "--out '/proc/x/out'" in err) and "cannot make a folder" in err


@pytest.mark.parametrize("argv", [["analyze", "--plots", "FILE"], ["export-c", "CFG", "--out", "FILE"]])
def test_an_out_that_is_a_file_is_refused(tmp_path, capsys, argv):
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"'))
    f = tmp_path / "f.txt"
    f.write_text("x")
    argv = [str(cfg) if a == "CFG" else str(f) if a == "FILE" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "is not a folder" in err and "Errno" not in err and f.read_text() == "x"


def test_pandas_and_pyarrow_come_with_a_plain_install():
    """Defect 4: `pip install .` left out pandas/pyarrow and the sweep failed after 20 s."""
    import tomllib

    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    names = {re.match(r"[A-Za-z0-9_.-]+", d).group(0).lower() for d in deps}
    assert {"pandas", "pyarrow"} <= names
    assert "'.[sweep]'" not in (ROOT / "README.md").read_text()
