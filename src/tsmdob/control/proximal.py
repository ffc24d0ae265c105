"""Force control through the proximal tension, with the capstan model outside
(``proximal_pi``): the structure of instruments that cannot carry a distal force sensor.

A load cell at the motor end measures T_in, the tendon's tension where it leaves the motor
pulley (``proximal_tension_N`` of :data:`~tsmdob.control.contract.MEASUREMENTS`). The
capstan model with memory (:class:`~tsmdob.control.feedforward.HysteresisInverse`, after
Do, Tjahjowidodo, Lau and Phee 2014-2015; the branches of (A16)) turns the wanted distal
force r into the proximal tension it needs,

    T_ref = (h / rho_r) r exp(lambda_n s),  s the branch state (+1 pulling, -1 loosening),

and an inner PI holds T_in at T_ref, with the nominal motor's feedforward
u_ff = R_n i + L_n di/dt, i = T_ref / k_t (Kesner and Howe 2011 close the same loop on a
proximal sensor; Phee et al. 2010 use the capstan model for the distal force). The distal
force is never measured: its error is the capstan model's (lambda_n against the plant's
lambda, and the branch state), which the loop cannot see. With a current-mode drive
(``sampling.drive = "current"``) the loop's output is the current command, the
feedforward is i itself and the gains are in A/N and A/(N s).

Gains (:meth:`ProximalTensionPI.by_bandwidth`): on the stall reading T_in = k_t i_a
(k_t = eta n_g K_t / rho_l), so from the voltage the inner plant is k_t / (L s + R); the PI
K_P + K_I / s with K_I / K_P = R / L cancels its pole and gives the loop the crossover
w_c: K_P = w_c L / k_t, K_I = w_c R / k_t (nominal values). On the dynamic coupling T_in
also sees the motor's inertia on the tendon spring, which that design ignores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import validate as v
from ..params.groups import TSMParams
from .contract import Capabilities
from .discrete import discretise
from .feedforward import HysteresisInverse
from .registry import check_options

__all__ = ["ProximalTensionPI", "ProximalSampled", "TensionReference", "DEFAULT_BANDWIDTH_HZ"]

#: the inner tension loop's crossover when [controller] sets no gains, Hz
DEFAULT_BANDWIDTH_HZ = 200.0
_KP, _KI = "proximal_tension_proportional_gain_V_per_N", "proximal_tension_integral_gain_V_per_Ns"


@dataclass(frozen=True)
class ProximalTensionPI:
    """The proximal tension loop of the module's docstring.

    Parameters
    ----------
    kp_V_per_N, ki_V_per_Ns : float
        The inner PI's gains on T_ref - T_in (V/N and V/(N s); A/N and A/(N s) with a
        current-mode drive), >= 0.
    model : HysteresisInverse
        The capstan model with memory on the nominal parameters (lambda_n, the link, the
        motor of the feedforward).

    Raises
    ------
    ValueError
        If a gain is negative or not finite, or ``model`` is not a HysteresisInverse.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> c = ProximalTensionPI.by_bandwidth(load_preset("lee2025-nominal"))
    >>> c.capabilities.measurements
    ('proximal_tension_N',)
    """

    kp_V_per_N: float
    ki_V_per_Ns: float
    model: HysteresisInverse
    kind = "proximal_pi"
    #: the sampled loop only (it reads the proximal load cell); no certificate (the distal
    #: force is outside the loop); design may tune the inner gains
    capabilities = Capabilities(continuous=False, sampled=True, measurements=("proximal_tension_N",),
                                tunable=(_KP, _KI))

    def __post_init__(self):
        object.__setattr__(self, "kp_V_per_N", v.nonnegative(f"controller.{_KP}", self.kp_V_per_N))
        object.__setattr__(self, "ki_V_per_Ns", v.nonnegative(f"controller.{_KI}", self.ki_V_per_Ns))
        if not isinstance(self.model, HysteresisInverse):
            raise ValueError(f"controller.model must be a HysteresisInverse, got {self.model!r}")

    @staticmethod
    def bandwidth_gains(nominal: TSMParams, bandwidth_Hz: float = DEFAULT_BANDWIDTH_HZ) -> tuple[float, float]:
        """(K_P, K_I) = (w_c L / k_t, w_c R / k_t) of the module's docstring, nominal values."""
        w = 2.0 * math.pi * v.positive("bandwidth_Hz", bandwidth_Hz)
        kt = nominal.torque_to_tension_N_per_A
        return w * nominal.motor.inductance_H / kt, w * nominal.motor.resistance_ohm / kt

    @classmethod
    def by_bandwidth(cls, nominal: TSMParams, bandwidth_Hz: float = DEFAULT_BANDWIDTH_HZ) -> ProximalTensionPI:
        """The loop with :meth:`bandwidth_gains` on ``nominal``."""
        return cls(*cls.bandwidth_gains(nominal, bandwidth_Hz), HysteresisInverse(nominal))

    @classmethod
    def from_params(cls, p: TSMParams, q=None, **options) -> ProximalTensionPI:
        """The gains of ``p.controller`` (both 0: :meth:`bandwidth_gains` at
        :data:`DEFAULT_BANDWIDTH_HZ`), the capstan model on ``p`` (``q`` is accepted and unused)."""
        check_options("proximal_pi", options, ())
        if not isinstance(p, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {p!r}")
        kp, ki = getattr(p.controller, _KP), getattr(p.controller, _KI)
        if kp == 0.0 and ki == 0.0:
            kp, ki = cls.bandwidth_gains(p)
        return cls(kp, ki, HysteresisInverse(p))

    def state_space(self):
        """None: the loop reads the proximal load cell, which the continuous engine does not pass."""
        raise ValueError("proximal_pi reads the proximal tension sensor: it runs in the sampled-data loop only "
                         "(give a [sampling] table, or call tsmdob.sim.simulate_sampled)")

    def loop(self, settings=None) -> None:
        """None: the distal force is outside the loop, so there is no force loop to certify."""
        return None

    def sampled_controller(self, settings) -> ProximalSampled:
        """The discrete loop at ``settings.sample_time_s`` by ``settings.method``."""
        pi = discretise([self.kp_V_per_N, self.ki_V_per_Ns], [1.0, 0.0], settings.sample_time_s, settings.method)
        limit = settings.current_limit_A if settings.drive == "current" else settings.v_max_V
        return ProximalSampled(self.model, pi, settings.sample_time_s, limit, settings.anti_windup,
                               settings.drive == "current")


@dataclass
class TensionReference:
    """T_ref from the sampled reference: the capstan model's branch state advanced by each
    sample's r (backward differences, as the sampled feedforwards), then
    T_ref = (h / rho_r) r exp(lambda_n s) (:class:`HysteresisInverse`)."""

    model: HysteresisInverse
    sample_time_s: float
    branch: float = 0.0
    previous: float | None = None

    def reset(self):
        """No branch (s = 0), no previous reference."""
        self.branch, self.previous = 0.0, None

    def __call__(self, r: float) -> float:
        """Advance the branch state by ``r`` and return T_ref, N."""
        self.branch = self.model.branch_step(self.branch, self.previous, r, self.sample_time_s)
        self.previous = r
        return float(self.model.tension_on_branch(r, self.branch))


@dataclass
class ProximalSampled:
    """The sampled proximal loop: ``step(r, [T_in])`` -> (u, 0). The branch state and T_ref
    from the sampled reference (backward differences, as the sampled feedforwards), the
    feedforward, and the PI block (A, B, C, D) on T_ref - T_in; its integrator is held
    while the output saturates and the error would drive it further (conditional
    integration)."""

    model: HysteresisInverse
    pi: tuple
    sample_time_s: float
    limit: float
    anti_windup: bool
    current_mode: bool
    kind: str = "proximal_pi"
    state: dict = field(default_factory=dict)

    def __post_init__(self):
        self.tension_reference = TensionReference(self.model, self.sample_time_s)
        self.reset()

    def reset(self):
        """The integrator and the branch state to zero, no previous reference."""
        self.state = {"x": np.zeros(self.pi[0].shape[0]), "i": None}
        self.tension_reference.reset()

    def step(self, r: float, y) -> tuple[float, float]:
        """One sample: (the voltage or current command, 0) from r and y = (T_in measured,)."""
        st = self.state
        t_ref = self.tension_reference(r)
        i = t_ref / self.model.nominal.torque_to_tension_N_per_A
        di = 0.0 if st["i"] is None else (i - st["i"]) / self.sample_time_s
        st["i"] = i
        m = self.model.nominal.motor
        u_ff = i if self.current_mode else m.resistance_ohm * i + m.inductance_H * di
        A, B, C, D = self.pi
        e = t_ref - float(y[0])
        u_lin = u_ff + float((C @ st["x"])[0] + D[0, 0] * e)
        u = min(max(u_lin, -self.limit), self.limit)
        if not (self.anti_windup and u != u_lin and np.sign(e) == np.sign(u_lin - u)):
            st["x"] = A @ st["x"] + B[:, 0] * e
        return u, 0.0
