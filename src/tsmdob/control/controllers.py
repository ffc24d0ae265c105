"""The built-in controllers (open loop, PI, PI+DOB, P+DOB) and the controller contract.

The contract: a controller is any object with

* ``kind`` (a short name for results and tables), and
* ``state_space()`` returning a :class:`~tsmdob.control.ControllerSS`
  (x' = A x + B [r, y], [u, d_hat] = C x + D [r, y]): this is all ``simulate``,
  ``simulate_batch`` and sweeps need; the engine advances it inside its implicit step;
* for sampled-data control and C export, ``discrete_blocks(sample_time_s, method)``
  returning the discretised blocks {"C": outer controller on e, "F1": Q P_n^-1 on y,
  "F2": Q on the applied u} (F1/F2 only with a DOB), each (A, B, C, D); or, for a
  controller that is not linear, ``sampled_controller(settings)`` returning an object
  with ``step(r, y) -> (u, d_hat)``, ``reset()`` and ``kind`` that the sampled-data
  loop calls once per sample.

TOML and the CLI name controllers through one registry,
:data:`tsmdob.control.registry.CONTROLLERS` (:func:`~tsmdob.control.registry.register_controller`,
:func:`~tsmdob.control.registry.controller_from_name`); this module registers the
built-in ones: open loop, PI (18), PI+DOB (Figure 2 with a Q-filter of form (13)), P+DOB
and the feedforwards of :mod:`tsmdob.control.feedforward`. The discrete runtime
(:mod:`tsmdob.control.discrete`) runs ``discrete_blocks``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..params import validate as v
from ..params.groups import TSMParams
from .cascade import CascadePI
from .cascade_dob import CascadePIDOB
from .contract import Capabilities, LoopParts
from .discrete import discretise, dob_blocks
from .dob import ControllerSS, dob_controller, dob_equivalent, open_loop_controller, pi_controller_ss
from .feedforward import CapstanFeedforward, HysteresisInverse
from .hinf import HinfMixsyn
from .lqg import LQGServo
from .plant_tf import compliance_aware_coefficients, dynamic_model_polys, first_order_coefficients
from .proximal import ProximalTensionPI
from .proximal_cascade import ProximalCascade
from .qfilter import QFilter, pi_controller
from .registry import check_options, register_controller

__all__ = ["OpenLoop", "PI", "PIDOB", "PDOB", "NOMINAL_MODELS"]

_KP, _KI, _TAU = "proportional_gain_V_per_N", "integral_gain_V_per_Ns", "q_time_constant_s"

#: The nominal models a DOB can invert: the first-order (9), the compliance-aware first
#: order, and the dynamic coupling's relative-degree-3 model (needs a Q of relative degree >= 3).
NOMINAL_MODELS = ("first_order", "compliance_aware", "dynamic")
@dataclass(frozen=True)
class OpenLoop:
    """u(t) = r(t): the reference is read as the motor voltage in V.

    No parameters and no states; registered as ``"open_loop"``.

    Examples
    --------
    >>> OpenLoop().state_space().nstates
    0
    """

    kind = "open_loop"
    #: the continuous engine only: no loop, nothing to tune or export
    capabilities = Capabilities()

    def state_space(self) -> ControllerSS:
        """The static pass-through controller u = r (r read as volts)."""
        return open_loop_controller()

    def loop(self) -> None:
        """None: open loop has no feedback loop to certify."""
        return None


@dataclass(frozen=True)
class PI:
    """The PI controller C(s) = k_P + k_I/s of eq. (18) on the force error e = r - y.

    Parameters
    ----------
    kp_V_per_N : float
        Proportional gain k_P >= 0, V/N (Table 4: 0.1).
    ki_V_per_Ns : float
        Integral gain k_I >= 0, V/(N s) (Table 4: 1000).

    Raises
    ------
    ValueError
        If a gain is negative or not a finite number.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> PI.from_params(load_preset("lee2025-nominal"))
    PI(kp_V_per_N=0.1, ki_V_per_Ns=1000.0)
    >>> PI(0.1, 1000.0).state_space().nstates
    1
    """

    kp_V_per_N: float
    ki_V_per_Ns: float
    kind = "pi"
    #: continuous and discrete, exportable; design tunes k_P and k_I
    capabilities = Capabilities(discrete=True, exportable=True, tunable=(_KP, _KI))

    def __post_init__(self):
        object.__setattr__(self, "kp_V_per_N", v.nonnegative("controller.kp_V_per_N", self.kp_V_per_N))
        object.__setattr__(self, "ki_V_per_Ns", v.nonnegative("controller.ki_V_per_Ns",
                                                              self.ki_V_per_Ns))

    @classmethod
    def from_params(cls, p: TSMParams, q: QFilter | None = None, **options) -> PI:
        """Gains of ``p.controller`` (``q`` is accepted and unused, as for every factory). PI
        takes no options: any raises ``ValueError`` naming it (the gains come from
        ``p.controller``; ``PI(kp, ki)`` sets them directly)."""
        check_options("pi", options, ())
        if not isinstance(p, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {p!r}")
        return cls(p.controller.proportional_gain_V_per_N, p.controller.integral_gain_V_per_Ns)

    def tf(self):
        """C(s) = k_P + k_I/s of eq. (18) as a python-control transfer function (V/N)."""
        return pi_controller(self.kp_V_per_N, self.ki_V_per_Ns)

    def loop(self) -> LoopParts:
        """The loop of the certificate: C(s) of eq. (18), no DOB."""
        return LoopParts(self.tf())

    def state_space(self) -> ControllerSS:
        """The controller contract's state-space form of eq. (18): inputs (r, y), outputs (u, d_hat = 0)."""
        return pi_controller_ss(self.kp_V_per_N, self.ki_V_per_Ns)

    def discrete_blocks(self, sample_time_s: float, method: str) -> dict:
        """``{"C": (A, B, C, D)}``: C(s) of eq. (18) discretised at ``sample_time_s`` (s) by ``method``."""
        return {"C": discretise([self.kp_V_per_N, self.ki_V_per_Ns], [1.0, 0.0], sample_time_s, method)}


