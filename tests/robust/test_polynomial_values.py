"""robust.polynomials on hand-derived cases, value by value: the Hurwitz matrix's entries,
Kharitonov's four polynomials, segment and polytope verdicts with their counterexamples,
stability intervals of first- and second-order families, and the error messages whole.
Each expected value is worked out in the comment next to it, not taken from the code."""

import math

import numpy as np
import pytest

from tsmdob.robust import (
    interval_is_hurwitz,
    is_hurwitz,
    kharitonov_polynomials,
    polytope_is_hurwitz,
    segment_is_hurwitz,
    stability_interval,
)
from tsmdob.robust.polynomials import hurwitz_matrix


def _message(call, *args) -> str:
    with pytest.raises(ValueError) as err:
        call(*args)
    return str(err.value)


def test_hurwitz_matrix_entries():
    # a_0 s^3 + a_1 s^2 + a_2 s + a_3: H[i, j] = a_{2j - i + 1} (0 outside 0..n)
    np.testing.assert_array_equal(hurwitz_matrix([1.0, 2.0, 3.0, 4.0]),
                                  [[2.0, 4.0, 0.0], [1.0, 3.0, 0.0], [0.0, 2.0, 4.0]])
    np.testing.assert_array_equal(hurwitz_matrix([5.0, 7.0]), [[7.0]])
    assert hurwitz_matrix([3.0]).shape == (0, 0)
    H = hurwitz_matrix([1.0, 2.0, 3.0, 4.0, 5.0])
    # quartic: rows (a1 a3 0 0), (a0 a2 a4 0), (0 a1 a3 0), (0 a0 a2 a4)
    np.testing.assert_array_equal(H, [[2, 4, 0, 0], [1, 3, 5, 0], [0, 2, 4, 0], [0, 1, 3, 5]])


def test_is_hurwitz_edges():
    # leading zeros are dropped; an all-zero polynomial is the constant 0, not Hurwitz
    assert is_hurwitz([0.0, 0.0, 1.0, 2.0]) and not is_hurwitz([0.0, 0.0]) and not is_hurwitz([0.0, 1.0, 0.0])
    assert is_hurwitz([-2.0]) and is_hurwitz([-1.0, -3.0])
    # s^2 + 0 s + 1 and s^2 - s + 1; a missing term fails, a negative one fails
    assert not is_hurwitz([1.0, 0.0, 1.0]) and not is_hurwitz([2.0, 3.0, -1.0])
    # degree 5, (s + 1)^5 = s^5 + 5 s^4 + 10 s^3 + 10 s^2 + 5 s + 1, and a perturbation with
    # all coefficients positive but a pair of right-half-plane roots: (s^2 - 0.1 s + 4)(s + 1)^3
    assert is_hurwitz([1, 5, 10, 10, 5, 1])
    p = np.polymul([1.0, -0.1, 4.0], [1.0, 3.0, 3.0, 1.0])
    assert np.all(p > 0) and not is_hurwitz(p)
    # a sign change in the first column at the last row: s^3 + s^2 + s + 2 (a b = 1 < c = 2)
    assert not is_hurwitz([1.0, 1.0, 1.0, 2.0])
    assert is_hurwitz(np.array([1, 3, 3, 1], dtype=int))
    assert type(is_hurwitz([1.0, 1.0])) is bool and type(is_hurwitz([2.0])) is bool


