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
