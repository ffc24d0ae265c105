"""The cascade with a current-mode drive (sampling.drive = "current", 2 kHz current loop,
24 V supply): the poles of docs/make_rig_cascade.py's design, placed on the shaft model
with the current as input; the same three tests.

    python docs/make_rig_cascade_current.py 1000 0.25 5e-4 p_pi real 1e-6

arguments: speed-pair frequency [rad/s], force pole as a fraction of it, tau_w [s],
structure, plant (real | nominal), engine step [s]."""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import make_rig_cascade as m  # noqa: E402

from tsmdob.control.cascade import CascadePI  # noqa: E402
from tsmdob.sim.metrics import limit_cycle  # noqa: E402
from tsmdob.sim.references import Ramp, paper_demo_reference  # noqa: E402
from tsmdob.sim.result import SimulationError  # noqa: E402
from tsmdob.sim.sampled import SampledSettings, simulate_sampled  # noqa: E402


def settings(tau, noise):
    return SampledSettings(sample_time_s=1e-4, encoder_counts_per_rev=4096, speed_filter_time_constant_s=tau,
                           noise_std_N=0.02 if noise else 0.0, drive="current", v_max_V=24.0)


def main(wn, k, tau, structure, plant, h):
    c = CascadePI.by_pole_placement(m.NOM, m.pair(wn) + [-k * wn], structure, drive="current")
    run = dict(coupling="dynamic", step_s=h)
    try:
        tr = simulate_sampled(plant, c, paper_demo_reference(), 1.0, settings=settings(tau, True), **run)
        ho = simulate_sampled(plant, c, Ramp(5.0, 0.02), 0.8, settings=settings(tau, False), **run)
        no = simulate_sampled(plant, c, Ramp(5.0, 0.02), 0.3, settings=settings(tau, True), **run)
    except SimulationError as exc:
        print(structure, wn, k, tau, "diverged", str(exc)[:100])
        return
    e = tr.force - tr.channels["reference"]
    lc, lc_hz = limit_cycle(ho.time, ho.force - ho.channels["reference"], 0.25 / 0.8)
    late = no.time > 0.15
    print(structure, wn, k, tau, plant.name, h, np.round(c.gains, 4),
          "rms", round(float(np.sqrt(np.mean(e ** 2))), 4), "lc", round(float(lc), 4), round(float(lc_hz), 1),
          "Vstd", round(float(np.std(no.voltage[late])), 3),
          "Icmd std", round(float(np.std(no.channels["current_command"][late])), 3),
          "peakV", round(float(np.max(np.abs(tr.voltage))), 2), flush=True)


if __name__ == "__main__":
    a = sys.argv[1:]
    main(float(a[0]), float(a[1]), float(a[2]), a[3], m.REAL if a[4] == "real" else m.NOM, float(a[5]))
