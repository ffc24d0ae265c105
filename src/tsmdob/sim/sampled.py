"""Sampled-data control: a discrete controller (:mod:`tsmdob.control.discrete`) with a
measurement path with delay, seeded Gaussian noise and ADC quantisation, voltage
saturation with anti-windup, driving the continuous plant through a zero-order hold.

:class:`SampledSettings`, :class:`DiscreteController`, :data:`METHODS` and
:func:`sampled_controller` live in :mod:`tsmdob.control.discrete` and are re-exported
here.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from ..control.amplifier import CurrentAmplifier
from ..control.contract import capabilities_of
from ..control.discrete import METHODS, DiscreteController, SampledSettings, sampled_controller
from ..control.dob import zero_controller
from ..control.registry import resolve_controller
from ..control.sensors import SpeedEstimator, encoder_resolution_rad, quantise_angle
from ..kernels.layout import DIAG, INP, INPUTS, N_DIAG
from ..params import validate as v
from .engine import (
    DEFAULT_OUTPUT_DT_S,
    DEFAULT_STEP_S,
    as_reference,
    check_status,
    prepare,
    run,
    to_result,
    warm_up,
    with_steps,
)

__all__ = ["SampledSettings", "DiscreteController", "METHODS", "sampled_controller", "simulate_sampled"]


def proximal_tension(model, state, lay) -> float:
    """T_in, N: the tendon's tension where it leaves the motor pulley (the proximal load
    cell's true value) in the engine state ``state`` of ``model`` (a single tendon)."""
    t_in = np.asarray(model.tension_in_states(state[lay.q], state[lay.i], state[lay.theta]), float)
    if t_in.ndim:
        raise ValueError(f"the proximal tension sensor reads one tendon; the {model.name!r} plant has "
                         f"{t_in.size} at the motor")
    return float(t_in)


def _divisor_at_most(n: int, m: int) -> int:
    m = max(1, min(n, m))
    while n % m:
        m -= 1
    return m


