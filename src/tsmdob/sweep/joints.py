"""The joint loops of a ``[joints]`` file compared on the same plants of the chain's
uncertainty set (issue 27): what ``tsmdob compare`` and ``tsmdob sweep`` do with such a file.

The plants are the design chain (``sample_id`` 0) and ``samples`` seeded uniform draws of
:func:`tsmdob.robust.joints.joint_uncertainty`'s factors (the check's box: the default
physical box's motor, wrap and pulley intervals, +-``margin`` on the motor's inertia and
damping, the tendons' E A, the joints' J and B and, for a chain against springs, the
environments' stiffness), each made a chain by
:func:`~tsmdob.robust.joints.chain_at_factors`. With ``geometry = False`` (the default) the
pulley radii stay the chain's own: the routing is a calibrated geometry, and the motor-side
loops are only as good as that calibration (README: 10 % off pulleys make them 50x worse).
Every loop is designed on the file's chain (its options, its ``sample_time_s``) and runs the
file's reference on every plant in the sampled loop
(:func:`tsmdob.sim.joint_control.simulate_joint_control`); its metrics are
:func:`~tsmdob.sim.joint_control.joint_tracking_metrics` over t >= ``settle_s`` (angles in
degrees; a torque loop's in N m). A diverged run is a row with ``status = "diverged"`` and
its time, never NaN metrics passed off as a result.

Runs go to ``workers`` processes (``concurrent.futures``; 1: in this process). The table
(:func:`joint_compare_summary`) gives per loop and joint the median and worst rms error,
the worst error, the worst limit cycle and the diverged runs.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..params import validate as v
from ..robust.joints import chain_at_factors, joint_uncertainty
from ..scenario.joints import JointControlScenario
from ..sim.joint_control import joint_tracking_metrics
from ..sim.result import SimulationError

__all__ = ["joint_compare", "joint_compare_summary", "format_joint_compare", "GEOMETRY_FACTORS"]

#: the factors of the chain's box that are its routing's geometry (left out unless ``geometry``)
GEOMETRY_FACTORS = ("motor_pulley_radius_m", "joint_pulley_radius_m")


def _plants(s: JointControlScenario, samples: int, seed: int, margin: float, geometry: bool) -> list[dict]:
    env = any(j.environment is not None for j in s.params.chain.joints)
    unc = joint_uncertainty(margin, environment=env)
    if not geometry:
        unc = type(unc)({k: b for k, b in unc.factors.items() if k not in GEOMETRY_FACTORS})
    return [{}] + unc.draws(samples, seed)


def _run(args) -> list[dict]:
    s, sample_id, factors, controller = args
    plant = chain_at_factors(s.params, factors) if factors else s.params
    base = {"sample_id": sample_id, "controller": controller, **{f"factor_{k}": float(x) for k, x in factors.items()}}
    joints = list(s.params.chain.joint_names)
    try:
        res = s.run(controller, plant)
    except SimulationError as exc:
        return [{**base, "joint": j, "status": "diverged", "diverged_at_s": exc.time_s, "rms_error": np.nan,
                 "max_error": np.nan, "limit_cycle": np.nan} for j in joints]
    m = joint_tracking_metrics(res, settle_s=s.settle_s)
    unit = "Nm" if s.torque else "rad"
    conv = (lambda x: x) if s.torque else np.degrees
    return [{**base, "joint": j, "status": "ok", "diverged_at_s": np.nan,
             "rms_error": float(conv(m[f"rms_error_{unit}"][i])), "max_error": float(conv(m[f"max_error_{unit}"][i])),
             "limit_cycle": float(conv(m[f"limit_cycle_{unit}"][i]))} for i, j in enumerate(joints)]


def joint_compare(s: JointControlScenario, samples: int = 20, *, seed: int = 0, controllers=None,
                  margin: float = 0.1, geometry: bool = False, workers: int = 1):
    """Every loop of ``s`` (or ``controllers``, names among its loops) on the design chain and
    ``samples`` draws of its uncertainty set (module docstring): a ``pandas.DataFrame``, one
    row per plant, loop and joint (``sample_id``, ``controller``, ``joint``, ``status``,
    ``rms_error``, ``max_error``, ``limit_cycle`` in degrees, or N m for a torque loop,
    ``diverged_at_s`` and the plant's ``factor_*``), with ``attrs["unit"]``."""
    import pandas as pd

    if not isinstance(s, JointControlScenario):
        raise ValueError(f"s must be a JointControlScenario, got {type(s).__name__}")
    samples = v.whole("samples", samples, 0)
    workers = v.whole("workers", workers, 1)
    names = list(s.controllers if controllers is None else controllers)
    for c in names:
        if c not in s.controllers:
            raise ValueError(f"controllers must name the scenario's loops ({', '.join(s.controllers)}), got {c!r}")
    jobs = [(s, i, f, c) for i, f in enumerate(_plants(s, samples, seed, margin, geometry)) for c in names]
    if workers == 1:
        rows = [r for job in jobs for r in _run(job)]
    else:
        with ProcessPoolExecutor(max_workers=min(workers, os.cpu_count() or 1)) as ex:
            rows = [r for out in ex.map(_run, jobs) for r in out]
    df = pd.DataFrame(rows)
    df.attrs["unit"] = "N m" if s.torque else "deg"
    return df


def joint_compare_summary(df):
    """Per loop and joint: the plants, the median and worst rms error, the worst error, the
    worst limit cycle (of the runs that finished) and the diverged runs."""
    ok = df[df["status"] == "ok"]
    g = ok.groupby(["controller", "joint"], sort=False)
    out = g.agg(plants=("sample_id", "nunique"), rms_median=("rms_error", "median"), rms_worst=("rms_error", "max"),
                max_worst=("max_error", "max"), limit_cycle_worst=("limit_cycle", "max"))
    div = df[df["status"] == "diverged"].groupby(["controller", "joint"], sort=False)["sample_id"].nunique()
    out["diverged"] = div.reindex(out.index, fill_value=0).astype(int)
    missing = df[["controller", "joint"]].drop_duplicates().set_index(["controller", "joint"]).index.difference(
        out.index)
    for key in missing:  # every run of this loop and joint diverged
        out.loc[key, ["plants", "diverged"]] = (0, int(div.get(key, 0)))
    out.attrs["unit"] = df.attrs.get("unit", "deg")
    return out


def format_joint_compare(table, n_plants: int) -> str:
    """The summary as a markdown table."""
    u = table.attrs.get("unit", "deg")
    lines = [f"Joint loops on {n_plants} plants (the design chain and draws of its uncertainty set); errors in {u}",
             "", "| loop | joint | rms median | rms worst | worst error | worst limit cycle | diverged |",
             "|---|---|---|---|---|---|---|"]
    for (c, j), r in table.iterrows():
        lines.append(f"| {c} | {j} | {r['rms_median']:.4g} | {r['rms_worst']:.4g} | {r['max_worst']:.4g} | "
                     f"{r['limit_cycle_worst']:.4g} | {int(r['diverged'])} |")
    return "\n".join(lines)
