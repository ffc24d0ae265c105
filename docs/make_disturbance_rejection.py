"""The DOB's real job: reject a step in the input disturbance d (Figure 2), PI against
PI+DOB, on the frictionless real plant and on the real plant with Dahl friction.

    python docs/make_disturbance_rejection.py      # writes docs/disturbance_rejection.png
"""

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tsmdob  # noqa: E402
from tsmdob.sim import PI, PIDOB, Disturbance, Step, simulate  # noqa: E402

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
FRICTIONLESS = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))
R_N, D_V, T_D, T_END = 3.0, 0.5, 0.05, 0.1


def run(plant, ctrl):
    res = simulate(plant, ctrl, Step(R_N), T_END, disturbance=Disturbance(input_V=Step(D_V, T_D)), output_dt_s=1e-5)
    after = res.time >= T_D
    dev = res.force[after] - R_N
    return res, float(np.max(np.abs(dev))), float(np.sqrt(np.mean(dev**2)))


def main(out=Path(__file__).parent / "disturbance_rejection.png"):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, (plant, title) in zip(axes, ((FRICTIONLESS, "frictionless real plant"),
                                         (REAL, "real plant, Dahl friction")), strict=True):
        for ctrl, label in ((PI.from_params(NOM), "PI"), (PIDOB.from_params(NOM), "PI+DOB")):
            res, peak, rms = run(plant, ctrl)
            ax.plot(1e3 * (res.time - T_D), res.force, lw=1.0, label=f"{label}: peak {peak:.3f} N, rms {rms:.3f} N")
            print(f"{title:28s} {label:7s} peak deviation {peak:.4f} N, rms {rms:.4f} N after the step")
        ax.axhline(R_N, color="k", lw=0.5)
        ax.set_xlim(-5, 1e3 * (T_END - T_D))
        ax.set_xlabel("time after the step in d [ms]")
        ax.set_title(f"{title}: r = {R_N} N, d = {D_V} V step", fontsize="small")
        ax.legend(fontsize="small")
        ax.grid(True, lw=0.3)
    axes[0].set_ylabel("F_ext [N]")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
