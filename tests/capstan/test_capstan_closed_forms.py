"""Appendix A's closed forms, evaluated pointwise at values chosen to tell one formula
from its neighbours (a sign, a missing factor, a swapped argument): written from the
mutation run of tools/mutation.py on tsmdob.capstan, whose survivors these tests kill.
Every expected value is the equation of EQUATIONS.md written out here, not the code."""

import math

import numpy as np
import pytest

from tsmdob.capstan import (
    backlash_threshold,
    effective_stiffness,
    elongation,
    friction_exponent,
    hysteresis_loop,
    output_tension,
    tension_profile,
)

MU, L, R, E, A = 0.2, 0.3, 0.05, 2.0e11, 1.0e-7  # lambda = mu l / r = 1.2


def test_friction_exponent_is_mu_sgn_l_over_r():
    # (A13): lambda = mu sgn(xi_dot) l / r
    assert friction_exponent(MU, L, R) == pytest.approx(MU * L / R, rel=1e-15)
    assert friction_exponent(MU, L, R, -1) == pytest.approx(-MU * L / R, rel=1e-15)
    assert friction_exponent(MU, L, R, -3.0) == pytest.approx(-MU * L / R, rel=1e-15)  # only the sign counts
    assert friction_exponent(MU, L, R, 0) == 0.0
    got = friction_exponent([0.1, 0.2], [0.3, 0.6], [0.05, 0.1], [1, -1])
    np.testing.assert_allclose(got, [0.1 * 0.3 / 0.05, -0.2 * 0.6 / 0.1], rtol=1e-15)


def test_output_tension_is_t_in_exp_minus_lambda():
    # (A16), and loosening with lambda < 0
    assert output_tension(7.0, 0.5) == pytest.approx(7.0 * math.exp(-0.5), rel=1e-15)
    assert output_tension(7.0, -0.5) == pytest.approx(7.0 * math.exp(0.5), rel=1e-15)
    np.testing.assert_allclose(output_tension([1.0, 3.0], [0.0, 2.0]), [1.0, 3.0 * math.exp(-2.0)], rtol=1e-15)


def test_backlash_and_effective_stiffness():
    lam, T0 = 1.2, 2.0
    # (A15): xi_B = (T_0 l / (E A)) (e^lambda - lambda - 1) / lambda
    want = T0 * L / (E * A) * (math.exp(lam) - lam - 1.0) / lam
    assert backlash_threshold(T0, L, E, A, lam) == pytest.approx(want, rel=1e-13)
    assert backlash_threshold(0.0, L, E, A, lam) == 0.0
    # (A20): k_e = (E A / l) lambda / (e^lambda - 1)
    assert effective_stiffness(L, E, A, lam) == pytest.approx(E * A / L * lam / (math.exp(lam) - 1.0), rel=1e-13)
    # lambda -> 0: the tendon's own stiffness E A / l
    assert effective_stiffness(L, E, A, 1e-9) == pytest.approx(E * A / L, rel=1e-8)


def test_tension_profile_and_elongation_on_one_arc():
    x = np.array([0.0, 0.1, 0.25, 0.3])
    T_in, c = 10.0, MU / R
    # (A6) without pretension: T(x) = T_in exp(-c x); (A11): delta = (T_in / c)(1 - e^-cx) / (E A)
    np.testing.assert_allclose(tension_profile(x, T_in, MU, R), T_in * np.exp(-c * x), rtol=1e-13)
    np.testing.assert_allclose(elongation(x, T_in, MU, R, E, A), T_in / c * (1 - np.exp(-c * x)) / (E * A),
                               rtol=1e-12, atol=1e-18)
    # (A9) with pretension T_0: T follows (A6) up to l_1 = ln(T_in / T_0) / c, then T_0
    T0 = 4.0
    l1 = math.log(T_in / T0) / c  # 0.229 m, inside the arc
    want_T = np.where(x < l1, T_in * np.exp(-c * x), T0)
    np.testing.assert_allclose(tension_profile(x, T_in, MU, R, T0), want_T, rtol=1e-12)
    # (A12): delta(x) = [(T_in / c)(1 - e^-cx) - T_0 x] / (E A) before l_1, delta(l_1) after
    def delta(s):
        return (T_in / c * (1 - math.exp(-c * s)) - T0 * s) / (E * A)
    want_d = [delta(s) if s < l1 else delta(l1) for s in x]
    np.testing.assert_allclose(elongation(x, T_in, MU, R, E, A, T0), want_d, rtol=1e-10, atol=1e-18)
    # loosening (direction -1): the tension grows along the sheath, (A6) with c < 0
    np.testing.assert_allclose(tension_profile(x, T_in, MU, R, direction=-1), T_in * np.exp(c * x), rtol=1e-13)


def test_hysteresis_loop_branches_and_flat_reversals():
    lam = 0.4
    lo, hi = math.exp(-lam), math.exp(lam)
    path = [0.0, 10.0, 8.0, 4.0, 6.0]
    got = hysteresis_loop(path, lam)
    # pulling to 10: 10 e^-lam; back to 8: flat (8 e^-lam < 10 e^-lam < 8 e^lam); to 4: the
    # loosening branch 4 e^lam (below 10 e^-lam); up to 6: flat again (6 e^-lam < 4 e^lam)
    want = [0.0, 10 * lo, 10 * lo, 4 * hi, 4 * hi]
    np.testing.assert_allclose(got, want, rtol=1e-15)
    assert hysteresis_loop([5.0], lam, T_out0=100.0)[0] == pytest.approx(5.0 * hi, rel=1e-15)  # clipped
    with pytest.raises(ValueError, match="lam must be >= 0"):
        hysteresis_loop(path, -0.1)
    with pytest.raises(ValueError, match="non-empty 1-D"):
        hysteresis_loop([], lam)