def check_dob_fields(ctrl):
    """Validate a DOB controller's ``nominal``, ``nominal_model`` and ``q`` (default: Q of
    (20) with the nominal's tau), shared by :class:`PIDOB` and :class:`PDOB`."""
    if not isinstance(ctrl.nominal, TSMParams):
        raise ValueError(f"controller.nominal must be a TSMParams (the nominal plant of P_n), got {ctrl.nominal!r}")
    v.choice("controller.nominal_model", ctrl.nominal_model, NOMINAL_MODELS)
    if ctrl.q is None:
        object.__setattr__(ctrl, "q", QFilter.first_order(ctrl.nominal.controller.q_time_constant_s))
    if not isinstance(ctrl.q, QFilter):
        raise ValueError(f"controller.q must be a QFilter, got {ctrl.q!r}")


def dob_nominal_coefficients(nominal: TSMParams, nominal_model: str):
    """(beta_0n, alpha_1n, alpha_0n) of the first-order P_n a DOB inverts: the model (9),
    or the compliance-aware one."""
    if nominal_model == "compliance_aware":
        return compliance_aware_coefficients(nominal)
    if nominal_model == "dynamic":
        raise ValueError("the dynamic nominal model has no first-order coefficients; use nominal_polys()")
    return first_order_coefficients(nominal)


def dob_nominal_polys(nominal: TSMParams, nominal_model: str) -> tuple[tuple, tuple]:
    """(N_n, D_n) of the P_n a DOB inverts (highest power first): (beta_0n,) and
    (alpha_1n, alpha_0n) for the first-order models, the dynamic coupling's cubic model
    (:func:`tsmdob.control.plant_tf.dynamic_model_polys`) for ``"dynamic"``."""
    if nominal_model == "dynamic":
        N, D = dynamic_model_polys(nominal)
        return tuple(map(float, N)), tuple(map(float, D))
    c = dob_nominal_coefficients(nominal, nominal_model)
    return (c.beta0,), (c.alpha1, c.alpha0)


