"""Parameter groups, presets and TOML configuration."""

from .groups import Arc, Controller, Drive, Environment, Friction, Link, Motor, SheathRoute, Tendon, TSMParams
from .presets import PRESETS, load_preset, preset_names
from .toml_io import (
    ConfigError,
    dumps_toml,
    load_config,
    params_from_dict,
    params_to_dict,
    read_toml,
    save_config,
)

__all__ = ["Arc", "Controller", "Drive", "Environment", "Friction", "Link", "Motor", "SheathRoute", "Tendon",
           "TSMParams", "PRESETS", "load_preset", "preset_names", "ConfigError", "load_config",
           "save_config", "params_from_dict", "params_to_dict", "dumps_toml", "read_toml"]
