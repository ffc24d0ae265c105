"""tsmdob design: certificates against python-control, a design reproducible from its
seed, a tuned scenario that reloads and reproduces its reported metrics, named errors."""

import json

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.cli import main
from tsmdob.control import QFilter
from tsmdob.design import design
from tsmdob.design.tune import STRUCTURES, certify_scenario
from tsmdob.robust.certify import certify, coefficient_box, design_plant, motor_extras
from tsmdob.robust.uncertainty import PhysicalUncertainty
from tsmdob.scenario import load_scenario, paper_scenario
from tsmdob.sweep.compare import evaluate_controller, noise_seed
from tsmdob.sweep.runner import sweep_spec
from tsmdob.sweep.sampling import draw_samples, sample_plant

REAL, NOM = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
PHYS = PhysicalUncertainty.around(REAL, NOM, margin=0.1)


def _closed_loop_stable(N, D, C):
    return bool(np.all(control.poles(control.feedback(control.tf(N, D) * C, 1)).real < 0))


@pytest.mark.parametrize("ki, want", [(1.0, True), (100.0, False)])
def test_pi_certificate_on_the_dynamic_model_agrees_with_python_control(ki, want):
    unc = coefficient_box(PHYS, "dynamic", motor_extras(REAL, NOM, margin=0.1))
    C = control.tf([0.1, ki], [1.0, 0.0])
    cert = certify(C, unc, design_plant(NOM, "dynamic"), model="dynamic")
    assert cert.ok is want
    rng = np.random.default_rng(1)
    lo, hi = unc.box()
    k = len(unc.num_lower)
    # python-control's closed-loop poles at the box's vertices and at random points
    pts = [lo, hi] + [lo + (hi - lo) * rng.random(lo.size) for _ in range(30)]
    stable = [_closed_loop_stable(q[:k], q[k:], C) for q in pts]
    if want:
        assert all(stable)
    else:
        # the certificate's failure is real: the nominal loop is unstable for python-control too
        Pn = design_plant(NOM, "dynamic")
        assert not _closed_loop_stable(Pn.num[0][0], Pn.den[0][0], C)


def test_pi_certificate_on_the_first_order_box_is_the_closed_form():
    # alpha_1 s^2 + (alpha_0 + beta_0 k_P) s + beta_0 k_I: Hurwitz for every positive coefficient
    unc = coefficient_box(PHYS, "first_order")
    for kp, ki in ((0.0, 1.0), (0.1, 1000.0), (3.0, 3e4)):
        assert certify(control.tf([kp, ki], [1.0, 0.0]), unc, design_plant(NOM, "first_order")).ok
    # without integral action and k_P = 0 the loop is open: alpha_1 s + alpha_0, still stable
    assert certify(control.tf([0.0], [1.0]), unc, design_plant(NOM, "first_order")).ok


def test_dob_certificate_needs_q_of_the_plants_relative_degree():
    unc = coefficient_box(PHYS, "dynamic", motor_extras(REAL, NOM, margin=0.1))
    Pn = design_plant(NOM, "dynamic")
    cert = certify(control.tf([0.1, 1.0], [1.0, 0.0]), unc, Pn, QFilter.first_order(1e-3), model="dynamic")
    assert not cert.ok and not cert.conditions["q_admissible"]


#: the paper's scenario with the design's full-plant steps at 10 us: these tests check what a
#: design does and reports, not the accuracy of its engine (README, "A correction")
QUICK_DESIGN = """[simulation]
plant = "lee2025-real"
nominal = "lee2025-nominal"

[design]
full_step_s = 1e-5
confirm_step_s = 1e-5
"""


@pytest.fixture(scope="module")
def quick_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "quick.toml"
    path.write_text(QUICK_DESIGN)
    return path


@pytest.fixture(scope="module")
def tuned(tmp_path_factory, quick_config):
    out = tmp_path_factory.mktemp("design") / "p_dob"
    res = design(quick_config, "p_dob", samples=2, seed=3, maxiter=1, popsize=2, local_maxfev=3, out_dir=out,
                 screen_samples=4, echo=lambda *a: None, progress=None)
    return out, res


