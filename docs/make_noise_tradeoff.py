"""Makes docs/noise_tradeoff.png: Q-filters of relative degree 1, 2, 3 (binomial,
tau = 1 ms) on the real plant, sampled at 50 kHz with 0.05 N rms sensor noise, on a
5 N step. Run: python docs/make_noise_tradeoff.py"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tsmdob  # noqa: E402
from tsmdob.control import QFilter  # noqa: E402
from tsmdob.sim import PI, PIDOB, Step  # noqa: E402
from tsmdob.sim.sampled import SampledSettings, simulate_sampled  # noqa: E402

REAL, NOM = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
T, NOISE = 0.2, 0.2
settings = SampledSettings(sample_time_s=2e-5, noise_std_N=NOISE, noise_seed=1)
quiet = SampledSettings(sample_time_s=2e-5)
pi = PI.from_params(NOM)
rows = []
for label, ctrl in [("PI", pi)] + [(f"PI+DOB, nu_q = {n}", PIDOB(pi, NOM, QFilter.binomial(n, n, 1e-3)))
                                   for n in (1, 2, 3)]:
    noisy = simulate_sampled(REAL, ctrl, Step(5.0), T, settings=settings)
    clean = simulate_sampled(REAL, ctrl, Step(5.0), T, settings=quiet)
    m = noisy.time > 0.05
    def part(key, noisy=noisy, clean=clean):  # the noise-induced part, in quadrature
        return float(np.sqrt(max(noisy.meta[key] ** 2 - clean.meta[key] ** 2, 0.0)))

    rows.append((label, part("rms_voltage_noise_V"), part("rms_force_noise_N"),
                 float(np.sqrt(np.mean((noisy.force - noisy.reference)[m] ** 2))),
                 float(np.sqrt(np.mean((clean.force - clean.reference)[m] ** 2)))))
    lab, nu, nf, e, e0 = rows[-1]
    print(f"{lab:<18s} noise in u {nu:.4f} V, in F_ext {nf:.4f} N; rms error {e:.4f} N (no noise {e0:.4f} N)")
fig, axes = plt.subplots(1, 3, figsize=(13, 4))
x = np.arange(len(rows))
axes[0].bar(x, [r[1] for r in rows], 0.6)
axes[0].set_ylabel("noise-induced voltage noise [V]")
axes[1].bar(x, [r[2] for r in rows], 0.6)
axes[1].set_ylabel("noise-induced F_ext noise [N]")
axes[2].bar(x - 0.2, [r[3] for r in rows], 0.4, label=f"sensor noise {NOISE} N rms")
axes[2].bar(x + 0.2, [r[4] for r in rows], 0.4, label="no noise")
axes[2].set_ylabel("rms tracking error after 50 ms [N]")
axes[2].legend(fontsize="small")
for ax in axes:
    ax.set_xticks(x, [r[0] for r in rows], rotation=15, fontsize="small")
fig.suptitle("Noise in u against tracking: Q of higher relative degree rolls Q/P_n off (50 kHz, 5 N step)")
fig.tight_layout()
fig.savefig(Path(__file__).with_name("noise_tradeoff.png"), dpi=110)
