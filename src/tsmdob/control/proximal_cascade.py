"""The proximal tension loop with a speed loop inside it (``proximal_cascade``): force
control without a distal sensor on the dynamic coupling.

A load cell at the motor end measures T_in (``proximal_tension_N``), the motor-shaft
encoder gives the pulley's speed estimate omega_hat (``motor_speed_rad_per_s``, the
filtered difference of :class:`tsmdob.control.sensors.SpeedEstimator`). The capstan model
with memory outside the loop (:class:`~tsmdob.control.feedforward.HysteresisInverse`, the
branches of (A16), as in ``proximal_pi``) turns the wanted distal force r into the
proximal tension it needs, T_ref = (h / rho_r) r exp(lambda_n s), and the velocity cascade
of :mod:`tsmdob.control.cascade` holds T_in at T_ref:

    omega_ref = K_Pt e_T + K_It int e_T + K_fft dT_ref/dt,   e_T = T_ref - T_in   (outer, rad/s)
    v_m       = K_Pw e_w + K_Iw int e_w,   e_w = omega_ref - omega_hat            (inner, V)

On the dynamic coupling ``proximal_pi``'s tension loop meets the motor's inertia on the
tendon spring (it diverges at a 200 Hz crossover); the inner speed loop damps that mode,
as the force cascade's does (Pratt and Williamson 1995; Kesner and Howe 2011 close the
tension loop at the motor end). The distal force is never measured: its error is the
capstan model's (lambda_n against the plant's lambda, and the branch state).

**Gains** by pole placement on the design model of
:func:`~tsmdob.control.cascade.reduced_shaft_model` with the proximal tension as its
output: T_in = K rho_l theta_l on the one tendon spring K = k/(f + 1), so the model's
output gain is g_T = K rho_l = K_th / rho_l, where the distal cascade has
g = e^-lambda (rho_r/h) K rho_l (:func:`proximal_shaft_model`). The closed loop's
characteristic polynomial is the force cascade's with g_T for g, so
:func:`~tsmdob.control.cascade.place_cascade_poles` places it; the speed loop's gains are
the force cascade's for the same poles (only g K_Pt enters), the tension gains are
g / g_T of the force gains. Default (``[controller]`` tension gains both 0):
:data:`DEFAULT_POLES` in the ``"pi_p"`` structure (the integrator on the tension error,
a proportional speed loop) with the reference-rate feedforward K_fft = 1 / g_T, on the
nominal plant, for the scenario's drive (voltage or current mode).

Why those poles (``python docs/make_proximal_cascade.py``, the README's table): on
lee2025-real designed on lee2025-nominal, at 10 kHz with a 4096-count encoder, faster
poles make the tension loop hunt against the sticking chain (at 300 rad/s with the real
pole at -300, T_in hunts by +-0.6 N and the voltage noise is 0.3 V; at 600 rad/s, +-2.3 N
and 4.7 V), and at 100 rad/s (the open-loop mode is at about 218 rad/s on the nominal
model) no positive gains place the poles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..params import validate as v
from ..params.groups import TSMParams
from .cascade import CascadeSampled, ShaftModel, place_cascade_poles, reduced_shaft_model
from .contract import Capabilities
from .discrete import discretise
from .feedforward import HysteresisInverse
from .proximal import TensionReference
from .registry import check_options

__all__ = ["ProximalCascade", "ProximalCascadeSampled", "proximal_shaft_model",
           "DEFAULT_POLES", "DEFAULT_STRUCTURE", "FIELDS"]

#: the default closed-loop poles on the design model, rad/s: a pair at 200 rad/s with
#: damping 0.7 and a real pole at -100 rad/s (the module's docstring says why)
DEFAULT_POLES = (200.0 * complex(-0.7, math.sqrt(1 - 0.49)), 200.0 * complex(-0.7, -math.sqrt(1 - 0.49)), -100.0)
#: the default structure of :func:`~tsmdob.control.cascade.place_cascade_poles`
DEFAULT_STRUCTURE = "pi_p"
#: the [controller] fields: the tension loop's (its own) and the speed loop's (shared with
#: ``cascade_pi``: a rig has one speed loop)
FIELDS = ("tension_to_speed_proportional_gain_rad_per_Ns", "tension_to_speed_integral_gain_rad_per_Ns2",
          "speed_proportional_gain_Vs_per_rad", "speed_integral_gain_V_per_rad", "tension_speed_feedforward_rad_per_N")


def proximal_shaft_model(p: TSMParams, drive: str = "voltage") -> ShaftModel:
    """:func:`~tsmdob.control.cascade.reduced_shaft_model` of ``p`` with the proximal
    tension as its output: g_T = K rho_l = K_th / rho_l (N/rad)."""
    m = reduced_shaft_model(p, drive)
    return m._replace(g=m.K_th / p.link.motor_pulley_radius_m)


@dataclass(frozen=True)
class ProximalCascade:
    """The loop of the module's docstring (registered as ``proximal_cascade``).

    Parameters
    ----------
    tension_kp_rad_per_Ns, tension_ki_rad_per_Ns2 : float
        K_Pt, K_It >= 0: the outer loop's speed command per N of tension error (rad/(N s))
        and its integral gain (rad/(N s^2)).
    speed_kp_Vs_per_rad, speed_ki_V_per_rad : float
        K_Pw, K_Iw >= 0: the inner loop's voltage per rad/s of speed error and its integral
        gain (A s/rad and A/rad with a current-mode drive).
    tension_feedforward_rad_per_N : float
        K_fft >= 0, the speed command per N/s of T_ref's rate, rad/N (1 / g_T of the model).
    model : HysteresisInverse
        The capstan model with memory on the nominal parameters.
    poles : tuple or None, default None
        The poles the gains were placed at on the voltage drive (:meth:`by_pole_placement`);
        the sampled form places them again for a current-mode drive. None: the gains are
        the user's and are used as given.
    structure : str, default :data:`DEFAULT_STRUCTURE`
        The structure of that placement (:func:`~tsmdob.control.cascade.place_cascade_poles`).

    Raises
    ------
    ValueError
        If a gain is negative or not finite, the speed loop has no gain, or ``model`` is not
        a HysteresisInverse.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> c = ProximalCascade.from_params(load_preset("lee2025-nominal"))
    >>> c.capabilities.measurements
    ('proximal_tension_N', 'motor_speed_rad_per_s')
    """

    tension_kp_rad_per_Ns: float
    tension_ki_rad_per_Ns2: float
    speed_kp_Vs_per_rad: float
    speed_ki_V_per_rad: float
    tension_feedforward_rad_per_N: float
    model: HysteresisInverse
    poles: tuple | None = None
    structure: str = DEFAULT_STRUCTURE
    kind = "proximal_cascade"
    #: the sampled loop only (it reads the proximal load cell and the encoder's speed); no
    #: certificate (the distal force is outside its loop) and no C export
    capabilities = Capabilities(continuous=False, sampled=True,
                                measurements=("proximal_tension_N", "motor_speed_rad_per_s"), tunable=FIELDS)

    def __post_init__(self):
        for name, key in zip(("tension_kp_rad_per_Ns", "tension_ki_rad_per_Ns2", "speed_kp_Vs_per_rad",
                              "speed_ki_V_per_rad", "tension_feedforward_rad_per_N"), FIELDS, strict=True):
            object.__setattr__(self, name, v.nonnegative(f"controller.{key}", getattr(self, name)))
        if self.speed_kp_Vs_per_rad == 0.0 and self.speed_ki_V_per_rad == 0.0:
            raise ValueError(f"proximal_cascade needs a speed loop: controller.{FIELDS[2]} and controller.{FIELDS[3]} "
                             f"are both 0 (set them, or set the tension gains to 0 too for the pole-placement default)")
        if self.tension_kp_rad_per_Ns == 0.0 and self.tension_ki_rad_per_Ns2 == 0.0:
            raise ValueError(f"proximal_cascade needs a tension loop: controller.{FIELDS[0]} and "
                             f"controller.{FIELDS[1]} are both 0")
        if not isinstance(self.model, HysteresisInverse):
            raise ValueError(f"controller.model must be a HysteresisInverse, got {self.model!r}")

    @property
    def gains(self) -> tuple[float, float, float, float]:
        """(K_Pt, K_It, K_Pw, K_Iw)."""
        return (self.tension_kp_rad_per_Ns, self.tension_ki_rad_per_Ns2, self.speed_kp_Vs_per_rad,
                self.speed_ki_V_per_rad)

    @classmethod
    def by_pole_placement(cls, nominal: TSMParams, poles=DEFAULT_POLES, structure: str = DEFAULT_STRUCTURE, *,
                          feedforward: bool = True, drive: str = "voltage") -> ProximalCascade:
        """The gains that put :func:`proximal_shaft_model` of ``nominal`` at ``poles`` with
        ``structure``, and K_fft = 1 / g_T unless ``feedforward`` is false."""
        m = proximal_shaft_model(nominal, drive)
        kpt, kit, kpw, kiw = place_cascade_poles(m, poles, structure)
        return cls(kpt, kit, kpw, kiw, 1.0 / m.g if feedforward else 0.0, HysteresisInverse(nominal),
                   tuple(complex(x) for x in poles) if drive == "voltage" else None, structure)

    @classmethod
    def from_params(cls, p: TSMParams, q=None, **options) -> ProximalCascade:
        """The gains of ``p.controller`` (:data:`FIELDS`; the tension gains both 0: the
        default of :meth:`by_pole_placement` on ``p``), the capstan model on ``p`` (``q`` is
        accepted and unused); no options."""
        check_options("proximal_cascade", options, ())
        if not isinstance(p, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {p!r}")
        vals = [getattr(p.controller, f) for f in FIELDS]
        if vals[0] == 0.0 and vals[1] == 0.0:
            return cls.by_pole_placement(p)
        return cls(*vals, HysteresisInverse(p))

    def state_space(self):
        """None: the loop reads the proximal load cell and the encoder, which the continuous engine does not pass."""
        raise ValueError("proximal_cascade reads the proximal tension sensor and the encoder's speed: it runs in the "
                         "sampled-data loop only (give a [sampling] table, or call tsmdob.sim.simulate_sampled)")

    def loop(self, settings=None) -> None:
        """None: the distal force is outside the loop, so there is no force loop to certify."""
        return None

    def for_drive(self, drive: str) -> ProximalCascade:
        """This loop for ``drive``: the gains placed at :attr:`poles` again on the current-mode
        model for ``"current"`` (the inner gains then in A s/rad and A/rad); itself otherwise,
        or when the gains are the user's."""
        if drive != "current" or self.poles is None:
            return self
        return ProximalCascade.by_pole_placement(self.model.nominal, self.poles, self.structure, drive="current",
                                                 feedforward=self.tension_feedforward_rad_per_N > 0.0)

    def sampled_controller(self, settings) -> ProximalCascadeSampled:
        """The discrete loop at ``settings.sample_time_s`` by ``settings.method``, for
        ``settings.drive`` (:meth:`for_drive`)."""
        c = self.for_drive(settings.drive)
        kpt, kit, kpw, kiw = c.gains
        Ts, method = settings.sample_time_s, settings.method
        cascade = CascadeSampled(discretise([kpt, kit], [1.0, 0.0], Ts, method),
                                 discretise([kpw, kiw], [1.0, 0.0], Ts, method), settings.v_max_V,
                                 settings.anti_windup, self.kind, c.tension_feedforward_rad_per_N, Ts)
        return ProximalCascadeSampled(TensionReference(self.model, Ts), cascade)


@dataclass
class ProximalCascadeSampled:
    """The sampled loop: ``step(r, [T_in, omega_hat]) -> (u, 0)``: T_ref from r
    (:class:`TensionReference`), then :class:`~tsmdob.control.cascade.CascadeSampled` on
    (T_ref, T_in, omega_hat): the force cascade's arithmetic with the tension in the force's
    place."""

    reference: TensionReference
    cascade: CascadeSampled
    kind: str = "proximal_cascade"
    last_tension_reference_N: float = field(default=math.nan)

    @property
    def sample_time_s(self) -> float:
        """T_s, s."""
        return self.cascade.sample_time_s

    def reset(self):
        """The branch state and the cascade's blocks to zero, no previous reference."""
        self.reference.reset()
        self.cascade.reset()
        self.last_tension_reference_N = math.nan

    def step(self, r: float, y) -> tuple[float, float]:
        """One sample: (the voltage or current command, 0) from r and y = (T_in, omega_hat)."""
        t_ref = self.reference(float(r))
        self.last_tension_reference_N = t_ref
        return self.cascade.step(t_ref, y)
