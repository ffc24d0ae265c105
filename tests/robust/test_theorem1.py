"""Theorem 1 verdicts and tau* against hand-derived cases, and the paper's design."""

import json

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.cli import main
from tsmdob.control import QFilter, first_order_plant, pi_controller
from tsmdob.control.loop import DOBLoop
from tsmdob.robust import (
    CoefficientUncertainty,
    PhysicalUncertainty,
    check_theorem1,
    design_q_filter,
    robustly_stable,
    stability_interval,
    tau_star,
)

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def test_tau_star_closed_form_first_order_p_loop():
    # P = 1/(s + a0), a0 in [-3, -2.5] (unstable); P_n = 1/(s + 1); C = 1; Q = 1/(tau s + 1).
    # delta = tau s^2 + (1 + tau (1 + a0)) s + 2: Hurwitz iff tau < 1/|1 + a0|, worst a0 = -3
    # -> tau* = 1/2.
    unc = CoefficientUncertainty((1.0,), (1.0,), (1.0, -3.0), (1.0, -2.5))
    Pn, C = control.tf([1.0], [1.0, 1.0]), control.tf([1.0], [1.0])
    Q = QFilter.first_order(1.0)
    ts = tau_star(unc, Pn, C, Q, tau_min=1e-3, tau_max=10.0, rtol=1e-4)
    assert ts.bounded and ts.lower_s <= 0.5 <= ts.upper_s
    assert ts.tau_star_s == pytest.approx(0.5, rel=2e-4)
    bad = ts.counterexample
    assert not bad.ok and np.max(np.roots(bad.counterexample_delta).real) >= 0
    # the counterexample is a plant of the box that really is unstable in the loop
    loop = DOBLoop(bad.counterexample, Pn, C, QFilter.first_order(bad.tau_s))
    assert np.max(np.roots(loop.delta()).real) >= 0
    assert robustly_stable(unc, Pn, C, Q, 0.45).ok


def test_first_order_pi_loop_is_robust_for_all_tau():
    # For P = b/(a1 s + a0) with positive coefficients, PI and Q = 1/(tau s + 1),
    # delta = bn tau a1 s^3 + (b an1 + tau bn (b kP + a0)) s^2 + (b an0 + b bn kP + b bn kI tau) s
    #         + b bn kI, whose Routh condition c2 c1 > c3 c0 holds for every tau > 0.
    unc = PhysicalUncertainty.around(REAL, NOM, margin=0.1).coefficients()
    Pn, C = first_order_plant(NOM), pi_controller(0.1, 1000.0)
    for tau in (1e-6, 1e-3, 1.0, 100.0):
        assert robustly_stable(unc, Pn, C, QFilter.first_order(tau), tau).ok
    # sampling agrees
    rng = np.random.default_rng(3)
    for coeffs in unc.sample(rng, 200):
        loop = DOBLoop(unc.plant(coeffs), Pn, C, QFilter.first_order(1e-3))
        assert np.max(np.roots(loop.delta()).real) < 0


def test_paper_design_passes_every_condition():
    unc = PhysicalUncertainty.around(REAL, NOM, margin=0.1).coefficients()
    assert unc.contains(first_order_plant(REAL)) and unc.contains(first_order_plant(NOM))
    Pn, C = first_order_plant(NOM), pi_controller(0.1, 1000.0)
    rep = check_theorem1(unc, Pn, C, QFilter.first_order(1e-3))
    assert rep.conditions_hold
    poles = control.poles(control.feedback(Pn * C, 1))
    np.testing.assert_allclose(np.sort(rep.nominal_poles.real), np.sort(poles.real), rtol=1e-9)
    # gain ratio lim P/P_n = beta_0 alpha_n1 / (alpha_1 beta_n0): exact bounds from the box ends
    b_n, a_n = NOM.beta0, NOM.motor.inductance_H
    lo = unc.num_lower[0] / unc.den_upper[0] / (b_n / a_n)
    hi = unc.num_upper[0] / unc.den_lower[0] / (b_n / a_n)
    assert rep.gain_ratio_range == (pytest.approx(lo), pytest.approx(hi))
    ratio_real = (REAL.beta0 / REAL.motor.inductance_H) / (b_n / a_n)
    assert lo <= ratio_real <= hi


def test_physical_box_bounds_beta0_exactly():
    phys = PhysicalUncertainty.around(REAL, NOM, margin=0.05)
    lo, hi = phys.beta0_bounds()
    rng = np.random.default_rng(4)
    vals = [p.beta0 for p in phys.sample_params(rng, 300, "lhs")]
    assert lo <= min(vals) and max(vals) <= hi
    # exact: beta_0 is monotone in each parameter, so the box's vertices attain the bounds
    import itertools

    from tsmdob.robust.uncertainty import with_physical_values

    corners = [with_physical_values(phys.base, dict(zip(phys.intervals, c, strict=True))).beta0
               for c in itertools.product(*(phys.bounds(n) for n in phys.intervals))]
    assert min(corners) == pytest.approx(lo, rel=1e-12) and max(corners) == pytest.approx(hi, rel=1e-12)


