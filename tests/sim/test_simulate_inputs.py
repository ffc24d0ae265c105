"""simulate's run settings are validated by name, and a reference function that returns
a scalar works like a vectorised one (defects found when tsmdob was tried as a new user
would)."""

import math

import numpy as np
import pytest

import tsmdob
from tsmdob.sim import PI, simulate

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


@pytest.mark.parametrize("kwargs,match", [
    ({"duration_s": 0.01, "step_s": 0.006}, r"duration_s must be a whole number of steps"),
    ({"duration_s": 0.001, "output_dt_s": 0.01}, r"output_dt_s must be <= duration_s"),
    ({"force_tol_N": 0.0}, r"force_tol_N must be > 0"),
    ({"force_tol_N": -1.0}, r"force_tol_N must be > 0"),
    ({"force_tol_N": math.nan}, r"force_tol_N"),
])
def test_run_settings_are_validated(kwargs, match):
    args = {"duration_s": 0.001, **kwargs}
    with pytest.raises(ValueError, match=match):
        simulate(REAL, "pi", 1.0, **args)


def test_a_scalar_reference_function_works():
    scalar = simulate(REAL, PI.from_params(NOM), lambda t: 2.0 + math.sin(100.0 * t), 0.002)
    vector = simulate(REAL, PI.from_params(NOM), lambda t: 2.0 + np.sin(100.0 * t), 0.002)
    np.testing.assert_array_equal(scalar.force, vector.force)
    with pytest.raises(ValueError, match="must give one number per time point"):
        simulate(REAL, "pi", lambda t: "five", 0.001)
