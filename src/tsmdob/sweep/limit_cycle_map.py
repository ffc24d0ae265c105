"""A limit-cycle map: the simulated cycle amplitude over a grid of two parameters, with
the reduced-orbit prediction's boundary and contours over it (``tsmdob analyze --map``).

Each grid point is the scenario's DOB controller (or first closed-loop controller) on its
plant with the two parameters set, stepped to the operating point: the full plant at
5 us (``full_orbit``) and the reduced plant (``reduced_orbit``), run in parallel through
the sweep's executors."""

from __future__ import annotations

import dataclasses
from concurrent.futures import as_completed

import numpy as np

from ..outputs import staged
from ..params.groups import TSMParams
from ..scenario import Scenario, paper_scenario, scenario_from_dict, scenario_to_dict
from .executors import make_executor

__all__ = ["limit_cycle_map", "set_parameter", "get_parameter", "MAP_GROUPS"]

MAP_GROUPS = ("controller", "friction", "motor", "tendon", "link")


def _locate(p: TSMParams, name: str) -> tuple[str, str]:
    """(group, field) of a parameter named ``field`` or ``group.field``."""
    group_name, _, field = name.rpartition(".")
    for g in ((group_name,) if group_name else MAP_GROUPS):
        group = getattr(p, g, None)
        if g in MAP_GROUPS and group is not None and field in {f.name for f in dataclasses.fields(group)}:
            return g, field
    allowed = sorted(f"{g}.{f.name}" for g in MAP_GROUPS for f in dataclasses.fields(getattr(p, g)))
    raise ValueError(f"map parameter must be one of {', '.join(allowed)}, got {name!r}")


def get_parameter(p: TSMParams, name: str) -> float:
    """The value of a parameter named as for :func:`set_parameter`."""
    g, field = _locate(p, name)
    return float(getattr(getattr(p, g), field))


def set_parameter(p: TSMParams, name: str, value: float) -> TSMParams:
    """``p`` with the field ``name`` (of any parameter group, e.g. ``q_time_constant_s``
    or ``friction.coulomb_coefficient``) set to ``value``."""
    g, field = _locate(p, name)
    return p.replace(**{g: dataclasses.replace(getattr(p, g), **{field: value})})


def _point(spec: dict, i: int, j: int, x: float, y: float) -> dict:
    from ..sim.limit_cycle import full_orbit, reduced_orbit

    s = scenario_from_dict(spec["scenario"])
    plant = set_parameter(set_parameter(s.params, spec["p1"], x), spec["p2"], y)
    s = dataclasses.replace(s, params=plant)
    ctrls = {k: c for k, c in s.controllers().items() if k != "open_loop"}
    ctrl = ctrls.get("pi_dob", next(iter(ctrls.values())))
    row = {"i": i, "j": j, spec["p1"]: x, spec["p2"]: y}
    for fn in (full_orbit, reduced_orbit):
        try:
            p = fn(plant, ctrl, spec["operating_point_N"])
            row[f"{p.method}_amplitude_N"], row[f"{p.method}_frequency_Hz"] = p.amplitude_N, p.frequency_Hz
        except Exception as exc:  # noqa: BLE001 - a diverging grid point is recorded, the map goes on
            name = fn.__name__
            row[f"{name}_amplitude_N"], row[f"{name}_frequency_Hz"] = np.nan, np.nan
            row[f"{name}_message"] = str(exc)
    return row


def limit_cycle_map(scenario: Scenario | None, p1: str, p2: str, values1, values2, *, out_dir="tsmdob-map",
                    workers: int | None = None, scheduler=None, echo=print, overwrite: bool = False):
    """Simulate the grid ``values1`` x ``values2`` of parameters ``p1``, ``p2``; write
    ``limit_cycle_map.csv`` and ``limit_cycle_map.png`` to ``out_dir``; return the table
    (a pandas DataFrame). ``out_dir`` (a folder or an open
    :class:`tsmdob.outputs.OutputFolder`) is checked before the work and written at its end;
    a folder holding another run's outputs is refused unless ``overwrite``."""
    import os

    import pandas as pd

    s = scenario or paper_scenario()
    if p1 == p2:
        raise ValueError(f"the map's two parameters (--map P1 P2) must differ, got {p1!r} twice")
    for name, vals in ((p1, values1), (p2, values2)):
        vals = np.asarray(vals, float)
        if vals.ndim != 1 or vals.size < 2:
            raise ValueError(f"map values of {name} must hold at least 2 points (--grid >= 2), got "
                             f"{vals.tolist()}")
        if not (np.all(np.isfinite(vals)) and np.all(np.diff(vals) > 0)):
            raise ValueError(f"map values of {name} must be finite and increasing (--span LOW HIGH with "
                             f"LOW < HIGH), got {vals.tolist()}")
        set_parameter(s.params, name, float(vals[0]))  # validates the name before any work
    op = s.operating_point_N if s.operating_point_N is not None else float(s.reference(s.duration_s))
    spec = {"scenario": scenario_to_dict(s), "p1": p1, "p2": p2, "operating_point_N": op}
    echo("engine: the full plant at a fixed 5 us (limit-cycle amplitude within about 1 % of a converged run on the "
         "reproduce scenario, README 'Speed') beside the reduced plant's orbit at each grid point")
    with staged(out_dir, option="out_dir", overwrite=overwrite, command="analyze --map") as out:
        ex, own = make_executor(workers if workers is not None else (os.cpu_count() or 1), scheduler)
        try:
            futs = [ex.submit(_point, spec, i, j, float(x), float(y))
                    for i, x in enumerate(values1) for j, y in enumerate(values2)]
            rows = [f.result() for f in as_completed(futs)]
        finally:
            ex.shutdown(wait=True)
            if own is not None:
                own.close()
        df = pd.DataFrame(rows).sort_values(["i", "j"], ignore_index=True)
        out_dir = out.path
        df.drop(columns=["i", "j"]).to_csv(out_dir / "limit_cycle_map.csv", index=False)
        from ..plots.limit_cycle_map import limit_cycle_map_figure

        fig = limit_cycle_map_figure(df, p1, p2, np.asarray(values1, float), np.asarray(values2, float), op)
        fig.savefig(out_dir / "limit_cycle_map.png", dpi=110)
        import matplotlib.pyplot as plt

        plt.close(fig)
    echo(f"wrote {', '.join(p.name for p in out.files)} to {out.target}")
    return df
