"""Running a scenario: every controller on the plant, metrics, and the output folder."""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..control.controllers import PI
from ..kernels import engine_cache_is_warm
from ..outputs import staged
from ..params.toml_io import read_toml
from ..sim.metrics import nominal_response, run_metrics
from ..sim.result import SimulationError
from ..sim.sampled import simulate_sampled
from ..sim.simulate import simulate
from .config import scenario_from_dict
from .joints import is_joint_file, joint_control_scenario_from_dict, run_joint_control_scenario
from .model import Scenario, paper_scenario
from .report import format_metrics

__all__ = ["run_controllers", "controller_metrics", "write_outputs", "run_scenario", "reproduce", "simulate_config"]


def _run_one(s: Scenario, ctrl):
    if s.sampling is None:
        return simulate(s.params, ctrl, s.reference, s.duration_s, coupling=s.coupling, step_s=s.step_s,
                        output_dt_s=s.output_dt_s, disturbance=s.disturbance, **s.step_options())
    return simulate_sampled(s.params, ctrl, s.reference, s.duration_s, settings=s.sampling, coupling=s.coupling,
                            step_s=min(s.step_s, s.sampling.sample_time_s), output_dt_s=s.output_dt_s,
                            disturbance=s.disturbance)


def run_controllers(s: Scenario) -> tuple[dict, dict]:
    """Simulate the scenario under each of its controllers: (results, metrics), by name.
    Metrics include the deviation from the nominal closed loop P_n C/(1 + P_n C) for
    every closed-loop controller; a controller whose run diverged has no result and the
    metrics ``{"status": "diverged", "message": ...}``."""
    results, metrics = {}, {}
    for key, ctrl in s.controllers().items():
        try:
            res = _run_one(s, ctrl)
        except SimulationError as exc:
            metrics[key] = {"status": "diverged", "message": str(exc), "time_s": exc.time_s}
            continue
        results[key], metrics[key] = res, controller_metrics(s, key, res)
    return results, metrics


def controller_metrics(s: Scenario, key: str, res) -> dict:
    """The metrics of one controller's run of the scenario (as :func:`run_controllers` gives them)."""
    y_n = None if key == "open_loop" else nominal_response(s.design, PI.from_params(s.design), res.time, res.reference)
    m = run_metrics(res, y_n, s.tail_fraction)
    if s.sampling is not None or "saturated_fraction" in res.meta:
        m["rms_voltage_noise_V"] = res.meta["rms_voltage_noise_V"]
        m["saturated_fraction"] = res.meta["saturated_fraction"]
    m["negative_tension"] = res.negative_tension
    m["min_tension_N"] = res.meta["min_tension_N"]
    m["status"] = "ok"
    m["nominal"] = s.design.name if s.nominal is not None else f"{s.params.name} (self)"
    return m


def write_outputs(out_dir, results: dict, metrics: dict) -> list[Path]:
    """One CSV per controller, the figure (Figure 4's layout for two controllers, one
    column each otherwise) and ``metrics.json``, into the folder ``out_dir`` (which
    :func:`run_scenario` stages: see :mod:`tsmdob.outputs`)."""
    import matplotlib.pyplot as plt

    from ..plots import results_figure

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [res.save(out_dir / f"{key}.csv") for key, res in results.items()]
    fig = results_figure(results)
    name = "figure4.png" if tuple(results) == ("pi", "pi_dob") else "figure.png"
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    paths.append(out_dir / name)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    paths.append(out_dir / "metrics.json")
    return paths


def run_scenario(s: Scenario, out_dir, *, overwrite: bool = False, echo=print) -> dict:
    """Run every controller of the scenario, write CSVs, metrics.json and the figure;
    return the metrics. If a controller's run diverges, the others' outputs are still
    written and a ``SimulationError`` then names the one that diverged and when.

    ``out_dir`` is checked before any work and written only at the end
    (:class:`tsmdob.outputs.OutputFolder`): a folder holding another run's outputs is
    refused unless ``overwrite``, and a failure or Ctrl-C leaves nothing behind."""
    with staged(out_dir, overwrite=overwrite, command="simulate") as out:
        if engine_cache_is_warm() is False:
            echo("compiling the engine once (about a minute on two cores; later runs load it from numba's "
                 "cache in about a second)")
        results, metrics = run_controllers(s)
        if results:
            write_outputs(out.path, results, metrics)
        else:
            out.incomplete = True  # nothing to write: the target is left as it was
    out_dir = out.target
    echo(format_metrics({k: m for k, m in metrics.items() if m["status"] == "ok"}))
    nominal = s.design.name if s.nominal is not None else f"the plant itself ({s.params.name}; simulation.nominal = " \
        '"self")'
    echo(f"P_n and the gains designed on: {nominal}")
    for name, res in results.items():
        if res.meta.get("adaptive"):
            echo(f"{name}: adaptive steps {res.meta['step_s'] * 1e6:g} us to {s.max_step_s * 1e6:g} us, local error <= "
                 f"{s.error_tol_N:g} N: {res.meta['steps']} steps ({res.meta['steps_rejected']} rejected)")
    if results:
        echo(f"wrote {', '.join(sorted(p.name for p in out.files))} to {out_dir}")
    failed = {k: m for k, m in metrics.items() if m["status"] != "ok"}
    if failed:
        for key, m in failed.items():
            echo(f"{key}: {m['message']}")
        kept = f"; the results of {', '.join(results)} are written to {out_dir}" if results else ""
        (key, m), = list(failed.items())[:1]
        raise SimulationError(f"{key} diverged", m["time_s"], {}, kept)
    return metrics


def reproduce(out_dir="tsmdob-reproduce", *, overwrite: bool = False, echo=print) -> dict:
    """Run :func:`paper_scenario` (Figure 4) into ``out_dir`` and return its metrics (see :func:`run_scenario`)."""
    t0 = time.perf_counter()
    m = run_scenario(paper_scenario(), out_dir, overwrite=overwrite, echo=echo)
    echo(f"total {time.perf_counter() - t0:.1f} s (JIT compile included)")
    return m


def simulate_config(path, out_dir, *, overwrite: bool = False, echo=print) -> dict:
    """Load the scenario file ``path`` (:func:`load_scenario`), run it into ``out_dir`` and return its metrics.
    A file with a ``[joints]`` table is a joint-control scenario (:mod:`tsmdob.scenario.joints`)."""
    data = read_toml(path)
    if is_joint_file(data):
        js = joint_control_scenario_from_dict(data, source=str(path))  # fails before any simulation
        return run_joint_control_scenario(js, out_dir, overwrite=overwrite, echo=echo)
    s = scenario_from_dict(data, source=str(path))  # fails before any simulation on a bad file
    return run_scenario(s, out_dir, overwrite=overwrite, echo=echo)
