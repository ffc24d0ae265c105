"""Scenarios: a plant, a controller, a reference and run settings, from TOML, and
the runs behind ``tsmdob reproduce`` and ``tsmdob simulate``.

A scenario file has the parameter sections of :mod:`tsmdob.params.toml_io` (or
``simulation.plant = "<preset>"`` instead of them), a ``[simulation]`` table and a
``[reference]`` table::

    [simulation]
    controller = "compare"     # open_loop | pi | pi_dob | compare (PI and PI+DOB)
    coupling = "stall"         # stall | dynamic
    duration_s = 1.0
    step_s = 1e-6              # engine step
    output_dt_s = 5e-5         # recorded sample spacing
    nominal = "lee2025-nominal"  # P_n for the DOB: a preset name, or "self"
    q_order = 1                # Q-filter (13): binomial, (tau s + 1)^q_order ...
    q_relative_degree = 1

    [reference]
    kind = "step"
    amplitude = 5.0

PI gains and tau come from the plant's ``[controller]`` table.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .control import QFilter
from .params import validate as v
from .params.groups import TSMParams
from .params.presets import load_preset
from .params.toml_io import PARAM_SECTIONS, ConfigError, params_from_dict, params_to_dict, read_toml
from .sim.controllers import PI, PIDOB, OpenLoop
from .sim.engine import DEFAULT_OUTPUT_DT_S, DEFAULT_STEP_S
from .sim.metrics import nominal_response, run_metrics
from .sim.references import Reference, paper_demo_reference, reference_from_dict
from .sim.sampled import SampledSettings, simulate_sampled
from .sim.simulate import simulate

CONTROLLERS = ("open_loop", "pi", "pi_dob", "compare")
SIM_KEYS = {"uncertainty_margin", "controller", "coupling", "duration_s", "step_s", "output_dt_s", "nominal", "plant",
            "q_order", "q_relative_degree"}


@dataclass(frozen=True)
class Scenario:
    params: TSMParams
    reference: Reference
    controller: str = "compare"
    coupling: str = "stall"
    duration_s: float = 1.0
    step_s: float = DEFAULT_STEP_S
    output_dt_s: float = DEFAULT_OUTPUT_DT_S
    nominal: TSMParams | None = None  # None: the plant's own first-order model
    q_order: int = 1
    q_relative_degree: int = 1
    uncertainty_margin: float = 0.1  # for tsmdob analyze: relative widening of the box
    sampling: SampledSettings | None = None  # None: continuous-time controller
    name: str = field(default="scenario", compare=False)

    def __post_init__(self):
        v.choice("simulation.controller", self.controller, CONTROLLERS)
        v.choice("simulation.coupling", self.coupling, ("stall", "dynamic"))
        object.__setattr__(self, "duration_s", v.positive("simulation.duration_s", self.duration_s))
        object.__setattr__(self, "step_s", v.positive("simulation.step_s", self.step_s))
        object.__setattr__(self, "output_dt_s", v.positive("simulation.output_dt_s",
                                                           self.output_dt_s))
        if self.step_s > self.duration_s:
            raise ValueError(f"simulation.step_s must be <= duration_s ({self.duration_s}), "
                             f"got {self.step_s}")
        self.qfilter()  # validates order and relative degree
        if self.sampling is not None and self.controller == "open_loop":
            raise ValueError("simulation.controller = 'open_loop' cannot be combined with [sampling]")

    @property
    def design(self) -> TSMParams:
        """The parameters the controller is designed on: P_n, and gains and tau of the plant."""
        nom = self.nominal or self.params
        return nom.replace(controller=self.params.controller)

    def replace_controller(self, controller: str) -> Scenario:
        return dataclasses.replace(self, controller=controller)

    def qfilter(self) -> QFilter:
        return QFilter.binomial(self.q_order, self.q_relative_degree,
                                self.params.controller.q_time_constant_s)

    def controllers(self) -> dict:
        pi = PI.from_params(self.params)
        dob = PIDOB(pi, self.design, self.qfilter())
        return {"open_loop": {"open_loop": OpenLoop()}, "pi": {"pi": pi},
                "pi_dob": {"pi_dob": dob}, "compare": {"pi": pi, "pi_dob": dob}}[self.controller]


def paper_scenario() -> Scenario:
    """Figure 4 as tsmdob reproduces it: real plant (Tables 2-3), stall coupling, PI of
    Table 4 and PI+DOB with Q of (20), tau = 1 ms, designed on the nominal preset, on
    :func:`~tsmdob.sim.references.paper_demo_reference` for 1 s."""
    return Scenario(params=load_preset("lee2025-real"), reference=paper_demo_reference(),
                    controller="compare", nominal=load_preset("lee2025-nominal"), name="reproduce")


def scenario_from_dict(data: dict, source: str = "scenario") -> Scenario:
    try:
        data = copy.deepcopy(data)  # the tables below are consumed; never the caller's
        sim = data.pop("simulation", {})
        ref = data.pop("reference", None)
        if not isinstance(sim, dict):
            raise ConfigError(f"[simulation] must be a table, got {sim!r}")
        unknown = sorted(set(sim) - SIM_KEYS)
        if unknown:
            raise ConfigError(f"unknown key simulation.{unknown[0]} (allowed: {', '.join(sorted(SIM_KEYS))})")
        if "plant" in sim:
            if set(data) & set(PARAM_SECTIONS):
                raise ConfigError("give either simulation.plant or the parameter sections, not both")
            params = load_preset(sim.pop("plant"))
        else:
            params = params_from_dict(data, source=source)
        nominal = sim.pop("nominal", "self")
        nominal = None if nominal == "self" else load_preset(nominal)
        reference = paper_demo_reference() if ref is None else reference_from_dict(ref)
        sampling = data.pop("sampling", None)
        if sampling is not None:
            sampling = _sampling_from_table(sampling)
        return Scenario(params=params, reference=reference, nominal=nominal, name=Path(source).stem,
                        sampling=sampling, **sim)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(f"{source}:") else f"{source}: {msg}") from None


def _sampling_from_table(t) -> SampledSettings:
    if not isinstance(t, dict):
        raise ConfigError(f"[sampling] must be a table, got {t!r}")
    allowed = [f.name for f in dataclasses.fields(SampledSettings)]
    unknown = sorted(set(t) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown key sampling.{unknown[0]} (allowed: {', '.join(allowed)})")
    return SampledSettings(**t)


def load_scenario(path) -> Scenario:
    return scenario_from_dict(read_toml(path), source=str(path))


def scenario_to_dict(s: Scenario) -> dict:
    out = {"simulation": {
        "controller": s.controller, "coupling": s.coupling, "duration_s": s.duration_s,
        "step_s": s.step_s, "output_dt_s": s.output_dt_s,
        "nominal": "self" if s.nominal is None else s.nominal.name,
        "q_order": s.q_order, "q_relative_degree": s.q_relative_degree}}
    out.update(params_to_dict(s.params))
    out["reference"] = s.reference.to_dict()
    if s.sampling is not None:
        out["sampling"] = {f.name: getattr(s.sampling, f.name) for f in dataclasses.fields(SampledSettings)}
    return out


def run_scenario(s: Scenario, out_dir, *, echo=print) -> dict:
    """Run every controller of the scenario, write CSVs, metrics.json and the figure;
    return the metrics. Outputs are written only after all runs succeed."""
    out_dir = Path(out_dir)
    results, metrics = {}, {}
    for key, ctrl in s.controllers().items():
        res = _run(s, ctrl, s.sampling)
        y_n = None if key == "open_loop" else nominal_response(
            s.design, PI.from_params(s.design), res.time, res.reference)
        results[key] = res
        metrics[key] = run_metrics(res, y_n)
        if s.sampling is not None:
            metrics[key]["rms_voltage_noise_V"] = res.meta["rms_voltage_noise_V"]
            metrics[key]["saturated_fraction"] = res.meta["saturated_fraction"]
        metrics[key]["negative_tension"] = res.negative_tension
        metrics[key]["min_tension_N"] = res.meta["min_tension_N"]
    from .plots import figure4, plot_run_column

    out_dir.mkdir(parents=True, exist_ok=True)
    for key, res in results.items():
        res.save(out_dir / f"{key}.csv")
    if set(results) == {"pi", "pi_dob"}:
        fig = figure4(results["pi"], results["pi_dob"])
        fig_name = "figure4.png"
    else:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(7, 12))
        (key, res), = results.items()
        plot_run_column(res, fig.subplots(4, 1, sharex=True), title=key)
        fig.tight_layout()
        fig_name = "figure.png"
    fig.savefig(out_dir / fig_name, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    tmp = out_dir / "metrics.json.tmp"
    tmp.write_text(json.dumps(metrics, indent=2) + "\n")
    os.replace(tmp, out_dir / "metrics.json")
    echo(format_metrics(metrics))
    echo(f"wrote {', '.join(sorted(p.name for p in out_dir.iterdir()))} to {out_dir}")
    return metrics


def _run(s: Scenario, ctrl, sampling):
    if sampling is None:
        return simulate(s.params, ctrl, s.reference, s.duration_s, coupling=s.coupling, step_s=s.step_s,
                        output_dt_s=s.output_dt_s)
    return simulate_sampled(s.params, ctrl, s.reference, s.duration_s, settings=sampling, coupling=s.coupling,
                            step_s=min(s.step_s, sampling.sample_time_s), output_dt_s=s.output_dt_s)


def export_controller_c(path, out_dir, *, real="double", echo=print):
    """``tsmdob export-c``: the scenario's PI+DOB (or PI) as C99; sampling settings absent
    from the file take the defaults of :class:`SampledSettings` (10 kHz, ZOH, no limit)."""
    from .codegen import export_c
    from .sim.sampled import DiscreteController

    s = load_scenario(path)
    ctrls = s.controllers()
    if "open_loop" in ctrls:
        raise ValueError("export-c needs simulation.controller = 'pi', 'pi_dob' or 'compare'")
    ctrl = ctrls.get("pi_dob", ctrls.get("pi"))
    sampling = s.sampling or SampledSettings()
    dc = DiscreteController.build(ctrl, sampling)
    paths = export_c(dc, out_dir, real=real, nominal=s.design)
    echo(f"wrote {', '.join(p.name for p in paths)} to {out_dir} ({dc.kind}, T_s = {sampling.sample_time_s} s, "
         f"{sampling.method}, {real})")
    return paths


def format_metrics(metrics: dict) -> str:
    keys = ["rms_error_N", "max_error_N", "rms_deviation_from_nominal_N", "rms_voltage_V",
            "peak_current_A", "wall_time_s", "rms_voltage_noise_V", "saturated_fraction"]
    keys = [k for k in keys if any(k in m for m in metrics.values())]
    head = f"{'metric':<32s}" + "".join(f"{k:>14s}" for k in metrics)
    lines = [head, "-" * len(head)]
    for k in keys:
        row = f"{k:<32s}"
        for m in metrics.values():
            val = m.get(k)
            row += f"{'-':>14s}" if val is None else f"{val:>14.4g}"
        lines.append(row)
    for name, m in metrics.items():
        if m.get("negative_tension"):
            lines.append(f"note: {name}: a tension went below zero (min {m['min_tension_N']:.3g} N); "
                         "the paper's springs push")
    return "\n".join(lines)


def reproduce(out_dir="tsmdob-reproduce", echo=print) -> dict:
    t0 = time.perf_counter()
    m = run_scenario(paper_scenario(), out_dir, echo=echo)
    echo(f"total {time.perf_counter() - t0:.1f} s (JIT compile included)")
    return m


def simulate_config(path, out_dir, echo=print) -> dict:
    s = load_scenario(path)  # fails before any simulation on a bad file
    return run_scenario(s, out_dir, echo=echo)
