"""Pairing a drive with a friction law, a spring law and a distal end into a kernel type
the engine can run, and the kernel types tsmdob ships (:func:`kernel_type`)."""

from __future__ import annotations

from collections import namedtuple

from .distal import ANCHOR, DISTAL_HOOKS, JOINT
from .drives import DRIVE_HOOKS, DYNAMIC_HOOKS, STALL_HOOKS, DynamicPlant, StallPlant
from .friction import FRICTION_HOOKS, FRICTION_LAWS
from .layout import SEGMENT_PARAMS
from .spring import LINEAR, SPRING_HOOKS, TENSION_ONLY
from .trapezoid import register_segment_family

__all__ = ["register_variant", "HOOKS", "kernel_type", "DRIVES", "SPRINGS", "DISTAL_ENDS"]

#: every hook a kernel type needs: the drive's, the friction law's, the spring's and the
#: distal end's
HOOKS = {**DRIVE_HOOKS, **FRICTION_HOOKS, **SPRING_HOOKS, **DISTAL_HOOKS}
#: the drives, spring laws and distal ends by name (the friction laws: ``friction.FRICTION_LAWS``)
DRIVES = {"stall": STALL_HOOKS, "dynamic": DYNAMIC_HOOKS}
SPRINGS = {"linear": LINEAR, "tension_only": TENSION_ONLY}
DISTAL_ENDS = {"anchor": ANCHOR, "joint": JOINT}


def register_variant(cls, drive: dict, friction: dict, spring: dict = LINEAR, distal: dict = ANCHOR):
    """Make ``cls`` (a named tuple of plant parameters) runnable by the engine, with the
    drive implementations ``drive`` (every name of ``DRIVE_HOOKS``, e.g. from
    :data:`STALL_HOOKS`), the friction law ``friction`` (every name of
    ``FRICTION_HOOKS``, e.g. :data:`~tsmdob.kernels.friction.DAHL`) and the spring law
    ``spring`` (default: the paper's linear spring) and the distal end ``distal``
    (default: the paper's fixed anchor). Implementations are njit functions with
    ``inline="always"`` and ``error_model="numpy"``."""
    impls = {**drive, **friction, **spring, **distal}
    missing = sorted(set(HOOKS) - set(impls))
    unknown = sorted(set(impls) - set(HOOKS))
    if missing or unknown:
        raise ValueError(f"register_variant needs exactly the hooks {sorted(HOOKS)}; missing {missing}, "
                         f"unknown {unknown}")
    for name, table in HOOKS.items():
        table[cls] = impls[name]
    register_segment_family(cls)


_TYPES = {("stall", "dahl", "linear", "anchor"): StallPlant, ("dynamic", "dahl", "linear", "anchor"): DynamicPlant}


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_"))


def _make_type(key: tuple) -> type:
    """The kernel type of ``key`` = (drive, law, spring, distal end), made and registered
    on first use (a law added after import gets its types here)."""
    if key not in _TYPES:
        drive, law, spring, end = key
        name = f"{_camel(drive)}{_camel(law)}{_camel(spring)}{_camel(end)}Plant"
        # module-level, so numba's cache finds the class again by its qualified name
        _TYPES[key] = globals()[name] = namedtuple(name, SEGMENT_PARAMS)
    if key not in _REGISTERED:
        drive, law, spring, end = key
        register_variant(_TYPES[key], DRIVES[drive], FRICTION_LAWS[law], SPRINGS[spring], DISTAL_ENDS[end])
        _REGISTERED.add(key)
    return _TYPES[key]


_REGISTERED: set = set()
for _drive in DRIVES:
    for _law in FRICTION_LAWS:
        for _spring in SPRINGS:
            for _end in DISTAL_ENDS:
                _make_type((_drive, _law, _spring, _end))


def kernel_type(drive: str = "stall", friction: str = "dahl", spring: str = "linear", distal: str = "anchor") -> type:
    """The kernel type (named-tuple class) of a drive, a friction law, a spring law and a
    distal end; ``("stall", "dahl", "linear", "anchor")`` is :class:`StallPlant`. A friction
    law whose hooks were added after import (``friction.register_friction_hooks``) gets
    its kernel types here, on first use."""
    known = drive in DRIVES and friction in FRICTION_LAWS and spring in SPRINGS and distal in DISTAL_ENDS
    if not known:
        raise ValueError(f"no kernel type for drive {drive!r}, friction {friction!r}, spring {spring!r}, "
                         f"distal end {distal!r} (drives: {', '.join(DRIVES)}; friction: {', '.join(FRICTION_LAWS)}; "
                         f"springs: {', '.join(SPRINGS)}; distal ends: {', '.join(DISTAL_ENDS)})")
    return _make_type((drive, friction, spring, distal))
