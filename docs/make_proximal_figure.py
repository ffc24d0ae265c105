"""The README's figure of force control without a distal sensor (docs/proximal_cascade.png):
proximal_cascade on the rig of docs/examples/rig_proximal.toml (lee2025-real, dynamic
coupling, 10 kHz, a 4096-count encoder, 0.02 N on the proximal load cell), tracking the
reproduce reference. Top: the distal force against r and against the force the plant's
capstan gives for the measured T_in on its pulling and loosening branches (the band the
loop cannot see inside); bottom: T_in against T_ref, the capstan model's tension with its branch state, as the loop
forms it at its samples.

    python docs/make_proximal_figure.py       # about 10 s on one core (engine at 1 us)
"""

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a script that writes a file (a library never selects the backend)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tsmdob.control.proximal import TensionReference  # noqa: E402
from tsmdob.scenario import load_scenario  # noqa: E402
from tsmdob.sim.sampled import simulate_sampled  # noqa: E402

HERE = Path(__file__).parent


def main():
    s = load_scenario(HERE / "examples" / "rig_proximal.toml")
    ctrl = s.controllers()["proximal_cascade"]
    res = simulate_sampled(s.params, ctrl, s.reference, s.duration_s, settings=s.sampling, coupling=s.coupling,
                           step_s=s.step_s, output_dt_s=s.output_dt_s, nominal=s.nominal)
    c = res.channels
    t, r, f, t_in = c["time"], c["reference"], c["force"], c["tension_in"]
    nom, real = s.nominal, s.params
    # T_ref as the loop forms it at its samples: the capstan model with memory (TensionReference)
    Ts = s.sampling.sample_time_s
    t_k = np.arange(int(round(s.duration_s / Ts))) * Ts
    tension_reference = TensionReference(ctrl.model, Ts)
    t_ref = np.array([tension_reference(float(x)) for x in s.reference(t_k)])
    lam = real.friction_exponent
    band = t_in * real.link.force_per_tension
    e = f - r
    fig, axes = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, constrained_layout=True)
    axes[0].fill_between(t, band * math.exp(-lam), band * math.exp(lam), color="0.85",
                         label="the plant's capstan band for the measured T_in")
    axes[0].plot(t, r, "k--", lw=1, label="r")
    axes[0].plot(t, f, lw=1, label=f"F_ext, proximal_cascade (rms error {np.sqrt(np.mean(e ** 2)):.2f} N)")
    axes[0].set(ylabel="distal force [N]", ylim=(-0.5, 12),
                title="no distal sensor: the proximal load cell, the speed loop inside, the capstan model outside")
    axes[0].legend(loc="upper left", fontsize=8)
    axes[1].step(t_k, t_ref, "k--", lw=1, where="post",
                 label=f"T_ref = (h/rho_r) r exp(lambda_n s), lambda_n = {nom.friction_exponent:.2f}, s the branch")
    axes[1].plot(t, t_in, lw=0.8, label="T_in")
    axes[1].set(xlabel="t [s]", ylabel="proximal tension [N]")
    axes[1].legend(loc="upper left", fontsize=8)
    fig.savefig(HERE / "proximal_cascade.png", dpi=110)
    print(f"wrote {HERE / 'proximal_cascade.png'}")


if __name__ == "__main__":
    main()
