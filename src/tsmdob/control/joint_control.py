"""Joint-angle position control of a tendon-driven joint chain (issue 27, second part).

Three sampled-data controllers of the ``joint_dynamic`` plant (:mod:`tsmdob.plant.joints`:
each motor driven by a voltage), each one class, all built from the chain's description
(:class:`tsmdob.params.joints.JointChainParams`) and the routing's coupling matrix
C (q = C theta_m in the stiff-tendon limit, :func:`tsmdob.routing.coupling_matrix`), never
from typed-in numbers:

* :class:`JointEncoderPID` (``"joint_pid"``): a PID per joint on the quantised joint
  encoder, decoupled statically through the routing;
* :class:`MotorPID` (``"motor_pid"``): a PID per motor on the motor encoder, the joint
  reference mapped to motor angles by C^-1; uncompensated;
* :class:`HysteresisCompensatedMotorPID` (``"motor_pid_hysteresis"``): the same motor loop
  with an inverse-hysteresis feedforward on the motor reference (below).

**The common loop.** Every motor is the electrics (1) and shaft (2) of eq. (1)-(2); with
the inductance left out, v = (R_a / k_t) tau_m + k_e omega_m, k_t = eta n_g K_t and
k_e = K_e n_g, and the shaft is J_m theta'' = tau_m - B_m theta' - (tendon load). The loops
compute a desired acceleration a per axis,

    a = r'' + alpha r' + K_p e + K_i int e + K_d e',   alpha = B_m / J_m + k_t k_e / (R_a J_m),

(e the error, r'' and alpha r' the model feedforward; alpha is the shaft's damping with the
back-EMF's), and command v = (R_a / k_t) J_m a. On the free motor (no tendon load) the
shaft is theta'' + alpha theta' = a, so the error obeys
e''' + (alpha + K_d) e'' + K_p e' + K_i e = 0; placing s^3 + (alpha + K_d) s^2 + K_p s + K_i
at (s + w_c)^3 gives K_d = 3 w_c - alpha, K_p = 3 w_c^2, K_i = w_c^3 (``bandwidth_rad_s`` =
w_c). e' is the reference's rate minus the filtered backward difference of the measurement
(first-order low-pass, ``derivative_filter_s``).

**Static decoupling (joint loop).** The joint PID gives a desired joint acceleration
a_q per joint; the joint torques that produce it on the motors' inertia reflected through
the routing are tau_q = M_q a_q with M_q = C^-T J_m C^-1 (kinetic energy
theta'^T J_m theta' / 2 with theta' = C^-1 q'), and the motor torques are the transpose
map tau_m = C^T tau_q (virtual work: tau_m^T theta' = tau_q^T q'). Together
tau_m = J_m C^-1 a_q: each joint's loop sees its own decoupled double integrator.

**Inverse hysteresis (the pull-pull TSM's direction-dependent stretch).** In steady
sliding the lumped tendon-sheath of :mod:`tsmdob.plant.joints` holds T_d = E T_p with
E = exp(-phi z), z = +/-mu_c (the capstan ratio exp(-+lambda), lambda = mu_c phi, A13), and
T_0 + k delta = T_p (1 + E) / 2, i.e. T_0 + k_j delta_j = g_j T_d,j with g = (1 + E) / (2 E).
The joint torques are R_q^T T_d = tau and, for a consistent routing (pull-pull pairs), the
stretches are delta = R_m d_theta: the motor angles must lead the stiff-tendon map C^-1 q
by d_theta. So, linear in d_theta (exact for the lumped tendons in steady sliding, while
every tendon is taut),

    (R_q^T G^-1 K R_m) d_theta = tau - R_q^T G^-1 T_0,   G = diag(g_j), K = diag(k_j),

with tau = J q_r'' + B q_r' (the joints' own inertia and damping on the reference,
``load_compensation``; 0 without) and each tendon's sliding direction from the sign of
its distal take-up rate (R_q q_r')_j, smoothed: z_j = mu_c,j tanh((R_q q_r')_j /
(w_s max_k abs(R_q[j, k]))), ``smoothing_rad_s`` = w_s. The compensation's width is thus
the model's: at tau = 0 the motor's jump between the two directions is 2 d_theta with
k delta = g(e^-lambda) T_d - T_0 and, for a symmetric pair (T_d equal in both tendons),
T_d = 2 T_0 / (g(e^-lambda) + g(e^lambda)) = 2 T_0 / (1 + cosh lambda), i.e.
delta = (T_0 / k) sinh lambda / (1 + cosh lambda) = (T_0 / k) tanh(lambda / 2) per tendon
(:func:`backlash_half_width_m`; Appendix A's distributed tendon gives (A15)'s
xi_B = (T_0 l / (E A)) (e^lambda - lambda - 1) / lambda for the same slip, 9 % more on
Table 2's tendon). The reference for the motor loop is
theta_r = C^-1 q_r + d_theta, its rate C^-1 q_r' + d_theta' (d_theta' by the chain rule
through q_r' and q_r'', in closed form: :func:`hysteresis_offset_rate`).

**Bandwidths.** The defaults are the fastest of those tried on the planar wrist that the
sampled stability check (:func:`tsmdob.robust.joints.certify_joint_loop`) finds stable on
every plant of the wrist's uncertainty box (8192 vertices and 500 draws, frictionless and
sticking; ``benchmarks/wrist_loops.py``): the motor loops at w_c = 190 rad/s (largest abs(z)
0.990 over the box, gain margin 2.05 in K_t on the design wrist; 200 rad/s is unstable on 32
of those plants, 250 rad/s on 905), the joint loop at 100 rad/s (125 rad/s unstable on 20,
150 rad/s on 337). Faster loops track better on the design wrist (the motor loops at
250 rad/s: 0.3-0.9x the error, ``benchmarks/wrist_control.py``) and are an option
(``bandwidth_rad_s``), not the default: a default must hold over the set it is meant for.

Each controller's :meth:`~MotorPID.step` takes the sample's time, the joint reference and
its first two derivatives, the joint encoder's and the motor encoder's readings, and
returns the motor voltages (clipped at +/- ``v_max_V``); :meth:`~MotorPID.reset` clears
its states. The sampled loop that runs them against the plant is
:func:`tsmdob.sim.joint_control.simulate_joint_control`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..params import validate as v
from ..params.joints import JointChainParams
from ..plant.joints import JointDynamicPlant
from ..routing import coupling_matrix
from .registry import check_options

__all__ = ["JointLoopBase", "JointFeedback", "JointEncoderPID", "MotorPID", "HysteresisCompensatedMotorPID",
           "JointTorqueLoop", "JOINT_CONTROLLERS", "JOINT_TORQUE_CONTROLLERS", "joint_controller", "pid_gains",
           "hysteresis_offset", "hysteresis_offset_rate", "backlash_half_width_m"]


def pid_gains(bandwidth_rad_s: float, alpha_per_s: float) -> tuple[float, float, float]:
    """(K_p [1/s^2], K_i [1/s^3], K_d [1/s]) placing s^3 + (alpha + K_d) s^2 + K_p s + K_i at
    (s + w_c)^3, w_c = ``bandwidth_rad_s`` (module docstring); K_d may not be negative."""
    w = v.positive("bandwidth_rad_s", bandwidth_rad_s)
    kd = 3.0 * w - alpha_per_s
    if kd < 0.0:
        raise ValueError(f"bandwidth_rad_s must be at least alpha / 3 = {alpha_per_s / 3:.6g} rad/s (the motor's "
                         f"own damping), got {w!r}")
    return 3.0 * w * w, w ** 3, kd


def backlash_half_width_m(pretension_N, stiffness_N_per_m, lam):
    """delta = (T_0 / k) tanh(lambda / 2), m: the stretch of one tendon of a symmetric pull-pull
    pair in steady sliding with no joint load, the half-width of the motor's dead band per
    tendon (module docstring; k = E A / l)."""
    return np.asarray(pretension_N, float) / np.asarray(stiffness_N_per_m, float) * np.tanh(
        np.asarray(lam, float) / 2.0)


def hysteresis_offset(plant: JointDynamicPlant, q_rate, q_acc=None, *, smoothing_rad_s: float = 0.05,
                      load_compensation: bool = True) -> np.ndarray:
    """d_theta, rad per motor: the motor angles' lead over C^-1 q that the lumped tendons'
    steady-sliding stretch needs at joint rate ``q_rate`` (and acceleration ``q_acc`` for the
    joints' inertia; module docstring). ``plant`` gives the routing and the tendons."""
    qd = np.asarray(q_rate, float)
    qa = np.zeros_like(qd) if q_acc is None else np.asarray(q_acc, float)
    ud = plant.R_q @ qd
    scale = smoothing_rad_s * np.max(np.abs(plant.R_q), axis=1)
    z = plant.mu_c * np.tanh(ud / scale)
    E = np.exp(-plant.phi * z)
    ginv = 2.0 * E / (1.0 + E)
    A = plant.R_q.T @ (ginv[:, None] * plant.k[:, None] * plant.R_m)
    tau = plant.J * qa + plant.B * qd if load_compensation else np.zeros_like(qd)
    return np.linalg.solve(A, tau - plant.R_q.T @ (ginv * plant.T0))


def hysteresis_offset_rate(plant: JointDynamicPlant, q_rate, q_acc=None, *, smoothing_rad_s: float = 0.05,
                           load_compensation: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(d_theta, d_theta'): :func:`hysteresis_offset` and its rate along the reference, the
    derivative along q_r' in the direction q_r'' (q_r'' held: the jerk is not fed), in closed
    form by the chain rule: with x_j = (R_q q_r')_j / s_j, z_j = mu_c,j tanh x_j,
    E_j = exp(-phi_j z_j) and ginv_j = 2 E_j / (1 + E_j), dginv_j = 2 dE_j / (1 + E_j)^2,
    dE_j = -phi_j E_j mu_c,j (1 - tanh^2 x_j) (R_q q_r'')_j / s_j, and
    A d_theta' = B q_r'' - R_q^T (dginv T_0) - dA d_theta (dA = R_q^T diag(dginv k) R_m; B q_r''
    only with ``load_compensation``)."""
    qd = np.asarray(q_rate, float)
    qa = np.zeros_like(qd) if q_acc is None else np.asarray(q_acc, float)
    scale = smoothing_rad_s * np.max(np.abs(plant.R_q), axis=1)
    x, dx = (plant.R_q @ qd) / scale, (plant.R_q @ qa) / scale
    th = np.tanh(x)
    E = np.exp(-plant.phi * (plant.mu_c * th))
    ginv = 2.0 * E / (1.0 + E)
    dginv = 2.0 * (-plant.phi * E * plant.mu_c * (1.0 - th * th) * dx) / (1.0 + E) ** 2
    A = plant.R_q.T @ (ginv[:, None] * plant.k[:, None] * plant.R_m)
    dA = plant.R_q.T @ (dginv[:, None] * plant.k[:, None] * plant.R_m)
    tau = plant.J * qa + plant.B * qd if load_compensation else np.zeros_like(qd)
    dtau = plant.B * qa if load_compensation else np.zeros_like(qd)
    d0 = np.linalg.solve(A, tau - plant.R_q.T @ (ginv * plant.T0))
    return d0, np.linalg.solve(A, dtau - plant.R_q.T @ (dginv * plant.T0) - dA @ d0)


class JointFeedback(NamedTuple):
    """A joint loop's feedback as a discrete state space at its sample time, reference held at
    0 (:meth:`JointLoopBase.feedback`): x+ = A x + B y, u = C x + D y, u the motor voltages,
    y what the loop measures (``measures``): the joint angles (``"joint"``), the motor angles
    (``"motor"``), or the motor angles then the tendons' tensions at the motors or at the joint
    (``"motor+tension_in"``, ``"motor+tension_out"``: the torque loop); x = [integrators,
    filtered rates, previous measurement], one of each per axis (and the torque loop's
    integrators, one per joint)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    sample_time_s: float
    measures: str


class JointLoopBase:
    """What the three joint loops share: the motor model, the gains, the PID per axis on an
    error in motor or joint coordinates, the voltage (module docstring).

    Parameters
    ----------
    params : JointChainParams
        The chain the loop is designed on (its motors, routing, tendons).
    sample_time_s : float
        T_s of the sampled loop, s.
    bandwidth_rad_s : float, optional
        w_c, the triple closed-loop pole of each axis on the free motor (default: the loop's
        ``default_bandwidth_rad_s``, 190 rad/s for the motor loops, 100 rad/s for the joint
        loop: stable over the wrist's uncertainty box; module docstring).
    derivative_filter_s : float
        tau_d of the first-order low-pass on the measurement's backward difference, s (0: none).
    feedforward : bool
        Add the motor model's r'' + alpha r' (True) or not.
    v_max_V : float
        Voltage limit per motor (the integrator stops while the output is clipped).
    integrator_deadband_rad : float or array, optional
        The integrators hold while the axis's error is at most this, rad (one value, or one
        per axis; 0: off). Half an encoder count stops the hunting of an integral loop across
        the counts at a hold (the joint loop on the planar wrist: up to 0.105 degrees half
        peak-to-peak on 20 plants without it, none with it) at the price of a static error
        within about a count and a larger tracking error (README); the linear :meth:`feedback`
        is the loop outside the band. Default: 0 for the motor loops (their encoder is the
        run's, not the chain's), half of each joint encoder's count for ``joint_pid``.
    """

    name = ""
    #: the encoder the loop closes on: "joint" (the joint encoders) or "motor" (the motor encoders)
    measures = "motor"
    #: w_c when ``bandwidth_rad_s`` is not given, rad/s
    default_bandwidth_rad_s = 190.0
    #: the options the constructor takes after ``params`` and ``sample_time_s``
    options: tuple[str, ...] = ("bandwidth_rad_s", "derivative_filter_s", "feedforward", "v_max_V",
                                "integrator_deadband_rad")

    def __init__(self, params: JointChainParams, sample_time_s: float = 1e-3, *, bandwidth_rad_s: float | None = None,
                 derivative_filter_s: float = 1e-3, feedforward: bool = True, v_max_V: float = 24.0,
                 integrator_deadband_rad=0.0):
        if not isinstance(params, JointChainParams):
            raise ValueError(f"params must be a JointChainParams, got {type(params).__name__}")
        self.params = params
        self.plant = JointDynamicPlant(params)
        n_j, n_m = len(params.chain.joints), len(params.chain.motors)
        if n_j != n_m:
            raise ValueError(f"the joint loops need as many motors as joints (C square), got {n_m} motors for "
                             f"{n_j} joints")
        self.sample_time_s = v.positive("sample_time_s", sample_time_s)
        self.derivative_filter_s = v.nonnegative("derivative_filter_s", derivative_filter_s)
        self.v_max_V = v.positive("v_max_V", v_max_V)
        band = np.broadcast_to(np.asarray(integrator_deadband_rad, float), (n_m,)).copy() \
            if np.ndim(integrator_deadband_rad) <= 1 and np.size(integrator_deadband_rad) in (1, n_m) else None
        if band is None or not np.all(np.isfinite(band)) or np.any(band < 0.0):
            raise ValueError(f"integrator_deadband_rad must be >= 0, one value or one per axis ({n_m}), got "
                             f"{integrator_deadband_rad!r}")
        #: the integrators' deadband per axis, rad
        self.integrator_deadband_rad = band
        if not isinstance(feedforward, bool):
            raise ValueError(f"feedforward must be true or false, got {feedforward!r}")
        self.feedforward = feedforward
        self.C = coupling_matrix(params)
        self.C_inv = np.linalg.inv(self.C)
        p = self.plant
        self.alpha = p.B_m / p.J_m + p.k_torque * p.k_emf / (p.R * p.J_m)  # per motor, 1/s
        if not np.allclose(self.alpha, self.alpha[0], rtol=1e-12):
            raise ValueError("the joint loops need motors of one model (the same alpha = B/J + k_t k_e/(R J))")
        if bandwidth_rad_s is None:
            bandwidth_rad_s = self.default_bandwidth_rad_s
        self.kp, self.ki, self.kd = pid_gains(bandwidth_rad_s, float(self.alpha[0]))
        self.bandwidth_rad_s = float(bandwidth_rad_s)
        self.volts_per_accel = p.R * p.J_m / p.k_torque  # (R_a / k_t) J_m, V s^2/rad per motor
        self._a = math.exp(-self.sample_time_s / self.derivative_filter_s) if self.derivative_filter_s > 0 else 0.0
        self.reset()

    def reset(self):
        """Clear the integrators, the derivative filters and the previous measurement."""
        n = len(self.params.chain.motors)
        self._int = np.zeros(n)
        self._rate = np.zeros(n)
        self._prev = None

    def accel_to_volts(self) -> np.ndarray:
        """G, motors x axes: the voltages per unit desired acceleration of each axis
        (diag((R_a / k_t) J_m) for the motor loops; the joint loop's static decoupling
        diag(R_a / k_t) C^T M_q, which is diag((R_a / k_t) J_m) C^-1)."""
        return np.diag(self.volts_per_accel)

    def feedback(self) -> JointFeedback:
        """The loop's linear feedback at its sample time with the reference at 0
        (:class:`JointFeedback`), exactly what :meth:`step` does while the voltage is not
        clipped: rate+ = a rate + (1 - a)(y - y_prev) / T_s, u = G (K_i int - K_p y - K_d rate+),
        int+ = int - T_s y, y_prev+ = y (a = exp(-T_s / tau_d); G = :meth:`accel_to_volts`).
        The reference's feedforwards (and the inverse hysteresis) act outside this loop."""
        n = len(self.params.chain.motors)
        T, a = self.sample_time_s, self._a
        eye, zero = np.eye(n), np.zeros((n, n))
        c = (1.0 - a) / T
        A = np.block([[eye, zero, zero], [zero, a * eye, -c * eye], [zero, zero, zero]])
        B = np.vstack([-T * eye, c * eye, eye])
        G = self.accel_to_volts()
        C = G @ np.hstack([self.ki * eye, -self.kd * a * eye, self.kd * c * eye])
        D = G * (-self.kp - self.kd * c)
        return JointFeedback(A, B, C, D, T, self.measures)

    def motor_reference(self, q_ref, q_rate, q_acc):
        """(theta_r, theta_r', theta_r'') of the motors for the joint reference: C^-1 q_r and
        its derivatives (the uncompensated map)."""
        return self.C_inv @ q_ref, self.C_inv @ q_rate, self.C_inv @ q_acc

    def _pid(self, r, r_rate, r_acc, y):
        """The desired acceleration per axis from reference r (with r', r'') and measurement y."""
        T = self.sample_time_s
        if self._prev is None:
            raw = np.zeros_like(y)
        else:
            raw = (y - self._prev) / T
        self._prev = y.copy()
        self._rate = self._a * self._rate + (1.0 - self._a) * raw
        e = r - y
        a = self.kp * e + self.ki * self._int + self.kd * (r_rate - self._rate)
        if self.feedforward:
            a = a + r_acc + self.alpha * r_rate
        return a, e

    def _volts(self, accel_motor, e):
        u = self.volts_per_accel * accel_motor
        clipped = np.clip(u, -self.v_max_V, self.v_max_V)
        active = (clipped == u) & (np.abs(e) > self.integrator_deadband_rad)
        self._int = self._int + np.where(active, e, 0.0) * self.sample_time_s
        return clipped

    def step(self, t, q_ref, q_rate, q_acc, joint_measured, motor_measured):
        """The motor voltages [V] at sample time ``t`` [s] for the joint reference ``q_ref``
        [rad] with its rate and acceleration, the joint encoder's angles and the motor
        encoder's angles (rad, arrays over joints and motors)."""
        raise NotImplementedError  # pragma: no cover - each loop defines it


class JointEncoderPID(JointLoopBase):
    """A PID per joint on the joint encoder's angle; joint accelerations to joint torques
    M_q a_q, to motor torques by C^T (static decoupling, module docstring)."""

    name = "joint_pid"
    measures = "joint"
    default_bandwidth_rad_s = 100.0

    def __init__(self, params, sample_time_s=1e-3, *, derivative_filter_s: float = 2e-3,
                 integrator_deadband_rad=None, **options):
        if integrator_deadband_rad is None and isinstance(params, JointChainParams):
            # half of each joint encoder's count (0 for a joint read ideally)
            integrator_deadband_rad = [0.0 if j.encoder_counts is None else math.pi / j.encoder_counts
                                       for j in params.chain.joints]
        super().__init__(params, sample_time_s, derivative_filter_s=derivative_filter_s,
                         integrator_deadband_rad=0.0 if integrator_deadband_rad is None else integrator_deadband_rad,
                         **options)
        Jm = np.diag(self.plant.J_m)
        #: M_q = C^-T J_m C^-1, the motors' inertia seen at the joints, kg m^2
        self.joint_inertia = self.C_inv.T @ Jm @ self.C_inv

    def step(self, t, q_ref, q_rate, q_acc, joint_measured, motor_measured):
        """The motor voltages [V]: the joint PID's accelerations through M_q and C^T."""
        a_q, e = self._pid(np.asarray(q_ref, float), np.asarray(q_rate, float), np.asarray(q_acc, float),
                           np.asarray(joint_measured, float))
        tau_q = self.joint_inertia @ a_q
        tau_m = self.C.T @ tau_q
        return self._volts(tau_m / self.plant.J_m, e)

    def accel_to_volts(self) -> np.ndarray:
        """G = diag(R_a / k_t) C^T M_q: the voltages per unit desired joint acceleration."""
        return np.diag(self.volts_per_accel / self.plant.J_m) @ self.C.T @ self.joint_inertia


class MotorPID(JointLoopBase):
    """A PID per motor on the motor encoder's angle, the reference C^-1 q_r (uncompensated)."""

    name = "motor_pid"

    def step(self, t, q_ref, q_rate, q_acc, joint_measured, motor_measured):
        """The motor voltages [V]: the motor PID on theta_r = :meth:`motor_reference`."""
        r, rd, rdd = self.motor_reference(np.asarray(q_ref, float), np.asarray(q_rate, float),
                                          np.asarray(q_acc, float))
        a, e = self._pid(r, rd, rdd, np.asarray(motor_measured, float))
        return self._volts(a, e)


class HysteresisCompensatedMotorPID(MotorPID):
    """:class:`MotorPID` on theta_r = C^-1 q_r + d_theta, the inverse-hysteresis lead of
    :func:`hysteresis_offset` (module docstring).

    Extra options: ``smoothing_rad_s`` (w_s, the joint rate over which the direction's switch
    is smoothed by tanh) and ``load_compensation`` (include the stretch of the joints' own
    J q_r'' + B q_r')."""

    name = "motor_pid_hysteresis"
    options = (*JointLoopBase.options, "smoothing_rad_s", "load_compensation")

    def __init__(self, params, sample_time_s=1e-3, *, smoothing_rad_s: float = 0.05,
                 load_compensation: bool = True, **options):
        self.smoothing_rad_s = v.positive("smoothing_rad_s", smoothing_rad_s)
        if not isinstance(load_compensation, bool):
            raise ValueError(f"load_compensation must be true or false, got {load_compensation!r}")
        self.load_compensation = load_compensation
        super().__init__(params, sample_time_s, **options)

    def offset(self, q_rate, q_acc):
        """d_theta [rad per motor] at joint rate ``q_rate`` and acceleration ``q_acc``."""
        return hysteresis_offset(self.plant, q_rate, q_acc, smoothing_rad_s=self.smoothing_rad_s,
                                 load_compensation=self.load_compensation)

    def motor_reference(self, q_ref, q_rate, q_acc):
        """(theta_r, theta_r', theta_r''): C^-1 q_r + d_theta, its rate with d_theta' by the
        chain rule through q_r' (:func:`hysteresis_offset_rate`, in closed form), and C^-1 q_r''."""
        r, rd, rdd = super().motor_reference(q_ref, q_rate, q_acc)
        d0, d_rate = hysteresis_offset_rate(self.plant, q_rate, q_acc, smoothing_rad_s=self.smoothing_rad_s,
                                            load_compensation=self.load_compensation)
        return r + d0, rd + d_rate, rdd


class JointTorqueLoop(MotorPID):
    """Joint torque control against an environment (issue 27): an outer integral loop on the
    measured joint torques around the inner :class:`MotorPID`.

    The reference is the joint torques tau_r (N m, one per joint). The joint-angle reference of
    the inner motor loop is q_r = tau_r / K_q + K_I int (tau_r - tau_hat) dt, with K_q the
    environment's stiffness at each joint on the design chain (h^2 K of its ``environment``) and
    the torque measured as tau_hat = R_q^T T: the tendons' tensions at the motors (``torque_sensor
    = "proximal"``, load cells at the motor pulleys) or at the joint (``"distal"``). Its rate,
    for the inner loop's feedforward, is tau_r' / K_q + K_I (tau_r - tau_hat), its acceleration
    tau_r'' / K_q. With the inner loop fast and tau_hat = K_q q the torque follows
    tau' = w_t (tau_r - tau) + tau_r': a first-order lag of w_t = K_I K_q (``torque_bandwidth_rad_s``
    = w_t, K_I = w_t / K_q); the integral makes the measured torque exact at a hold whatever the
    environment's true stiffness. What the proximal sensor cannot see is the sheath's friction
    between it and the joint: the joint's torque R_q^T T_d differs from the measured one by the
    capstan's loss.

    Extra options: ``torque_bandwidth_rad_s`` (w_t) and ``torque_sensor``. Needs an
    environment on every joint."""

    name = "joint_torque"
    measures = "tension"
    #: what the reference is: the joints' torques, N m
    reference_kind = "torque"
    options = (*JointLoopBase.options, "torque_bandwidth_rad_s", "torque_sensor")

    def __init__(self, params, sample_time_s=1e-3, *, torque_bandwidth_rad_s: float = 30.0,
                 torque_sensor: str = "proximal", **options):
        super().__init__(params, sample_time_s, **options)
        self.torque_bandwidth_rad_s = v.positive("torque_bandwidth_rad_s", torque_bandwidth_rad_s)
        self.torque_sensor = v.choice("torque_sensor", torque_sensor, ("proximal", "distal"))
        stiff = self.plant.env_stiffness_Nm_per_rad
        missing = [j.name for j, k in zip(params.chain.joints, stiff, strict=True) if k <= 0.0]
        if missing:
            raise ValueError(f"joint_torque needs an environment with stiffness > 0 on every joint (joint.environment "
                             f"and contact_length_m), got none on {', '.join(missing)}")
        #: K_q = h^2 K of each joint's environment on the design chain, N m/rad
        self.env_stiffness_Nm_per_rad = stiff
        #: K_I = w_t / K_q, rad/(N m s)
        self.torque_integral_gain = self.torque_bandwidth_rad_s / stiff

    def reset(self):
        """Clear the inner loop's states and the torque integrator."""
        super().reset()
        self._tau_int = np.zeros(len(self.params.chain.joints))
        self._q_ref = np.zeros(len(self.params.chain.joints))

    def torque_estimate(self, tension_in, tension_out):
        """tau_hat = R_q^T T, N m, of the sensor's tensions (``torque_sensor``)."""
        T = tension_in if self.torque_sensor == "proximal" else tension_out
        return self.plant.R_q.T @ np.asarray(T, float)

    def joint_reference(self, tau_ref, tau_rate, tau_acc, tau_hat):
        """(q_r, q_r', q_r'') for the inner loop from the torque reference and the measured
        torque (the class docstring); advances the torque integrator by one sample."""
        e = np.asarray(tau_ref, float) - tau_hat
        q_r = np.asarray(tau_ref, float) / self.env_stiffness_Nm_per_rad + self.torque_integral_gain * self._tau_int
        q_rate = np.asarray(tau_rate, float) / self.env_stiffness_Nm_per_rad + self.torque_integral_gain * e
        q_acc = np.asarray(tau_acc, float) / self.env_stiffness_Nm_per_rad
        self._tau_int = self._tau_int + e * self.sample_time_s
        self._q_ref = q_r
        return q_r, q_rate, q_acc

    def feedback(self) -> JointFeedback:
        """The loop's linear feedback with the torque reference at 0 (:class:`JointFeedback`,
        ``measures`` ``"motor+tension_in"`` or ``"motor+tension_out"`` by ``torque_sensor``),
        exactly what :meth:`step` does while the voltage is not clipped. With P = C^-1 K_I and
        tau_hat = R_q^T T: q_r = K_I z, q_r' = -K_I tau_hat, z+ = z - T_s tau_hat, and the motor
        PID of :meth:`JointLoopBase.feedback` on the error P z - theta with the rate reference
        -P tau_hat (its feedforward adds alpha times that rate)."""
        base = super().feedback()
        nm, nj = len(self.params.chain.motors), len(self.params.chain.joints)
        T = self.sample_time_s
        P = self.C_inv @ np.diag(self.torque_integral_gain)
        Rq_T = self.plant.R_q.T  # tau_hat = R_q^T T (the design chain's pulleys)
        nt = Rq_T.shape[1]
        G = self.accel_to_volts()
        A = np.zeros((3 * nm + nj, 3 * nm + nj))
        A[:3 * nm, :3 * nm] = base.A
        A[:nm, 3 * nm:] = T * P  # int+ = int + T_s (P z - theta)
        A[3 * nm:, 3 * nm:] = np.eye(nj)
        B = np.zeros((3 * nm + nj, nm + nt))
        B[:3 * nm, :nm] = base.B
        B[3 * nm:, nm:] = -T * Rq_T
        ff = np.diag(self.alpha) if self.feedforward else np.zeros((nm, nm))
        C = np.hstack([base.C, G @ (self.kp * P)])
        D = np.hstack([base.D, -G @ (self.kd * np.eye(nm) + ff) @ P @ Rq_T])
        return JointFeedback(A, B, C, D, T, f"motor+tension_{'in' if self.torque_sensor == 'proximal' else 'out'}")

    def motor_reference(self, q_ref, q_rate, q_acc):
        """(theta_r, theta_r', theta_r''): C^-1 of the inner loop's last joint-angle reference
        (its rate and acceleration not kept: zeros), what the sampled loop records."""
        n = len(self.params.chain.motors)
        return self.C_inv @ self._q_ref, np.zeros(n), np.zeros(n)

    def step(self, t, q_ref, q_rate, q_acc, joint_measured, motor_measured, tension_in=None, tension_out=None):
        """The motor voltages [V] for the torque reference ``q_ref`` (N m, with its rate and
        acceleration), from the sensor's tensions (``tension_in`` at the motors, ``tension_out``
        at the joint, N per tendon) and the motor encoders."""
        if (tension_in if self.torque_sensor == "proximal" else tension_out) is None:
            raise ValueError(f"joint_torque with torque_sensor = {self.torque_sensor!r} needs the tendons' "
                             f"{'tension_in' if self.torque_sensor == 'proximal' else 'tension_out'}")
        tau_hat = self.torque_estimate(tension_in, tension_out)
        qr, qrd, qra = self.joint_reference(q_ref, q_rate, q_acc, tau_hat)
        r, rd, rdd = MotorPID.motor_reference(self, qr, qrd, qra)
        a, e = self._pid(r, rd, rdd, np.asarray(motor_measured, float))
        return self._volts(a, e)


#: the joint loops by name
JOINT_CONTROLLERS: dict[str, type[JointLoopBase]] = {
    cls.name: cls for cls in (JointEncoderPID, MotorPID, HysteresisCompensatedMotorPID)}
#: the joint torque loops by name (their reference is the joints' torques)
JOINT_TORQUE_CONTROLLERS: dict[str, type[JointLoopBase]] = {JointTorqueLoop.name: JointTorqueLoop}


def joint_controller(name, params: JointChainParams, sample_time_s: float = 1e-3, **options) -> JointLoopBase:
    """The joint loop ``name`` (:data:`JOINT_CONTROLLERS`) for ``params`` at ``sample_time_s``;
    an unknown name or option raises ``ValueError`` naming it and the known ones. A loop
    object is returned as is (without options)."""
    if isinstance(name, JointLoopBase):
        if options:
            raise ValueError(f"options are for a controller named by a string, got {sorted(options)} with "
                             f"{type(name).__name__}")
        return name
    known = {**JOINT_CONTROLLERS, **JOINT_TORQUE_CONTROLLERS}
    if name not in known:
        raise ValueError(f"joint controller must be one of {', '.join(known)}, got {name!r}")
    cls = known[name]
    check_options(name, options, cls.options)
    return cls(params, sample_time_s, **options)
