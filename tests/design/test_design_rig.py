"""tsmdob design on the rig structures (they read the motor's encoder, so the scenario has
[sampling] and the dynamic coupling): the search and the gate run the sampled-data loop,
the report says what the structure's certificate is, and the written design reloads."""

import json
from pathlib import Path

import pytest

from tsmdob.cli import main
from tsmdob.design import design
from tsmdob.design.tune import STRUCTURES, admitted, certify_scenario
from tsmdob.scenario import load_scenario
from tsmdob.sweep.compare import evaluate_controller, noise_seed
from tsmdob.sweep.runner import sweep_spec
from tsmdob.sweep.sampling import draw_samples, sample_plant

RIG = Path(__file__).parents[2] / "docs" / "examples" / "rig_cascade.toml"
#: the rig example with short tests and a tiny search and gate at 10 us (these tests check
#: what the tool runs, writes and refuses, not the engine's accuracy)
TINY = """
[compare]
ramp_s = 0.01
hold_duration_s = 0.06
disturbance_time_s = 0.03
noise_duration_s = 0.03

[design]
design_step_s = 1e-5
full_step_s = 1e-5
confirm_step_s = 1e-5
verify_samples = 1
verify_step_s = 1e-5
min_step_s = 5e-6
convergence_plants = 1
limit_cycle_N = 0.5
"""


@pytest.fixture(scope="module")
def rig_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("rig") / "rig.toml"
    path.write_text(RIG.read_text().replace("duration_s = 1.0", "duration_s = 0.04") + TINY)
    return path


@pytest.mark.parametrize("structure", ["cascade_pi", "cascade_pi_dob", "lqg", "lqg_capstan"])
def test_the_rig_structures_are_design_structures(structure, rig_config):
    s = load_scenario(rig_config).replace_controller((STRUCTURES[structure].controller,))
    # the first-order model has no motor: not applicable, and the search's runs decide
    cert = certify_scenario(s, structure, "first_order", 0.1)
    assert cert.status == "not applicable" and admitted(cert)


@pytest.mark.parametrize("structure", ["lqg", "lqg_capstan", "cascade_pi"])
def test_a_rig_structure_without_sampling_is_refused_before_the_search(structure, tmp_path, capsys):
    # the paper's scenario has no [sampling]: before, the refusal came out of scipy's differential_evolution
    # as a RuntimeError about its map-like callable
    with pytest.raises(ValueError, match=r"runs only in the sampled-data loop.*give the scenario a \[sampling\]"):
        design(None, structure, samples=1, maxiter=1, popsize=1, echo=lambda *a: None, progress=None)
    out = tmp_path / "d"
    assert main(["design", "--structure", structure, "--samples", "1", "--out", str(out)]) != 0
    assert "give the scenario a [sampling] table" in capsys.readouterr().err and not out.exists()


def test_lqg_capstan_tunes_lqg_with_its_capstan_branch(rig_config):
    from tsmdob.design.tune import candidate_scenario, controller_of

    # the structure's key is not a controller: its candidates run lqg with the fraction c set
    s = load_scenario(rig_config)
    cand = candidate_scenario(s, "lqg_capstan", {"lqg_capstan_ff_fraction": 0.2, "lqg_integral_weight_per_N2s2": 2e6})
    assert cand.controller_names == ("lqg",)
    ctrl = controller_of(cand)
    assert ctrl.kind == "lqg" and ctrl.capstan_ff_fraction == 0.2 and ctrl.integral_weight_per_N2s2 == 2e6
    assert set(STRUCTURES["lqg_capstan"].bounds) - set(STRUCTURES["lqg"].bounds) == {"lqg_capstan_ff_fraction"}


