"""A simulated rig for the README's "From a rig to a design": replay two plans of
``tsmdob identify --plan`` on a plant that is not a preset (the full stall plant), log
what a rig's sensors would see with seeded noise, and draw the fits.

    tsmdob identify --plan staircase --duration 0.1 --out docs/examples/plan_staircase.csv
    tsmdob identify --plan pull_release --duration 0.1 --out docs/examples/plan_pull_release.csv
    python docs/make_identify_example.py   # writes docs/examples/rig_*.csv and docs/identify.png
"""

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tsmdob  # noqa: E402
from tsmdob.identify import identify, plan_excitation, read_log, write_log  # noqa: E402
from tsmdob.plots.identify import identification_figure  # noqa: E402
from tsmdob.sim import OpenLoop, PiecewiseLinear, simulate  # noqa: E402

OUT = Path(__file__).parent / "examples"
BASE = tsmdob.load_preset("lee2025-real")
#: the "rig": what the logs should recover (mu_c 0.12, efficiency 0.58, L_a 0.25 mH, T_0 5 N)
RIG = BASE.replace(friction=dataclasses.replace(BASE.friction, coulomb_coefficient=0.12),
                   motor=dataclasses.replace(BASE.motor, efficiency=0.58, inductance_H=0.25e-3),
                   tendon=dataclasses.replace(BASE.tendon, pretension_N=5.0), name="rig")
NOISE = {"voltage_V": 0.0, "current_A": 2e-3, "force_N": 0.01, "tension_in_N": 0.05,
         "proximal_displacement_m": 2e-8}


def rig_log(plan, columns, seed):
    """Replay a plan on the rig; the logged columns with seeded sensor noise."""
    ref = PiecewiseLinear(tuple(plan.time), tuple(plan["voltage_V"]))
    run = simulate(RIG, OpenLoop(), ref, plan.duration_s, coupling="stall", step_s=2e-6, output_dt_s=5e-5)
    ch = {"voltage_V": run.voltage, "current_A": run.current, "force_N": run.force, "tension_in_N": run.tension_in,
          "proximal_displacement_m": run.proximal_displacement}
    rng = np.random.default_rng(seed)
    return {"time_s": run.time, **{c: ch[c] + rng.normal(0.0, NOISE[c], run.time.size) for c in columns}}


def main():
    OUT.mkdir(exist_ok=True)
    stairs = plan_excitation("staircase", RIG, duration_s=0.1)
    pull = plan_excitation("pull_release", RIG, duration_s=0.1)
    paths = [write_log(rig_log(stairs, ["voltage_V", "current_A", "force_N"], 1), OUT / "rig_staircase.csv",
                       overwrite=True),
             write_log(rig_log(pull, ["tension_in_N", "force_N", "proximal_displacement_m"], 2),
                       OUT / "rig_pull_release.csv", overwrite=True)]
    logs = [read_log(p) for p in paths]
    res = identify(logs, BASE)
    fig = identification_figure(res, logs)
    fig.savefig(Path(__file__).parent / "identify.png", dpi=110)
    plt.close(fig)
    from tsmdob.control import stretch_inductance_H

    print("truth: lambda", RIG.friction_exponent, "beta0", RIG.beta0, "alpha1 = L_a + L_s",
          RIG.motor.inductance_H + stretch_inductance_H(RIG))
    for key, e in res.pooled().items():
        print(f"  {key:<30s} {e.value:.6g} [{e.lower:.6g}, {e.upper:.6g}]")
    # what a chirp that reverses the tendon gives instead (the pulling/loosening average)
    chirp = rig_log(plan_excitation("chirp", RIG, duration_s=0.1), ["voltage_V", "force_N"], 3)
    fit = identify(tsmdob.identify.RigLog(chirp), BASE).logs[0].force
    print(f"chirp: beta0 {fit.beta0.value:.4g} N/A, alpha1 {fit.alpha1.value:.4g} H, rms {fit.rms_residual:.3g} N")


if __name__ == "__main__":
    main()
