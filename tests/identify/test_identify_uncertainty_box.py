"""A scenario's optional strict [uncertainty] table: analyze and sweeps use the box as given."""

import math

import pytest

from tsmdob import params as P
from tsmdob.scenario import ConfigError, analyze_scenario, scenario_from_dict, scenario_to_dict
from tsmdob.sweep.sampling import draw_samples, uncertainty_set


def _scenario(**box):
    data = P.params_to_dict(P.load_preset("lee2025-real"))
    data["uncertainty"] = box
    return data


def test_the_box_round_trips_and_sweeps_draw_inside_it():
    s = scenario_from_dict(_scenario(coulomb_coefficient=[0.14, 0.16], efficiency=[0.6, 0.64]))
    assert scenario_from_dict(scenario_to_dict(s)).uncertainty == s.uncertainty
    unc = uncertainty_set(s, margin=0.5)  # the given box, not widened by the margin
    assert set(unc.intervals) == {"coulomb_coefficient", "efficiency"}
    assert unc.bounds("efficiency") == (0.6, 0.64)
    spec = {"scenario": scenario_to_dict(s), "margin": 0.5, "seed": 1, "method": "uniform", "samples": 8}
    for _, vals, _ in draw_samples(spec, range(8)):
        assert 0.14 <= vals["coulomb_coefficient"] <= 0.16 and 0.6 <= vals["efficiency"] <= 0.64


def test_analyze_decides_over_the_given_box():
    s = scenario_from_dict(_scenario(coulomb_coefficient=[0.14, 0.16]))
    res = analyze_scenario(s, limit_cycle=False).to_dict()
    assert res["uncertainty"]["given"] is True
    assert res["uncertainty"]["physical"] == {"coulomb_coefficient": [0.14, 0.16]}
    # beta_0 (17) at the box's ends: eta n_g rho_r K_t exp(-mu l/r)/(rho_l h), the real preset's
    # Table 3 values; nothing else varies (no margin around the nominal)
    b = 0.621 * 70 * 0.01 * 7.68e-3 / (0.01 * 0.05)
    lo, hi = res["assumption1_details"]["leading_numerator"]
    assert lo == pytest.approx(b * math.exp(-0.16 * 0.2 / (0.4 / math.pi)), rel=1e-9)
    assert hi == pytest.approx(b * math.exp(-0.14 * 0.2 / (0.4 / math.pi)), rel=1e-9)
    assert res["assumption1_details"]["leading_denominator"] == [0.18e-3, 0.18e-3]


@pytest.mark.parametrize("box, match", [
    ({"youngs_modulus_Pa": [1e11, 2e11]}, "unknown uncertain parameter 'youngs_modulus_Pa'"),
    ({"efficiency": [0.7, 0.6]}, "interval is empty"),
    ({"efficiency": 0.6}, r"uncertainty.efficiency must be \[lower, upper\]"),
    ({"efficiency": ["a", 0.6]}, r"uncertainty.efficiency\[0\] must be a real number"),
])
def test_bad_boxes_are_refused_by_name(box, match):
    with pytest.raises(ConfigError, match=match):
        scenario_from_dict(_scenario(**box))
