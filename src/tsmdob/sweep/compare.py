"""``tsmdob compare``: every named controller on the same sampled plants (common random
numbers) and the same three tests, on the sweep's executors and chunk store.

The tests, each on every plant drawn from the scenario's uncertainty set:

* ``tracking``: the scenario's own reference and duration; rms and max of r - F_ext,
  rms voltage, peak current;
* ``disturbance``: a ramp to the hold force (``hold_N``, default the scenario's
  operating point, else r at the end of its reference) and, at ``disturbance_time_s``, a
  step of ``disturbance_V`` in the plant's input voltage (d of Figure 2). Reported: the
  limit cycle before the step (amplitude and frequency of F_ext - r over the second half
  of the time before it, :func:`tsmdob.sim.metrics.limit_cycle`; a slow settling counts
  too, so the hold before the step is long) and the peak deviation
  max abs(F_ext - r) after it;
* ``noise``: the same hold, ``noise_duration_s`` long, with white sensor noise of ``noise_std_N`` held at
  ``noise_rate_Hz`` (so the noise does not depend on the engine step) on the measured
  force; reported over the second half of the run: the voltage noise std(u) and the rms
  force error the noise causes.

Every controller sees the same plants (sample i's draw) and the same noise sequence
(seeded by the comparison's seed), so their differences are the controllers'. The
rows are tidy (one per sample, test and controller) and stored chunk by chunk like a
sweep's, so a comparison scales out on Dask and resumes with ``--resume``.

With a ``[sampling]`` table in the scenario every controller runs in the sampled-data loop
(:func:`~tsmdob.sim.sampled.simulate_sampled`: its sample time, hold, encoder, speed
estimator and drive), one plant after another, so the rig structures that read the
motor's encoder (``cascade_pi``, ``cascade_pi_dob``, ``lqg``) take part. The tracking test
then keeps the scenario's sensor noise, the disturbance test runs without it, and the
noise test's sensor has ``noise_std_N``, one draw per sample (:func:`sampled_test_settings`).
The sampled loop takes the fixed and reduced paths, not adaptive steps.

The engine path (:mod:`tsmdob.sim.paths`) defaults to the full plant at a fixed 1 us
step (:data:`COMPARE_ENGINE`), not the sweep's adaptive steps. Measured on 8 plants of
the default set (README, "Controllers that work"): at 10 us the tuned P+DOB's rms
tracking error comes out about half and its hold limit cycle a tenth of the 0.5 us
values, and the noise test's rms error 25 % low; at 1 us they are within about 7 %, 3 %
(noise) of 0.5 us. The disturbance test's peak deviation and limit cycles below ~10 mN
depend on the chain's exact stick state and change by up to 3x between 0.5 and 2 us on
the same plant: read them as distributions over the plants, not as converged values.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..control.contract import capabilities_of
from ..control.registry import CONTROLLERS, controller_label
from ..params import validate as v
from ..sim.metrics import limit_cycle
from ..sim.paths import engine_kwargs
from ..sim.references import Ramp
from .runner import each_plant, run_spec, scenario_and_options, spec_engine, sweep_spec
from .sampling import draw_samples, sample_plant
from .summary import finite_stats

__all__ = ["compare", "COMPARE_DEFAULTS", "TESTS", "TEST_METRICS", "SUMMARY_METRICS", "compare_summary",
           "format_compare", "default_controllers", "inputs_for", "metrics_for", "compare_traces",
           "evaluate_controller", "uses_sampled_loop", "run_test", "sampled_runs", "compare_settings", "noise_seed",
           "compared_scenario", "trace_runs"]

#: The engine path a comparison takes unless the ``[sweep]`` table or ``--engine`` says otherwise.
COMPARE_ENGINE = "fixed"
#: The ``[compare]`` table's keys and defaults (``hold_N = nan``: the scenario's operating point).
COMPARE_DEFAULTS = {"hold_N": float("nan"), "ramp_s": 0.02, "hold_duration_s": 0.8, "disturbance_time_s": 0.5,
                    "disturbance_V": 0.5, "noise_duration_s": 0.3, "noise_std_N": 0.02, "noise_rate_Hz": 10_000.0}
TESTS = ("tracking", "disturbance", "noise")
TEST_METRICS = {
    "tracking": ("rms_error_N", "max_error_N", "rms_voltage_V", "peak_voltage_V", "peak_current_A"),
    "disturbance": ("limit_cycle_amplitude_N", "limit_cycle_frequency_Hz", "peak_deviation_N", "peak_voltage_V"),
    "noise": ("voltage_noise_V", "noise_rms_error_N", "peak_voltage_V"),
}
#: (test, metric, heading) of the comparison table.
SUMMARY_METRICS = (("tracking", "rms_error_N", "rms error [N]"), ("tracking", "max_error_N", "max error [N]"),
                   ("disturbance", "limit_cycle_amplitude_N", "limit cycle [N]"),
                   ("disturbance", "peak_deviation_N", "peak dev. after d [N]"),
                   ("noise", "voltage_noise_V", "voltage noise [V]"))


def default_controllers() -> tuple:
    """Every registered controller the continuous engine runs, but open loop (those that
    need the sampled-data loop, such as a DOB with feedforward, are left out)."""
    from ..params.presets import load_preset

    p = load_preset("lee2025-nominal")
    return tuple(name for name in CONTROLLERS
                 if name != "open_loop" and capabilities_of(CONTROLLERS[name].factory(p)).continuous)


def compare_settings(table: dict, scn) -> dict:
    """The validated test settings: ``table`` (a ``[compare]`` table) over
    :data:`COMPARE_DEFAULTS`, the hold force resolved from the scenario ``scn``."""
    out = {}
    for key, default in COMPARE_DEFAULTS.items():
        val = table.get(key, default)
        if key == "hold_N" and isinstance(val, float) and math.isnan(val):
            val = (scn.operating_point_N if scn.operating_point_N is not None
                   else float(np.asarray(scn.reference(np.array([scn.duration_s])), float)[0]))
        out[key] = v.real(f"compare.{key}", val) if key == "hold_N" else (
            v.nonnegative(f"compare.{key}", val) if key in ("disturbance_V", "noise_std_N")
            else v.positive(f"compare.{key}", val))
    if not out["ramp_s"] < out["disturbance_time_s"] < out["hold_duration_s"]:
        raise ValueError(f"compare: need ramp_s < disturbance_time_s < hold_duration_s, got {out['ramp_s']}, "
                         f"{out['disturbance_time_s']}, {out['hold_duration_s']}")
    if not out["ramp_s"] < out["noise_duration_s"]:
        raise ValueError(f"compare: need ramp_s < noise_duration_s, got {out['ramp_s']}, {out['noise_duration_s']}")
    return out


@dataclass(frozen=True)
class _HeldNoise:
    """White Gaussian noise of ``std`` held for 1/``rate_Hz`` (a sampled sensor), N."""

    std: float
    rate_Hz: float
    duration_s: float
    seed: int

    def __call__(self, t):
        n = int(math.ceil(self.duration_s * self.rate_Hz)) + 2
        vals = np.random.default_rng(self.seed).normal(0.0, self.std, n)
        idx = np.clip(np.floor(np.asarray(t, float) * self.rate_Hz).astype(np.int64), 0, n - 1)
        return vals[idx]


def inputs_for(scn, settings: dict, test: str, seed: int = 0):
    """(reference, duration [s], Disturbance or None) of one test."""
    from ..sim.disturbance import Disturbance
    from ..sim.references import Step

    if test == "tracking":
        return scn.reference, scn.duration_s, scn.disturbance
    hold = Ramp(settings["hold_N"], settings["ramp_s"])
    if test == "disturbance":
        return hold, settings["hold_duration_s"], Disturbance(input_V=Step(settings["disturbance_V"],
                                                                           settings["disturbance_time_s"]))
    if test == "noise":
        T = settings["noise_duration_s"]
        return hold, T, Disturbance(measurement_N=_HeldNoise(settings["noise_std_N"], settings["noise_rate_Hz"],
                                                             T, seed))
    raise ValueError(f"test must be one of {', '.join(TESTS)}, got {test!r}")


def metrics_for(test: str, time, reference, force, voltage, current, settings: dict) -> dict:
    """The metrics of :data:`TEST_METRICS` for one run's recorded channels."""
    t, u = np.asarray(time, float), np.asarray(voltage, float)
    e = np.asarray(force, float) - np.asarray(reference, float)
    out = {"peak_voltage_V": float(np.max(np.abs(u)))}
    if test == "tracking":
        out.update(rms_error_N=float(np.sqrt(np.mean(e**2))), max_error_N=float(np.max(np.abs(e))),
                   rms_voltage_V=float(np.sqrt(np.mean(u**2))), peak_current_A=float(np.max(np.abs(current))))
    elif test == "disturbance":
        td = settings["disturbance_time_s"]
        before = (t >= 0.5 * td) & (t < td)
        amp, freq = limit_cycle(t[before], e[before], 1.0)
        out.update(limit_cycle_amplitude_N=float(amp), limit_cycle_frequency_Hz=float(freq),
                   peak_deviation_N=float(np.max(np.abs(e[t >= td]))))
    else:
        late = t >= 0.5 * settings["noise_duration_s"]
        out.update(voltage_noise_V=float(np.std(u[late])), noise_rms_error_N=float(np.sqrt(np.mean(e[late] ** 2))))
    return out