@dataclass(frozen=True)
class PIDOB:
    """PI (18) with the disturbance observer of Figure 2 on the nominal model P_n.

    The plant input is u = u_c - d_hat with u_c = C e and d_hat = Q P_n^-1 y - Q u.

    Parameters
    ----------
    pi : PI
        The outer controller C(s) of eq. (18).
    nominal : TSMParams
        The nominal parameters of P_n (eq. (9)).
    q : QFilter, optional
        The Q-filter of (13). Default: Q of (20), 1/(tau s + 1), with the nominal's
        ``controller.q_time_constant_s``.
    nominal_model : {"first_order", "compliance_aware", "dynamic"}, default "first_order"
        The P_n the DOB inverts: eq. (9) (the paper), the first-order model with the
        stretch's back-EMF (alpha_1 + L_s, :func:`tsmdob.control.compliance_aware_plant`), or
        the dynamic coupling's cubic model.

    Raises
    ------
    ValueError
        If ``pi`` is not a PI, ``nominal`` not a TSMParams, ``nominal_model`` unknown, or
        ``q``'s relative degree below P_n's.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> ctrl = PIDOB.from_params(load_preset("lee2025-nominal"))  # Table 4, Q of (20)
    >>> ctrl.q.tau_s, ctrl.state_space().nstates
    (0.001, 3)
    """

    pi: PI
    nominal: TSMParams
    q: QFilter = field(default=None)
    #: P_n: "first_order" (eq. (9), the paper) or "compliance_aware" (alpha_1 + L_s, the
    #: stretch's back-EMF included: :func:`tsmdob.control.compliance_aware_plant`)
    nominal_model: str = "first_order"
    kind = "pi_dob"
    #: continuous and discrete, a DOB loop, exportable; design tunes k_P, k_I and tau
    capabilities = Capabilities(discrete=True, dob=True, exportable=True, tunable=(_KP, _KI, _TAU))

    def __post_init__(self):
        if not isinstance(self.pi, PI):
            raise ValueError(f"controller.pi must be a PI, got {self.pi!r}")
        check_dob_fields(self)

    @classmethod
    def from_params(cls, nominal: TSMParams, q: QFilter | None = None, nominal_model: str = "first_order",
                    **options) -> PIDOB:
        """Table 4 style: gains and tau from ``nominal.controller``, P_n from ``nominal``. Its
        one option is ``nominal_model``; any other raises ``ValueError`` naming it."""
        check_options("pi_dob", options, ("nominal_model",))
        if not isinstance(nominal, TSMParams):
            raise ValueError(f"nominal must be a TSMParams (e.g. tsmdob.load_preset('lee2025-nominal')), "
                             f"got {nominal!r}")
        return cls(PI.from_params(nominal), nominal, q, nominal_model)

    def nominal_coefficients(self):
        """(beta_0n, alpha_1n, alpha_0n) of the first-order P_n this DOB inverts."""
        return dob_nominal_coefficients(self.nominal, self.nominal_model)

    def nominal_polys(self):
        """(N_n, D_n) of the P_n this DOB inverts."""
        return dob_nominal_polys(self.nominal, self.nominal_model)

    def loop(self) -> LoopParts:
        """The loop of the certificate: C(s) of eq. (18), Q and P_n."""
        import control

        return LoopParts(self.pi.tf(), self.q, control.tf(*self.nominal_polys()))

    def state_space(self) -> ControllerSS:
        """The state-space form of Figure 2: PI of (18), P_n and Q, inputs (r, y), outputs (u, d_hat)."""
        C = ((self.pi.kp_V_per_N, self.pi.ki_V_per_Ns), (1.0, 0.0))
        return dob_controller(C, self.nominal_polys(), self.q)

    def equivalent(self):
        """(K_r, K_y): this controller as u = K_r r - K_y y (:func:`tsmdob.control.dob_equivalent`)."""
        return dob_equivalent(self.pi.tf(), self.nominal_polys(), self.q)

    def discrete_blocks(self, sample_time_s: float, method: str) -> dict:
        """The discrete blocks ``C`` (PI), ``F1`` (Q P_n^-1) and ``F2`` (Q) at ``sample_time_s`` (s) by ``method``."""
        return {**self.pi.discrete_blocks(sample_time_s, method),
                **dob_blocks(self.nominal_polys(), self.q, sample_time_s, method)}


