"""The scenario file format, every table and key, generated from the code that reads it.

``tsmdob config format`` prints it; the documentation site renders it (``docs/conf.py``).
Each table's keys are taken from what its reader accepts: the dataclass a table becomes
(parameter sections, ``[sampling]``, ``[reference]`` kinds, ``[disturbance]``), the key
sets the readers check (``[simulation]``, ``[pil]``, ``[analysis]``) and the default
tables of the commands (``[sweep]``, ``[compare]``, ``[design]``). Defaults are those
objects' own; the meaning of a key is its source comment or its docstring entry, and its
unit is in its name (SI: ``_s``, ``_N``, ``_V``, ``_m``, ...). ``tests/reference/test_reference.py``
checks that every key listed here is accepted and that a key not listed is refused.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import re
import textwrap

from .control.discrete import SampledSettings
from .control.joint_control import JOINT_CONTROLLERS
from .design.tune import DESIGN_DEFAULTS
from .params.groups import Arc, Drive, Environment
from .params.toml_io import GROUPS
from .robust.uncertainty import PHYSICAL_PARAMETERS, PLANT_PARAMETERS
from .scenario.config import PIL_KEYS, SIM_KEYS
from .scenario.joints import JOINT_CONTROL_KEYS, JointControlScenario
from .scenario.model import Scenario
from .sim.disturbance import Disturbance
from .sim.references import KINDS
from .sweep.compare import COMPARE_DEFAULTS
from .sweep.runner import SWEEP_DEFAULTS

__all__ = ["scenario_reference", "table_keys"]

#: [simulation] keys that are not Scenario fields, and what they mean
SIM_ONLY = {"plant": "a preset name instead of the parameter sections (`tsmdob presets`)",
            "nominal": 'a preset name the controllers are designed on, or "self" (default: the plant itself); '
                       "or give a `[nominal]` table"}


def _notes(cls) -> dict[str, str]:
    """Field -> its meaning: the trailing source comment of the field's line, else its
    entry in the class docstring's numpy-style Parameters section."""
    notes: dict[str, str] = {}
    doc = inspect.getdoc(cls) or ""
    for m in re.finditer(r"^([\w, ]+) : [^\n]*\n((?:    [^\n]*\n?)+)", doc, flags=re.M):
        text = " ".join(m.group(2).split())
        for name in m.group(1).split(","):
            notes[name.strip()] = text
    try:
        src = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return notes
    lines = src.splitlines()
    for node in ast.parse(src).body[0].body:
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            line = lines[node.lineno - 1]
            if "  # " in line:
                notes[node.target.id] = line.split("  # ", 1)[1].strip()
    return notes


def _clean(text: str) -> str:
    """Plain Markdown: Sphinx roles (``:attr:`mu_s```) as code, no table-breaking bars."""
    return re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text).replace("|", "/")


def _summary(cls) -> str:
    """The first paragraph of a class's docstring, on one line."""
    return _clean(" ".join((inspect.getdoc(cls) or "").split("\n\n")[0].split()))


def _value(x) -> str:
    if dataclasses.is_dataclass(x) or x is dataclasses.MISSING:
        return "required" if x is dataclasses.MISSING else "(a table)"
    if isinstance(x, float) and math.isinf(x):
        return "inf (none)" if x > 0 else "-inf"
    if isinstance(x, float) and math.isnan(x):
        return "nan (resolved from the scenario)"
    if isinstance(x, str):
        return f'"{x}"'
    if x is None:
        return "unset"
    if isinstance(x, bool):
        return str(x).lower()
    return repr(x)


def _field_default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _rows(keys, defaults: dict, notes: dict) -> list[str]:
    out = ["| key | default | meaning |", "|---|---|---|"]
    for k in keys:
        out.append(f"| `{k}` | {_value(defaults.get(k, dataclasses.MISSING))} | {_clean(notes.get(k, ''))} |")
    return out


def _dataclass_table(cls, skip=()) -> list[str]:
    fields = [f for f in dataclasses.fields(cls) if f.name not in skip and f.init]
    return _rows([f.name for f in fields], {f.name: _field_default(f) for f in fields}, _notes(cls))


