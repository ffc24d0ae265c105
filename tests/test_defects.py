"""Regression tests for defects found when tsmdob was tried as a new user would."""

import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tsmdob
from tsmdob.cli import main
from tsmdob.params import dumps_toml
from tsmdob.scenario import ConfigError, load_scenario
from tsmdob.sim import PI, PIDOB, simulate

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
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


def test_a_misspelt_table_is_refused_with_a_preset_plant(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\n[refrence]\nkind = "step"\namplitude = 1.0\n')
    with pytest.raises(ConfigError, match=r"unknown table \[refrence\]"):
        load_scenario(path)


def test_one_diverging_controller_leaves_the_others_results(tmp_path, capsys):
    # the dynamic coupling under Table 4's PI diverges (README); open loop does not
    path = tmp_path / "d.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\ncoupling = "dynamic"\ncontroller = ["open_loop", "pi"]\n'
                    'duration_s = 0.05\n[reference]\nkind = "step"\namplitude = 1.0\n')
    out = tmp_path / "o"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pi diverged at t = " in err and "open_loop are written" in err
    assert (out / "open_loop.csv").exists() and not (out / "pi.csv").exists()


def test_paths_that_are_not_config_files_give_one_line_errors(tmp_path, capsys):
    assert main(["model", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    binary = tmp_path / "b.toml"
    binary.write_bytes(bytes(range(256)))
    assert main(["model", str(binary)]) == 2
    assert str(binary) in capsys.readouterr().err
    afile = tmp_path / "taken"
    afile.write_text("x")
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\nduration_s = 0.002\n')
    assert main(["simulate", str(path), "--out", str(afile)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_extreme_parameter_values_are_refused_by_name(tmp_path, capsys):
    import dataclasses

    with pytest.raises(ValueError, match=r"motor.resistance_ohm must be at most 1e\+30 in magnitude"):
        dataclasses.replace(REAL.motor, resistance_ohm=1e308)


@pytest.mark.parametrize("kwargs,match", [
    ({"duration_s": 0.01, "step_s": 0.006}, r"duration_s must be a whole number of steps"),
    ({"duration_s": 0.001, "output_dt_s": 0.01}, r"output_dt_s must be <= duration_s"),
    ({"force_tol_N": 0.0}, r"force_tol_N must be > 0"),
    ({"force_tol_N": -1.0}, r"force_tol_N must be > 0"),
    ({"force_tol_N": math.nan}, r"force_tol_N"),
])
def test_run_settings_are_validated(kwargs, match):
    args = {"duration_s": 0.001, **kwargs}
    with pytest.raises(ValueError, match=match):
        simulate(REAL, "pi", 1.0, **args)


def test_wrong_argument_types_are_named():
    with pytest.raises(ValueError, match="nominal must be a TSMParams"):
        PIDOB.from_params(None)
    with pytest.raises(ValueError, match="preset must be one of"):
        tsmdob.load_preset([])


def test_a_scalar_reference_function_works():
    scalar = simulate(REAL, PI.from_params(NOM), lambda t: 2.0 + math.sin(100.0 * t), 0.002)
    vector = simulate(REAL, PI.from_params(NOM), lambda t: 2.0 + np.sin(100.0 * t), 0.002)
    np.testing.assert_array_equal(scalar.force, vector.force)
    with pytest.raises(ValueError, match="must give one number per time point"):
        simulate(REAL, "pi", lambda t: "five", 0.001)


def test_the_designed_on_plant_is_printed(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\nduration_s = 0.002\ncontroller = "pi"\n')
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 0
    assert 'designed on: the plant itself (lee2025-real; simulation.nominal = "self")' in capsys.readouterr().out


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_any_string_round_trips_through_the_toml_writer(text):
    assert tomllib.loads(dumps_toml({"t": {"s": text}}))["t"]["s"] == text
