"""The Q-filters of (13)/(20), the PI controller (18) and the DOB loop's maps and
polynomials (11), (12), (15), (16a), (16b), against the paper's formulas
(../shared/paper/EQUATIONS.md) evaluated directly at points of the complex plane, and
the Q-filter's refusals, message by message."""

import math

import control
import numpy as np
import pytest

from tsmdob.control import QFilter
from tsmdob.control.loop import DOBLoop, delta_parts, delta_polynomial, high_frequency_gain, tf_polys
from tsmdob.control.qfilter import pi_controller

S = np.array([0.3 + 2.0j, -0.7 + 11.0j, 5.0 - 1.0j, 40.0j])  # test points, none a pole


def _message(call, *args) -> str:
    with pytest.raises(ValueError) as err:
        call(*args)
    return str(err.value)


# -- PI (18) -----------------------------------------------------------------------------

def test_pi_controller_is_kp_plus_ki_over_s_with_its_signal_names():
    C = pi_controller(0.1, 1000.0)
    for s in S:
        assert C(s) == pytest.approx(0.1 + 1000.0 / s, rel=1e-12)  # eq. (18)
    assert C.input_labels == ["e"] and C.output_labels == ["u_c"] and C.name == "C"


# -- Q-filters (13), (20) ----------------------------------------------------------------

def test_first_order_q_is_eq20():
    Q = QFilter.first_order(1e-3)
    assert Q.numerator == (1.0,) and Q.denominator == (1.0, 1.0) and Q.tau_s == 1e-3
    for s in S:
        assert Q.tf()(s) == pytest.approx(1.0 / (1e-3 * s + 1.0), rel=1e-12)  # eq. (20)
    Q2 = QFilter.first_order(2e-3, a0=4.0)  # a0 / (tau s + a0)
    for s in S:
        assert Q2.tf()(s) == pytest.approx(4.0 / (2e-3 * s + 4.0), rel=1e-12)
        assert Q2.tf(1e-4)(s) == pytest.approx(4.0 / (1e-4 * s + 4.0), rel=1e-12)
    assert (Q.order, Q.relative_degree) == (1, 1)
    assert Q.tf().name == "Q" and Q.tf(1e-4).name == "Q"  # the block's name in python-control interconnections


@pytest.mark.parametrize("order,rel,num,den", [
    # (tau s + 1)^n expanded by hand; the numerator keeps the terms of degree <= n - nu_q
    (1, 1, (1.0,), (1.0, 1.0)),
    (2, 1, (2.0, 1.0), (1.0, 2.0, 1.0)),
    (2, 2, (1.0,), (1.0, 2.0, 1.0)),
    (3, 2, (3.0, 1.0), (1.0, 3.0, 3.0, 1.0)),
    (3, 3, (1.0,), (1.0, 3.0, 3.0, 1.0)),
    (4, 1, (4.0, 6.0, 4.0, 1.0), (1.0, 4.0, 6.0, 4.0, 1.0)),
])
def test_binomial_q(order, rel, num, den):
    Q = QFilter.binomial(order, rel, 2e-3)
    assert Q.numerator == num and Q.denominator == den
    assert (Q.order, Q.relative_degree) == (order, rel)
    N, D = Q.polynomials()
    for s in S:
        x = 2e-3 * s
        want = sum(c * x ** (len(num) - 1 - j) for j, c in enumerate(num)) / (x + 1.0) ** order
        assert np.polyval(N, s) / np.polyval(D, s) == pytest.approx(want, rel=1e-10)
        assert Q.tf()(s) == pytest.approx(want, rel=1e-10)


def test_polynomials_scale_each_power_of_tau_s():
    Q = QFilter((3.0, 1.0), (1.0, 3.0, 3.0, 1.0), 0.1)
    N, D = Q.polynomials()
    # N(s) = 3 (tau s) + 1, D(s) = (tau s)^3 + 3 (tau s)^2 + 3 (tau s) + 1
    np.testing.assert_allclose(N, [0.3, 1.0], rtol=1e-15)
    np.testing.assert_allclose(D, [1e-3, 3e-2, 0.3, 1.0], rtol=1e-15)
    N2, D2 = Q.polynomials(2.0)
    np.testing.assert_allclose(N2, [6.0, 1.0], rtol=1e-15)
    np.testing.assert_allclose(D2, [8.0, 12.0, 6.0, 1.0], rtol=1e-15)
    assert isinstance(N, np.ndarray) and isinstance(D2, np.ndarray)


