"""Running a sweep: each chunk's plants under the scenario's controllers, stored as it
finishes."""

from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import as_completed

import numpy as np

from ..outputs import staged
from ..params import validate as v
from ..scenario import Scenario, paper_scenario, scenario_from_dict, scenario_to_dict
from ..sim.paths import describe_engine, engine_kwargs, resolve_engine
from .executors import SerialExecutor, make_executor
from .sampling import draw_samples, sample_plant, uncertainty_set
from .store import chunk_path, has_chunks, load_sweep, read_spec, write_chunk, write_spec

__all__ = ["sweep", "run_chunk", "run_spec", "sweep_spec", "spec_engine", "scenario_and_options", "SWEEP_DEFAULTS",
           "METRICS", "sweep_controllers"]

#: the [sweep] table's keys and defaults; the engine keys' None means the path's own default
#: (:mod:`tsmdob.sim.paths`)
SWEEP_DEFAULTS = {"margin": 0.1, "method": "uniform", "engine": None, "step_s": None, "error_tol_N": None,
                  "max_step_s": None, "chunk_size": 4}
METRICS = ("rms_error_N", "max_error_N", "rms_deviation_from_nominal_N", "rms_voltage_V", "peak_current_A",
           "limit_cycle_amplitude_N", "limit_cycle_frequency_Hz")


def sweep_controllers(s: Scenario) -> tuple:
    """The controllers a sweep of ``s`` compares (its own; "compare" is PI and PI+DOB)."""
    if "open_loop" in s.controller_names:
        raise ValueError("sweeps compare closed-loop controllers; simulation.controller must not include "
                         "'open_loop'")
    return s.controller_names


