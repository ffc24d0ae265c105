"""Field checks shared by the parameter groups.

Every check raises ``ValueError`` naming the field (``group.field``), the value
and the rule, e.g. "tendon.mass_kg must be > 0, got -0.003".
"""

from __future__ import annotations

import math
import numbers


def shown(value) -> str:
    """``value`` as a message shows it: a NumPy scalar or array as the Python number or list
    it holds (``2.0``, not ``np.float64(2.0)``), anything else as its repr."""
    if hasattr(value, "tolist") and type(value).__module__ == "numpy":
        value = value.tolist()
    elif isinstance(value, list | tuple):
        return repr(type(value)(v.tolist() if type(v).__module__ == "numpy" and hasattr(v, "tolist") else v
                                for v in value))
    return repr(value)


def _fail(name: str, value, rule: str):
    raise ValueError(f"{name} must be {rule}, got {shown(value)}")


def real(name: str, value, *, allow_inf: bool = False) -> float:
    """A finite real number (bool is refused: ``True`` is not a stiffness)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        _fail(name, value, "a real number")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        _fail(name, value, "finite")
    return value


def positive(name: str, value, *, allow_inf: bool = False) -> float:
    """``value`` as a float, checked to be > 0 (``inf`` allowed with ``allow_inf``); else ``ValueError``."""
    value = real(name, value, allow_inf=allow_inf)
    if not value > 0.0:
        _fail(name, value, "> 0")
    return value


def nonnegative(name: str, value) -> float:
    """``value`` as a finite float, checked to be >= 0; else ``ValueError``."""
    value = real(name, value)
    if not value >= 0.0:
        _fail(name, value, ">= 0")
    return value


def in_range(name: str, value, lo: float, hi: float, *, lo_open: bool = True) -> float:
    """``value`` as a finite float, checked to lie in (lo, hi] (or [lo, hi] if not ``lo_open``); else ``ValueError``."""
    value = real(name, value)
    ok = (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        _fail(name, value, f"in {'(' if lo_open else '['}{lo}, {hi}]")
    return value


def whole(name: str, value, minimum: int) -> int:
    """A whole number >= minimum; a float with an integer value is refused too
    (``20.0`` segments in a config file is almost always a typo for something)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        _fail(name, value, "a whole number")
    value = int(value)
    if value < minimum:
        _fail(name, value, f">= {minimum}")
    return value


def flag(name: str, value) -> bool:
    """A true/false switch (a number is refused: ``1`` is not ``true`` in a config file)."""
    if not isinstance(value, bool):
        _fail(name, value, "true or false")
    return value


def choice(name: str, value, options: tuple[str, ...]) -> str:
    """``value``, checked to be one of the strings ``options``; else ``ValueError`` listing them."""
    if not isinstance(value, str) or value not in options:
        _fail(name, value, "one of " + ", ".join(repr(o) for o in options))
    return value


def table_of(section: str, table, allowed) -> dict:
    """``table`` checked to be a table whose keys are all in ``allowed`` (a config file's
    ``[section]``); the error names the first unknown key and lists the allowed ones."""
    if not isinstance(table, dict):
        raise ValueError(f"[{section}] must be a table, got {table!r}")
    allowed = list(allowed)
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ValueError(f"unknown key {section}.{unknown[0]} (allowed: {', '.join(allowed)})")
    return table
