"""``tsmdob design`` on a ``[joints]`` file (issue 27): the fastest bandwidth of a joint loop
that its sampled stability check passes, with a step of margin, verified on fresh plants
before it is written.

A joint loop has one speed to choose (:mod:`tsmdob.control.joint_control`: the motor and
joint loops' ``bandwidth_rad_s`` w_c, the triple pole of each axis; the torque loop's
``torque_bandwidth_rad_s`` w_t around its motor loop). Faster tracks better until the loop
loses stability somewhere in the set; so the design is a scan, not a search:

1. **Scan**: the candidates are a geometric grid (``grid_ratio`` apart, 5 %, from ``low`` to
   ``high``); each gets :func:`tsmdob.robust.joints.certify_joint_loop`, the sampled check on
   the box's vertices and ``check_samples`` draws in both linearisations (a few seconds).
2. **Choice**: the fastest candidate that passes and whose next faster grid point passes too
   (one grid step of margin below the fastest that passes; without the margin the chosen
   loop would sit at the edge of the set).
3. **The gate**: the chosen loop runs the file's reference on the design chain and
   ``verify_samples`` draws of the chain's box (seed + 1, apart from the check's draws;
   :func:`tsmdob.sweep.joints.joint_compare`, pulley radii held). Any diverged run fails it, as
   does a worst hold limit cycle above ``limit_cycle_deg`` when the reference is a hold, or an rms
   error that moves by more than ``converged_rel`` when the nominal run is repeated with
   ``rtol`` and ``atol`` halved. If the choice fails, the next slower passing candidate is
   tried (up to ``candidates``); none passing writes nothing.

What is written (``tuned.toml``: the file with ``controller`` the loop and its option set;
``report.md``, ``report.json``) is only a design that passed. The check is not a certificate
(:mod:`tsmdob.robust.joints`), and the report says so.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..control.joint_control import JOINT_CONTROLLERS, JOINT_TORQUE_CONTROLLERS, joint_controller
from ..params import validate as v
from ..params.toml_io import dumps_toml, read_toml
from ..robust.joints import certify_joint_loop
from ..scenario.joints import JointControlScenario, joint_control_scenario_from_dict
from ..sim.joint_control import JointHold, joint_tracking_metrics
from ..sweep.joints import joint_compare, joint_compare_summary

__all__ = ["JointDesign", "design_joint_loop", "format_joint_design", "write_joint_design", "JOINT_STRUCTURES"]

#: the structures ``tsmdob design`` tunes on a ``[joints]`` file, and the option each one scans
JOINT_STRUCTURES = {**{n: "bandwidth_rad_s" for n in JOINT_CONTROLLERS},
                    **{n: "torque_bandwidth_rad_s" for n in JOINT_TORQUE_CONTROLLERS}}
#: the scan's default range per option, rad/s
_RANGE = {"bandwidth_rad_s": (50.0, 400.0), "torque_bandwidth_rad_s": (5.0, 200.0)}


@dataclass
class JointDesign:
    """The outcome of :func:`design_joint_loop`: the scan (option value -> the check's
    verdict), the chosen value (None when nothing passed the gate), the gate's runs and
    summary, the candidates the gate refused and why, timing."""

    controller: str
    option: str
    scan: list = field(default_factory=list)  # (value, stable on every checked plant, largest |z|)
    value: float | None = None
    check: dict | None = None
    gate: dict = field(default_factory=dict)
    refused: list = field(default_factory=list)  # (value, reason)
    wall_s: float = 0.0
    scenario: JointControlScenario | None = None

    @property
    def verified(self) -> bool:
        """Whether a design passed the gate."""
        return self.value is not None


def _grid(low: float, high: float, ratio: float) -> list[float]:
    n = int(math.floor(math.log(high / low) / math.log(ratio) + 1e-9))
    return [float(low * ratio ** k) for k in range(n + 1)]


def design_joint_loop(s: JointControlScenario, controller: str, *, low: float | None = None,
                      high: float | None = None, grid_ratio: float = 1.05, check_samples: int = 500,
                      verify_samples: int = 200, seed: int = 0, workers: int = 1, candidates: int = 3,
                      limit_cycle_deg: float = 0.1, converged_rel: float = 0.01, echo=print) -> JointDesign:
    """Scan, choose and verify ``controller``'s speed on the scenario ``s`` (module docstring)."""
    t0 = time.perf_counter()
    if not isinstance(s, JointControlScenario):
        raise ValueError(f"s must be a JointControlScenario, got {type(s).__name__}")
    if controller not in JOINT_STRUCTURES:
        raise ValueError(f"structure must be one of {', '.join(JOINT_STRUCTURES)} for a [joints] file, "
                         f"got {controller!r}")
    if (controller in JOINT_TORQUE_CONTROLLERS) != s.torque:
        raise ValueError(f"structure {controller!r} needs a {'torque' if not s.torque else 'joint-angle'} "
                         f"reference; the file's loops are {', '.join(s.controllers)}")
    option = JOINT_STRUCTURES[controller]
    lo, hi = _RANGE[option]
    low = v.positive("low", lo if low is None else low)
    high = v.positive("high", hi if high is None else high)
    if high <= low:
        raise ValueError(f"high must be above low = {low!r}, got {high!r}")
    ratio = v.positive("grid_ratio", grid_ratio)
    if ratio <= 1.0:
        raise ValueError(f"grid_ratio must be > 1, got {ratio!r}")
    base = dict(s.options.get(controller, {}))
    out = JointDesign(controller, option)
    grid = _grid(low, high, ratio)
    for w in grid:
        try:
            ctrl = joint_controller(controller, s.params, s.sample_time_s, **{**base, option: w})
        except ValueError as exc:  # below the loop's own floor (alpha / 3)
            out.scan.append((w, False, math.nan))
            out.refused.append((w, str(exc)))
            continue
        c = certify_joint_loop(ctrl, s.params, samples=check_samples, seed=seed)
        ok = bool(c.conditions["stable_on_checked_plants"])
        out.scan.append((w, ok, c.largest_abs_z))
    echo(f"design {controller}: scanned {option} over {len(grid)} values ({low:g}-{high:g}, x{ratio:g}); "
         f"{sum(ok for _, ok, _ in out.scan)} stable on every checked plant")
    passing = [i for i, (_, ok, _) in enumerate(out.scan) if ok]
    # the fastest with its next faster grid point passing too, then the slower ones in turn
    order = [i for i in reversed(passing) if i + 1 < len(out.scan) and out.scan[i + 1][1]]
    hold = isinstance(s.reference, JointHold)
    for i in order[:v.whole("candidates", candidates, 1)]:
        w = out.scan[i][0]
        opts = {**base, option: w}
        trial = replace(s, controllers=(controller,), options={controller: opts})
        df = joint_compare(trial, verify_samples, seed=seed + 1, workers=workers)
        table = joint_compare_summary(df)
        failures = []
        n_div = int(df.loc[df["status"] == "diverged", "sample_id"].nunique())
        if n_div:
            failures.append(f"{n_div} of {df['sample_id'].nunique()} plants diverged")
        if hold and not s.torque and float(table["limit_cycle_worst"].max()) > limit_cycle_deg:
            failures.append(f"hold limit cycle {table['limit_cycle_worst'].max():.4g} deg > {limit_cycle_deg:g}")
        conv = _convergence(trial, controller)
        if conv > converged_rel:
            failures.append(f"rms error moved by {conv:.2%} with rtol and atol halved (> {converged_rel:.0%})")
        if failures:
            out.refused.append((w, "; ".join(failures)))
            echo(f"design {controller}: {option} = {w:.4g} refused by the gate: {'; '.join(failures)}")
            continue
        ctrl = joint_controller(controller, s.params, s.sample_time_s, **opts)
        out.value = w
        out.check = certify_joint_loop(ctrl, s.params, samples=check_samples, seed=seed).to_dict()
        out.gate = {"plants": int(df["sample_id"].nunique()), "convergence_rel": conv,
                    "summary": {f"{c}/{j}": {k: float(x) for k, x in r.items()} for (c, j), r in table.iterrows()},
                    "unit": df.attrs.get("unit", "deg"), "runs": df}
        out.scenario = replace(s, controllers=(controller,), options={controller: opts})
        break
    out.wall_s = time.perf_counter() - t0
    return out


