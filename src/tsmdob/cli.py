"""The ``tsmdob`` command line: every command is a few lines over the library."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path


def _params_from(args):
    """The plant of ``args.config`` (a parameter file or any scenario file), else the preset."""
    from . import params as P

    if getattr(args, "config", None):
        from .scenario import load_scenario

        return load_scenario(args.config).params
    return P.load_preset(args.preset or "lee2025-real")


def cmd_presets(args) -> int:
    """``tsmdob presets``: print each built-in parameter set with its description."""
    from . import params as P

    for name, (desc, _) in P.PRESETS.items():
        print(f"{name:<18s} {desc}")
    return 0


def cmd_models(args) -> int:
    """``tsmdob models``: print the registered plant models (``simulation.coupling``)."""
    from .plant import PLANT_MODELS

    for name, cls in PLANT_MODELS.items():
        doc = (cls.__doc__ or "").strip().splitlines()
        print(f"{name:<18s} {doc[0] if doc else ''}")
    return 0


def cmd_controllers(args) -> int:
    """``tsmdob controllers``: print the registered controllers (``simulation.controller``)."""
    from .control.registry import CONTROLLERS

    for name, entry in CONTROLLERS.items():
        print(f"{name:<18s} {entry.label}: {entry.description}")
    return 0


def cmd_config_show(args) -> int:
    """``tsmdob config show NAME``: print a preset as a complete parameter TOML file."""
    from . import params as P

    p = P.load_preset(args.name)
    sys.stdout.write(P.dumps_toml(P.params_to_dict(p), header=f"tsmdob parameters: {p.name}"))
    return 0


def cmd_scenario_new(args) -> int:
    """``tsmdob scenario new``: write a complete, commented scenario file to start from."""
    from .outputs import write_file
    from .scenario import new_scenario_toml

    text = new_scenario_toml(args.plant, args.nominal)
    if args.out == "-":
        sys.stdout.write(text)
        return 0
    path = write_file(args.out, text, option="--out", overwrite=args.overwrite, suffix=".toml")
    print(f"wrote {path}; run it with: tsmdob simulate {path}")
    return 0


def cmd_config_format(args) -> int:
    """``tsmdob config format``: print the scenario file format (:mod:`tsmdob.reference`)."""
    from .reference import scenario_reference

    sys.stdout.write(scenario_reference() + "\n")
    return 0


def cmd_model(args) -> int:
    """``tsmdob model``: the closed-form quantities of a parameter set, as text or JSON."""
    from .analytics import format_summary, model_summary

    p = _params_from(args)
    s = model_summary(p)
    print(json.dumps(s, indent=2) if args.json else format_summary(p, s))
    return 0


def cmd_reproduce(args) -> int:
    """``tsmdob reproduce``: the paper's Figure 4 into ``--out``."""
    from .scenario import reproduce

    reproduce(Path(args.out), overwrite=args.overwrite)
    return 0


def cmd_simulate(args) -> int:
    """``tsmdob simulate FILE``: run a scenario file and write its outputs into ``--out``."""
    from .scenario import simulate_config

    simulate_config(Path(args.config), Path(args.out), overwrite=args.overwrite)
    return 0


