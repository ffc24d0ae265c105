"""``tsmdob identify`` end to end: logs in, JSON and a parameter TOML out that the other
commands take; --plan; errors as one line before any work."""

import json

import numpy as np
import pytest
from synthetic_logs import NOISE, noisy

from tsmdob import params as P
from tsmdob.cli import main
from tsmdob.control import stretch_inductance_H
from tsmdob.identify import read_log, write_log
from tsmdob.scenario import load_scenario
from tsmdob.sweep.sampling import uncertainty_set


@pytest.fixture(scope="module")
def logs(tmp_path_factory, staircase_run, pull_release_run):
    d = tmp_path_factory.mktemp("rig")
    stairs = write_log(noisy(staircase_run, ["voltage_V", "current_A", "force_N"], NOISE, seed=7), d / "stairs.csv")
    pull = write_log(noisy(pull_release_run, ["tension_in_N", "force_N", "proximal_displacement_m"], NOISE, seed=8),
                     d / "pull.csv")
    return stairs, pull


def _run(capsys, argv):
    rc = main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_identify_json_out_and_model(logs, truth, tmp_path, capsys):
    stairs, pull = logs
    base = tmp_path / "base.toml"
    P.save_config(truth.replace(name="base"), base)  # the rig's known fields; the logs give the rest
    out, scen = tmp_path / "identified.toml", tmp_path / "scenario.toml"
    rc, text, err = _run(capsys, ["identify", str(stairs), str(pull), "--config", str(base), "--json",
                                  "--out", str(out), "--scenario", str(scen)])
    assert rc == 0, err
    data = json.loads(text)
    for key in ("lambda", "effective_stiffness_N_per_m", "backlash_m", "beta0", "alpha1", "alpha0"):
        assert key in data and key in data["intervals"] and key in data["box"]
        lo, hi = data["intervals"][key]
        assert lo <= data[key] <= hi
    assert set(data["rms_residual"]) == {str(stairs), str(pull)}
    assert data["rms_residual"][str(stairs)]["force_N"] < 5 * NOISE["force_N"]
    # truth of the synthetic logs: lambda = mu l / r, beta_0 of (17)
    assert data["lambda"] == pytest.approx(truth.friction_exponent, rel=0.02)
    assert data["beta0"] == pytest.approx(truth.beta0, rel=0.02)
    assert data["alpha0"] == truth.motor.resistance_ohm

    p = P.load_config(out)  # a plain parameter file
    assert p.friction.coulomb_coefficient == pytest.approx(0.12, rel=0.02)
    assert p.motor.efficiency == pytest.approx(0.58, rel=0.03)
    # compliance_aware: L_a + L_s of the written parameters is the fitted alpha_1
    assert p.motor.inductance_H + stretch_inductance_H(p) == pytest.approx(data["alpha1"], rel=1e-9)
    rc, text, err = _run(capsys, ["model", str(out), "--json"])
    assert rc == 0, err
    model = json.loads(text)
    assert model["lambda"] == pytest.approx(data["lambda"], rel=1e-12)
    assert model["beta0"] == pytest.approx(data["beta0"], rel=1e-12)
    assert model["effective_stiffness_N_per_m"] == pytest.approx(data["effective_stiffness_N_per_m"], rel=1e-9)

    s = load_scenario(scen)  # the plant and the [uncertainty] box
    unc = uncertainty_set(s, margin=0.1)
    lo, hi = unc.bounds("coulomb_coefficient")
    assert lo == pytest.approx(data["box"]["lambda"][0] / p.route.wrap_rad, rel=1e-12)
    assert hi == pytest.approx(data["box"]["lambda"][1] / p.route.wrap_rad, rel=1e-12)
    b_lo, b_hi = unc.beta0_bounds()
    assert b_lo <= data["box"]["beta0"][0] and data["box"]["beta0"][1] <= b_hi * (1 + 1e-12)


def test_model_first_order_maps_alpha1_to_the_inductance(logs, truth, tmp_path, capsys):
    out = tmp_path / "fo.toml"
    rc, text, err = _run(capsys, ["identify", str(logs[0]), "--json", "--model", "first_order", "--out", str(out),
                                  "--resistance", "2.9"])
    assert rc == 0, err
    assert P.load_config(out).motor.inductance_H == pytest.approx(json.loads(text)["alpha1"], rel=1e-12)


def test_plan_writes_a_replayable_csv(tmp_path, capsys):
    out = tmp_path / "chirp.csv"
    rc, text, err = _run(capsys, ["identify", "--plan", "chirp", "--out", str(out), "--duration", "0.01",
                                  "--voltage-limit", "3"])
    assert rc == 0, err
    log = read_log(out)
    assert list(log.columns) == ["time_s", "voltage_V"] and log["voltage_V"].max() <= 3.0
    assert np.diff(log.time).min() == pytest.approx(5e-5)


@pytest.mark.parametrize("argv, match", [
    (["identify"], "needs at least one LOG.csv"),
    (["identify", "LOG", "--out", "x.txt"], "--out must end in .toml"),
    (["identify", "LOG", "--out", "nodir/x.toml"], "does not exist"),
    (["identify", "--plan", "prbs", "--out", "p.toml"], "--out must end in .csv"),
])
def test_errors_are_one_line_and_come_before_any_work(argv, match, logs, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = [str(logs[0]) if a == "LOG" else a for a in argv]
    rc, text, err = _run(capsys, argv)
    assert rc == 2 and match in err and err.count("\n") == 1
    assert not list(tmp_path.iterdir())  # nothing written


def test_a_log_with_an_unknown_column_or_nothing_to_fit(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,voltage_V,forcе_N\n" + "".join(f"{k},{k},{k}\n" for k in range(30)))
    rc, _, err = _run(capsys, ["identify", str(bad)])
    assert rc == 2 and "unknown column 'forcе_N'" in err
    only = write_log({"time_s": np.arange(30.0), "tension_out_N": np.ones(30)}, tmp_path / "only.csv")
    rc, _, err = _run(capsys, ["identify", str(only)])
    assert rc == 2 and "nothing to identify" in err and "'voltage_V' with 'force_N'" in err
