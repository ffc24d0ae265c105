"""Add a plant variant: the stall-coupled segment plant driven by a current amplifier
(an ideal current source: the back-EMF no longer reaches the current).

It follows docs/architecture.md, "How to add a plant". The test suite runs this script
and checks the printed current against the closed form of (1) without back-EMF:
i(t) = (V/R) (1 - exp(-R t / L)).

    python docs/examples/add_a_plant_variant.py
"""

from collections import namedtuple

import numpy as np
from numba import njit

import tsmdob
from tsmdob.kernels import DAHL, SEGMENT_PARAMS, STALL_HOOKS, register_variant
from tsmdob.plant import COMMON_CHANNELS, SingleTendonODE, SingleTendonPlant, StallDrive, register_plant_model
from tsmdob.sim import simulate

# 1. the kernel type: a named tuple of the plant's parameters
NoEmfPlant = namedtuple("NoEmfPlant", SEGMENT_PARAMS)


# 2. the hooks that differ from the stall plant's (njit, inlined, numpy error model)
@njit(inline="always", error_model="numpy")
def no_back_emf(plant, v, om):
    return 0.0


@njit(inline="always", error_model="numpy")
def begin_without_emf(plant, v, i_a, om, T_in, inv_a, h, u_sum):
    # trapezoidal step of L i' + R i = u: i(n+1) = ic (no dependence on dq_1)
    return inv_a * ((plant.L / h - 0.5 * plant.R) * i_a + 0.5 * u_sum), 0.0, 0.0


# the stall drive with two hooks replaced, and Dahl friction
register_variant(NoEmfPlant, {**STALL_HOOKS, "back_emf": no_back_emf, "begin": begin_without_emf}, DAHL)


# 3. the plant model: the stall drive, one tendon with its numpy reference, the new kernel type
@register_plant_model
class CurrentDrivenStallPlant(StallDrive, SingleTendonODE, SingleTendonPlant):
    """Stall coupling with the back-EMF removed (a current-mode amplifier)."""

    name = "stall_no_emf"
    channels = COMMON_CHANNELS
    kernel_type = NoEmfPlant

    def _back_emf(self, g, v1, om):
        return 0.0


if __name__ == "__main__":
    real = tsmdob.load_preset("lee2025-real")
    V = 1.0
    res = simulate(real, "open_loop", V, 0.0005, coupling="stall_no_emf", output_dt_s=1e-5)
    R, L = real.motor.resistance_ohm, real.motor.inductance_H
    exact = V / R * (1.0 - np.exp(-R * res.time / L))
    print(f"max |i - i_exact| / i_final = {np.max(np.abs(res.current - exact)) / (V / R):.3e}")
    print(f"same step, stall coupling with back-EMF: i(end) = "
          f"{simulate(real, 'open_loop', V, 0.0005).current[-1]:.6f} A vs {res.current[-1]:.6f} A")