def noise_seed(spec) -> int:
    """The seed of the sensor noise of a comparison (from its root seed)."""
    return int(np.random.SeedSequence([spec["seed"], 7]).generate_state(1)[0])


def uses_sampled_loop(scn, ctrl) -> bool:
    """Whether the tests run ``ctrl`` in the sampled-data loop: the scenario has a
    ``[sampling]`` table (every controller of the comparison is then sampled alike). A
    controller that the continuous engine cannot run (it reads the encoder, or is discrete
    only) without one is refused, naming it."""
    if scn.sampling is not None:
        return True
    caps = capabilities_of(ctrl)
    if not caps.continuous:
        raise ValueError(f"controller {ctrl.kind!r} runs only in the sampled-data loop (it reads "
                         f"{', '.join(caps.measurements)}); give the scenario a [sampling] table (sample time, "
                         f"encoder, drive) to compare or design it")
    return False


def sampled_test_settings(sampling, settings: dict, test: str, seed: int):
    """The :class:`~tsmdob.control.discrete.SampledSettings` of one test in the sampled loop,
    its sensor noise seeded by the comparison (every controller sees the same sequence):
    ``tracking`` keeps the scenario's noise; ``disturbance`` runs without (its limit cycle
    and peak deviation are the loop's, not the sensor's); ``noise`` has the test's
    ``noise_std_N``, one draw per sample (the sampled sensor's rate stands for
    ``noise_rate_Hz``)."""
    std = {"tracking": sampling.noise_std_N, "disturbance": 0.0, "noise": settings["noise_std_N"]}[test]
    return dataclasses.replace(sampling, noise_std_N=std, noise_seed=seed)