def run_chunk(spec: dict, chunk: int, ids: list[int]) -> list[dict]:
    """Simulate the samples of one chunk under each controller; one row per sample."""
    from ..control.controllers import PI
    from ..sim.batch import simulate_batch
    from ..sim.metrics import nominal_response

    s = scenario_from_dict(spec["scenario"])
    drawn = draw_samples(spec, ids)
    plants = [sample_plant(s.params, vals) for _, vals, _ in drawn]
    rows = [{"sample_id": i, "chunk": chunk, "seed": seed, **{f"param_{k}": x for k, x in vals.items()}}
            for i, vals, seed in drawn]
    ctrls = s.controllers()
    # the nominal closed loop is the same for every sample: on the batch's recorded grid
    every = max(1, int(round(s.output_dt_s / spec["step_s"])))
    n_steps = int(round(s.duration_s / spec["step_s"]))
    t = np.arange(n_steps // every + 1) * every * spec["step_s"]
    y_n = nominal_response(s.design, PI.from_params(s.design), t, np.asarray(s.reference(t), float))
    for key in sweep_controllers(s):
        if s.sampling is not None:
            status, messages, metrics = sampled_sweep_runs(s, ctrls[key], plants, spec)
        else:
            b = simulate_batch(plants, ctrls[key], s.reference, s.duration_s, **spec_engine(spec, s.coupling),
                               output_dt_s=s.output_dt_s, y_nominal=y_n,
                               chunk_size=len(plants), disturbance=s.disturbance, tail_fraction=s.tail_fraction)
            status, messages, metrics = b.status, b.messages, b.metrics
        for j, row in enumerate(rows):
            row[f"{key}_status"] = "ok" if status[j] == 0 else "diverged"
            row[f"{key}_message"] = messages[j]
            for m in METRICS:
                row[f"{key}_{m}"] = float(metrics[m][j])
    return rows


def each_plant(plants: list, run, names) -> tuple:
    """(status, messages, {name: array over plants}) of ``run(plant) -> {name: value}`` on each
    of ``plants``, one after another: a run that raises SimulationError is status 1 with its
    message and NaN metrics (the shape :func:`~tsmdob.sim.batch.simulate_batch` gives)."""
    from ..sim.result import SimulationError

    status = np.zeros(len(plants), np.int64)
    messages = [""] * len(plants)
    metrics = {k: np.full(len(plants), np.nan) for k in names}
    for j, p in enumerate(plants):
        try:
            values = run(p)
        except SimulationError as exc:
            status[j], messages[j] = 1, str(exc)
            continue
        for k in names:
            metrics[k][j] = float(values[k])
    return status, messages, metrics


def sampled_sweep_runs(s: Scenario, ctrl, plants: list, spec: dict) -> tuple:
    """(status, messages, {metric: array}) of ``ctrl`` on each of ``plants`` in the scenario's
    sampled-data loop (:func:`~tsmdob.sim.sampled.simulate_sampled` with its ``[sampling]``,
    the same sensor-noise sequence for every plant), one after another: the sweep's metrics
    (:func:`~tsmdob.sim.batch.force_metrics`) with the nominal response on the runs' grid."""
    from ..control.controllers import PI
    from ..sim.batch import force_metrics
    from ..sim.metrics import nominal_response
    from ..sim.sampled import simulate_sampled

    eng = spec_engine(spec, s.coupling)
    nominal = {}  # the nominal closed loop on the runs' grid (the same for every plant): made once

    def run(p):
        res = simulate_sampled(p, ctrl, s.reference, s.duration_s, settings=s.sampling, coupling=eng["coupling"],
                               step_s=eng["step_s"], output_dt_s=s.output_dt_s, nominal=s.nominal,
                               disturbance=s.disturbance)
        c = res.channels
        key = c["time"].size
        if key not in nominal:
            nominal[key] = nominal_response(s.design, PI.from_params(s.design), c["time"],
                                            np.asarray(c["reference"], float))
        return force_metrics(c["time"], c["reference"], c["force"], c["voltage"], c["current"],
                             y_nominal=nominal[key], tail_fraction=s.tail_fraction)

    return each_plant(plants, run, METRICS)


def _progress(done, total, t0, stream=None):
    # the stream is looked up at each call: a default bound at import would keep whatever
    # sys.stderr was then (a test's closed capture, a replaced stream)
    stream = sys.stderr if stream is None else stream
    if not stream.isatty():
        return
    el = time.perf_counter() - t0
    eta = el / done * (total - done) if done else float("nan")
    bar = "#" * int(30 * done / total)
    stream.write(f"\r[{bar:<30s}] {done}/{total} chunks, {el:5.0f} s elapsed, ETA {eta:5.0f} s")
    if done == total:
        stream.write("\n")
    stream.flush()


def _differences(a, b, prefix=""):
    """(dotted key, value in a, value in b) for every leaf where two settings trees differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{prefix}{k}.")
        return out
    return [] if a == b else [(prefix[:-1], a, b)]


def scenario_and_options(config, extra: dict | None = None):
    """(scenario, [sweep] options, {table: options}) of a config; ``extra`` maps further
    tables a command reads (e.g. ``compare``) to their defaults (strict keys)."""
    opts = dict(SWEEP_DEFAULTS)
    extra = extra or {}
    tables = {name: dict(defaults) for name, defaults in extra.items()}
    if config is None:
        return paper_scenario(), opts, tables
    if isinstance(config, Scenario):
        return config, opts, tables
    from ..params.toml_io import ConfigError, read_toml

    data = read_toml(config)
    for name, defaults in {"sweep": SWEEP_DEFAULTS, **extra}.items():
        table = data.pop(name, {})
        if not isinstance(table, dict):
            raise ConfigError(f"{config}: [{name}] must be a table, got {table!r}")
        unknown = sorted(set(table) - set(defaults))
        if unknown:
            raise ConfigError(f"{config}: unknown key {name}.{unknown[0]} (allowed: {', '.join(defaults)})")
        (opts if name == "sweep" else tables[name]).update(table)
    return scenario_from_dict(data, source=str(config)), opts, tables


def sweep(config=None, samples: int = 200, *, out_dir="tsmdob-sweep", workers: int | None = None,
          seed: int = 0, scheduler=None, resume: bool = False, method: str | None = None,
          margin: float | None = None, step_s: float | None = None, chunk_size: int | None = None,
          stop_after_chunks: int | None = None, echo=print, engine: str | None = None, overwrite: bool = False):
    """Run (or resume) a Monte Carlo sweep of the scenario's controllers over an uncertainty set.

    Plants are drawn from the box of physical parameters spanned by the real and nominal
    plants and widened by ``margin``; each is simulated under each of the scenario's
    controllers (default PI and PI+DOB) with :func:`~tsmdob.sim.batch.simulate_batch`. Each
    chunk is stored in ``out_dir`` as it finishes, so an interrupted sweep can be resumed.

    Parameters
    ----------
    config : str or path-like or Scenario, optional
        A scenario file (with an optional ``[sweep]`` table of ``margin``, ``method``,
        ``step_s``, ``chunk_size``), a :class:`Scenario`, or None for the paper's scenario
        and uncertainty set (real and nominal presets widened by 10 %).
    samples : int, default 200
        Number of plants drawn.
    out_dir : str or path-like, default "tsmdob-sweep"
        The sweep folder: ``sweep.json`` and one Parquet file per chunk in ``data/``.
        Written only when the sweep is finished (until then the chunks are in
        ``.<name>.partial`` beside it, kept for ``resume``; :mod:`tsmdob.outputs`).
    overwrite : bool, default False
        Replace another run's outputs in ``out_dir`` (without it such a folder is refused).
    workers : int, optional
        Worker processes (1: serial, in this process). Default: the number of CPUs.
    seed : int, default 0
        Seed of the draw; a sample's plant depends only on the seed and its id.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address or client to run the chunks on instead of local processes.
    resume : bool, default False
        Finish a sweep already in ``out_dir``, or the unfinished one kept beside it in
        ``.<name>.partial`` (its settings must match).
    method : {"uniform", "lhs"}, optional
        Sampling method: independent uniform draws or a Latin hypercube. Default: the
        ``[sweep]`` table's, else ``"uniform"``.
    margin : float, optional
        Relative widening of the box on each side (default 0.1).
    engine : {"adaptive", "fixed", "reduced", "reduced_dahl"}, optional
        The engine path (:mod:`tsmdob.sim.paths`): the full plant with adaptive steps
        (default), the full plant at a fixed step, or a reduced plant (pure play; Dahl kept). Default: the
        ``[sweep]`` table's, else ``"adaptive"``. The sweep prints the path and its accuracy.
    step_s : float, optional
        The engine's step, s (adaptive: the smallest step); default: the path's
        (:data:`tsmdob.sim.paths.DEFAULT_ENGINE_STEPS`).
    chunk_size : int, optional
        Samples per stored chunk (default 4).
    stop_after_chunks : int, optional
        Stop after this many chunks (for tests and partial runs).
    echo : callable, default print
        Where progress messages go.

    Returns
    -------
    pandas.DataFrame
        One row per sample, by sample id: ``sample_id``, ``chunk``, ``seed``, the drawn
        ``param_*`` values (SI units) and, for each controller ``key``, ``key_status``
        (``"ok"`` or ``"diverged"``), ``key_message`` and the metrics ``key_rms_error_N``,
        ``key_max_error_N``, ``key_rms_deviation_from_nominal_N``, ``key_rms_voltage_V``,
        ``key_peak_current_A``, ``key_limit_cycle_amplitude_N``, ``key_limit_cycle_frequency_Hz``.

    Raises
    ------
    ValueError
        If a setting is invalid, the scenario runs ``open_loop`` (or has ``[sampling]`` with
        adaptive steps), or
        ``out_dir`` already holds outputs (without ``resume`` or ``overwrite``, or a sweep
        with other settings).
    ConfigError
        If the scenario file is invalid.
    """
    scn, opts, _ = scenario_and_options(config)
    sampled = scn.sampling is not None  # the sampled-data loop, one plant after another, at a fixed step
    spec = sweep_spec(scn, opts, samples, seed, method=method, margin=margin, step_s=step_s, chunk_size=chunk_size,
                      engine=engine, sampled=sampled, default_engine="fixed" if sampled else "adaptive")
    sweep_controllers(scn)
    return run_spec(spec, out_dir, run_chunk, resume=resume, overwrite=overwrite, workers=workers,
                    scheduler=scheduler, stop_after_chunks=stop_after_chunks, echo=echo)


def sweep_spec(scn: Scenario, opts: dict, samples: int, seed: int, *, default_engine: str = "adaptive",
               sampled: bool = False, **overrides) -> dict:
    """The settings of a sweep-like run (validated before any work): the scenario, the
    uncertainty set's margin and sampling method, the seed and sample count, the engine
    step and the chunk size (``overrides`` that are not None replace ``opts``). A scenario
    with ``[sampling]`` is refused unless ``sampled`` (the tools that run the sampled-data
    loop: compare and design), which then need a fixed-step path."""
    samples = v.whole("samples", samples, 1)
    seed = v.whole("seed", seed, 0)
    opts = {**opts, **{k: val for k, val in overrides.items() if val is not None}}
    v.choice("sweep.method", opts["method"], ("uniform", "lhs"))
    opts["margin"] = v.nonnegative("sweep.margin", opts["margin"])
    opts["chunk_size"] = v.whole("sweep.chunk_size", opts["chunk_size"], 1)
    t = np.linspace(0.0, scn.duration_s, 2001)
    eng = resolve_engine(opts, scn.coupling, float(np.max(np.abs(scn.reference(t)))), default=default_engine)
    if scn.sampling is not None and not sampled:
        raise ValueError("this tool runs the continuous-time controllers; remove [sampling] from the scenario "
                         "(tsmdob sweep, compare and design run the sampled-data loop)")
    if scn.sampling is not None and eng["engine"] == "adaptive":
        raise ValueError("sweep.engine 'adaptive' cannot run the sampled-data loop of [sampling] (its plant "
                         "advances one sample at a time at a fixed step); use engine = 'fixed' or 'reduced'")
    uncertainty_set(scn, opts["margin"])  # validates before any work
    return {"scenario": scenario_to_dict(scn), "margin": opts["margin"], "method": opts["method"],
            "seed": seed, "samples": samples, **eng, "chunk_size": opts["chunk_size"]}


def spec_engine(spec: dict, coupling: str) -> dict:
    """The simulate/simulate_batch keyword arguments of a spec's engine path (coupling and steps)."""
    eng = {k: spec.get(k) for k in ("engine", "step_s", "error_tol_N", "max_step_s")}
    eng["engine"] = eng["engine"] or "fixed"  # a sweep stored before engine paths ran at a fixed step
    return engine_kwargs(eng, coupling)


def run_spec(spec: dict, out_dir, chunk_fn, *, resume: bool = False, overwrite: bool = False,
             workers: int | None = None, scheduler=None, stop_after_chunks: int | None = None, echo=print):
    """Run (or resume) the chunks of ``spec`` (its ``samples`` and ``chunk_size``) with
    ``chunk_fn(spec, chunk, ids) -> rows`` on the chosen executor, storing each chunk as it
    finishes; returns every stored row as one DataFrame. Shared by :func:`sweep` and
    :func:`tsmdob.sweep.compare.compare`.

    ``out_dir`` is a folder or an open :class:`tsmdob.outputs.OutputFolder` (a command
    that writes more files into the same run). The chunks are stored in the resumable
    staging folder ``.<name>.partial`` beside it, which a failure, Ctrl-C or
    ``stop_after_chunks`` keeps for ``resume``; the finished run is moved to ``out_dir``."""
    with staged(out_dir, option="out_dir", overwrite=overwrite, resumable=True, resume=resume, keep=has_chunks,
                command=spec.get("kind", "sweep")) as stage:
        work = stage.path
        if resume and has_chunks(work):
            old, new = read_spec(work), json.loads(json.dumps(spec))
            if old != new:
                diffs = "; ".join(f"{k}: {a!r} there, {b!r} now" for k, a, b in _differences(old, new)[:5])
                raise ValueError(f"out_dir {str(stage.target)!r} holds a sweep with other settings; cannot resume it "
                                 f"({diffs})")
        write_spec(work, spec)
        if "engine" in spec:
            echo(describe_engine(spec, scenario_from_dict(spec["scenario"]).coupling))

        cs, samples = spec["chunk_size"], spec["samples"]
        chunks = [(c, list(range(c * cs, min(samples, (c + 1) * cs)))) for c in range(math.ceil(samples / cs))]
        todo = [(c, ids) for c, ids in chunks if not chunk_path(work, c).exists()]
        if stop_after_chunks is not None and stop_after_chunks < len(todo):
            todo = todo[:stop_after_chunks]
            stage.incomplete = True  # a partial run: kept in the staging folder, for resume
        ex, own_client = make_executor(workers if workers is not None else (os.cpu_count() or 1), scheduler)
        t0 = time.perf_counter()
        done = len(chunks) - len(todo) if stop_after_chunks is None else 0
        total = len(chunks) if stop_after_chunks is None else len(todo)
        futs = {}
        try:
            if isinstance(ex, SerialExecutor):
                # one chunk at a time, each stored as soon as it is computed
                for c, ids in todo:
                    write_chunk(work, c, chunk_fn(spec, c, ids))
                    done += 1
                    _progress(done, total, t0)
            else:
                futs = {ex.submit(chunk_fn, spec, c, ids): c for c, ids in todo}
                for fut in as_completed(futs):
                    write_chunk(work, futs[fut], fut.result())
                    done += 1
                    _progress(done, total, t0)
        except KeyboardInterrupt:
            for f in futs:
                f.cancel()
            echo(f"\ninterrupted: {done} of {len(chunks)} chunks are kept in {work}; finish with the same command "
                 "and --resume")
            raise
        finally:
            ex.shutdown(wait=True)
            if own_client is not None:
                own_client.close()
        return load_sweep(work)
