"""A single Dahl element against its closed form and against solve_ivp."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tsmdob.kernels import dahl_step, dahl_update

SIGMA, MU = 2e7, 0.15  # Table 2


def _ivp_z(z0, v_of_t, T):
    sol = solve_ivp(lambda t, z: [SIGMA * (v_of_t(t) - z[0] * abs(v_of_t(t)) / MU)], (0, T), [z0],
                    method="Radau", rtol=1e-12, atol=1e-15)
    return sol.y[0, -1]


@pytest.mark.parametrize("z0,v", [(0.0, 1e-3), (0.1, -2e-3), (-0.15, 5e-4), (0.149, -1e-2)])
def test_constant_velocity_matches_integration(z0, v):
    T = 3e-6
    z, slope, _ = dahl_update(z0, v * T, MU, SIGMA)
    assert z == pytest.approx(_ivp_z(z0, lambda t: v, T), abs=1e-11)
    # closed form of z' = sigma (v - z|v|/mu) at constant v
    s = math.copysign(1.0, v)
    assert z == pytest.approx(s * MU + (z0 - s * MU) * math.exp(-SIGMA * abs(v) * T / MU), rel=1e-14)
    # slope by finite difference
    d = 1e-13
    fd = (dahl_update(z0, v * T + d, MU, SIGMA)[0] - dahl_update(z0, v * T - d, MU, SIGMA)[0]) / (2 * d)
    assert slope == pytest.approx(fd, rel=1e-5)


def test_steady_sliding_is_coulomb():
    z, _, _ = dahl_update(0.0, 1e-3, MU, SIGMA)  # 1 mm of sliding, far past mu/sigma = 7.5 nm
    assert z == pytest.approx(MU, rel=1e-12)
    z, _, _ = dahl_update(0.0, -1e-3, MU, SIGMA)
    assert z == pytest.approx(-MU, rel=1e-12)


def test_reversal_inside_step_matches_integration():
    # velocity linear from v0 to v1 of the other sign, as the trapezoidal rule assumes
    h, v0, v1, z0 = 2e-6, 3e-3, -1e-3, 0.05
    dq = 0.5 * h * (v0 + v1)
    z, slope = dahl_step(z0, dq, v0, h, MU, SIGMA)
    assert z == pytest.approx(_ivp_z(z0, lambda t: v0 + (v1 - v0) * t / h, h), abs=1e-10)
    d = 1e-15
    fd = (dahl_step(z0, dq + d, v0, h, MU, SIGMA)[0] - dahl_step(z0, dq - d, v0, h, MU, SIGMA)[0]) / (2 * d)
    assert slope == pytest.approx(fd, rel=1e-4)


@settings(max_examples=200, deadline=None)
@given(z0=st.floats(-MU, MU), dq=st.floats(-1e-6, 1e-6), v0=st.floats(-1e-2, 1e-2))
def test_dahl_state_stays_in_coulomb_band(z0, dq, v0):
    z, slope = dahl_step(z0, dq, v0, 1e-6, MU, SIGMA)
    assert -MU - 1e-15 <= z <= MU + 1e-15
    assert slope >= 0.0  # Dahl is monotone in displacement


def test_no_friction_when_mu_zero():
    assert dahl_update(0.0, 1e-6, 0.0, SIGMA) == (0.0, 0.0, 0.0)
    # with a velocity reversal inside the step, too: no friction state, no slope
    assert dahl_step(0.0, 1e-9, -1e-3, 1e-6, 0.0, SIGMA) == (0.0, 0.0)
