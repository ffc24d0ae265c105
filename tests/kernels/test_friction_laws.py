"""The LuGre and regularised-Coulomb friction laws of the kernels, against their own
equations: tight solve_ivp integration of the LuGre state, the closed-form steady
sliding coefficient, finite differences of the step's derivative, and the numpy
reference point by point."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tsmdob.kernels.friction import coulomb_coefficient, lugre_coefficient, lugre_step, stribeck
from tsmdob.plant.model import friction_coefficient_np, friction_rate_np

# a LuGre parameter set of the size the README's example uses (mu_s > mu_c, v_s of mm/s)
MU_C, MU_S, V_S, SIGMA0, SIGMA1, SIGMA2 = 0.15, 0.25, 2e-3, 2e7, 1e-2, 0.5
G = {"mu_c": MU_C, "mu_s": MU_S, "v_s": V_S, "sigma": SIGMA0, "sigma_1": SIGMA1, "sigma_2": SIGMA2, "v_reg": 1e-4}


def _lugre_run(h, T, velocity):
    """The engine's LuGre step over [0, T] with the velocity history v(t) sampled at the
    step ends (so a step's velocity is linear, as the trapezoidal rule makes it)."""
    n = round(T / h)
    t = np.arange(n + 1) * h
    v = velocity(t)
    z = 0.0
    for j in range(n):
        dq = 0.5 * h * (v[j] + v[j + 1])
        z, _ = lugre_step(z, dq, v[j], h, MU_C, MU_S, V_S, SIGMA0, SIGMA1, SIGMA2)
    return z


def _velocity(t):
    # slow sliding through the Stribeck range, a reversal at t = 1 ms
    return 4e-3 * np.cos(2 * np.pi * 250.0 * t)


@pytest.mark.slow
def test_lugre_step_converges_to_solve_ivp_at_second_order():
    # reference: the LuGre state equation zeta' = sigma_0 (v - zeta |v| / g(v)) for the
    # same piecewise-linear v(t) of the coarsest grid, by Radau at rtol 1e-11
    T = 1.6e-3
    errors = []
    for h in (8e-6, 4e-6, 2e-6):
        t_grid = np.arange(round(T / h) + 1) * h
        v_grid = _velocity(t_grid)

        def rhs(t, y, t_grid=t_grid, v_grid=v_grid):
            v = np.interp(t, t_grid, v_grid)
            return [friction_rate_np("lugre", G, y[0], v)]

        ref = solve_ivp(rhs, (0, T), [0.0], method="Radau", rtol=1e-11, atol=1e-14, max_step=h / 4).y[0, -1]
        errors.append(abs(_lugre_run(h, T, lambda t, tg=t_grid, vg=v_grid: np.interp(t, tg, vg)) - ref))
    assert errors[-1] < 1e-3 * MU_C
    # second order: halving h divides the error by about 4 (at least 3)
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0


@pytest.mark.parametrize("v", [-2e-2, -3e-3, -1e-3, 5e-4, 2e-3, 1e-2])
def test_lugre_steady_sliding_follows_the_stribeck_curve(v):
    # closed form (the definition): steady sliding at v gives
    # c = sgn(v) (mu_c + (mu_s - mu_c) exp(-(v/v_s)^2)) + sigma_2 v
    h = 1e-6
    z = 0.0
    for _ in range(2000):  # 2 ms: sigma_0 |v| / g >> 1/ms, long past the transient
        z, _ = lugre_step(z, v * h, v, h, MU_C, MU_S, V_S, SIGMA0, SIGMA1, SIGMA2)
    c = lugre_coefficient(z, v, MU_C, MU_S, V_S, SIGMA1, SIGMA2)[0]
    expected = math.copysign(MU_C + (MU_S - MU_C) * math.exp(-(v / V_S) ** 2), v) + SIGMA2 * v
    assert c == pytest.approx(expected, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(z=st.floats(-0.2, 0.2), v0=st.floats(-1e-2, 1e-2), v1=st.floats(-1e-2, 1e-2))
def test_lugre_step_derivative_matches_finite_differences(z, v0, v1):
    h = 1e-6
    dq = 0.5 * h * (v0 + v1)

    def coef(x):
        zp, _ = lugre_step(z, x, v0, h, MU_C, MU_S, V_S, SIGMA0, SIGMA1, SIGMA2)
        return lugre_coefficient(zp, 2 * x / h - v0, MU_C, MU_S, V_S, SIGMA1, SIGMA2)[0]

    _, slope = lugre_step(z, dq, v0, h, MU_C, MU_S, V_S, SIGMA0, SIGMA1, SIGMA2)
    e = 1e-7 * h * max(abs(v0), abs(v1), 1e-4)
    # stay on one side of v1 = 0: there the step switches between one and two parts, and
    # g frozen at each part's mean velocity makes it continuous but not C1
    if abs(v1) < 20 * e / h:
        return
    fd = (coef(dq + e) - coef(dq - e)) / (2 * e)
    assert slope == pytest.approx(fd, rel=1e-4, abs=1e-6 * abs(slope) + 1e-3 / h)


def test_stribeck_and_coulomb_match_the_numpy_reference():
    v = np.linspace(-1e-2, 1e-2, 41)
    z = np.linspace(-0.2, 0.2, 41)
    kern = np.array([lugre_coefficient(a, b, MU_C, MU_S, V_S, SIGMA1, SIGMA2)[0] for a, b in zip(z, v, strict=True)])
    np.testing.assert_allclose(kern, friction_coefficient_np("lugre", G, z, v), rtol=1e-12, atol=1e-15)
    kern = np.array([coulomb_coefficient(b, MU_C, G["v_reg"], SIGMA2)[0] for b in v])
    np.testing.assert_allclose(kern, friction_coefficient_np("coulomb", G, z, v), rtol=1e-12, atol=1e-15)
    g = np.array([stribeck(b, MU_C, MU_S, V_S)[0] for b in v])
    np.testing.assert_allclose(g, MU_C + (MU_S - MU_C) * np.exp(-(v / V_S) ** 2), rtol=1e-14)
