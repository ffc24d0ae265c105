"""Polynomial-family tests on cases whose answers are derived by hand."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tsmdob.robust import (
    interval_is_hurwitz,
    is_hurwitz,
    kharitonov_polynomials,
    polytope_is_hurwitz,
    segment_is_hurwitz,
    stability_interval,
)


def _stable_by_roots(p):
    return bool(np.max(np.roots(p).real) < 0)


def test_routh_limits_of_low_order():
    # quadratic: all coefficients positive
    assert is_hurwitz([1, 1e-12, 1]) and not is_hurwitz([1, 0, 1]) and not is_hurwitz([1, -1, 1])
    # cubic s^3 + a s^2 + b s + c: Hurwitz iff a, b, c > 0 and a b > c (here a b = 6)
    assert is_hurwitz([1, 2, 3, 6 - 1e-9])
    assert not is_hurwitz([1, 2, 3, 6])  # roots on the imaginary axis: +/- j sqrt(3)
    assert not is_hurwitz([1, 2, 3, 6 + 1e-9])
    # quartic s^4 + a s^3 + b s^2 + c s + d: a b c > c^2 + a^2 d; a=b=c=2 -> d < 1
    assert is_hurwitz([1, 2, 2, 2, 1 - 1e-9]) and not is_hurwitz([1, 2, 2, 2, 1])
    # constants and negative leading coefficients
    assert is_hurwitz([3.0]) and not is_hurwitz([0.0])
    assert is_hurwitz([-1, -2, -3, -5])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.01, 10.0), min_size=2, max_size=7))
def test_is_hurwitz_agrees_with_roots(c):
    p = [1.0] + c
    r = np.max(np.roots(p).real)
    if abs(r) > 1e-6:  # away from the boundary, where root finding is reliable
        assert is_hurwitz(p) == (r < 0)


def test_stability_interval_closed_forms():
    # (s + 1)^3 + q: a b = 9 > 1 + q and 1 + q > 0  ->  q in (-1, 8)
    lo, hi = stability_interval([1, 3, 3, 1], [0, 0, 0, 1])
    assert (lo, hi) == (pytest.approx(-1.0), pytest.approx(8.0))
    # (s + 1)^3 + q s: 3 (3 + q) > 1 -> q > -8/3; unbounded above
    lo, hi = stability_interval([1, 3, 3, 1], [0, 0, 1, 0])
    assert lo == pytest.approx(-8 / 3) and hi == math.inf
    # degree drop bounds the interval: (1 + q) s^2 + 2 s + 1 needs q > -1
    lo, hi = stability_interval([1, 2, 1], [1, 0, 0])
    assert lo == pytest.approx(-1.0) and hi == math.inf
    with pytest.raises(ValueError, match="p0 must be Hurwitz"):
        stability_interval([1, -1], [0, 1])


def _segment_pair():
    # a = b = 1 + 2t, c = 0.5 + 8t: a b - c = 4t^2 - 4t + 1/2, zero at t = 1/2 -+ sqrt(2)/4
    return np.array([1.0, 1.0, 1.0, 0.5]), np.array([1.0, 3.0, 3.0, 8.5])


def test_segment_that_leaves_the_stable_set_in_its_middle():
    pa, pb = _segment_pair()
    assert is_hurwitz(pa) and is_hurwitz(pb)
    v = segment_is_hurwitz(pa, pb)
    assert not v.ok
    assert sorted(v.crossings) == [pytest.approx(0.5 - math.sqrt(2) / 4, abs=1e-9),
                                   pytest.approx(0.5 + math.sqrt(2) / 4, abs=1e-9)]
    assert not _stable_by_roots(v.counterexample)


def test_stable_segment_is_certified_and_sampling_agrees():
    pa, pb = np.array([1.0, 10.0, 1.0, 8.0]), np.array([1.0, 1.0, 10.0, 8.0])  # a b min at the ends
    assert segment_is_hurwitz(pa, pb).ok
    for t in np.linspace(0, 1, 201):
        assert _stable_by_roots((1 - t) * pa + t * pb)


def test_box_with_stable_vertices_and_an_unstable_edge():
    pa, pb = _segment_pair()
    p0 = pa
    d1 = pb - pa  # q1 moves along the segment
    d2 = np.array([0.0, 0.0, 0.0, -1.0])  # q2 lowers c
    lo, hi = [0.0, 0.0], [1.0, 0.1]
    for q in itertools.product(*zip(lo, hi, strict=True)):
        assert is_hurwitz(p0 + q[0] * d1 + q[1] * d2)  # all four vertices stable
    v = polytope_is_hurwitz(p0, [d1, d2], lo, hi)
    assert not v.ok
    assert lo[0] <= v.counterexample_q[0] <= hi[0] and lo[1] <= v.counterexample_q[1] <= hi[1]
    assert not _stable_by_roots(v.counterexample)


def test_certified_polytope_agrees_with_sampling():
    p0 = np.array([1.0, 6.0, 11.0, 6.0])  # (s+1)(s+2)(s+3)
    dirs = [np.array([0, 1.0, 0, 0]), np.array([0, 0, 1.0, 0]), np.array([0, 0, 0, 1.0])]
    lo, hi = [-1.0, -2.0, -2.0], [1.0, 2.0, 2.0]
    v = polytope_is_hurwitz(p0, dirs, lo, hi)
    assert v.ok and v.edges_tested == 12
    rng = np.random.default_rng(1)
    for q in rng.uniform(lo, hi, size=(500, 3)):
        assert _stable_by_roots(p0 + q @ np.array(dirs))


def test_kharitonov_against_sampling_and_a_refuted_box():
    lo, hi = [1.0, 2.0, 3.0, 1.0], [1.2, 2.5, 3.5, 2.0]  # a b >= 6 > c <= 2
    ks = kharitonov_polynomials(lo, hi)
    assert len(ks) == 4 and all(is_hurwitz(k) for k in ks)
    assert interval_is_hurwitz(lo, hi)
    rng = np.random.default_rng(2)
    for p in rng.uniform(lo, hi, size=(500, 4)):
        assert _stable_by_roots(p)
    lo2, hi2 = [1.0, 1.0, 1.0, 0.5], [1.0, 2.0, 2.0, 1.5]  # a = b = 1, c = 1.5 is unstable
    assert not interval_is_hurwitz(lo2, hi2)
    assert not _stable_by_roots([1.0, 1.0, 1.0, 1.5])


@pytest.mark.parametrize("call,match", [
    (lambda: kharitonov_polynomials([1, 2], [0.5, 3]), r"interval 0 is empty"),
    (lambda: kharitonov_polynomials([-1, 1], [1, 2]), r"leading coefficient's interval .* contains 0"),
    (lambda: kharitonov_polynomials([1, 1, 1], [2, 2]), r"same length"),
    (lambda: polytope_is_hurwitz([1, 1], [[0, 1]], [1.0], [0.0]), r"interval 0 is empty"),
    (lambda: is_hurwitz([]), r"non-empty"),
    (lambda: is_hurwitz([1, float("nan")]), r"finite"),
])
def test_bad_inputs(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_stability_interval_ends_are_confirmed_and_unbounded_ends_exactly_inf():
    # p0 + q p1 = s^4 + 6 s^3 + (12) s^2 + ... with q on s^3 and s: Hurwitz for every q
    # above the lower end (a floating eigenvalue near zero once gave 1.8e16 as an end)
    lo, hi = stability_interval([1, 6, 12, 10, 3], [0, 1, 0, 1, 0])
    assert hi == math.inf
    assert is_hurwitz(np.array([1, 6, 12, 10, 3]) + 1e6 * np.array([0, 1, 0, 1, 0]))
    assert not is_hurwitz(np.array([1, 6, 12, 10, 3]) + (lo * (1 + 1e-6)) * np.array([0, 1, 0, 1, 0]))
    assert is_hurwitz(np.array([1, 6, 12, 10, 3]) + (lo * (1 - 1e-6)) * np.array([0, 1, 0, 1, 0]))
