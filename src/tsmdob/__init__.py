"""tsmdob: robust force control of tendon-sheath mechanisms.

Implements C. Lee, "Disturbance Observer-Based Robust Force Control for
Tendon-Sheath Mechanisms", Actuators 14 (2025) 320, and goes past it.
"""

from . import capstan
from .control import first_order_coefficients, first_order_plant
from .params import (
    Arc,
    ConfigError,
    Controller,
    Friction,
    Link,
    Motor,
    SheathRoute,
    Tendon,
    TSMParams,
    load_config,
    load_preset,
    preset_names,
    save_config,
)

__version__ = "0.2.0"

__all__ = ["capstan", "first_order_plant", "first_order_coefficients", "Arc", "ConfigError",
           "Controller", "Friction", "Link", "Motor", "SheathRoute", "Tendon", "TSMParams",
           "load_config", "load_preset", "preset_names", "save_config", "__version__"]
