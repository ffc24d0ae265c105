"""
Feedforward with and without memory
===================================

PI alone, PI with the capstan feedforward (direction from tanh(r'/r'_s)) and PI with
the inverse hysteresis (a branch state with memory), all designed on the plant itself,
on the reproduce scenario's reference for 0.4 s.
"""

import matplotlib.pyplot as plt

import tsmdob
from tsmdob.sim import PI, paper_demo_reference, simulate
from tsmdob.sim.feedforward import CapstanFeedforward, HysteresisInverse

real = tsmdob.load_preset("lee2025-real")
pi = PI.from_params(real)
fig, ax = plt.subplots(figsize=(7, 3.5))
for label, ctrl in (("PI", pi), ("PI + capstan FF", CapstanFeedforward(real, pi)),
                    ("PI + inverse hysteresis", HysteresisInverse(real, pi))):
    res = simulate(real, ctrl, paper_demo_reference(), 0.4, step_s=5e-6)
    ax.plot(res.time, res.force - res.reference, lw=0.8, label=label)
ax.set_xlabel("time [s]")
ax.set_ylabel("F_ext - r [N]")
ax.legend()
