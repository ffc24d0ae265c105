"""A current-mode servo amplifier for the sampled-data loop (``sampling.drive = "current"``).

The controller's output is then a current command i* [A] (clipped at
+/-``sampling.current_limit_A``). The amplifier closes its own PI current loop on the
armature current at its own, faster rate T_a (``sampling.current_loop_sample_time_s``):

    v[j] = clip(K_p e[j] + x[j], +/- v_max),  e[j] = i*[k] - i_a(t_j),
    x[j+1] = x[j] + K_i T_a e[j]   (held while v saturates and e pushes further),

with K_p = omega_c L_a and K_i = omega_c R_a (omega_c = 2 pi ``current_loop_bandwidth_Hz``;
L_a, R_a of the plant the amplifier is tuned on). The PI's zero cancels the armature's
pole R_a/L_a, so without back-EMF and in continuous time i_a/i* = omega_c/(s + omega_c): a
first-order current loop of the given bandwidth, the usual tuning of commercial
amplifiers (2 kHz by default). ``v_max`` is the supply (``sampling.v_max_V``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..params import validate as v

__all__ = ["CurrentAmplifier"]


@dataclass
class CurrentAmplifier:
    """The module's PI current loop; ``step(i_cmd, i_measured) -> v`` once per T_a.

    Parameters
    ----------
    inductance_H, resistance_ohm : float
        L_a and R_a the loop is tuned on.
    bandwidth_Hz : float
        The current loop's bandwidth f_c, Hz.
    sample_time_s : float
        T_a, s.
    v_max_V : float
        The supply: abs(v) <= v_max (inf: none).
    """

    inductance_H: float
    resistance_ohm: float
    bandwidth_Hz: float
    sample_time_s: float
    v_max_V: float = math.inf
    _x: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self):
        self.inductance_H = v.positive("motor.inductance_H", self.inductance_H)
        self.resistance_ohm = v.positive("motor.resistance_ohm", self.resistance_ohm)
        self.bandwidth_Hz = v.positive("sampling.current_loop_bandwidth_Hz", self.bandwidth_Hz)
        self.sample_time_s = v.positive("sampling.current_loop_sample_time_s", self.sample_time_s)
        self.v_max_V = v.positive("sampling.v_max_V", self.v_max_V, allow_inf=True)

    @property
    def gains(self) -> tuple[float, float]:
        """(K_p [V/A], K_i [V/(A s)]) = omega_c (L_a, R_a)."""
        w = 2.0 * math.pi * self.bandwidth_Hz
        return w * self.inductance_H, w * self.resistance_ohm

    def reset(self):
        """The integrator to zero."""
        self._x = 0.0

    def step(self, i_cmd_A: float, i_measured_A: float) -> float:
        """The voltage for the next T_a, V."""
        kp, ki = self.gains
        e = i_cmd_A - i_measured_A
        v_lin = kp * e + self._x
        out = min(max(v_lin, -self.v_max_V), self.v_max_V)
        if not (out != v_lin and math.copysign(1.0, e) == math.copysign(1.0, v_lin - out)):
            self._x += ki * self.sample_time_s * e
        return out