def run_test(scn, params, ctrl, test: str, settings: dict, engine: dict, seed: int):
    """One run of ``ctrl`` on ``params`` in ``test`` (a SimulationResult; raises
    SimulationError when it diverges): :func:`~tsmdob.sim.sampled.simulate_sampled` when
    :func:`uses_sampled_loop` (the sensor noise of :func:`sampled_test_settings`), else
    :func:`~tsmdob.sim.simulate`, with ``engine`` the keyword arguments of
    :func:`~tsmdob.sim.paths.engine_kwargs` (the sampled loop takes the fixed and reduced
    paths: it refuses adaptive steps)."""
    from ..sim import simulate
    from ..sim.sampled import simulate_sampled

    ref, T, dist = inputs_for(scn, settings, test, seed)
    if not uses_sampled_loop(scn, ctrl):
        return simulate(params, ctrl, ref, T, **engine, output_dt_s=scn.output_dt_s, disturbance=dist)
    if engine.get("adaptive"):
        raise ValueError("engine 'adaptive' cannot run the sampled-data loop (its plant advances one sample at a "
                         "time at a fixed step); with [sampling] use engine = 'fixed' (the default of compare) "
                         "or 'reduced'")
    if test == "noise":
        dist = None  # the sampled sensor makes the noise (sampled_test_settings)
    return simulate_sampled(params, ctrl, ref, T, settings=sampled_test_settings(scn.sampling, settings, test, seed),
                            coupling=engine["coupling"], step_s=engine["step_s"], output_dt_s=scn.output_dt_s,
                            disturbance=dist, nominal=scn.nominal)


