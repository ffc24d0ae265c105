"""The velocity cascade for the dynamic coupling: an inner PI on the motor pulley's
estimated speed, an outer PI on the distal force (``cascade_pi``).

    omega_ref = K_Pf e_F + K_If int e_F + K_ff dr/dt,   e_F = r - F_ext  (outer, rad/s)
    v_m       = K_Pw e_w + K_Iw int e_w,   e_w = omega_ref - omega_hat  (inner, V)

omega_hat is the speed estimated from the motor-shaft encoder
(:mod:`tsmdob.control.sensors`), so the controller reads two measurements
(``force_N``, ``motor_speed_rad_per_s``) and runs in the sampled-data loop only
(:func:`tsmdob.sim.simulate_sampled`; the continuous engine passes the force alone). The
reference-rate feedforward K_ff dr/dt (K_ff = 1/g of the design model below: the speed
that raises the force at the reference's rate; dr/dt as the reference's backward
difference at the samples) lets a force loop slower than the reference track it. This
is the cascade rig builders put around a servo motor (speed loop inside, force loop
outside: the velocity-sourced force control of series-elastic actuators, Pratt and
Williamson 1995, Wyeth 2006): the inner loop damps the motor-on-tendon mode that a
force-only loop must get past.

Tuning by pole placement (:func:`place_cascade_poles`) on the design model of
:func:`reduced_shaft_model`: the dynamic coupling's model of
:func:`tsmdob.control.plant_tf.dynamic_model_polys` (the shaft (2) on one tendon spring
K = k/(f + 1), T_out = e^-lambda T_in, F = (rho_r/h) T_out) with the armature's
inductance neglected (L_a/R_a = 69 us, below the design's time scales):

    J theta'' + c theta' + K_th theta = b v_m,   F = g theta,
    c = B + eta n_g^2 K_t K_e / R_a,  b = eta n_g K_t / R_a,  K_th = rho_l^2 K,
    g = e^-lambda (rho_r/h) K rho_l.

With the cascade the closed loop's characteristic polynomial is

    s^2 (J s^2 + c s + K_th) + b (K_Pw s + K_Iw)(s^2 + g K_Pf s + g K_If),

four gains for four coefficients: given the four poles, K_Pw follows from s^3, and
K_Iw, K_Pf, K_If from the cubic in K_Pf of the rest (the root with all gains positive).

**Exported form** (``export-c``, ``export-fmu``, ``tsmdob pil``; :class:`EncoderCascade`):
a rig's controller gets the encoder's reading, not a speed, so the exported controller is
the speed estimator of :class:`tsmdob.control.sensors.SpeedEstimator` (the filtered
difference, its tau_w from ``sampling.speed_filter_time_constant_s``) followed by the
cascade, on the raw measurements (force N, the motor pulley's angle theta_l in rad as the
encoder gives it: count x 2 pi / (counts_per_rev n_g)). The encoder's quantisation is the
encoder's own (the sampled loop floors the angle to whole counts); the exported code takes
the angle it reads. It computes exactly what the sampled loop's estimator and
:class:`CascadeSampled` compute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..params import validate as v
from ..params.groups import TSMParams
from .contract import Capabilities, MeasurementLoop
from .discrete import discretise
from .registry import check_options
from .sensors import SpeedEstimator, encoder_resolution_rad

__all__ = ["CascadePI", "CascadeSampled", "EncoderCascade", "encoder_form", "STRUCTURES",
           "ShaftModel", "reduced_shaft_model", "place_cascade_poles", "cascade_closed_loop", "pi_polys",
           "cascade_feedback", "CONTINUOUS_EQUIVALENT"]

#: what the cascades' certificates stand for (:meth:`CascadePI.loop`)
CONTINUOUS_EQUIVALENT = ("the continuous equivalent of the sampled cascade: each PI as C(s), the speed "
                         "estimator as s/(tau_w s + 1) on the angle, no sampling, hold, encoder quantisation or "
                         "delay (the backward difference's T_s/2 lag left out)")

#: the cascade's structures for :func:`place_cascade_poles` (outer loop _ inner loop)
STRUCTURES = ("pi_pi", "p_pi", "pi_p")

_FIELDS = ("force_to_speed_proportional_gain_rad_per_Ns", "force_to_speed_integral_gain_rad_per_Ns2",
           "speed_proportional_gain_Vs_per_rad", "speed_integral_gain_V_per_rad", "speed_feedforward_rad_per_N")


class ShaftModel(NamedTuple):
    """The design model J theta'' + c theta' + K_th theta = b v_m, F = g theta (SI units:
    kg m^2, N m s/rad, N m/rad, N m/V, N/rad)."""

    J: float
    c: float
    K_th: float
    b: float
    g: float

    def plant(self):
        """python-control state space, states (theta_l, omega_l), input v_m, outputs (F_ext, omega_l)."""
        import control

        A = [[0.0, 1.0], [-self.K_th / self.J, -self.c / self.J]]
        B = [[0.0], [self.b / self.J]]
        C = [[self.g, 0.0], [0.0, 1.0]]
        return control.ss(A, B, C, np.zeros((2, 1)), inputs=["v_m"], outputs=["F_ext", "omega_l"])


def reduced_shaft_model(p: TSMParams, drive: str = "voltage") -> ShaftModel:
    """The module's design model of the plant ``p`` (the nominal plant for a design).

    ``drive = "current"``: the input is the current command of a current-mode drive
    (``sampling.drive = "current"``) and the current loop is taken as ideal, so the shaft
    sees b = eta n_g K_t [N m/A] and only its own damping, c = B (no back-EMF term)."""
    if not isinstance(p, TSMParams):
        raise ValueError(f"params must be a TSMParams, got {p!r}")
    v.choice("drive", drive, ("voltage", "current"))
    m, t, ln = p.motor, p.tendon, p.link
    K = t.segment_stiffness_N_per_m / (t.segments + 1)
    kt = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    R = m.resistance_ohm
    if drive == "current":
        c, b = m.damping_Nms_per_rad, kt
    else:
        c, b = m.damping_Nms_per_rad + kt * m.gear_ratio * m.back_emf_constant_Vs_per_rad / R, kt / R
    return ShaftModel(J=m.inertia_kg_m2, c=c, K_th=ln.motor_pulley_radius_m ** 2 * K, b=b,
                      g=math.exp(-p.friction_exponent) * ln.force_per_tension * K * ln.motor_pulley_radius_m)


def place_cascade_poles(model: ShaftModel, poles, structure: str | None = None) -> tuple[float, float, float, float]:
    """(K_Pf, K_If, K_Pw, K_Iw) that put the design model's closed-loop poles at ``poles``
    (complex ones in conjugate pairs), by the module's characteristic polynomial.

    ``structure`` (default ``"pi_pi"`` for four poles, ``"p_pi"`` for three):

    * ``"pi_pi"``, four poles: both loops PI (the loop is type 2 in the force: two
      integrators in series).
    * ``"p_pi"``, three poles: the outer loop proportional (K_If = 0; the inner integrator
      integrates K_Pf e_F - omega, so the loop is type 1 in the force; it is a position
      servo on the encoder's angle), with the cubic
      J s^3 + (c + b K_Pw) s^2 + (K_th + b K_Iw + b g K_Pw K_Pf) s + b g K_Iw K_Pf.
    * ``"pi_p"``, three poles: the inner loop proportional (K_Iw = 0; type 1, the one
      integrator on the force error), with the cubic
      J s^3 + (c + b K_Pw) s^2 + (K_th + b g K_Pw K_Pf) s + b g K_Pw K_If,
      linear in (K_Pw, K_Pw K_Pf, K_Pw K_If): one solution, positive whenever the poles
      are faster than the open loop's coefficients.

    Raises
    ------
    ValueError
        If there are not three or four poles, they are not a conjugate set in the open
        left half plane, or no choice of positive gains places them.
    """
    poles = np.asarray(poles, complex)
    if poles.ndim != 1 or len(poles) not in (3, 4) or np.any(poles.real >= 0):
        raise ValueError(f"poles must be three or four in the open left half plane, got {poles}")
    structure = structure or ("pi_pi" if len(poles) == 4 else "p_pi")
    v.choice("structure", structure, STRUCTURES)
    if len(poles) != (4 if structure == "pi_pi" else 3):
        raise ValueError(f"structure {structure!r} places {4 if structure == 'pi_pi' else 3} poles, got {len(poles)}")
    a = np.poly(poles)
    if np.max(np.abs(a.imag)) > 1e-9 * np.max(np.abs(a)):
        raise ValueError(f"poles must come in conjugate pairs, got {poles}")
    a = a.real
    J, c, K_th, b, g = model
    kpw = (J * a[1] - c) / b
    beta = g * kpw
    A2 = (J * a[2] - K_th) / b
    candidates = []
    if structure == "pi_p":
        candidates.append(((J * a[2] - K_th) / (b * g * kpw), J * a[3] / (b * g * kpw), kpw, 0.0))
    elif structure == "p_pi":
        A0 = J * a[3] / (b * g)
        for x in np.roots([beta, -A2, A0]):
            if abs(x.imag) <= 1e-9 * max(1.0, abs(x)):
                candidates.append((float(x.real), 0.0, kpw, A2 - beta * float(x.real)))
    else:
        A1, A0 = J * a[3] / (b * g), J * a[4] / (b * g)
        for x in np.roots([beta ** 2, -2.0 * A2 * beta, A2 ** 2 + A1 * beta, kpw * A0 - A1 * A2]):
            if abs(x.imag) <= 1e-9 * max(1.0, abs(x)):
                kiw = A2 - beta * float(x.real)
                candidates.append((float(x.real), A0 / kiw if kiw else -1.0, kpw, kiw))
    ok = [gains for gains in candidates
          if min(gains) >= 0 and gains[0] > 0 and gains[2] > 0 and (gains[1] > 0 or gains[3] > 0)]
    if not ok:
        raise ValueError(f"no positive cascade gains place the poles {poles} on {model}")
    return min(ok, key=lambda gains: gains[0] * gains[2])  # the least force-to-voltage gain


def pi_polys(kp: float, ki: float) -> tuple[np.ndarray, np.ndarray]:
    """(N, D) of kp + ki/s, or of kp alone for ki = 0 (no integrator state)."""
    return (np.array([kp, ki]), np.array([1.0, 0.0])) if ki else (np.array([kp]), np.array([1.0]))


def cascade_feedback(gains, speed_filter_time_constant_s: float = 0.0):
    """((N_F, N_theta), D_K): the cascade's feedback on the force and the motor angle,
    u = -(N_F F + N_theta theta_l)/D_K (the reference's path left out), with the speed
    estimated as s/(tau_w s + 1) theta_l (the continuous equivalent of
    :class:`tsmdob.control.sensors.SpeedEstimator`). From u = C_i (C_o (r - F) - H theta_l),
    C_o = N_o/D_o, C_i = N_i/D_i (:func:`pi_polys`), H = s/D_H, D_H = tau_w s + 1 (1 for tau_w = 0):

        D_K = D_o D_i D_H,   N_F = N_i N_o D_H,   N_theta = N_i D_o s,

    D_K the characteristic polynomial of the realisation (an integrator per PI with one, the filter)."""
    kpf, kif, kpw, kiw = (float(g) for g in gains)
    tau = v.nonnegative("sampling.speed_filter_time_constant_s", speed_filter_time_constant_s)
    No, Do = pi_polys(kpf, kif)
    Ni, Di = pi_polys(kpw, kiw)
    DH = np.array([tau, 1.0]) if tau > 0 else np.array([1.0])
    return (np.polymul(np.polymul(Ni, No), DH), np.polymul(np.polymul(Ni, Do), [1.0, 0.0])), \
        np.polymul(np.polymul(Do, Di), DH)


def cascade_closed_loop(plant, gains, speed_filter_time_constant_s: float = 0.0):
    """The continuous closed loop (python-control ``interconnect``) of ``plant`` (a state
    space with input v_m and outputs F_ext and omega_l, in that order) and the cascade with
    ``gains`` = (K_Pf, K_If, K_Pw, K_Iw), the speed through 1/(tau_w s + 1) (none for
    tau_w = 0); input r (N), outputs F_ext and v_m."""
    import control

    kpf, kif, kpw, kiw = gains
    P = control.ss(plant.A, plant.B, plant.C, plant.D, inputs=["v_m"], outputs=["F_ext", "omega_l"], name="P")
    outer = control.tf2ss(control.tf([kpf, kif], [1.0, 0.0]))
    inner = control.tf2ss(control.tf([kpw, kiw], [1.0, 0.0]))
    Co = control.ss(outer.A, outer.B, outer.C, outer.D, inputs=["e_F"], outputs=["w_ref"], name="Co")
    Ci = control.ss(inner.A, inner.B, inner.C, inner.D, inputs=["e_w"], outputs=["v_m"], name="Ci")
    tau = float(speed_filter_time_constant_s)
    filt = control.tf2ss(control.tf([1.0], [tau, 1.0])) if tau > 0 else control.ss([], [], [], [[1.0]])
    Fw = control.ss(filt.A, filt.B, filt.C, filt.D, inputs=["omega_l"], outputs=["w_hat"], name="Fw")
    sF = control.summing_junction(inputs=["r", "-F_ext"], output="e_F", name="sF")
    sw = control.summing_junction(inputs=["w_ref", "-w_hat"], output="e_w", name="sw")
    return control.interconnect([P, Co, Ci, Fw, sF, sw], inputs=["r"], outputs=["F_ext", "v_m"])


@dataclass(frozen=True)
class CascadePI:
    """The velocity cascade of the module's docstring (registered as ``cascade_pi``).

    Parameters
    ----------
    force_kp_rad_per_Ns : float
        K_Pf >= 0, the outer loop's speed command per newton of force error, rad/(N s).
    force_ki_rad_per_Ns2 : float
        K_If >= 0, its integral gain, rad/(N s^2).
    speed_kp_Vs_per_rad : float
        K_Pw >= 0, the inner loop's voltage per rad/s of speed error, V s/rad.
    speed_ki_V_per_rad : float
        K_Iw >= 0, its integral gain, V/rad.
    speed_feedforward_rad_per_N : float, default 0
        K_ff >= 0, the speed command per N/s of reference rate, rad/N (1/g of the design model).

    Raises
    ------
    ValueError
        If a gain is negative or not a finite number.

    Examples
    --------
    >>> CascadePI(0.01, 2.0, 3.0, 300.0).capabilities.measurements
    ('force_N', 'motor_speed_rad_per_s')
    """

    force_kp_rad_per_Ns: float
    force_ki_rad_per_Ns2: float
    speed_kp_Vs_per_rad: float
    speed_ki_V_per_rad: float
    speed_feedforward_rad_per_N: float = 0.0
    kind = "cascade_pi"
    #: the sampled loop only (it reads the estimated speed); certified as its continuous
    #: equivalent (:meth:`loop`); exportable as the speed estimator and the cascade on the raw
    #: force and angle (:meth:`export_form`)
    capabilities = Capabilities(continuous=False, sampled=True, exportable=True,
                                measurements=("force_N", "motor_speed_rad_per_s"), tunable=_FIELDS)

    def __post_init__(self):
        for name in ("force_kp_rad_per_Ns", "force_ki_rad_per_Ns2", "speed_kp_Vs_per_rad", "speed_ki_V_per_rad",
                     "speed_feedforward_rad_per_N"):
            object.__setattr__(self, name, v.nonnegative(f"controller.{name}", getattr(self, name)))

    @property
    def gains(self) -> tuple[float, float, float, float]:
        """(K_Pf, K_If, K_Pw, K_Iw) (the loop's gains; K_ff is outside the loop)."""
        return (self.force_kp_rad_per_Ns, self.force_ki_rad_per_Ns2, self.speed_kp_Vs_per_rad,
                self.speed_ki_V_per_rad)

    @classmethod
    def from_params(cls, p: TSMParams, q=None, **options) -> CascadePI:
        """The four gains of ``p.controller`` (``q`` is accepted and unused); no options."""
        check_options("cascade_pi", options, ())
        if not isinstance(p, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {p!r}")
        return cls(*(getattr(p.controller, f) for f in _FIELDS))

    @classmethod
    def by_pole_placement(cls, nominal: TSMParams, poles, structure: str | None = None, *,
                          feedforward: bool = True, drive: str = "voltage") -> CascadePI:
        """The gains that put the design model of ``nominal`` at ``poles`` with ``structure``
        (:func:`place_cascade_poles`), with the reference-rate feedforward K_ff = 1/g
        unless ``feedforward`` is false; ``drive = "current"`` designs for a current-mode
        drive (the inner gains are then in A s/rad and A/rad: the output is a current)."""
        model = reduced_shaft_model(nominal, drive)
        return cls(*place_cascade_poles(model, poles, structure), 1.0 / model.g if feedforward else 0.0)

    def state_space(self):
        """None: the cascade reads the estimated speed, which the continuous engine does not pass."""
        raise ValueError("cascade_pi reads the motor speed estimated from the encoder: it has no state-space "
                         "form on (r, F_ext) and runs in the sampled-data loop only (give a [sampling] table, "
                         "or call tsmdob.sim.simulate_sampled)")

    def loop(self, settings=None) -> MeasurementLoop:
        """The loop of the certificate (:class:`~tsmdob.control.contract.MeasurementLoop`):
        :func:`cascade_feedback` on the force and the motor angle, with the speed filter
        tau_w of ``settings`` (``speed_filter_time_constant_s``; None: the bare difference),
        the continuous equivalent of the sampled cascade (:data:`CONTINUOUS_EQUIVALENT`)."""
        tau = 0.0 if settings is None else settings.speed_filter_time_constant_s
        nums, den = cascade_feedback(self.gains, tau)
        return MeasurementLoop(("force_N", "motor_angle_rad"), nums, den, equivalent=CONTINUOUS_EQUIVALENT)

    def sampled_controller(self, settings) -> CascadeSampled:
        """The discrete cascade at ``settings.sample_time_s`` by ``settings.method``."""
        kpf, kif, kpw, kiw = self.gains
        Ts, method = settings.sample_time_s, settings.method
        return CascadeSampled(discretise([kpf, kif], [1.0, 0.0], Ts, method),
                              discretise([kpw, kiw], [1.0, 0.0], Ts, method),
                              settings.v_max_V, settings.anti_windup, self.kind, self.speed_feedforward_rad_per_N, Ts)

    def export_form(self, settings, gear_ratio: float) -> EncoderCascade:
        """The controller ``export-c`` writes (:class:`EncoderCascade`): the speed estimator
        of ``settings`` and :meth:`sampled_controller`, on the raw force and encoder angle;
        ``gear_ratio`` (the plant's n_g) gives the encoder's count in rad of theta_l."""
        return encoder_form(self.sampled_controller(settings), settings, gear_ratio)


def encoder_form(cascade: CascadeSampled, settings, gear_ratio: float) -> EncoderCascade:
    """The sampled ``cascade`` (with or without its DOB) behind the speed estimator of
    ``settings``, on the raw force and encoder angle (:class:`EncoderCascade`); ``gear_ratio``
    (the plant's n_g) gives the encoder's count in rad of theta_l."""
    return EncoderCascade(cascade, SpeedEstimator(settings.sample_time_s, settings.speed_filter_time_constant_s),
                          encoder_resolution_rad(settings.encoder_counts_per_rev, gear_ratio))


@dataclass
class CascadeSampled:
    """The sampled cascade: each PI discretised as a block (A, B, C, D) like
    :class:`~tsmdob.control.discrete.DiscreteController`'s; ``step(r, [F, omega_hat]) ->
    (u, d_hat)``.

    With the DOB's blocks ``F1`` = Q P_n^-1 (on F) and ``F2`` = Q (on omega_ref) of
    :mod:`tsmdob.control.cascade_dob` the speed command is omega_ref = omega_c - d_hat, the
    loop omega_ref = omega_c - d_hat(omega_ref) solved exactly when Q has a feedthrough
    (Tustin), and d_hat is in rad/s of speed command; without them d_hat is 0.

    Anti-windup (only while the voltage saturates, as for the other controllers): each
    integrator is held on a sample where the voltage is saturated and its error would drive
    it further into saturation (conditional integration)."""

    outer: tuple
    inner: tuple
    v_max_V: float
    anti_windup: bool
    kind: str
    feedforward: float = 0.0
    sample_time_s: float = 1.0
    F1: tuple | None = None
    F2: tuple | None = None
    state: dict = field(default_factory=dict)
    previous_reference: float | None = None

    def __post_init__(self):
        if (self.F1 is None) != (self.F2 is None):
            raise ValueError("a cascade's DOB needs both blocks, F1 = Q P_n^-1 and F2 = Q")
        self.reset()

    @property
    def blocks(self) -> dict:
        """The blocks by name: ``outer``, ``inner`` and, with the DOB, ``F1`` and ``F2``."""
        named = {"outer": self.outer, "inner": self.inner}
        return named if self.F1 is None else {**named, "F1": self.F1, "F2": self.F2}

    def reset(self):
        """Every block's state to zero, no previous reference."""
        self.previous_reference = None
        self.state = {k: np.zeros(b[0].shape[0]) for k, b in self.blocks.items()}

    def step(self, r: float, y) -> tuple[float, float]:
        """One sample: (applied voltage, d_hat) from r and y = (F_ext, omega_hat)."""
        F, w_hat = float(y[0]), float(y[1])
        r_prev = r if self.previous_reference is None else self.previous_reference
        self.previous_reference = r
        Ao, Bo, Co, Do = self.outer
        Ai, Bi, Ci, Di = self.inner
        st = self.state
        e_f = r - F
        w_ff = self.feedforward * (r - r_prev) / self.sample_time_s
        w_ref = float((Co @ st["outer"])[0] + Do[0, 0] * e_f) + w_ff
        d_hat = 0.0
        if self.F1 is not None:
            A1, B1, C1, D1 = self.F1
            A2, B2, C2, D2 = self.F2
            a = float((C1 @ st["F1"])[0] + D1[0, 0] * F)
            c2x = float((C2 @ st["F2"])[0])
            w_ref = (w_ref - a + c2x) / (1.0 - D2[0, 0])
            d_hat = a - c2x - D2[0, 0] * w_ref
        e_w = w_ref - w_hat
        u_lin = float((Ci @ st["inner"])[0] + Di[0, 0] * e_w)
        u = min(max(u_lin, -self.v_max_V), self.v_max_V)
        push = np.sign(u_lin - u)
        saturated = u != u_lin
        if not (self.anti_windup and saturated and np.sign(e_w) == push):
            st["inner"] = Ai @ st["inner"] + Bi[:, 0] * e_w
        if not (self.anti_windup and saturated and np.sign(e_f) == push):
            st["outer"] = Ao @ st["outer"] + Bo[:, 0] * e_f
        if self.F1 is not None:
            st["F1"] = A1 @ st["F1"] + B1[:, 0] * F
            st["F2"] = A2 @ st["F2"] + B2[:, 0] * w_ref
        return u, d_hat


@dataclass
class EncoderCascade:
    """The exported form of the cascade (the module's docstring): ``step(r, [F, theta_m])``
    runs the speed estimator on the encoder's angle theta_m [rad], then
    :class:`CascadeSampled` on (F, w_hat); the same arithmetic, in the same order, as the
    sampled-data loop with ``cascade_pi`` (or ``cascade_pi_dob``: the cascade with its
    DOB's blocks), and as the exported C.

    Attributes
    ----------
    cascade : CascadeSampled
        The sampled cascade (with the DOB's blocks for ``cascade_pi_dob``).
    estimator : SpeedEstimator
        The filtered difference of the angle.
    encoder_resolution_rad : float
        One encoder count as an angle of theta_l, rad (0: an ideal angle sensor); the C
        header gives it so a rig converts its count.
    """

    cascade: CascadeSampled
    estimator: SpeedEstimator
    encoder_resolution_rad: float = 0.0
    #: what ``step`` reads, in this order (:data:`tsmdob.control.contract.MEASUREMENTS`)
    measurements = ("force_N", "motor_angle_rad")

    @property
    def kind(self) -> str:
        """The cascade's registered name."""
        return self.cascade.kind

    @property
    def sample_time_s(self) -> float:
        """T_s, s (the cascade's)."""
        return self.cascade.sample_time_s

    @property
    def v_max_V(self) -> float:
        """The voltage limit, V (the cascade's)."""
        return self.cascade.v_max_V

    @property
    def anti_windup(self) -> bool:
        """Whether the integrators hold while saturated (the cascade's)."""
        return self.cascade.anti_windup

    @property
    def speed_estimate(self) -> float:
        """w_hat of the last step, rad/s."""
        return self._w_hat

    def __post_init__(self):
        self._w_hat = 0.0

    def reset(self):
        """The cascade's state and the estimator's to zero (no previous angle, no previous reference)."""
        self.cascade.reset()
        self.estimator.reset()
        self._w_hat = 0.0

    def step(self, r: float, y) -> tuple[float, float]:
        """One sample: (applied voltage, d_hat) from r and y = (F_ext, theta_m)."""
        self._w_hat = self.estimator.update(float(y[1]))
        return self.cascade.step(r, (float(y[0]), self._w_hat))
