"""compare and the design tool on the sampled-data loop (a scenario with [sampling]): the
rig structures that read the motor's encoder take part; each test's run is the sampled
loop's own (tsmdob.sim.sampled.simulate_sampled), with the sensor noise each test says."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tsmdob.scenario import load_scenario
from tsmdob.sim.result import SimulationError
from tsmdob.sim.sampled import simulate_sampled
from tsmdob.sweep.compare import COMPARE_DEFAULTS, compare, compare_settings, evaluate_controller, run_test

RIG = Path(__file__).parents[2] / "docs" / "examples" / "rig_cascade.toml"
#: the rig example with short tests at a 10 us engine step (these tests check what runs, not
#: the engine's accuracy)
SHORT = {"ramp_s": 0.01, "hold_duration_s": 0.06, "disturbance_time_s": 0.03, "noise_duration_s": 0.03}
STEP = {"coupling": "dynamic", "step_s": 1e-5}


@pytest.fixture(scope="module")
def rig():
    s = load_scenario(RIG)
    return dataclasses.replace(s, duration_s=0.04)


def _settings(scn, **over):
    return compare_settings({**COMPARE_DEFAULTS, **SHORT, **over}, scn)


def _direct(scn, test_settings, ref, T, **kw):
    """The sampled loop run directly, and its rms of F_ext - r over the run (numpy)."""
    res = simulate_sampled(scn.params, scn.controllers()["cascade_pi"], ref, T, settings=test_settings,
                           coupling="dynamic", step_s=STEP["step_s"], output_dt_s=scn.output_dt_s,
                           nominal=scn.nominal, **kw)
    c = res.channels
    return res, float(np.sqrt(np.mean((c["force"] - c["reference"]) ** 2)))


def test_the_tracking_test_is_the_sampled_loop_with_the_scenarios_noise(rig):
    settings = _settings(rig)
    ctrl = rig.controllers()["cascade_pi"]
    ev = evaluate_controller(rig, ctrl, [rig.params], settings, engine=STEP, noise_seed=5, tests=("tracking",))
    status, _, m = ev["tracking"]
    assert status[0] == 0
    _, rms = _direct(rig, dataclasses.replace(rig.sampling, noise_seed=5), rig.reference, rig.duration_s)
    assert m["rms_error_N"][0] == pytest.approx(rms, rel=1e-12)
    # another noise seed is another noise sequence: the seed reaches the sensor
    ev2 = evaluate_controller(rig, ctrl, [rig.params], settings, engine=STEP, noise_seed=6, tests=("tracking",))
    assert ev2["tracking"][2]["rms_error_N"][0] != m["rms_error_N"][0]


def test_the_hold_runs_without_sensor_noise_and_the_noise_test_with_its_own(rig):
    from tsmdob.sweep.compare import inputs_for

    settings = _settings(rig, noise_std_N=0.05)
    ctrl = rig.controllers()["cascade_pi"]
    ev = evaluate_controller(rig, ctrl, [rig.params], settings, engine=STEP, noise_seed=5,
                             tests=("disturbance", "noise"))
    ref, T, dist = inputs_for(rig, settings, "disturbance")
    quiet = dataclasses.replace(rig.sampling, noise_std_N=0.0)
    res, _ = _direct(rig, quiet, ref, T, disturbance=dist)
    e = res.channels["force"] - res.channels["reference"]
    after = res.channels["time"] >= settings["disturbance_time_s"]
    assert ev["disturbance"][2]["peak_deviation_N"][0] == pytest.approx(np.max(np.abs(e[after])), rel=1e-12)
    assert np.all(np.isfinite(ev["noise"][2]["voltage_noise_V"]))
    # the noise test's sensor has compare.noise_std_N: the measurement minus the true F_ext
    noisy = run_test(rig, rig.params, ctrl, "noise", settings, STEP, 5)
    def sensor_error(r):  # at the sample instants, where the measurement was taken
        c, Ts = r.channels, rig.sampling.sample_time_s
        at = np.abs(c["time"] / Ts - np.round(c["time"] / Ts)) < 1e-6
        return (c["measurement"] - c["force"])[at][:-1]  # the last row is past the last sample

    assert np.std(sensor_error(noisy)) == pytest.approx(0.05, rel=0.15)
    assert np.all(sensor_error(res) == 0.0)  # the hold: none


def test_a_diverging_sampled_run_is_a_diverged_row_with_its_message(rig):
    # Table 4's PI on the dynamic coupling diverges (README); the row says where
    s = rig.replace_controller(("pi",))
    ev = evaluate_controller(s, s.controllers()["pi"], [s.params], _settings(s), engine=STEP, tests=("tracking",))
    status, messages, m = ev["tracking"]
    assert status[0] != 0 and "t = " in messages[0] and np.isnan(m["rms_error_N"][0])
    with pytest.raises(SimulationError):
        simulate_sampled(s.params, s.controllers()["pi"], s.reference, s.duration_s, settings=s.sampling,
                         coupling="dynamic", step_s=STEP["step_s"], nominal=s.nominal)


def test_compare_runs_the_rig_structures_from_a_scenario_file(rig, tmp_path):
    cfg = tmp_path / "rig.toml"
    text = RIG.read_text().replace("duration_s = 1.0", "duration_s = 0.04")
    text += "\n[compare]\n" + "".join(f"{k} = {x}\n" for k, x in SHORT.items())
    text += '\n[sweep]\nstep_s = 1e-5\n'
    cfg.write_text(text)
    df = compare(cfg, "cascade_pi", samples=2, out_dir=tmp_path / "out", workers=1, echo=lambda *a: None)
    assert set(df["test"]) == {"tracking", "disturbance", "noise"} and (df["status"] == "ok").all()
    assert len(df) == 6 and np.isfinite(df["rms_error_N"].dropna()).all()


def test_the_sampled_loop_is_named_where_it_is_needed(rig, tmp_path):
    no_sampling = dataclasses.replace(rig, sampling=None)
    with pytest.raises(ValueError, match=r"'cascade_pi' runs only in the sampled-data loop.*\[sampling\]"):
        evaluate_controller(no_sampling, rig.controllers()["cascade_pi"], [rig.params], _settings(rig), engine=STEP)
    cfg = tmp_path / "rig.toml"
    cfg.write_text(RIG.read_text() + '\n[sweep]\nengine = "adaptive"\n')
    with pytest.raises(ValueError, match="adaptive.*sampled-data loop"):
        compare(cfg, "cascade_pi", samples=1, out_dir=tmp_path / "out", echo=lambda *a: None)
    assert not (tmp_path / "out").exists()
