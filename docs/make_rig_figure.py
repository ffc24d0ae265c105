"""The rig tutorial's figure (docs/rig_structures.png): cascade_pi and lqg on the rig of
docs/examples/rig_structures.toml (lee2025-real, dynamic coupling, 10 kHz, a 4096-count
encoder, 0.02 N force noise), tracking the reproduce reference; and what the sensors
give the cascade: the encoder's quantised angle and the speed estimate against the true
ones, over a short window of the ramp.

    python docs/make_rig_figure.py            # about a minute on one core (engine at 1 us)
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a script that writes a file (a library never selects the backend)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tsmdob.scenario import load_scenario  # noqa: E402
from tsmdob.sim.sampled import simulate_sampled  # noqa: E402

HERE = Path(__file__).parent


def run(name: str):
    s = load_scenario(HERE / "examples" / "rig_structures.toml").replace_controller((name,))
    return simulate_sampled(s.params, s.controllers()[name], s.reference, s.duration_s, settings=s.sampling,
                            coupling=s.coupling, step_s=s.step_s, output_dt_s=s.output_dt_s, nominal=s.nominal)


def main():
    runs = {"cascade_pi": run("cascade_pi"), "lqg": run("lqg")}
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), constrained_layout=True)
    ref = runs["lqg"].channels
    axes[0].plot(ref["time"], ref["reference"], "k--", lw=1, label="r")
    for name, res in runs.items():
        c = res.channels
        e = c["force"] - c["reference"]
        axes[0].plot(c["time"], c["force"], lw=1, label=f"{name} (rms {np.sqrt(np.mean(e ** 2)):.3f} N)")
        axes[1].plot(c["time"], e, lw=0.8, label=name)
    axes[0].set(ylabel="F_ext [N]", title="the rig: dynamic coupling, 10 kHz, 4096-count encoder, 0.02 N noise")
    axes[1].set(ylabel="F_ext - r [N]")
    c = runs["cascade_pi"].channels
    win = (c["time"] > 0.04) & (c["time"] < 0.06)
    ax = axes[2]
    ax.plot(c["time"][win], c["omega"][win], lw=1, label="true omega_l")
    ax.step(c["time"][win], c["speed_estimate"][win], where="post", lw=0.8, label="speed estimate (0.5 ms filter)")
    ax.set(xlabel="time [s]", ylabel="omega_l [rad/s]")
    ax2 = ax.twinx()
    ax2.plot(c["time"][win], c["theta"][win], "k", lw=0.6, alpha=0.5)
    ax2.step(c["time"][win], c["encoder_angle"][win], "k", where="post", lw=0.6, alpha=0.8)
    ax2.set_ylabel("theta_l and its encoder reading [rad]")
    for a in axes[:2]:
        a.legend(loc="best", fontsize=8)
    ax.legend(loc="upper left", fontsize=8)
    fig.savefig(HERE / "rig_structures.png", dpi=110)
    for name, res in runs.items():
        e = res.channels["force"] - res.channels["reference"]
        print(f"{name}: rms {np.sqrt(np.mean(e ** 2)):.4f} N, voltage noise {res.meta['rms_voltage_noise_V']:.3f} V")


if __name__ == "__main__":
    main()
