"""Edges of tsmdob.capstan that the closed-form tests leave open, found by mutation
testing (tools/mutation.py capstan): the small-lambda series of (A15), routes given as
lists and walked past their ends or before their start, loosening against a pretension,
the stall condition of Section 2.1 at its boundary, and the error messages.
Every expected value is an equation of ../shared/paper/EQUATIONS.md written out here."""

import dataclasses
import math
from fractions import Fraction

import numpy as np
import pytest

import tsmdob
from tsmdob import capstan
from tsmdob.params import Arc, SheathRoute

E, A = 2.0e11, 1.0e-7


def _ratio_series(lam: float, terms: int = 25) -> float:
    """(e^lam - lam - 1) / lam = sum_{k>=2} lam^(k-1) / k!, summed in exact rationals."""
    x = Fraction(lam)
    return float(sum(x ** (k - 1) / math.factorial(k) for k in range(2, terms)))


@pytest.mark.parametrize("lam", [9.99e-4, 5e-4, 1e-4, -5e-4, -9.99e-4, 1.1e-3, -2e-3, 0.5, 2.0])
def test_backlash_threshold_near_and_far_from_zero(lam):
    # (A15): xi_B = (T_0 l / (E A)) (e^lambda - lambda - 1) / lambda, on both sides of the series' switch
    T0, length = 3.0, 0.25
    want = T0 * length / (E * A) * _ratio_series(lam)
    # below |lambda| = 1e-3 the series is good to lambda^4 / 360 < 3e-15; above, e^lambda - 1 -
    # lambda loses about 1e-16 / lambda of its digits to cancellation
    rel = 2e-14 if abs(lam) < 1e-3 else 2e-12
    assert capstan.backlash_threshold(T0, length, E, A, lam) == pytest.approx(want, rel=rel, abs=0)


def test_backlash_threshold_at_zero_and_on_arrays():
    assert capstan.backlash_threshold(3.0, 0.25, E, A, 0.0) == 0.0
    lam = np.array([0.0, 1e-4, 0.3])
    want = [0.0] + [3.0 * 0.25 / (E * A) * _ratio_series(x) for x in lam[1:]]
    np.testing.assert_allclose(capstan.backlash_threshold(3.0, 0.25, E, A, lam), want, rtol=1e-12)


def test_effective_stiffness_at_zero_and_negative_lambda():
    # (A20): k_e = (E A / l) lambda / (e^lambda - 1); E A / l at lambda = 0
    assert capstan.effective_stiffness(0.2, E, A, 0.0) == pytest.approx(E * A / 0.2, rel=1e-15, abs=0)
    assert capstan.effective_stiffness(0.2, E, A, -0.7) == pytest.approx(
        E * A / 0.2 * -0.7 / (math.exp(-0.7) - 1.0), rel=1e-13)


def test_required_motor_torque_is_section_2_1():
    # tau_m = rho_l exp(lambda) T_out / (eta n_g)
    got = capstan.required_motor_torque(25.0, 0.3, 0.01, 0.6, 70.0)
    assert got == pytest.approx(0.01 * math.exp(0.3) * 25.0 / (0.6 * 70.0), rel=1e-15, abs=0)
    got = capstan.required_motor_torque(np.array([10.0, 20.0]), np.array([0.0, -0.2]), 0.02, 0.5, 10.0)
    np.testing.assert_allclose(got, [0.02 * 10.0 / 5.0, 0.02 * math.exp(-0.2) * 20.0 / 5.0], rtol=1e-15)


def test_stall_check_from_tension_and_at_its_boundary():
    p = tsmdob.load_preset("lee2025-real")
    # F_ext = rho_r T_out / h = 0.01 T_out / 0.05 (Table 2)
    chk = capstan.stall_check(p, T_out_N=10)
    assert chk.T_out_N == 10.0 and type(chk.T_out_N) is float
    assert chk.force_N == pytest.approx(10.0 * 0.01 / 0.05, rel=1e-12, abs=0)
    tau = 0.01 * math.exp(p.friction_exponent) * 10.0 / (0.621 * 70)
    assert chk.required_torque_Nm == pytest.approx(tau, rel=1e-12, abs=0)
    assert chk.required_current_A == pytest.approx(tau / 7.68e-3, rel=1e-12, abs=0)
    assert chk.continuous_torque_Nm == p.motor.continuous_torque_Nm
    # the rule is tau_cont >= tau_m: equality passes, a hair less fails
    at = p.replace(motor=dataclasses.replace(p.motor, continuous_torque_Nm=chk.required_torque_Nm))
    assert capstan.stall_check(at, T_out_N=10.0).ok is True
    below = p.replace(motor=dataclasses.replace(p.motor, continuous_torque_Nm=chk.required_torque_Nm * (1 - 1e-12)))
    assert capstan.stall_check(below, T_out_N=10.0).ok is False
    # from the force: T_out = h F / rho_r
    chk_f = capstan.stall_check(p, force_N=2)
    assert chk_f.T_out_N == pytest.approx(2.0 * 0.05 / 0.01, rel=1e-12, abs=0) and chk_f.force_N == pytest.approx(2.0)
    for kwargs in ({}, {"T_out_N": 1.0, "force_N": 1.0}):
        with pytest.raises(ValueError) as err:
            capstan.stall_check(p, **kwargs)
        assert str(err.value) == "stall_check needs exactly one of T_out_N and force_N"


