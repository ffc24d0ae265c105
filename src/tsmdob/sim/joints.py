"""Joint chains in time (issue 27): the motor inputs and ``simulate_joint_chain``, the
numpy reference of :mod:`tsmdob.plant.joints` under ``scipy.integrate.solve_ivp``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..params import validate as v
from ..params.joints import JointChainParams
from ..plant.joints import JointChainModel, joint_model
from .result import SimulationError, SimulationResult

__all__ = ["MotorSines", "MotorInput", "motor_input", "simulate_joint_chain"]


@dataclass(frozen=True)
class MotorSines:
    """One sine per motor, a_m sin(2 pi f_m t + p_m) + o_m (rad or V, by the model's input)."""

    amplitude: tuple
    frequency_Hz: tuple
    phase_rad: tuple = ()
    offset: tuple = ()

    def __post_init__(self):
        n = len(self.amplitude)
        for name in ("amplitude", "frequency_Hz", "phase_rad", "offset"):
            vals = tuple(getattr(self, name)) or (0.0,) * n
            if len(vals) != n:
                raise ValueError(f"MotorSines.{name} must have one value per motor ({n}), got {len(vals)}")
            object.__setattr__(self, name, tuple(v.real(f"MotorSines.{name}[{i}]", x) for i, x in enumerate(vals)))

    def value(self, t):
        """The motor angles at time(s) ``t``, rad: a sin(2 pi f t + phi) + offset per motor."""
        a, f, p, o = (np.asarray(getattr(self, k)) for k in ("amplitude", "frequency_Hz", "phase_rad", "offset"))
        return a * np.sin(2 * np.pi * f * t + p) + o

    def rate(self, t):
        """Their rates at ``t``, rad/s."""
        a, f, p = (np.asarray(getattr(self, k)) for k in ("amplitude", "frequency_Hz", "phase_rad"))
        return 2 * np.pi * f * a * np.cos(2 * np.pi * f * t + p)


@dataclass(frozen=True)
class MotorInput:
    """Any motor signal: ``value(t)`` (an array over the motors) and its ``rate(t)``
    (a central difference of ``value`` when not given)."""

    value_fn: object
    rate_fn: object = None
    rate_step_s: float = 1e-7

    def value(self, t):
        """The motor signal at time(s) ``t`` (one value per motor)."""
        return np.asarray(self.value_fn(t), float)

    def rate(self, t):
        """Its rate at ``t``: ``rate_fn``, or a central difference of ``value`` over ``rate_step_s``."""
        if self.rate_fn is not None:
            return np.asarray(self.rate_fn(t), float)
        h = self.rate_step_s
        return (self.value(t + h) - self.value(t - h)) / (2 * h)


def motor_input(signal, n_motors: int):
    """``signal`` as an object with ``value(t)`` and ``rate(t)``: a MotorSines or MotorInput as
    is, a callable t -> array, or constant values (one per motor)."""
    if isinstance(signal, MotorSines | MotorInput):
        out = signal
    elif callable(signal):
        out = MotorInput(signal)
    else:
        const = np.asarray(signal, float).reshape(-1)
        if const.size != n_motors:
            raise ValueError(f"a constant motor input needs one value per motor ({n_motors}), got {const.size}")
        out = MotorInput(lambda t: const, lambda t: np.zeros_like(const))
    got = np.asarray(out.value(0.0)).shape
    if got != (n_motors,):
        raise ValueError(f"the motor input must give one value per motor ({n_motors}), got shape {got}")
    return out


def simulate_joint_chain(params: JointChainParams, signal, duration_s: float, *, coupling="joint_angle",
                         output_dt_s: float = 1e-4, rtol: float = 1e-8, atol: float = 1e-12,
                         method: str = "LSODA", max_step_s: float | None = None,
                         initial_state=None) -> SimulationResult:
    """Simulate a joint chain under motor angles (``coupling = "joint_angle"``) or motor
    voltages (``"joint_dynamic"``) with ``solve_ivp``.

    Parameters
    ----------
    params : JointChainParams
        The chain (``[joints]``) with its motor, tendon, route and friction groups.
    signal : MotorSines, MotorInput, callable or array
        The motors' input over time: angles in rad (with their rates) or voltages in V.
    duration_s : float
        Simulated time, s.
    coupling : str
        ``"joint_angle"`` or ``"joint_dynamic"`` (:data:`tsmdob.plant.joints.JOINT_MODELS`).
    output_dt_s : float
        Spacing of the recorded samples, s.
    rtol, atol, method, max_step_s
        ``solve_ivp``'s (atol on every state: rad, rad/s, the friction states, A).

    Returns
    -------
    SimulationResult
        ``joint_angle``, ``joint_rate`` (time x joints), ``motor_angle``, ``motor_rate``
        (time x motors), ``tension_in`` (T_p at the motor), ``tension_out`` (T_d at the
        joints), ``elongation`` and ``friction_state`` (time x tendons), ``joint_encoder``
        (the encoder's quantised angle, NaN for a joint without one) and, with motor
        dynamics, ``current`` and ``voltage``; ``meta`` names the joints, motors and tendons.
    """
    model = joint_model(params, coupling) if not isinstance(params, JointChainModel) else params
    params = model.params
    duration_s = v.positive("duration_s", duration_s)
    output_dt_s = v.positive("output_dt_s", output_dt_s)
    lay = model.layout()
    sig = motor_input(signal, lay.n_motors)
    y0 = model.rest_state() if initial_state is None else np.asarray(initial_state, float).copy()
    if y0.shape != (lay.size,):
        raise ValueError(f"initial_state must have {lay.size} entries, got shape {y0.shape}")
    n_out = int(round(duration_s / output_dt_s)) + 1
    t_eval = np.minimum(np.arange(n_out) * output_dt_s, duration_s)
    kw = {} if max_step_s is None else {"max_step": max_step_s}
    sol = solve_ivp(model.rhs_factory(sig), (0.0, duration_s), y0, method=method, t_eval=t_eval, rtol=rtol,
                    atol=atol, **kw)
    if not sol.success:
        raise SimulationError(f"solve_ivp failed: {sol.message}", float(sol.t[-1]) if sol.t.size else 0.0, {})
    Y = sol.y.T
    q, qd, z = Y[:, lay.q], Y[:, lay.qd], Y[:, lay.z]
    if model.motor_states:
        th, om = Y[:, lay.theta], Y[:, lay.omega]
    else:
        th = np.array([sig.value(t) for t in sol.t])
        om = np.array([sig.rate(t) for t in sol.t])
    Tp, Td, _, delta = model.tendon_forces(q, qd, z, th, om)
    counts = np.array([np.nan if j.encoder_counts is None else j.encoder_counts for j in params.chain.joints])
    step = 2 * np.pi / counts
    channels = {"time": sol.t, "joint_angle": q, "joint_rate": qd, "motor_angle": th, "motor_rate": om,
                "tension_in": Tp, "tension_out": Td, "elongation": delta, "friction_state": z,
                "joint_encoder": np.floor(q / step + 0.5) * step}
    if model.motor_states:
        channels["current"] = Y[:, lay.i]
        channels["voltage"] = np.array([sig.value(t) for t in sol.t])
    units = {k: model.channels[k] for k in channels}
    meta = {"coupling": model.name, "joints": list(params.chain.joint_names),
            "motors": list(params.chain.motor_names), "tendons": list(params.chain.tendon_names),
            "solver": method, "rtol": rtol, "nfev": int(sol.nfev), "min_tension_N": float(np.min(Tp)) if Tp.size
            else 0.0, "tendon_model": "lumped: one Dahl friction node per tendon (tsmdob.plant.joints)"}
    return SimulationResult(channels, units, meta, final_state=Y[-1])
