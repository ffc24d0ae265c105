"""Force control without a distal sensor on the dynamic coupling: proximal_pi against
proximal_cascade (tsmdob.control.proximal_cascade) on lee2025-real, designed on
lee2025-nominal, sampled at 10 kHz with a 4096-count encoder and a 0.5 ms speed filter.
Writes docs/proximal_cascade_table.md and prints it (about 3 minutes on one core).

    python docs/make_proximal_cascade.py

Tests (each at the engine step h = 1 us and again at h/2, the step-halving check):

* hold: a 0.1 s ramp to 5 N held to 1 s, no sensor noise; over the last 0.2 s the mean
  and half the peak-to-peak of T_in (recorded every 50 us), and of the distal force;
* tracking: the reproduce reference (ramp to 5 N, hold, 5 + 3 sin(2 pi 5 t)), 1 s, 0.02 N
  of noise on the proximal load cell; rms of F_ext - r over the run;
* noise: the hold of the tracking run (0.15-0.2 s, r = 5 N), std of the voltage.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import tsmdob
from tsmdob.control import ProximalCascade, ProximalTensionPI
from tsmdob.sim.references import Ramp, paper_demo_reference
from tsmdob.sim.result import SimulationError
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
HERE = Path(__file__).parent


def pair(w_n, zeta=0.7):
    """A complex pole pair of natural frequency w_n [rad/s] and damping zeta."""
    return [w_n * complex(-zeta, math.sqrt(1 - zeta ** 2)), w_n * complex(-zeta, -math.sqrt(1 - zeta ** 2))]


def settings(noise: bool) -> SampledSettings:
    return SampledSettings(sample_time_s=1e-4, encoder_counts_per_rev=4096, speed_filter_time_constant_s=5e-4,
                           proximal_noise_std_N=0.02 if noise else 0.0)


ROWS = [
    ("`proximal_pi`, 200 Hz tension loop (its default)", ProximalTensionPI.by_bandwidth(NOM, 200.0)),
    ("`proximal_pi`, 10 Hz", ProximalTensionPI.by_bandwidth(NOM, 10.0)),
    ("`proximal_cascade` (its default: 200 rad/s pair, -100 rad/s)", ProximalCascade.from_params(NOM)),
    ("`proximal_cascade`, 300 rad/s pair, -300 rad/s", ProximalCascade.by_pole_placement(NOM, pair(300.0) + [-300.0])),
    ("`proximal_cascade`, 600 rad/s pair, -600 rad/s", ProximalCascade.by_pole_placement(NOM, pair(600.0) + [-600.0])),
]


def _run(ctrl, h: float, ref, noise: bool):
    try:
        return simulate_sampled(REAL, ctrl, ref, 1.0, settings=settings(noise), coupling="dynamic", step_s=h,
                                nominal=NOM)
    except SimulationError as exc:
        return f"diverges (t = {exc.time_s:.3f} s)"


def evaluate(ctrl, h: float) -> dict:
    """The hold's and the tracking run's metrics; a test that diverges gives its message instead."""
    out = {}
    ho = _run(ctrl, h, Ramp(5.0, 0.1), False)
    if isinstance(ho, str):
        out["hold"] = ho
    else:
        late = ho.time > 0.8
        t_in = ho.channels["tension_in"][late]
        f = ho.force[late]
        out.update(T_in=float(np.mean(t_in)), T_in_ring=float(0.5 * np.ptp(t_in)), F=float(np.mean(f)),
                   F_hunt=float(0.5 * np.ptp(f)))
    tr = _run(ctrl, h, paper_demo_reference(), True)
    if isinstance(tr, str):
        out["tracking"] = tr
    else:
        e = tr.force - tr.channels["reference"]
        hold = (tr.time > 0.15) & (tr.time < 0.2)
        out.update(rms=float(np.sqrt(np.mean(e ** 2))), noise_V=float(np.std(tr.voltage[hold])))
    return out


def _cells(m: dict) -> list[str]:
    hold = ([m["hold"], m["hold"]] if "hold" in m else
            [f"{m['T_in']:.3f} +- {m['T_in_ring']:.3f}",
             f"{m['F']:.3f} ({100 * (m['F'] / 5.0 - 1):+.1f} %) +- {1e3 * m['F_hunt']:.1f} mN"])
    track = [m["tracking"], m["tracking"]] if "tracking" in m else [f"{m['rms']:.3f}", f"{m['noise_V']:.3f}"]
    return hold + track


NAMES = {"T_in": "T_in", "F": "distal force", "rms": "rms error", "noise_V": "voltage std"}


def main():
    t_ref = 5.0 / NOM.link.force_per_tension * math.exp(NOM.friction_exponent)
    lines = [f"T_ref at the hold: {t_ref:.3f} N (the capstan model on the nominal lambda_n = "
             f"{NOM.friction_exponent:.3f}; the plant's lambda is {REAL.friction_exponent:.3f})", "",
             "| loop | T_in at the hold [N] | distal force at the hold [N] | rms error, tracking [N] | "
             "voltage std at the hold [V] | largest change at h/2 |", "|---|---|---|---|---|---|"]
    for label, ctrl in ROWS:
        m, fine = evaluate(ctrl, 1e-6), evaluate(ctrl, 5e-7)
        keys = [k for k in ("T_in", "F", "rms", "noise_V") if k in m and k in fine]
        same = all((k in m) == (k in fine) for k in ("hold", "tracking"))
        worst = max(keys, key=lambda k: abs(fine[k] - m[k]) / abs(m[k])) if keys else None
        moved = (f"{100 * abs(fine[worst] - m[worst]) / abs(m[worst]):.1f} % ({NAMES[worst]})" if keys else "") + \
            ("" if same else " (a test diverges at one step only)")
        lines.append(f"| {label} | {' | '.join(_cells(m))} | {moved} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    (HERE / "proximal_cascade_table.md").write_text(text)
    print(text)

if __name__ == "__main__":
    main()