@dataclass(frozen=True)
class PDOB:
    """A proportional outer controller with the DOB of Figure 2 and a static reference feedforward.

    u_c = k_P e + r / P_n(0), and the plant input u = u_c - d_hat.

    The DOB with a unity-DC Q makes the loop's low-frequency behaviour that of P_n for
    any plant of the set (1/(1 - Q) is an integrator), so at DC y = P_n(0) u_c and
    y = r exactly: the DOB supplies the integral action, and the loop stays type 1
    instead of PI+DOB's type 2 (K_y = (k_P + Q P_n^-1)/(1 - Q) has one pole at 0). This
    is the "do not double the integral action" structure of the DOB literature (e.g.
    Shim and Jo's analysis; Ohnishi's original DOB is a P-type inner loop).

    Parameters
    ----------
    kp_V_per_N : float
        Proportional gain k_P >= 0, V/N (:meth:`from_params`: Table 4's k_P).
    nominal : TSMParams
        The nominal parameters of P_n (eq. (9)).
    q : QFilter, optional
        The Q-filter of (13). Default: Q of (20) with the nominal's tau.
    nominal_model : {"first_order", "compliance_aware", "dynamic"}, default "first_order"
        The P_n the DOB inverts, as for :class:`PIDOB`.
    reference_feedforward : bool, default True
        Add the static reference feedforward r / P_n(0) (off where another feedforward, e.g.
        the capstan's, supplies the voltage the reference needs).

    Raises
    ------
    ValueError
        If k_P is negative, ``nominal`` not a TSMParams, ``nominal_model`` unknown, or
        ``q``'s relative degree below P_n's.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> ctrl = PDOB.from_params(load_preset("lee2025-nominal"))
    >>> ctrl.kind, ctrl.state_space().nstates
    ('p_dob', 2)
    """

    kp_V_per_N: float
    nominal: TSMParams
    q: QFilter = field(default=None)
    nominal_model: str = "first_order"
    #: the static reference feedforward r / P_n(0) (off where another feedforward, e.g. the
    #: capstan's, supplies the voltage the reference needs)
    reference_feedforward: bool = True
    kind = "p_dob"
    #: continuous and discrete, a DOB loop, exportable; design tunes k_P and tau
    capabilities = Capabilities(discrete=True, dob=True, exportable=True, tunable=(_KP, _TAU))

    def __post_init__(self):
        object.__setattr__(self, "kp_V_per_N", v.nonnegative("controller.kp_V_per_N", self.kp_V_per_N))
        check_dob_fields(self)

    @classmethod
    def from_params(cls, nominal: TSMParams, q: QFilter | None = None, nominal_model: str = "first_order",
                    **options) -> PDOB:
        """k_P and tau from ``nominal.controller`` (Table 4's k_P), P_n from ``nominal``. Its
        one option is ``nominal_model``; any other raises ``ValueError`` naming it."""
        check_options("p_dob", options, ("nominal_model",))
        if not isinstance(nominal, TSMParams):
            raise ValueError(f"nominal must be a TSMParams, got {nominal!r}")
        return cls(nominal.controller.proportional_gain_V_per_N, nominal, q, nominal_model)

    def nominal_coefficients(self):
        """(beta_0n, alpha_1n, alpha_0n) of the first-order P_n this DOB inverts."""
        return dob_nominal_coefficients(self.nominal, self.nominal_model)

    def nominal_polys(self):
        """(N_n, D_n) of the P_n this DOB inverts."""
        return dob_nominal_polys(self.nominal, self.nominal_model)

    def loop(self) -> LoopParts:
        """The loop of the certificate: C(s) = k_P, Q and P_n (the reference feedforward
        is outside the loop)."""
        import control

        return LoopParts(control.tf([self.kp_V_per_N], [1.0]), self.q, control.tf(*self.nominal_polys()))

    @property
    def reference_gain_V_per_N(self) -> float:
        """1 / P_n(0) (= alpha_0n / beta_0n for the first-order models), V/N; 0 without the
        reference feedforward."""
        if not self.reference_feedforward:
            return 0.0
        N, D = self.nominal_polys()
        return D[-1] / N[-1]

    def state_space(self) -> ControllerSS:
        """The state-space form: k_P e + r/P_n(0) with the DOB of Figure 2, inputs (r, y), outputs (u, d_hat)."""
        ss = dob_controller(((self.kp_V_per_N,), (1.0,)), self.nominal_polys(), self.q,
                            reference_gain=self.reference_gain_V_per_N)
        return ControllerSS(ss.A, ss.B, ss.C, ss.D, self.kind)

    def equivalent(self):
        """(K_r, K_y) of u = K_r r - K_y y: K_r = (k_P + 1/P_n(0))/(1 - Q),
        K_y = (k_P + Q P_n^-1)/(1 - Q) (python-control transfer functions)."""
        import control

        K_r, K_y = dob_equivalent(control.tf([self.kp_V_per_N], [1.0]), self.nominal_polys(), self.q)
        NQ, DQ = self.q.polynomials()
        ff = control.tf([self.reference_gain_V_per_N], [1.0]) * control.tf(DQ, np.polysub(DQ, NQ))
        return control.minreal(K_r + ff, verbose=False), K_y

    def discrete_blocks(self, sample_time_s: float, method: str) -> dict:
        """The outer "C" (k_P on e), the reference feedforward "R" (a gain on r) and the
        DOB's "F1", "F2"."""
        return {"C": discretise([self.kp_V_per_N], [1.0], sample_time_s, method),
                "R": (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[self.reference_gain_V_per_N]])),
                **dob_blocks(self.nominal_polys(), self.q, sample_time_s, method)}


