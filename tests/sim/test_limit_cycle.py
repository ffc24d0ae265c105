"""Limit-cycle prediction in tsmdob analyze, against full simulations."""

import json

import numpy as np
import pytest

import tsmdob
from tsmdob.cli import main
from tsmdob.control import QFilter
from tsmdob.scenario import analyze_scenario, load_scenario, paper_scenario, scenario_from_dict, scenario_to_dict
from tsmdob.sim import PI, PIDOB, Step, simulate
from tsmdob.sim.limit_cycle import (
    describing_function_cycle,
    full_orbit,
    linear_stability,
    loop_transfers,
    reduced_orbit,
)
from tsmdob.sim.metrics import limit_cycle

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def _simulated(ctrl, r=5.0):
    res = simulate(REAL, ctrl, Step(r), 0.4)
    return limit_cycle(res.time, res.force - res.reference, 0.25)


@pytest.mark.parametrize("tau", [1e-3, 3e-3])
def test_the_dob_cycle_is_predicted(tau):
    ctrl = PIDOB(PI.from_params(NOM), NOM, QFilter.first_order(tau))
    amp, freq = _simulated(ctrl)
    full, red, df = (fn(REAL, ctrl, 5.0) for fn in (full_orbit, reduced_orbit, describing_function_cycle))
    assert all(p.predicted for p in (full, red, df))
    # full orbit at 5 us against the 1 us simulation: the engine's step accuracy
    assert full.amplitude_N == pytest.approx(amp, rel=0.02) and full.frequency_Hz == pytest.approx(freq, rel=0.02)
    # measured for tau = 3 ms (README table, sub-bin frequency): reduced -12 %/-5 %, DF -34 %/-23 %
    assert red.amplitude_N == pytest.approx(amp, rel=0.15) and red.frequency_Hz == pytest.approx(freq, rel=0.1)
    assert df.amplitude_N == pytest.approx(amp, rel=0.4) and df.frequency_Hz == pytest.approx(freq, rel=0.3)


def test_plain_pi_has_no_cycle_and_every_method_says_so():
    ctrl = PI.from_params(NOM)
    assert _simulated(ctrl)[0] < 0.01
    for fn in (full_orbit, reduced_orbit, describing_function_cycle):
        assert not fn(REAL, ctrl, 5.0).predicted


def test_dynamic_coupling_is_linearly_unstable_under_table_4():
    lin = linear_stability(REAL, PI.from_params(NOM), "dynamic")
    assert not lin["stable"] and lin["unstable_modes"]
    # the motor-tendon mode: tsmdob analyze's relative-degree-3 model puts the nominal
    # loop's unstable pair at 168 +/- 376j rad/s (65 Hz); the full segment plant nearby
    assert 30.0 < lin["unstable_modes"][0]["frequency_Hz"] < 120.0
    assert linear_stability(REAL, PI.from_params(NOM), "stall")["stable"]


