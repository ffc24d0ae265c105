"""tsmdob design: certificates against python-control, a design reproducible from its
seed, a tuned scenario that reloads and reproduces its reported metrics, named errors."""

import json

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.cli import main
from tsmdob.control import QFilter
from tsmdob.control.contract import capabilities_of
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
# the gate on 2 + 1 plants from 10 us; a 0.25 N limit-cycle threshold, so that the quick
# search's designs (which hunt at 10-150 mN) pass and the files they write can be checked
limit_cycle_N = 0.25
verify_samples = 2
verify_step_s = 1e-5
min_step_s = 2.5e-6
convergence_plants = 1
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


@pytest.mark.slow
def test_design_is_reproducible_from_its_seed(tuned, quick_config):
    _, res = tuned
    again = design(quick_config, "p_dob", samples=2, seed=3, maxiter=1, popsize=2, local_maxfev=3, screen_samples=4,
                   echo=lambda *a: None, progress=None)
    assert again.values == res.values
    assert [h["score"] for h in again.history] == [h["score"] for h in res.history]


@pytest.mark.slow
def test_the_report_says_where_the_design_spent_its_time(tuned):
    out, res = tuned
    assert list(res.phases_s) == ["setup", "search", "gate", "confirmation", "pareto"]
    assert all(t >= 0.0 for t in res.phases_s.values())
    assert sum(res.phases_s.values()) <= res.wall_time_s
    assert res.phases_s["search"] > 0.0 and res.phases_s["gate"] > 0.0
    assert json.loads((out / "report.json").read_text())["phases_s"] == res.phases_s
    assert f"search {res.phases_s['search']:.0f} s" in (out / "report.md").read_text()


@pytest.mark.slow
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
    # the design returns what it scored: the best of the history that passed the gate
    scores = {tuple(h["values"].values()): h["score"] for h in res.history}
    assert res.verified and res.score == scores[tuple(res.values.values())]
    assert all(scores[tuple(vals.values())] <= res.score for vals, _ in res.rejected)
    if not res.rejected:
        assert res.score == min(scores.values())


@pytest.mark.slow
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
        ctrl = STRUCTURES[name].controller
        cand = s.replace_controller((ctrl,))
        if not capabilities_of(cand.controllers()[ctrl]).continuous:
            continue  # the rig structures read the encoder: tests/design/test_design_rig.py
        assert certify_scenario(cand, name, "first_order", 0.1).ok, name


@pytest.mark.slow
def test_cli_design_writes_its_outputs(tmp_path, capsys, gate_config, monkeypatch):
    import tsmdob.design.tune as tune

    # the quick search's best PIs sit near PI's hunting (k_I ~ 4000, where on the paper's
    # reference the 10 us metrics do not converge by 2.5 us) or settle slowly, so the gate
    # may rightly refuse them; this test checks what a passing design writes, so the gate is
    # given Table 4's PI after the search's best
    table4 = {k: getattr(NOM.controller, k) for k in HUNTING_PI}
    monkeypatch.setattr(tune, "gate_candidates", lambda best, history, n, sep: [best, table4])
    out = tmp_path / "d"
    assert main(["design", str(gate_config), "--structure", "pi", "--samples", "1", "--maxiter", "1", "--popsize",
                 "2", "--screen-samples", "2", "--out", str(out), "--pareto",
                 "--weights", "tracking=1,noise=0.01"]) == 0
    text = capsys.readouterr().out
    assert "| rms tracking error [N] |" in text and "Pareto front of the search" in text
    assert json.loads((out / "report.json").read_text())["settings"]["weight_noise"] == 0.01
    for name in ("tuned.toml", "report.json", "report.md", "design_tracking.png", "design_disturbance.png",
                 "pareto.csv", "pareto.png"):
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


@pytest.mark.slow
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


@pytest.mark.slow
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

    path = Path(__file__).parents[2] / "docs" / "examples" / "dynamic_coupling_design.toml"
    s, _, tables = scenario_and_options(path, {"design": DESIGN_DEFAULTS, "compare": COMPARE_DEFAULTS})
    assert s.coupling == "dynamic" and s.nominal_model == "dynamic" and s.q_relative_degree == 3
    assert tables["design"]["model"] == "dynamic"


