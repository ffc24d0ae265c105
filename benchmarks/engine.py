"""Engine benchmark: tsmdob's trapezoidal engine against scipy's stiff solvers and an
explicit RK4 kernel, on the reproduce scenario (f = 20, PI+DOB, paper_demo_reference).

    python benchmarks/engine.py            # full table (about 15 minutes)
    python benchmarks/engine.py --quick    # shorter windows, for a smoke run
    python benchmarks/engine.py --accuracy-only  # PI+DOB's error columns alone
                                                 # (no peers, no timing: valid on a busy machine)

Single runs use one core in this process. The reduced plants (``coupling="stall_reduced"``,
pure play, and ``coupling="stall_dahl_reduced"``, massless segments with their Dahl states)
are measured against the same full-plant reference. Accuracy is measured against a converged
reference (tsmdob at 0.125 us): pointwise max |F_ext error| over the first 0.1 s (the
ramp, before the PI+DOB limit cycle sets in), and, over t >= 0.3 s where the run has
settled into its limit cycle, the error of that oscillation's amplitude (in N and %
of the peak force) and frequency. scipy's solvers take minutes per simulated
millisecond-window at this stiffness, so they are timed on a short window and their
cost is reported per simulated second (wall / window), compared pointwise on it.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import tsmdob
from tsmdob.plant import plant_model
from tsmdob.robust import PhysicalUncertainty
from tsmdob.sim import PI, PIDOB, as_state_space, paper_demo_reference, simulate, simulate_batch
from tsmdob.sim.ivp import simulate_ivp
from tsmdob.sim.metrics import limit_cycle
from tsmdob.sim.peers import rk4_force

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
CTRL = PIDOB.from_params(NOM)
REF = paper_demo_reference()
DT_OUT = 1e-5
DAHL_50US = dict(coupling="stall_dahl_reduced", step_s=5e-5)  # the Dahl reduced plant at its default step


def oscillation(t, F, r, t0=0.3):
    """Limit-cycle amplitude and frequency of F - r over t >= t0 (the library's metric)."""
    return limit_cycle(t, F - r, tail_fraction=float(np.mean(t >= t0)))


def errors(t, F, ref_t, ref_F, peak, window=0.1):
    """max |F - F_ref| over t <= window, the reference interpolated to the run's times."""
    m = t <= window
    return float(np.max(np.abs(F[m] - np.interp(t[m], ref_t, ref_F))))


def fmt_row(cols, widths):
    return "  ".join(f"{c:>{w}}" if i else f"{c:<{w}}" for i, (c, w) in enumerate(zip(cols, widths, strict=True)))


def fresh_process_times():
    """JIT compile time (empty cache) and start-up with a warm cache, in new processes."""
    code = ("import time; t0 = time.perf_counter(); import tsmdob; from tsmdob.sim import simulate, PIDOB; "
            "p = tsmdob.load_preset('lee2025-real'); n = tsmdob.load_preset('lee2025-nominal'); "
            "t1 = time.perf_counter(); simulate(p, PIDOB.from_params(n), 5.0, 1e-4); "
            "t2 = time.perf_counter(); print(t1 - t0, t2 - t1)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = []
        for _ in range(2):
            o = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            out.append([float(x) for x in o.stdout.split()])
    return out  # [[import, first run cold], [import, first run warm]]


def scenario_table(label, ctrl_obj, metric, T, ivp_window, accuracy_only=False):
    t0 = time.perf_counter()
    ref = simulate(REAL, ctrl_obj, REF, T, step_s=1.25e-7, output_dt_s=DT_OUT)
    print(f"\n== {label} on the reproduce scenario, {T} s; reference: tsmdob at 0.125 us "
          f"({time.perf_counter() - t0:.1f} s)")
    peak = float(np.max(np.abs(ref.force)))
    ref_amp, ref_freq = oscillation(ref.time, ref.force, ref.reference)
    if metric == "limit cycle":
        print(f"peak force {peak:.3f} N; limit cycle {ref_amp:.4f} N at {ref_freq:.2f} Hz; errors = the limit "
              "cycle's amplitude and frequency errors in % of their own values (pointwise phase drift is not an "
              "error here; rms % beside)")
    else:
        print(f"peak force {peak:.3f} N; errors = rms and max |F_ext - reference| over the whole run, in % of the "
              "peak force")
    rows = []

    def err_of(t, F):
        """(error 1 %, error 2 %, rms %): PI+DOB amplitude and frequency; PI rms and max."""
        d = F - np.interp(t, ref.time, ref.force)
        rms = 100 * float(np.sqrt(np.mean(d**2))) / peak
        if metric == "limit cycle":
            a, fq = oscillation(t, F, REF(t))
            return 100 * abs(a - ref_amp) / ref_amp, 100 * abs(fq - ref_freq) / ref_freq, rms
        return rms, 100 * float(np.max(np.abs(d))) / peak, rms

    def timed(kw, name, T_run=T):
        simulate(REAL, ctrl_obj, REF, 2e-3, **kw)  # compile
        res = simulate(REAL, ctrl_obj, REF, T_run, output_dt_s=DT_OUT, **kw)
        steps = res.meta["steps"]
        rows.append((name, res.meta["wall_time_s"] / T_run, *err_of(res.time, res.force),
                     f"{steps / T_run:.3g}/s, {res.meta['newton_iterations_mean']:.2f} it"))

    for h in (1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 1e-4, 2.5e-4, 5e-4):
        timed(dict(step_s=h), f"tsmdob fixed h={h * 1e6:g}us" + (" (default)" if h == 1e-6 else ""))
    for tol in (1e-3, 3e-3, 1e-2, 3e-2):
        timed(dict(adaptive=True, error_tol_N=tol), f"tsmdob adaptive tol={tol:g} N (1-512 us)")
    for h in (1e-4, 2e-4, 2.5e-4, 5e-4):  # the reduced plant: massless segments, pure-play friction
        timed(dict(coupling="stall_reduced", step_s=h), f"reduced plant h={h * 1e6:g}us")
    for h in (1e-5, 5e-5, 1e-4, 2e-4):  # the Dahl reduced plant: massless segments, Dahl states kept
        timed(dict(coupling="stall_dahl_reduced", step_s=h), f"Dahl reduced plant h={h * 1e6:g}us")
    e1, e2 = ("amp err %", "freq err %") if metric == "limit cycle" else ("rms err %", "max err %")
    if accuracy_only:
        print(fmt_row(["engine", e1, e2, "rms err %"], (42, 10, 10, 10)))
        for name, _, a, b, rms, _ in rows:
            print(fmt_row([name, f"{a:.2f}", f"{b:.2f}", f"{rms:.2f}"], (42, 10, 10, 10)))
        return
    model = plant_model(REAL)
    ctrl = as_state_space(ctrl_obj, REAL)
    for h in (2e-6, 1e-6, 7e-7, 5e-7, 4e-7, 3e-7, 2e-7, 1e-7, 5e-8):
        try:
            rk4_force(model, ctrl, REF, 1e-3, h, DT_OUT)
            t0 = time.perf_counter()
            t_rk, F_rk = rk4_force(model, ctrl, REF, T, h, DT_OUT)  # stable over the whole run?
            wall = time.perf_counter() - t0
        except RuntimeError:
            continue
        rows.append((f"RK4 numba h={h * 1e9:g}ns (largest stable)", wall / T, *err_of(t_rk, F_rk), ""))
        break
    for method in ("BDF", "Radau"):
        t0 = time.perf_counter()
        iv = simulate_ivp(REAL, ctrl_obj, REF, ivp_window, method=method, rtol=1e-6, atol=1e-8,
                          output_dt_s=DT_OUT)
        wall = time.perf_counter() - t0
        e = errors(iv.time, iv.force, ref.time, ref.force, peak, window=ivp_window)
        rows.append((f"solve_ivp {method} rtol=1e-6 ({ivp_window * 1e3:g} ms window)", wall / ivp_window,
                     float("nan"), float("nan"), 0.0, f"max err {100 * e / peak:.3f} % on the window"))
    peers = {r[0]: r[1] for r in rows}
    widths = (42, 12, 10, 9, 9, 8, 9, 9, 10, 22)
    head = ["engine", "wall/sim s", "RT factor", e1, e2, "x vs RK4", "x vs BDF", "x vs Radau", "x fixed 1us",
            "steps, Newton"]
    print(fmt_row(head, widths))
    print("-" * (sum(widths) + 2 * len(widths)))
    rk = next((v for k, v in peers.items() if k.startswith("RK4")), None)
    bdf = next(v for k, v in peers.items() if "BDF" in k)
    rad = next(v for k, v in peers.items() if "Radau" in k)
    base = next(v for k, v in peers.items() if "(default)" in k)
    for name, w, a, b, _, note in rows:
        cols = [name, f"{w * 1e3:.2f} ms", f"{1 / w:.3g}", "-" if a != a else f"{a:.2f}", "-" if b != b else f"{b:.2f}",
                "-" if rk is None else f"{rk / w:.2f}", f"{bdf / w:.0f}", f"{rad / w:.0f}", f"{base / w:.1f}", note]
        print(fmt_row(cols, widths))


def batch_rows(n, quick):
    """1000-plant-style batches on 2 cores: the paths that meet the 1 % targets, and the
    fixed 2 us full plant (the sweeps' earlier default) as the peer, on ``n`` plants (the
    peer on n/10)."""
    plants = PhysicalUncertainty.around(REAL, NOM, margin=0.1).sample_params(np.random.default_rng(0), n)
    Tb = 0.2 if quick else 1.0
    print(f"\nbatches: {n} plants of the +-10 % box x {Tb:g} s on {os.cpu_count()} cores (simulate_batch, prange); "
          "s per 1000 plants x 1 s")
    runs = [("PI", PI.from_params(NOM), dict(step_s=5e-4), "full plant fixed 500 us", n),
            ("PI+DOB", CTRL, dict(adaptive=True, error_tol_N=1e-2), "full plant adaptive tol 1e-2 N", n),
            ("PI", PI.from_params(NOM), dict(coupling="stall_reduced", step_s=2e-4), "reduced plant 200 us", n),
            ("PI+DOB", CTRL, dict(coupling="stall_reduced", step_s=2e-4), "reduced plant 200 us", n),
            ("PI", PI.from_params(NOM), DAHL_50US, "Dahl reduced plant 50 us", n),
            ("PI+DOB", CTRL, DAHL_50US, "Dahl reduced plant 50 us", n),
            ("PI", PI.from_params(NOM), dict(step_s=2e-6), "full plant fixed 2 us (peer)", max(2, n // 10)),
            ("PI+DOB", CTRL, dict(step_s=2e-6), "full plant fixed 2 us (peer)", max(2, n // 10))]
    per = {}
    for label, ctrl, kw, path, m in runs:
        simulate_batch(plants[:2], ctrl, REF, 2e-3, **kw)  # compile
        b = simulate_batch(plants[:m], ctrl, REF, Tb, **kw)
        per1000 = b.wall_time_s / m * 1000 / Tb
        per[(label, path)] = per1000
        print(f"  {label:7s} {path:34s}: {b.wall_time_s:7.2f} s for {m} -> {per1000:7.1f} s per 1000 plants x 1 s "
              f"({int(np.sum(b.status != 0))} diverged)")
    full = per[("PI", "full plant fixed 500 us")] + per[("PI+DOB", "full plant adaptive tol 1e-2 N")]
    red = per[("PI", "reduced plant 200 us")] + per[("PI+DOB", "reduced plant 200 us")]
    dahl = per[("PI", "Dahl reduced plant 50 us")] + per[("PI+DOB", "Dahl reduced plant 50 us")]
    peer = per[("PI", "full plant fixed 2 us (peer)")] + per[("PI+DOB", "full plant fixed 2 us (peer)")]
    print(f"  1000 plants x 1 s x {{PI, PI+DOB}}: full plant {full:.1f} s (target 30 s), reduced {red:.2f} s "
          f"(target 3 s), Dahl reduced {dahl:.2f} s; {peer / full:.1f}x, {peer / red:.0f}x and {peer / dahl:.0f}x "
          f"faster than the fixed 2 us peer ({peer:.0f} s)")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--batch-plants", type=int, default=1000)
    ap.add_argument("--accuracy-only", action="store_true",
                    help="only the two scenario tables' error columns (no peers, no timing)")
    args = ap.parse_args(argv)
    T = 0.4 if args.quick else 1.0
    ivp_window = 0.001 if args.quick else 0.02

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    simulate(REAL, CTRL, REF, 1e-3)  # compile
    for label, ctrl, metric in (("PI+DOB", CTRL, "limit cycle"), ("PI", PI.from_params(NOM), "pointwise")):
        if args.accuracy_only and metric != "limit cycle":
            continue  # PI's errors do not read the limit-cycle estimator
        scenario_table(label, ctrl, metric, T, ivp_window, args.accuracy_only)
    if args.accuracy_only:
        return

    print("\nscaling with the number of segments (the same tendon meshed finer; PI+DOB; fixed: 0.1 s, adaptive: "
          "0.4 s, into the limit cycle):")
    import dataclasses

    for f in (10, 20, 50, 100, 200):
        p = REAL.replace(tendon=dataclasses.replace(REAL.tendon, segments=f))
        line = f"  f = {f:4d}:"
        for name, kw in (("fixed 1 us", {}), ("adaptive 1e-2 N", dict(adaptive=True, error_tol_N=1e-2))):
            # the adaptive run long enough to reach the limit cycle (t > 0.3 s)
            Tf = 0.4 if kw else (0.1 if f <= 50 else 0.05)
            simulate(p, PIDOB.from_params(NOM), REF, 2e-3, **kw)
            res = simulate(p, PIDOB.from_params(NOM), REF, Tf, output_dt_s=1e-4, **kw)
            w = res.meta["wall_time_s"] / Tf
            line += (f"  {name}: {w:7.3f} s per simulated s ({w / f * 1e3:6.2f} ms per segment, "
                     f"{res.meta['steps'] / Tf:.3g} steps/s)")
        print(line)

    cold, warm = fresh_process_times()
    print(f"\nfresh process, empty cache: import {cold[0]:.2f} s, first simulate (JIT compile) {cold[1]:.2f} s")
    print(f"fresh process, warm cache:  import {warm[0]:.2f} s, first simulate {warm[1]:.2f} s "
          f"(start-up added {warm[0] + warm[1]:.2f} s)")

    batch_rows(args.batch_plants, args.quick)


if __name__ == "__main__":
    main()