def test_qfilter_converts_its_fields_to_floats():
    Q = QFilter((1,), (1, 1), 1)
    assert all(type(c) is float for c in Q.numerator + Q.denominator) and type(Q.tau_s) is float


def test_qfilter_refusals_name_the_field_and_the_rule():
    assert (_message(QFilter, ("a",), (1.0, 1.0), 1e-3)
            == "qfilter.numerator[0] must be a real number, got 'a'")
    assert (_message(QFilter, (1.0,), (1.0, math.nan), 1e-3)
            == "qfilter.denominator[1] must be finite, got nan")
    assert _message(QFilter, (1.0,), (1.0, 1.0), 0.0) == "qfilter.tau_s must be > 0, got 0.0"
    assert _message(QFilter, (), (1.0, 1.0), 1e-3) == "qfilter numerator and denominator must be non-empty"
    assert _message(QFilter, (1.0,), (), 1e-3) == "qfilter numerator and denominator must be non-empty"
    assert (_message(QFilter, (2.0,), (2.0, 3.0), 1e-3)
            == "qfilter.denominator[0] must be 1 (monic in tau s, eq. 13), got 2.0")
    assert (_message(QFilter, (1.0, 1.0), (1.0, 1.0), 1e-3)
            == "qfilter relative degree must be >= 1 (strictly proper), got 0")
    assert (_message(QFilter, (1.0, 1.0, 1.0), (1.0, 1.0), 1e-3)
            == "qfilter relative degree must be >= 1 (strictly proper), got -1")
    assert (_message(QFilter, (2.0,), (1.0, 3.0, 1.0), 1e-3)
            == "qfilter needs a_0 = c_0 != 0 (unity DC gain), got c_0=2.0, a_0=1.0")
    assert (_message(QFilter, (0.0,), (1.0, 0.0), 1e-3)
            == "qfilter needs a_0 = c_0 != 0 (unity DC gain), got c_0=0.0, a_0=0.0")
    # c_0 = a_0 to rounding is unity DC gain; 1e-10 apart is not
    assert QFilter((1.0 + 1e-13,), (1.0, 1.0), 1e-3).numerator == (1.0 + 1e-13,)
    assert "unity DC gain" in _message(QFilter, (1.0 + 1e-10,), (1.0, 1.0), 1e-3)


def test_binomial_refusals():
    assert _message(QFilter.binomial, 0, 1, 1e-3) == "qfilter.order must be >= 1, got 0"
    assert _message(QFilter.binomial, 2, 0, 1e-3) == "qfilter.relative_degree must be >= 1, got 0"
    assert _message(QFilter.binomial, 2.0, 1, 1e-3) == "qfilter.order must be a whole number, got 2.0"
    assert _message(QFilter.binomial, 2, 1.0, 1e-3) == "qfilter.relative_degree must be a whole number, got 1.0"
    assert _message(QFilter.binomial, 2, 3, 1e-3) == "qfilter.relative_degree must be <= order (2), got 3"
    assert _message(QFilter.binomial, 2, 1, -1e-3) == "qfilter.tau_s must be > 0, got -0.001"


# -- the DOB loop (11), (12), (15), (16) ---------------------------------------------------

def _loop(tau=2e-3):
    # a second-order plant against a first-order nominal, a PI and a binomial Q: polynomials
    # of unequal lengths everywhere
    P = control.tf([3.0, 40.0], [0.5, 7.0, 30.0, 2.0])
    Pn = control.tf([80.0], [1.0, 6.0, 2.5])
    C = control.tf([0.2, 50.0], [1.0, 0.0])
    Q = QFilter.binomial(3, 2, tau)
    return DOBLoop(P, Pn, C, Q), P, Pn, C, Q


