"""Engine paths (tsmdob.sim.paths): defaults, validation, and what a sweep runs and prints."""

import numpy as np
import pytest

from tsmdob.sim.paths import DEFAULT_RTOL, describe_engine, engine_kwargs, resolve_engine
from tsmdob.sweep import sweep
from tsmdob.sweep.store import read_spec


def test_the_adaptive_default_scales_with_the_reference():
    eng = resolve_engine({}, "stall", 8.0)
    assert eng["engine"] == "adaptive" and eng["error_tol_N"] == pytest.approx(DEFAULT_RTOL * 8.0)
    kw = engine_kwargs(eng, "stall")
    assert kw["adaptive"] is True and kw["coupling"] == "stall" and kw["max_step_s"] >= kw["step_s"]
    assert "adaptive steps" in describe_engine(eng, "stall")


def test_the_reduced_path_runs_the_reduced_model_of_the_coupling():
    eng = resolve_engine({"engine": "reduced"}, "stall", 8.0)
    assert engine_kwargs(eng, "stall") == {"coupling": "stall_reduced", "step_s": eng["step_s"]}
    with pytest.raises(ValueError, match="'dynamic' has no reduced model"):
        resolve_engine({"engine": "reduced"}, "dynamic", 8.0)


@pytest.mark.parametrize("opts, field", [
    ({"engine": "fast"}, "sweep.engine"),
    ({"engine": "fixed", "error_tol_N": 1e-3}, "sweep.error_tol_N"),
    ({"engine": "adaptive", "error_tol_N": -1.0}, "sweep.error_tol_N"),
    ({"engine": "adaptive", "step_s": 1e-5, "max_step_s": 1e-6}, "sweep.max_step_s"),
    ({"engine": "fixed", "step_s": 0.0}, "sweep.step_s"),
])
def test_bad_paths_are_refused_by_name(opts, field):
    with pytest.raises(ValueError, match=field):
        resolve_engine(opts, "stall", 8.0)


def test_a_sweep_says_which_path_it_took_and_stores_it(tmp_path):
    lines = []
    df = sweep(None, 1, out_dir=tmp_path / "s", workers=1, engine="reduced", chunk_size=1, echo=lines.append)
    assert any(line.startswith("engine: reduced plant 'stall_reduced'") for line in lines)
    assert np.isfinite(df["pi_rms_error_N"]).all()
    spec = read_spec(tmp_path / "s")
    assert spec["engine"] == "reduced" and spec["step_s"] > 0


def test_a_scenario_runs_adaptive_from_its_toml_table():
    from tsmdob.scenario import scenario_from_dict, scenario_to_dict
    from tsmdob.scenario.config import ConfigError
    from tsmdob.scenario.runner import run_controllers

    data = {"simulation": {"controller": "pi", "plant": "lee2025-real", "nominal": "lee2025-nominal",
                           "duration_s": 0.02, "adaptive": True, "error_tol_N": 1e-3}}
    s = scenario_from_dict(data)
    assert s.adaptive and scenario_from_dict(scenario_to_dict(s)) == s
    results, _ = run_controllers(s)
    assert results["pi"].meta["adaptive"] and results["pi"].meta["steps"] < 20_000
    with pytest.raises(ConfigError, match="simulation.error_tol_N"):
        scenario_from_dict({"simulation": {**data["simulation"], "error_tol_N": 0.0}})


def test_the_engine_line_says_when_its_accuracy_was_measured_at_another_step():
    # the measured accuracy is of the path's default step: a run at another step must not borrow it silently
    default = resolve_engine({"engine": "fixed"}, "stall", 5.0)
    coarse = resolve_engine({"engine": "fixed", "step_s": 2e-6}, "stall", 5.0)
    assert "not measured at this step" not in describe_engine(default, "stall")
    assert "not measured at this step; at the path's default 1 us" in describe_engine(coarse, "stall")
