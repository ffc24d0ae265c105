"""The Dahl reduced plant's kernel (kernels.dahl_massless) against its numpy references:
the residual against the sweep of DahlReducedStallPlant.chain_np, the Jacobian against
central differences, and a whole open-loop run against solve_ivp on the continuous model
(monotone_rhs_np)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tsmdob
from tsmdob.kernels.dahl_massless import massless_jacobian, massless_residual
from tsmdob.plant import DahlReducedStallPlant
from tsmdob.sim import PiecewiseLinear, simulate

REAL = tsmdob.load_preset("lee2025-real")


def _g(model):
    return dict(zip(model.param_names(), model.par_vector, strict=True))


@pytest.mark.parametrize("tension_out_N", [0.5, 5.0, 20.0])
def test_residual_vanishes_on_the_reference_sweep(tension_out_N):
    """chain_np builds the end state that meets every balance from T_out (B1)-(B3), from an
    earlier state of a pull; the kernel's residual at those displacements is zero to rounding."""
    model = DahlReducedStallPlant(REAL)
    g = _g(model)
    f = model.f
    _, _, q0, z0 = model.chain_np(np.zeros(f), np.zeros(f), 0.4 * tension_out_N)  # a state part-way up
    T_in, T, q1, z1 = model.chain_np(q0, z0, tension_out_N)
    dq = q1 - q0
    out = [np.empty(f) for _ in range(5)]
    # the current's coefficients chosen so that k_tq i(n+1) is the sweep's T_in
    norm, T_in_k = massless_residual(g["k"], g["mu_c"], g["sigma"], g["k_torque"], model.phi, q0, z0, dq,
                                     T_in / g["k_torque"], 0.0, 0.0, *out)
    T1, q1_k, z1_k, _, res = out
    assert T_in_k == pytest.approx(T_in, rel=1e-12)
    np.testing.assert_allclose(T1, T, rtol=1e-9)
    np.testing.assert_allclose(z1_k, z1, rtol=1e-9, atol=1e-15)
    assert norm < 1e-9 * tension_out_N


def test_jacobian_matches_central_differences():
    """massless_jacobian (tridiagonal plus the corner of T_f's feedthrough into the current)
    against central differences of massless_residual, at a state where some segments
    slide and some stick, with back-EMF and feedthrough terms on."""
    model = DahlReducedStallPlant(REAL)
    g = _g(model)
    f = model.f
    rng = np.random.default_rng(3)
    _, _, q0, z0 = model.chain_np(np.zeros(f), np.zeros(f), 6.0)
    dq = rng.normal(0.0, 2e-8, f)  # tens of nm: both sides of the pre-sliding length mu_c/sigma = 7.5 nm
    dq[np.abs(dq) < 1e-10] = 1e-9  # away from the kink at dq = 0
    args = (g["k"], g["mu_c"], g["sigma"], g["k_torque"], model.phi, q0, z0)
    ic, di_x, di_f = 0.2, 8e3, -1.5e-3

    def res_of(x):
        out = [np.empty(f) for _ in range(5)]
        _, T_in1 = massless_residual(*args, x, ic, di_x, di_f, *out)
        return out[4].copy(), T_in1, out

    r0, T_in1, (T1, _, z1, dz1, _) = res_of(dq)
    lo, di, up = np.zeros(f), np.zeros(f), np.zeros(f)
    kappa = massless_jacobian(g["k"], g["k_torque"], model.phi, T_in1, T1, z1, dz1, di_x, di_f, lo, di, up)
    J = np.diag(di) + np.diag(up[:-1], 1) + np.diag(lo[1:], -1)
    J[0, -1] += kappa
    eps = 1e-13
    Jfd = np.empty((f, f))
    for j in range(f):
        e = np.zeros(f)
        e[j] = eps
        Jfd[:, j] = (res_of(dq + e)[0] - res_of(dq - e)[0]) / (2 * eps)
    np.testing.assert_allclose(J, Jfd, rtol=1e-5, atol=1e-6 * np.abs(Jfd).max())


def test_open_loop_pull_follows_the_continuous_model():
    """A slow voltage ramp from rest pulls every segment toward the motor the whole time,
    where the continuous model (B1)-(B4) is a smooth ODE (monotone_rhs_np): solve_ivp at
    rtol 1e-10 is the reference. The engine's error falls as h^2 (the Dahl update is exact
    over a step; the current is trapezoidal): measured 8.5e-7 and 2.1e-7 of T_out at 20 and
    10 us."""
    model = DahlReducedStallPlant(REAL)
    f = model.f
    T, U = 0.02, 0.5
    volts = PiecewiseLinear(times_s=(0.0, T), values=(0.0, U))
    rhs = model.monotone_rhs_np(lambda t: U * t / T, -1.0)
    t_eval = np.linspace(0.0, T, 21)
    sol = solve_ivp(rhs, (0.0, T), np.zeros(f + 1), method="Radau", rtol=1e-10, atol=1e-14, t_eval=t_eval)
    assert sol.success
    T_out = np.array([rhs.outputs(y)[1][-1] for y in sol.y.T])
    v = np.array([rhs.velocities(t, y) for t, y in zip(sol.t[1:], sol.y.T[1:], strict=True)])
    assert np.all(v < 0.0)  # the reference's assumption: every segment moves toward the motor
    errs = []
    for h in (2e-5, 1e-5):
        res = simulate(REAL, "open_loop", volts, T, coupling="stall_dahl_reduced", step_s=h, output_dt_s=1e-3)
        errs.append(np.max(np.abs(res.tension[:, -1] - T_out)) / T_out[-1])
    assert 3.5 < errs[0] / errs[1] < 4.5  # second order
    assert errs[1] < 1e-6
