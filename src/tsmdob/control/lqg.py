"""State feedback with a Kalman observer and integral action on the force error (``lqg``),
for the dynamic coupling: the linear-quadratic-Gaussian servo of the textbooks (Franklin,
Powell and Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998, sections 8.3-8.5
and 9.5 (the current estimator, the reference input, integral control); Anderson and
Moore, *Optimal Control: Linear Quadratic Methods*, 1990; Kalman 1960), designed in
discrete time with python-control's ``dlqr`` and ``dlqe``.

**Design model** (:func:`lqg_design_model`): the nominal plant's linear frictionless
dynamic-coupling model (``plant_model(p, "dynamic").linear_frictionless()``: the tendon's
chain, the armature and the shaft, 2f + 3 states), its force output times the capstan ratio
e^-lambda of the nominal route (as :func:`tsmdob.control.cascade.reduced_shaft_model`
does; the sliding tendon loses that much tension), and a second output, the motor pulley's
angle theta_l that the encoder reads. It is reduced by modal truncation: the modes with
abs(s) below ``cutoff_rad_s`` (default 3e4 rad/s, near the Nyquist frequency of 10 kHz
sampling) are kept, which on the presets are three: the armature's real pole (about
-1.5e4 rad/s) and the lightly damped motor-on-tendon pair near 33 Hz (-10 +/- 218j on the
nominal preset); the chain's own modes (above 7e4 rad/s) go. The truncation changes the
DC gains by about 5e-7 relative on the presets (the fast modes carry almost none).

**Controller** at T_s (ZOH model A, B, C = [C_F; C_theta]):

* integral state x_I[k+1] = x_I[k] + T_s (r[k] - F[k]) on the measured force;
* state feedback u = N_u r - K_x (x_hat - N_x r) - K_I x_I, with (K_x, K_I) =
  ``dlqr`` of the model augmented with x_I, cost sum (C_F x)^2 / (1 N^2) + q_I x_I^2 + rho u^2
  (q_I = ``integral_weight_per_N2s2``, rho = ``voltage_weight_per_V2``), and the reference
  input (N_x, N_u), the model's steady state for F = r (so a constant reference needs no
  integral on the nominal model; the integrator removes the rest);
* the current estimator (Kalman filter) x_hat[k] = x_p[k] + M (y[k] - C x_p[k]),
  x_p[k+1] = A x_hat[k] + B u[k] (u the applied, saturated voltage), with the predictor
  gain L = A M of ``dlqe``: process noise at the motor voltage (G = B, std
  ``process_noise_V``), measurement noise std ``force_noise_N`` on F and the encoder's
  quantisation, one count / sqrt(12), on theta_l (1e-7 rad for an ideal angle sensor).

The closed loop on the design model has the poles eig(A_aug - B_aug K) of ``dlqr`` and
eig(A - L C) of ``dlqe`` (the separation principle). Anti-windup: x_I is held on a sample
where the voltage saturates and the error would push it further.

**What the truncation costs** (a finding of the tests): the chain's first mode (74.7e3
rad/s, 11.9 kHz, damping 1.4e-6 without friction) aliases to 1.89 kHz at 10 kHz sampling.
With the default weights the loop on the *frictionless* full model puts it just outside the
unit circle (abs z = 1.0000085 on the real preset: a growth of 0.085 rad/s), every other
pole inside; the Dahl friction of the real plant damps it. Keeping that mode in the design
model (a cutoff above 7.5e4 rad/s) makes ``dlqe``'s Riccati equation fail (the mode is
nearly undamped and not driven by the voltage noise).

**The capstan's branch in the reference input** (``capstan_ff_fraction`` c, [controller]
``lqg_capstan_ff_fraction``; 0, the default: off). The design model has the pulling
branch's gain e^-lambda at the force; when the tendon loosens the tip force follows
T_in e^+lambda (the capstan's backlash-like loop, (A16)), so after each fall of the reference the
force stays high until the integrator has wound the motor back through the band. With c > 0
the reference input (N_x, N_u) is applied to r_eq = r exp(c lambda_n (s - 1)) instead of r,
where s in [-1, 1] is the branch state with memory of
:class:`~tsmdob.control.feedforward.HysteresisInverse` (s+ = sg - (sg - s) exp(-abs(dr) /
``transition_N``), sg = sign(dr), from s = +1, the pulling branch, and a reference of 0 before
the first sample: a tendon's first motion from rest is a pull):
the loosening branch (s = -1) asks for exp(-2 c lambda_n) of the pulling one's state and
voltage. The integrator still acts on r - F and the feedback loop is unchanged, so the
sampled check is that of c = 0, and a run whose reference only rises and holds (compare's
hold and noise tests) is the same run, sample for sample (r_eq = r while s = +1). c = 1 is
the whole band of the frictionless capstan and overshoots; the tuned scenario
``docs/examples/rig_lqg_tuned.toml`` has c = 0.2 (0.3 tracks the high-friction plants better
and overshoots on the low-friction ones; README, "200 plants on the sampled loop").

**The integrator's dead zone** (``integral_deadband_N`` d, [controller]
``lqg_integral_deadband_N``; 0, the default: off). The integrator holds on a sample where
abs(r - F) <= d and integrates r - F itself otherwise: the remedy for an integrator that hunts
against stiction of Armstrong-Helouvry, Dupont and Canudas de Wit (*A survey of models,
analysis tools and compensation methods for the control of machines with friction*,
Automatica 30(7), 1083-1138, 1994, on hunting under integral control: a dead band on the
integral action stops the hunting at the price of a steady error up to the band). At the
rig's hold the integrator winds against the tendon's stick in the sheath until the chain
slips, a sawtooth of about one encoder count's force (README, "200 plants on the sampled
loop"); with d = 0.02 N (the load cell's noise std) the force settles inside the band
instead. The linear loop (:meth:`LQGServo.loop`, the sampled check, ``analyze``) is that of
d = 0: the dead zone is a nonlinearity of the integrator's input, zero inside the band and
the identity outside it.

The controller reads (``force_N``, ``motor_angle_rad``) and runs in the sampled-data loop
only. ``export-c``, ``export-fmu`` and ``tsmdob pil`` write :class:`LQGSampled` as it is
(:meth:`LQGServo.export_form`: the observer, the integrator and the state feedback with the
design's matrices fixed at export), its step on the raw force and encoder angle like the
cascade's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..params import validate as v
from ..params.groups import TSMParams
from .contract import Capabilities, MeasurementLoop
from .registry import check_options
from .sensors import encoder_resolution_rad

__all__ = ["LQGServo", "LQGDesign", "LQGSampled", "lqg_design_model", "modal_truncation", "lqg_design",
           "LQG_DEFAULTS"]

#: the defaults of the design's weights (a [controller] field left at 0 takes these)
#: (a search of ten weight sets on the *nominal* preset, the tests of docs/make_rig_structures.py:
#: the lowest rms tracking error plus hold limit cycle with a voltage noise std of at most 1 V)
LQG_DEFAULTS = {"integral_weight_per_N2s2": 1e7, "voltage_weight_per_V2": 1e-3, "process_noise_V": 0.1,
                "force_noise_N": 0.02}
#: the [controller] field of each weight (0: the default)
LQG_FIELDS = {"integral_weight_per_N2s2": "lqg_integral_weight_per_N2s2",
              "voltage_weight_per_V2": "lqg_voltage_weight_per_V2",
              "process_noise_V": "lqg_process_noise_V"}
#: the [controller] field of the capstan-branch fraction of the reference input (0: off)
CAPSTAN_FF_FIELD = "lqg_capstan_ff_fraction"
#: the [controller] field of the integrator's dead zone (0: off)
DEADBAND_FIELD = "lqg_integral_deadband_N"
#: the branch state's transition, N (:class:`~tsmdob.control.feedforward.HysteresisInverse`'s default)
CAPSTAN_TRANSITION_N = 0.05
_IDEAL_ANGLE_NOISE_RAD = 1e-7


def modal_truncation(sys, cutoff_rad_s: float, residualise: bool = False):
    """The continuous state space ``sys`` (python-control) restricted to its modes with
    abs(s) < ``cutoff_rad_s``: the real Schur form ordered slow-first, block-diagonalised
    by a Sylvester equation, the fast block dropped (no feedthrough added), or with
    ``residualise`` replaced by its DC gain (D_r = D - C_2 A_22^-1 B_2: the singular
    perturbation of the fast modes, which keeps the DC gain exact).

    Raises
    ------
    ValueError
        If the cutoff is not positive, or no mode or every mode is below it.
    """
    import control
    import scipy.linalg as sl

    cut = v.positive("cutoff_rad_s", cutoff_rad_s)
    A, B, C = (np.asarray(x, float) for x in (sys.A, sys.B, sys.C))
    T, Z, k = sl.schur(A / cut, output="real", sort="iuc")  # abs(s / cut) < 1 first
    T = T * cut
    n = A.shape[0]
    if k == 0 or k == n:
        raise ValueError(f"cutoff_rad_s = {cut:g} keeps {k} of the {n} modes; it must keep some and drop some "
                         f"(the modes' abs(s) run from {np.min(np.abs(np.linalg.eigvals(A))):.4g} to "
                         f"{np.max(np.abs(np.linalg.eigvals(A))):.4g} rad/s)")
    X = sl.solve_sylvester(T[:k, :k], -T[k:, k:], -T[:k, k:])
    W = np.eye(n)
    W[:k, k:] = -X  # x_slow = W[:k] Z^T x
    Ar = T[:k, :k]
    Br = (W @ Z.T @ B)[:k]
    Cr = (C @ Z)[:, :k]
    Dr = np.zeros((C.shape[0], B.shape[1]))
    if residualise:
        Cf = (C @ Z)[:, :k] @ X + (C @ Z)[:, k:]  # C Z [[I, X], [0, I]], the fast columns
        Dr = np.asarray(sys.D, float) - Cf @ np.linalg.solve(T[k:, k:], (W @ Z.T @ B)[k:])
    return control.ss(Ar, Br, Cr, Dr, inputs=sys.input_labels, outputs=sys.output_labels)


def lqg_design_model(nominal: TSMParams, cutoff_rad_s: float = 3e4):
    """The module's design model of ``nominal``: a continuous python-control state space,
    input v_m [V], outputs F_ext [N] (times e^-lambda) and theta_l [rad]."""
    import control

    from ..plant import plant_model

    if not isinstance(nominal, TSMParams):
        raise ValueError(f"nominal must be a TSMParams, got {nominal!r}")
    P = plant_model(nominal, "dynamic").linear_frictionless()
    f = nominal.tendon.segments
    C = np.zeros((2, P.nstates))
    C[0] = np.asarray(P.C)[0] * math.exp(-nominal.friction_exponent)
    C[1, 2 * f + 1] = 1.0  # theta_l
    full = control.ss(P.A, P.B, C, np.zeros((2, 1)), inputs=["v_m"], outputs=["F_ext", "theta_l"])
    return modal_truncation(full, cutoff_rad_s)


@dataclass(frozen=True)
class LQGDesign:
    """The discrete design of the module's docstring (arrays in SI units).

    Attributes
    ----------
    A, B, C : ndarray
        The ZOH design model at T_s (C's rows: F, theta_l).
    K_x : ndarray
        State feedback gain (n,), V per state unit.
    K_I : float
        Integral gain, V/(N s).
    M : ndarray
        Current-estimator gain (n, 2); L = A M is ``dlqe``'s.
    N_x : ndarray
        Steady state per N of reference (n,).
    N_u : float
        Steady voltage per N of reference, V/N.
    sample_time_s : float
        T_s, s.
    regulator_poles, observer_poles : ndarray
        ``dlqr``'s and ``dlqe``'s closed-loop eigenvalues (z plane).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K_x: np.ndarray
    K_I: float
    M: np.ndarray
    N_x: np.ndarray
    N_u: float
    sample_time_s: float
    regulator_poles: np.ndarray
    observer_poles: np.ndarray

    def controller_ss(self):
        """The linear controller (no saturation) as a discrete python-control state space:
        states (x_p, x_I), inputs (r, F, theta_l), output u [V]."""
        import control

        A, B, C, M, Kx = self.A, self.B, self.C, self.M, self.K_x[None, :]
        n = A.shape[0]
        Ts = self.sample_time_s
        I_MC = np.eye(n) - M @ C
        # u = Dr r - Kx (I - M C) x_p - Kx M y - K_I x_I
        Cu = np.hstack([-Kx @ I_MC, [[-self.K_I]]])
        Du = np.hstack([[[self.N_u + float((Kx @ self.N_x)[0])]], -Kx @ M])
        Ak = np.zeros((n + 1, n + 1))
        Ak[:n, :n] = A @ I_MC + B @ Cu[:, :n]
        Ak[:n, n:] = B @ Cu[:, n:]
        Ak[n, n] = 1.0
        Bk = np.zeros((n + 1, 3))
        Bk[:n, :] = np.hstack([np.zeros((n, 1)), A @ M]) + B @ Du
        Bk[n, :] = [Ts, -Ts, 0.0]
        return control.ss(Ak, Bk, Cu, Du, Ts, inputs=["r", "F_ext", "theta_l"], outputs=["v_m"])


def lqg_design(model, sample_time_s: float, *, integral_weight_per_N2s2: float, voltage_weight_per_V2: float,
               process_noise_V: float, force_noise_N: float, angle_noise_rad: float) -> LQGDesign:
    """The discrete LQG servo of the module's docstring on the continuous design ``model``
    (input v_m, outputs F and theta_l, as :func:`lqg_design_model` gives), at T_s."""
    import control

    Ts = v.positive("sampling.sample_time_s", sample_time_s)
    qi = v.positive("controller.lqg_integral_weight_per_N2s2", integral_weight_per_N2s2)
    rho = v.positive("controller.lqg_voltage_weight_per_V2", voltage_weight_per_V2)
    w = v.positive("controller.lqg_process_noise_V", process_noise_V)
    sf = v.positive("controller.lqg_force_noise_N", force_noise_N)
    sa = v.positive("angle_noise_rad", angle_noise_rad)
    Pd = control.c2d(control.ss(model.A, model.B, model.C, np.zeros((2, 1))), Ts, "zoh")
    A, B, C = (np.asarray(x, float) for x in (Pd.A, Pd.B, Pd.C))
    n = A.shape[0]
    CF = C[:1]
    Aa = np.block([[A, np.zeros((n, 1))], [-Ts * CF, np.ones((1, 1))]])
    Ba = np.vstack([B, [[0.0]]])
    Qa = np.zeros((n + 1, n + 1))
    Qa[:n, :n] = CF.T @ CF
    Qa[n, n] = qi
    K, _, E = control.dlqr(Aa, Ba, Qa, [[rho]])
    K = np.asarray(K, float)
    L, _, Eo = control.dlqe(A, B, C, [[w * w]], np.diag([sf * sf, sa * sa]))
    M = np.linalg.solve(A, np.asarray(L, float))
    ss = np.linalg.solve(np.block([[A - np.eye(n), B], [CF, np.zeros((1, 1))]]), np.r_[np.zeros(n), 1.0])
    return LQGDesign(A, B, C, K[0, :n].copy(), float(K[0, n]), M, ss[:n], float(ss[n]), Ts, np.asarray(E),
                     np.asarray(Eo))


@dataclass(frozen=True)
class LQGServo:
    """The LQG servo of the module's docstring (registered as ``lqg``).

    Parameters
    ----------
    nominal : TSMParams
        The plant the design model is built from.
    integral_weight_per_N2s2 : float
        q_I > 0, the cost's weight on the integral of the force error, 1/(N s)^2.
    voltage_weight_per_V2 : float
        rho > 0, the cost's weight on the voltage, 1/V^2 (the force's weight is 1/N^2).
    process_noise_V : float
        The Kalman filter's process noise std at the motor voltage, V (larger: a faster observer).
    force_noise_N : float, default 0.02
        The Kalman filter's force-sensor noise std, N (the design's, not the run's).
    cutoff_rad_s : float, default 3e4
        The design model keeps the modes below this, rad/s.
    capstan_ff_fraction : float, default 0
        c >= 0 of the reference input on the capstan's branch (the module's docstring; 0: off).
    integral_deadband_N : float, default 0
        d >= 0, N: the integrator holds while abs(r - F) <= d (the module's docstring; 0: off).

    Raises
    ------
    ValueError
        If ``nominal`` is not a TSMParams or a weight is not a positive number (naming it).

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> LQGServo.from_params(load_preset("lee2025-nominal")).capabilities.measurements
    ('force_N', 'motor_angle_rad')
    """

    nominal: TSMParams
    integral_weight_per_N2s2: float = LQG_DEFAULTS["integral_weight_per_N2s2"]
    voltage_weight_per_V2: float = LQG_DEFAULTS["voltage_weight_per_V2"]
    process_noise_V: float = LQG_DEFAULTS["process_noise_V"]
    force_noise_N: float = LQG_DEFAULTS["force_noise_N"]
    cutoff_rad_s: float = 3e4
    capstan_ff_fraction: float = 0.0
    integral_deadband_N: float = 0.0
    kind = "lqg"
    #: the sampled loop only (it reads the encoder's angle); exportable (:meth:`export_form`,
    #: the design fixed at export); design may tune its weights and the capstan branch's fraction
    capabilities = Capabilities(continuous=False, sampled=True, exportable=True,
                                measurements=("force_N", "motor_angle_rad"),
                                tunable=(*LQG_FIELDS.values(), CAPSTAN_FF_FIELD))

    def __post_init__(self):
        if not isinstance(self.nominal, TSMParams):
            raise ValueError(f"controller.nominal must be a TSMParams (the plant of the design model), "
                             f"got {self.nominal!r}")
        for name in ("integral_weight_per_N2s2", "voltage_weight_per_V2", "process_noise_V"):
            object.__setattr__(self, name, v.positive(f"controller.{LQG_FIELDS[name]}", getattr(self, name)))
        object.__setattr__(self, "force_noise_N", v.positive("controller.force_noise_N", self.force_noise_N))
        object.__setattr__(self, "cutoff_rad_s", v.positive("controller.cutoff_rad_s", self.cutoff_rad_s))
        object.__setattr__(self, "capstan_ff_fraction", v.nonnegative(f"controller.{CAPSTAN_FF_FIELD}",
                                                                      self.capstan_ff_fraction))
        object.__setattr__(self, "integral_deadband_N", v.nonnegative(f"controller.{DEADBAND_FIELD}",
                                                                      self.integral_deadband_N))

    @classmethod
    def from_params(cls, p: TSMParams, q=None, **options) -> LQGServo:
        """The design model of ``p`` and the weights of ``p.controller``'s ``lqg_*`` fields
        (0: :data:`LQG_DEFAULTS`), ``lqg_capstan_ff_fraction`` and ``lqg_integral_deadband_N``;
        ``q`` is accepted and unused; no options."""
        check_options("lqg", options, ())
        if not isinstance(p, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {p!r}")
        weights = {name: getattr(p.controller, fld, 0.0) or LQG_DEFAULTS[name] for name, fld in LQG_FIELDS.items()}
        return cls(p, **weights, capstan_ff_fraction=getattr(p.controller, CAPSTAN_FF_FIELD, 0.0),
                   integral_deadband_N=getattr(p.controller, DEADBAND_FIELD, 0.0))

    def design_model(self):
        """:func:`lqg_design_model` of the nominal plant."""
        return lqg_design_model(self.nominal, self.cutoff_rad_s)

    def design(self, sample_time_s: float, angle_noise_rad: float = _IDEAL_ANGLE_NOISE_RAD) -> LQGDesign:
        """:func:`lqg_design` at T_s with the encoder's angle noise std ``angle_noise_rad``."""
        return lqg_design(self.design_model(), sample_time_s, integral_weight_per_N2s2=self.integral_weight_per_N2s2,
                          voltage_weight_per_V2=self.voltage_weight_per_V2, process_noise_V=self.process_noise_V,
                          force_noise_N=self.force_noise_N, angle_noise_rad=angle_noise_rad)

    def design_for(self, settings) -> LQGDesign:
        """The design at ``settings.sample_time_s`` with the encoder of ``settings`` (one count / sqrt 12)."""
        if settings.drive != "voltage":
            raise ValueError(f"controller 'lqg' is designed for a voltage drive: sampling.drive must be 'voltage', "
                             f"got {settings.drive!r}")
        res = encoder_resolution_rad(settings.encoder_counts_per_rev, self.nominal.motor.gear_ratio)
        return self.design(settings.sample_time_s, res / math.sqrt(12.0) if res > 0 else _IDEAL_ANGLE_NOISE_RAD)

    def state_space(self):
        """None: the servo reads the encoder's angle, which the continuous engine does not pass."""
        raise ValueError("lqg reads the motor angle from the encoder: it has no state-space form on (r, F_ext) "
                         "and runs in the sampled-data loop only (give a [sampling] table, or call "
                         "tsmdob.sim.simulate_sampled)")

    def loop(self, settings=None) -> MeasurementLoop:
        """The loop of the check (:class:`~tsmdob.control.contract.MeasurementLoop`): the
        discrete servo of :meth:`design_for` (``settings``; None: the defaults of
        :class:`~tsmdob.control.discrete.SampledSettings`) on the force and the motor angle,
        its feedback part u = K(z) [F, theta_l] (the linear controller, no saturation). It is
        discrete only: :mod:`tsmdob.robust.certify` checks it on sampled plants, never certifies it."""
        import control

        if settings is None:
            from .discrete import SampledSettings

            settings = SampledSettings()
        K = self.design_for(settings).controller_ss()
        A, B, C, D = (np.asarray(x, float) for x in (K.A, K.B, K.C, K.D))
        Kfb = control.ss(A, B[:, 1:], C, D[:, 1:], K.dt, inputs=["F_ext", "theta_l"], outputs=["v_m"])
        return MeasurementLoop(("force_N", "motor_angle_rad"), discrete=Kfb,
                               equivalent="the discrete servo at its sample time on the zero-order-hold "
                                          "discretised design model (no quantisation, delay or saturation)")

    def sampled_controller(self, settings) -> LQGSampled:
        """The discrete servo of :meth:`design_for` with the voltage limit of ``settings``."""
        return LQGSampled(self.design_for(settings), settings.v_max_V, settings.anti_windup, self.kind,
                          capstan_exponent=self.capstan_ff_fraction * self.nominal.friction_exponent,
                          integral_deadband_N=self.integral_deadband_N)

    def export_form(self, settings, gear_ratio: float) -> LQGSampled:
        """The controller ``export-c`` writes: :meth:`sampled_controller`, which reads the raw
        force and encoder angle already, with the encoder's count in rad of theta_l for the C
        header (``gear_ratio``: the plant's n_g)."""
        return dataclasses.replace(self.sampled_controller(settings), encoder_resolution_rad=encoder_resolution_rad(
            settings.encoder_counts_per_rev, gear_ratio))


@dataclass
class LQGSampled:
    """The sampled LQG servo: ``step(r, [F, theta_l]) -> (u, 0)`` (the module's docstring);
    ``encoder_resolution_rad`` is one encoder count as an angle of theta_l, rad (0: an ideal
    angle sensor), for the exported C's header; ``capstan_exponent`` is c lambda_n of the
    reference input on the capstan's branch (0: r itself; the module's docstring), its branch
    state's transition ``transition_N``; ``integral_deadband_N`` is the integrator's dead zone,
    N (0: none; the module's docstring)."""

    design: LQGDesign
    v_max_V: float = math.inf
    anti_windup: bool = True
    kind: str = "lqg"
    encoder_resolution_rad: float = 0.0
    capstan_exponent: float = 0.0
    transition_N: float = CAPSTAN_TRANSITION_N
    integral_deadband_N: float = 0.0
    #: what ``step`` reads, in this order (:data:`tsmdob.control.contract.MEASUREMENTS`)
    measurements = ("force_N", "motor_angle_rad")
    _x: np.ndarray = field(default=None, init=False, repr=False)
    _xi: float = field(default=0.0, init=False, repr=False)
    _s: float = field(default=1.0, init=False, repr=False)
    _r_prev: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self):
        self.capstan_exponent = v.nonnegative("capstan_exponent", self.capstan_exponent)
        self.transition_N = v.positive("transition_N", self.transition_N)
        self.integral_deadband_N = v.nonnegative("integral_deadband_N", self.integral_deadband_N)
        self.reset()

    @property
    def sample_time_s(self) -> float:
        """T_s, s."""
        return self.design.sample_time_s

    @property
    def state_estimate(self) -> np.ndarray:
        """The a-priori estimate x_p of the next sample (design-model coordinates)."""
        return self._x.copy()

    def reset(self):
        """The estimate and the integrator to zero; the branch state to +1 (the pulling
        branch) and the previous reference to 0."""
        self._x = np.zeros(self.design.A.shape[0])
        self._xi = 0.0
        self._s = 1.0
        self._r_prev = 0.0

    def reference_input(self, r: float) -> float:
        """Advance the branch state by the sample's reference ``r`` and return r_eq =
        r exp(c lambda_n (s - 1)), N (r itself when ``capstan_exponent`` is 0)."""
        if self.capstan_exponent == 0.0:
            return r
        dr = r - self._r_prev
        if dr != 0.0:
            sg = math.copysign(1.0, dr)
            self._s = sg - (sg - self._s) * math.exp(-abs(dr) / self.transition_N)
        self._r_prev = r
        return r * math.exp(self.capstan_exponent * (self._s - 1.0))

    def step(self, r: float, y) -> tuple[float, float]:
        """One sample: (applied voltage, 0) from r and y = (F_ext, theta_l)."""
        d = self.design
        y = np.asarray(y, float)
        x_hat = self._x + d.M @ (y - d.C @ self._x)
        r_eq = self.reference_input(r)
        u_lin = d.N_u * r_eq - float(d.K_x @ (x_hat - d.N_x * r_eq)) - d.K_I * self._xi
        u = min(max(u_lin, -self.v_max_V), self.v_max_V)
        e = r - float(y[0])
        if abs(e) <= self.integral_deadband_N:
            e = 0.0  # the dead zone: the integrator holds (with d = 0 only e = 0 itself, which adds nothing)
        # hold x_I where the voltage saturates and its next step (-K_I T_s e in u) pushes further
        if not (self.anti_windup and u != u_lin and np.sign(-d.K_I * e) == np.sign(u_lin - u)):
            self._xi += d.sample_time_s * e
        self._x = d.A @ x_hat + d.B[:, 0] * u
        return u, 0.0