@pytest.mark.slow
def test_analyze_says_when_the_certificate_holds_but_the_loop_hunts(capsys):
    assert main(["analyze", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["robustly_stable_at_tau"] and res["limit_cycle"]["predicted"]
    assert res["limit_cycle"]["method"] == "full_orbit"
    assert res["limit_cycle"]["operating_point_N"] == pytest.approx(5.0)  # r(1 s) of the demo reference
    assert set(res["limit_cycle_methods"]) == {"full_orbit", "reduced_orbit", "describing_function"}
    assert all(m["wall_time_s"] < 2.0 for m in res["limit_cycle_methods"].values())
    assert main(["analyze"]) == 0
    assert "the linear certificate above holds, but the loop hunts" in capsys.readouterr().out
    assert main(["analyze", "--linear-only", "--json"]) == 0
    assert "limit_cycle" not in json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_operating_point_from_the_analysis_table(tmp_path):
    s = scenario_from_dict({**scenario_to_dict(paper_scenario()), "analysis": {"operating_point_N": 2.0}})
    assert s.operating_point_N == 2.0 and scenario_from_dict(scenario_to_dict(s)) == s
    res = analyze_scenario(s)
    assert res["limit_cycle"]["operating_point_N"] == 2.0
    path = tmp_path / "a.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\n[analysis]\noperating_point = 2.0\n')
    with pytest.raises(ValueError, match=r"unknown key analysis\.[a-z_]+ \(allowed: operating_point_N\)"):
        load_scenario(path)
    assert np.isfinite(res["limit_cycle"]["amplitude_N"])


def test_the_dob_is_a_type_2_two_degree_of_freedom_controller():
    import control

    dob = PIDOB.from_params(NOM)
    K_r, K_y = dob.equivalent()
    ss = dob.state_space().ss()  # the assembled state-space controller, inputs (r, y)
    for w in (1.0, 30.0, 1e3, 3e4):
        assert complex(ss[0, 0](1j * w)) == pytest.approx(complex(K_r(1j * w)), rel=1e-9)
        assert complex(ss[0, 1](1j * w)) == pytest.approx(-complex(K_y(1j * w)), rel=1e-9)
    # the closed form of K_y for Q = 1/(tau s + 1) (README, "Why the DOB hunts")
    kp, ki, tau = dob.pi.kp_V_per_N, dob.pi.ki_V_per_Ns, dob.q.tau_s
    b0, a1, a0 = NOM.beta0, NOM.alpha1, NOM.alpha0
    closed = control.tf([kp + a1 / (b0 * tau), ki + kp / tau + a0 / (b0 * tau), ki / tau], [1.0, 0.0, 0.0])
    for w in (1.0, 1e3):
        assert complex(K_y(1j * w)) == pytest.approx(complex(closed(1j * w)), rel=1e-9)
    assert sum(abs(p) < 1e-9 for p in control.poles(K_y)) == 2  # two integrators: type 2


def test_limit_cycle_map_writes_the_table_and_the_figure(tmp_path):
    from tsmdob.sweep.limit_cycle_map import get_parameter, limit_cycle_map, set_parameter

    assert get_parameter(set_parameter(REAL, "q_time_constant_s", 2e-3), "controller.q_time_constant_s") == 2e-3
    with pytest.raises(ValueError, match="map parameter must be one of"):
        set_parameter(REAL, "tau", 1.0)
    df = limit_cycle_map(None, "q_time_constant_s", "integral_gain_V_per_Ns", [1e-3, 3e-3], [300.0, 1000.0],
                         out_dir=tmp_path, workers=1, echo=lambda *a: None)
    assert len(df) == 4 and (tmp_path / "limit_cycle_map.png").exists()
    row = df[(df["q_time_constant_s"] == 1e-3) & (df["integral_gain_V_per_Ns"] == 1000.0)].iloc[0]
    # that grid point is Table 4's design: the map's full orbit equals a 1 us simulation of it
    assert row["full_orbit_amplitude_N"] == pytest.approx(_simulated(PIDOB.from_params(NOM))[0], rel=0.02)
    assert main(["analyze", "--map", "q_time_constant_s", "tau_s", "--out", str(tmp_path / "x")]) == 2


def test_loop_transfers_in_sliding_and_sticking():
    import control

    L = loop_transfers(REAL, PIDOB.from_params(NOM), 5.0)
    # sliding: the type-2 controller on the compliance-aware plant, stable with a margin
    # (the linear loop alone does not oscillate)
    gm, pm, _, wc = control.margin(L["sliding"])
    assert pm > 10.0 and 50.0 < wc / (2 * np.pi) < 2000.0
    # sticking: every segment held by sigma N_i; the distal force hardly answers the
    # voltage at all (the loop is all but open, so K_y's double integrator ramps)
    from tsmdob.plant import plant_model

    T_op = 5.0 / REAL.link.force_per_tension
    assert abs(control.dcgain(plant_model(REAL).linear_sticking(T_op))) < 1e-6 * REAL.dc_gain_N_per_V
    w = 2 * np.pi * 260.0  # at the cycle's frequency, too
    assert abs(complex(L["sticking"](1j * w))) < 1e-6 * abs(complex(L["sliding"](1j * w)))


def test_compliance_aware_nominal_model_in_the_dob_and_analyze(tmp_path):
    from tsmdob.control import compliance_aware_coefficients

    dob = PIDOB(PI.from_params(NOM), NOM, nominal_model="compliance_aware")
    assert dob.nominal_coefficients() == compliance_aware_coefficients(NOM)
    with pytest.raises(ValueError, match="controller.nominal_model must be one of"):
        PIDOB(PI.from_params(NOM), NOM, nominal_model="second_order")
    s = scenario_from_dict({**scenario_to_dict(paper_scenario()),
                            "simulation": {**scenario_to_dict(paper_scenario())["simulation"],
                                           "nominal_model": "compliance_aware"}})
    assert s.controllers()["pi_dob"].nominal_model == "compliance_aware"
    res = analyze_scenario(s, limit_cycle=False)
    box = res["compliance_aware"]["alpha1_box_H"]
    assert box[0] > 2 * NOM.alpha1 and res["compliance_aware"]["theorem1_applies"]


def test_the_p_dob_is_type_1_and_tracks_without_error_on_any_plant_of_the_set():
    import control

    from tsmdob.control import first_order_plant
    from tsmdob.sim import PDOB

    dob = PDOB.from_params(NOM)
    K_r, K_y = dob.equivalent()
    ss = dob.state_space().ss()
    for w in (1.0, 30.0, 1e3, 3e4):
        assert complex(ss[0, 0](1j * w)) == pytest.approx(complex(K_r(1j * w)), rel=1e-9)
        assert complex(ss[0, 1](1j * w)) == pytest.approx(-complex(K_y(1j * w)), rel=1e-9)
    assert sum(abs(p) < 1e-9 for p in control.poles(control.minreal(K_y, verbose=False))) == 1  # type 1
    # the DOB makes the loop P_n at DC for any plant, and the feedforward r / P_n(0) then
    # gives y = r: the closed loop's gain tends to 1 as s -> 0 (python-control, mismatched plant)
    for plant in (REAL, NOM):
        P = first_order_plant(plant)
        T = P * K_r / (1 + P * K_y)
        assert abs(complex(T(1e-7j)) - 1.0) < 1e-6


def test_the_p_dob_does_not_hunt_where_pi_dob_does():
    from tsmdob.sim import PDOB

    tail = {}
    for ctrl in (PDOB.from_params(NOM), PIDOB.from_params(NOM)):
        r = simulate(REAL, ctrl, Step(5.0), 0.4)
        t = r.time > 0.3
        tail[ctrl.kind] = (np.ptp(r.force[t]), np.mean(r.reference[t] - r.force[t]))
    # measured: P+DOB 5 mN peak to peak and 2 mN mean error; PI+DOB's limit cycle 1.7 N
    assert tail["p_dob"][0] < 0.02 * tail["pi_dob"][0]
    assert abs(tail["p_dob"][1]) < 0.005 * 5.0
