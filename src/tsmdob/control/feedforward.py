"""Capstan feedforward (after Kesner and Howe 2011, and Phee et al. 2010), and the inverse
hysteresis compensation with memory (:class:`HysteresisInverse`, after Do et al.): the proximal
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

from ..params import validate as v
from ..params.groups import TSMParams
from .contract import Capabilities, LoopParts, capabilities_of, loop_of
from .discrete import DiscreteController
from .dob import ControllerSS, zero_controller

__all__ = ["CapstanFeedforward", "HysteresisInverse", "branch_state"]


@dataclass(frozen=True)
class CapstanFeedforward:
    """Capstan feedforward on the nominal plant, alone or added to a feedback controller.

    The voltage u_ff = R_n i + L_n di/dt with i = T_in / k_t and
    T_in = (h / rho_r) r exp(lambda_n tanh(r'/r'_s)), from (A16) and the stall motor (7),
    all with the nominal parameters.

    Parameters
    ----------
    nominal : TSMParams
        The nominal parameters (lambda_n, the link and the motor).
    feedback : object, optional
        A feedback controller of the contract (with ``state_space()``, e.g.
        :class:`~tsmdob.control.PI`); None: the feedforward alone.
    reversal_rate_N_per_s : float, default 1.0
        r'_s of the smooth sign tanh(r'/r'_s), N/s: the rate of the reference below which the
        feedforward moves between the pulling and the loosening capstan.

    Raises
    ------
    ValueError
        If ``nominal`` is not a TSMParams, ``feedback`` has no ``state_space()``, or the
        reversal rate is not positive.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> from tsmdob.control import PI
    >>> nom = load_preset("lee2025-nominal")
    >>> CapstanFeedforward(nom, feedback=PI.from_params(nom)).kind
    'pi_capstan_ff'
    """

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
        """The controller's name: ``"capstan_ff"``, or ``"<feedback>_capstan_ff"`` with a feedback controller."""
        return "capstan_ff" if self.feedback is None else f"{self.feedback.kind}_capstan_ff"

    @property
    def continuous(self) -> bool:
        """Whether the continuous engine can run it: not with a DOB as the feedback, which
        must see the feedforward as part of its applied voltage (the sampled-data loop
        does that; the engine adds the feedforward at the plant input, where a DOB would
        estimate it as a disturbance and cancel it)."""
        return self.feedback is None or not capabilities_of(self.feedback).dob

    @property
    def capabilities(self) -> Capabilities:
        """Its own sampled controller and the feedforward voltage; the continuous engine
        without a DOB; the feedback's DOB and tunable gains; not exportable (no finite-state
        linear form)."""
        fb = Capabilities(continuous=False) if self.feedback is None else capabilities_of(self.feedback)
        return Capabilities(continuous=self.continuous, sampled=True, feedforward=True, dob=fb.dob,
                            tunable=fb.tunable)

    def loop(self) -> LoopParts | None:
        """The feedback's loop (the feedforward does not change it), None without feedback."""
        return None if self.feedback is None else loop_of(self.feedback)

    def state_space(self) -> ControllerSS:
        """The feedback part (u = 0 without one); the feedforward enters as a voltage."""
        if not self.continuous:
            raise ValueError(f"{self.kind}: a DOB with feedforward runs in the sampled-data loop "
                             "(simulate_sampled, or a [sampling] table), where the DOB sees the feedforward as "
                             "part of the voltage it applies")
        if self.feedback is None:
            return zero_controller()
        ss = self.feedback.state_space()
        return ControllerSS(ss.A, ss.B, ss.C, ss.D, self.kind)

    def proximal_tension(self, r, rdot):
        """T_in = (h / rho_r) r exp(lambda_n tanh(r' / r'_s)), N."""
        return self.tension_on_branch(r, np.tanh(np.asarray(rdot, float) / self.reversal_rate_N_per_s))

    def tension_on_branch(self, r, s):
        """T_in = (h / rho_r) r exp(lambda_n s) for the branch state s in [-1, 1] (+1: the
        pulling branch of (A16), -1: the loosening one), N."""
        p = self.nominal
        return np.asarray(r, float) / p.link.force_per_tension * np.exp(p.friction_exponent * np.asarray(s, float))

    def branch(self, t, r) -> np.ndarray:
        """The branch state s(t) on the grid: tanh(r' / r'_s) (derivative by ``numpy.gradient``)."""
        return np.tanh(np.gradient(r, t) / self.reversal_rate_N_per_s)

    def branch_step(self, s_prev, r_prev, r, sample_time_s: float) -> float:
        """The branch state at the next sample of the sampled-data loop (backward difference)."""
        return 0.0 if r_prev is None else math.tanh((r - r_prev) / sample_time_s / self.reversal_rate_N_per_s)

    def feedforward_voltage(self, t, r) -> np.ndarray:
        """u_ff on a time grid ``t`` for the reference values ``r`` there, V (derivatives
        by ``numpy.gradient``)."""
        t, r = np.asarray(t, float), np.asarray(r, float)
        if t.size < 2:
            return np.zeros_like(r)
        i = self.tension_on_branch(r, self.branch(t, r)) / self.nominal.torque_to_tension_N_per_A
        m = self.nominal.motor
        return m.resistance_ohm * i + m.inductance_H * np.gradient(i, t)

    def sampled_controller(self, settings):
        """The sampled-data form: the feedback's discrete controller plus the feedforward
        from the sampled reference (backward differences), limited to the voltage limit."""
        inner = None if self.feedback is None else DiscreteController.build(self.feedback, settings)
        return _SampledFeedforward(self, inner, settings.sample_time_s, settings.v_max_V)