register_controller("open_loop", lambda design, q=None: OpenLoop(), label="open loop",
                    description="u = r, the reference read as volts")
register_controller("pi", PI.from_params, label="PI", description="PI of eq. (18), gains of [controller]")
register_controller("pi_dob", PIDOB.from_params, label="PI+DOB",
                    description="PI with the DOB of Figure 2 on P_n of the nominal plant")
register_controller("p_dob", PDOB.from_params, label="P+DOB",
                    description="proportional control, the DOB and the feedforward r/P_n(0): type 1, no hunting")
register_controller("capstan_ff", lambda design, q=None: CapstanFeedforward(design),
                    label="capstan FF", description="capstan feedforward through the nominal motor, open loop")
register_controller("pi_capstan_ff",
                    lambda design, q=None: CapstanFeedforward(design, PI.from_params(design)),
                    label="PI+capstan FF", description="PI of eq. (18) plus the capstan feedforward")
register_controller("pi_dob_capstan_ff",
                    lambda design, q=None, nominal_model="first_order": CapstanFeedforward(
                        design, PIDOB.from_params(design, q, nominal_model)),
                    label="PI+DOB+capstan FF",
                    description="PI+DOB with the capstan feedforward inside the DOB (sampled-data loop only)")
register_controller("hysteresis_ff", lambda design, q=None: HysteresisInverse(design),
                    label="inverse hysteresis", description="the capstan hysteresis inverted with memory, open loop")
register_controller("pi_hysteresis_ff",
                    lambda design, q=None: HysteresisInverse(design, PI.from_params(design)),
                    label="PI+inverse hysteresis", description="PI of eq. (18) plus the inverse hysteresis")
# after the paper's controllers, so that listings and messages name those first
register_controller("cascade_pi", CascadePI.from_params, label="speed/force cascade",
                    description="inner PI on the encoder's speed estimate, outer PI on the force (dynamic coupling, "
                                "sampled loop only)")
register_controller("lqg", LQGServo.from_params, label="LQG servo",
                    description="state feedback with a Kalman observer (force and encoder angle) and integral action "
                                "on the force error, dlqr/dlqe on the reduced dynamic model (sampled loop only)")
register_controller("cascade_pi_dob", CascadePIDOB.from_params, label="cascade+DOB",
                    description="the speed/force cascade with a DOB on the inner closed loop's nominal model "
                                "(sampled loop only)")
register_controller("proximal_pi", ProximalTensionPI.from_params, label="proximal tension PI",
                    description="PI on a proximal load cell's tension at the motor end, the capstan model with memory "
                                "outside (no distal sensor; sampled loop only)")
register_controller("proximal_cascade", ProximalCascade.from_params, label="proximal tension/speed cascade",
                    description="the proximal tension loop with a PI speed loop inside it on the encoder's speed "
                                "estimate, the capstan model with memory outside (no distal sensor; dynamic coupling, "
                                "sampled loop only)")
register_controller("hinf", HinfMixsyn.from_params, label="H-infinity",
                    description="mixed-sensitivity H-infinity force controller (control.mixsyn on the reduced dynamic "
                                "model; needs the [hinf] extra, slycot)")
