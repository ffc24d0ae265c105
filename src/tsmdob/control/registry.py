"""The controller registry: the names TOML, the CLI and sweeps give controllers.

:data:`CONTROLLERS` maps a name to a :class:`ControllerEntry` (its factory, label,
description and the options the factory takes); :func:`register_controller` adds one.
The built-in controllers register themselves in :mod:`tsmdob.control.controllers`
(imported with :mod:`tsmdob.control`, so the registry is full whenever any part of
the package is imported). This module imports no controller, so the discrete runtime
and the feedforwards can resolve names without an import circle.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import NamedTuple

from ..params.groups import TSMParams

__all__ = ["CONTROLLERS", "ControllerEntry", "register_controller", "controller_label", "controller_from_name",
           "resolve_controller", "as_state_space", "check_options"]


class ControllerEntry(NamedTuple):
    """A registered controller: ``factory(design: TSMParams, q: QFilter | None, **options)``
    builds it; ``label`` names it in tables and plots; ``options`` are the keyword options
    the factory takes (any other raises ``ValueError``)."""

    factory: Callable
    label: str
    description: str
    options: tuple[str, ...] = ()


#: name -> ControllerEntry
CONTROLLERS: dict[str, ControllerEntry] = {}


def check_options(controller: str, options: dict, known) -> None:
    """Raise ``ValueError`` naming the first option of ``options`` that is not in ``known``,
    its value and the known options (a misspelt option must not be dropped silently)."""
    for key, value in options.items():
        if key not in known:
            raise ValueError(f"controller {controller!r} has no option {key!r} (got {key} = {value!r}); "
                             f"its options: {', '.join(known) if known else 'none'}")


def _declared_options(factory: Callable) -> tuple[str, ...]:
    """The keyword options of a factory ``(design, q=None, *, ...)``: its named parameters
    after the first two (a ``**options`` catch-all declares none)."""
    try:
        params = list(inspect.signature(factory).parameters.values())
    except (TypeError, ValueError):  # a callable without a signature: no options
        return ()
    named = [p for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    return tuple(p.name for p in named[2:])


def register_controller(name: str, factory: Callable, *, label: str | None = None, description: str = "",
                        options: tuple[str, ...] | None = None):
    """Make a controller nameable from TOML, the CLI and sweeps.

    ``factory(design, q, **options)`` builds it from the design parameters (gains in
    ``design.controller``, P_n from ``design``), an optional Q-filter and the scenario's
    controller options (today ``nominal_model``). ``options`` names the options the
    controller takes (default: the factory's named parameters after ``design`` and ``q``);
    the registered factory raises ``ValueError`` for any other option, naming it, its value
    and the known ones."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"controller name must be an identifier, got {name!r}")
    if not callable(factory):
        raise ValueError(f"controller factory for {name!r} must be callable, got {factory!r}")
    known = _declared_options(factory) if options is None else tuple(options)

    @functools.wraps(factory)
    def checked(design, q=None, **opts):
        check_options(name, opts, known)
        return factory(design, q, **opts)

    CONTROLLERS[name] = ControllerEntry(checked, label or name, description, known)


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