def evaluate_controller(scn, ctrl, plants, settings: dict, *, engine: dict, noise_seed: int = 0, tests=TESTS) -> dict:
    """test -> (status array, messages, {metric: array over plants}) of one controller
    object on ``plants`` in each of ``tests`` (the scenario's reference and settings), run
    with ``engine``: simulate_batch's coupling and step arguments
    (:func:`~tsmdob.sim.paths.engine_kwargs`). With a ``[sampling]`` table the runs are the
    sampled-data loop's, one plant after another (:func:`run_test`)."""
    from ..sim.batch import simulate_batch

    if uses_sampled_loop(scn, ctrl):
        return {test: sampled_runs(scn, ctrl, plants, settings, test, engine, noise_seed) for test in tests}
    out = {}
    for test in tests:
        ref, T, dist = inputs_for(scn, settings, test, noise_seed)
        b = simulate_batch(plants, ctrl, ref, T, **engine, output_dt_s=scn.output_dt_s, disturbance=dist,
                           chunk_size=len(plants))
        m = {k: np.full(len(plants), np.nan) for k in TEST_METRICS[test]}
        c = b.channels
        for j in np.flatnonzero(b.status == 0):
            for k, val in metrics_for(test, c["time"][j], c["reference"][j], c["force"][j], c["voltage"][j],
                                      c["current"][j], settings).items():
                m[k][j] = val
        out[test] = (b.status, b.messages, m)
    return out


def sampled_runs(scn, ctrl, plants, settings: dict, test: str, engine: dict, seed: int) -> tuple:
    """(status array, messages, {metric: array over plants}) of ``ctrl`` in the sampled
    loop on each of ``plants`` in ``test`` (a diverged run: status 1, its message, NaN
    metrics), as :func:`evaluate_controller` returns them."""
    def run(p):
        c = run_test(scn, p, ctrl, test, settings, engine, seed).channels
        return metrics_for(test, c["time"], c["reference"], c["force"], c["voltage"], c["current"], settings)

    return each_plant(plants, run, TEST_METRICS[test])


def run_compare_chunk(spec: dict, chunk: int, ids: list[int]) -> list[dict]:
    """One chunk of a comparison: every plant of ``ids`` under every controller in each test;
    one row per (sample, test, controller)."""
    from ..scenario import scenario_from_dict

    s = scenario_from_dict(spec["scenario"])
    drawn = draw_samples(spec, ids)
    plants = [sample_plant(s.params, vals) for _, vals, _ in drawn]
    rows = []
    for name, ctrl in s.controllers().items():
        ev = evaluate_controller(s, ctrl, plants, spec["compare"], engine=spec_engine(spec, s.coupling),
                                 noise_seed=noise_seed(spec))
        for test in TESTS:
            status, messages, m = ev[test]
            for j, (i, vals, seed_text) in enumerate(drawn):
                rows.append({"sample_id": i, "chunk": chunk, "seed": seed_text, "test": test, "controller": name,
                             "status": "ok" if status[j] == 0 else "diverged", "message": messages[j],
                             **{f"param_{k}": x for k, x in vals.items()}, **{k: float(a[j]) for k, a in m.items()}})
    return rows


def compared_scenario(config=None, controllers=None):
    """(scenario with the compared controllers, its [sweep] options, its validated test
    settings) of a comparison; ``controllers`` default to :func:`default_controllers`."""
    scn, opts, tables = scenario_and_options(config, {"compare": COMPARE_DEFAULTS})
    if controllers is None:
        names = default_controllers()
    else:
        names = tuple(controllers.split(",")) if isinstance(controllers, str) else tuple(controllers)
        if not names or any(not str(n).strip() for n in names):
            raise ValueError(f"compare.controllers (--controllers) must name registered controllers, separated by "
                             f"commas (see tsmdob controllers), got {','.join(map(str, names))!r}")
    for name in names:
        v.choice("compare.controllers", name, tuple(CONTROLLERS))
    if "open_loop" in names:
        raise ValueError("compare runs closed-loop tests; 'open_loop' reads the reference as volts and cannot "
                         "take part")
    scn = scn.replace_controller(names)
    return scn, opts, compare_settings(tables["compare"], scn)


