"""
PI+DOB hunts, P+DOB does not
============================

A 5 N step on the paper's real plant: the paper's PI+DOB settles into a limit cycle
around the capstan hysteresis; a proportional outer loop with the same DOB (type 1)
does not.
"""

import matplotlib.pyplot as plt

import tsmdob
from tsmdob.sim import PDOB, PIDOB, Step, simulate

real, nominal = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
fig, ax = plt.subplots(figsize=(7, 3.5))
for ctrl in (PIDOB.from_params(nominal), PDOB.from_params(nominal)):
    res = simulate(real, ctrl, Step(5.0), 0.1, step_s=5e-6)
    ax.plot(res.time, res.force, lw=0.8, label=ctrl.kind)
ax.axhline(5.0, color="k", ls="--", lw=0.8)
ax.set_xlabel("time [s]")
ax.set_ylabel("F_ext [N]")
ax.legend()
