"""Scenario TOML tables in and out, with strict keys. The nominal plant is written by
value (a ``[nominal]`` table), so an edited or custom nominal survives a round trip and
reaches sweep workers unchanged."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

from ..control.discrete import SampledSettings
from ..params import validate as v
from ..params.presets import load_preset
from ..params.toml_io import PARAM_SECTIONS, ConfigError, params_from_dict, params_to_dict, read_toml
from ..sim.disturbance import disturbance_from_dict
from ..sim.references import paper_demo_reference, reference_from_dict
from .model import Scenario

__all__ = ["scenario_from_dict", "scenario_to_dict", "load_scenario", "new_scenario_toml", "SIM_KEYS",
           "COMMAND_TABLES"]

SIM_KEYS = {"uncertainty_margin", "controller", "coupling", "duration_s", "step_s", "output_dt_s", "nominal", "plant",
            "q_order", "q_relative_degree", "tail_fraction", "nominal_model", "adaptive", "error_tol_N", "max_step_s"}


def _nominal_from(sim: dict, data: dict, source: str):
    """The nominal plant from ``simulation.nominal`` (a preset name or "self") or from a
    ``[nominal]`` table (parameter sections and an optional ``name``)."""
    by_name = sim.pop("nominal", None)
    table = data.pop("nominal", None)
    nominal = None if by_name in (None, "self") else load_preset(by_name)
    if table is None:
        return nominal
    if by_name is not None:
        raise ConfigError("give either simulation.nominal or a [nominal] table, not both")
    if not isinstance(table, dict):
        raise ConfigError(f"[nominal] must be a table, got {table!r}")
    table = dict(table)
    name = table.pop("name", "nominal")
    if not isinstance(name, str):
        raise ConfigError(f"nominal.name must be a string, got {name!r}")
    try:
        return params_from_dict(table, source=f"{source} [nominal]", name=name)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("section [", "section [nominal.")) from None


#: tables that only some commands read, each checked by the command that reads it
#: (``tsmdob sweep``, ``compare``, ``design``); every other command accepts and ignores
#: them, so one scenario file serves every command
COMMAND_TABLES = ("sweep", "compare", "design")

#: the keys of the [pil] table (tsmdob pil's instruction budget)
PIL_KEYS = frozenset({"clock_mhz", "cycles_per_instruction"})


def scenario_from_dict(data: dict, source: str = "scenario") -> Scenario:
    """Build a :class:`Scenario` from the tables of a scenario file.

    Parameters
    ----------
    data : dict
        The file's tables: ``[simulation]`` (or ``simulation.plant`` naming a preset),
        the parameter sections, and optionally ``[reference]``, ``[nominal]``,
        ``[sampling]``, ``[disturbance]``, ``[analysis]``, ``[uncertainty]`` and ``[pil]``.
        Not modified.
    source : str
        The file's name, used in error messages and as the scenario's name (its stem).

    Returns
    -------
    Scenario
        The validated scenario; :func:`scenario_to_dict` gives ``data`` back.

    Raises
    ------
    ConfigError
        On an unknown table or key or an invalid value; the message names ``source`` and the field.
    """
    try:
        data = copy.deepcopy(data)  # the tables below are consumed; never the caller's
        sim = data.pop("simulation", {})
        ref = data.pop("reference", None)
        if not isinstance(sim, dict):
            raise ConfigError(f"[simulation] must be a table, got {sim!r}")
        unknown = sorted(set(sim) - SIM_KEYS)
        if unknown:
            raise ConfigError(f"unknown key simulation.{unknown[0]} (allowed: {', '.join(sorted(SIM_KEYS))})")
        nominal = _nominal_from(sim, data, source)
        sampling = data.pop("sampling", None)
        disturbance = data.pop("disturbance", None)
        analysis = data.pop("analysis", {})
        uncertainty = data.pop("uncertainty", None)
        if not isinstance(analysis, dict):
            raise ConfigError(f"[analysis] must be a table, got {analysis!r}")
        unknown = sorted(set(analysis) - {"operating_point_N"})
        if unknown:
            raise ConfigError(f"unknown key analysis.{unknown[0]} (allowed: operating_point_N)")
        pil = data.pop("pil", {})
        if not isinstance(pil, dict):
            raise ConfigError(f"[pil] must be a table, got {pil!r}")
        unknown = sorted(set(pil) - PIL_KEYS)
        if unknown:
            raise ConfigError(f"unknown key pil.{unknown[0]} (allowed: {', '.join(sorted(PIL_KEYS))})")
        analysis.update({f"pil_{k}": x for k, x in pil.items()})
        for name in COMMAND_TABLES:
            if not isinstance(data.pop(name, {}), dict):
                raise ConfigError(f"[{name}] must be a table")
        known = {"simulation", "reference", "sampling", "disturbance", "analysis", "nominal", "uncertainty", "pil",
                 *PARAM_SECTIONS}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown table [{unknown[0]}] (allowed: {', '.join(sorted(known))})")
        if "plant" in sim:
            if set(data) & set(PARAM_SECTIONS):
                raise ConfigError("give either simulation.plant or the parameter sections, not both")
            params = load_preset(sim.pop("plant"))
        else:
            params = params_from_dict(data, source=source)
        reference = paper_demo_reference() if ref is None else reference_from_dict(ref)
        if sampling is not None:
            sampling = _sampling_from_table(sampling)
        if disturbance is not None:
            disturbance = disturbance_from_dict(disturbance)
        return Scenario(params=params, reference=reference, nominal=nominal, name=Path(source).stem,
                        sampling=sampling, disturbance=disturbance, uncertainty=uncertainty, **analysis, **sim)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(f"{source}:") else f"{source}: {msg}") from None


def _sampling_from_table(t) -> SampledSettings:
    return SampledSettings(**v.table_of("sampling", t, (f.name for f in dataclasses.fields(SampledSettings))))


def load_scenario(path) -> Scenario:
    """Read a scenario file (TOML) written by hand (or from :func:`scenario_to_dict`).

    Parameters
    ----------
    path : str or path-like
        The scenario file.

    Returns
    -------
    Scenario
        The validated scenario, named after the file's stem.

    Raises
    ------
    ConfigError
        If the file cannot be read, is not valid TOML, or holds an invalid scenario.
    """
    return scenario_from_dict(read_toml(path), source=str(path))


def scenario_to_dict(s: Scenario) -> dict:
    """The scenario as TOML tables; :func:`scenario_from_dict` gives it back exactly."""
    out = {"simulation": {
        "controller": list(s.controller) if isinstance(s.controller, tuple) else s.controller,
        "coupling": s.coupling, "duration_s": s.duration_s, "step_s": s.step_s, "output_dt_s": s.output_dt_s,
        "q_order": s.q_order, "q_relative_degree": s.q_relative_degree,
        "uncertainty_margin": s.uncertainty_margin, "tail_fraction": s.tail_fraction,
        "nominal_model": s.nominal_model}}
    if s.adaptive:
        out["simulation"].update(adaptive=True, error_tol_N=s.error_tol_N, max_step_s=s.max_step_s)
    if s.nominal is None:
        out["simulation"]["nominal"] = "self"
    out.update(params_to_dict(s.params))
    if s.nominal is not None:
        out["nominal"] = {"name": s.nominal.name, **params_to_dict(s.nominal)}
    out["reference"] = s.reference.to_dict()
    if s.sampling is not None:
        out["sampling"] = {f.name: getattr(s.sampling, f.name) for f in dataclasses.fields(SampledSettings)}
    if s.disturbance is not None:
        out["disturbance"] = s.disturbance.to_dict()
    if s.uncertainty is not None:
        out["uncertainty"] = {k: list(b) for k, b in s.uncertainty.items()}
    if s.operating_point_N is not None:
        out["analysis"] = {"operating_point_N": s.operating_point_N}
    pil = {k: getattr(s, f"pil_{k}") for k in sorted(PIL_KEYS)}
    if pil != {k: getattr(Scenario, f"pil_{k}") for k in sorted(PIL_KEYS)}:
        out["pil"] = pil
    return out


def new_scenario_toml(plant: str = "lee2025-real", nominal: str = "lee2025-nominal") -> str:
    """A complete scenario file to start from (``tsmdob scenario new``): the preset
    ``plant``'s parameter sections, ``[simulation]`` (PI and PI+DOB designed on the preset
    ``nominal``, the stall coupling, 1 s) and ``[reference]`` (the paper's), each key
    written out; the optional tables follow as comments. Loading it gives
    :func:`~tsmdob.scenario.model.paper_scenario` for the default presets."""
    from ..params.toml_io import dumps_toml
    from .model import paper_scenario

    s = paper_scenario()
    s = dataclasses.replace(s, params=load_preset(plant), nominal=None, name="scenario")
    data = scenario_to_dict(s)
    data["simulation"]["nominal"] = nominal
    data = {"simulation": data.pop("simulation"), "reference": data.pop("reference"), **data}
    header = (f"tsmdob scenario: the plant {plant}, the controllers designed on {nominal}\n"
              "SI units; a key's unit is in its name. Every table and key: tsmdob config format\n"
              "Run it: tsmdob simulate THIS.toml (also analyze, sweep, compare, design, export-c, pil)")
    optional = """
# Optional tables (uncomment and edit; tsmdob config format lists every key):
# [sampling]            # the controller as a sampled-data loop
# sample_time_s = 1e-4
# noise_std_N = 0.0
# [disturbance]         # d and v of Figure 2
# input_V = {kind = "step", amplitude = 0.5, time_s = 0.5}
# [uncertainty]         # an explicit box instead of the plant-nominal span
# coulomb_coefficient = [0.25, 0.35]
# [sweep]               # tsmdob sweep, compare and design
# margin = 0.1
# [compare]             # tsmdob compare's three tests
# ramp_s = 0.02
# [design]              # tsmdob design
# voltage_limit_V = 24.0
"""
    return dumps_toml(data, header=header) + optional