def test_the_search_admits_what_the_strictest_working_test_admits(rig_config):
    from tsmdob.design.tune import candidate_scenario

    s = load_scenario(rig_config)
    # the shipped cascade works on every plant tried, and its loop is stable at every vertex of the
    # physical box, though the coefficient box's Edge Theorem does not certify it: admitted
    cert = certify_scenario(s, "cascade_pi", "dynamic", 0.1)
    assert not cert.ok and cert.conditions["stable_at_physical_vertices"] and admitted(cert)
    # a gain that destabilises the motor-on-tendon mode (tests/robust/test_certify_structures.py) is refused
    bad = candidate_scenario(s, "cascade_pi", {"force_to_speed_proportional_gain_rad_per_Ns": 0.5,
                                               "speed_proportional_gain_Vs_per_rad": 0.1,
                                               "speed_integral_gain_V_per_rad": 100.0})
    cert = certify_scenario(bad, "cascade_pi", "dynamic", 0.1)
    assert not cert.conditions["stable_at_physical_vertices"] and not admitted(cert)
    # a force-only loop must be certified
    hunting = candidate_scenario(s, "pi", {"integral_gain_V_per_Ns": 1e6})
    cert = certify_scenario(hunting, "pi", "dynamic", 0.1)
    assert not cert.ok and not admitted(cert)


@pytest.mark.slow
def test_a_cascade_design_runs_the_sampled_loop_and_reloads(rig_config, tmp_path):
    out = tmp_path / "design"
    res = design(rig_config, "cascade_pi", samples=1, seed=2, maxiter=1, popsize=1, local_maxfev=1,
                 screen_samples=1, out_dir=out, echo=lambda *a: None, progress=None)
    assert res.verified, res.verification.message()
    assert res.verification.chain.get("skipped")  # the chain screen needs a continuous form: said, not faked
    tuned = load_scenario(out / "tuned.toml")
    assert tuned.sampling is not None and tuned.controller == ("cascade_pi",)
    for k, x in res.values.items():
        assert getattr(tuned.params.controller, k) == pytest.approx(x, rel=1e-12)
    # the reloaded design reproduces the report's confirmation on the search plants
    report = json.loads((out / "report.json").read_text())
    st = report["settings"]
    spec = sweep_spec(tuned, {"margin": st["margin"], "method": "uniform", "chunk_size": 4}, st["samples"],
                      st["seed"], sampled=True, default_engine="fixed")
    plants = [sample_plant(tuned.params, vals) for _, vals, _ in draw_samples(spec, range(st["samples"]))]
    ev = evaluate_controller(tuned, tuned.controllers()["cascade_pi"], plants, st["compare"],
                             engine={"coupling": "dynamic", "step_s": st["confirm_step_s"]},
                             noise_seed=noise_seed(spec), tests=("tracking",))
    got = ev["tracking"][2]["rms_error_N"]
    assert report["confirmation"]["tuned"]["tracking.rms_error_N.worst"] == pytest.approx(got.max(), rel=1e-12)
    assert "not certified" in (out / "report.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["rig_lqg", "rig_lqg_capstan"])
def test_the_shipped_rig_lqg_design_is_stable_on_every_checked_plant(name):
    # docs/designs/rig_lqg: tsmdob design --structure lqg on docs/examples/rig_lqg_design.toml; the default
    # weights are unstable at the box's high-gain corners, the tuned ones on none of the checked plants.
    # docs/designs/rig_lqg_capstan: --structure lqg_capstan on rig_lqg_design_noise.toml, its tuned
    # capstan fraction c in the reloaded controller
    folder = Path(__file__).parents[2] / "docs" / "designs" / name
    s = load_scenario(folder / "tuned.toml")
    report = json.loads((folder / "report.json").read_text())
    assert s.controller_names == ("lqg",) and report["verified"]
    for k, x in report["values"].items():
        assert getattr(s.params.controller, k) == pytest.approx(x, rel=1e-12)
    cert = certify_scenario(s, "lqg", "dynamic", s.uncertainty_margin)
    assert cert.method == "sampled_check" and cert.conditions["stable_on_checked_plants"] and admitted(cert)
    assert cert.largest_abs_z < 1.0
    default = load_scenario(RIG.parent / "rig_lqg_design.toml")
    assert not certify_scenario(default, "lqg", "dynamic", default.uncertainty_margin).conditions[
        "stable_on_checked_plants"]
