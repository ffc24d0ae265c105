"""docs/examples/rig_structures.toml: the rig scenario names issue 23's structures (cascade_pi,
lqg, cascade_pi_dob) and runs each in the sampled-data loop on the dynamic coupling; hinf joins
by name where slycot is installed."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tsmdob.control.cascade_dob import CascadePIDOB
from tsmdob.control.hinf import slycot_available
from tsmdob.control.lqg import LQGServo
from tsmdob.scenario import load_scenario
from tsmdob.scenario.runner import run_controllers

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "rig_structures.toml"


def test_the_rig_scenario_runs_each_structure():
    s = load_scenario(EXAMPLE)
    assert s.controller == ("cascade_pi", "lqg", "cascade_pi_dob") and s.coupling == "dynamic"
    ctrls = s.controllers()
    assert isinstance(ctrls["lqg"], LQGServo) and isinstance(ctrls["cascade_pi_dob"], CascadePIDOB)
    assert ctrls["cascade_pi_dob"].q.tau_s == 0.05
    results, metrics = run_controllers(dataclasses.replace(s, duration_s=0.12))
    for name in s.controller:
        assert metrics[name]["status"] == "ok", name
        res = results[name]
        e = res.force - res.channels["reference"]
        assert np.sqrt(np.mean(e[res.time > 0.05] ** 2)) < 0.1, name  # the ramp's end and the hold, with noise
    assert results["lqg"].meta["measurements"] == ["force_N", "motor_angle_rad"]


@pytest.mark.skipif(not slycot_available(), reason="slycot is not installed (the [hinf] extra): hinf needs it")
@pytest.mark.filterwarnings("ignore::FutureWarning")
def test_hinf_runs_from_the_scenario_by_name():
    s = dataclasses.replace(load_scenario(EXAMPLE).replace_controller("hinf"), duration_s=0.12)
    results, metrics = run_controllers(s)
    assert metrics["hinf"]["status"] == "ok"
    assert np.all(np.isfinite(results["hinf"].force))
