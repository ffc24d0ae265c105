"""The sampled-data joint loop (issue 27, second part): a joint controller of
:mod:`tsmdob.control.joint_control` against the ``joint_dynamic`` plant.

Every ``sample_time_s`` the loop reads the joint encoders (each joint's
``encoder_counts`` per revolution, rounded to the nearest count; an ideal sensor for a
joint without one) and the motor encoders (``motor_encoder_counts`` per revolution of the
motor shaft before the gearbox, the count floor(theta / step) of
:func:`tsmdob.control.sensors.quantise_angle`; 0: ideal), asks the controller for the motor
voltages and holds them (zero-order hold) while ``solve_ivp`` integrates the plant's numpy
right-hand side to the next sample (LSODA, ``rtol`` / ``atol`` on every state; the
integrator restarts at each sample, where the input jumps). A run whose state stops being
finite, whose joint leaves +/- ``max_joint_angle_rad`` or whose integrator fails raises
:class:`~tsmdob.sim.result.SimulationError` with the time and the state; it never returns NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..control.joint_control import JointLoopBase, joint_controller
from ..control.sensors import quantise_angle
from ..params import validate as v
from ..params.joints import JointChainParams
from ..plant.joints import JointDynamicPlant
from .result import SimulationError, SimulationResult

__all__ = ["JointSines", "JointHold", "joint_reference", "simulate_joint_control", "joint_tracking_metrics"]


@dataclass(frozen=True)
class JointSines:
    """One sine per joint, a_k sin(2 pi f_k t + p_k) + o_k, rad; ``value``, ``rate`` and
    ``acceleration`` at time t (arrays over the joints)."""

    amplitude_rad: tuple
    frequency_Hz: tuple
    phase_rad: tuple = ()
    offset_rad: tuple = ()

    def __post_init__(self):
        n = len(self.amplitude_rad)
        for name in ("amplitude_rad", "frequency_Hz", "phase_rad", "offset_rad"):
            vals = tuple(getattr(self, name)) or (0.0,) * n
            if len(vals) != n:
                raise ValueError(f"JointSines.{name} must have one value per joint ({n}), got {len(vals)}")
            object.__setattr__(self, name, tuple(v.real(f"JointSines.{name}[{i}]", x) for i, x in enumerate(vals)))

    def _arrays(self):
        return (np.asarray(self.amplitude_rad), 2 * np.pi * np.asarray(self.frequency_Hz),
                np.asarray(self.phase_rad))

    def value(self, t):
        """The joint reference at time ``t``, rad."""
        a, w, p = self._arrays()
        return a * np.sin(w * t + p) + np.asarray(self.offset_rad)

    def rate(self, t):
        """Its rate, rad/s."""
        a, w, p = self._arrays()
        return a * w * np.cos(w * t + p)

    def acceleration(self, t):
        """Its acceleration, rad/s^2."""
        a, w, p = self._arrays()
        return -a * w * w * np.sin(w * t + p)


@dataclass(frozen=True)
class JointHold:
    """A move from 0 to ``angle_rad`` (one per joint) along a smoothstep of ``ramp_s``
    (5th-order: zero rate and acceleration at both ends), then a hold."""

    angle_rad: tuple
    ramp_s: float = 0.2

    def __post_init__(self):
        object.__setattr__(self, "angle_rad", tuple(v.real(f"JointHold.angle_rad[{i}]", x)
                                                    for i, x in enumerate(self.angle_rad)))
        object.__setattr__(self, "ramp_s", v.positive("JointHold.ramp_s", self.ramp_s))

    def _s(self, t):
        x = min(max(t / self.ramp_s, 0.0), 1.0)
        inside = 0.0 < t < self.ramp_s
        s = x ** 3 * (10 - 15 * x + 6 * x * x)
        ds = 30 * x * x * (1 - x) ** 2 / self.ramp_s if inside else 0.0
        dds = 60 * x * (1 - x) * (1 - 2 * x) / self.ramp_s ** 2 if inside else 0.0
        return s, ds, dds

    def value(self, t):
        """The joint reference at time ``t``, rad."""
        return np.asarray(self.angle_rad) * self._s(t)[0]

    def rate(self, t):
        """Its rate, rad/s."""
        return np.asarray(self.angle_rad) * self._s(t)[1]

    def acceleration(self, t):
        """Its acceleration, rad/s^2."""
        return np.asarray(self.angle_rad) * self._s(t)[2]


def joint_reference(ref, n_joints: int):
    """``ref`` as an object with ``value``, ``rate`` and ``acceleration``: a JointSines or
    JointHold as is, or constant angles (one per joint; a step at t = 0)."""
    if not hasattr(ref, "value") or not hasattr(ref, "rate") or not hasattr(ref, "acceleration"):
        const = np.asarray(ref, float).reshape(-1)
        ref = JointSines((0.0,) * const.size, (0.0,) * const.size, offset_rad=tuple(const))
    got = np.asarray(ref.value(0.0)).shape
    if got != (n_joints,):
        raise ValueError(f"the joint reference must give one value per joint ({n_joints}), got shape {got}")
    return ref


class _Hold:
    def __init__(self, u):
        self.u = u

    def value(self, t):
        return self.u


def simulate_joint_control(params: JointChainParams, controller="motor_pid", reference=None,
                           duration_s: float = 2.0, *, sample_time_s: float = 1e-3, controller_options=None,
                           motor_encoder_counts: int = 4096, rtol: float = 1e-7, atol: float = 1e-10,
                           method: str = "LSODA", max_joint_angle_rad: float = 2 * math.pi,
                           rhs: str = "compiled") -> SimulationResult:
    """Run a joint loop on the ``joint_dynamic`` plant (module docstring).

    Parameters
    ----------
    params : JointChainParams
        The chain (``[joints]``); the plant and, unless ``controller`` is an object, the design.
    controller : str or JointLoopBase
        A name of :data:`tsmdob.control.joint_control.JOINT_CONTROLLERS` or of
        :data:`~tsmdob.control.joint_control.JOINT_TORQUE_CONTROLLERS` (with
        ``controller_options``) or a loop object (designed on any parameters: a nominal plant).
    reference : JointSines, JointHold or array
        The joint reference, rad (default: a hold at 0).
    duration_s, sample_time_s : float
        Simulated time and the controller's sample time T_s, s.
    motor_encoder_counts : int
        Counts per motor-shaft revolution (before the gearbox); 0: an ideal angle.
    rtol, atol, method
        ``solve_ivp``'s, per sample interval.
    rhs : str
        ``"compiled"`` (:meth:`~tsmdob.plant.joints.JointDynamicPlant.compiled_rhs_factory`,
        the default) or ``"numpy"`` (the reference :meth:`rhs_factory`): the same equations.
    max_joint_angle_rad : float
        A joint beyond this is a diverged run.

    Returns
    -------
    SimulationResult
        At the sample instants: ``joint_angle``, ``joint_reference``, ``joint_encoder``
        (time x joints), ``motor_angle``, ``motor_reference`` (the controller's theta_r),
        ``motor_encoder``, ``voltage``, ``current`` (time x motors), ``tension_in``,
        ``tension_out`` (time x tendons), ``joint_torque`` (R_q^T T_out, the torque the tendons
        put on each joint) and ``joint_torque_proximal`` (R_q^T T_in, what load cells at the
        motors read; time x joints); ``meta`` names the joints, motors, tendons and the
        controller. For a torque loop (``measures == "tension"``, which the loop passes the
        tensions) the reference is the joints' torques, N m.
    """
    if not isinstance(params, JointChainParams):
        raise ValueError(f"params must be a JointChainParams, got {type(params).__name__}")
    duration_s = v.positive("duration_s", duration_s)
    T = v.positive("sample_time_s", sample_time_s)
    counts = v.whole("motor_encoder_counts", motor_encoder_counts, 0)
    ctrl = joint_controller(controller, params, T, **(controller_options or {}))
    if isinstance(controller, JointLoopBase) and not math.isclose(ctrl.sample_time_s, T, rel_tol=1e-12):
        raise ValueError(f"the controller was designed for sample_time_s = {ctrl.sample_time_s!r}, the run has {T!r}")
    ctrl.reset()
    model = JointDynamicPlant(params)
    lay = model.layout()
    ch = params.chain
    ref = joint_reference(np.zeros(lay.n_joints) if reference is None else reference, lay.n_joints)
    joint_step = np.array([0.0 if j.encoder_counts is None else 2 * np.pi / j.encoder_counts for j in ch.joints])
    motor_step = np.array([0.0 if counts == 0 else 2 * np.pi / (counts * params.motor_group(m).gear_ratio)
                           for m in range(lay.n_motors)])
    n = int(round(duration_s / T))
    y = model.rest_state()
    hold = _Hold(np.zeros(lay.n_motors))
    v.choice("rhs", rhs, ("compiled", "numpy"))
    f = model.compiled_rhs_factory(hold) if rhs == "compiled" else model.rhs_factory(hold)
    rec = {k: [] for k in ("time", "joint_angle", "joint_reference", "joint_encoder", "motor_angle",
                           "motor_reference", "motor_encoder", "voltage", "current", "tension_in", "tension_out",
                           "joint_torque", "joint_torque_proximal")}
    nfev = 0
    for k in range(n + 1):
        t = k * T
        q, th = y[lay.q], y[lay.theta]
        q_enc = np.array([q[i] if s == 0 else s * math.floor(q[i] / s + 0.5) for i, s in enumerate(joint_step)])
        th_enc = np.array([quantise_angle(th[i], s) for i, s in enumerate(motor_step)])
        r, rd, rdd = ref.value(t), ref.rate(t), ref.acceleration(t)
        Tp, Td, _, _ = model.tendon_forces(q, y[lay.qd], y[lay.z], th, y[lay.omega])
        tensions = {"tension_in": Tp, "tension_out": Td} if ctrl.measures == "tension" else {}
        u = np.asarray(ctrl.step(t, r, rd, rdd, q_enc, th_enc, **tensions), float)
        if u.shape != (lay.n_motors,) or not np.all(np.isfinite(u)):
            raise SimulationError(f"the controller gave voltages {u!r}, not {lay.n_motors} finite values", t,
                                  _state(model, y))
        for key, val in (("time", t), ("joint_angle", q), ("joint_reference", r), ("joint_encoder", q_enc),
                         ("motor_angle", th), ("motor_reference", ctrl.motor_reference(r, rd, rdd)[0]),
                         ("motor_encoder", th_enc), ("voltage", u), ("current", y[lay.i]), ("tension_in", Tp),
                         ("tension_out", Td), ("joint_torque", Td @ model.R_q),
                         ("joint_torque_proximal", Tp @ model.R_q)):
            rec[key].append(np.copy(val))
        if k == n:
            break
        hold.u = u
        sol = solve_ivp(f, (t, t + T), y, method=method, rtol=rtol, atol=atol)
        nfev += int(sol.nfev)
        if not sol.success:
            raise SimulationError(f"solve_ivp failed: {sol.message}", float(sol.t[-1]), _state(model, y))
        y = sol.y[:, -1]
        if not np.all(np.isfinite(y)) or np.any(np.abs(y[lay.q]) > max_joint_angle_rad):
            raise SimulationError(f"the joint loop diverged (state not finite or a joint beyond "
                                  f"+/-{max_joint_angle_rad:g} rad)", t + T, _state(model, y))
    channels = {k: np.asarray(val) for k, val in rec.items()}
    units = {"time": "s", "joint_angle": "rad", "joint_reference": "N m" if ctrl.measures == "tension" else "rad",
             "joint_encoder": "rad", "motor_angle": "rad", "motor_reference": "rad", "motor_encoder": "rad",
             "voltage": "V", "current": "A", "tension_in": "N", "tension_out": "N", "joint_torque": "N m",
             "joint_torque_proximal": "N m"}
    meta = {"coupling": model.name, "controller": ctrl.name, "joints": list(ch.joint_names),
            "motors": list(ch.motor_names), "tendons": list(ch.tendon_names), "sample_time_s": T,
            "solver": method, "rhs": rhs, "rtol": rtol, "atol": atol, "nfev": nfev, "motor_encoder_counts": counts}
    return SimulationResult(channels, units, meta, final_state=y)


def _state(model, y) -> dict:
    lay = model.layout()
    return {"joint_angle": y[lay.q], "joint_rate": y[lay.qd], "motor_angle": y[lay.theta],
            "current": y[lay.i]}


def joint_tracking_metrics(result: SimulationResult, *, settle_s: float = 1.0) -> dict:
    """Per joint, over t >= ``settle_s``: ``rms_error_rad``, ``max_error_rad`` of joint angle
    minus reference, and ``limit_cycle_rad`` (:func:`tsmdob.sim.metrics.limit_cycle`'s
    amplitude, half the peak-to-peak of the error after its mean, over that window). For a
    torque loop's run (its reference in N m) the same of the torque the tendons put on the
    joint (``joint_torque``, R_q^T T_out) minus the reference: ``rms_error_Nm``,
    ``max_error_Nm``, ``limit_cycle_Nm``."""
    from .metrics import limit_cycle

    t = result.channels["time"]
    torque = result.units.get("joint_reference") == "N m"
    e = result.channels["joint_torque" if torque else "joint_angle"] - result.channels["joint_reference"]
    unit = "Nm" if torque else "rad"
    w = t >= settle_s - 1e-12
    if w.sum() < 2:
        raise ValueError(f"settle_s = {settle_s!r} leaves fewer than 2 samples of a {t[-1]:g} s run")
    tail = e[w]
    amp, _ = limit_cycle(t[w], tail.T, tail_fraction=1.0)
    return {f"rms_error_{unit}": np.sqrt(np.mean(tail ** 2, axis=0)), f"max_error_{unit}": np.max(np.abs(tail), axis=0),
            f"limit_cycle_{unit}": np.asarray(amp)}