def test_hysteresis_messages_and_start():
    with pytest.raises(ValueError) as err:
        capstan.hysteresis_loop([], 0.1)
    assert str(err.value) == "T_in_path must be a non-empty 1-D sequence, got shape (0,)"
    with pytest.raises(ValueError) as err:
        capstan.hysteresis_loop([[1.0, 2.0]], 0.1)
    assert str(err.value) == "T_in_path must be a non-empty 1-D sequence, got shape (1, 2)"
    for bad in (-0.1, math.nan):
        with pytest.raises(ValueError) as err:
            capstan.hysteresis_loop([1.0], bad)
        assert str(err.value) == f"lam must be >= 0 (the branch half-width), got {bad!r}"
    lam = 0.3
    # T_out0 inside the branches stays; the default start is the pulling branch T_in e^-lam
    np.testing.assert_allclose(capstan.hysteresis_loop([5.0, 5.0], lam, T_out0=5.0), [5.0, 5.0], rtol=0)
    assert capstan.hysteresis_loop([5.0], lam)[0] == pytest.approx(5.0 * math.exp(-lam), rel=1e-15, abs=0)
    assert capstan.hysteresis_loop([5.0], lam, T_out0=0.0)[0] == pytest.approx(5.0 * math.exp(-lam), rel=1e-15, abs=0)
    out = capstan.hysteresis_loop([1, 2], 0)
    assert out.dtype == float and out.tolist() == [1.0, 2.0]


def _route_T(x, T_in, mu, arcs, dirs):
    """(A7)-(A8) without pretension: T(x) = T_in exp(-mu phi(x)), phi = sum of sgn_j / r_j over
    the part of each arc before x; past the route's end the last arc continues."""
    phi, start = 0.0, 0.0
    for j, ((L, r), d) in enumerate(zip(arcs, dirs, strict=True)):
        end = math.inf if j == len(arcs) - 1 else start + L
        seg = min(max(x - start, 0.0), end - start)
        phi += math.copysign(1.0, d) * seg / r
        start = end
    return T_in * math.exp(-mu * phi)


def test_route_given_as_tuples_arcs_or_route_agree_with_A8():
    arcs = [(0.1, 0.05), (0.1, 0.2)]
    x = np.array([0.0, 0.05, 0.1, 0.15, 0.2, 0.26])  # the last point lies past the route's end
    want = [_route_T(s, 8.0, 0.3, arcs, [1, 1]) for s in x]
    for radius in (arcs, tuple(arcs), [Arc(*a) for a in arcs], SheathRoute(tuple(Arc(*a) for a in arcs))):
        np.testing.assert_allclose(capstan.tension_profile(x, 8.0, 0.3, radius), want, rtol=1e-12)
    # one direction per arc: loosening in the second arc raises the tension there
    want = [_route_T(s, 8.0, 0.3, arcs, [1, -1]) for s in x]
    np.testing.assert_allclose(capstan.tension_profile(x, 8.0, 0.3, arcs, direction=[1, -1]), want, rtol=1e-12)
    want = [_route_T(s, 8.0, 0.3, arcs, [-1, -1]) for s in x]
    np.testing.assert_allclose(capstan.tension_profile(x, 8.0, 0.3, arcs, direction=-1), want, rtol=1e-12)
    # the elongation is the integral of T / (E A): the last arc's closed form past the end
    c1, c2 = 0.3 / 0.05, 0.3 / 0.2
    T1 = 8.0 * math.exp(-c1 * 0.1)
    want_d = (8.0 / c1 * (1 - math.exp(-c1 * 0.1)) + T1 / c2 * (1 - math.exp(-c2 * 0.16))) / (E * A)
    assert capstan.elongation(0.26, 8.0, 0.3, arcs, E, A) == pytest.approx(want_d, rel=1e-12, abs=0)


