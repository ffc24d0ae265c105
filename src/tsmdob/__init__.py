"""tsmdob: robust force control of tendon-sheath mechanisms.

Implements C. Lee, "Disturbance Observer-Based Robust Force Control for
Tendon-Sheath Mechanisms", Actuators 14 (2025) 320, and goes past it.

The names below are loaded on first use (PEP 562), so that ``import tsmdob`` and the
``tsmdob`` command start without importing numpy, scipy and python-control.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.2.0"

#: public name -> the module that defines it
_LAZY = {
    "capstan": "tsmdob.capstan",
    "first_order_plant": "tsmdob.control",
    "first_order_coefficients": "tsmdob.control",
    **{name: "tsmdob.params" for name in (
        "Arc", "ConfigError", "Controller", "Friction", "Link", "Motor", "SheathRoute", "Tendon", "TSMParams",
        "load_config", "load_preset", "preset_names", "save_config")},
}

__all__ = [*_LAZY, "__version__"]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'tsmdob' has no attribute {name!r}")
    mod = importlib.import_module(module)
    value = mod if name == "capstan" else getattr(mod, name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # pragma: no cover - the same names, for type checkers and IDEs
    from . import capstan  # noqa: F401
    from .control import first_order_coefficients, first_order_plant  # noqa: F401
    from .params import (  # noqa: F401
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
