"""The benchmark's RK4 peer uses the same right-hand side as the numpy reference."""

import numpy as np
import pytest

import tsmdob
from tsmdob.kernels.rk4 import rhs
from tsmdob.plant import plant_model
from tsmdob.sim import PIDOB, Step, as_state_space, simulate
from tsmdob.sim.peers import rk4_force


def test_numba_rhs_equals_numpy_reference():
    real, nom = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
    ctrl = as_state_space(PIDOB.from_params(nom), real)
    for coupling in ("stall", "dynamic"):
        model = plant_model(real, coupling)
        f_np, lay = model.rhs_factory(ctrl.A, ctrl.B, ctrl.C, ctrl.D, lambda t: 3.0)
        rng = np.random.default_rng(0)
        y = rng.normal(size=lay.size) * 1e-6
        y[lay.z] = rng.uniform(-0.15, 0.15, 20)
        out = np.empty(lay.size)
        rhs(model.kernel_plant(), model.phi, ctrl.A, ctrl.B, ctrl.C, ctrl.D, y, 3.0, out)
        np.testing.assert_allclose(out, f_np(0.0, y), rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_rk4_agrees_with_engine_at_a_small_step():
    real, nom = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
    ctrl = as_state_space(PIDOB.from_params(nom), real)
    t, F = rk4_force(plant_model(real), ctrl, Step(5.0), 0.002, 5e-8, 1e-5)
    res = simulate(real, PIDOB.from_params(nom), Step(5.0), 0.002, step_s=1.25e-7, output_dt_s=1e-5)
    assert np.max(np.abs(F - res.force)) < 0.005 * np.max(np.abs(F))