def test_route_before_its_start_and_at_the_pretension():
    arcs = [(0.1, 0.05), (0.1, 0.2)]
    assert capstan.tension_profile(-0.05, 8.0, 0.3, arcs) == 8.0
    assert capstan.elongation(-0.05, 8.0, 0.3, arcs, E, A) == 0.0
    # T_in = T_0: the pretension from the start, no stretch
    np.testing.assert_allclose(capstan.tension_profile([0.0, 0.15], 4.0, 0.3, arcs, T0=4.0), [4.0, 4.0])
    np.testing.assert_allclose(capstan.elongation([0.0, 0.15], 4.0, 0.3, arcs, E, A, T0=4.0), [0.0, 0.0])
    np.testing.assert_allclose(capstan.tension_profile([0.0, 0.15], 4.0, 0.3, 0.05, T0=4.0), [4.0, 4.0])
    np.testing.assert_allclose(capstan.elongation([0.0, 0.15], 4.0, 0.3, 0.05, E, A, T0=4.0), [0.0, 0.0])


def test_loosening_against_a_pretension_on_a_route_and_one_arc():
    # (A9) while loosening: T = T_in e^{+mu x / r} grows until it reaches T_0 at l_1 = ln(T_0 / T_in) r / mu
    T_in, T0, mu, r = 2.0, 5.0, 0.3, 0.05
    l1 = math.log(T0 / T_in) * r / mu  # 0.153 m
    x = np.array([0.0, 0.1, l1, 0.17, 0.19])
    want = np.where(x < l1, T_in * np.exp(mu * x / r), T0)
    for radius in (r, [(0.12, r), (0.08, r)]):
        np.testing.assert_allclose(capstan.tension_profile(x, T_in, mu, radius, T0=T0, direction=-1), want,
                                   rtol=1e-12)
        # (A12) with c = -mu / r: delta = [(T_in / c)(1 - e^{-c x}) - T_0 x] / (E A) up to l_1
        c = -mu / r
        def delta(s, c=c):
            return (T_in / c * (1 - math.exp(-c * s)) - T0 * s) / (E * A)
        want_d = [delta(min(s, l1)) for s in x]
        np.testing.assert_allclose(capstan.elongation(x, T_in, mu, radius, E, A, T0=T0, direction=-1), want_d,
                                   rtol=1e-10)


def test_a_straight_arc_keeps_the_tension_and_a_list_of_radii_is_not_a_route():
    # r = inf: phi' = 0, T = T_in along it, delta = T_in x / (E A)
    arcs = [(0.1, math.inf), (0.1, 0.05)]
    assert capstan.tension_profile(0.08, 6.0, 0.3, arcs) == pytest.approx(6.0, rel=1e-15, abs=0)
    assert capstan.elongation(0.08, 6.0, 0.3, arcs, E, A) == pytest.approx(6.0 * 0.08 / (E * A), rel=1e-12, abs=0)
    assert capstan.tension_profile(0.08, 6.0, 0.3, arcs, T0=2.0) == pytest.approx(6.0, rel=1e-15, abs=0)
    # a list of numbers is one radius per point, broadcast like any array argument
    got = capstan.tension_profile([0.1, 0.1], 6.0, 0.3, [0.05, 0.1])
    np.testing.assert_allclose(got, [6.0 * math.exp(-0.3 * 0.1 / 0.05), 6.0 * math.exp(-0.3 * 0.1 / 0.1)],
                               rtol=1e-13)


def test_route_direction_must_match_the_arcs():
    arcs = [(0.1, 0.05), (0.1, 0.2)]
    for bad in ([1, 1, 1], [[1, 1]]):
        with pytest.raises(ValueError) as err:
            capstan.tension_profile(0.1, 8.0, 0.3, arcs, direction=bad)
        assert str(err.value) == f"direction must be one sign or one sign per arc (2), got {bad!r}"


