"""
The capstan hysteresis, closed form
===================================

Appendix A's quasi-static loop (A16): pulling, T_out = T_in exp(-lambda); loosening,
T_out = T_in exp(+lambda); in between the distal tension holds (the backlash band).
"""

import matplotlib.pyplot as plt
import numpy as np

import tsmdob

p = tsmdob.load_preset("lee2025-real")
lam = p.friction_exponent
T_in = np.r_[np.linspace(0, 20, 200), np.linspace(20, 5, 150), np.linspace(5, 15, 100)]
T_out = tsmdob.capstan.hysteresis_loop(T_in, lam)
fig, ax = plt.subplots(figsize=(5, 4))
ax.plot(T_in, T_out, label="loop (A16)")
ax.plot([0, 20], [0, 20 * np.exp(-lam)], "k:", lw=0.8, label="exp(-lambda)")
ax.plot([0, 20], [0, 20 * np.exp(lam)], "k--", lw=0.8, label="exp(+lambda)")
ax.set_xlabel("T_in [N]")
ax.set_ylabel("T_out [N]")
ax.set_title(f"lambda = {lam:.4f} (Table 2)")
ax.legend()