def test_a_shipped_design_made_with_the_gate_passed_it():
    # docs/designs/*: a folder whose report.json has the gate's verdict ships tuned.toml
    # exactly when the verdict is "passed"; a failing one keeps only its report. Every
    # tuned.toml is in such a folder
    from pathlib import Path

    designs = Path(__file__).parents[2] / "docs" / "designs"
    folders = [f.parent for f in designs.glob("*/report.json")]
    assert {"p_dob", "pi", "rig_lqg"} <= {f.name for f in folders}
    for folder in folders:
        report = json.loads((folder / "report.json").read_text())
        assert report["verification"] is not None, folder.name
        assert (folder / "tuned.toml").exists() is report["verified"] is report["verification"]["passed"], folder.name
        assert not (folder / "unverified.toml").exists()
        if report["verified"]:
            assert "PASSED" in (folder / "report.md").read_text()
    # a tuned.toml is what a user puts on a rig: none without the report of a gate that
    # passed it; a design made before the gate that fails it is kept only as withdrawn.toml,
    # its report saying why
    for tuned in designs.glob("*/tuned.toml"):
        assert tuned.parent in folders, f"{tuned.parent.name}: tuned.toml without the gate's report.json"
    for withdrawn in designs.glob("*/withdrawn.toml"):
        assert not (withdrawn.parent / "tuned.toml").exists(), withdrawn.parent.name
        assert withdrawn.read_text().startswith("# WITHDRAWN")
        assert "**Withdrawn**" in (withdrawn.parent / "report.md").read_text()


@pytest.mark.parametrize("name", ["pi", "p_dob", "p_dob_disturbance"])
def test_the_shipped_designs_reload_with_their_certificate(name):
    # docs/designs/*: the README's tuned designs, as tsmdob design wrote them
    import re
    from pathlib import Path

    folder = Path(__file__).parents[2] / "docs" / "designs" / name
    s = load_scenario(folder / "tuned.toml")
    model = re.search(r"certificate \((\w+) model", (folder / "report.md").read_text()).group(1)
    structure = s.controller_names[0]
    assert structure in STRUCTURES
    assert certify_scenario(s, structure, model, s.uncertainty_margin).ok


HUNTING_PI = {"proportional_gain_V_per_N": 0.1, "integral_gain_V_per_Ns": 5000.0}  # README: a 0.8 N cycle


@pytest.fixture
def gate_config(tmp_path, gate_scenario):
    path = tmp_path / "gate.toml"
    path.write_text(gate_scenario)
    return path


def test_the_gate_fails_a_hunting_pi_by_plant_and_passes_table4_pi(gate_config):
    from tsmdob.design.gate import GATE_DEFAULTS, validate_gate, verification_plants, verify
    from tsmdob.design.tune import DESIGN_DEFAULTS, _summary, candidate_scenario
    from tsmdob.sweep.compare import COMPARE_DEFAULTS, compare_settings
    from tsmdob.sweep.runner import scenario_and_options

    scn, opts, tables = scenario_and_options(gate_config, {"compare": COMPARE_DEFAULTS, "design": DESIGN_DEFAULTS})
    settings = compare_settings(tables["compare"], scn)
    spec = sweep_spec(scn, opts, 2, 0)
    plants, values = verification_plants(scn, spec, 2)
    # drawn apart from the search set (seed 0) and the divergence screen (seed 1)
    assert values[1] not in [vals for seed in (0, 1) for _, vals, _ in draw_samples({**spec, "seed": seed}, range(2))]
    gate = validate_gate({**GATE_DEFAULTS, **tables["design"]})
    limits = {"limit_cycle_N": 0.05, "voltage_limit_V": 24.0, "current_limit_A": float("inf")}
    bad = verify(candidate_scenario(scn, "pi", HUNTING_PI), "pi", plants, values, settings, limits, gate, 0, _summary)
    assert not bad.passed
    assert {f["plant"] for f in bad.failures} == {0, 1, 2}
    assert all(f["test"] == "disturbance" and "hold limit cycle" in f["what"] for f in bad.failures)
    assert "plant 1: disturbance: hold limit cycle" in bad.message()
    good = verify(candidate_scenario(scn, "pi", {}), "pi", plants, values, settings, limits, gate, 0, _summary)
    assert good.passed and not good.failures
    assert good.summary["disturbance.limit_cycle_amplitude_N.worst"] <= 0.05
    # the step was checked by a halving: the recorded comparison says converged at good.step_s
    assert good.convergence[-1]["converged"] and good.convergence[-1]["step_s"] == good.step_s
    # a design that destabilises the chain is refused before any simulation
    from tsmdob.design.gate import screen_plants

    chain_plants = screen_plants(scn, scn.uncertainty_set(spec["margin"]), plants)
    assert chain_plants[1] == "the 1024 vertices of the box"
    diverging = {"proportional_gain_V_per_N": 2.94, "q_time_constant_s": 0.70e-3}  # README: 9 of 200 diverged
    chained = verify(candidate_scenario(scn, "p_dob", diverging), "p_dob", plants, values, settings, limits, gate, 0,
                     _summary, chain_plants)
    assert not chained.passed and not chained.convergence and "chain screen (frictionless chain" in chained.reason
    assert "not simulated" in chained.message()
    with pytest.raises(ValueError, match="design.chain_screen"):
        validate_gate({**GATE_DEFAULTS, "chain_screen": "rigid"})
    with pytest.raises(ValueError, match="design.min_step_s must be at most design.verify_step_s"):
        validate_gate({**GATE_DEFAULTS, "min_step_s": 1e-5, "verify_step_s": 1e-6})
    with pytest.raises(ValueError, match="design.verify_samples"):
        validate_gate({**GATE_DEFAULTS, "verify_samples": 0})