def test_edge_cases_warn_about_nothing():
    # T_0 = 0 (the default) makes ln(T_in / T_0) infinite, a straight arc makes c = 0, T_in = T_0
    # makes l_1 = 0 / 0 on a straight arc, lambda = 0 makes k_e and xi_B 0 / 0: each is a
    # case of (A6)-(A20) with a plain answer, and none may print a RuntimeWarning
    import warnings

    x = np.array([0.0, 0.1, 0.2])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(capstan.tension_profile(x, 5.0, 0.2, math.inf), 5.0)
        np.testing.assert_allclose(capstan.elongation(x, 5.0, 0.2, math.inf, E, A), 5.0 * x / (E * A), rtol=1e-12)
        np.testing.assert_allclose(capstan.tension_profile(x, 5.0, 0.2, 0.05), 5.0 * np.exp(-4.0 * x), rtol=1e-12)
        np.testing.assert_allclose(capstan.tension_profile(x, 4.0, 0.3, math.inf, T0=4.0), 4.0)
        np.testing.assert_allclose(capstan.elongation(x, 4.0, 0.3, math.inf, E, A, T0=4.0), 0.0, atol=0)
        np.testing.assert_allclose(capstan.tension_profile(x, 0.0, 0.3, 0.05, T0=0.0), 0.0)
        np.testing.assert_allclose(capstan.tension_profile(x, 5.0, 0.2, [(0.1, math.inf), (0.1, 0.05)]),
                                   [5.0, 5.0, 5.0 * math.exp(-0.4)], rtol=1e-12)
        assert capstan.effective_stiffness(0.2, E, A, 0.0) == pytest.approx(E * A / 0.2, rel=1e-15, abs=0)
        assert capstan.backlash_threshold(3.0, 0.2, E, A, 0.0) == 0.0
        np.testing.assert_allclose(capstan.effective_stiffness(0.2, E, A, np.array([0.0, 0.5])),
                                   [E * A / 0.2, E * A / 0.2 * 0.5 / math.expm1(0.5)], rtol=1e-13)


def test_defaults_of_tension_profile():
    # T_0 = 0 by default: the tension decays below 1 N without stopping there
    x = np.array([0.0, 0.2])
    np.testing.assert_allclose(capstan.tension_profile(x, 2.0, 1.0, 0.1), 2.0 * np.exp(-10.0 * x), rtol=1e-13)
    np.testing.assert_allclose(capstan.elongation(x, 2.0, 1.0, 0.1, E, A),
                               2.0 / 10.0 * -np.expm1(-10.0 * x) / (E * A), rtol=1e-12)
    # direction 0 (at rest): sgn = 0, no friction, T = T_in
    np.testing.assert_allclose(capstan.tension_profile(x, 2.0, 1.0, 0.1, direction=0), 2.0)


def test_loosening_above_the_pretension_never_reaches_it():
    # T_in > T_0 while loosening: T = T_in e^{+mu x / r} grows away from T_0, l_1 = inf (A9)
    x = np.array([0.0, 0.1, 0.2])
    np.testing.assert_allclose(capstan.tension_profile(x, 10.0, 0.2, 0.05, T0=4.0, direction=-1),
                               10.0 * np.exp(4.0 * x), rtol=1e-13)


def test_routes_of_one_arc_and_of_no_points():
    x = np.array([0.0, 0.1, 0.3])
    want = 6.0 * np.exp(-0.3 * x / 0.05)
    np.testing.assert_allclose(capstan.tension_profile(x, 6.0, 0.3, [(0.2, 0.05)]), want, rtol=1e-12)
    np.testing.assert_allclose(capstan.tension_profile(x, 6.0, 0.3, [0.05]), want, rtol=1e-12)
    for radius in ([(0.1, 0.05), (0.1, 0.2)], 0.05):
        T = capstan.tension_profile(np.array([]), 6.0, 0.3, radius)
        assert T.shape == (0,) and T.dtype == float


def test_route_pretension_below_one_newton_and_a_unit_decay_rate():
    # T_0 = 0.5 N reached in the first arc: T = 2 e^{-x / 0.1 * 0.3}, l_1 = ln(4) / 3
    arcs = [(0.6, 0.1), (0.2, 0.05)]
    l1 = math.log(4.0) / 3.0
    x = np.array([0.1, l1 + 0.01, 0.7])
    np.testing.assert_allclose(capstan.tension_profile(x, 2.0, 0.3, arcs, T0=0.5),
                               [2.0 * math.exp(-0.3), 0.5, 0.5], rtol=1e-12)
    # mu / r = 0.5 / 0.5 = 1 exactly: T = 2 e^{-x} reaches T_0 = 1 at ln 2 inside the first arc
    arcs = [(1.0, 0.5), (1.0, 0.5)]
    x = np.array([0.5, math.log(2.0) + 0.01, 1.5])
    np.testing.assert_allclose(capstan.tension_profile(x, 2.0, 0.5, arcs, T0=1.0),
                               [2.0 * math.exp(-0.5), 1.0, 1.0], rtol=1e-12)
    # the stretch stops at l_1: (A12) with c = 1
    want = (2.0 * (1.0 - 0.5) - 1.0 * math.log(2.0)) / (E * A)
    assert capstan.elongation(1.5, 2.0, 0.5, arcs, E, A, T0=1.0) == pytest.approx(want, rel=1e-12, abs=0)
