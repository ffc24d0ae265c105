"""Controller choices for :func:`tsmdob.simulate`: open loop, PI (18) and PI+DOB
(Figure 2 with a Q-filter of form (13)). Each turns into the state-space
controller of :mod:`tsmdob.control.dob`."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..control import QFilter, dob_controller, first_order_coefficients, open_loop_controller, pi_controller
from ..control.dob import ControllerSS, pi_controller_ss
from ..params import _validate as v
from ..params.groups import TSMParams

__all__ = ["OpenLoop", "PI", "PIDOB", "controller_from_name"]


@dataclass(frozen=True)
class OpenLoop:
    """u(t) = r(t): the reference is read as the motor voltage in V."""

    kind = "open_loop"

    def state_space(self) -> ControllerSS:
        return open_loop_controller()


@dataclass(frozen=True)
class PI:
    """C(s) = k_P + k_I/s, eq. (18)."""

    kp_V_per_N: float
    ki_V_per_Ns: float
    kind = "pi"

    def __post_init__(self):
        object.__setattr__(self, "kp_V_per_N", v.nonnegative("controller.kp_V_per_N", self.kp_V_per_N))
        object.__setattr__(self, "ki_V_per_Ns", v.nonnegative("controller.ki_V_per_Ns",
                                                              self.ki_V_per_Ns))

    @classmethod
    def from_params(cls, p: TSMParams) -> PI:
        return cls(p.controller.proportional_gain_V_per_N, p.controller.integral_gain_V_per_Ns)

    def tf(self):
        return pi_controller(self.kp_V_per_N, self.ki_V_per_Ns)

    def state_space(self) -> ControllerSS:
        return pi_controller_ss(self.kp_V_per_N, self.ki_V_per_Ns)


@dataclass(frozen=True)
class PIDOB:
    """PI with the disturbance observer of Figure 2, built on the nominal
    parameters' first-order model P_n (9) and the Q-filter ``q`` (default (20))."""

    pi: PI
    nominal: TSMParams
    q: QFilter = field(default=None)
    kind = "pi_dob"

    def __post_init__(self):
        if self.q is None:
            object.__setattr__(self, "q", QFilter.first_order(
                self.nominal.controller.q_time_constant_s))
        if not isinstance(self.q, QFilter):
            raise ValueError(f"controller.q must be a QFilter, got {self.q!r}")

    @classmethod
    def from_params(cls, nominal: TSMParams, q: QFilter | None = None) -> PIDOB:
        """Table 4 style: gains and tau from ``nominal.controller``, P_n from ``nominal``."""
        return cls(PI.from_params(nominal), nominal, q)

    def state_space(self) -> ControllerSS:
        c = first_order_coefficients(self.nominal)
        C = ((self.pi.kp_V_per_N, self.pi.ki_V_per_Ns), (1.0, 0.0))
        return dob_controller(C, ((c.beta0,), (c.alpha1, c.alpha0)), self.q)


def controller_from_name(name: str, params: TSMParams, nominal: TSMParams | None = None):
    """"open_loop", "pi" (gains of ``nominal or params``) or "pi_dob" (P_n from
    ``nominal``; if omitted, the plant's own first-order model)."""
    design = nominal or params
    if name == "open_loop":
        return OpenLoop()
    if name == "pi":
        return PI.from_params(design)
    if name == "pi_dob":
        return PIDOB.from_params(design)
    raise ValueError(f"controller must be one of open_loop, pi, pi_dob, got {name!r}")