def test_coefficient_messages():
    assert _message(is_hurwitz, []) == "coeffs must be a non-empty 1-D sequence, got []"
    assert _message(is_hurwitz, [[1.0, 2.0]]) == "coeffs must be a non-empty 1-D sequence, got [[1.0, 2.0]]"
    assert _message(is_hurwitz, [1.0, math.nan]) == "coeffs must be finite, got [1.0, nan]"
    assert _message(segment_is_hurwitz, [], [1.0]) == "p_a must be a non-empty 1-D sequence, got []"
    assert _message(segment_is_hurwitz, [1.0], [math.inf]) == "p_b must be finite, got [inf]"
    assert _message(stability_interval, [1.0, -1.0], [0.0, 1.0]) == "p0 must be Hurwitz, got [1.0, -1.0]"
    assert _message(stability_interval, [1.0, 1.0], []) == "p1 must be a non-empty 1-D sequence, got []"
    assert (_message(stability_interval, [1.0, 1.0], [1.0, 0.0, 0.0])
            == "p1 must not have a higher degree than p0 (the degree would change at q = 0)")
    assert (_message(kharitonov_polynomials, [1.0, 3.0], [2.0, 2.0])
            == "interval 1 is empty: lower 3.0 > upper 2.0")
    assert (_message(kharitonov_polynomials, [1.0, 1.0, 1.0], [2.0, 2.0])
            == "lower and upper must have the same length, got 3 and 2")
    assert (_message(kharitonov_polynomials, [0.0, 1.0], [1.0, 2.0])
            == "the leading coefficient's interval [0.0, 1.0] contains 0: the degree would drop")
    assert _message(kharitonov_polynomials, [-1.0, 1.0], [0.0, 2.0]).startswith("the leading coefficient's "
                                                                                  "interval [-1.0, 0.0]")
    assert _message(kharitonov_polynomials, [math.nan], [1.0]) == "lower must be finite, got [nan]"
    assert _message(kharitonov_polynomials, [1.0], [math.nan]) == "upper must be finite, got [nan]"
    assert (_message(polytope_is_hurwitz, [1.0, 1.0], [[0.0, 1.0], [0.0, 2.0]], [0.0, 1.0], [1.0, 0.5])
            == "interval 1 is empty: lower 1.0 > upper 0.5")
    assert (_message(polytope_is_hurwitz, [1.0, 1.0], [[0.0, 1.0]], [0.0, 1.0], [1.0, 2.0])
            == "lower and upper must have one bound per direction (1)")
    assert (_message(polytope_is_hurwitz, [1.0, 1.0], [[0.0, 1.0]], [0.0], [1.0, 2.0])
            == "lower and upper must have one bound per direction (1)")
    assert (_message(polytope_is_hurwitz, [1.0, 1.0], [[0.0, 1.0], []], [0.0, 0.0], [1.0, 1.0])
            == "directions[1] must be a non-empty 1-D sequence, got []")
    assert (_message(polytope_is_hurwitz, [], [[0.0, 1.0]], [0.0], [1.0])
            == "p0 must be a non-empty 1-D sequence, got []")


def test_kharitonov_polynomials_are_the_four_patterns():
    # c_0 + c_1 s + ... + c_5 s^5 with bounds l_k = k + 1, u_k = k + 1.5 (ascending powers):
    # K1 = (l l u u l l), K2 = (u u l l u u), K3 = (l u u l l u), K4 = (u l l u u l)
    lo_asc = np.arange(6) + 1.0
    hi_asc = lo_asc + 0.5
    ks = kharitonov_polynomials(lo_asc[::-1], hi_asc[::-1])
    pick = {"l": lo_asc, "u": hi_asc}
    want = []
    for pat in ("lluull", "uulluu", "luullu", "ulluul"):
        want.append(np.array([pick[c][j] for j, c in enumerate(pat)])[::-1])
    assert len(ks) == 4
    for got, w in zip(ks, want, strict=True):
        np.testing.assert_array_equal(got, w)
    # a negative leading interval: the box is negated, [-u, -l]
    ks = kharitonov_polynomials([-2.0, -4.0], [-1.0, -3.0])
    # negated: c_1 in [1, 2], c_0 in [3, 4]; K1 = (l, l) ascending, K2 = (u, u)
    np.testing.assert_array_equal(ks[0], [1.0, 3.0])
    np.testing.assert_array_equal(ks[1], [2.0, 4.0])


