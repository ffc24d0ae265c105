"""Pairing a drive with a friction law into a kernel type the engine can run."""

from __future__ import annotations

from .drives import DRIVE_HOOKS, DYNAMIC_HOOKS, STALL_HOOKS, DynamicPlant, StallPlant
from .friction import DAHL, FRICTION_HOOKS

__all__ = ["register_variant", "HOOKS"]

#: every hook a kernel type needs: the drive's and the friction law's
HOOKS = {**DRIVE_HOOKS, **FRICTION_HOOKS}


def register_variant(cls, drive: dict, friction: dict):
    """Make ``cls`` (a named tuple of plant parameters) runnable by the engine, with the
    drive implementations ``drive`` (every name of ``DRIVE_HOOKS``, e.g. from
    :data:`STALL_HOOKS`) and the friction law ``friction`` (every name of
    ``FRICTION_HOOKS``, e.g. :data:`~tsmdob.kernels.friction.DAHL`). Implementations are
    njit functions with ``inline="always"`` and ``error_model="numpy"``."""
    impls = {**drive, **friction}
    missing = sorted(set(HOOKS) - set(impls))
    unknown = sorted(set(impls) - set(HOOKS))
    if missing or unknown:
        raise ValueError(f"register_variant needs exactly the hooks {sorted(HOOKS)}; missing {missing}, "
                         f"unknown {unknown}")
    for name, table in HOOKS.items():
        table[cls] = impls[name]


register_variant(StallPlant, STALL_HOOKS, DAHL)
register_variant(DynamicPlant, DYNAMIC_HOOKS, DAHL)