@pytest.mark.slow
def test_design_writes_the_next_that_passes_when_the_best_fails_the_gate(gate_config, tmp_path, monkeypatch):
    import tsmdob.design.tune as tune

    table4 = {k: getattr(NOM.controller, k) for k in HUNTING_PI}
    # the search's ranking is replaced (the gate's verdicts are real): the hunting PI is the only searched
    # candidate; it fails, and the scenario's own gains (Table 4's, the search's start) come last and pass
    monkeypatch.setattr(tune, "gate_candidates", lambda best, history, n, sep: [HUNTING_PI])
    out = tmp_path / "d"
    res = design(gate_config, "pi", samples=1, seed=0, maxiter=1, popsize=2, local_maxfev=2, screen_samples=1,
                 out_dir=out, echo=lambda *a: None, progress=None)
    assert res.verified and res.values == pytest.approx(table4, rel=1e-12)
    assert [vals for vals, _ in res.rejected] == [HUNTING_PI] and res.settings["gate_result"] == "start"
    s = load_scenario(out / "tuned.toml")
    assert s.params.controller.integral_gain_V_per_Ns == pytest.approx(table4["integral_gain_V_per_Ns"], rel=1e-12)
    report = (out / "report.md").read_text()
    assert "PASSED" in report and "rejected by the gate before it" in report and "the scenario's own gains" in report
    assert json.loads((out / "report.json").read_text())["verified"] is True


def test_the_gates_last_candidate_is_the_scenarios_own_gains_if_not_tried_and_admitted():
    from types import SimpleNamespace

    from tsmdob.design.tune import UNCERTIFIED, start_fallback

    x0 = np.log10([0.3, 900.0])

    def problem(**d):
        return SimpleNamespace(d={"gate_start": True, "gate_separation_dex": 0.05, **d}, start=lambda: x0,
                               values_at=lambda x: {"kp": float(10 ** x[0]), "ki": float(10 ** x[1])})

    start = {"kp": 0.3, "ki": 900.0}
    history = [{"values": {"kp": 0.1, "ki": 600.0}, "score": 0.02}, {"values": dict(start), "score": 0.05}]
    got = start_fallback(problem(), [{"kp": 0.1, "ki": 600.0}], history)
    assert got == pytest.approx(start, rel=1e-12)
    assert start_fallback(problem(gate_start=False), [{"kp": 0.1, "ki": 600.0}], history) is None
    assert start_fallback(problem(), [{"kp": 0.31, "ki": 900.0}], history) is None  # 0.014 decades: tried already
    refused = [history[0], {"values": dict(start), "score": UNCERTIFIED}]
    assert start_fallback(problem(), [{"kp": 0.1, "ki": 600.0}], refused) is None  # uncertified or diverged


@pytest.mark.slow
def test_cli_design_writes_no_tuned_design_when_none_passes(gate_scenario, tmp_path, capsys):
    cfg = tmp_path / "strict.toml"
    cfg.write_text(gate_scenario + "voltage_limit_V = 0.5\n")  # a 3 N step needs more than 0.5 V
    out = tmp_path / "d"
    assert main(["design", str(cfg), "--structure", "pi", "--samples", "1", "--maxiter", "1", "--popsize", "2",
                 "--screen-samples", "1", "--out", str(out), "--keep-failing"]) == 1
    captured = capsys.readouterr()
    assert "no candidate passed the verification gate" in captured.err
    assert "FAILED" in captured.out and "plant 0: disturbance: peak voltage" in captured.out
    assert not (out / "tuned.toml").exists()
    assert "FAILED the verification gate" in (out / "unverified.toml").read_text().splitlines()[0]
    assert json.loads((out / "report.json").read_text())["verified"] is False


