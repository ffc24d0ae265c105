"""Theorem 1's report, robustly_stable, tau* and design_q_filter against hand-derived
values: the nominal poles of a second-order characteristic polynomial, p_f of (16b) at the
ends of the gain-ratio range, the P loop's tau* = 1/2 (test_theorem1.py), and the
root-locus bound K_max of (s + 1)^n - 1 + K from the Routh conditions."""

import dataclasses
import math

import control
import numpy as np
import pytest

from tsmdob.control import QFilter
from tsmdob.robust import CoefficientUncertainty, check_theorem1, design_q_filter, robustly_stable, tau_star
from tsmdob.robust.theorem1 import qfilter_admissible

# the P loop of test_theorem1.py: P = 1/(s + a0), a0 in [-3, -2.5]; P_n = 1/(s + 1); C = 1;
# delta = tau s^2 + (1 + tau (1 + a0)) s + 2, Hurwitz iff tau < 1/|1 + a0| -> tau* = 1/2
P_BOX = CoefficientUncertainty((1.0,), (1.0,), (1.0, -3.0), (1.0, -2.5))
PN, C1 = control.tf([1.0], [1.0, 1.0]), control.tf([1.0], [1.0])
# a box that is stable for every tau: P = b/(s + a0), b in [1, 2], a0 in [1, 2], with the same
# P_n and C: delta = tau s^2 + (b (1 + tau) + tau a0) s + 2 b, every coefficient > 0
SAFE_BOX = CoefficientUncertainty((1.0,), (2.0,), (1.0, 1.0), (1.0, 2.0))


def test_qfilter_admissible_needs_nu_q_at_least_nu():
    Q1, Q2 = QFilter.first_order(1e-3), QFilter.binomial(2, 2, 1e-3)
    assert qfilter_admissible(Q1, 1) == (True, "")
    assert qfilter_admissible(Q2, 2) == (True, "")
    assert qfilter_admissible(Q2, 1) == (True, "")
    assert qfilter_admissible(Q1, 2) == (False, "Q's relative degree 1 is below the plant's 2: P_n^-1 Q is "
                                                "improper, the DOB cannot be built")


def test_report_values_on_a_pi_loop():
    # P = b / (s^2 + 3 s + a0), b in [2, 4], a0 in [1, 2]; P_n = 3 / (s^2 + 3 s + 1.5); C = 1 + 2/s
    unc = CoefficientUncertainty((2.0,), (4.0,), (1.0, 3.0, 1.0), (1.0, 3.0, 2.0))
    Pn, C = control.tf([3.0], [1.0, 3.0, 1.5]), control.tf([1.0, 2.0], [1.0, 0.0])
    Q = QFilter.binomial(2, 2, 1e-3)
    rep = check_theorem1(unc, Pn, C, Q)
    # D_n D_C + N_n N_C = s^3 + 3 s^2 + 1.5 s + 3 s + 6 = s^3 + 3 s^2 + 4.5 s + 6: 3 * 4.5 > 6, stable
    want = np.roots([1.0, 3.0, 4.5, 6.0])
    np.testing.assert_allclose(np.sort_complex(rep.nominal_poles), np.sort_complex(want), rtol=1e-9)
    assert rep.nominal_stable is True and rep.minimum_phase is True and rep.numerator_degree == 0
    # lim P / P_n = b / 3 over b in [2, 4]
    assert rep.gain_ratio_range == (pytest.approx(2.0 / 3.0), pytest.approx(4.0 / 3.0))
    # (16b) with Q(s; 1) = 1 / (s + 1)^2: p_f = s^2 + 2 s + 1 + (g - 1) = s^2 + 2 s + g
    np.testing.assert_allclose(rep.p_f_lower, [1.0, 2.0, 2.0 / 3.0], rtol=1e-12)
    np.testing.assert_allclose(rep.p_f_upper, [1.0, 2.0, 4.0 / 3.0], rtol=1e-12)
    assert rep.fast_polynomial_stable is True and rep.q_admissible is True and rep.q_message == ""
    assert rep.assumption1.ok and rep.conditions_hold
    # a first-order Q is not admissible for this relative-degree-2 box
    rep1 = check_theorem1(unc, Pn, C, QFilter.first_order(1e-3))
    assert rep1.q_admissible is False and "below the plant's 2" in rep1.q_message and not rep1.conditions_hold
    # an unstable nominal loop: C = -2 gives s^2 + 3 s + 1.5 - 6
    rep2 = check_theorem1(unc, Pn, control.tf([-2.0], [1.0]), Q)
    assert rep2.nominal_stable is False and not rep2.conditions_hold
    np.testing.assert_allclose(np.sort(rep2.nominal_poles.real), np.sort(np.roots([1.0, 3.0, -4.5]).real))


