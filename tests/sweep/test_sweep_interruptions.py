"""A sweep that is interrupted (a lost worker, Ctrl-C) keeps the chunks it finished, and
a resume names the setting that differs (defects found when tsmdob was tried as a new
user would; the rest of those tests are in tests/cli/test_cli_errors.py,
tests/scenario/test_scenario.py, tests/params/test_params_limits.py and
tests/sim/test_simulate_inputs.py)."""

import pytest

from tsmdob.cli import main

SWEEP_CFG = ('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\nduration_s = 0.002\n'
             '[reference]\nkind = "step"\namplitude = 5.0\n[sweep]\nchunk_size = 1\n')


def _sweep_cfg(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(SWEEP_CFG)
    return cfg


def _failing_after(monkeypatch, n, exc):
    import tsmdob.sweep.runner as runner

    real, calls = runner.run_chunk, []

    def run_chunk(spec, chunk, ids):
        calls.append(chunk)
        if len(calls) > n:
            raise exc
        return real(spec, chunk, ids)

    monkeypatch.setattr(runner, "run_chunk", run_chunk)


def test_a_serial_sweep_stores_each_chunk_as_it_is_computed(tmp_path, monkeypatch):
    _failing_after(monkeypatch, 1, RuntimeError("worker lost"))
    from tsmdob.sweep import sweep

    with pytest.raises(RuntimeError, match="worker lost"):
        sweep(_sweep_cfg(tmp_path), 3, out_dir=tmp_path / "o", workers=1)
    kept = tmp_path / ".o.partial" / "data"  # kept beside the target for --resume, not in it
    assert [p.name for p in sorted(kept.glob("chunk-*.parquet"))] == ["chunk-00000.parquet"]
    assert not (tmp_path / "o").exists()


def test_ctrl_c_keeps_finished_chunks_and_exits_130(tmp_path, monkeypatch, capsys):
    _failing_after(monkeypatch, 2, KeyboardInterrupt())
    out = tmp_path / "o"
    assert main(["sweep", str(_sweep_cfg(tmp_path)), "--samples", "4", "--workers", "1", "--out", str(out)]) == 130
    assert len(list((tmp_path / ".o.partial" / "data").glob("chunk-*.parquet"))) == 2
    printed = capsys.readouterr()
    assert "--resume" in printed.out and "Traceback" not in printed.err


def test_resume_names_the_setting_that_differs(tmp_path):
    from tsmdob.sweep import sweep

    cfg = _sweep_cfg(tmp_path)
    sweep(cfg, 2, out_dir=tmp_path / "o", workers=1, seed=3, stop_after_chunks=1)
    with pytest.raises(ValueError, match=r"seed: 3 there, 4 now"):
        sweep(cfg, 2, out_dir=tmp_path / "o", workers=1, seed=4, resume=True)
