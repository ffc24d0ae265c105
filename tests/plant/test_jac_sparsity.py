"""The numpy reference's Jacobian pattern (``jac_sparsity``, what solve_ivp's Radau and BDF
group their finite differences by) holds every non-zero of a finite-difference Jacobian."""

import dataclasses

import numpy as np
import pytest

import tsmdob
from tsmdob.control.controllers import PI, PIDOB
from tsmdob.plant import plant_model
from tsmdob.sim.ivp import as_state_space

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
LUGRE = {"static_coefficient": 0.2, "stribeck_velocity_m_per_s": 1e-3, "microdamping_s_per_m": 0.1,
         "viscous_coefficient_s_per_m": 0.01}


def _fd_jacobian(rhs, y, rel=1e-7):
    f0 = rhs(0.0, y)
    J = np.empty((y.size, y.size))
    for j in range(y.size):
        h = rel * max(1.0, abs(y[j]))
        yy = y.copy()
        yy[j] += h
        J[:, j] = (rhs(0.0, yy) - f0) / h
    return J


@pytest.mark.parametrize("coupling", ["stall", "dynamic"])
@pytest.mark.parametrize("law", ["dahl", "coulomb", "lugre"])
@pytest.mark.parametrize("make", [PI.from_params, PIDOB.from_params], ids=["pi", "pi_dob"])
def test_every_finite_difference_nonzero_is_in_the_pattern(coupling, law, make):
    fr = dataclasses.replace(REAL.friction, model=law, **(LUGRE if law == "lugre" else {}))
    model = plant_model(REAL.replace(friction=fr), coupling)
    ctrl = as_state_space(make(NOM), model.params, NOM)
    rhs, lay = model.rhs_factory(ctrl.A, ctrl.B, ctrl.C, ctrl.D, lambda t: 5.0)
    S = model.jac_sparsity(ctrl.nstates)
    rng = np.random.default_rng(1)
    for _ in range(3):  # away from rest, where some entries vanish by symmetry
        y = model.rest_state(ctrl.nstates) + rng.normal(size=lay.size) * np.where(
            np.arange(lay.size) < 2 * model.f, 1e-5, 1e-2)
        J = _fd_jacobian(rhs, y)
        assert np.all(J[~S] == 0.0)
        # the pattern is not the dense one: the current's row reads only u's and the back-EMF's states
        assert S[lay.i].sum() < lay.size // 2