def simulate_sampled(params, controller="pi_dob", reference=None, duration_s: float = 1.0, *,
                     settings: SampledSettings | None = None, coupling: str = "stall",
                     step_s: float | None = None, output_dt_s: float | None = None, nominal=None,
                     disturbance=None):
    """Simulate the sampled-data loop: a discrete controller with the voltage held between samples.

    The controller updates every T_s from the (delayed, noisy, quantised) measurement. The
    plant is advanced by the same engine as :func:`~tsmdob.sim.simulate` (with no continuous
    controller; the held voltage enters through the engine's voltage input).

    Measurements: a controller reads what its capabilities declare
    (``Capabilities.measurements``, :data:`tsmdob.control.contract.MEASUREMENTS`). A
    force-only controller (today's) gets ``step(r, y)`` with the force as a float; any
    other gets ``y`` as an array in its declared order: that force, the motor
    pulley's angle theta_l read from the motor-shaft encoder at the sample instant
    (``settings.encoder_counts_per_rev``, floor-quantised), the speed estimated from that
    reading (:class:`tsmdob.control.sensors.SpeedEstimator`, never the simulator's speed)
    and the armature current (ideal), and the proximal load cell's T_in, the tendon's
    tension where it leaves the motor pulley (``settings.proximal_noise_std_N`` of white
    noise, its own stream of ``noise_seed``, and ``proximal_bias_N``).
    ``settings.delay_samples`` delays them all alike.

    Parameters
    ----------
    params : TSMParams
        The real plant (Tables 2-3).
    controller : str or object, default "pi_dob"
        A registered name or a controller with ``discrete_blocks`` (:class:`PI`, :class:`PIDOB`,
        or a feedforward wrapping one).
    reference : Reference, callable or float, optional
        The force reference r(t), N, as for :func:`~tsmdob.sim.simulate`.
    duration_s : float, default 1.0
        Simulated time, s; at least one sample time.
    settings : SampledSettings, optional
        Sample time T_s, discretisation method, delay, sensor noise, ADC resolution, voltage
        limit and anti-windup. Default: ``SampledSettings()`` (10 kHz, ZOH, ideal sensor).
    coupling : str, default "stall"
        The plant model's name (``tsmdob.plant.PLANT_MODELS``).
    step_s : float, optional
        The engine's step, s; it must divide T_s. Default: the engine default (1 us), or T_s if
        smaller.
    output_dt_s : float, optional
        Spacing of recorded samples, s (default 50 us).
    nominal : TSMParams, optional
        The nominal plant that named controllers are designed on (P_n of eq. (9)).
    disturbance : Disturbance, optional
        d (``input_V``) is added to the held voltage at the plant's input, v
        (``measurement_N``) to the force the sampler reads. Sensor noise belongs to
        ``settings.noise_std_N`` here.

    Returns
    -------
    SimulationResult
        The channels of :func:`~tsmdob.sim.simulate` and ``measurement`` (the controller's
        force input, held between samples, N); for a controller that reads the encoder also
        ``encoder_angle`` (rad) and ``speed_estimate`` (rad/s), held between samples; with
        ``meta["saturated_fraction"]``,
        ``meta["rms_voltage_noise_V"]`` and ``meta["rms_force_noise_N"]`` (std of the
        sample-to-sample change of u and of the true F_ext / sqrt 2: white noise in full, a
        deterministic signal by about T_s abs(d/dt); compare with a noise-free run to separate
        the two, as ``docs/make_noise_tradeoff.py`` does).

    Raises
    ------
    ValueError
        If ``step_s`` does not divide T_s, ``duration_s`` is shorter than T_s, or
        ``disturbance.noise_std_N`` is set (give it as ``settings.noise_std_N``).
    SimulationError
        If the run diverges.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> res = simulate_sampled(load_preset("lee2025-real"), "pi_dob", 5.0, 0.01,
    ...                        settings=SampledSettings(sample_time_s=1e-4),
    ...                        nominal=load_preset("lee2025-nominal"))
    >>> "measurement" in res.channels
    True
    """
    settings = settings or SampledSettings()
    Ts = settings.sample_time_s
    h = min(DEFAULT_STEP_S, Ts) if step_s is None else v.positive("step_s", step_s)
    n_chunk = int(round(Ts / h))
    if n_chunk < 1 or not math.isclose(n_chunk * h, Ts, rel_tol=1e-9):
        raise ValueError(f"step_s must divide sampling.sample_time_s ({Ts}), got {h}")
    duration_s = v.positive("duration_s", duration_s)
    n_samples = int(round(duration_s / Ts))
    if n_samples < 1:
        raise ValueError(f"duration_s must be >= sampling.sample_time_s ({Ts}), got {duration_s}")
    ref = as_reference(reference)
    if disturbance is not None and disturbance.noise_std_N > 0:
        raise ValueError("disturbance.noise_std_N is for continuous runs; with [sampling] give the sensor noise "
                         "as sampling.noise_std_N")
    ctrl_obj = resolve_controller(controller, params, nominal)
    measured = capabilities_of(ctrl_obj).measurements
    force_only = measured == ("force_N",)
    ctrl = sampled_controller(ctrl_obj, settings, params, nominal)
    # the plant over one sample, driven by its voltage input alone
    prep = prepare(params, zero_controller(), 0.0, Ts, coupling=coupling, step_s=h, output_dt_s=h, nominal=nominal)
    out_dt = DEFAULT_OUTPUT_DT_S if output_dt_s is None else v.positive("output_dt_s", output_dt_s)
    current_mode = settings.drive == "current"
    # the engine runs in pieces of n_piece steps: one sample, or one period of the amplifier
    n_sub = 1
    if current_mode:
        Ta = settings.current_loop_sample_time_s
        n_sub = int(round(Ts / Ta))
        if n_sub < 1 or not math.isclose(n_sub * Ta, Ts, rel_tol=1e-9):
            raise ValueError(f"sampling.current_loop_sample_time_s must divide sampling.sample_time_s ({Ts}), "
                             f"got {Ta}")
        if n_chunk % n_sub:
            raise ValueError(f"step_s must divide sampling.current_loop_sample_time_s ({Ta}), got {h}")
        tuned = nominal or params
        amp = CurrentAmplifier(tuned.motor.inductance_H, tuned.motor.resistance_ohm,
                               settings.current_loop_bandwidth_Hz, Ta, settings.v_max_V)
    n_piece = n_chunk // n_sub
    every = _divisor_at_most(n_piece, int(round(out_dt / h)))
    prep = with_steps(prep, n_piece, every)
    motor = [m for m in measured if m != "force_N"]
    proximal = "proximal_tension_N" in measured
    shaft = [m for m in motor if m not in ("current_A", "proximal_tension_N")]
    if shaft and "theta" not in prep.model.channels:
        raise ValueError(f"controller {ctrl.kind!r} reads {', '.join(shaft)}, which the {coupling!r} coupling does "
                         f"not have (its motor shaft does not move); use coupling='dynamic'")
    lay = prep.model.layout(prep.nc)
    encoder_step = encoder_resolution_rad(settings.encoder_counts_per_rev, params.motor.gear_ratio)
    speed = SpeedEstimator(Ts, settings.speed_filter_time_constant_s)
    rows_per_piece = n_piece // every
    rows_per_chunk = n_sub * rows_per_piece
    level = 1
    rec = prep.record_buffer(level, n_samples * rows_per_chunk + 2)
    state = prep.initial_state()
    diag_all = prep.diag_buffer()
    diag_all[:N_DIAG] = (-1.0, np.inf, 0.0, 0.0, -1.0, 0.0, 0.0)
    rng = np.random.default_rng(settings.noise_seed)
    noise = rng.normal(0.0, settings.noise_std_N, n_samples) if settings.noise_std_N > 0 else np.zeros(n_samples)
    # the proximal cell's noise: a stream of its own, so the force noise is the same with or without it
    p_noise = (np.random.default_rng([settings.noise_seed, 1]).normal(0.0, settings.proximal_noise_std_N, n_samples)
               if proximal and settings.proximal_noise_std_N > 0 else np.zeros(n_samples))
    u_hold = prep.model.holding_voltage()
    def sensed(y_now, st):
        """What the sensors see in the state ``st``: (F_ext, theta_l, i_a, T_in)."""
        if not motor:
            return (y_now,)
        t_in = proximal_tension(prep.model, st, lay) if proximal else 0.0
        return (y_now, float(st[lay.theta]), float(st[lay.i]), t_in)

    # F_ext reads 0 before the first sample, the shaft and the proximal cell their rest values
    history = [sensed(0.0, state)] * settings.delay_samples
    ang_log = np.empty(n_samples) if motor else None
    spd_log = np.empty(n_samples) if motor else None
    prox_log = np.empty(n_samples) if proximal else None
    meas = np.empty(n_samples)
    u_log = np.empty(n_samples)
    f_log = np.empty(n_samples)
    d_log = np.empty(n_samples)
    r_samples = np.asarray(ref(np.arange(n_samples) * Ts), float)
    held = np.zeros((n_piece + 1, len(INPUTS)))
    t_piece = np.arange(n_piece + 1) * h
    v_log = np.empty(n_samples)  # the voltage applied over the sample's last piece
    i_limit = settings.current_limit_A
    v_samples = (np.zeros(n_samples) if disturbance is None
                 else disturbance.measurement(np.arange(n_samples) * Ts))
    ptr = 0
    saturated = 0
    warm_up(prep)
    t0 = _time.perf_counter()
    for kk in range(n_samples):
        y_now = prep.model.force_from_state(state, prep.nc)
        f_log[kk] = y_now
        history.append(sensed(y_now, state))
        seen = history.pop(0)
        y = seen[0] + noise[kk] + v_samples[kk]
        if settings.adc_resolution_N > 0:
            y = settings.adc_resolution_N * round(y / settings.adc_resolution_N)
        if force_only:
            u, d_hat = ctrl.step(float(r_samples[kk]), y)
        else:
            theta_m = quantise_angle(seen[1], encoder_step) if motor else 0.0
            w_hat = speed.update(theta_m) if motor else 0.0
            ang_log[kk], spd_log[kk] = theta_m, w_hat
            values = {"force_N": y, "motor_angle_rad": theta_m, "motor_speed_rad_per_s": w_hat,
                      "current_A": seen[2] if motor else 0.0,
                      "proximal_tension_N": seen[3] + p_noise[kk] + settings.proximal_bias_N if motor else 0.0}
            if proximal:
                prox_log[kk] = values["proximal_tension_N"]
            u, d_hat = ctrl.step(float(r_samples[kk]), np.array([values[m] for m in measured]))
        if current_mode:  # u is the current command; the amplifier makes the voltage
            u = min(max(u, -i_limit), i_limit)
            saturated += abs(u) >= i_limit
        else:
            saturated += abs(u) >= settings.v_max_V
        meas[kk], u_log[kk], d_log[kk] = y, u, d_hat
        for j in range(n_sub):
            t_k = kk * Ts + j * n_piece * h
            volts = amp.step(u + prep.model.holding_current(), float(state[lay.i])) if current_mode else u + u_hold
            v_log[kk] = volts
            held[:, INP.voltage] = volts if disturbance is None else volts + disturbance.input_voltage(t_k + t_piece)
            rows = rec[ptr:ptr + rows_per_piece + 1]
            raw = run(prep, level, state=state, inputs=held, rec=rows)
            state = raw.state
            rows[:, 0] += t_k
            diag = raw.diag
            if diag[DIAG.first_negative_tension_s] >= 0 and diag_all[DIAG.first_negative_tension_s] < 0:
                diag_all[DIAG.first_negative_tension_s] = diag[DIAG.first_negative_tension_s] + t_k
            diag_all[DIAG.min_tension_N] = min(diag_all[DIAG.min_tension_N], diag[DIAG.min_tension_N])
            diag_all[DIAG.newton_max] = max(diag_all[DIAG.newton_max], diag[DIAG.newton_max])
            diag_all[DIAG.newton_total] += diag[DIAG.newton_total]
            diag_all[N_DIAG:] += diag[N_DIAG:]
            if raw.status != 0:
                diag_all[DIAG.failure_time_s] = diag[DIAG.failure_time_s] + t_k
                check_status(prep, raw.status, rec[:ptr + rows_per_piece + 1], diag_all, state)
            ptr += rows_per_piece
    wall = _time.perf_counter() - t0
    rec = rec[:ptr + 1]
    # the same plant over the whole run, for the result's metadata
    whole = with_steps(prep, n_samples * n_chunk, every)
    u_v = v_log if current_mode else u_log
    time = rec[:, 0]
    k_idx = np.minimum((time / Ts + 1e-9).astype(int), n_samples - 1)
    meta = {"controller": ctrl.kind, "sample_time_s": Ts, "method": settings.method,
            "delay_samples": settings.delay_samples, "noise_std_N": settings.noise_std_N,
            "adc_resolution_N": settings.adc_resolution_N, "v_max_V": settings.v_max_V,
            "anti_windup": settings.anti_windup, "saturated_fraction": saturated / n_samples,
            # sample-to-sample voltage changes / sqrt(2): the white-noise part of u (a
            # deterministic u contributes about T_s |du/dt|)
            "rms_voltage_noise_V": float(np.std(np.diff(u_v)) / math.sqrt(2.0)) if n_samples > 1 else 0.0,
            "rms_force_noise_N": float(np.std(np.diff(f_log)) / math.sqrt(2.0)) if n_samples > 1 else 0.0,
            "newton_iterations_mean": float(diag_all[DIAG.newton_total] / max(n_samples * n_chunk, 1))}
    channels = {"reference": np.asarray(ref(time), float), "d_hat": d_log[k_idx], "measurement": meas[k_idx]}
    units = {"measurement": "N"}
    if current_mode:
        channels["current_command"] = u_log[k_idx]
        units["current_command"] = "A"
        meta.update(drive="current", current_loop_bandwidth_Hz=settings.current_loop_bandwidth_Hz,
                    current_loop_sample_time_s=settings.current_loop_sample_time_s,
                    current_limit_A=settings.current_limit_A,
                    rms_current_command_noise_A=float(np.std(np.diff(u_log)) / math.sqrt(2.0)) if n_samples > 1
                    else 0.0)
    if proximal:
        channels["proximal_measurement"] = prox_log[k_idx]
        units["proximal_measurement"] = "N"
        meta.update(proximal_noise_std_N=settings.proximal_noise_std_N, proximal_bias_N=settings.proximal_bias_N)
    if motor:
        channels.update(encoder_angle=ang_log[k_idx], speed_estimate=spd_log[k_idx])
        units.update(encoder_angle="rad", speed_estimate="rad/s")
        meta.update(measurements=list(measured), encoder_counts_per_rev=settings.encoder_counts_per_rev,
                    speed_filter_time_constant_s=settings.speed_filter_time_constant_s)
    if disturbance is not None:
        channels["input_disturbance"] = disturbance.input_voltage(time)
        meta["disturbance"] = disturbance.to_dict()
    return to_result(whole, rec, diag_all, wall, level, channels=channels, units=units, meta=meta,
                     final_state=state)
