"""``simulate_batch``: many plants in parallel across cores (numba ``prange``)."""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from ..kernels.batch import batch_prototype, plant_vector
from .engine import DEFAULT_ERROR_TOL_N, DEFAULT_STEP_S, check_status, prepare, run, to_result
from .metrics import DEFAULT_TAIL_FRACTION, limit_cycle
from .options import engine_keywords
from .result import SimulationError

__all__ = ["simulate_batch", "BatchResult", "force_metrics"]


def force_metrics(time, reference, force, voltage, current, y_nominal=None, tail_fraction=DEFAULT_TAIL_FRACTION):
    """Per-run metrics from the fixed channels (arrays may be 2-D: runs x time), the
    limit cycle of F_ext - r included (:func:`~tsmdob.sim.metrics.limit_cycle`)."""
    e = reference - force
    out = {
        "rms_error_N": np.sqrt(np.mean(e**2, axis=-1)),
        "max_error_N": np.max(np.abs(e), axis=-1),
        "rms_voltage_V": np.sqrt(np.mean(voltage**2, axis=-1)),
        "peak_current_A": np.max(np.abs(current), axis=-1),
    }
    if y_nominal is not None:
        out["rms_deviation_from_nominal_N"] = np.sqrt(np.mean((force - y_nominal) ** 2, axis=-1))
    amp, freq = limit_cycle(time[0] if np.ndim(time) > 1 else time, force - reference, tail_fraction)
    out["limit_cycle_amplitude_N"] = amp
    out["limit_cycle_frequency_Hz"] = freq
    return out


@dataclass
class BatchResult:
    """``status[b]`` (0 ok; see kernels.STATUS_MESSAGES), messages, ``metrics[name][b]``,
    ``channels`` (time, reference, force, voltage, current as runs x recorded samples; NaN
    rows for runs that diverged) and ``results`` (one SimulationResult each) when full
    results were asked for."""

    status: np.ndarray
    messages: list
    metrics: dict
    wall_time_s: float
    results: list | None = None
    channels: dict | None = None


