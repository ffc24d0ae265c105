"""docs/examples/rig_cascade.toml: the rig scenario loads with its sensors and runs the
cascade on the dynamic coupling without diverging; without [sampling] the cascade is
refused with a message that says why."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tsmdob.scenario import load_scenario
from tsmdob.scenario.runner import run_controllers

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "rig_cascade.toml"


def test_the_rig_scenario_runs_the_cascade_with_its_encoder():
    s = load_scenario(EXAMPLE)
    assert s.controller == "cascade_pi" and s.coupling == "dynamic"
    assert s.sampling.encoder_counts_per_rev == 4096 and s.sampling.noise_std_N == 0.02
    assert s.params.controller.speed_proportional_gain_Vs_per_rad > 0
    results, metrics = run_controllers(dataclasses.replace(s, duration_s=0.15))
    res = results["cascade_pi"]
    assert res.meta["measurements"] == ["force_N", "motor_speed_rad_per_s"]
    e = res.force - res.channels["reference"]
    assert np.sqrt(np.mean(e[res.time > 0.05] ** 2)) < 0.1  # the ramp and the hold, with noise


def test_the_cascade_needs_the_sampled_loop():
    s = dataclasses.replace(load_scenario(EXAMPLE), sampling=None, duration_s=0.01)
    with pytest.raises(ValueError, match="sampled-data loop only"):
        run_controllers(s)


@pytest.mark.slow
def test_analyze_leaves_out_what_only_the_sampled_loop_runs():
    # the limit-cycle prediction runs the continuous engine; before, analyze stopped on
    # cascade_pi's state_space()
    from tsmdob.scenario import analyze_scenario

    res = analyze_scenario(load_scenario(EXAMPLE))
    assert "limit_cycle" not in res.nonlinear


def test_the_sensor_keys_of_sampling_are_strict():
    from tsmdob.params.toml_io import ConfigError, read_toml
    from tsmdob.scenario import scenario_from_dict

    data = read_toml(EXAMPLE)
    with pytest.raises(ConfigError, match="sampling.encoder_count_per_rev"):
        scenario_from_dict({**data, "sampling": {**data["sampling"], "encoder_count_per_rev": 4096}})
    with pytest.raises(ConfigError, match="sampling.encoder_counts_per_rev must be a whole number.*4096.5"):
        scenario_from_dict({**data, "sampling": {**data["sampling"], "encoder_counts_per_rev": 4096.5}})
    with pytest.raises(ConfigError, match="sampling.speed_filter_time_constant_s.*-0.001"):
        scenario_from_dict({**data, "sampling": {**data["sampling"], "speed_filter_time_constant_s": -1e-3}})


PROXIMAL = EXAMPLE.parent / "rig_proximal.toml"


def test_the_proximal_rig_runs_the_proximal_cascade_and_its_gains_round_trip(tmp_path):
    from tsmdob.params.toml_io import dumps_toml
    from tsmdob.scenario.config import scenario_to_dict

    s = load_scenario(PROXIMAL)
    assert s.controller == "proximal_cascade" and s.sampling.proximal_noise_std_N == 0.02
    results, _ = run_controllers(dataclasses.replace(s, duration_s=0.15))
    res = results["proximal_cascade"]
    assert res.meta["measurements"] == ["proximal_tension_N", "motor_speed_rad_per_s"]
    assert np.all(np.isfinite(res.channels["proximal_measurement"]))
    # the user's own gains: written to TOML and read back to the same loop
    ctl = dataclasses.replace(s.params.controller, tension_to_speed_proportional_gain_rad_per_Ns=0.006,
                              tension_to_speed_integral_gain_rad_per_Ns2=1.2, speed_proportional_gain_Vs_per_rad=8.8,
                              speed_integral_gain_V_per_rad=0.0, tension_speed_feedforward_rad_per_N=1e-4)
    own = dataclasses.replace(s, params=s.params.replace(controller=ctl))
    path = tmp_path / "own.toml"
    path.write_text(dumps_toml(scenario_to_dict(own)))
    back = load_scenario(path)
    assert back.params.controller == ctl
    loop = back.controllers()["proximal_cascade"]
    assert loop.gains == (0.006, 1.2, 8.8, 0.0) and loop.poles is None


def test_analyze_gives_the_proximal_loops_no_certificate_and_does_not_stop():
    # the distal force is outside their loops: nothing to certify on any design model (before, analyze
    # stopped: "gives a loop on some design models only", and proximal_pi's loop() refused the settings)
    from tsmdob.scenario.analysis import analyze_scenario

    s = dataclasses.replace(load_scenario(PROXIMAL), controller=("proximal_cascade", "proximal_pi"))
    res = analyze_scenario(s, limit_cycle=False)
    assert res.nonlinear["certificates"] == {}