def cmd_analyze(args) -> int:
    """``tsmdob analyze``: Theorem 1's verdicts, certificates and the limit-cycle prediction, or a map."""
    from .outputs import OutputFolder
    from .robust.analyze import format_analysis
    from .scenario import analyze_scenario

    s = None
    if args.config:
        from .params.toml_io import read_toml
        from .scenario import load_scenario
        from .scenario.joints import is_joint_file

        data = read_toml(args.config)
        if is_joint_file(data):
            return _analyze_joints(args, data)

        s = load_scenario(args.config)
    if args.map:
        import numpy as np

        from . import params as P
        from .sweep.limit_cycle_map import get_parameter, limit_cycle_map

        if args.map[0] == args.map[1]:
            raise ValueError(f"--map needs two different parameters, got {args.map[0]!r} twice")
        if args.grid < 2:
            raise ValueError(f"--grid must be a whole number >= 2 (points per map parameter), got {args.grid}")
        low, high = args.span
        if not (0 < low < high < float("inf")):
            raise ValueError(f"--span LOW HIGH must hold 0 < LOW < HIGH (factors of the scenario's values), got "
                             f"{low:g} {high:g}")
        base = s.params if s is not None else P.load_preset("lee2025-real")
        values = [np.geomspace(get_parameter(base, n) * args.span[0], get_parameter(base, n) * args.span[1],
                               args.grid) for n in args.map]
        with OutputFolder(args.out, overwrite=args.overwrite, command="analyze --map") as out:
            limit_cycle_map(s, args.map[0], args.map[1], values[0], values[1], out_dir=out, workers=args.workers)
        return 0
    plots = OutputFolder(args.plots, option="--plots", overwrite=args.overwrite, command="analyze --plots") \
        if args.plots else None
    from .plots import analysis_plots

    with plots if plots is not None else contextlib.nullcontext():  # --plots checked before the analysis
        res = analyze_scenario(s, limit_cycle=not args.linear_only)
        print(json.dumps(res.to_dict(), indent=2) if args.json else format_analysis(res))
        if plots is not None:
            analysis_plots(res, plots)
    for path in plots.files if plots is not None else ():
        print(f"wrote {path}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _analyze_joints(args, data) -> int:
    """``tsmdob analyze`` on a ``[joints]`` file: the sampled checks of its joint loops."""
    from .scenario.joints import format_joint_certificates, joint_certificates, joint_control_scenario_from_dict

    for flag, given in (("--map", args.map), ("--plots", args.plots)):
        if given:
            raise ValueError(f"{flag} is for a single-tendon scenario, not a [joints] file ({args.config})")
    js = joint_control_scenario_from_dict(data, source=str(args.config))
    certs = joint_certificates(js)
    print(json.dumps({"joint_certificates": certs}, indent=2) if args.json else format_joint_certificates(certs))
    return 0


def _joint_file(config):
    """The file's tables if ``config`` is a ``[joints]`` file, else None."""
    if not config:
        return None
    from .params.toml_io import read_toml
    from .scenario.joints import is_joint_file

    data = read_toml(config)
    return data if is_joint_file(data) else None


def _compare_joints(args, config, data, command: str) -> int:
    """``tsmdob compare`` / ``sweep`` on a ``[joints]`` file: its joint loops on the design chain
    and ``--samples`` draws of its uncertainty set (:mod:`tsmdob.sweep.joints`)."""
    import matplotlib.pyplot as plt

    from .outputs import OutputFolder
    from .plots.joints import joint_compare_figure
    from .scenario.joints import joint_control_scenario_from_dict
    from .sweep.joints import format_joint_compare, joint_compare, joint_compare_summary

    for flag, given in (("--step", getattr(args, "step", None)), ("--engine", getattr(args, "engine", None)),
                        ("--scheduler", getattr(args, "scheduler", None)), ("--method", getattr(args, "method", None)),
                        ("--resume", getattr(args, "resume", False))):
        if given:
            raise ValueError(f"{flag} is for a single-tendon scenario, not a [joints] file ({config}): its loops "
                             f"run in the sampled joint loop (solve_ivp per sample)")
    js = joint_control_scenario_from_dict(data, source=str(config))
    names = getattr(args, "controllers", None)
    names = names.split(",") if names else None
    df = joint_compare(js, args.samples, seed=args.seed or 0, controllers=names, workers=args.workers or 1)
    table = joint_compare_summary(df)
    text = format_joint_compare(table, df["sample_id"].nunique())
    print(text)
    with OutputFolder(args.out, overwrite=args.overwrite, command=command) as out:
        df.to_csv(out.path / "runs.csv", index=False)
        table.to_csv(out.path / "summary.csv")
        (out.path / "summary.md").write_text(text + "\n")
        fig = joint_compare_figure(df)
        fig.savefig(out.path / "compare_cdf.png", dpi=110)
        plt.close(fig)
    print(f"wrote {', '.join(sorted(p.name for p in out.files))} to {out.target}")
    return 0


def cmd_export_c(args) -> int:
    """``tsmdob export-c FILE``: the scenario's sampled-data controller as C99 into ``--out``."""
    from .scenario import export_controller_c

    export_controller_c(Path(args.config), Path(args.out), real="float" if args.float else "double",
                        overwrite=args.overwrite)
    return 0


def cmd_export_fmu(args) -> int:
    """``tsmdob export-fmu FILE``: the scenario's sampled-data controller as an FMI 2.0 co-simulation FMU."""
    from .scenario.export import export_fmu

    export_fmu(Path(args.config), Path(args.out), what=args.what, overwrite=args.overwrite)
    return 0


def cmd_pil(args) -> int:
    """``tsmdob pil [FILE]``: the controller on an emulated Cortex-M4F in closed loop with the plant."""
    from .scenario.pil import run_pil

    run_pil(args.config, controller=args.controller, duration_s=args.duration, out_dir=args.out,
            clock_hz=None if args.clock_mhz is None else args.clock_mhz * 1e6,
            cycles_per_instruction=args.cycles_per_instruction,
            overwrite=args.overwrite)
    return 0


def cmd_sweep(args) -> int:
    """``tsmdob sweep``: a Monte Carlo sweep (or ``replay DIR SAMPLE_ID``), with its summary and plots."""
    from . import sweep as sw

    rest = args.rest
    if len(rest) == 1 and (data := _joint_file(rest[0])) is not None:
        return _compare_joints(args, rest[0], data, "sweep")
    if rest and rest[0] == "replay":
        if len(rest) != 3:
            raise ValueError("usage: tsmdob sweep replay DIR SAMPLE_ID")
        sw.replay(Path(rest[1]), int(rest[2]))
        return 0
    if len(rest) > 1:
        raise ValueError(f"tsmdob sweep takes at most one CONFIG.toml, got {rest}")
    from .outputs import OutputFolder
    from .sweep.store import DATA_DIR, has_chunks

    with OutputFolder(args.out, overwrite=args.overwrite, resumable=True, resume=args.resume, keep=has_chunks,
                      command="sweep") as out:
        df = sw.sweep(rest[0] if rest else None, args.samples, out_dir=out, workers=args.workers,
                      seed=args.seed, scheduler=args.scheduler, resume=args.resume, method=args.method,
                      step_s=args.step, engine=args.engine)
        text = sw.summarize(df)
        print(text)
        (out.path / "summary.txt").write_text(text + "\n")
        import matplotlib.pyplot as plt

        cdf, par, paths = sw.sweep_plots(df, out.path)
        plt.close(cdf)
        plt.close(par)
    tops = sorted(p.name for p in out.files if p.parent == out.target)
    chunks = sum(1 for p in out.files if p.parent.name == DATA_DIR)
    print(f"wrote {', '.join(tops)} and {chunks} Parquet chunks in {DATA_DIR}/ to {out.target}")
    return 0


def cmd_compare(args) -> int:
    """``tsmdob compare``: the controllers on the same plants in three tests; table and figures."""
    import matplotlib.pyplot as plt

    from .outputs import OutputFolder
    from .plots.compare import compare_cdf_figure, compare_trace_figure
    from .sweep.compare import SUMMARY_METRICS, compare, compare_summary, compare_traces, format_compare
    from .sweep.store import DATA_DIR, has_chunks

    if (data := _joint_file(args.config)) is not None:
        return _compare_joints(args, args.config, data, "compare")
    names = args.controllers.split(",") if args.controllers is not None else None
    if names is not None and any(not n.strip() for n in names):
        raise ValueError(f"--controllers must name registered controllers, separated by commas (see tsmdob "
                         f"controllers), got {args.controllers!r}")
    with OutputFolder(args.out, overwrite=args.overwrite, resumable=True, resume=args.resume, keep=has_chunks,
                      command="compare") as stage:
        out = stage.path
        df = compare(args.config, names, args.samples, out_dir=stage, workers=args.workers, seed=args.seed,
                     scheduler=args.scheduler, resume=args.resume, step_s=args.step, engine=args.engine)
        table = compare_summary(df)
        text = format_compare(table, df["sample_id"].nunique())
        print(text)
        (out / "summary.md").write_text(text + "\n")
        table.to_csv(out / "summary.csv")
        fig = compare_cdf_figure(df, SUMMARY_METRICS)
        fig.savefig(out / "compare_cdf.png", dpi=110)
        plt.close(fig)
        if not args.no_traces:
            for test, results in compare_traces(args.config, names, seed=args.seed, step_s=args.step,
                                                engine=args.engine).items():
                fig = compare_trace_figure(results, test)
                fig.savefig(out / f"trace_{test}.png", dpi=110)
                plt.close(fig)
    tops = sorted(p.name for p in stage.files if p.parent == stage.target)
    chunks = sum(1 for p in stage.files if p.parent.name == DATA_DIR)
    print(f"wrote {', '.join(tops)} and {chunks} Parquet chunks in {DATA_DIR}/ to {stage.target}")
    return 0


def cmd_design(args) -> int:
    """``tsmdob design``: tune a structure over the uncertainty set; tuned scenario and report."""
    import matplotlib.pyplot as plt

    from .design import design, design_figures, format_design
    from .outputs import OutputFolder

    if (data := _joint_file(args.config)) is not None:
        return _design_joints(args, data)
    from .design.joints import JOINT_STRUCTURES

    if args.structure in JOINT_STRUCTURES:
        raise ValueError(f"--structure {args.structure} is a joint loop: it needs a [joints] file "
                         f"(e.g. docs/examples/wrist_control.toml), got {args.config or 'the paper scenario'}")
    with OutputFolder(args.out, overwrite=args.overwrite, command="design") as out:
        samples = 16 if args.samples is None else args.samples
        res = design(args.config, args.structure, objective=args.objective, samples=samples, seed=args.seed,
                     model=args.model, out_dir=out, maxiter=args.maxiter, popsize=args.popsize,
                     screen_samples=args.screen_samples, verify_samples=args.verify_samples,
                     verify_step_s=args.verify_step, keep_failing=args.keep_failing, weights=args.weights,
                     pareto=True if args.pareto else None)
        print(format_design(res))
        for fig in design_figures(res, out.path).values():
            plt.close(fig)
    for path in out.files:
        print(f"wrote {path}")
    if not res.verified:
        print("design: no candidate passed the verification gate; no tuned.toml was written"
              + (" (the best is kept as unverified.toml, for study only)" if args.keep_failing else
                 " (--keep-failing keeps the best for study)"), file=sys.stderr)
        return 1
    return 0


def _design_joints(args, data) -> int:
    """``tsmdob design`` on a ``[joints]`` file (:mod:`tsmdob.design.joints`): scan the loop's
    speed with its sampled check, verify on ``--verify-samples`` fresh plants, write only a
    design that passed."""
    from .design.joints import JOINT_STRUCTURES, design_joint_loop, format_joint_design, write_joint_design
    from .outputs import OutputFolder
    from .scenario.joints import joint_control_scenario_from_dict

    if args.structure not in JOINT_STRUCTURES:
        raise ValueError(f"--structure must be one of {', '.join(JOINT_STRUCTURES)} for a [joints] file "
                         f"({args.config}), got {args.structure!r}")
    for flag, given in (("--objective", args.objective), ("--model", args.model), ("--maxiter", args.maxiter),
                        ("--popsize", args.popsize), ("--screen-samples", args.screen_samples),
                        ("--verify-step", args.verify_step), ("--weights", args.weights), ("--pareto", args.pareto),
                        ("--keep-failing", args.keep_failing)):
        if given:
            raise ValueError(f"{flag} is for a single-tendon scenario, not a [joints] file ({args.config}): a joint "
                             f"loop's design scans its speed (tsmdob.design.joints)")
    js = joint_control_scenario_from_dict(data, source=str(args.config))
    command = "tsmdob design " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "tsmdob design"
    settings = dict(js.design)  # [joint_control.design]; the command line wins
    if args.samples is not None:
        settings["check_samples"] = args.samples
    if args.verify_samples is not None:
        settings["verify_samples"] = args.verify_samples
    res = design_joint_loop(js, args.structure, seed=args.seed, workers=os.cpu_count() or 1, **settings)
    with OutputFolder(args.out, overwrite=args.overwrite, command="design") as out:
        write_joint_design(res, args.config, out.path, command)
    print(format_joint_design(res, command))
    for path in out.files:
        print(f"wrote {path}")
    if not res.verified:
        print("design: no candidate passed the verification gate; no tuned.toml was written", file=sys.stderr)
        return 1
    return 0


#: the defaults of identify --plan's options (None on the command line: an option given without --plan is refused)
PLAN_DEFAULTS = {"voltage_limit": 12.0, "sample_time": 5e-5, "seed": 0}


def cmd_identify(args) -> int:
    """``tsmdob identify``: fit the model to rig logs, or write an experiment plan (``--plan``)."""
    from . import identify as ident
    from .outputs import OutputFolder, check_file

    base = _params_from(args)
    plan_only = {"--voltage-limit": args.voltage_limit, "--current-limit": args.current_limit,
                 "--duration": args.duration, "--sample-time": args.sample_time, "--seed": args.seed}
    log_only = {"--scenario": args.scenario, "--plots": args.plots, "--resistance": args.resistance,
                "--friction": args.friction or None, "--json": args.json or None}
    if args.plan:
        if args.logs:
            raise ValueError("--plan writes an excitation; give no logs with it")
        given = [k for k, val in log_only.items() if val is not None]
        if given:
            raise ValueError(f"{given[0]} is for identifying from logs; --plan {args.plan} does not use it")
        out = check_file(args.out or f"plan_{args.plan}.csv", option="--out", overwrite=args.overwrite,
                         suffix=".csv")
        plan = ident.plan_excitation(args.plan, base, voltage_limit_V=PLAN_DEFAULTS["voltage_limit"]
                                     if args.voltage_limit is None else args.voltage_limit,
                                     current_limit_A=args.current_limit, duration_s=args.duration,
                                     sample_time_s=PLAN_DEFAULTS["sample_time"] if args.sample_time is None
                                     else args.sample_time,
                                     seed=PLAN_DEFAULTS["seed"] if args.seed is None else args.seed)
        ident.write_log(plan, out, overwrite=args.overwrite)
        print(f"wrote {out} ({plan.time.size} samples, {plan.duration_s:g} s, peak {plan['voltage_V'].max():.4g} V)")
        return 0
    if not args.logs:
        raise ValueError("tsmdob identify needs at least one LOG.csv (or --plan KIND)")
    given = [k for k, val in plan_only.items() if val is not None]
    if given:
        raise ValueError(f"{given[0]} is for writing an excitation (--plan KIND); identifying from logs does not use "
                         f"it, got {given[0]} {plan_only[given[0]]}")
    out = check_file(args.out, option="--out", overwrite=args.overwrite, suffix=".toml") if args.out else None
    scen = check_file(args.scenario, option="--scenario", overwrite=args.overwrite, suffix=".toml") \
        if args.scenario else None
    plots = OutputFolder(args.plots, option="--plots", overwrite=args.overwrite, command="identify --plots") \
        if args.plots else None
    with plots if plots is not None else contextlib.nullcontext():  # --plots checked before the fit
        return _identify(args, ident, base, out, scen, plots)


def _identify(args, ident, base, out, scen, plots) -> int:
    from . import params as P
    from .outputs import write_file

    logs = [ident.read_log(p) for p in args.logs]
    res = ident.identify(logs, base, resistance_ohm=args.resistance, confidence=args.confidence,
                         friction=args.friction, model=args.model)
    params, mapped = ident.identified_params(res, base, model=args.model)
    data = res.to_dict()
    data["model"] = args.model
    data["fields_from_fit"] = mapped
    if scen is not None:
        box = ident.identified_box(res, params, model=args.model)
        data["uncertainty"] = {k: list(b) for k, b in box.items()}
    if out is not None:
        write_file(out, P.dumps_toml(P.params_to_dict(params), header=(
            f"tsmdob identify: {', '.join(args.logs)} on the base {base.name}\n"
            f"fields from the fit: {', '.join(mapped) or 'none'}\nSI units; see field names")),
            option="--out", overwrite=args.overwrite)
    if scen is not None:
        write_file(scen, P.dumps_toml({**P.params_to_dict(params), "uncertainty": data["uncertainty"]}, header=(
            f"tsmdob identify: the identified plant and the uncertainty box over {len(logs)} log(s)\n"
            f"[uncertainty] is what tsmdob analyze and tsmdob sweep vary")), option="--scenario",
            overwrite=args.overwrite)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(f"identified from {len(logs)} log(s) ({100 * res.confidence:g} % intervals):")
        for key, e in res.pooled().items():
            print(f"  {key:<30s} {e.value:>12.6g}  [{e.lower:.6g}, {e.upper:.6g}] {e.unit}")
        for src, rms in data["rms_residual"].items():
            print(f"  rms residual {src}: " + ", ".join(f"{k} {x:.4g}" for k, x in rms.items()))
        for field, why in mapped.items():
            print(f"  {field} <- {why}")
    where = sys.stderr if args.json else sys.stdout
    for path in (out, scen):
        if path is not None:
            print(f"wrote {path}", file=where)
    if args.plots:
        import matplotlib.pyplot as plt

        from .plots.identify import identification_figure

        fig = identification_figure(res, logs)
        fig.savefig(plots.path / "identify.png", dpi=120)
        plt.close(fig)
        print(f"wrote {plots.target / 'identify.png'}", file=where)
    return 0


DESCRIPTION = """tsmdob: force control of tendon-sheath mechanisms (C. Lee, Actuators 14 (2025) 320
and beyond). Simulate the motor-driven tendon through its sheath (capstan friction,
hysteresis, stretch) under PI, the paper's PI+DOB or your own controller; certify the
linear design (Theorem 1) and predict the limit cycles it misses; sweep the uncertainty
set; export the sampled-data controller as C99.

Start with:  tsmdob reproduce        (the paper's Figure 4, written to tsmdob-reproduce/)
             tsmdob analyze          (Theorem 1 and the limit cycle of the paper's design)
             tsmdob config show lee2025-real > my.toml; edit; tsmdob simulate my.toml"""

SCENARIO_HELP = ("scenario TOML: parameter sections (or simulation.plant = PRESET), [simulation], [reference], "
                 "optional [nominal], [disturbance], [sampling], [analysis]; every table and key: "
                 "tsmdob config format")


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults shown (where there is one to show), descriptions kept as written."""

    def _get_help_string(self, action):
        if action.default in (None, False) or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def add_engine_arguments(sp, default_engine: str):
    """``--step`` and ``--engine`` of a many-plant command whose path defaults to ``default_engine``."""
    from .sim.paths import DEFAULT_ENGINE_STEPS, ENGINES

    steps = ", ".join(f"{name} {DEFAULT_ENGINE_STEPS[name]:g}" for name in ENGINES)
    sp.add_argument("--step", type=float, default=None,
                    help=f"engine step in s, the smallest one for --engine adaptive (default: sweep.step_s, else "
                    f"the path's: {steps})")
    sp.add_argument("--engine", choices=list(ENGINES), default=None,
                    help="engine path: the full plant with adaptive steps, the full plant at a fixed step, or the "
                    f"reduced plant (default: the [sweep] table's, else {default_engine}; the run prints the path "
                    "and its measured accuracy)")


def add_overwrite_argument(sp):
    """``--overwrite``: replace another run's outputs (a folder tsmdob wrote, or an output file)."""
    sp.add_argument("--overwrite", action="store_true",
                    help="replace the outputs of another run there (without it a folder or file that holds them is "
                    "refused; a folder is cleared first, and only if tsmdob wrote it)")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``argparse`` parser of every command, with help text and defaults.

    With ``command`` (a name, or ``""`` for none), only that command gets its options (and
    imports what their defaults need); the others keep their name and one-line help. :func:`main` passes the command it
    was given, so ``tsmdob --help`` imports none of the numerics."""
    from . import __version__

    ap = argparse.ArgumentParser(prog="tsmdob", description=DESCRIPTION, formatter_class=_Formatter)
    ap.add_argument("--version", action="version", version=f"tsmdob {__version__}")

    def full(name: str) -> bool:
        return command is None or command == name

    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def cmd(name, help_, func, description=None):
        sp = sub.add_parser(name, help=help_, description=description or help_, formatter_class=_Formatter)
        sp.set_defaults(func=func)
        return sp

    cmd("presets", "list the built-in parameter sets", cmd_presets)
    cmd("models", "list the plant models (simulation.coupling)", cmd_models)
    cmd("controllers", "list the registered controllers (simulation.controller)", cmd_controllers)

    sp = sub.add_parser("config", help="configuration files", description="configuration files",
                        formatter_class=_Formatter)
    csub = sp.add_subparsers(dest="config_command", required=True, metavar="SUBCOMMAND")
    cs = csub.add_parser("show", help="print a preset's parameter sections (a parameter file; 'tsmdob scenario "
                         "new' writes a complete scenario)", formatter_class=_Formatter)
    cs.set_defaults(func=cmd_config_show)
    cf = csub.add_parser("format", help="print the scenario file format: every table and key, with defaults "
                         "(Markdown)", formatter_class=_Formatter)
    cf.set_defaults(func=cmd_config_format)
    if full("config"):
        from .params import PRESETS

        cs.description = (f"print a preset's parameter sections as TOML (a parameter file, for --config and "
                          f"[nominal]; tsmdob scenario new writes a complete scenario); presets: {', '.join(PRESETS)}")
        cs.add_argument("name", choices=list(PRESETS), help="the preset to print")

    sp = sub.add_parser("scenario", help="scenario files", description="scenario files", formatter_class=_Formatter)
    ssub = sp.add_subparsers(dest="scenario_command", required=True, metavar="SUBCOMMAND",
                             help="new: write a complete scenario file")
    sn = ssub.add_parser("new", help="write a complete, commented scenario file to start from",
                         description="write a complete scenario file: a preset's parameter sections, [simulation] "
                         "(PI and PI+DOB designed on the nominal preset) and [reference] (the paper's), the optional "
                         "tables as comments", formatter_class=_Formatter)
    sn.set_defaults(func=cmd_scenario_new)
    if full("scenario"):
        from .params import PRESETS

        sn.add_argument("--out", default="scenario.toml", help="the file to write ('-': standard output)")
        sn.add_argument("--plant", choices=list(PRESETS), default="lee2025-real", help="the plant's preset")
        sn.add_argument("--nominal", choices=list(PRESETS), default="lee2025-nominal",
                        help="the preset the controllers are designed on")
        add_overwrite_argument(sn)

    sp = cmd("model", "closed-form quantities of a parameter set (lambda, k_e, xi_B, P(s))", cmd_model)
    if full("model"):
        g = sp.add_mutually_exclusive_group()
        g.add_argument("--preset", help="preset name (default lee2025-real)")
        g.add_argument("config", nargs="?", help="parameter or scenario TOML file (its plant)")
        sp.add_argument("--json", action="store_true", help="print JSON instead of text")

    sp = cmd("reproduce", "the paper's Figure 4: PI against PI+DOB on the built-in parameters", cmd_reproduce)
    if full("reproduce"):
        sp.add_argument("--out", default="tsmdob-reproduce", help="output folder (CSVs, metrics.json, figure4.png)")
        add_overwrite_argument(sp)

    sp = cmd("analyze", "Theorem 1 verdicts over the uncertainty set, tau*, and the predicted limit cycle",
             cmd_analyze)
    if full("analyze"):
        sp.add_argument("config", nargs="?", help=SCENARIO_HELP + " (default: the paper's presets); or a joint "
                        "chain's file ([joints], e.g. docs/examples/wrist_control.toml): the sampled checks of "
                        "its joint loops")
        sp.add_argument("--json", action="store_true", help="print the verdicts and predictions as JSON")
        sp.add_argument("--plots", metavar="DIR", help="write Bode and root-locus PNGs here")
        sp.add_argument("--linear-only", action="store_true",
                        help="only Theorem 1's linear verdicts, no limit-cycle prediction")
        sp.add_argument("--map", nargs=2, metavar=("PARAM1", "PARAM2"),
                        help="limit-cycle map over two parameters (e.g. q_time_constant_s integral_gain_V_per_Ns)")
        sp.add_argument("--grid", type=int, default=7, help="grid points per map parameter")
        sp.add_argument("--span", nargs=2, type=float, default=(0.3, 3.0), metavar=("LOW", "HIGH"),
                        help="map range as factors of the scenario's values")
        sp.add_argument("--out", default="tsmdob-map", help="output folder of --map")
        sp.add_argument("--workers", type=int, default=None, help="processes for --map (default: all cores)")
        add_overwrite_argument(sp)

    sp = cmd("sweep", "Monte Carlo sweep of the scenario's controllers over the uncertainty set; "
             "'tsmdob sweep replay DIR SAMPLE_ID' re-runs one sample", cmd_sweep)
    if full("sweep"):
        sp.add_argument("rest", nargs="*", metavar="CONFIG.toml | replay DIR SAMPLE_ID",
                        help="a scenario TOML (with an optional [sweep] table), or replay DIR SAMPLE_ID")
        sp.add_argument("--samples", type=int, default=200, help="number of plants drawn from the uncertainty set")
        sp.add_argument("--workers", type=int, default=None, help="processes (1: serial; default: all cores)")
        sp.add_argument("--seed", type=int, default=0, help="root seed of the draws (same seed, same plants)")
        sp.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
        sp.add_argument("--out", default="tsmdob-sweep", help="output folder (Parquet chunks, summary, plots)")
        sp.add_argument("--resume", action="store_true",
                        help="finish the sweep in --out (or the unfinished one kept beside it), skipping done chunks")
        add_overwrite_argument(sp)
        sp.add_argument("--method", choices=["uniform", "lhs"], default=None,
                        help="sampling: uniform or Latin hypercube (default: the [sweep] table's, else uniform)")
        add_engine_arguments(sp, "adaptive")

    sp = cmd("compare", "every named controller on the same sampled plants in three tests (tracking, an "
             "input-disturbance step, sensor noise): table, CDFs and traces", cmd_compare)
    if full("compare"):
        sp.add_argument("config", nargs="?", help=SCENARIO_HELP + "; optional [compare] and [sweep] tables "
                        "(default: the paper's scenario)")
        sp.add_argument("--controllers", help="comma-separated registered names (default: all but open_loop; "
                        "see tsmdob controllers)")
        sp.add_argument("--samples", type=int, default=200, help="number of plants drawn from the uncertainty set")
        sp.add_argument("--workers", type=int, default=None, help="processes (1: serial; default: all cores)")
        sp.add_argument("--seed", type=int, default=0, help="root seed of the plants and the noise")
        from .sweep.compare import COMPARE_ENGINE

        add_engine_arguments(sp, COMPARE_ENGINE)
        sp.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
        sp.add_argument("--out", default="tsmdob-compare", help="output folder (Parquet chunks, summary, figures)")
        sp.add_argument("--resume", action="store_true", help="finish a comparison in --out, skipping done chunks")
        sp.add_argument("--no-traces", action="store_true", help="skip the trace figures on the scenario's plant")
        add_overwrite_argument(sp)

    sp = cmd("design", "tune a controller structure over the uncertainty set: certified on the whole box, no "
             "limit cycle, within the drive's limits; writes the tuned scenario and a report", cmd_design)
    if full("design"):
        from .design.tune import DESIGN_DEFAULTS, STRUCTURES
        from .robust.certify import DESIGN_MODELS

        sp.add_argument("config", nargs="?", help=SCENARIO_HELP + "; optional [design], [compare] and [sweep] "
                        "tables (default: the paper's scenario)")
        from .design.joints import JOINT_STRUCTURES

        sp.add_argument("--structure", required=True, choices=[*STRUCTURES, *JOINT_STRUCTURES],
                        help="the structure to tune (a joint loop for a [joints] file)")
        sp.add_argument("--objective", choices=["rms", "worst"], default=None,
                        help="median or worst rms tracking error over the plants (default "
                        f"{DESIGN_DEFAULTS['objective']})")
        sp.add_argument("--model", choices=list(DESIGN_MODELS), default=None,
                        help="design model of the certificate (default: first_order, or dynamic for a structure that "
                             "reads the motor)")
        sp.add_argument("--samples", type=int, default=None, help="plants drawn from the uncertainty set (default "
                        "16; a [joints] file: the sampled check's draws beyond the box's vertices, default 500)")
        sp.add_argument("--seed", type=int, default=0, help="seed of the plants and of the optimiser")
        sp.add_argument("--maxiter", type=int, default=None,
                        help=f"differential-evolution generations (default {DESIGN_DEFAULTS['maxiter']})")
        sp.add_argument("--popsize", type=int, default=None,
                        help=f"population per parameter (default {DESIGN_DEFAULTS['popsize']})")
        sp.add_argument("--screen-samples", type=int, default=None,
                        help="more plants each new best must run on the full plant without diverging (default "
                        f"{DESIGN_DEFAULTS['screen_samples']})")
        sp.add_argument("--verify-samples", type=int, default=None,
                        help="plants of the verification gate, drawn apart from the search set (default "
                        f"{DESIGN_DEFAULTS['verify_samples']})")
        sp.add_argument("--verify-step", type=float, default=None,
                        help="the gate's first full-plant step in s, halved until the design's metrics converge "
                        f"(default {DESIGN_DEFAULTS['verify_step_s']:g})")
        sp.add_argument("--weights", default=None, metavar="OBJ=W,...",
                        help="weights of the score: tracking (1/N), disturbance (1/N), noise (1/V), limit_cycle "
                        "(1/N), e.g. tracking=1,disturbance=0.5 (default: the [design] weight_* keys, tracking=1)")
        sp.add_argument("--pareto", action="store_true",
                        help="also verify the search's Pareto front in tracking, disturbance and noise; writes "
                        "pareto.csv and pareto.png")
        sp.add_argument("--keep-failing", action="store_true",
                        help="when no design passes the gate, write the best as unverified.toml, for study "
                        "(the command still exits 1)")
        sp.add_argument("--out", default="tsmdob-design", help="output folder (tuned.toml, report, figures)")
        add_overwrite_argument(sp)

    sp = cmd("identify", "fit the first-order model (17), the capstan parameters (Appendix A) and their "
             "uncertainty to rig logs; or, with --plan, write an excitation to run on the rig", cmd_identify)
    if full("identify"):
        sp.add_argument("logs", nargs="*", metavar="LOG.csv",
                        help="rig logs: CSV with time_s and any of voltage_V, current_A, force_N, tension_in_N, "
                             "tension_out_N, motor_angle_rad, proximal_displacement_m (tsmdob/identify/log.py)")
        g = sp.add_mutually_exclusive_group()
        g.add_argument("--preset",
                       help="base parameter set: the fields the logs do not determine (default lee2025-real)")
        g.add_argument("--config", help="base parameter TOML file instead of a preset")
        sp.add_argument("--model", choices=["compliance_aware", "first_order"], default="compliance_aware",
                        help="how the fitted alpha_1 maps onto motor.inductance_H: alpha_1 - L_s (the stall plant then "
                             "has the measured time constant) or alpha_1 as is (the paper's (17))")
        sp.add_argument("--resistance", type=float, default=None,
                        help="R_a in ohm that alpha_0 is fixed to (default: the base's)")
        sp.add_argument("--confidence", type=float, default=0.95, help="confidence level of the intervals")
        sp.add_argument("--friction", action="store_true",
                        help="also fit the Dahl stiffness sigma (from the plateaus after the reversals of a "
                             "pull-release log with voltage_V; some 30 simulations of the log; it needs lambda and "
                             "the drive's gain right to well under 1 %%, see the README)")
        sp.add_argument("--out", default=None,
                        help="write the identified parameter TOML here (with --plan: the plan CSV, default "
                             "plan_KIND.csv)")
        sp.add_argument("--scenario", default=None,
                        help="also write a scenario TOML: the identified plant and an [uncertainty] box over the logs "
                             "(for tsmdob analyze and tsmdob sweep)")
        sp.add_argument("--json", action="store_true", help="print the values, intervals, box and residuals as JSON")
        sp.add_argument("--plots", metavar="DIR", help="write identify.png (measured against fitted) here")
        sp.add_argument("--plan", choices=["chirp", "prbs", "staircase", "pull_release"], default=None,
                        help="write an excitation (time_s, voltage_V) instead of identifying")
        sp.add_argument("--voltage-limit", type=float, default=None,
                        help=f"--plan: the amplifier's voltage limit, V (default {PLAN_DEFAULTS['voltage_limit']:g})")
        sp.add_argument("--current-limit", type=float, default=None,
                        help="--plan: current limit in A (default: the motor's continuous current)")
        sp.add_argument("--duration", type=float, default=None, help="--plan: length in s (default: per kind)")
        sp.add_argument("--sample-time", type=float, default=None,
                        help=f"--plan: the DAQ's sample time, s (default {PLAN_DEFAULTS['sample_time']:g})")
        sp.add_argument("--seed", type=int, default=None,
                        help=f"--plan: seed of prbs and staircase (default {PLAN_DEFAULTS['seed']})")
        add_overwrite_argument(sp)

    sp = cmd("export-c", "write the sampled-data controller (or a [joints] file's joint loops) as C99", cmd_export_c)
    if full("export-c"):
        sp.add_argument("config", help=SCENARIO_HELP + "; its [sampling] table sets T_s, method and limits; or a "
                        "joint chain's file ([joints], e.g. docs/examples/wrist_control.toml): one folder per "
                        "joint loop")
        sp.add_argument("--out", required=True, help="output folder")
        sp.add_argument("--float", action="store_true", help="single precision (default double)")
        add_overwrite_argument(sp)

    sp = cmd("export-fmu", "write the sampled-data controller, or the plant, as an FMI 2.0 co-simulation FMU "
             "(sources and a Linux x86-64 binary)", cmd_export_fmu)
    if full("export-fmu"):
        sp.add_argument("config", help=SCENARIO_HELP + "; its [sampling] table sets T_s, method and limits")
        sp.add_argument("--what", choices=("controller", "plant"), default="controller",
                        help="controller (default): one tsmdob_<controller>.fmu per controller; plant: "
                        "tsmdob_plant.fmu, the segment plant at the fixed simulation.step_s")
        sp.add_argument("--out", required=True, help="output folder")
        add_overwrite_argument(sp)

    sp = cmd("pil", "processor-in-the-loop: the float C controller on an emulated Cortex-M4F (QEMU mps2-an386) "
             "in closed loop with the plant, against the Python controller", cmd_pil)
    if full("pil"):
        from .scenario.pil import DEFAULT_CLOCK_HZ, DEFAULT_CYCLES_PER_INSTRUCTION

        sp.add_argument("config", nargs="?", default=None,
                        help=SCENARIO_HELP + "; default: the reproduce scenario. Its [sampling] table sets T_s "
                        "(default 10 kHz, ZOH)")
        sp.add_argument("--controller", default=None, help="a registered exportable controller to run instead of "
                        "the scenario's (pi, pi_dob, p_dob, ...)")
        sp.add_argument("--duration", type=float, default=None, help="simulated time, s (default: the scenario's)")
        sp.add_argument("--out", default=None, help="output folder for pil.json, the per-sample CSVs and the firmware "
                        "(default: write nothing)")
        sp.add_argument("--clock-mhz", type=float, default=None,
                        help=f"the processor clock the instruction budget is stated at, MHz (default: the scenario's "
                        f"pil.clock_mhz, else {DEFAULT_CLOCK_HZ / 1e6:g})")
        sp.add_argument("--cycles-per-instruction", type=float, default=None,
                        help="cycles assumed per executed instruction for the budget, QEMU counting instructions "
                        "(default: the scenario's pil.cycles_per_instruction, else "
                        f"{DEFAULT_CYCLES_PER_INSTRUCTION:g})")
        add_overwrite_argument(sp)

    sp = cmd("simulate", "simulate a scenario from a TOML file", cmd_simulate)
    if full("simulate"):
        sp.add_argument("config", help=SCENARIO_HELP + "; or a joint chain's file ([joints] and [joint_control], "
                        "e.g. docs/examples/wrist_control.toml): its joint loops")
        sp.add_argument("--out", default="tsmdob-simulate", help="output folder")
        add_overwrite_argument(sp)

    return ap


def main(argv: list[str] | None = None) -> int:
    """The console script: parse ``argv``, run the command, and turn expected errors into one line on
    stderr (exit 2; 130 on Ctrl-C). Returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # the command's name, or "" for none (``tsmdob --help``): only that command's options are built
    command = next((a for a in argv if not a.startswith("-")), "")
    args = build_parser(command).parse_args(argv)
    # the commands only write image files: draw with Agg unless the user chose a backend
    # (before matplotlib is imported; the library itself never selects one)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("tsmdob: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if not _expected(exc):
            raise
        print(f"tsmdob: error: {exc}", file=sys.stderr)
        return 2


def _expected(exc: Exception) -> bool:
    """An error the commands report in one line: bad input, a file problem, a missing extra, or a
    diverging simulation (a SimulationError can come only from an imported ``tsmdob.sim``)."""
    if isinstance(exc, (ValueError, OSError, ImportError)):
        return True
    result = sys.modules.get("tsmdob.sim.result")
    return result is not None and isinstance(exc, result.SimulationError)


if __name__ == "__main__":
    raise SystemExit(main())
