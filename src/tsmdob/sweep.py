"""Monte Carlo robustness sweeps: plants drawn from an uncertainty set over the
physical parameters, each simulated under PI and PI+DOB, results kept chunk by chunk.

Execution goes through the ``concurrent.futures`` interface: a local process pool
(default), a Dask ``Client`` (``scheduler="tcp://..."`` or a ``Client`` object), or
serial (``workers=1``). Sample i's parameters come from the i-th child of
``numpy.random.SeedSequence(seed).spawn(n)`` (uniform), or from row i of one Latin
hypercube drawn from the root seed (``method="lhs"``), so the same seed gives
bit-identical rows under every executor.

Store: one Parquet file per chunk (``chunk-00000.parquet``, ...), written to a
temporary name and renamed, plus ``sweep.json`` with the settings. Parquet because it
is columnar and typed, appends by adding files, and pandas and Dask read the folder
directly; ``--resume`` skips chunks whose file exists, so a crash or Ctrl-C loses at
most the chunks in flight and never duplicates a row.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from .params import validate as v
from .robust.uncertainty import PhysicalUncertainty, latin_hypercube, with_physical_values
from .scenario import Scenario, paper_scenario, scenario_from_dict, scenario_to_dict

__all__ = ["sweep", "load_sweep", "summarize", "replay", "SWEEP_DEFAULTS"]

SWEEP_DEFAULTS = {"margin": 0.1, "method": "uniform", "step_s": 2e-6, "chunk_size": 4, "tail_fraction": 0.2}
CONTROLLERS = ("pi", "pi_dob")
METRICS = ("rms_error_N", "max_error_N", "rms_deviation_from_nominal_N", "rms_voltage_V", "peak_current_A",
           "oscillation_amplitude_N")


class _Serial(Executor):
    """Runs each task when submitted, in this process."""

    def submit(self, fn, *args, **kwargs):
        fut = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            fut.set_exception(exc)
        return fut


def _uncertainty(s: Scenario, margin: float) -> PhysicalUncertainty:
    nominal = s.nominal or s.params
    return PhysicalUncertainty.around(s.params, nominal, margin=margin)


def _draw(spec: dict, ids) -> list[tuple[int, dict, str]]:
    """(sample id, physical parameter values, seed text) for the given ids."""
    s = scenario_from_dict(spec["scenario"])
    unc = _uncertainty(s, spec["margin"])
    root = np.random.SeedSequence(spec["seed"])
    out = []
    if spec["method"] == "lhs":
        u_all = latin_hypercube(np.random.default_rng(root), spec["samples"], len(unc.intervals))
    children = root.spawn(spec["samples"])
    for i in ids:
        if spec["method"] == "lhs":
            u = u_all[i]
            seed_text = f"{spec['seed']}:lhs:{i}"
        else:
            u = np.random.default_rng(children[i]).random(len(unc.intervals))
            seed_text = f"{spec['seed']}:spawn:{i}"
        out.append((i, unc.values_at(u), seed_text))
    return out


def _plant(base, vals: dict):
    return with_physical_values(base, vals).replace(name="sample")


def _run_chunk(spec: dict, chunk: int, ids: list[int]) -> list[dict]:
    """Simulate the samples of one chunk under PI and PI+DOB; one row per sample."""
    from .sim.batch import simulate_batch
    from .sim.controllers import PI
    from .sim.metrics import nominal_response

    s = scenario_from_dict(spec["scenario"])
    drawn = _draw(spec, ids)
    plants = [_plant(s.params, vals) for _, vals, _ in drawn]
    rows = [{"sample_id": i, "chunk": chunk, "seed": seed, **{f"param_{k}": x for k, x in vals.items()}}
            for i, vals, seed in drawn]
    ctrls = s.replace_controller("compare").controllers()
    # the nominal closed loop is the same for every sample: on the batch's recorded grid
    every = max(1, int(round(s.output_dt_s / spec["step_s"])))
    n_steps = int(round(s.duration_s / spec["step_s"]))
    t = np.arange(n_steps // every + 1) * every * spec["step_s"]
    y_n = nominal_response(s.design, PI.from_params(s.design), t, np.asarray(s.reference(t), float))
    for key in CONTROLLERS:
        b = simulate_batch(plants, ctrls[key], s.reference, s.duration_s, coupling=s.coupling,
                           step_s=spec["step_s"], output_dt_s=s.output_dt_s, y_nominal=y_n,
                           chunk_size=len(plants))
        for j, row in enumerate(rows):
            row[f"{key}_status"] = "ok" if b.status[j] == 0 else "diverged"
            row[f"{key}_message"] = b.messages[j]
            for m in METRICS:
                row[f"{key}_{m}"] = float(b.metrics[m][j])
    return rows


def _write_chunk(out_dir: Path, chunk: int, rows: list[dict]):
    import pandas as pd

    path = out_dir / f"chunk-{chunk:05d}.parquet"
    tmp = out_dir / f".chunk-{chunk:05d}.parquet.tmp"
    pd.DataFrame(rows).to_parquet(tmp, index=False)
    os.replace(tmp, path)


def _progress(done, total, t0, stream=sys.stderr):
    if not stream.isatty():
        return
    el = time.perf_counter() - t0
    eta = el / done * (total - done) if done else float("nan")
    bar = "#" * int(30 * done / total)
    stream.write(f"\r[{bar:<30s}] {done}/{total} chunks, {el:5.0f} s elapsed, ETA {eta:5.0f} s")
    if done == total:
        stream.write("\n")
    stream.flush()


def _executor(workers, scheduler):
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ImportError("scale-out needs Dask: pip install 'tsmdob[dask]'") from exc
        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        return client.get_executor(), (None if isinstance(scheduler, Client) else client)
    if workers == 1:
        return _Serial(), None
    # spawn, not fork: numba's parallel (OpenMP) layer in this process makes fork unsafe
    import multiprocessing

    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")), None


def sweep(config=None, samples: int = 200, *, out_dir="tsmdob-sweep", workers: int | None = None,
          seed: int = 0, scheduler=None, resume: bool = False, method: str | None = None,
          margin: float | None = None, step_s: float | None = None, chunk_size: int | None = None,
          stop_after_chunks: int | None = None, echo=print):
    """Run (or resume) a sweep; returns the pandas DataFrame of all rows, by sample id.

    ``config``: a scenario file (with an optional ``[sweep]`` table of ``margin``,
    ``method``, ``step_s``, ``chunk_size``), a :class:`Scenario`, or None for the paper's
    scenario and uncertainty set (real and nominal presets widened by 10 %).
    """

    samples = v.whole("samples", samples, 1)
    seed = v.whole("seed", seed, 0)
    opts = dict(SWEEP_DEFAULTS)
    if config is None:
        scn = paper_scenario()
    elif isinstance(config, Scenario):
        scn = config
    else:
        from .params.toml_io import ConfigError, read_toml

        data = read_toml(config)
        table = data.pop("sweep", {})
        unknown = sorted(set(table) - set(SWEEP_DEFAULTS))
        if unknown:
            raise ConfigError(f"{config}: unknown key sweep.{unknown[0]} (allowed: {', '.join(SWEEP_DEFAULTS)})")
        opts.update(table)
        scn = scenario_from_dict(data, source=str(config))
    for key, val in (("method", method), ("margin", margin), ("step_s", step_s), ("chunk_size", chunk_size)):
        if val is not None:
            opts[key] = val
    v.choice("sweep.method", opts["method"], ("uniform", "lhs"))
    opts["margin"] = v.nonnegative("sweep.margin", opts["margin"])
    opts["step_s"] = v.positive("sweep.step_s", opts["step_s"])
    opts["chunk_size"] = v.whole("sweep.chunk_size", opts["chunk_size"], 1)
    if scn.sampling is not None:
        raise ValueError("sweeps run the continuous-time controllers; remove [sampling] from the scenario")
    _uncertainty(scn, opts["margin"])  # validates before any work
    spec = {"scenario": scenario_to_dict(scn), "margin": opts["margin"], "method": opts["method"],
            "seed": seed, "samples": samples, "step_s": opts["step_s"], "chunk_size": opts["chunk_size"]}
    out_dir = Path(out_dir)
    meta_path = out_dir / "sweep.json"
    if out_dir.exists() and any(out_dir.glob("chunk-*.parquet")):
        if not resume:
            raise ValueError(f"out_dir {str(out_dir)!r} already holds a sweep; pass resume=True (--resume) "
                             "to finish it, or choose another folder")
        old = json.loads(meta_path.read_text())
        if old != json.loads(json.dumps(spec)):
            raise ValueError(f"out_dir {str(out_dir)!r} holds a sweep with other settings; cannot resume it")
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / "sweep.json.tmp"
    tmp.write_text(json.dumps(spec, indent=1))
    os.replace(tmp, meta_path)

    cs = opts["chunk_size"]
    chunks = [(c, list(range(c * cs, min(samples, (c + 1) * cs)))) for c in range(math.ceil(samples / cs))]
    todo = [(c, ids) for c, ids in chunks if not (out_dir / f"chunk-{c:05d}.parquet").exists()]
    if stop_after_chunks is not None:
        todo = todo[:stop_after_chunks]
    ex, own_client = _executor(workers if workers is not None else (os.cpu_count() or 1), scheduler)
    t0 = time.perf_counter()
    done = len(chunks) - len(todo) if stop_after_chunks is None else 0
    total = len(chunks) if stop_after_chunks is None else len(todo)
    try:
        futs = {ex.submit(_run_chunk, spec, c, ids): c for c, ids in todo}
        for fut in as_completed(futs):
            _write_chunk(out_dir, futs[fut], fut.result())
            done += 1
            _progress(done, total, t0)
    except KeyboardInterrupt:
        for f in futs:
            f.cancel()
        echo(f"\ninterrupted: finished chunks are kept in {out_dir}; run again with --resume")
        raise
    finally:
        ex.shutdown(wait=True)
        if own_client is not None:
            own_client.close()
    return load_sweep(out_dir)


def load_sweep(out_dir):
    import pandas as pd

    files = sorted(Path(out_dir).glob("chunk-*.parquet"))
    if not files:
        raise ValueError(f"no sweep results in {str(out_dir)!r}")
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True).sort_values(
        "sample_id", ignore_index=True)


def summarize(df) -> str:
    """Median, 95th percentile and worst of each metric, PI against PI+DOB, and the share
    of samples where the DOB tracks better."""
    lines = [f"{len(df)} samples; diverged: PI {int((df['pi_status'] != 'ok').sum())}, "
             f"PI+DOB {int((df['pi_dob_status'] != 'ok').sum())}"]
    head = f"{'metric':<30s}{'PI median':>11s}{'p95':>9s}{'worst':>9s}{'DOB median':>12s}{'p95':>9s}{'worst':>9s}"
    lines += [head, "-" * len(head)]
    for m in METRICS:
        row = f"{m:<30s}"
        for key in CONTROLLERS:
            x = df[f"{key}_{m}"].to_numpy(float)
            x = x[np.isfinite(x)]
            vals = (np.median(x), np.percentile(x, 95), np.max(x)) if x.size else (np.nan,) * 3
            row += "".join(f"{val:>{w}.4g}" for val, w in zip(vals, (11, 9, 9) if key == "pi" else (12, 9, 9),
                                                                strict=True))
        lines.append(row)
    both = (df["pi_status"] == "ok") & (df["pi_dob_status"] == "ok")
    better = float((df.loc[both, "pi_dob_rms_error_N"] < df.loc[both, "pi_rms_error_N"]).mean()) if both.any() else 0
    lines.append(f"share of samples where PI+DOB has the lower rms error: {100 * better:.1f} %")
    worst = df.loc[df["pi_dob_rms_error_N"].idxmax()] if df["pi_dob_rms_error_N"].notna().any() else None
    if worst is not None:
        lines.append(f"worst PI+DOB sample: {int(worst['sample_id'])} (rms error {worst['pi_dob_rms_error_N']:.4g} N)")
    return "\n".join(lines)


def sweep_plots(df, out_dir):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    fig, ax = plt.subplots(figsize=(6, 4))
    for key, label in (("pi", "PI"), ("pi_dob", "PI+DOB")):
        x = np.sort(df[f"{key}_rms_error_N"].dropna().to_numpy())
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=label)
    ax.set_xscale("log")
    ax.set_xlabel("rms tracking error [N]")
    ax.set_ylabel("fraction of plants")
    ax.legend()
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "cdf_rms_error.png", dpi=110)
    plt.close(fig)
    params = [c for c in df.columns if c.startswith("param_")]
    ncol = 3
    nrow = math.ceil(len(params) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(12, 3 * nrow), squeeze=False)
    for ax, p in zip(axes.ravel(), params, strict=False):
        for key, label in (("pi", "PI"), ("pi_dob", "PI+DOB")):
            ax.plot(df[p], df[f"{key}_rms_error_N"], ".", ms=3, label=label)
        ax.set_xlabel(p[6:])
        ax.set_yscale("log")
    for ax in axes.ravel()[len(params):]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize="small")
    axes[0, 0].set_ylabel("rms error [N]")
    fig.tight_layout()
    fig.savefig(out_dir / "error_vs_parameters.png", dpi=110)
    plt.close(fig)
    return [out_dir / "cdf_rms_error.png", out_dir / "error_vs_parameters.png"]


def replay(out_dir, sample_id: int, echo=print):
    """Re-run one sample of a finished sweep with both controllers; writes
    ``replay-<id>.png`` (the Figure-4 layout) and returns (metrics, recorded row)."""
    from .plots import figure4
    from .sim.controllers import PI
    from .sim.metrics import nominal_response, run_metrics
    from .sim.simulate import simulate

    out_dir = Path(out_dir)
    spec = json.loads((out_dir / "sweep.json").read_text())
    df = load_sweep(out_dir)
    sample_id = int(sample_id)
    if sample_id not in set(df["sample_id"]):
        raise ValueError(f"sample_id {sample_id} is not in the sweep at {str(out_dir)!r} "
                         f"(0 .. {int(df['sample_id'].max())})")
    row = df.loc[df["sample_id"] == sample_id].iloc[0]
    s = scenario_from_dict(spec["scenario"])
    (_, vals, _), = _draw(spec, [sample_id])
    plant = _plant(s.params, vals)
    ctrls = s.replace_controller("compare").controllers()
    results, metrics = {}, {}
    for key in CONTROLLERS:
        res = simulate(plant, ctrls[key], s.reference, s.duration_s, coupling=s.coupling, step_s=spec["step_s"],
                       output_dt_s=s.output_dt_s)
        y_n = nominal_response(s.design, PI.from_params(s.design), res.time, res.reference)
        results[key], metrics[key] = res, run_metrics(res, y_n)
    fig = figure4(results["pi"], results["pi_dob"])
    fig.suptitle(f"sweep sample {sample_id}")
    path = out_dir / f"replay-{sample_id}.png"
    fig.savefig(path, dpi=100)
    import matplotlib.pyplot as plt

    plt.close(fig)
    for key in CONTROLLERS:
        echo(f"{key}: rms error {metrics[key]['rms_error_N']:.6g} N (recorded {row[f'{key}_rms_error_N']:.6g} N)")
    echo(f"wrote {path}")
    return metrics, row