def test_each_condition_is_needed():
    unc = CoefficientUncertainty((2.0,), (4.0,), (1.0, 3.0, 1.0), (1.0, 3.0, 2.0))
    rep = check_theorem1(unc, control.tf([3.0], [1.0, 3.0, 1.5]), control.tf([1.0, 2.0], [1.0, 0.0]),
                         QFilter.binomial(2, 2, 1e-3))
    assert rep.conditions_hold
    for name in ("nominal_stable", "minimum_phase", "fast_polynomial_stable", "q_admissible"):
        assert not dataclasses.replace(rep, **{name: False}).conditions_hold, name
    bad_a1 = dataclasses.replace(rep.assumption1, order_ok=False)
    assert not dataclasses.replace(rep, assumption1=bad_a1).conditions_hold


def test_minimum_phase_of_constant_and_polynomial_numerators():
    Pn, C, Q = control.tf([1.0], [1.0, 2.0, 1.0]), control.tf([1.0], [1.0]), QFilter.binomial(2, 2, 1e-3)
    den = ((1.0, 2.0, 1.0), (1.0, 2.0, 1.0))
    # a constant numerator is minimum phase unless its interval holds 0 (ends included)
    for lo, hi, want in ((0.5, 1.0, True), (-1.0, -0.5, True), (-1.0, 1.0, False), (0.0, 1.0, False),
                         (-1.0, 0.0, False)):
        rep = check_theorem1(CoefficientUncertainty((lo,), (hi,), *den), Pn, C, Q)
        assert rep.minimum_phase is want, (lo, hi)
    # N = b1 s + b0: Hurwitz for every b1 in [1, 2] and b0 in [0.5, 1]; not when b0 may be < 0
    den3 = ((1.0, 2.0, 2.0, 1.0), (1.0, 2.0, 2.0, 1.0))
    Pn3 = control.tf([1.0, 1.0], [1.0, 2.0, 2.0, 1.0])
    rep = check_theorem1(CoefficientUncertainty((1.0, 0.5), (2.0, 1.0), *den3), Pn3, C, Q)
    assert rep.minimum_phase is True and rep.numerator_degree == 1
    rep = check_theorem1(CoefficientUncertainty((1.0, -0.5), (2.0, 1.0), *den3), Pn3, C, Q)
    assert rep.minimum_phase is False
    # a leading numerator interval holding 0 is not minimum phase, whatever the rest
    rep = check_theorem1(CoefficientUncertainty((0.0, 0.5), (2.0, 1.0), *den3), Pn3, C, Q)
    assert rep.minimum_phase is False


def test_fast_polynomial_over_a_gain_ratio_range_with_a_sign_change():
    # b in [-1, 2]: lim P/P_n passes through 0, and p_f = s + g has a root at -g >= 0 there
    unc = CoefficientUncertainty((-1.0,), (2.0,), (1.0, 1.0), (1.0, 2.0))
    rep = check_theorem1(unc, PN, C1, QFilter.first_order(1e-3))
    assert rep.gain_ratio_range == (pytest.approx(-1.0), pytest.approx(2.0))
    assert rep.fast_polynomial_stable is False
    # and entirely negative: p_f = s + g with g < 0
    unc = CoefficientUncertainty((-2.0,), (-1.0,), (1.0, 1.0), (1.0, 2.0))
    assert check_theorem1(unc, PN, C1, QFilter.first_order(1e-3)).fast_polynomial_stable is False
    # entirely positive: s + g, g in [1, 2]
    unc = CoefficientUncertainty((1.0,), (2.0,), (1.0, 1.0), (1.0, 2.0))
    assert check_theorem1(unc, PN, C1, QFilter.first_order(1e-3)).fast_polynomial_stable is True