def test_interval_is_hurwitz_needs_all_four():
    # s^2 + a s + b with a in [1, 2], b in [1, 3]: every member Hurwitz
    assert interval_is_hurwitz([1.0, 1.0, 1.0], [1.0, 2.0, 3.0])
    # s^3 + a s^2 + b s + c, a, b in [1, 2], c in [1, 3]: a = b = 1, c = 3 fails (1 < 3), and
    # only the Kharitonov polynomial (c, b, a) = (u, l, l) holds that corner
    assert not interval_is_hurwitz([1.0, 1.0, 1.0, 1.0], [1.0, 2.0, 2.0, 3.0])
    assert interval_is_hurwitz([1.0, 2.0, 2.0, 1.0], [1.0, 3.0, 3.0, 3.9])  # a b >= 4 > c
    assert not interval_is_hurwitz([1.0, 2.0, 2.0, 1.0], [1.0, 3.0, 3.0, 4.0])  # a b = 4 = c: on the axis


def test_segment_ends_degree_drop_and_signs():
    v = segment_is_hurwitz([1.0, -1.0], [1.0, 1.0])  # unstable at t = 0
    assert (v.ok, v.crossings, v.counterexample_t) == (False, (), 0.0)
    np.testing.assert_array_equal(v.counterexample, [1.0, -1.0])
    v = segment_is_hurwitz([1.0, 1.0], [1.0, 0.0])  # s at t = 1
    assert (v.ok, v.counterexample_t) == (False, 1.0)
    np.testing.assert_array_equal(v.counterexample, [1.0, 0.0])
    # s^2 + 2 s + 1 to -(2 s^2 + 3 s + 1): the leading coefficient 1 - 3 t vanishes at t = 1/3
    v = segment_is_hurwitz([1.0, 2.0, 1.0], [-2.0, -3.0, -1.0])
    assert not v.ok and not bool(v)
    assert v.crossings == (pytest.approx(1.0 / 3.0),) and v.counterexample_t == pytest.approx(1.0 / 3.0)
    np.testing.assert_allclose(v.counterexample, [0.0, 1.0 / 3.0, 1.0 / 3.0], atol=1e-15)
    # both ends with negative leading coefficients: -(s + 1)^2 to -(s + 1)(s + 2), Hurwitz throughout
    v = segment_is_hurwitz([-1.0, -2.0, -1.0], [-1.0, -3.0, -2.0])
    assert v.ok and bool(v) and v.counterexample is None and v.counterexample_t is None
    # constants and polynomials of unequal lengths
    assert segment_is_hurwitz([2.0], [3.0]).ok
    assert segment_is_hurwitz([0.0, 2.0], [5.0]).ok  # leading zeros of both ends are a lower degree
    assert segment_is_hurwitz([0.0, 1.0, 1.0], [0.0, 1.0, 3.0]).ok
    assert segment_is_hurwitz([1.0, 3.0, 2.0], [4.0, 1.0]).ok is False  # degree 2 to 1: 1 - t -> 0 at t = 1
    assert segment_is_hurwitz([1.0, 1.0], [1.0, 5.0]).crossings == ()


def test_segment_crossings_and_the_first_unstable_member():
    # s^3 + (1 + 2t) s^2 + (1 + 2t) s + 0.5 + 8t: a b - c = 4t^2 - 4t + 1/2 < 0 between
    # t = 1/2 -+ sqrt(2)/4; the counterexample is the midpoint of the first unstable stretch
    lo, hi = 0.5 - math.sqrt(2) / 4, 0.5 + math.sqrt(2) / 4
    v = segment_is_hurwitz([1.0, 1.0, 1.0, 0.5], [1.0, 3.0, 3.0, 8.5])
    assert v.crossings == (pytest.approx(lo, abs=1e-9), pytest.approx(hi, abs=1e-9))
    assert v.counterexample_t == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(v.counterexample, [1.0, 2.0, 2.0, 4.5], rtol=1e-9)
    # a segment leaving the stable set through its end at t = 1 only: s^2 + (1 - t) s + 1
    v = segment_is_hurwitz([1.0, 1.0, 1.0], [1.0, 1e-3, 1.0])
    assert v.ok