def test_tf_polys_and_high_frequency_gain():
    num, den = tf_polys(pi_controller(0.1, 1000.0))
    np.testing.assert_array_equal(num, [0.1, 1000.0])
    np.testing.assert_array_equal(den, [1.0, 0.0])  # the integrator's trailing zero stays
    G = control.tf([2.0, 0.0], [4.0, 1.0, 0.0])
    G.num[0][0] = np.array([0.0, 2.0, 0.0])  # a leading zero, as python-control may keep
    num, den = tf_polys(G)
    np.testing.assert_array_equal(num, [2.0, 0.0])
    assert num.dtype == float and den.dtype == float
    assert high_frequency_gain(np.array([0.0, 3.0, 1.0]), np.array([0.0, 0.0, 6.0, 1.0, 2.0])) == 0.5


def test_loop_maps_are_eqs_11_12():
    loop, P, Pn, C, Q = _loop()
    for s in S:
        p, pn, c, q = P(s), Pn(s), C(s), Q.tf()(s)
        Delta = pn * (1 + p * c) + q * (p - pn)  # (12)
        assert loop.T_r(s) == pytest.approx(pn * p * c / Delta, rel=1e-9)
        assert loop.T_d(s) == pytest.approx(pn * p * (1 - q) / Delta, rel=1e-9)
        assert loop.T_v(s) == pytest.approx(p * (q + pn * c) / Delta, rel=1e-9)
        assert loop.S_DOB(s) == pytest.approx(pn * (1 - q) / (pn * (1 - q) + p * q), rel=1e-9)
        assert loop.T_DOB(s) == pytest.approx(p * q / (pn * (1 - q) + p * q), rel=1e-9)


def _poly(G, s):
    return np.polyval(G.num[0][0], s), np.polyval(G.den[0][0], s)


def test_delta_is_eq15_and_p_s_is_eq16a():
    loop, P, Pn, C, Q = _loop()
    for tau in (2e-3, 0.05):
        NQ, DQ = Q.polynomials(tau)
        for s in S:
            (N, D), (Nn, Dn), (NC, DC) = _poly(P, s), _poly(Pn, s), _poly(C, s)
            nq, dq = np.polyval(NQ, s), np.polyval(DQ, s)
            want = N * (Dn * DC * nq + Nn * NC * dq) + D * DC * Nn * (dq - nq)  # (15)
            assert np.polyval(loop.delta(tau), s) == pytest.approx(want, rel=1e-9)
            X, Y = delta_parts(*(np.asarray(a) for a in (Pn.num[0][0], Pn.den[0][0], C.num[0][0], C.den[0][0])),
                               NQ, DQ)
            assert np.polyval(X, s) * N + np.polyval(Y, s) * D == pytest.approx(want, rel=1e-9)
            args = [np.asarray(a) for a in (P.num[0][0], P.den[0][0], Pn.num[0][0], Pn.den[0][0],
                                             C.num[0][0], C.den[0][0])]
            assert np.polyval(delta_polynomial(*args, NQ, DQ), s) == pytest.approx(want, rel=1e-9)
    # at Q's own tau by default
    np.testing.assert_allclose(loop.delta(), loop.delta(2e-3), rtol=0)
    for s in S:
        (N, D), (Nn, Dn), (NC, DC) = _poly(P, s), _poly(Pn, s), _poly(C, s)
        assert np.polyval(loop.p_s(), s) == pytest.approx((Dn * DC + Nn * NC) * N, rel=1e-9)  # (16a)


def test_p_f_is_eq16b():
    loop, P, Pn, C, Q = _loop()
    g = (3.0 / 0.5) / 80.0  # lim s^nu P / lim s^nu P_n: leading coefficients
    assert loop.gain_ratio() == pytest.approx(g, rel=1e-12)
    NQ1, DQ1 = (3.0, 1.0), (1.0, 3.0, 3.0, 1.0)  # Q at tau = 1
    for s in S:
        want = np.polyval(DQ1, s) + (g - 1.0) * np.polyval(NQ1, s)  # (16b)
        assert np.polyval(loop.p_f(), s) == pytest.approx(want, rel=1e-12)
    # the paper's case (20): p_f(s) = s + lim P / P_n
    first = DOBLoop(control.tf([2.0], [1.0, 3.0]), control.tf([5.0], [1.0, 1.0]), pi_controller(0.1, 1.0),
                    QFilter.first_order(1e-3))
    np.testing.assert_allclose(first.p_f(), [1.0, 0.4], rtol=1e-12)
