"""The segment plant of eqs. (21)-(24) with the motor of (1)-(2): parameters as
plain arrays for the kernels, the state layout, and a numpy right-hand side for
reference runs under ``scipy.integrate.solve_ivp``."""

from .model import COUPLINGS, PlantModel, StateLayout

__all__ = ["PlantModel", "StateLayout", "COUPLINGS"]