def test_segment_touching_the_boundary_inside():
    # s^3 + (1 + 2t) s^2 + (1 + 2t) s + 8t for t in [1/4, 3/4]: a b - c = (1 + 2t)^2 - 8t
    # = (2t - 1)^2 touches 0 at t = 1/2 (u = 1/2 below): s^3 + 2 s^2 + 2 s + 4 = (s + 2)(s^2 + 2)
    v = segment_is_hurwitz([1.0, 1.5, 1.5, 2.0], [1.0, 2.5, 2.5, 6.0])
    assert not v.ok
    assert v.counterexample_t == pytest.approx(0.5, abs=1e-6)
    np.testing.assert_allclose(v.counterexample, [1.0, 2.0, 2.0, 4.0], rtol=1e-6)


def test_stability_interval_of_low_orders():
    # constant 2 + q: q > -2, unbounded above
    assert stability_interval([2.0], [1.0]) == (-2.0, math.inf)
    # s + 1 - q: q < 1
    assert stability_interval([1.0, 1.0], [0.0, -1.0]) == (-math.inf, pytest.approx(1.0))
    # s^2 + s + 1 + q s: q > -1 (the s coefficient), unbounded above
    lo, hi = stability_interval([1.0, 1.0, 1.0], [0.0, 1.0, 0.0])
    assert lo == pytest.approx(-1.0) and hi == math.inf
    # s^2 + (3 + q) s + (2 - q): -3 < q < 2
    lo, hi = stability_interval([1.0, 3.0, 2.0], [0.0, 1.0, -1.0])
    assert (lo, hi) == (pytest.approx(-3.0), pytest.approx(2.0))
    # (1 + q) s^2 + (2 - q) s + 1: the degree drops at q = -1, the s term at q = 2
    lo, hi = stability_interval([1.0, 2.0, 1.0], [1.0, -1.0, 0.0])
    assert (lo, hi) == (pytest.approx(-1.0), pytest.approx(2.0))
    # a direction of lower degree is padded: s^2 + 2 s + 1 + q -> q > -1
    lo, hi = stability_interval([1.0, 2.0, 1.0], [1.0])
    assert lo == pytest.approx(-1.0) and hi == math.inf
    # the zero direction: every q
    assert stability_interval([1.0, 2.0, 1.0], [0.0, 0.0, 0.0]) == (-math.inf, math.inf)


def test_polytope_leading_coefficient_and_no_directions():
    # s + 1 + q s, q in [-2, 0]: the leading coefficient 1 + q passes 0
    v = polytope_is_hurwitz([1.0, 1.0], [[1.0, 0.0]], [-2.0], [0.0])
    assert not v.ok and v.edges_tested == 0
    np.testing.assert_array_equal(v.counterexample_q, [-2.0])
    np.testing.assert_array_equal(v.counterexample, [-1.0, 1.0])
    # it vanishes at a vertex: q in [-1, 0]
    v = polytope_is_hurwitz([1.0, 1.0], [[1.0, 0.0]], [-1.0], [0.0])
    assert not v.ok and v.counterexample_q.tolist() == [-1.0]
    # no directions: p0 alone
    v = polytope_is_hurwitz([1.0, 1.0], [], [], [])
    assert v.ok and v.edges_tested == 0 and v.counterexample is None and v.counterexample_q is None
    v = polytope_is_hurwitz([1.0, -1.0], [], [], [])
    assert not v.ok and v.counterexample_q.shape == (0,)
    np.testing.assert_array_equal(v.counterexample, [1.0, -1.0])


