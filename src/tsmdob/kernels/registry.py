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


for _drive in DRIVES:
    for _law in FRICTION_LAWS:
        for _spring in SPRINGS:
            for _end in DISTAL_ENDS:
                _key = (_drive, _law, _spring, _end)
                if _key not in _TYPES:
                    _name = f"{_camel(_drive)}{_camel(_law)}{_camel(_spring)}{_camel(_end)}Plant"
                    # module-level, so numba's cache finds the class again by its qualified name
                    _TYPES[_key] = globals()[_name] = namedtuple(_name, SEGMENT_PARAMS)
                register_variant(_TYPES[_key], DRIVES[_drive], FRICTION_LAWS[_law], SPRINGS[_spring],
                                 DISTAL_ENDS[_end])


def kernel_type(drive: str = "stall", friction: str = "dahl", spring: str = "linear", distal: str = "anchor") -> type:
    """The kernel type (named-tuple class) of a drive, a friction law, a spring law and a
    distal end; ``("stall", "dahl", "linear", "anchor")`` is :class:`StallPlant`."""
    key = (drive, friction, spring, distal)
    if key not in _TYPES:
        raise ValueError(f"no kernel type for drive {drive!r}, friction {friction!r}, spring {spring!r}, "
                         f"distal end {distal!r} (drives: {', '.join(DRIVES)}; friction: {', '.join(FRICTION_LAWS)}; "
                         f"springs: {', '.join(SPRINGS)}; distal ends: {', '.join(DISTAL_ENDS)})")
    return _TYPES[key]
