"""Appendix A closed forms against independent routes: numerical integration of
(A5) and (A10) with scipy, the onset condition (A14), finite differences."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from tsmdob import capstan
from tsmdob.params import SheathRoute

E, A, L = 200e9, 1e-6, 0.2  # Table 2


def _integrate_A5_A10(T_in, mu, arcs, T0, dirs, x_eval):
    """Integrate dT/dx = -mu sgn/r(x) T (A5) and d delta/dx = (T - T0)/(E A) (A10)
    arc by arc with solve_ivp; T is clamped at T0 once it reaches it (A9)."""
    out_T, out_d = [], []
    T, d, start, clamped = T_in, 0.0, 0.0, T_in == T0
    pieces = []
    for (length, radius), sgn in zip(arcs, dirs, strict=True):
        c = mu * sgn / radius
        end = start + length

        def rhs(x, y, c=c):
            return [-c * y[0], (y[0] - T0) / (E * A)]

        def hit(x, y):
            return y[0] - T0

        hit.terminal = True
        if not clamped:
            sol = solve_ivp(rhs, (start, end), [T, d], events=hit, dense_output=True,
                            rtol=1e-12, atol=1e-15)
            stop = sol.t[-1]
            pieces.append((start, stop, sol.sol))
            T, d = sol.y[0, -1], sol.y[1, -1]
            if sol.status == 1:
                clamped, T = True, T0
        start = end
    for x in x_eval:
        for a, b, s in pieces:
            if a <= x <= b:
                T_x, d_x = s(x)
                break
        else:
            T_x, d_x = T0 if clamped else T, d
        out_T.append(T_x)
        out_d.append(d_x)
    return np.array(out_T), np.array(out_d)


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("T0", [0.0, 3.0])
def test_single_arc_profile_and_elongation_match_integration(direction, T0):
    T_in, mu, r = 10.0 if direction == 1 else 1.0, 0.15, 0.4 / math.pi
    # with T0 = 3 the profile reaches the pretension inside the route for both directions
    mu_eff = 1.5 if T0 else mu
    x = np.linspace(0.0, L, 41)
    T_ref, d_ref = _integrate_A5_A10(T_in, mu_eff, [(L, r)], T0, [direction], x)
    T = capstan.tension_profile(x, T_in, mu_eff, r, T0=T0, direction=direction)
    d = capstan.elongation(x, T_in, mu_eff, r, E, A, T0=T0, direction=direction)
    np.testing.assert_allclose(T, T_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d, d_ref, rtol=1e-8, atol=1e-16)


def test_multi_arc_route_matches_integration():
    arcs = [(0.05, 0.1), (0.1, 0.04), (0.05, math.inf)]
    route = SheathRoute(tuple(__import__("tsmdob").Arc(*a) for a in arcs))
    x = np.linspace(0.0, L, 57)
    for dirs in ([1, 1, 1], [1, -1, 1]):
        T_ref, d_ref = _integrate_A5_A10(12.0, 0.2, arcs, 0.0, dirs, x)
        T = capstan.tension_profile(x, 12.0, 0.2, route, direction=dirs)
        d = capstan.elongation(x, 12.0, 0.2, arcs, E, A, direction=dirs)
        np.testing.assert_allclose(T, T_ref, rtol=1e-9)
        np.testing.assert_allclose(d, d_ref, rtol=1e-8)


def test_multi_arc_route_with_pretension_reached_in_second_arc():
    arcs = [(0.1, 0.1), (0.1, 0.05)]
    x = np.linspace(0.0, L, 33)
    # T_in e^{-mu*1} = 7.36 > 5 at the end of arc 1; then decays at mu/0.05 per m
    T_ref, d_ref = _integrate_A5_A10(20.0, 1.0, arcs, 5.0, [1, 1], x)
    T = capstan.tension_profile(x, 20.0, 1.0, arcs, T0=5.0)
    d = capstan.elongation(x, 20.0, 1.0, arcs, E, A, T0=5.0)
    np.testing.assert_allclose(T, T_ref, rtol=1e-9)
    np.testing.assert_allclose(d, d_ref, rtol=1e-8, atol=1e-16)
    assert T[-1] == 5.0


@pytest.mark.parametrize("lam", [0.05, 0.2356194490192345, 0.36, 1.2])
def test_backlash_equals_elongation_at_onset(lam):
    # (A14): the distal end starts to move when T_in = T0 e^lambda; then xi_B = delta(l)
    T0, r = 4.0, 0.1
    mu = lam * r / L
    T_in = T0 * math.exp(lam)
    d_l = capstan.elongation(L, T_in, mu, r, E, A, T0=T0)
    assert capstan.backlash_threshold(T0, L, E, A, lam) == pytest.approx(float(d_l), rel=1e-12)
    # independently, by quadrature of (A10) with T from (A6)
    q, _ = quad(lambda s: T_in * math.exp(-mu * s / r) - T0, 0.0, L, epsabs=0, epsrel=1e-13)
    assert capstan.backlash_threshold(T0, L, E, A, lam) == pytest.approx(q / (E * A), rel=1e-10)


@pytest.mark.parametrize("lam", [0.01, 0.36, 2.0])
def test_effective_stiffness_is_slope_of_output_tension_against_elongation(lam):
    T0, r = 2.0, 0.1
    mu = lam * r / L
    T1, T2 = 10.0 * math.exp(lam), 10.0 * math.exp(lam) + 1e-3  # above the backlash
    d1 = capstan.elongation(L, T1, mu, r, E, A, T0=T0)
    d2 = capstan.elongation(L, T2, mu, r, E, A, T0=T0)
    slope = (capstan.output_tension(T2, lam) - capstan.output_tension(T1, lam)) / (d2 - d1)
    assert capstan.effective_stiffness(L, E, A, lam) == pytest.approx(float(slope), rel=1e-6)


def test_lambda_to_zero_limits():
    lam = np.array([0.0, 1e-12, 1e-8])
    np.testing.assert_allclose(capstan.effective_stiffness(L, E, A, lam), E * A / L, rtol=1e-7)
    # xi_B -> 0 like T0 l/(EA) * lambda/2
    np.testing.assert_allclose(capstan.backlash_threshold(5.0, L, E, A, lam),
                               5.0 * L / (E * A) * lam / 2, rtol=1e-6, atol=1e-30)
    # small lambda: xi_B ~ T0 l/(EA) * lambda/2 (series of (A15))
    assert capstan.backlash_threshold(5.0, L, E, A, 1e-4) == pytest.approx(
        5.0 * L / (E * A) * 0.5e-4, rel=1e-4)


def test_friction_exponent_paper_values():
    # Table 2: lambda = 0.2356 (real, r = 0.4/pi) and 0.36 (nominal, r = 0.1)
    assert capstan.friction_exponent(0.15, 0.2, 0.4 / math.pi) == pytest.approx(0.2356, abs=5e-5)
    assert capstan.friction_exponent(0.18, 0.2, 0.1) == pytest.approx(0.36, rel=1e-12)
    assert capstan.friction_exponent(0.18, 0.2, 0.1, direction=-1) == pytest.approx(-0.36)


@settings(max_examples=60, deadline=None)
@given(T_in=st.floats(0.0, 100.0), lam=st.floats(0.0, 3.0))
def test_output_never_exceeds_input_while_pulling(T_in, lam):
    # (A16) against the integrated capstan ODE (A5): dT/dx = -(mu/r) T over the wrap
    out = capstan.output_tension(T_in, lam)
    sol = solve_ivp(lambda x, T: [-lam * T[0]], (0.0, 1.0), [T_in], rtol=1e-12, atol=1e-12)
    assert out == pytest.approx(sol.y[0, -1], rel=1e-9, abs=1e-12)
    assert out <= T_in


@settings(max_examples=60, deadline=None)
@given(mu1=st.floats(0.0, 1.0), mu2=st.floats(0.0, 1.0), x=st.floats(0.0, 0.2))
def test_tension_monotone_in_mu(mu1, mu2, x):
    lo, hi = sorted((mu1, mu2))
    assert capstan.tension_profile(x, 10.0, hi, 0.1) <= capstan.tension_profile(x, 10.0, lo, 0.1)


def _loop_area(lam, T_out_peak=10.0):
    # cycle the input so that the output peaks at the same T_out for every lambda
    T = T_out_peak * math.exp(lam)
    path = np.concatenate([np.linspace(0, T, 201), np.linspace(T, 0, 201)])
    out = capstan.hysteresis_loop(path, lam)
    return abs(np.trapezoid(out, path))


@settings(max_examples=40, deadline=None)
@given(l1=st.floats(0.0, 2.0), l2=st.floats(0.0, 2.0))
def test_loop_area_grows_with_lambda(l1, l2):
    lo, hi = sorted((l1, l2))
    assert _loop_area(hi) >= _loop_area(lo) - 1e-9


def test_hysteresis_loop_branches_and_flat_reversal():
    lam = 0.3
    path = np.array([0.0, 5.0, 10.0, 9.0, 8.0, 5.0, 2.0, 6.0])
    out = capstan.hysteresis_loop(path, lam)
    assert out[2] == pytest.approx(10 * math.exp(-lam))  # pulling branch
    assert out[3] == out[2]  # flat after reversal while 9 e^lam > 10 e^-lam
    assert out[5] == pytest.approx(5 * math.exp(lam))  # loosening branch
    assert out[6] == pytest.approx(2 * math.exp(lam))
    assert out[7] == pytest.approx(6 * math.exp(-lam))  # back on the pulling branch
    # the loop area of a full cycle 0 -> T -> 0 is T^2 sinh(lam) ... closed form
    T = 10.0
    path = np.concatenate([np.linspace(0, T, 4001), np.linspace(T, 0, 4001)])
    area = abs(np.trapezoid(capstan.hysteresis_loop(path, lam), path))
    # integral_0^T [min(T e^-lam, x e^lam) - x e^-lam] dx = T^2 e^(-2 lam) sinh(lam)
    assert area == pytest.approx(T**2 * math.exp(-2 * lam) * math.sinh(lam), rel=1e-5)


def test_loop_area_at_fixed_input_amplitude_peaks_near_lambda_0549():
    # A finding, from the closed form T^2 e^(-2 lam) sinh(lam): at a fixed input
    # amplitude the loop area is largest at tanh(lam) = 1/2, lam = 0.5493, and
    # shrinks beyond (the output itself shrinks as e^-lam).
    def area(lam):
        path = np.concatenate([np.linspace(0, 10, 2001), np.linspace(10, 0, 2001)])
        return abs(np.trapezoid(capstan.hysteresis_loop(path, lam), path))

    lams = np.linspace(0.3, 0.8, 51)
    best = lams[np.argmax([area(x) for x in lams])]
    assert best == pytest.approx(math.atanh(0.5), abs=0.011)


def test_hysteresis_loop_rejects_bad_input():
    with pytest.raises(ValueError, match="lam must be >= 0"):
        capstan.hysteresis_loop([0, 1], -0.1)
    with pytest.raises(ValueError, match="T_in_path"):
        capstan.hysteresis_loop([], 0.1)