def test_robustly_stable_verdicts_and_counterexample():
    v = robustly_stable(P_BOX, PN, C1, QFilter.first_order(1.0), 0.45)
    assert v.ok and bool(v) and v.tau_s == 0.45 and v.counterexample is None
    # three coefficients (b, alpha_1, alpha_0): 3 * 2^2 edges
    assert v.edges_tested == 12
    bad = robustly_stable(P_BOX, PN, C1, QFilter.first_order(1.0), 0.55)
    assert not bad.ok and not bool(bad) and bad.tau_s == 0.55
    assert P_BOX.contains(bad.counterexample, rtol=1e-12)
    # its delta is (15) for that plant, and unstable: the worst plant has a0 below -1 - 1/0.55
    N, D = bad.counterexample.num[0][0], bad.counterexample.den[0][0]
    a0 = D[-1] / D[0]
    assert a0 < -1.0 - 1.0 / 0.55 + 1e-9
    # (15) with D_n = s + 1, D_C = N_C = N_n = N_Q = 1, D_Q = 0.55 s + 1:
    # N (D_n D_C N_Q + N_n N_C D_Q) + D D_C N_n (D_Q - N_Q) = N (1.55 s + 2) + D 0.55 s
    want = np.polyadd(np.polymul(N, [1.55, 2.0]), np.polymul(D, [0.55, 0.0]))
    np.testing.assert_allclose(np.trim_zeros(bad.counterexample_delta, "f"), want, rtol=1e-9, atol=1e-12)
    assert np.max(np.roots(want).real) >= -1e-12
    # a multi-coefficient numerator box: the directions of each numerator coefficient
    unc = CoefficientUncertainty((1.0, 1.0), (1.0, 1.0), (1.0, 3.0, 2.0), (1.0, 3.0, 2.0))
    Pn = control.tf([1.0, 1.0], [1.0, 3.0, 2.0])
    assert robustly_stable(unc, Pn, C1, QFilter.first_order(1e-2), 1e-2).ok


def test_tau_star_brackets_one_half():
    ts = tau_star(P_BOX, PN, C1, QFilter.first_order(1.0))  # the defaults: 1e-7 .. 1, rtol 1e-3
    assert ts.bounded and ts.rtol == 1e-3
    assert ts.lower_s <= 0.5 <= ts.upper_s and ts.upper_s / ts.lower_s <= 1.0 + 1e-3
    assert ts.tau_star_s == ts.lower_s
    assert robustly_stable(P_BOX, PN, C1, QFilter.first_order(1.0), ts.lower_s).ok
    assert not ts.counterexample.ok and ts.counterexample.tau_s == ts.upper_s
    ts = tau_star(P_BOX, PN, C1, QFilter.first_order(1.0), tau_min=1e-3, tau_max=10.0, grid=9, rtol=1e-6)
    assert ts.tau_star_s == pytest.approx(0.5, rel=1.1e-6) and ts.upper_s / ts.lower_s <= 1.0 + 1e-6


def test_tau_star_unbounded_and_failing_from_the_start():
    ts = tau_star(SAFE_BOX, PN, C1, QFilter.first_order(1.0))
    assert (ts.tau_star_s, ts.lower_s, ts.upper_s, ts.bounded, ts.counterexample) == (1.0, 1.0, math.inf, False,
                                                                                       None)
    ts = tau_star(SAFE_BOX, PN, C1, QFilter.first_order(1.0), tau_max=3.0, grid=4)
    assert ts.tau_star_s == 3.0 and not ts.bounded
    # the loop fails at every tau: P_n(s) = 1/(s + 1) with C = -5: the nominal loop is unstable
    ts = tau_star(SAFE_BOX, PN, control.tf([-5.0], [1.0]), QFilter.first_order(1.0))
    assert (ts.tau_star_s, ts.lower_s, ts.upper_s, ts.bounded) == (0.0, 0.0, 1e-7, True)
    assert ts.counterexample is not None and not ts.counterexample.ok and ts.counterexample.tau_s == 1e-7


