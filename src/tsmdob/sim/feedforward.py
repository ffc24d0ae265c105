"""Capstan feedforward (after Kesner and Howe 2011, and Phee et al. 2010): the proximal
tension the capstan needs for the wanted distal force, sent through the nominal motor
model as a voltage.

From F_ext = (rho_r / h) T_out and T_out = T_in exp(-lambda sgn(xi')) (A16), the tension
at the motor for a reference r is T_in = (h / rho_r) r exp(lambda_n s(r')), where the
sign of the motion follows the reference's slope through a smooth change of direction,
s = tanh(r' / r'_s). The nominal stall motor (7) then needs the current i = T_in / k_t
(k_t = eta n_g K_t / rho_l) and the voltage

    u_ff = R_n i + L_n di/dt,

all with the nominal parameters. The feedforward depends on the reference alone, so the
continuous engine adds it at the plant input as a known voltage; the sampled-data loop
evaluates it once per sample from the sampled reference (backward differences). It has
no finite-state linear form, so ``export-c`` refuses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control.dob import ControllerSS, zero_controller
from ..params import validate as v
from ..params.groups import TSMParams

__all__ = ["CapstanFeedforward"]


@dataclass(frozen=True)
class CapstanFeedforward:
    """Capstan feedforward on the nominal plant, alone (``feedback=None``) or added to a
    feedback controller of the contract (e.g. :class:`~tsmdob.sim.PI`).

    ``reversal_rate_N_per_s`` is r'_s of the smooth sign tanh(r'/r'_s): the rate of the
    reference below which the feedforward moves between the pulling and the loosening
    capstan."""

    nominal: TSMParams
    feedback: object = None
    reversal_rate_N_per_s: float = 1.0

    def __post_init__(self):
        if not isinstance(self.nominal, TSMParams):
            raise ValueError(f"controller.nominal must be a TSMParams, got {self.nominal!r}")
        if self.feedback is not None and not hasattr(self.feedback, "state_space"):
            raise ValueError(f"controller.feedback must be a controller with state_space(), got {self.feedback!r}")
        object.__setattr__(self, "reversal_rate_N_per_s",
                           v.positive("controller.reversal_rate_N_per_s", self.reversal_rate_N_per_s))

    @property
    def kind(self) -> str:
        return "capstan_ff" if self.feedback is None else f"{self.feedback.kind}_capstan_ff"

    def state_space(self) -> ControllerSS:
        """The feedback part (u = 0 without one); the feedforward enters as a voltage."""
        if self.feedback is None:
            return zero_controller()
        ss = self.feedback.state_space()
        return ControllerSS(ss.A, ss.B, ss.C, ss.D, self.kind)

    def proximal_tension(self, r, rdot):
        """T_in = (h / rho_r) r exp(lambda_n tanh(r' / r'_s)), N."""
        p = self.nominal
        s = np.tanh(np.asarray(rdot, float) / self.reversal_rate_N_per_s)
        return np.asarray(r, float) / p.link.force_per_tension * np.exp(p.friction_exponent * s)

    def feedforward_voltage(self, t, r) -> np.ndarray:
        """u_ff on a time grid ``t`` for the reference values ``r`` there, V (derivatives
        by ``numpy.gradient``)."""
        t, r = np.asarray(t, float), np.asarray(r, float)
        if t.size < 2:
            return np.zeros_like(r)
        i = self.proximal_tension(r, np.gradient(r, t)) / self.nominal.torque_to_tension_N_per_A
        m = self.nominal.motor
        return m.resistance_ohm * i + m.inductance_H * np.gradient(i, t)

    def sampled_controller(self, settings):
        """The sampled-data form: the feedback's discrete controller plus the feedforward
        from the sampled reference (backward differences), limited to the voltage limit."""
        from .sampled import DiscreteController

        inner = None if self.feedback is None else DiscreteController.build(self.feedback, settings)
        return _SampledFeedforward(self, inner, settings.sample_time_s, settings.v_max_V)


class _SampledFeedforward:
    def __init__(self, ff: CapstanFeedforward, inner, sample_time_s: float, v_max_V: float):
        self.ff, self.inner, self.Ts, self.v_max_V = ff, inner, sample_time_s, v_max_V
        self.kind = ff.kind
        self.reset()

    def reset(self):
        self.r_prev = None
        self.i_prev = None
        if self.inner is not None:
            self.inner.reset()

    def step(self, r: float, y: float) -> tuple[float, float]:
        u_fb, d_hat = self.inner.step(r, y) if self.inner is not None else (0.0, 0.0)
        rdot = 0.0 if self.r_prev is None else (r - self.r_prev) / self.Ts
        i = float(self.ff.proximal_tension(r, rdot)) / self.ff.nominal.torque_to_tension_N_per_A
        di = 0.0 if self.i_prev is None else (i - self.i_prev) / self.Ts
        self.r_prev, self.i_prev = r, i
        m = self.ff.nominal.motor
        u = u_fb + m.resistance_ohm * i + m.inductance_H * di
        if math.isfinite(self.v_max_V):
            u = min(max(u, -self.v_max_V), self.v_max_V)
        return u, d_hat
