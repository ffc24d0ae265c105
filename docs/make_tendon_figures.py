"""Figures of the README's "The tendons users build" section: the capstan hysteresis
loop T_out(T_in) under each friction law, a release of the force to zero under PI
with the paper's linear springs against a tension-only tendon, a moving joint
pressing on environments of two stiffnesses, and a pull-pull pair through its dead band.

    python docs/make_tendon_figures.py [OUT_DIR]
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tsmdob  # noqa: E402
from tsmdob.sim import OpenLoop, PiecewiseLinear, SimulationError, simulate  # noqa: E402

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
LAWS = {
    "Dahl (Table 2)": REAL.friction,
    "LuGre, mu_s = 0.25, v_s = 2 mm/s": dataclasses.replace(
        REAL.friction, model="lugre", static_coefficient=0.25, stribeck_velocity_m_per_s=2e-3,
        microdamping_s_per_m=1e-2, viscous_coefficient_s_per_m=0.5),
    "Coulomb, v_reg = 1 mm/s": dataclasses.replace(
        REAL.friction, model="coulomb", viscous_coefficient_s_per_m=0.5, regularization_velocity_m_per_s=1e-3),
    "Coulomb, v_reg = 1 um/s": dataclasses.replace(
        REAL.friction, model="coulomb", viscous_coefficient_s_per_m=0.5, regularization_velocity_m_per_s=1e-6),
}
#: the release of the README and the tests: 5 N held, then back to 0 N in 0.5 ms
RELEASE = PiecewiseLinear((0.0, 0.02, 0.05, 0.0505, 0.1), (0.0, 5.0, 5.0, 0.0, 0.0))


def hysteresis_figure(path: Path):
    # open loop, a slow voltage triangle: pull to 0.6 V, loosen to 0.1 V, pull again
    volts = PiecewiseLinear((0.0, 0.3, 0.6, 0.9), (0.0, 0.6, 0.1, 0.6))
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for label, fr in LAWS.items():
        r = simulate(REAL.replace(friction=fr), OpenLoop(), volts, 0.9, output_dt_s=2e-4, record_states=True)
        ax.plot(r.tension_in, r.tension[:, -1], label=label, lw=1.2)
    t = np.linspace(0, ax.get_xlim()[1], 2)
    lam = REAL.friction_exponent
    ax.plot(t, t * np.exp(-lam), "k:", lw=0.8, label="capstan exp(-lambda), exp(+lambda)")
    ax.plot(t, t * np.exp(lam), "k:", lw=0.8)
    ax.set(xlabel="T_in [N]", ylabel="T_out [N]", xlim=(0, None), ylim=(0, None),
           title="Capstan hysteresis, open loop, slow voltage triangle")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def release_figure(path: Path):
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 5), sharex=True)
    for slack, style in ((False, "C3"), (True, "C0")):
        p = REAL.replace(tendon=dataclasses.replace(REAL.tendon, slack=slack))
        label = "tension-only (slack = true)" if slack else "paper's linear springs"
        try:
            r = simulate(p, "pi", RELEASE, 0.1, nominal=NOM, record_states=True)
        except SimulationError as exc:
            label += f" (stopped at {exc.time_s * 1e3:.1f} ms)"
            r = simulate(p, "pi", RELEASE, exc.time_s - 2e-4, nominal=NOM, record_states=True)
        axes[0].plot(r.time * 1e3, r.force, style, lw=1, label=label)
        axes[1].plot(r.time * 1e3, r.tension.min(axis=1), style, lw=1)
    axes[0].plot(r.time * 1e3, r.reference, "k--", lw=0.8, label="reference")
    axes[0].set(ylabel="F_ext [N]", ylim=(-3, 8), title="PI, the force released to zero in 0.5 ms")
    axes[1].set(xlabel="time [ms]", ylabel="lowest segment tension [N]", ylim=(-60, 10))
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def contact_figure(path: Path):
    from tsmdob.params import Environment
    from tsmdob.sim import Step

    fig, axes = plt.subplots(2, 1, figsize=(6.5, 5), sharex=True)
    link = dataclasses.replace(REAL.link, joint_inertia_kg_m2=1e-6, joint_damping_Nms_per_rad=1e-4)
    for K, style in ((2e4, "C2"), (2e5, "C1"), (None, "k")):
        p = REAL if K is None else REAL.replace(environment=Environment(K, 1.0), link=link)
        label = "fixed anchor (paper)" if K is None else f"environment K = {K:.0e} N/m"
        for ctrl, ls in (("pi", "-"), ("pi_dob", "--")):
            r = simulate(p, ctrl, Step(5.0), 0.1, nominal=NOM)
            axes[0].plot(r.time * 1e3, r.force, style, ls=ls, lw=1, label=f"{label}, {ctrl}")
            axes[1].plot(r.time * 1e3, r.distal_displacement * 1e3 * p.link.contact_length_m
                         / p.link.joint_pulley_radius_m, style, ls=ls, lw=1)
    axes[0].set(ylabel="F_ext [N]", title="A moving joint pressing on an environment, 5 N step")
    axes[1].set(xlabel="time [ms]", ylabel="contact displacement x_c [mm]")
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pull_pull_figure(path: Path):
    from tsmdob.params import Drive

    p = REAL.replace(drive=Drive("pull_pull"), tendon=dataclasses.replace(REAL.tendon, pretension_N=3.0, slack=True))
    volts = PiecewiseLinear((0.0, 0.25, 0.75, 1.0), (0.0, 0.4, -0.4, 0.0))
    r = simulate(p, OpenLoop(), volts, 1.0, output_dt_s=5e-4)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    axes[0].plot(r.proximal_displacement * 1e6, r.force, "C0", lw=1.2)
    axes[0].set(xlabel="pulley rim travel rho_l theta_l [um]", ylabel="F_ext [N]",
                title="pull-pull, T_0 = 3 N: the dead band")
    axes[1].plot(r.time, r.tension_in, "C3", lw=1, label="T_in, tendon a")
    axes[1].plot(r.time, r.tension_in_b, "C2", lw=1, label="T_in, tendon b")
    axes[1].plot(r.time, r.force, "k", lw=1, label="F_ext")
    axes[1].set(xlabel="time [s]", ylabel="[N]", title="open loop, voltage +-0.4 V, slack = true")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(out="docs"):
    out = Path(out)
    hysteresis_figure(out / "friction_laws.png")
    release_figure(out / "slack_release.png")
    contact_figure(out / "contact.png")
    pull_pull_figure(out / "pull_pull.png")
    print(f"wrote friction_laws.png, slack_release.png, contact.png, pull_pull.png to {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
