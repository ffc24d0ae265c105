"""TOML in and out with strict keys.

Layout: one table per parameter group (``[motor]``, ``[tendon]``, ``[friction]``,
``[link]``, ``[controller]``) and ``[route]`` with ``arcs = [{length_m, radius_m}, ...]``.
Floats are written with ``repr`` so that reading a written file gives back
exactly the same numbers.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import MISSING, fields
from pathlib import Path

from .groups import (
    Arc,
    Controller,
    Drive,
    Environment,
    Friction,
    Link,
    Motor,
    SheathRoute,
    Tendon,
    TSMParams,
    is_default,
)

__all__ = ["load_config", "save_config", "params_from_dict", "params_to_dict", "dumps_toml",
           "read_toml"]

GROUPS = {"motor": Motor, "tendon": Tendon, "friction": Friction, "link": Link,
          "controller": Controller}
PARAM_SECTIONS = ("motor", "tendon", "route", "friction", "link", "controller", "environment", "drive", "tendon_b",
                  "route_b", "friction_b")
#: sections that may be left out (``[environment]``: the fixed anchor; ``[drive]``: one
#: tendon; ``[tendon_b]``, ``[route_b]``, ``[friction_b]``: copies of tendon a's)
OPTIONAL_SECTIONS = {"environment": Environment, "drive": Drive, "tendon_b": Tendon, "friction_b": Friction,
                     "route_b": None}
#: keys of older files and what replaced them (a mesh-independent tendon)
RENAMED = {"tendon.segment_mass_kg": "tendon.mass_kg, the whole tendon's mass (segment_mass_kg x segments)",
           "tendon.damping_Ns_per_m": "tendon.damping_Ns, the tendon's strain damping "
                                      "(damping_Ns_per_m x length_m / segments)"}
#: optional fields written only when set (see :func:`params_to_dict`): every optional
#: friction field (the paper's Dahl law has none; each later law's parameters have defaults)
LATER_FIELDS = frozenset({f.name for f in fields(Friction) if f.default is not MISSING} | {
                          "slack", "pretension_hold",
                          "force_to_speed_proportional_gain_rad_per_Ns", "force_to_speed_integral_gain_rad_per_Ns2",
                          "speed_proportional_gain_Vs_per_rad", "speed_integral_gain_V_per_rad",
                          "speed_feedforward_rad_per_N", "lqg_integral_weight_per_N2s2", "lqg_voltage_weight_per_V2",
                          "lqg_process_noise_V", "lqg_capstan_ff_fraction", "lqg_integral_deadband_N",
                          "proximal_tension_proportional_gain_V_per_N", "proximal_tension_integral_gain_V_per_Ns",
                          "tension_to_speed_proportional_gain_rad_per_Ns", "tension_to_speed_integral_gain_rad_per_Ns2",
                          "tension_speed_feedforward_rad_per_N"})


class ConfigError(ValueError):
    """A configuration file that cannot be used; the message names the key and the file."""


def _group_from_table(cls, table, where: str):
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, got {table!r}")
    names = [f.name for f in fields(cls)]
    required = [f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING]
    unknown = sorted(set(table) - set(names))
    renamed = [k for k in unknown if f"{where}.{k}" in RENAMED]
    if renamed:
        raise ConfigError(f"{where}.{renamed[0]} is now {RENAMED[f'{where}.{renamed[0]}']}")
    if unknown:
        raise ConfigError(f"unknown key {where}.{unknown[0]} (allowed: {', '.join(names)})")
    missing = [n for n in required if n not in table]
    if missing:
        raise ConfigError(f"missing key {where}.{missing[0]}")
    return cls(**table)


def _route(route, sec: str) -> SheathRoute:
    if not isinstance(route, dict) or set(route) != {"arcs"}:
        raise ConfigError(f"[{sec}] must have exactly the key 'arcs', got {route!r}")
    arcs = route["arcs"]
    if not isinstance(arcs, list):
        raise ConfigError(f"{sec}.arcs must be an array of tables, got {arcs!r}")
    return SheathRoute(tuple(_group_from_table(Arc, a, f"{sec}.arcs[{j}]") for j, a in enumerate(arcs)))


def params_from_dict(data: dict, *, source: str = "config", name: str = "custom") -> TSMParams:
    """Build :class:`TSMParams` from a dict shaped like the TOML file."""
    try:
        unknown = sorted(set(data) - set(PARAM_SECTIONS))
        if unknown:
            raise ConfigError(f"unknown section [{unknown[0]}] "
                              f"(allowed: {', '.join(PARAM_SECTIONS)})")
        for sec in PARAM_SECTIONS:
            if sec not in data and sec not in OPTIONAL_SECTIONS:
                raise ConfigError(f"missing section [{sec}]")
        groups = {sec: _group_from_table(cls, data[sec], sec) for sec, cls in GROUPS.items()}
        for sec, cls in OPTIONAL_SECTIONS.items():
            if sec in data:
                groups[sec] = _route(data[sec], sec) if cls is None else _group_from_table(cls, data[sec], sec)
        return TSMParams(route=_route(data["route"], "route"), name=name, **groups)
    except ValueError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def params_to_dict(params: TSMParams) -> dict:
    """``params`` as a dict of TOML tables, one per parameter section (inverse of :func:`params_from_dict`)."""
    out = {}
    for sec in PARAM_SECTIONS:
        group = getattr(params, sec)
        if group is None:  # an optional section left out
            continue
        if sec in ("route", "route_b"):
            out[sec] = {"arcs": [{"length_m": a.length_m, "radius_m": a.radius_m}
                                 for a in group.arcs]}
        else:
            # fields added after the paper's model are written only when they differ from
            # their defaults, so a file of the paper's model reads as it always did
            out[sec] = {f.name: getattr(group, f.name) for f in fields(group)
                        if not (f.name in LATER_FIELDS and is_default(group, f.name))}
    return out


_ESCAPES = {"\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r", '"': '\\"', "\\": "\\\\"}


def _toml_string(x: str) -> str:
    """A TOML basic string: backslash, quote and every control character escaped."""
    out = []
    for ch in x:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _value(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(x, str):
        return _toml_string(x)
    if isinstance(x, dict):
        return "{ " + ", ".join(f"{k} = {_value(v)}" for k, v in x.items()) + " }"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_value(v) for v in x) + "]"
    raise TypeError(f"cannot write {x!r} to TOML")


def dumps_toml(data: dict, header: str = "") -> str:
    """Write a dict of tables: values scalars, lists or inline tables; a table's dict
    values that are themselves tables of tables become sub-tables (``[nominal.motor]``)."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []

    def table(name, tab):
        if lines:
            lines.append("")
        lines.append(f"[{name}]")
        subs = {k: x for k, x in tab.items() if isinstance(x, dict)}
        for k, x in tab.items():
            if k not in subs:
                lines.append(f"{k} = {_value(x)}")
        for k, x in subs.items():
            table(f"{name}.{k}", x)

    for sec, tab in data.items():
        table(sec, tab)
    return "\n".join(lines) + "\n"