def test_polytope_edges_and_counterexample():
    # (s + 1)(s + 2) + q1 s + q2, q1 in [-1, 1], q2 in [-1, 1]: Hurwitz iff 3 + q1 > 0 and 2 + q2 > 0
    v = polytope_is_hurwitz([1.0, 3.0, 2.0], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [-1.0, -1.0], [1.0, 1.0])
    assert v.ok and bool(v) and v.edges_tested == 4 and v.counterexample is None
    # q2 in [-3, 1]: the constant term 2 + q2 reaches -1; the first edge tested (q1 moves,
    # q2 = -3) is unstable from its start
    v = polytope_is_hurwitz([1.0, 3.0, 2.0], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [-1.0, -3.0], [1.0, 1.0])
    assert not v.ok and not bool(v) and v.edges_tested == 1
    assert v.counterexample_q[1] == -3.0 and -1.0 <= v.counterexample_q[0] <= 1.0
    q = v.counterexample_q
    np.testing.assert_allclose(v.counterexample, [1.0, 3.0 + q[0], 2.0 + q[1]])
    # three directions: 3 * 2^2 = 12 edges; a direction longer than p0 pads p0
    v = polytope_is_hurwitz([1.0, 1.0], [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.1, 0.0, 0.0]],
                            [0.0, 0.0, 1.0], [1.0, 1.0, 2.0])
    assert v.ok and v.edges_tested == 12
    # a leading zero in every member is a lower degree, not a degree drop: s + 1 + q s + r
    v = polytope_is_hurwitz([0.0, 1.0, 1.0], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [0.0, 0.0], [1.0, 1.0])
    assert v.ok and v.edges_tested == 4
    # bounds as scalars for one direction
    assert polytope_is_hurwitz([1.0, 2.0], [[0.0, 1.0]], -1.0, 1.0).ok
    # an interior edge point unstable with stable vertices: s^2 + q1 s + q2 ... the pair of
    # test_polynomials: the counterexample lies on an edge, between the crossings
    pa, pb = np.array([1.0, 1.0, 1.0, 0.5]), np.array([1.0, 3.0, 3.0, 8.5])
    v = polytope_is_hurwitz(pa, [pb - pa], [0.0], [1.0])
    assert not v.ok and v.edges_tested == 1
    assert v.counterexample_q[0] == pytest.approx(0.5, abs=1e-9)


def test_kharitonov_sign_of_the_leading_interval():
    # a negative leading interval whose next coefficient is positive: the box is negated,
    # c_1 in [1, 2], c_0 in [-2, -1]; K1 = (l, l) ascending = (-2, 1), K2 = (u, u) = (-1, 2)
    ks = kharitonov_polynomials([-2.0, 1.0], [-1.0, 2.0])
    np.testing.assert_array_equal(ks[0], [1.0, -2.0])
    np.testing.assert_array_equal(ks[1], [2.0, -1.0])
    # a leading interval holding 0 while the next is negative
    assert "contains 0" in _message(kharitonov_polynomials, [-1.0, -3.0], [1.0, -2.0])
    # a positive leading interval below 1 is not negated
    ks = kharitonov_polynomials([0.5, 1.0], [0.8, 2.0])
    np.testing.assert_array_equal(ks[0], [0.5, 1.0])  # (c_0, c_1) = (l, l)
    np.testing.assert_array_equal(ks[1], [0.8, 2.0])


def test_segment_counterexample_is_the_middle_of_an_asymmetric_unstable_stretch():
    # s^3 + (1 + 2t) s^2 + (1 + 2t) s + 0.52 + 7.2t: a b - c = 4 (t - 0.2)(t - 0.6), unstable
    # for 0.2 < t < 0.6; the counterexample is the stretch's midpoint t = 0.4
    v = segment_is_hurwitz([1.0, 1.0, 1.0, 0.52], [1.0, 3.0, 3.0, 7.72])
    assert v.ok is False
    assert v.crossings == (pytest.approx(0.2, abs=1e-9), pytest.approx(0.6, abs=1e-9))
    assert v.counterexample_t == pytest.approx(0.4, abs=1e-9)
    np.testing.assert_allclose(v.counterexample, [1.0, 1.8, 1.8, 0.52 + 2.88], rtol=1e-9)


def test_segment_verdict_fields_are_exact():
    assert segment_is_hurwitz([1.0, 1.0, 1.0, 0.5], [1.0, 3.0, 3.0, 8.5]).ok is False
    assert segment_is_hurwitz([1.0, -1.0], [1.0, 1.0]).ok is False
    assert segment_is_hurwitz([1.0, 2.0, 1.0], [-2.0, -3.0, -1.0]).ok is False
    # the ray beyond t = 1 crosses at t = 2 (s + 1 - t/2): not a crossing of the segment
    v = segment_is_hurwitz([1.0, 1.0], [1.0, 0.5])
    assert v.ok is True and v.crossings == ()
    # zero polynomials at both ends: the constant 0, not Hurwitz, refuted at t = 0
    v = segment_is_hurwitz([0.0], [0.0])
    assert v.ok is False and v.counterexample_t == 0.0