def table_keys() -> dict[str, set[str]]:
    """Table name -> the keys this reference lists for it (``[reference]`` and
    ``[disturbance]``: the keys of every kind, with ``kind``)."""
    keys = {sec: {f.name for f in dataclasses.fields(cls)} for sec, cls in GROUPS.items()}
    keys.update(environment={f.name for f in dataclasses.fields(Environment)},
                drive={f.name for f in dataclasses.fields(Drive)}, route={"arcs"},
                simulation=set(SIM_KEYS), sampling={f.name for f in dataclasses.fields(SampledSettings)},
                pil=set(PIL_KEYS), analysis={"operating_point_N"}, sweep=set(SWEEP_DEFAULTS),
                compare=set(COMPARE_DEFAULTS), design=set(DESIGN_DEFAULTS),
                disturbance={f.name for f in dataclasses.fields(Disturbance)},
                reference={"kind"} | {f.name for cls in KINDS.values() for f in dataclasses.fields(cls)})
    return keys


def scenario_reference() -> str:
    """The scenario format as Markdown: one section per table, one row per key."""
    scen_fields = {f.name: f for f in dataclasses.fields(Scenario)}
    scen_notes = _notes(Scenario)
    out = ["# The scenario file format", "",
           "A scenario is one TOML file that every command reads (`simulate`, `analyze`, `sweep`, `compare`, "
           "`design`, `export-c`, `export-fmu`, `pil`). Keys are strict: an unknown table or key is refused with "
           "the allowed ones. SI units throughout; a key's unit is in its name. This page is generated from the "
           "code that reads the file (`tsmdob config format` prints it).", "",
           "The plant: either `simulation.plant = PRESET` or every parameter section below "
           "(`tsmdob config show lee2025-real` prints a complete set to edit). `tsmdob scenario new` writes a "
           "complete scenario, every key written out, to start from.", ""]
    for sec, cls in GROUPS.items():
        out += [f"## `[{sec}]`", "", _summary(cls), ""]
        out += _dataclass_table(cls) + [""]
    out += ["## `[route]`", "", "The sheath's path: `arcs` `= [{length_m = ..., radius_m = ...}, ...]`, one table "
            "per arc of constant curvature (the capstan angle of each is length / radius).", ""]
    out += _dataclass_table(Arc) + [""]
    for sec, cls, note in (("environment", Environment, "Optional: a moving joint against an environment "
                            "(left out: the fixed anchor)."),
                           ("drive", Drive, "Optional: the pull-pull drive (left out: one tendon). `[tendon_b]`, "
                            "`[route_b]` and `[friction_b]` take the keys of `[tendon]`, `[route]` and `[friction]` "
                            "for the second tendon (left out: copies of the first).")):
        out += [f"## `[{sec}]`", "", note, ""] + _dataclass_table(cls) + [""]
    out += ["## `[simulation]`", "", "How the scenario runs.", ""]
    defaults = {k: _field_default(scen_fields[k]) for k in SIM_KEYS if k in scen_fields}
    notes = {**{k: scen_notes.get(k, "") for k in SIM_KEYS}, **SIM_ONLY}
    out += _rows(sorted(SIM_KEYS), {**defaults, "plant": None, "nominal": None}, notes) + [""]
    out += ["## `[reference]`", "", "The force reference r(t), N: a table with `kind` and that kind's keys "
            "(left out: the paper's ramp to 5 N, then 5 + 3 sin(2 pi 5 t)).", ""]
    for kind, cls in KINDS.items():
        out += [f"### `kind = \"{kind}\"`", "", _summary(cls), ""]
        out += _dataclass_table(cls) + [""]
    out += ["## `[disturbance]`", "", "Optional: d and v of Figure 2. `input_V` and `measurement_N` are signal "
            "tables of the kinds of `[reference]`.", ""] + _dataclass_table(Disturbance) + [""]
    out += ["## `[sampling]`", "", "Optional: the controller as a sampled-data loop (left out: continuous time). "
            + _clean(" ".join((inspect.getdoc(SampledSettings) or "").split())), ""]
    out += _dataclass_table(SampledSettings) + [""]
    out += ["## `[nominal]`", "", "Optional: the nominal plant by value, the parameter sections above (and an "
            "optional `name`) under `[nominal.motor]`, `[nominal.tendon]`, ...", ""]
    out += ["## `[uncertainty]`", "", "Optional: an explicit box, `name = [lower, upper]`, over these names "
            "(left out: the box spanned by the plant and the nominal, widened by `simulation.uncertainty_margin`):",
            "", ", ".join(f"`{n}`" for n in sorted({*PHYSICAL_PARAMETERS, *PLANT_PARAMETERS})), ""]
    out += ["## `[analysis]`", ""] + _rows(["operating_point_N"], {"operating_point_N": None}, scen_notes) + [""]
    pil_defaults = {k: _field_default(scen_fields[f"pil_{k}"]) for k in PIL_KEYS}
    pil_notes = {"clock_mhz": "the processor clock the instruction budget is stated at, MHz",
                 "cycles_per_instruction": "cycles assumed per executed instruction"}
    out += ["## `[pil]`", "", "For `tsmdob pil`.", ""] + _rows(sorted(PIL_KEYS), pil_defaults, pil_notes) + [""]
    for sec, defaults, note in (("sweep", SWEEP_DEFAULTS, "For `tsmdob sweep`, `compare` and `design`: how the "
                                 "plants are drawn and run."),
                                ("compare", COMPARE_DEFAULTS, "For `tsmdob compare` and `design`: the three tests."),
                                ("design", DESIGN_DEFAULTS, "For `tsmdob design` (`tsmdob design --help` says "
                                 "what each option does).")):
        out += [f"## `[{sec}]`", "", note, ""] + _rows(list(defaults), defaults, {}) + [""]
    out += ["## Joint-chain files", "", "A file with a `[joints]` table is a tendon-driven joint chain "
            "(`tsmdob.params.joints`: `[[joints.joint]]`, `[[joints.motor]]`, `[[joints.tendon]]` with the "
            "`[motor]`, `[tendon]`, `[route]` and `[friction]` sections above) and takes one more table, "
            "`[joint_control]`, which `tsmdob simulate`, `analyze`, `compare`, `sweep`, `design` and `export-c` "
            "take (`tsmdob.scenario.joints`, `docs/examples/wrist_control.toml`, `wrist_torque.toml`). Its keys:", ""]
    jc = JointControlScenario.__dataclass_fields__
    jc_defaults = {k: _field_default(jc[k]) for k in JOINT_CONTROL_KEYS if k in jc}
    jc_notes = {"controller": "one of " + ", ".join(f"`{c}`" for c in JOINT_CONTROLLERS)
                              + ", or a list (left out: all three); or `joint_torque` (a torque loop, alone: "
                              "every joint needs an `environment`)",
                "reference": "a table: `kind = \"sines\"` with `amplitude_deg`, `frequency_Hz`, `phase_deg`, "
                             "`offset_deg` (one value per joint), or `kind = \"hold\"` with `angle_deg`, `ramp_s` "
                             "(left out: 30 degrees at 1 Hz on every joint); for `joint_torque` in N m: "
                             "`amplitude_Nm`, `offset_Nm`, `torque_Nm` in place of the degrees (required)",
                "options": "`[joint_control.options.<controller>]`: that loop's options "
                           "(`tsmdob.control.joint_control`)",
                "design": "`[joint_control.design]`: `tsmdob design`'s scan and gate on the file (`low`, `high`, "
                          "`grid_ratio`, `check_samples`, `verify_samples`, `candidates`, `limit_cycle_deg`, "
                          "`converged_rel`; `tsmdob.design.joints`)",
                "settle_s": "the metrics' window starts here, s",
                "motor_encoder_counts": "per motor-shaft revolution, before the gearbox; 0: ideal",
                "rtol": "solve_ivp's, per sample interval", "atol": "solve_ivp's, per sample interval"}
    out += _rows(list(JOINT_CONTROL_KEYS), {**jc_defaults, "reference": None, "options": None,
                                            "controller": None, "design": None}, jc_notes) + [""]
    return "\n".join(out)