def simulate_batch(plants, controller="pi", reference=None, duration_s: float = 1.0, *,
                   coupling: str = "stall", step_s: float = DEFAULT_STEP_S, output_dt_s: float = 1e-4,
                   nominal=None, full_results: bool = False, y_nominal=None,
                   chunk_size: int = 256, force_tol_N: float = 1e-9, disturbance=None,
                   tail_fraction: float = DEFAULT_TAIL_FRACTION, adaptive: bool = False,
                   error_tol_N: float = DEFAULT_ERROR_TOL_N, max_step_s: float | None = None,
                   engine=None) -> BatchResult:
    """Simulate many plants on one reference, in parallel across cores.

    Every plant of ``plants`` runs under ``controller`` (one for all, or one per plant);
    with the same inputs a plant's run is bit-identical to :func:`~tsmdob.sim.simulate`'s.
    A plant that diverges gets its status and message; the others go on.

    Parameters
    ----------
    plants : list of TSMParams
        The plants; all need the same segment count, plant model and controller order.
    controller : str or object or list, default "pi"
        One controller for all plants (as for :func:`~tsmdob.sim.simulate`), or a list with
        one per plant.
    reference : Reference, callable or float, optional
        The force reference r(t), N, as for :func:`~tsmdob.sim.simulate`.
    duration_s : float, default 1.0
        Simulated time, s.
    coupling : str, default "stall"
        The plant model's name (``tsmdob.plant.PLANT_MODELS``).
    step_s : float, default 1e-6
        The engine's fixed step, s.
    output_dt_s : float, default 1e-4
        Spacing of recorded samples, s.
    nominal : TSMParams, optional
        The nominal plant that named controllers are designed on (P_n of eq. (9)).
    full_results : bool, default False
        Also keep one :class:`SimulationResult` per plant (None for a plant that diverged).
    y_nominal : array_like, optional
        A nominal response F_ext(t), N, on the recorded grid; adds the metric
        ``rms_deviation_from_nominal_N``.
    chunk_size : int, default 256
        Plants per call of the batch kernel.
    force_tol_N : float, default 1e-9
        Newton tolerance on each segment's force balance, N.
    disturbance : Disturbance, optional
        The same d and v for every plant, as for :func:`~tsmdob.sim.simulate`.
    tail_fraction : float, default 0.2
        Share of the run, at its end, that the limit-cycle metrics look at.
    adaptive, error_tol_N, max_step_s
        Adaptive stepping, as for :func:`~tsmdob.sim.simulate` (each plant chooses its own steps).
    engine : FixedStep or Adaptive, optional
        The engine as one object (:mod:`tsmdob.sim.options`), instead of ``step_s``,
        ``adaptive``, ``error_tol_N`` and ``max_step_s`` (giving both is refused, naming both).

    Returns
    -------
    BatchResult
        ``status`` (0: ok), ``messages``, ``metrics[name][plant]`` (``rms_error_N``,
        ``max_error_N``, ``rms_voltage_V``, ``peak_current_A``, ``limit_cycle_amplitude_N``,
        ``limit_cycle_frequency_Hz``; NaN for a plant that diverged), ``wall_time_s``,
        ``channels`` and, with ``full_results``, ``results``.

    Raises
    ------
    ValueError
        If ``plants`` is empty, the controller list does not match it, or the plants differ
        in segment count, controller order or plant model.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> real = load_preset("lee2025-real")
    >>> out = simulate_batch([real, real.replace(name="copy")], "pi", 5.0, 0.01)
    >>> out.status.tolist()
    [0, 0]
    """
    plants = list(plants)
    if not plants:
        raise ValueError("plants must hold at least one parameter set")
    ctrls = controller if isinstance(controller, list | tuple) else [controller] * len(plants)
    if len(ctrls) != len(plants):
        raise ValueError(f"controller list must have one entry per plant ({len(plants)}), got {len(ctrls)}")
    eng = engine_keywords(engine, step_s=step_s, adaptive=adaptive, error_tol_N=error_tol_N, max_step_s=max_step_s)
    kw = dict(coupling=coupling, output_dt_s=output_dt_s, nominal=nominal, force_tol_N=force_tol_N, **eng)
    first = prepare(plants[0], ctrls[0], reference, duration_s, disturbance=disturbance, **kw)
    # one set of input rows for all (the reference is the same)
    preps = [first] + [prepare(p, c, reference, duration_s, inputs=first.inputs, **kw)
                       for p, c in zip(plants[1:], ctrls[1:], strict=True)]
    f, nc = preps[0].f, preps[0].nc
    for j, pr in enumerate(preps):
        if pr.f != f or pr.nc != nc:
            raise ValueError(f"all plants need the same segment count and controller order; plant {j} has "
                             f"f = {pr.f}, controller states {pr.nc} against {f}, {nc}")
        if pr.model.kernel_type is not preps[0].model.kernel_type:
            raise ValueError(f"all plants need the same plant model; plant {j} is {pr.model.name}, "
                             f"plant 0 {preps[0].model.name}")
    level = 1 if full_results else 0
    n_rec = preps[0].n_rec
    status = np.zeros(len(plants), dtype=np.int64)
    messages = [""] * len(plants)
    results = [] if full_results else None
    chans = {k: np.empty((len(plants), n_rec)) for k in ("time", "reference", "force", "voltage", "current")}

    t0 = _time.perf_counter()
    for start in range(0, len(plants), chunk_size):
        part = preps[start:start + chunk_size]
        nb = len(part)
        rec = np.stack([pr.record_buffer(level) for pr in part])
        st = np.zeros(nb, dtype=np.int64)
        done = np.zeros(nb, dtype=np.int64)
        diag = np.zeros((nb, preps[0].diag_buffer().size))
        kc = [pr.kernel_controller for pr in part]
        if part[0].batch_kernel is None:  # a model without a batch kernel: one plant after another
            for j, pr in enumerate(part):
                raw = run(pr, level, rec=rec[j])
                st[j], diag[j] = raw.status, raw.diag
        else:
            part[0].batch_kernel(
                batch_prototype(part[0].kernel_plant), np.stack([plant_vector(pr.kernel_plant) for pr in part]),
                np.stack([pr.phi for pr in part]), np.stack([c.M1 for c in kc]).reshape((nb, -1, nc, nc)),
                np.stack([c.M2 for c in kc]).reshape((nb, -1, nc, 2)), np.stack([c.C for c in kc]),
                np.stack([c.D for c in kc]), part[0].inputs, np.stack([pr.initial_state() for pr in part]),
                np.stack([pr.settings for pr in part]), part[0].n_steps, part[0].every, rec, level, st, done, diag)
        for j, pr in enumerate(part):
            b = start + j
            status[b] = st[j]
            try:
                check_status(pr, st[j], rec[j], diag[j])
                res = to_result(pr, rec[j], diag[j], float("nan"), level, disturbance=disturbance)
                for k in chans:
                    chans[k][b] = res.channels[k][:n_rec]
                if full_results:
                    results.append(res)
            except SimulationError as exc:
                messages[b] = str(exc)
                for k in chans:
                    chans[k][b] = np.nan
                if full_results:
                    results.append(None)
    wall = _time.perf_counter() - t0
    ok = status == 0
    metrics = {k: np.full(len(plants), np.nan) for k in force_metrics(
        chans["time"][:1], chans["reference"][:1], chans["force"][:1], chans["voltage"][:1],
        chans["current"][:1], None if y_nominal is None else np.asarray(y_nominal)[None, :], tail_fraction)}
    if np.any(ok):
        m = force_metrics(chans["time"][ok], chans["reference"][ok], chans["force"][ok], chans["voltage"][ok],
                          chans["current"][ok], y_nominal, tail_fraction)
        for k, val in m.items():
            metrics[k][ok] = val
    return BatchResult(status, messages, metrics, wall, results, chans)
