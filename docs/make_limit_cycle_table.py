"""Limit-cycle prediction against full simulations on a grid of designs and plants.

For each case: the full segment plant (1 us, Dahl friction) stepped to 5 N for 0.4 s,
its cycle over the last 25 % (tsmdob.sim.metrics.limit_cycle), against the three
methods of tsmdob.sim.limit_cycle (error in amplitude and frequency, wall time). Prints
a Markdown table.

    python docs/make_limit_cycle_table.py
"""

import dataclasses
import time

import numpy as np

import tsmdob
from tsmdob.control import QFilter
from tsmdob.sim import PI, PIDOB, Step, simulate
from tsmdob.sim.limit_cycle import NO_CYCLE_BELOW_N, describing_function_cycle, full_orbit, reduced_orbit
from tsmdob.sim.metrics import limit_cycle

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
R_N = 5.0


def case(label, plant=REAL, kp=None, ki=None, tau=None, dob=True):
    c = NOM.controller
    kp = c.proportional_gain_V_per_N if kp is None else kp
    ki = c.integral_gain_V_per_Ns if ki is None else ki
    tau = c.q_time_constant_s if tau is None else tau
    pi = PI(kp, ki)
    return label, plant, (PIDOB(pi, NOM, QFilter.first_order(tau)) if dob else pi)


def with_friction(**kw):
    return REAL.replace(friction=dataclasses.replace(REAL.friction, **kw))


CASES = [
    case("PI+DOB, Table 4"),
    case("PI+DOB, tau = 0.5 ms", tau=5e-4),
    case("PI+DOB, tau = 3 ms", tau=3e-3),
    case("PI+DOB, tau = 10 ms", tau=1e-2),
    case("PI+DOB, k_P = 0.05", kp=0.05),
    case("PI+DOB, k_P = 0.3", kp=0.3),
    case("PI+DOB, k_I = 300", ki=300.0),
    case("PI+DOB, k_I = 3000", ki=3000.0),
    case("PI+DOB, mu_c = 0.05", plant=with_friction(coulomb_coefficient=0.05)),
    case("PI+DOB, mu_c = 0.3", plant=with_friction(coulomb_coefficient=0.3)),
    case("PI+DOB, sigma = 2e5", plant=with_friction(dahl_stiffness_per_m=2e5)),
    case("PI, Table 4", dob=False),
    case("PI, k_I = 5000", ki=5000.0, dob=False),
    case("PI, k_P = 0.5, k_I = 5000", kp=0.5, ki=5000.0, dob=False),
]


def fmt(amp, freq):
    return "none" if amp < NO_CYCLE_BELOW_N else f"{amp:.3f} N, {freq:.0f} Hz"


def error(amp, freq, p):
    if amp < NO_CYCLE_BELOW_N:
        return "agrees (none)" if not p.predicted else "false cycle"
    if not p.predicted:
        return "missed"
    return f"{100 * (p.amplitude_N / amp - 1):+.0f} %, {100 * (p.frequency_Hz / freq - 1):+.0f} %"


def main():
    print("| case | simulated (full plant, 1 us) | full orbit (5 us) | reduced orbit | describing function |")
    print("|---|---|---|---|---|")
    for label, plant, ctrl in CASES:
        res = simulate(plant, ctrl, Step(R_N), 0.4)
        amp, freq = limit_cycle(res.time, res.force - res.reference, 0.25)
        cells = []
        for fn in (full_orbit, reduced_orbit, describing_function_cycle):
            t0 = time.perf_counter()
            p = fn(plant, ctrl, R_N)
            wall = time.perf_counter() - t0
            cells.append(f"{fmt(p.amplitude_N, p.frequency_Hz)} ({error(amp, freq, p)}; {wall:.2f} s)")
        print(f"| {label} | {fmt(amp, freq)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