def _convergence(s: JointControlScenario, controller: str) -> float:
    """The largest relative change of the nominal run's rms errors with rtol and atol halved."""
    rms = []
    for k in (1.0, 0.5):
        m = joint_tracking_metrics(replace(s, rtol=s.rtol * k, atol=s.atol * k).run(controller), settle_s=s.settle_s)
        rms.append(next(val for key, val in m.items() if key.startswith("rms_error")))
    return float(np.max(np.abs(rms[1] - rms[0]) / np.maximum(np.abs(rms[0]), 1e-300)))


def format_joint_design(d: JointDesign, command: str = "") -> str:
    """The design's report as markdown."""
    lines = [f"# tsmdob design: {d.controller} on a joint chain", ""]
    if command:
        lines += [f"command: `{command}`; wall time {d.wall_s:.0f} s", ""]
    if d.verified:
        lines.append(f"tuned: {d.option} = {d.value:.4g} rad/s; {d.check['message']}")
    else:
        lines.append("no candidate passed the gate; no tuned.toml was written")
    lines += ["", f"| {d.option} | stable on every checked plant | largest abs(z) |", "|---|---|---|"]
    lines += [f"| {w:.4g} | {'yes' if ok else 'no'} | {r:.6f} |" for w, ok, r in d.scan]
    for w, why in d.refused:
        lines.append(f"\nrefused {d.option} = {w:.4g}: {why}")
    if d.verified:
        g = d.gate
        lines += ["", f"The gate: {g['plants']} plants (the design chain and draws apart from the check's), "
                  f"errors in {g['unit']}; the nominal rms error moved by {g['convergence_rel']:.2g} (relative) "
                  "with rtol and atol halved", "",
                  "| loop / joint | rms median | rms worst | worst error | worst limit cycle | diverged |",
                  "|---|---|---|---|---|---|"]
        for key, r in g["summary"].items():
            lines.append(f"| {key} | {r['rms_median']:.4g} | {r['rms_worst']:.4g} | {r['max_worst']:.4g} | "
                         f"{r['limit_cycle_worst']:.4g} | {int(r['diverged'])} |")
    return "\n".join(lines)