@pytest.mark.parametrize("n,k_max", [(3, 9.0), (4, 5.0)])
def test_design_q_filter_root_locus_bound(n, k_max):
    # (s + 1)^n without its constant, plus K: Routh gives K < 9 for n = 3 (3 * 3 > K) and
    # K < 5 for n = 4 (a b c > c^2 + a^2 d with a = c = 4, b = 6)
    Q = design_q_filter(n, (0.5, 2.0), tau_s=2e-3)
    a0 = k_max / (2.0 * 2.0)
    den = [float(math.comb(n, j)) for j in range(n)] + [a0]
    np.testing.assert_allclose(Q.denominator, den, rtol=1e-6)
    np.testing.assert_allclose(Q.numerator, [a0], rtol=1e-6)
    assert Q.numerator[0] == Q.denominator[-1] and Q.tau_s == 2e-3 and Q.relative_degree == n
    Q3 = design_q_filter(n, (0.5, 2.0), margin=3.0)
    assert Q3.numerator[0] == pytest.approx(k_max / (3.0 * 2.0), rel=1e-6) and Q3.tau_s == 1.0
    # p_f = D_Q + (g - 1) a_0 is Hurwitz over the whole range, and at g = 2.2 margin 2 still
    for g in (0.5, 1.0, 2.0):
        assert np.max(np.roots(np.array(Q.denominator) + np.r_[np.zeros(n), (g - 1.0) * a0]).real) < 0
    assert np.max(np.roots(np.array(den[:-1] + [k_max * 1.01])).real) > 0  # K_max is the bound


def test_design_q_filter_low_orders_and_refusals():
    for n in (1, 2):
        Q = design_q_filter(n, (0.5, 2.0), tau_s=1e-3)
        assert Q.numerator == (1.0,) and Q.denominator == tuple(float(math.comb(n, j)) for j in range(n + 1))
    assert design_q_filter(3, (1.0, 1.0)).numerator[0] == pytest.approx(9.0 / 2.0, rel=1e-6)
    assert design_q_filter(2.0, (0.5, 2.0)).relative_degree == 2
    msg = ("gain_ratio_range must be 0 < lower <= upper, got {!r} (a sign change of the high-frequency gain "
           "cannot be handled by any Q)")
    for bad in ((0.0, 1.0), (-1.0, 1.0), (2.0, 1.0)):
        with pytest.raises(ValueError) as err:
            design_q_filter(1, bad)
        assert str(err.value) == msg.format(bad)
    with pytest.raises(ValueError) as err:
        design_q_filter(0, (0.5, 2.0))
    assert str(err.value) == "relative_degree must be >= 1, got 0"


def test_p_f_with_a_numerator_of_degree_one():
    # Q = (2 tau s + 1) / (tau s + 1)^2 (binomial 2, relative degree 1): (16b) at tau = 1 is
    # p_f = s^2 + 2 s + 1 + (g - 1)(2 s + 1) = s^2 + 2 g s + g, g = b / 3 over b in [2, 4]
    unc = CoefficientUncertainty((2.0,), (4.0,), (1.0, 3.0), (1.0, 3.0))
    rep = check_theorem1(unc, control.tf([3.0], [1.0, 3.0]), control.tf([1.0, 2.0], [1.0, 0.0]),
                         QFilter.binomial(2, 1, 1e-3))
    for got, g in ((rep.p_f_lower, 2.0 / 3.0), (rep.p_f_upper, 4.0 / 3.0)):
        np.testing.assert_allclose(got, [1.0, 2.0 * g, g], rtol=1e-12)
    assert rep.fast_polynomial_stable is True


def test_tau_star_scan_stops_at_tau_max_and_reports_its_rtol():
    # the P loop fails only above tau = 1/2: a scan up to 0.3 finds no failure
    ts = tau_star(P_BOX, PN, C1, QFilter.first_order(1.0), tau_max=0.3)
    assert (ts.tau_star_s, ts.bounded, ts.rtol) == (0.3, False, 1e-3)
    ts = tau_star(SAFE_BOX, PN, control.tf([-5.0], [1.0]), QFilter.first_order(1.0), rtol=1e-2)
    assert ts.rtol == 1e-2 and ts.tau_star_s == 0.0


def test_design_q_filter_a0_is_k_max_over_margin_exactly():
    # K_max = 9 for n = 3: the locus probe starts 1e-9 inside, and a_0 adds it back
    assert design_q_filter(3, (0.5, 2.0)).numerator[0] == pytest.approx(9.0 / 4.0, rel=1e-11, abs=0)
