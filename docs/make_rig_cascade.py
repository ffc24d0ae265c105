"""The velocity cascade (cascade_pi) on the dynamic coupling, as a rig runs it: sampled at
10 kHz, a 4096-count motor-shaft encoder, 0.02 N of force-sensor noise. Writes
docs/rig_cascade_table.md and docs/examples/rig_cascade.toml, and prints the table.

    python docs/make_rig_cascade.py            # the table (about 3 minutes on 2 cores)
    python docs/make_rig_cascade.py --search   # the small search the design came from
    python docs/make_rig_cascade.py --plants 24 [--ids 0-11]   # plants of the default uncertainty set

The design (``DESIGN``): gains by pole placement on the nominal plant's 2-state shaft
model (tsmdob.control.cascade), the structure, poles and speed filter chosen by the small
search of ``--search`` on the *nominal* plant (the real one is not used to tune):
the lowest rms tracking error plus hold limit cycle (both N) among the designs with a
voltage noise std of at most 1 V. Each metric is
measured at the engine step h = 1 us and again at h/2 (the step-halving check).

Tests (all sampled, 10 kHz, ZOH, encoder and speed filter as designed):

* tracking: the reproduce reference (ramp to 5 N, hold, 5 + 3 sin(2 pi 5 t)), 1 s, force
  noise 0.02 N; rms of F_ext - r over the run, peak |u|;
* hold: a 0.02 s ramp to 5 N held to 0.8 s, no force noise; the limit cycle (half the
  peak-to-peak of F_ext - r, mean removed) over the last 0.25 s;
* noise: the same hold, 0.3 s, force noise 0.02 N; std of u over the second half.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

import tsmdob
from tsmdob.control.cascade import CascadePI
from tsmdob.params.toml_io import dumps_toml
from tsmdob.scenario.config import scenario_to_dict
from tsmdob.scenario.model import Scenario
from tsmdob.sim import PI
from tsmdob.sim.metrics import limit_cycle
from tsmdob.sim.references import Ramp, paper_demo_reference
from tsmdob.sim.result import SimulationError
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
HERE = Path(__file__).parent


def pair(w_n, zeta=0.7):
    """A complex pole pair of natural frequency w_n [rad/s] and damping zeta."""
    return [w_n * complex(-zeta, math.sqrt(1 - zeta ** 2)), w_n * complex(-zeta, -math.sqrt(1 - zeta ** 2))]


#: the design of the README: structure, poles on the nominal shaft model, tau_w of the speed filter
DESIGN = {"structure": "p_pi", "poles": pair(1000.0) + [-250.0], "speed_filter_time_constant_s": 5e-4}


def settings(tau_w, noise, counts=4096):
    return SampledSettings(sample_time_s=1e-4, encoder_counts_per_rev=counts, speed_filter_time_constant_s=tau_w,
                           noise_std_N=0.02 if noise else 0.0)


def evaluate(plant, ctrl, tau_w, h=1e-6, counts=4096) -> dict:
    """The three tests on ``plant`` at engine step ``h``; a divergence is reported, not raised."""
    run = dict(coupling="dynamic", step_s=h)
    try:
        tr = simulate_sampled(plant, ctrl, paper_demo_reference(), 1.0, settings=settings(tau_w, True, counts), **run)
        e = tr.force - tr.channels["reference"]
        ho = simulate_sampled(plant, ctrl, Ramp(5.0, 0.02), 0.8, settings=settings(tau_w, False, counts), **run)
        lc, lc_hz = limit_cycle(ho.time, ho.force - ho.channels["reference"], 0.25 / 0.8)
        no = simulate_sampled(plant, ctrl, Ramp(5.0, 0.02), 0.3, settings=settings(tau_w, True, counts), **run)
    except SimulationError as exc:
        return {"diverged": f"t = {exc.time_s:.4f} s" if hasattr(exc, "time_s") else str(exc)[:80]}
    return {"rms_N": float(np.sqrt(np.mean(e ** 2))), "peak_V": float(np.max(np.abs(tr.voltage))),
            "limit_cycle_N": float(lc), "limit_cycle_Hz": float(lc_hz),
            "voltage_noise_V": float(np.std(no.voltage[no.time > 0.15]))}


def design_controller(d=DESIGN) -> CascadePI:
    return CascadePI.by_pole_placement(NOM, d["poles"], d["structure"])


def search():
    """The small search on the nominal plant (h = 1 us)."""
    rows = []
    grid = [("p_pi", wn, k) for wn, k in itertools.product((600.0, 1000.0, 1500.0), (0.2, 0.25))]
    grid += [("pi_p", wn, k) for wn, k in itertools.product((300.0, 450.0, 600.0), (0.5, 1.0))]
    for (structure, wn, k), tau in itertools.product(grid, (2e-4, 5e-4)):
        poles = pair(wn) + [-k * wn]
        try:
            ctrl = CascadePI.by_pole_placement(NOM, poles, structure)
        except ValueError:
            continue
        m = evaluate(NOM, ctrl, tau)
        rows.append((structure, wn, k, tau, m))
        print(structure, wn, k, tau, {a: round(b, 4) if isinstance(b, float) else b for a, b in m.items()}, flush=True)
    ok = [r for r in rows if "rms_N" in r[4] and r[4]["voltage_noise_V"] <= 1.0]
    best = min(ok, key=lambda r: r[4]["rms_N"] + r[4]["limit_cycle_N"])
    print("best rms + limit cycle with voltage noise <= 1 V:", best)


def _fmt(m):
    if "diverged" in m:
        return f"diverged ({m['diverged']}) | | | |"
    return (f"{m['rms_N']:.3f} | {1e3 * m['limit_cycle_N']:.0f} mN at {m['limit_cycle_Hz']:.1f} Hz | "
            f"{m['voltage_noise_V']:.2f} | {m['peak_V']:.1f} |")


def table():
    ctrl = design_controller()
    tau = DESIGN["speed_filter_time_constant_s"]
    lines = ["| plant | controller | engine step | rms tracking [N] | hold limit cycle | voltage noise std [V] "
             "| peak [V] |", "|---|---|---|---|---|---|---|"]
    for plant in (REAL, NOM):
        for h in (1e-6, 5e-7):
            m = evaluate(plant, ctrl, tau, h)
            lines.append(f"| {plant.name} | cascade_pi | {1e6 * h:g} us | {_fmt(m)}")
            print(lines[-1], flush=True)
        m = evaluate(plant, ctrl, tau, 1e-6, counts=0)
        lines.append(f"| {plant.name} | cascade_pi, ideal angle sensor | 1 us | {_fmt(m)}")
        print(lines[-1], flush=True)
        m = evaluate(plant, PI.from_params(NOM), tau, 1e-6)
        lines.append(f"| {plant.name} | Table 4 PI | 1 us | {_fmt(m)}")
        print(lines[-1], flush=True)
    g = ctrl
    head = (f"cascade_pi, structure {DESIGN['structure']}, poles {np.round(DESIGN['poles'], 1).tolist()} rad/s on "
            f"the nominal shaft model: K_Pf = {g.force_kp_rad_per_Ns:.4g} rad/(N s), K_If = "
            f"{g.force_ki_rad_per_Ns2:.4g} rad/(N s^2), K_Pw = {g.speed_kp_Vs_per_rad:.4g} V s/rad, K_Iw = "
            f"{g.speed_ki_V_per_rad:.4g} V/rad, K_ff = {g.speed_feedforward_rad_per_N:.4g} rad/N; "
            f"tau_w = {1e3 * tau:g} ms; 10 kHz, 4096-count encoder, 0.02 N force noise.\n\n")
    (HERE / "rig_cascade_table.md").write_text(head + "\n".join(lines) + "\n")


def write_example():
    """docs/examples/rig_cascade.toml: the real plant with the cascade's gains in its
    [controller] (a scenario designs on the nominal plant with the [controller] gains)."""
    import dataclasses

    ctrl = design_controller()
    gains = dict(force_to_speed_proportional_gain_rad_per_Ns=ctrl.force_kp_rad_per_Ns,
                 force_to_speed_integral_gain_rad_per_Ns2=ctrl.force_ki_rad_per_Ns2,
                 speed_proportional_gain_Vs_per_rad=ctrl.speed_kp_Vs_per_rad,
                 speed_integral_gain_V_per_rad=ctrl.speed_ki_V_per_rad,
                 speed_feedforward_rad_per_N=ctrl.speed_feedforward_rad_per_N)
    plant = REAL.replace(controller=dataclasses.replace(REAL.controller, **gains))
    s = Scenario(params=plant, reference=paper_demo_reference(), controller="cascade_pi", coupling="dynamic",
                 nominal=NOM, sampling=settings(DESIGN["speed_filter_time_constant_s"], True), name="rig_cascade")
    text = ("# The rig as built: dynamic coupling (motor inertia kept), the velocity cascade cascade_pi\n"
            "# (inner PI on the encoder's speed estimate, outer P on the force, reference-rate feedforward),\n"
            "# 10 kHz, a 4096-count motor-shaft encoder, 0.02 N force noise. Gains (in [controller])\n"
            "# from docs/make_rig_cascade.py.  tsmdob simulate docs/examples/rig_cascade.toml\n")
    (HERE / "examples" / "rig_cascade.toml").write_text(text + dumps_toml(scenario_to_dict(s)))


def plant_set(n, ids, seed=0):
    """Plants ``ids`` of ``n`` uniform draws (seeded as ``tsmdob sweep`` draws them) from the
    default uncertainty set: the box spanned by the real and nominal presets, widened by 10 %."""
    from tsmdob.sweep.sampling import sample_plant

    unc = Scenario(params=REAL, reference=paper_demo_reference(), nominal=NOM).uncertainty_set(0.1)
    children = np.random.SeedSequence(seed).spawn(n)
    return [(i, sample_plant(REAL, unc.values_at(np.random.default_rng(children[i]).random(len(unc.intervals)))))
            for i in ids]


def on_plants(n, ids):
    ctrl = design_controller()
    for i, plant in plant_set(n, ids):
        m = evaluate(plant, ctrl, DESIGN["speed_filter_time_constant_s"])
        print(i, {a: round(b, 4) if isinstance(b, float) else b for a, b in m.items()}, flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--search", action="store_true")
    ap.add_argument("--plants", type=int, default=0)
    ap.add_argument("--ids", default=None, help="a range a-b of plant ids (default all)")
    args = ap.parse_args()
    if args.search:
        search()
        sys.exit(0)
    if args.plants:
        a, b = map(int, args.ids.split("-")) if args.ids else (0, args.plants - 1)
        on_plants(args.plants, range(a, b + 1))
        sys.exit(0)
    write_example()
    table()
