"""The chain screen: the linear segment chain in closed loop with a controller, against
python-control, and its verdict on a design that diverged and on Table 4's."""

import control
import numpy as np
import pytest

from tsmdob.design.tune import candidate_scenario
from tsmdob.plant import plant_model
from tsmdob.scenario import paper_scenario
from tsmdob.sim import as_state_space
from tsmdob.sim.chain_stability import (
    GROWTH_LIMIT_PER_S,
    box_vertices,
    chain_growth_rate,
    chain_screen,
    closed_loop_matrix,
)

SCN = paper_scenario()
#: the P+DOB certified on the first-order model that diverged on 9 of 200 plants (README)
DIVERGED = {"proportional_gain_V_per_N": 2.94, "q_time_constant_s": 0.70e-3}


@pytest.mark.parametrize("coupling", ["stall", "dynamic"])
def test_the_closed_loop_matrix_has_python_controls_poles(coupling):
    ctrl = candidate_scenario(SCN, "p_dob", {}).controllers()["p_dob"]
    P = plant_model(SCN.params, coupling).linear_frictionless()
    K = as_state_space(ctrl, SCN.params, SCN.nominal).ss()[0, 1]
    want = np.sort_complex(np.asarray(control.feedback(P, K, sign=1).poles()))
    got = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(P, K)))
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.max(np.abs(want)))
    with pytest.raises(ValueError, match="strictly proper"):
        closed_loop_matrix(control.ss(-1.0, 1.0, 1.0, 0.5), K)


def test_the_chain_screen_rejects_the_diverging_p_dob_and_passes_table4s():
    vertices = box_vertices(SCN.params, SCN.uncertainty_set(0.1))
    assert len(vertices) == 2 ** len(SCN.uncertainty_set(0.1).intervals)
    table4 = chain_screen(vertices, candidate_scenario(SCN, "p_dob", {}).controllers()["p_dob"], nominal=SCN.nominal)
    bad = chain_screen(vertices, candidate_scenario(SCN, "p_dob", DIVERGED).controllers()["p_dob"],
                       nominal=SCN.nominal)
    assert table4["ok"] and not bad["ok"]
    # measured when written: Table 4's worst 87 /s at 77 kHz; the diverging one 13 900 /s at
    # 11 kHz on every vertex; the limit lies about 11x from both
    assert table4["worst_growth_per_s"] < GROWTH_LIMIT_PER_S / 5
    assert bad["worst_growth_per_s"] > 5 * GROWTH_LIMIT_PER_S and len(bad["over_limit"]) == len(vertices)
    assert 5e3 < bad["worst_frequency_Hz"] < 2e4  # the chain's first modes, not the electrics
    # the sticking chain (Dahl's pre-sliding springs at the hold) tells them apart too
    stick = chain_growth_rate(SCN.params, candidate_scenario(SCN, "p_dob", DIVERGED).controllers()["p_dob"],
                              chain="sticking", nominal=SCN.nominal)
    assert stick[0] > GROWTH_LIMIT_PER_S
    with pytest.raises(ValueError, match="chain must be one of frictionless, sticking"):
        chain_growth_rate(SCN.params, "pi", chain="rigid", nominal=SCN.nominal)


def test_a_non_integer_sticking_tension_builds():
    # python-control refuses '.' in a system's name: the sticking model at 25.0056 N failed
    P = plant_model(SCN.params, "stall").linear_sticking(25.0056)
    assert "." not in P.name