def test_assumption1_reports_what_fails():
    a = CoefficientUncertainty((-1.0,), (1.0,), (1.0, 1.0), (2.0, 2.0)).assumption1()
    assert not a.ok and not a.leading_numerator_ok
    assert "leading numerator" in a.failures()[0]
    b = CoefficientUncertainty((1.0, 1.0), (1.0, 1.0), (1.0, 1.0), (1.0, 1.0)).assumption1()
    assert not b.order_ok and "nu" in b.failures()[0]
    with pytest.raises(ValueError, match="interval 0 is empty"):
        CoefficientUncertainty((2.0,), (1.0,), (1.0, 1.0), (2.0, 2.0))


def test_minimum_phase_check_finds_a_rhp_zero():
    # numerator s - 1 ... s + 1: the interval of beta_0 crosses 0, some plants have RHP zeros
    unc = CoefficientUncertainty((1.0, -1.0), (1.0, 1.0), (1.0, 2.0, 1.0), (1.0, 2.0, 1.0))
    rep = check_theorem1(unc, control.tf([1.0, 1.0], [1.0, 2.0, 1.0]), control.tf([1.0], [1.0]),
                         QFilter.first_order(0.01))
    assert not rep.minimum_phase


@pytest.mark.parametrize("nu", [1, 2, 3, 4])
def test_designed_q_makes_p_f_hurwitz_over_the_range(nu):
    g = (0.3, 4.0)
    Q = design_q_filter(nu, g)
    assert Q.relative_degree == nu
    NQ, DQ = Q.polynomials(1.0)
    for ratio in np.linspace(*g, 50):
        p_f = DQ + (ratio - 1.0) * np.concatenate([np.zeros(len(DQ) - len(NQ)), NQ])
        assert np.max(np.roots(p_f).real) < 0
    lo, hi = stability_interval(DQ, np.eye(len(DQ))[-1] * NQ[-1])
    assert g[0] - 1 > lo and g[1] - 1 < hi
    with pytest.raises(ValueError, match="gain_ratio_range"):
        design_q_filter(nu, (-1.0, 2.0))


def test_qfilter_validation():
    with pytest.raises(ValueError, match="relative degree must be >= 1"):
        QFilter((1.0, 1.0), (1.0, 1.0), 1e-3)
    with pytest.raises(ValueError, match="a_0 = c_0"):
        QFilter((2.0,), (1.0, 1.0), 1e-3)
    with pytest.raises(ValueError, match="qfilter.tau_s must be > 0"):
        QFilter.first_order(0.0)
    Q = QFilter.binomial(3, 2, 1e-3)
    assert Q.numerator == (3.0, 1.0) and Q.denominator == (1.0, 3.0, 3.0, 1.0)


def test_dob_loop_transfer_functions():
    Pn, C, Q = first_order_plant(NOM), pi_controller(0.1, 1000.0), QFilter.first_order(1e-3)
    w = 1j * np.logspace(0, 5, 30)
    same = DOBLoop(Pn, Pn, C, Q)  # P = P_n: S_DOB = 1 - Q, T_DOB = Q
    np.testing.assert_allclose(same.S_DOB(w), 1 - Q.tf()(w), rtol=1e-8)
    np.testing.assert_allclose(same.T_DOB(w), Q.tf()(w), rtol=1e-8)
    loop = DOBLoop(first_order_plant(REAL), Pn, C, Q)
    np.testing.assert_allclose(loop.S_DOB(w) + loop.T_DOB(w), 1.0, rtol=1e-8)
    # T_r + T_d C relation of (12) at P = P_n: T_r = P C/(1 + P C)
    np.testing.assert_allclose(same.T_r(w), control.feedback(Pn * C, 1)(w), rtol=1e-7)
    # the roots of delta are the poles of T_r (no cancellation for this plant)
    np.testing.assert_allclose(np.sort_complex(np.roots(loop.delta())),
                               np.sort_complex(control.poles(loop.T_r)), rtol=1e-6)
    assert loop.gain_ratio() == pytest.approx((REAL.beta0 / 0.18e-3) / (NOM.beta0 / 0.2e-3))


@pytest.mark.slow
def test_analyze_json(capsys):
    assert main(["analyze", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("assumption1", "nominal_stable", "minimum_phase", "fast_polynomial_stable",
                "robustly_stable_at_tau", "tau_star_s"):
        assert key in res and key in res["dynamic_coupling"]
    assert res["assumption1"] and res["nominal_stable"] and res["minimum_phase"]
    assert res["fast_polynomial_stable"] and res["robustly_stable_at_tau"]
    assert res["tau_star_details"]["tau_inside"]
    d = res["dynamic_coupling"]
    assert d["assumption1_details"]["nu"] == 3
    assert not d["nominal_stable"]  # Table 4's PI does not stabilise it
    assert max(p[0] for p in d["nominal_stable_details"]["poles"]) > 0
    assert not d["fast_polynomial_stable_details"]["q_admissible"]
    assert d["with_relative_degree_3_q"]["fast_polynomial_stable"]
    assert "Theorem 1 does not apply" in d["explanation"]


@pytest.mark.slow
def test_analyze_plots(tmp_path, capsys):
    assert main(["analyze", "--plots", str(tmp_path)]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"bode_dob.png", "root_locus_tau.png", ".tsmdob-run.json"}
    assert "(1a)" in capsys.readouterr().out
