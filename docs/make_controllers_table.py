"""The README's "Controllers that work" table: Table 4's PI, the paper's PI+DOB, the
field's compensators and the tuned designs of ``tsmdob design`` on the same plants of the
default uncertainty set (common random numbers), in the three tests of ``tsmdob compare``.

    python docs/make_controllers_table.py DESIGNS_DIR [--samples 200] [--dynamic-samples 50]
    python docs/make_controllers_table.py DESIGNS_DIR --step 1e-6 --only "tuned PI,tuned P+DOB"

DESIGNS_DIR holds the ``tsmdob design`` output folders (``pi``, ``p_dob``, ``pi_dob`` on
the paper's scenario; ``dyn`` on the dynamic coupling); each folder's ``tuned.toml`` is
loaded, or its ``withdrawn.toml`` (a design made before the gate that fails it, kept as
the record of its row). Writes docs/controllers_table.md and docs/controllers_cdf.png. With ``--only``
(row labels, comma-separated) it runs just those stall-coupling rows on the same plants
(the draws depend only on the seed and the count) and prints their lines, for a table
whose other rows have not changed; it writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from tsmdob.scenario import load_scenario, paper_scenario
from tsmdob.sim.controllers import controller_label
from tsmdob.sweep.compare import compare_settings, evaluate_controller, noise_seed
from tsmdob.sweep.runner import SWEEP_DEFAULTS, sweep_spec
from tsmdob.sweep.sampling import draw_samples, sample_plant
from tsmdob.sweep.summary import finite_stats

HERE = Path(__file__).parent
#: the full plant at 10 us (the published table): 0.5 % of a 2 us run's rms error for Table 4's
#: controllers, but optimistic for the tuned P+DOB (README, "A correction"); --step 1e-6 to redo
STEP_S = 1e-5


def rows_for(label, scn, name, plants, settings, nseed, step_s):
    t0 = time.perf_counter()
    ev = evaluate_controller(scn, scn.controllers()[name], plants, settings,
                             engine={"coupling": scn.coupling, "step_s": step_s}, noise_seed=nseed)
    out = {"label": label, "wall_s": time.perf_counter() - t0}
    out["diverged"] = int(sum(int(np.sum(ev[t][0] != 0)) for t in ev))
    for test, (_, _, m) in ev.items():
        for k, a in m.items():
            out[f"{test}.{k}"] = a
    print(f"{label}: {out['wall_s']:.0f} s, diverged {out['diverged']}", flush=True)
    return out


COLS = (("tracking.rms_error_N", "rms error [N]"), ("tracking.max_error_N", "max error [N]"),
        ("disturbance.limit_cycle_amplitude_N", "limit cycle at the hold [N]"),
        ("disturbance.peak_deviation_N", "peak deviation after d [N]"), ("noise.voltage_noise_V", "voltage noise [V]"))


def table(rows, samples, title):
    lines = [f"**{title}** ({samples} plants; median / p95 / worst)", "",
             "| controller | " + " | ".join(h for _, h in COLS) + " | diverged |", "|---" * (len(COLS) + 2) + "|"]
    for r in rows:
        cells = [" / ".join(f"{x:.3g}" for x in finite_stats(r[k])) for k, _ in COLS]
        lines.append(f"| {r['label']} | " + " | ".join(cells) + f" | {r['diverged']} |")
    return "\n".join(lines)


def plants_of(scn, samples):
    spec = sweep_spec(scn, dict(SWEEP_DEFAULTS), samples, 0, engine="fixed")
    return [sample_plant(scn.params, v) for _, v, _ in draw_samples(spec, range(samples))], noise_seed(spec)


def design_file(folder):
    """(the folder's tuned.toml, ""), or (its withdrawn.toml, a row-label note), or (None, "")."""
    for name, note in (("tuned.toml", ""), ("withdrawn.toml", " (before the gate, withdrawn)")):
        if (folder / name).exists():
            return folder / name, note
    return None, ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("designs")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--dynamic-samples", type=int, default=50)
    ap.add_argument("--step", type=float, default=STEP_S, help="the full plant's fixed step, s")
    ap.add_argument("--only", default=None, help="comma-separated row labels: run and print just these")
    args = ap.parse_args()
    step = args.step
    d = Path(args.designs)
    base = paper_scenario()
    settings = compare_settings({}, base)
    plants, nseed = plants_of(base, args.samples)
    runs = [(("Table 4 " if name in ("pi", "pi_dob") else "") + controller_label(name),
             base.replace_controller((name,)), name)
            for name in ("pi", "pi_dob", "p_dob", "pi_capstan_ff", "pi_hysteresis_ff")]
    for folder in ("pi", "pi_dob", "p_dob"):
        f, note = design_file(d / folder)
        if f is not None:
            s = load_scenario(f)
            runs.append((f"tuned {controller_label(s.controller_names[0])}{note}", s, s.controller_names[0]))
    if args.only is not None:
        wanted = [w.strip() for w in args.only.split(",")]
        unknown = sorted(set(wanted) - {label for label, _, _ in runs})
        if unknown:
            raise SystemExit(f"--only: no row {unknown}; the rows: {[label for label, _, _ in runs]}")
        runs = [r for r in runs if r[0] in wanted]
    rows = [rows_for(label, scn, name, plants, settings, nseed, step) for label, scn, name in runs]
    text = [table(rows, args.samples, f"Stall coupling (the paper's model), full segment plant at {step * 1e6:g} us")]
    if args.only is not None:
        print(text[0])
        return
    f, note = design_file(d / "dyn")
    if f is not None:
        s = load_scenario(f)
        dplants, dseed = plants_of(s, args.dynamic_samples)
        drows = [rows_for("Table 4 PI", dataclasses.replace(s, controller=("pi",), params=s.params.replace(
            controller=base.params.controller)), "pi", dplants, settings, dseed, s.step_s),
                 rows_for(f"tuned {controller_label(s.controller_names[0])} (dynamic P_n, Q of relative degree 3)"
                          f"{note}",
                          s, s.controller_names[0], dplants, settings, dseed, s.step_s)]
        text.append(table(drows, args.dynamic_samples, f"Dynamic coupling (motor inertia kept), at {s.step_s:g} s"))
    (HERE / "controllers_table.md").write_text("\n\n".join(text) + "\n")
    print("\n\n".join(text))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    for ax, (key, head) in zip(axes, (COLS[0], COLS[2], COLS[3]), strict=True):
        for r in rows:
            x = np.sort(np.asarray(r[key], float)[np.isfinite(r[key])])
            ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=r["label"])
        ax.set_xscale("log")
        ax.set_xlabel(head)
        ax.grid(True, which="both", lw=0.3)
    axes[0].set_ylabel("fraction of plants")
    axes[-1].legend(fontsize="x-small")
    fig.suptitle(f"{args.samples} plants of the default uncertainty set, stall coupling", fontsize="small")
    fig.tight_layout()
    fig.savefig(HERE / "controllers_cdf.png", dpi=110)


if __name__ == "__main__":
    main()