def test_stability_interval_ends_below_one_and_degree_drop_scaling():
    # s + 0.5 - q: q < 0.5, unbounded below
    assert stability_interval([1.0, 0.5], [0.0, -1.0]) == (-math.inf, pytest.approx(0.5))
    # (1 + 2 q) s^2 + 2 s + 1: the degree drops at q = -1/2
    assert stability_interval([1.0, 2.0, 1.0], [2.0, 0.0, 0.0]) == (pytest.approx(-0.5), math.inf)
    assert _message(stability_interval, [], [1.0]) == "p0 must be a non-empty 1-D sequence, got []"
    assert _message(stability_interval, [1.0, math.nan], [1.0]) == "p0 must be finite, got [1.0, nan]"


def test_polytope_refusals_and_reductions():
    # s + 3 + q s, q in [-2, 0]: the leading coefficient 1 + q passes 0; found on the vertices
    v = polytope_is_hurwitz([1.0, 3.0], [[1.0, 0.0]], [-2.0], [0.0])
    assert v.ok is False and v.edges_tested == 0
    # s + 1 + q s, q in [-3, -1]: the member of smallest |leading coefficient| is q = -1
    v = polytope_is_hurwitz([1.0, 1.0], [[1.0, 0.0]], [-3.0], [-1.0])
    assert v.ok is False and v.counterexample_q.tolist() == [-1.0]
    # the zero polynomial everywhere: refuted on its leading coefficient, no edge tested
    v = polytope_is_hurwitz([0.0], [[0.0]], [0.0], [1.0])
    assert v.ok is False and v.edges_tested == 0
    # a degenerate interval (lower = upper) is a fixed parameter
    v = polytope_is_hurwitz([1.0, 2.0], [[0.0, 1.0], [0.0, 1.0]], [0.5, -1.0], [0.5, 1.0])
    assert v.ok is True and v.edges_tested == 4
    # 0 s + 1 + q: a constant, Hurwitz for q > -1
    assert polytope_is_hurwitz([0.0, 1.0], [[0.0, 1.0]], [0.0], [1.0]).ok is True
    # 0 s^2 + s - 0.5 + q1 s + q2 with q1 in [0, 1], q2 in [1, 2]: (1 + q1) s + q2 - 0.5, Hurwitz
    v = polytope_is_hurwitz([0.0, 1.0, -0.5], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [0.0, 1.0], [1.0, 2.0])
    assert v.ok is True and v.edges_tested == 4
    # q1 in [-2, -1.5]: the leading coefficient 1 + q1 is negative, the constant positive
    v = polytope_is_hurwitz([0.0, 1.0, -0.5], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [-2.0, 1.0], [-1.5, 2.0])
    assert v.ok is False
    # a leading coefficient q s^2 that changes sign is a degree drop, whatever the rest
    assert polytope_is_hurwitz([0.0, 1.0, 1.0], [[1.0, 0.0, 0.0]], [-1.0], [1.0]).ok is False


def test_polytope_counterexample_on_a_shifted_edge():
    # the unstable segment of test_polynomials, parametrised by q in [1, 2]: p0 + q d with
    # p0 = pa - d, so q = 1 + t; the first unstable stretch's middle is t = 1/2, q = 3/2
    pa, pb = np.array([1.0, 1.0, 1.0, 0.5]), np.array([1.0, 3.0, 3.0, 8.5])
    d = pb - pa
    v = polytope_is_hurwitz(pa - d, [d], [1.0], [2.0])
    assert v.ok is False and v.counterexample_q[0] == pytest.approx(1.5, abs=1e-9)
    np.testing.assert_allclose(v.counterexample, pa + 0.5 * d, rtol=1e-9)