def test_gate_candidates_are_distinct_and_screened_first():
    # the gate's candidates: the result, then designs that passed the divergence screen,
    # then the rest, each at least separation_dex decades from those before it
    from tsmdob.design.tune import UNCERTIFIED, gate_candidates

    def h(kp, ki, score, screened):
        return {"values": {"kp": kp, "ki": ki}, "score": score, "screen_diverged": screened}

    best = {"kp": 0.1, "ki": 600.0}
    history = [h(0.1005, 603.0, 0.010, 0),  # a 0.5 % near-copy of the result: skipped
               h(0.2, 600.0, 0.030, None),  # never reached the screen: after the screened ones
               h(0.1, 900.0, 0.020, 0),  # 0.18 decades off in k_I
               h(0.5, 100.0, UNCERTIFIED, None),  # uncertified: never
               h(0.05, 300.0, 0.025, 0)]
    got = gate_candidates(best, history, 4, 0.05)
    assert got == [best, {"kp": 0.1, "ki": 900.0}, {"kp": 0.05, "ki": 300.0}, {"kp": 0.2, "ki": 600.0}]
    # without a separation the near-copy comes second (its score is the best after the result)
    assert gate_candidates(best, history, 2, 0.0)[1] == {"kp": 0.1005, "ki": 603.0}


def test_the_search_refuses_a_design_the_gates_chain_screen_refuses_before_any_run():
    # README, "Findings": k_P = 0.407 V/N, tau = 0.73 ms passes the chain screen on the
    # search plants but fails it on 32 of the box's 1024 vertices; the search now screens
    # the vertices too, so it scores the candidate as uncertified without simulating it
    from tsmdob.design.gate import screen_plants
    from tsmdob.design.tune import DESIGN_DEFAULTS, UNCERTIFIED, Search, SearchProblem, design_settings
    from tsmdob.sim.chain_stability import chain_screen
    from tsmdob.sweep.compare import COMPARE_DEFAULTS
    from tsmdob.sweep.runner import scenario_and_options

    scn, opts, tables = scenario_and_options(None, {"compare": COMPARE_DEFAULTS, "design": DESIGN_DEFAULTS})
    d, w = design_settings(tables["design"], {"model": "first_order"})
    pb = SearchProblem.build(scn, opts, tables["compare"], "p_dob", d, w, 1, 0, None)
    vertices, what = screen_plants(scn, scn.uncertainty_set(pb.spec["margin"]), [])
    assert what == "the 1024 vertices of the box" and len(pb.chain_plants) == 2 + len(vertices)
    vals = {"proportional_gain_V_per_N": 0.407, "q_time_constant_s": 7.3e-4}
    cand = pb.candidate(vals)
    ctrl = cand.controllers()["p_dob"]
    kw = {"coupling": scn.coupling, "operating_point_N": pb.settings["hold_N"], "nominal": cand.nominal}
    assert chain_screen([scn.params, *pb.plants], ctrl, **kw)["ok"]
    assert not chain_screen(vertices, ctrl, **kw)["ok"]
    search = Search(pb, progress=None)
    assert search._score(vals) == UNCERTIFIED
    assert search.history[-1]["scored_on"] is None and search.history[-1]["chain_growth_per_s"] > 1e3


def test_a_finer_steps_hunting_enters_the_score_at_the_penalty_rate():
    # the penalty is PENALTY_PER_N per newton above limit_cycle_N, taken at the larger of
    # the full-plant step's and the half step's amplitudes (a closed form of the two)
    from types import SimpleNamespace

    from tsmdob.design.tune import PENALTY_PER_N, UNCERTIFIED, SearchProblem

    pb = SimpleNamespace(d={"limit_cycle_N": 0.01})
    summ = {"disturbance.limit_cycle_amplitude_N.worst": 0.004}
    rescore = SearchProblem.rescore_hunting
    assert rescore(pb, 0.05, summ, 0.030) == pytest.approx(0.05 + PENALTY_PER_N * 0.020, rel=1e-12)
    assert rescore(pb, 0.05, summ, 0.002) == 0.05  # the finer run hunts less: the score stands
    summ_over = {"disturbance.limit_cycle_amplitude_N.worst": 0.015}  # already penalised for 5 mN
    assert rescore(pb, 0.10, summ_over, 0.025) == pytest.approx(0.10 + PENALTY_PER_N * 0.010, rel=1e-12)
    assert rescore(pb, 0.05, summ, float("inf")) == UNCERTIFIED  # the finer run diverged
    assert rescore(pb, 0.05, summ, float("nan")) == 0.05  # no plants checked
