"""tsmdob reproduce and tsmdob simulate from the command line; a misspelt table is refused even with a preset plant."""

import json

import numpy as np
import pytest

import tsmdob
from tsmdob.cli import main
from tsmdob.params import dumps_toml, params_to_dict
from tsmdob.scenario import ConfigError, load_scenario, paper_scenario, scenario_to_dict

METRIC_KEYS = {"rms_error_N", "max_error_N", "rms_deviation_from_nominal_N", "rms_voltage_V",
               "peak_current_A", "wall_time_s"}


def test_reproduce_writes_figure_metrics_and_csvs(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"figure4.png", "metrics.json", "pi.csv", "pi_dob.csv", ".tsmdob-run.json"}
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) == {"pi", "pi_dob"}
    for key in ("pi", "pi_dob"):
        assert METRIC_KEYS <= set(m[key])
        assert all(np.isfinite(m[key][k]) for k in METRIC_KEYS)
    printed = capsys.readouterr().out
    assert "rms_error_N" in printed and "pi_dob" in printed
    head = (out / "pi_dob.csv").read_text().splitlines()[0]
    assert head.startswith("time_s,reference_N,force_N,voltage_V,disturbance_estimate_V,current_A")
    rows = np.loadtxt(out / "pi.csv", delimiter=",", skiprows=1)
    e = rows[:, 1] - rows[:, 2]
    assert np.sqrt(np.mean(e**2)) == pytest.approx(m["pi"]["rms_error_N"], rel=1e-6)


def _scenario_file(tmp_path, mutate=lambda d: None):
    d = scenario_to_dict(paper_scenario())
    d["simulation"].update(duration_s=0.005, controller="pi_dob")
    d["reference"] = {"kind": "step", "amplitude": 5.0}
    mutate(d)
    path = tmp_path / "scn.toml"
    path.write_text(dumps_toml(d))
    return path


def test_simulate_config(tmp_path):
    path = _scenario_file(tmp_path)
    s = load_scenario(path)
    assert s.nominal == tsmdob.load_preset("lee2025-nominal")
    assert s.params == tsmdob.load_preset("lee2025-real")
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {"figure.png", "metrics.json", "pi_dob.csv", ".tsmdob-run.json"}


def test_simulate_config_with_preset_plant(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\ncontroller = "pi"\nduration_s = 0.002\n'
                    '[reference]\nkind = "ramp"\nfinal = 2.0\nend_s = 0.001\n')
    s = load_scenario(path)
    assert s.params == tsmdob.load_preset("lee2025-real") and s.nominal is None


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d["simulation"].update(controller="lqr"), r"simulation\.controller must be one of"),
    (lambda d: d["simulation"].update(durations=1.0), r"unknown key simulation\.durations"),
    (lambda d: d["simulation"].update(duration_s=-1.0), r"simulation\.duration_s must be > 0"),
    (lambda d: d["simulation"].update(nominal="paper"), r"preset must be one of"),
    (lambda d: d["reference"].update(kind="square"), r"reference\.kind must be one of"),
    (lambda d: d["motor"].update(resistance_ohm=0.0), r"motor\.resistance_ohm must be > 0"),
    (lambda d: d["simulation"].update(q_order=1, q_relative_degree=2),
     r"qfilter\.relative_degree must be <= order"),
])
def test_bad_scenarios_fail_before_simulating(tmp_path, mutate, match, capsys):
    path = _scenario_file(tmp_path, mutate)
    with pytest.raises(ConfigError, match=match):
        load_scenario(path)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    assert "scn.toml" in capsys.readouterr().err
    assert not out.exists()


def test_params_only_file_is_a_scenario_with_defaults(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(dumps_toml(params_to_dict(tsmdob.load_preset("lee2025-nominal"))))
    s = load_scenario(path)
    assert s.controller == "compare" and s.duration_s == 1.0


def test_a_misspelt_table_is_refused_with_a_preset_plant(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\n[refrence]\nkind = "step"\namplitude = 1.0\n')
    with pytest.raises(ConfigError, match=r"unknown table \[refrence\]"):
        load_scenario(path)