def compare(config=None, controllers=None, samples: int = 200, *, out_dir="tsmdob-compare",
            workers: int | None = None, seed: int = 0, scheduler=None, resume: bool = False,
            method: str | None = None, margin: float | None = None, step_s: float | None = None,
            chunk_size: int | None = None, stop_after_chunks: int | None = None, echo=print,
            engine: str | None = None, overwrite: bool = False):
    """Compare ``controllers`` (registered names; default :func:`default_controllers`) on
    ``samples`` plants of the scenario's uncertainty set in the three :data:`TESTS`.

    ``config``: a scenario file (optional ``[sweep]`` and ``[compare]`` tables, the latter
    with the keys of :data:`COMPARE_DEFAULTS`), a :class:`~tsmdob.scenario.Scenario`, or
    None for the paper's scenario. Returns the tidy DataFrame of every stored row
    (columns sample_id, test, controller, status, message, the sample's parameters and the
    test's metrics); the chunks are in ``out_dir``'s ``data/`` and a killed run resumes with
    ``resume=True``; ``out_dir`` is written only when the run is finished and refused if it
    holds another run's outputs unless ``overwrite`` (:func:`tsmdob.sweep.runner.run_spec`)."""
    scn, opts, settings = compared_scenario(config, controllers)
    spec = sweep_spec(scn, opts, samples, seed, method=method, margin=margin, step_s=step_s, chunk_size=chunk_size,
                      engine=engine, default_engine=COMPARE_ENGINE, sampled=True)
    spec = {"kind": "compare", **spec, "compare": settings}
    return run_spec(spec, out_dir, run_compare_chunk, resume=resume, overwrite=overwrite, workers=workers,
                    scheduler=scheduler, stop_after_chunks=stop_after_chunks, echo=echo)


def compare_summary(df):
    """Median, p95 and worst of each :data:`SUMMARY_METRICS` entry per controller (a pandas
    DataFrame indexed by controller, columns (heading, statistic)), with the count of
    diverged runs."""
    import pandas as pd

    out = {}
    for name in dict.fromkeys(df["controller"]):
        sub = df[df["controller"] == name]
        row = {("diverged runs", ""): int((sub["status"] != "ok").sum())}
        for test, metric, head in SUMMARY_METRICS:
            stats = finite_stats(sub.loc[sub["test"] == test, metric])
            for stat, val in zip(("median", "p95", "worst"), stats, strict=True):
                row[(head, stat)] = val
        out[name] = row
    table = pd.DataFrame.from_dict(out, orient="index")
    table.columns = pd.MultiIndex.from_tuples(table.columns)
    return table


def format_compare(table, samples: int | None = None) -> str:
    """The comparison table as Markdown (one row per controller; median / p95 / worst)."""
    heads = [h for h in dict.fromkeys(c[0] for c in table.columns) if h != "diverged runs"]
    lines = [("" if samples is None else f"{samples} plants; ") + "each cell: median / p95 / worst", "",
             "| controller | " + " | ".join(heads) + " | diverged |",
             "|---" * (len(heads) + 2) + "|"]
    for name, row in table.iterrows():
        cells = [" / ".join(f"{row[(h, s)]:.3g}" for s in ("median", "p95", "worst")) for h in heads]
        lines.append(f"| {controller_label(name)} | " + " | ".join(cells) + f" | {int(row[('diverged runs', '')])} |")
    return "\n".join(lines)


def trace_runs(runs: dict, settings: dict, *, engine: dict, seed: int = 0, tests=TESTS) -> dict:
    """test -> {label: SimulationResult, or the SimulationError of a run that diverged} for
    ``runs`` = {label: (scenario, controller object)}, each on its scenario's own plant in
    the tests of ``settings`` (noise as :func:`compare` with this ``seed``), run with the
    resolved engine path ``engine`` (:func:`~tsmdob.sim.paths.resolve_engine`)."""
    from ..sim.result import SimulationError

    out = {}
    for test in tests:
        out[test] = {}
        for label, (sc, ctrl) in runs.items():
            try:
                out[test][label] = run_test(sc, sc.params, ctrl, test, settings, engine_kwargs(engine, sc.coupling),
                                            noise_seed({"seed": seed}))
            except SimulationError as exc:  # reported in the figure; the other runs are drawn
                out[test][label] = exc
    return out


def compare_traces(config=None, controllers=None, *, seed: int = 0, step_s: float | None = None,
                   engine: str | None = None) -> dict:
    """test -> {controller: SimulationResult, or the SimulationError of a run that
    diverged} on the scenario's own plant, for the trace figures (same settings, engine
    path and noise as :func:`compare` with this ``seed``)."""
    scn, opts, settings = compared_scenario(config, controllers)
    runs = {name: (scn, ctrl) for name, ctrl in scn.controllers().items()}
    spec = sweep_spec(scn, opts, 1, seed, step_s=step_s, engine=engine, default_engine=COMPARE_ENGINE, sampled=True)
    return trace_runs(runs, settings, engine=spec, seed=seed)