def write_joint_design(d: JointDesign, config, out_path: Path, command: str = "") -> list[Path]:
    """``report.md``, ``report.json`` and (verified only) ``tuned.toml`` into ``out_path``."""
    out_path = Path(out_path)
    written = []
    (out_path / "report.md").write_text(format_joint_design(d, command) + "\n")
    written.append(out_path / "report.md")
    rep = {"controller": d.controller, "option": d.option, "value": d.value, "verified": d.verified,
           "scan": [{"value": w, "stable": ok, "largest_abs_z": r} for w, ok, r in d.scan],
           "refused": [{"value": w, "reason": why} for w, why in d.refused], "check": d.check,
           "gate": {k: x for k, x in d.gate.items() if k != "runs"}, "wall_s": d.wall_s, "command": command}
    (out_path / "report.json").write_text(json.dumps(rep, indent=2, default=float) + "\n")
    written.append(out_path / "report.json")
    if d.verified:
        data = read_toml(config)
        jc = data["joint_control"]
        jc["controller"] = [d.controller]
        opts = dict(jc.get("options", {}).get(d.controller, {}))
        opts[d.option] = float(d.value)
        jc["options"] = {d.controller: opts}
        text = dumps_toml(data, header=f"tsmdob design: {d.controller}, {d.option} = {d.value:.6g} (verified: "
                                       f"{d.gate['plants']} plants)\n{d.check['status']}")
        joint_control_scenario_from_dict(tomllib.loads(text), source="tuned.toml")  # it reads back
        (out_path / "tuned.toml").write_text(text)
        written.append(out_path / "tuned.toml")
    return written

