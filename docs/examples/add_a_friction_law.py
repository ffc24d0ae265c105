"""Add a friction law: Coulomb friction regularised by a square root instead of tanh,
    c = mu_c v / sqrt(v^2 + v_reg^2) + sigma_2 v      (no friction state),
with the fields ``coulomb_coefficient``, ``viscous_coefficient_s_per_m`` and
``regularization_velocity_m_per_s`` of ``[friction]``.

It follows docs/architecture.md, "How to add a friction law": the kernel hooks, the law
(its fields, what a sweep may vary, its numpy reference) and one registration call.
The test suite runs this script and checks what it prints:

* the engine against ``simulate_ivp`` (which integrates the law's numpy reference);
* with mu_c = 0 the law is pure viscous friction, as is the built-in ``"coulomb"`` law:
  the two engine runs must agree to rounding.

    python docs/examples/add_a_friction_law.py
"""

import dataclasses
import math

import numpy as np
from numba import njit

import tsmdob
from tsmdob.plant import FrictionLaw, register_friction_law
from tsmdob.sim import PI, Step, simulate
from tsmdob.sim.ivp import simulate_ivp


# 1. the kernel hooks (njit, inlined, numpy error model; see tsmdob.kernels.friction)
@njit(inline="always", error_model="numpy")
def sqrt_coulomb(v, mu_c, v_reg, sigma_2):
    """c and dc/dv."""
    r = math.sqrt(v * v + v_reg * v_reg)
    return mu_c * v / r + sigma_2 * v, mu_c * v_reg * v_reg / (r * r * r) + sigma_2


@njit(inline="always", error_model="numpy")
def coefficient(plant, z, v):
    return sqrt_coulomb(v, plant.mu_c, plant.v_reg, plant.sigma_2)[0]


@njit(inline="always", error_model="numpy")
def step(plant, z, dq, v0, h):
    # no state: z stays; the end-of-step velocity is v1 = 2 dq / h - v0
    _, dc = sqrt_coulomb(2.0 * dq / h - v0, plant.mu_c, plant.v_reg, plant.sigma_2)
    return z, dc * 2.0 / h


@njit(error_model="numpy")
def rate(plant, z, v):
    return 0.0


# 2. the law: its name, fields, numpy reference (g: the kernel's parameter names)
def coefficient_np(g, z, v):
    v = np.asarray(v, float)
    return g["mu_c"] * v / np.sqrt(v * v + g["v_reg"] ** 2) + g["sigma_2"] * v


SQRT_COULOMB = FrictionLaw(
    "sqrt_coulomb", ("coulomb_coefficient", "viscous_coefficient_s_per_m", "regularization_velocity_m_per_s"),
    coefficient_np, lambda g, z, v: np.zeros_like(np.asarray(z, float)),
    summary="Coulomb regularised by a square root, plus viscous")

# 3. one call: [friction] model = "sqrt_coulomb" now works in parameters, TOML, the
# engine, simulate_ivp and sweeps
register_friction_law(SQRT_COULOMB, {"friction_coefficient": coefficient, "friction_step": step,
                                     "friction_rate": rate})


if __name__ == "__main__":
    real, nom = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
    law = dataclasses.replace(real.friction, model="sqrt_coulomb", viscous_coefficient_s_per_m=0.5,
                              regularization_velocity_m_per_s=1e-3)
    p = real.replace(friction=law)
    ctrl = PI.from_params(nom)
    a = simulate_ivp(p, ctrl, Step(5.0), 0.002, method="Radau", rtol=1e-7, atol=1e-9, output_dt_s=1e-5)
    b = simulate(p, ctrl, Step(5.0), 0.002, output_dt_s=1e-5)
    n = min(len(a.time), len(b.time))
    print(f"engine vs solve_ivp: max |dF| / peak = "
          f"{np.max(np.abs(a.force[:n] - b.force[:n])) / np.max(np.abs(a.force)):.3e}")
    # mu_c = 0: both laws are c = sigma_2 v
    viscous = real.replace(friction=dataclasses.replace(law, coulomb_coefficient=0.0))
    builtin = real.replace(friction=dataclasses.replace(law, model="coulomb", coulomb_coefficient=0.0))
    c, d = simulate(viscous, ctrl, Step(5.0), 0.002), simulate(builtin, ctrl, Step(5.0), 0.002)
    print(f"mu_c = 0, sqrt_coulomb vs coulomb: max |dF| = {np.max(np.abs(c.force - d.force)):.3e} N")
    full = simulate(real.replace(friction=dataclasses.replace(law, model="coulomb")), ctrl, Step(5.0), 0.002,
                    output_dt_s=1e-5)
    print(f"mu_c > 0, sqrt_coulomb vs coulomb: max |dF| = {np.max(np.abs(b.force - full.force)):.3e} N")
