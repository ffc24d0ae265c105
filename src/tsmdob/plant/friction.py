"""Friction laws, registered in one call: the law (a
:class:`~tsmdob.params.friction_laws.FrictionLaw`: its name, fields, sweepable fields and
numpy reference) and its kernel hooks (:data:`tsmdob.kernels.friction.FRICTION_HOOKS`).

The list of laws is :data:`tsmdob.params.friction_laws.FRICTION_MODELS` (the parameter
groups check ``friction.model`` against it); the kernels keep the hooks under the same
name (:data:`tsmdob.kernels.friction.FRICTION_LAWS`) and make the kernel types of a new
law when a plant first asks for one. docs/architecture.md, "How to add a friction law",
and ``docs/examples/add_a_friction_law.py`` show a law added this way.
"""

from __future__ import annotations

from dataclasses import fields

from ..kernels.friction import FRICTION_LAWS as KERNEL_HOOKS
from ..kernels.friction import register_friction_hooks
from ..params.friction_laws import FRICTION_MODELS, FrictionLaw, add_friction_law, friction_law
from ..params.groups import Friction

__all__ = ["FrictionLaw", "FRICTION_MODELS", "register_friction_law", "friction_law", "check_friction_laws"]


def register_friction_law(law: FrictionLaw, hooks: dict) -> FrictionLaw:
    """Make the friction law ``law`` usable as ``[friction] model = law.name`` everywhere
    (parameters, TOML, the engine, ``simulate_ivp``, sweeps): its kernel ``hooks`` (njit
    functions by the names of ``kernels.friction.FRICTION_HOOKS``) go to the kernels, the
    law to :data:`FRICTION_MODELS`. Its ``fields`` must be fields of
    :class:`~tsmdob.params.Friction`. Returns ``law``."""
    if not isinstance(law, FrictionLaw):
        raise ValueError(f"a friction law must be a FrictionLaw, got {law!r}")
    names = [f.name for f in fields(Friction) if f.name != "model"]
    unknown = [f for f in law.fields if f not in names]
    if unknown:
        raise ValueError(f"FrictionLaw.fields of {law.name!r} must be Friction fields ({', '.join(names)}), "
                         f"got {unknown[0]!r}")
    if law.name in FRICTION_MODELS and FRICTION_MODELS[law.name] is not law:
        raise ValueError(f"friction law {law.name!r} is already registered (known: {', '.join(FRICTION_MODELS)})")
    register_friction_hooks(law.name, hooks)
    return add_friction_law(law)


def check_friction_laws() -> None:
    """Raise unless every law of :data:`FRICTION_MODELS` has kernel hooks and every set of
    hooks belongs to a law (the two registries name the same laws)."""
    laws, hooks = set(FRICTION_MODELS), set(KERNEL_HOOKS)
    if laws != hooks:
        raise ValueError(f"friction laws without kernel hooks: {sorted(laws - hooks)}; kernel hooks without a "
                         f"law: {sorted(hooks - laws)}")