def test_design_is_reproducible_from_its_seed(tuned, quick_config):
    _, res = tuned
    again = design(quick_config, "p_dob", samples=2, seed=3, maxiter=1, popsize=2, local_maxfev=3, screen_samples=4,
                   echo=lambda *a: None, progress=None)
    assert again.values == res.values
    assert [h["score"] for h in again.history] == [h["score"] for h in res.history]


def test_tuned_scenario_reloads_and_reproduces_its_report(tuned):
    out, res = tuned
    s = load_scenario(out / "tuned.toml")
    c = s.params.controller
    assert c.proportional_gain_V_per_N == pytest.approx(res.values["proportional_gain_V_per_N"], rel=1e-12)
    assert c.q_time_constant_s == pytest.approx(res.values["q_time_constant_s"], rel=1e-12)
    report = json.loads((out / "report.json").read_text())
    st = report["settings"]
    spec = sweep_spec(s, {"margin": st["margin"], "method": "uniform", "chunk_size": 4}, st["samples"], st["seed"])
    plants = [sample_plant(s.params, vals) for _, vals, _ in draw_samples(spec, range(st["samples"]))]
    ev = evaluate_controller(s, s.controllers()["p_dob"], plants, st["compare"],
                             engine={"coupling": s.coupling, "step_s": st["confirm_step_s"]},
                             noise_seed=noise_seed(spec))
    got = ev["tracking"][2]["rms_error_N"]
    assert report["confirmation"]["tuned"]["tracking.rms_error_N.worst"] == pytest.approx(got.max(), rel=1e-12)
    assert report["certificate"]["ok"] and certify_scenario(s, "p_dob", "first_order", st["margin"]).ok
    # the search only returns what it scored: the best score is the least of its history
    assert res.score == min(h["score"] for h in res.history)


def test_design_beats_table4_pi_on_its_own_plants(tuned):
    # a weak check that can fail: the tuned design's worst rms tracking error on the full
    # plant is below Table 4 PI's on the same plants (the search minimises it)
    _, res = tuned
    c = res.confirmation
    assert c["tuned"]["tracking.rms_error_N.worst"] < c["table4_pi"]["tracking.rms_error_N.worst"]


def test_bad_design_input_is_named(tmp_path, tuned):
    out, _ = tuned
    with pytest.raises(ValueError, match="design.structure.*nope"):
        design(None, "nope")
    with pytest.raises(ValueError, match="design.objective"):
        design(None, "pi", objective="mean")
    with pytest.raises(ValueError, match="already holds the outputs of another run .*overwrite"):
        design(None, "pi", out_dir=out)
    cfg = tmp_path / "c.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\n[reference]\nkind = "step"\namplitude = 1.0\n'
                   '[design]\nobjectiv = "rms"\n')
    with pytest.raises(ValueError, match="design.objectiv"):
        design(cfg, "pi")


def test_every_structure_is_certified_at_table4_gains():
    # the paper's gains and tau on the first-order model: Theorem 1 holds (the paper's claim)
    s = paper_scenario()
    for name in STRUCTURES:
        cand = s.replace_controller((name,))
        assert certify_scenario(cand, name, "first_order", 0.1).ok, name