def branch_state(r, width_N: float, s0: float = 0.0) -> np.ndarray:
    """The rate-independent branch state of the inverse hysteresis on the samples of a
    reference ``r``: ds = (sgn(dr) - s) abs(dr) / w, integrated exactly over each sample,

        s(k+1) = sgn(dr) - (sgn(dr) - s(k)) exp(-abs(dr) / w),

    so s moves from one capstan branch (-1 loosening, +1 pulling) to the other over a
    change of the reference of a few ``width_N`` after each reversal, and holds while the
    reference holds (numpy reference of the loop; a Python loop over the samples)."""
    r = np.asarray(r, float)
    out = np.empty_like(r)
    s = float(s0)
    out[0] = s
    dr = np.diff(r)
    decay = np.exp(-np.abs(dr) / width_N)
    sg = np.sign(dr)
    for k in range(dr.size):
        s = sg[k] - (sg[k] - s) * decay[k]
        out[k + 1] = s
    return out


@dataclass(frozen=True)
class HysteresisInverse(CapstanFeedforward):
    """Inverse hysteresis compensation with memory (after Do, Tjahjowidodo, Lau and Phee, 2014-2015).

    The TSM's force hysteresis from T_in to T_out is modelled as the capstan's backlash-like
    loop with branch slopes e^-lambda (pulling) and e^+lambda (loosening) of (A16), and
    inverted as a feedforward with memory: T_in = (h / rho_r) r exp(lambda_n s), where the
    branch state s (:func:`branch_state`) crosses the band over ``transition_N`` of
    reference change after a reversal and keeps its branch while the reference holds (the
    capstan feedforward's tanh(r'/r'_s) falls back to the middle of the band at every hold).

    Parameters
    ----------
    nominal : TSMParams
        The nominal parameters; lambda_n from them (or from identification).
    feedback : object, optional
        A feedback controller of the contract (e.g. PI); None: the feedforward alone.
    reversal_rate_N_per_s : float, default 1.0
        As for :class:`CapstanFeedforward`.
    transition_N : float, default 0.05
        The reference change, N, over which s moves from one branch to the other.

    Raises
    ------
    ValueError
        As :class:`CapstanFeedforward`, or if ``transition_N`` is not positive.
    """

    transition_N: float = 0.05

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "transition_N", v.positive("controller.transition_N", self.transition_N))

    @property
    def kind(self) -> str:
        """The controller's name: ``"hysteresis_ff"``, or ``"<feedback>_hysteresis_ff"`` with a feedback controller."""
        return "hysteresis_ff" if self.feedback is None else f"{self.feedback.kind}_hysteresis_ff"

    def branch(self, t, r) -> np.ndarray:
        """s on the grid: :func:`branch_state`, evaluated every 10 us at most (the loop in
        Python stays cheap at 1 us steps) and interpolated."""
        t, r = np.asarray(t, float), np.asarray(r, float)
        every = max(1, int(round(1e-5 / (t[1] - t[0])))) if t.size > 1 else 1
        idx = np.unique(np.r_[np.arange(0, t.size, every), t.size - 1])  # the last point always
        return np.interp(t, t[idx], branch_state(r[idx], self.transition_N))

    def branch_step(self, s_prev, r_prev, r, sample_time_s: float) -> float:
        """The branch state s after a sample from ``r_prev`` to ``r`` (N), starting from ``s_prev``
        (0 at the first sample)."""
        if r_prev is None:
            return 0.0
        dr = r - r_prev
        sg = math.copysign(1.0, dr) if dr != 0.0 else 0.0
        return sg - (sg - s_prev) * math.exp(-abs(dr) / self.transition_N)


class _SampledFeedforward:
    def __init__(self, ff: CapstanFeedforward, inner, sample_time_s: float, v_max_V: float):
        self.ff, self.inner, self.Ts, self.v_max_V = ff, inner, sample_time_s, v_max_V
        self.kind = ff.kind
        self.reset()

    def reset(self):
        self.r_prev = None
        self.i_prev = None
        self.s = 0.0
        if self.inner is not None:
            self.inner.reset()

    def step(self, r: float, y: float) -> tuple[float, float]:
        self.s = self.ff.branch_step(self.s, self.r_prev, r, self.Ts)
        i = float(self.ff.tension_on_branch(r, self.s)) / self.ff.nominal.torque_to_tension_N_per_A
        di = 0.0 if self.i_prev is None else (i - self.i_prev) / self.Ts
        self.r_prev, self.i_prev = r, i
        m = self.ff.nominal.motor
        u_ff = m.resistance_ohm * i + m.inductance_H * di
        if self.inner is not None:  # the feedback (a DOB included) sees the feedforward in its applied voltage
            return self.inner.step(r, y, u_extra=u_ff)
        u = u_ff
        if math.isfinite(self.v_max_V):
            u = min(max(u, -self.v_max_V), self.v_max_V)
        return u, 0.0
