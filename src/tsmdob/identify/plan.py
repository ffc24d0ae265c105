"""Experiment design: voltage excitations to run on the rig, as logs a DAQ can replay.

Every plan is a voltage between 0 and a peak V_pk = min(voltage limit, R_a x current
limit), so both abs(v) <= the voltage limit and the steady current abs(v) / R_a <= the current
limit hold (the default current limit is the motor's continuous current,
``motor.continuous_torque_Nm / motor.torque_constant_Nm_per_A``, Section 2.1). The voltage
never goes negative: a tendon only pulls.

* ``chirp``: V_pk (1 - cos(phase))/2 with a linear sweep f0 -> f1 (the first-order model);
* ``prbs``: a seeded random binary sequence between 0 and V_pk, one bit per ``bit_s``;
* ``staircase``: rising steps of seeded random heights and lengths, 0 -> V_pk, so the
  tendon slides in the pulling direction only (the first-order model of the pulling
  branch, (17), without hysteresis);
* ``pull_release``: slow triangles 0 -> V_pk -> 0 (the capstan parameters of Appendix A;
  log T_in, T_out or F_ext and the displacement).

On a plant with capstan friction, ``chirp`` and ``prbs`` reverse the tendon, and a
first-order fit to them averages the pulling and loosening gains; ``staircase`` gives the
pulling branch's P(s).
"""

from __future__ import annotations

import math

import numpy as np

from ..params import validate as v
from ..params.groups import TSMParams
from .log import RigLog

__all__ = ["PLAN_KINDS", "plan_excitation", "peak_voltage"]

#: The plan kinds and their default durations, s.
PLAN_KINDS = {"chirp": 1.0, "prbs": 1.0, "staircase": 0.5, "pull_release": 2.0}


def peak_voltage(params: TSMParams, voltage_limit_V: float, current_limit_A: float | None = None) -> float:
    """The largest voltage a plan may use: min(voltage limit, R_a x current limit).

    Parameters
    ----------
    params : the rig's parameters (R_a, and the continuous current for the default limit).
    voltage_limit_V : the amplifier's limit, V.
    current_limit_A : the current limit, A; None: the motor's continuous current
        tau_cont / K_t.

    Returns
    -------
    float
        V_pk, V.

    Raises
    ------
    ValueError
        If a limit is not > 0.
    """
    vlim = v.positive("voltage_limit_V", voltage_limit_V)
    m = params.motor
    ilim = m.continuous_torque_Nm / m.torque_constant_Nm_per_A if current_limit_A is None else v.positive(
        "current_limit_A", current_limit_A)
    return min(vlim, ilim * m.resistance_ohm)


def plan_excitation(kind: str, params: TSMParams, *, voltage_limit_V: float = 12.0,
                    current_limit_A: float | None = None, duration_s: float | None = None,
                    sample_time_s: float = 5e-5, f0_Hz: float = 5.0, f1_Hz: float = 1000.0, bit_s: float = 2e-3,
                    steps: int = 8, cycles: int = 2, seed: int = 0) -> RigLog:
    """A voltage excitation for the rig.

    Parameters
    ----------
    kind : one of :data:`PLAN_KINDS`.
    params : the rig's parameters (R_a and the motor's ratings).
    voltage_limit_V : the amplifier's limit, V.
    current_limit_A : the current limit, A (None: the motor's continuous current).
    duration_s : length of the plan, s (None: the kind's default in :data:`PLAN_KINDS`).
    sample_time_s : the DAQ's sample time, s.
    f0_Hz, f1_Hz : the chirp's start and end frequencies, Hz.
    bit_s : the PRBS bit length, s.
    steps : the staircase's number of steps.
    cycles : the pull-release cycles.
    seed : seed of the PRBS and the staircase.

    Returns
    -------
    RigLog
        Columns ``time_s`` and ``voltage_V``, starting and ending at 0 V.

    Raises
    ------
    ValueError
        If ``kind`` is unknown or an option is out of range (e.g. f1 above the Nyquist
        frequency).
    """
    v.choice("plan", kind, tuple(PLAN_KINDS))
    T = PLAN_KINDS[kind] if duration_s is None else v.positive("duration_s", duration_s)
    dt = v.positive("sample_time_s", sample_time_s)
    n = int(round(T / dt)) + 1
    if n < 20:
        raise ValueError(f"duration_s / sample_time_s must give at least 20 samples, got {n}")
    t = np.arange(n) * dt
    vpk = peak_voltage(params, voltage_limit_V, current_limit_A)
    rng = np.random.default_rng(v.whole("seed", seed, 0))
    if kind == "chirp":
        f0, f1 = v.positive("f0_Hz", f0_Hz), v.positive("f1_Hz", f1_Hz)
        if f1 >= 0.5 / dt:
            raise ValueError(f"f1_Hz must be below the Nyquist frequency 1/(2 sample_time_s) = {0.5 / dt:g}, got {f1}")
        phase = 2 * math.pi * (f0 * t + 0.5 * (f1 - f0) / T * t * t)
        u = 0.5 * vpk * (1.0 - np.cos(phase))
    elif kind == "prbs":
        nbit = max(2, int(math.ceil(T / v.positive("bit_s", bit_s))))
        bits = rng.integers(0, 2, nbit)
        bits[0], bits[1] = 0, 1  # start at rest, then move
        u = vpk * bits[np.minimum((t / bit_s).astype(int), nbit - 1)].astype(float)
    elif kind == "staircase":
        k = v.whole("steps", steps, 1)
        heights = np.cumsum(rng.uniform(0.5, 1.5, k))
        heights *= vpk / heights[-1]
        edges = np.cumsum(rng.uniform(0.5, 1.5, k + 1))
        edges *= T / edges[-1]  # the first edge: a rest at 0 V
        u = np.concatenate([[0.0], heights])[np.searchsorted(edges, t, side="right").clip(0, k)]
    else:  # pull_release: triangles, each 0 -> V_pk -> 0
        c = v.whole("cycles", cycles, 1)
        u = vpk * (1.0 - np.abs(((t / T * c) % 1.0) * 2.0 - 1.0))
    u[0] = u[-1] = 0.0
    return RigLog({"time_s": t, "voltage_V": np.clip(u, 0.0, vpk)}, source=f"plan {kind}")