def test_cli_design_writes_its_outputs(tmp_path, capsys, quick_config):
    out = tmp_path / "d"
    assert main(["design", str(quick_config), "--structure", "pi", "--samples", "1", "--maxiter", "1", "--popsize",
                 "2", "--screen-samples", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| rms tracking error [N] |" in text
    for name in ("tuned.toml", "report.json", "report.md", "design_tracking.png", "design_disturbance.png"):
        assert (out / name).stat().st_size > 0


def test_dob_on_the_dynamic_nominal_model_against_python_control():
    # P+DOB with the cubic P_n of the dynamic coupling and a relative-degree-3 Q: its
    # y -> u transfer is -(k_P + Q P_n^-1) / (1 - Q), built here with python-control
    from tsmdob.robust.uncertainty import dynamic_model_polys
    from tsmdob.sim.controllers import PDOB

    q = QFilter.binomial(3, 3, 5e-5)
    ctrl = PDOB(0.2, NOM, q, nominal_model="dynamic")
    G_uy = ctrl.state_space().ss()[0, 1]
    N, D = dynamic_model_polys(NOM)
    Q = q.tf()
    want = -(control.tf([0.2], [1.0]) + Q * control.tf(D, N)) / (1 - Q)
    w = np.array([10.0, 300.0, 3e3, 3e4])
    assert np.allclose(G_uy(1j * w), want(1j * w), rtol=1e-6)
    # the feedforward is 1 / P_n(0)
    assert ctrl.reference_gain_V_per_N == pytest.approx(D[-1] / N[-1], rel=1e-12)


def test_a_certified_dob_on_the_dynamic_coupling_is_stable_where_table4_pi_is_not():
    import dataclasses

    from tsmdob.robust.theorem1 import tau_star
    from tsmdob.sim import simulate
    from tsmdob.sim.result import SimulationError
    from tsmdob.sweep.sampling import uncertainty_set

    s = dataclasses.replace(paper_scenario(), coupling="dynamic", nominal_model="dynamic", q_order=3,
                            q_relative_degree=3, duration_s=0.1)
    from tsmdob.design.tune import candidate_scenario

    cand = candidate_scenario(s, "p_dob", {"proportional_gain_V_per_N": 0.1})
    unc = coefficient_box(uncertainty_set(s, 0.1), "dynamic", motor_extras(s.params, s.nominal, margin=0.1))
    ts = tau_star(unc, control.tf(*cand.controllers()["p_dob"].nominal_polys()), control.tf([0.1], [1.0]),
                  cand.qfilter(), tau_min=1e-8)
    assert ts.bounded and ts.tau_star_s > 0
    cand = candidate_scenario(s, "p_dob", {"proportional_gain_V_per_N": 0.1, "q_time_constant_s": 0.5 * ts.tau_star_s})
    assert certify_scenario(cand, "p_dob", "dynamic", 0.1).ok
    res = simulate(cand.params, cand.controllers()["p_dob"], s.reference, 0.1, coupling="dynamic", step_s=2e-6)
    # it tracks: the error at the end of the 0.1 s ramp to 5 N is a small part of it
    assert abs(res.force[-1] - res.reference[-1]) < 0.05 * res.reference[-1]
    with pytest.raises(SimulationError):
        simulate(s.params, "pi", s.reference, 0.1, coupling="dynamic", step_s=2e-6)


def test_analyze_certifies_every_controller_of_the_scenario(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\n'
                   'controller = ["pi", "p_dob", "pi_capstan_ff", "capstan_ff"]\n'
                   '[reference]\nkind = "step"\namplitude = 5.0\n')
    assert main(["analyze", str(cfg), "--json", "--linear-only"]) == 0
    certs = json.loads(capsys.readouterr().out)["certificates"]
    assert set(certs) == {"pi", "p_dob", "pi_capstan_ff"}  # the feedforward alone has no loop
    assert certs["pi"]["first_order"]["ok"] and certs["p_dob"]["first_order"]["ok"]
    # Table 4's PI does not stabilise the dynamic model (python-control: see the test above)
    assert not certs["pi"]["dynamic"]["ok"] and not certs["pi"]["dynamic"]["conditions"]["nominal_stable"]
    assert certs["pi_capstan_ff"] == certs["pi"]  # a feedforward leaves the loop alone


def test_the_dynamic_coupling_example_is_a_valid_design_scenario():
    from pathlib import Path

    from tsmdob.design.tune import DESIGN_DEFAULTS
    from tsmdob.sweep.compare import COMPARE_DEFAULTS
    from tsmdob.sweep.runner import scenario_and_options

    path = Path(__file__).parents[1] / "docs" / "examples" / "dynamic_coupling_design.toml"
    s, _, tables = scenario_and_options(path, {"design": DESIGN_DEFAULTS, "compare": COMPARE_DEFAULTS})
    assert s.coupling == "dynamic" and s.nominal_model == "dynamic" and s.q_relative_degree == 3
    assert tables["design"]["model"] == "dynamic"


@pytest.mark.parametrize("name", ["pi", "pi_dob", "p_dob", "dyn"])
def test_the_shipped_designs_reload_with_their_certificate(name):
    # docs/designs/*: the README's tuned designs, as tsmdob design wrote them
    import re
    from pathlib import Path

    folder = Path(__file__).parents[1] / "docs" / "designs" / name
    s = load_scenario(folder / "tuned.toml")
    model = re.search(r"certificate \((\w+) model", (folder / "report.md").read_text()).group(1)
    structure = s.controller_names[0]
    assert structure in STRUCTURES
    assert certify_scenario(s, structure, model, s.uncertainty_margin).ok
