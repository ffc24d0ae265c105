"""The controller registry: the names TOML, the CLI and sweeps give controllers.

:data:`CONTROLLERS` maps a name to a :class:`ControllerEntry` (its factory, label and
description); :func:`register_controller` adds one.
The built-in controllers register themselves in :mod:`tsmdob.control.controllers`
(imported with :mod:`tsmdob.control`, so the registry is full whenever any part of
the package is imported). This module imports no controller, so the discrete runtime
and the feedforwards can resolve names without an import circle.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from ..params.groups import TSMParams

__all__ = ["CONTROLLERS", "ControllerEntry", "register_controller", "controller_label", "controller_from_name",
           "resolve_controller", "as_state_space"]


class ControllerEntry(NamedTuple):
    """A registered controller: ``factory(design: TSMParams, q: QFilter | None, **options)``
    builds it; ``label`` names it in tables and plots."""

    factory: Callable
    label: str
    description: str


#: name -> ControllerEntry
CONTROLLERS: dict[str, ControllerEntry] = {}


def register_controller(name: str, factory: Callable, *, label: str | None = None, description: str = ""):
    """Make a controller nameable from TOML, the CLI and sweeps. ``factory(design, q,
    **options)`` builds it from the design parameters (gains in ``design.controller``, P_n
    from ``design``), an optional Q-filter and the scenario's controller options (today
    ``nominal_model``; a factory ignores those it does not use)."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"controller name must be an identifier, got {name!r}")
    if not callable(factory):
        raise ValueError(f"controller factory for {name!r} must be callable, got {factory!r}")
    CONTROLLERS[name] = ControllerEntry(factory, label or name, description)


def controller_label(name: str) -> str:
    """The registered label of a controller name (the name itself if unregistered)."""
    entry = CONTROLLERS.get(name)
    return entry.label if entry else name


def controller_from_name(name: str, params: TSMParams, nominal: TSMParams | None = None, q=None):
    """The registered controller ``name`` designed on ``nominal`` (gains and P_n; if
    omitted, the plant ``params`` itself)."""
    if name not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    return CONTROLLERS[name].factory(nominal or params, q)


def resolve_controller(controller, params: TSMParams | None = None, nominal: TSMParams | None = None):
    """The controller object: a registered name designed on ``nominal`` (else ``params``),
    or the object itself."""
    if isinstance(controller, str):
        if params is None:
            raise ValueError(f"controller {controller!r} is a name: its design parameters are needed")
        controller = controller_from_name(controller, params, nominal)
    return controller


def as_state_space(controller, params: TSMParams | None = None, nominal: TSMParams | None = None):
    """The state-space form (a :class:`~tsmdob.control.ControllerSS`) of a controller (a
    registered name or any object of the contract)."""
    controller = resolve_controller(controller, params, nominal)
    state_space = getattr(controller, "state_space", None)
    if state_space is None:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)} or an object with "
                         f"state_space() (see tsmdob.control.controllers), got {controller!r}; a controller "
                         "without a state-space form runs in the sampled-data loop (simulate_sampled)")
    return state_space()
