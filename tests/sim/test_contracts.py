"""The two engine contracts as a user meets them: plant models (a new variant from
outside the package) and controllers (anything with state_space(), a registry for
TOML), plus typed, read-only results and the nominal plant serialised by value."""

import dataclasses
import json
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

import tsmdob
from tsmdob.control import ControllerSS
from tsmdob.control.dob import pi_controller_ss
from tsmdob.plant import PLANT_MODELS, plant_model
from tsmdob.plots import analysis_plots
from tsmdob.robust.analyze import AnalysisResult, analyze
from tsmdob.scenario import load_scenario, paper_scenario, scenario_from_dict, scenario_to_dict
from tsmdob.sim import CONTROLLERS, PI, Step, register_controller, simulate
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
EXAMPLE = pathlib.Path(__file__).parents[2] / "docs" / "examples" / "add_a_plant_variant.py"


@pytest.mark.slow
def test_a_plant_variant_added_from_outside_matches_its_closed_form(seeded_numba_cache):
    # docs/examples/add_a_plant_variant.py follows docs/architecture.md; run it as a user
    # would (its own numba cache, a copy of the package's, so the test's variant never enters the package's cache)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(seeded_numba_cache))
    out = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True, check=True, env=env).stdout
    err = float(re.search(r"i_final = (\S+)", out).group(1))
    # trapezoidal rule on L i' + R i = V at h = 1 us, L/R = 69 us: O((h R/L)^2) ~ 1e-4
    assert err < 1e-4
    with_emf, without = map(float, re.search(r"i\(end\) = (\S+) A vs (\S+) A", out).groups())
    assert with_emf < 0.9 * without  # the stall plant's back-EMF does reach the current


def test_plant_models_are_found_by_name_and_checked():
    assert {"stall", "dynamic"} <= set(PLANT_MODELS)
    m = plant_model(REAL, "dynamic")
    assert m.name == "dynamic" and set(m.param_names()) == set(type(m.kernel_plant())._fields)
    assert {"theta", "omega"} <= set(m.channels) and "theta" not in plant_model(REAL).channels
    with pytest.raises(ValueError, match="coupling must be one of stall, dynamic"):
        plant_model(REAL, "pull-pull")
    with pytest.raises(ValueError, match="params must be a TSMParams"):
        simulate({"k": 1.0}, "pi", 1.0, 1e-4)


class ProportionalOnly:
    """A controller of the contract that tsmdob does not ship: u = k_P e."""

    kind = "p_only"

    def __init__(self, kp):
        self.kp = kp

    def state_space(self) -> ControllerSS:
        return dataclasses.replace(pi_controller_ss(self.kp, 0.0), kind=self.kind)


def test_any_object_with_state_space_is_a_controller():
    custom = simulate(REAL, ProportionalOnly(0.1), Step(2.0), 0.003)
    pi = simulate(REAL, PI(0.1, 0.0), Step(2.0), 0.003)
    np.testing.assert_array_equal(custom.force, pi.force)
    assert custom.meta["controller"] == "p_only"
    with pytest.raises(ValueError, match="state_space.*sampled-data loop"):
        simulate(REAL, object(), Step(2.0), 0.001)


class Relay:
    """A controller that is not linear: u = +/- u_max by the sign of the error. It has
    no state-space form, only a sampled form."""

    kind = "relay"

    def sampled_controller(self, settings):
        outer = self

        class Sampled:
            kind = outer.kind

            def reset(self):
                pass

            def step(self, r, y):
                return (0.5 if r > y else -0.5), 0.0

        return Sampled()


def test_a_nonlinear_controller_runs_in_the_sampled_loop():
    res = simulate_sampled(REAL, Relay(), Step(2.0), 0.003, settings=SampledSettings(sample_time_s=1e-4))
    assert res.meta["controller"] == "relay"
    assert set(np.unique(np.round(res.voltage, 12))) <= {-0.5, 0.5}
    with pytest.raises(ValueError, match="state_space"):
        simulate(REAL, Relay(), Step(2.0), 0.001)


def test_registered_controllers_are_nameable_from_toml(tmp_path, monkeypatch):
    monkeypatch.setitem(CONTROLLERS, "p_only", CONTROLLERS["pi"])  # removed again after the test
    register_controller("p_only", lambda design, q=None: ProportionalOnly(design.controller.proportional_gain_V_per_N),
                        label="P")
    path = tmp_path / "p.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\ncontroller = ["pi", "p_only"]\nduration_s = 0.002\n'
                    '[reference]\nkind = "step"\namplitude = 1.0\n')
    s = load_scenario(path)
    assert s.controller_names == ("pi", "p_only")
    assert isinstance(s.controllers()["p_only"], ProportionalOnly)
    assert scenario_from_dict(scenario_to_dict(s)) == s
    with pytest.raises(ValueError, match="controller must be one of"):
        dataclasses.replace(s, controller=("pi", "lqr"))


def test_an_edited_nominal_survives_the_round_trip_by_value():
    edited = NOM.replace(motor=dataclasses.replace(NOM.motor, resistance_ohm=2.5))  # keeps its preset name
    s = dataclasses.replace(paper_scenario(), nominal=edited)
    d = json.loads(json.dumps(scenario_to_dict(s)))  # what a sweep's workers receive
    back = scenario_from_dict(d)
    assert back.nominal == edited and back.nominal.motor.resistance_ohm == 2.5
    assert back.nominal.name == NOM.name
    custom = NOM.replace(name="my-rig")
    assert scenario_from_dict(scenario_to_dict(dataclasses.replace(s, nominal=custom))).nominal.name == "my-rig"


def test_results_are_read_only_and_replace_gives_a_new_one():
    res = simulate(REAL, "pi", Step(1.0), 0.001)
    with pytest.raises(ValueError, match="read-only"):
        res.force[0] = 1.0
    with pytest.raises(TypeError):
        res.meta["x"] = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.channels = {}
    new = res.replace(meta={"note": "x"})
    assert new.meta["note"] == "x" and "note" not in res.meta


@pytest.mark.slow
def test_analyze_returns_a_typed_result_that_the_plots_consume(tmp_path):
    res = analyze()
    assert isinstance(res, AnalysisResult)
    assert res["theorem1_applies"] is True and res.to_dict()["dynamic_coupling"]["theorem1_applies"] is False
    json.dumps(res.to_dict())
    paths = analysis_plots(res, tmp_path, samples=3)
    assert all(p.exists() for p in paths)


def test_cli_lists_the_registries(capsys):
    from tsmdob.cli import main

    assert main(["models"]) == 0 and main(["controllers"]) == 0
    out = capsys.readouterr().out
    for name in (*PLANT_MODELS, *CONTROLLERS):
        assert re.search(rf"^{name}\s", out, re.M), name