def read_toml(path) -> dict:
    """Read a TOML file into a dict.

    Parameters
    ----------
    path : str or path-like
        The file to read.

    Returns
    -------
    dict
        The file's tables.

    Raises
    ------
    ConfigError
        If the file is missing, unreadable, not UTF-8 or not valid TOML; the message names the path.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a TOML file") from None
    except PermissionError:
        raise ConfigError(f"{path}: not readable (permission denied)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text file (TOML must be UTF-8)") from None


def load_config(path) -> TSMParams:
    """Read parameters written by :func:`save_config` or ``tsmdob config show``.

    Parameters
    ----------
    path : str or path-like
        The TOML file: one table per parameter group (``[motor]``, ``[tendon]``, ``[route]``,
        ...), SI units.

    Returns
    -------
    TSMParams
        The validated parameters, named after the file's stem.

    Raises
    ------
    ConfigError
        If the file cannot be read, is not valid TOML, misses a section, or holds an unknown
        key or an invalid value; the message names the file and the key. (A ``ValueError``.)

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from tsmdob.params import load_preset
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "plant.toml"
    >>> _ = save_config(load_preset("lee2025-real"), path)
    >>> load_config(path).name
    'plant'
    """
    path = Path(path)
    return params_from_dict(read_toml(path), source=str(path), name=path.stem)


def save_config(params: TSMParams, path) -> Path:
    """Write ``params`` as a TOML file that :func:`load_config` reads back.

    The text is written to a temporary file first and then renamed, so a failure leaves
    nothing half-written.

    Parameters
    ----------
    params : TSMParams
        The parameters to write.
    path : str or path-like
        The file to write (replaced if it exists).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    OSError
        If the folder does not exist or is not writable.
    """
    path = Path(path)
    text = dumps_toml(params_to_dict(params),
                      header=f"tsmdob parameters: {params.name}\nSI units; see field names")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
    return path
