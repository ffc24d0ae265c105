"""Plant models: the contract (:class:`PlantModel`), the segment plant of eqs.
(21)-(24) with the motor of (1)-(2) in its two couplings, the state layout, and a
numpy right-hand side for reference runs under ``scipy.integrate.solve_ivp``."""

from .friction import FRICTION_MODELS, FrictionLaw, friction_law, register_friction_law
from .model import (
    COMMON_CHANNELS,
    PLANT_MODELS,
    DynamicDrive,
    DynamicSegmentPlant,
    ODEReference,
    PlantModel,
    SegmentPlant,
    SingleTendonODE,
    SingleTendonPlant,
    StallDrive,
    StallSegmentPlant,
    StateLayout,
    plant_model,
    register_plant_model,
    segment_forces_np,
)
from .pull_pull import PullPullDynamicPlant, PullPullStallPlant
from .reduced import DahlReducedStallPlant, ReducedStallPlant

__all__ = ["ReducedStallPlant", "DahlReducedStallPlant", "PullPullStallPlant", "PullPullDynamicPlant",
           "PlantModel", "SegmentPlant", "SingleTendonPlant", "ODEReference", "SingleTendonODE", "StallDrive",
           "DynamicDrive", "COMMON_CHANNELS", "StallSegmentPlant", "DynamicSegmentPlant",
           "StateLayout", "PLANT_MODELS", "plant_model", "register_plant_model", "segment_forces_np",
           "FrictionLaw", "FRICTION_MODELS", "friction_law", "register_friction_law"]
