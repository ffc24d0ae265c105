"""The friction laws, one object each: the one list of the laws tsmdob knows.

A :class:`FrictionLaw` holds what the layers above the kernels need of a law: its name
(``[friction] model``), the :class:`~tsmdob.params.groups.Friction` fields it reads, the
fields a sweep or an uncertainty box may vary (``tsmdob.robust.PLANT_PARAMETERS``), and
its numpy reference (the coefficient c of F = c N and the friction state's rate, the
right-hand side ``simulate_ivp`` integrates). Its kernel hooks live under the same name
in :data:`tsmdob.kernels.friction.FRICTION_LAWS` (the kernels import nothing from here);
:func:`tsmdob.plant.register_friction_law` registers both at once.

The numpy references take the law's parameters ``g`` by the kernel's names
(:data:`tsmdob.kernels.layout.SEGMENT_PARAMS`: ``mu_c``, ``sigma``, ``mu_s``, ``v_s``,
``sigma_1``, ``sigma_2``, ``v_reg``), the friction states z and the velocities v
(arrays of one shape); the equations are in :mod:`tsmdob.kernels.friction`.

This module imports nothing else of tsmdob but ``params.validate``, so that the parameter groups can check
``friction.model`` against it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .validate import choice

__all__ = ["FrictionLaw", "FRICTION_MODELS", "add_friction_law", "friction_law", "stribeck_np"]


@dataclass(frozen=True)
class FrictionLaw:
    """One friction law.

    ``name``: what ``[friction] model`` calls it; ``fields``: the ``Friction`` fields it
    reads (any other optional field must keep its default); ``coefficient_np(g, z, v)``
    and ``rate_np(g, z, v)``: its numpy reference (see the module docstring); ``sweep``:
    the fields of ``fields`` a sweep may vary as plant parameters (default: all but
    ``coulomb_coefficient``, which the first-order model already sees); ``summary``: one
    line for listings."""

    name: str
    fields: tuple
    coefficient_np: Callable
    rate_np: Callable
    sweep: tuple | None = None
    summary: str = ""

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ValueError(f"FrictionLaw.name must be an identifier (letters, digits, _), got {self.name!r}")
        fields = tuple(self.fields)
        if not fields or not all(isinstance(f, str) for f in fields):
            raise ValueError(f"FrictionLaw.fields of {self.name!r} must be a non-empty tuple of Friction field "
                             f"names, got {self.fields!r}")
        object.__setattr__(self, "fields", fields)
        for hook in ("coefficient_np", "rate_np"):
            if not callable(getattr(self, hook)):
                raise ValueError(f"FrictionLaw.{hook} of {self.name!r} must be callable (g, z, v) -> array, "
                                 f"got {getattr(self, hook)!r}")
        sweep = tuple(f for f in fields if f != "coulomb_coefficient") if self.sweep is None else tuple(self.sweep)
        outside = [f for f in sweep if f not in fields]
        if outside:
            raise ValueError(f"FrictionLaw.sweep of {self.name!r} may name only its fields {fields}, "
                             f"got {outside[0]!r}")
        object.__setattr__(self, "sweep", sweep)


#: the friction laws by name, in the order they were added: the one list of the laws
FRICTION_MODELS: dict[str, FrictionLaw] = {}


def add_friction_law(law: FrictionLaw) -> FrictionLaw:
    """Add ``law`` to :data:`FRICTION_MODELS` (its kernel hooks are registered apart, under
    the same name: :func:`tsmdob.plant.register_friction_law` does both). A name already
    taken raises, as does anything but a :class:`FrictionLaw`."""
    if not isinstance(law, FrictionLaw):
        raise ValueError(f"a friction law must be a FrictionLaw, got {law!r}")
    if law.name in FRICTION_MODELS and FRICTION_MODELS[law.name] is not law:
        raise ValueError(f"friction law {law.name!r} is already registered (known: {', '.join(FRICTION_MODELS)})")
    FRICTION_MODELS[law.name] = law
    return law


def friction_law(name: str) -> FrictionLaw:
    """The law called ``name``; an unknown name raises a ``ValueError`` naming the known ones."""
    return FRICTION_MODELS[choice("friction.model", name, tuple(FRICTION_MODELS))]


def _bounded_rate(sigma, z, v, bound):
    """sigma (v - z |v| / bound) where the bound is positive, else 0 (no friction)."""
    if np.ndim(bound) == 0 and bound > 0:  # Dahl's one bound, mu_c: no masking needed
        return sigma * (v - z * np.abs(v) / bound)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(bound > 0, sigma * (v - z * np.abs(v) / bound), 0.0)


def stribeck_np(g: dict, v):
    """g(v) = mu_c + (mu_s - mu_c) exp(-(v/v_s)^2), the LuGre bound."""
    return g["mu_c"] + (g["mu_s"] - g["mu_c"]) * np.exp(-(np.asarray(v, float) / g["v_s"]) ** 2)


def _dahl_coefficient(g, z, v):
    return np.asarray(z, float)


def _dahl_rate(g, z, v):
    return _bounded_rate(g["sigma"], np.asarray(z, float), np.asarray(v, float), g["mu_c"])


def _lugre_coefficient(g, z, v):
    z, v = np.asarray(z, float), np.asarray(v, float)
    gv = stribeck_np(g, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        bristle = np.where(gv > 0, v - z * np.abs(v) / gv, 0.0)
    return np.where(gv > 0, z + g["sigma_1"] * bristle, 0.0) + g["sigma_2"] * v


def _lugre_rate(g, z, v):
    z, v = np.asarray(z, float), np.asarray(v, float)
    return _bounded_rate(g["sigma"], z, v, stribeck_np(g, v))


def _coulomb_coefficient(g, z, v):
    v = np.asarray(v, float)
    return g["mu_c"] * np.tanh(v / g["v_reg"]) + g["sigma_2"] * v


def _no_rate(g, z, v):
    return np.zeros_like(np.asarray(z, float))


add_friction_law(FrictionLaw(
    "dahl", ("coulomb_coefficient", "dahl_stiffness_per_m"), _dahl_coefficient, _dahl_rate,
    summary="Dahl (the paper's law): z' = sigma (v - z |v| / mu_c), c = z"))
add_friction_law(FrictionLaw(
    "lugre", ("coulomb_coefficient", "dahl_stiffness_per_m", "static_coefficient", "stribeck_velocity_m_per_s",
              "microdamping_s_per_m", "viscous_coefficient_s_per_m"), _lugre_coefficient, _lugre_rate,
    summary="LuGre with a Stribeck curve"))
add_friction_law(FrictionLaw(
    "coulomb", ("coulomb_coefficient", "viscous_coefficient_s_per_m", "regularization_velocity_m_per_s"),
    _coulomb_coefficient, _no_rate, summary="regularised Coulomb plus viscous: c = mu_c tanh(v / v_reg) + sigma_2 v"))
