"""The bridge between the user's objects and the kernels: :func:`prepare` turns a plant
model, a controller and the inputs into kernel arrays; :func:`run` advances them;
:func:`check_status` raises :class:`SimulationError` for a run that went bad;
:func:`to_result` builds the :class:`SimulationResult`. Every driver
(``simulate``, ``simulate_batch``, ``simulate_sampled``) goes through these.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import time as _time
from dataclasses import dataclass

import numpy as np

from ..control.contract import capabilities_of
from ..control.dob import ControllerSS
from ..control.registry import as_state_space, resolve_controller
from ..kernels import COL, DIAG, INP, STATUS_MESSAGES, LinearController, diag_size, record_width
from ..kernels.layout import INPUTS, N_DIAG, NCOL_FIXED, SEGMENT_BLOCKS, STEP_SETTINGS
from ..params import validate as v
from ..params.groups import TSMParams
from ..plant.model import PlantModel, plant_model
from .disturbance import Disturbance
from .options import DEFAULT_ERROR_TOL_N, DEFAULT_STEP_S, engine_keywords, recording_keywords
from .references import Reference, Step, paper_demo_reference
from .result import SimulationError, SimulationResult

__all__ = ["prepare", "run", "check_status", "to_result", "as_reference", "trapezoid_matrices", "PreparedRun",
           "RawRun", "DEFAULT_STEP_S", "DEFAULT_OUTPUT_DT_S", "DEFAULT_MAX_NEWTON_ITERATIONS"]

# DEFAULT_STEP_S and DEFAULT_ERROR_TOL_N live with the option objects (tsmdob.sim.options)
#: Default spacing of recorded samples.
DEFAULT_OUTPUT_DT_S = 5e-5
#: Largest run the engine prepares (its input rows take 24 bytes a step) and the most rows
#: it records: beyond these a typo in a step or a duration would exhaust memory.
MAX_STEPS = 200_000_000
MAX_RECORDED_ROWS = 5_000_000
#: Channels a run with a disturbance adds (name: unit).
DISTURBANCE_CHANNELS = {"input_disturbance": "V", "measurement": "N"}
#: Newton iteration cap per step (the line search needs ~100 on rare steps at h = 100 us).
DEFAULT_MAX_NEWTON_ITERATIONS = 200
#: Adaptive stepping: the default largest step (s; the step sizes are step_s 2^l up to it).
DEFAULT_MAX_STEP_S = 5.12e-4


def step_levels(step_s: float, max_step_s: float) -> int:
    """The largest l with step_s 2^l <= max_step_s (within rounding)."""
    return max(0, int(np.floor(np.log2(max_step_s / step_s) + 1e-9)))


def trapezoid_matrices(ctrl: ControllerSS, h: float):
    """x+ = M1 x + M2 (w + w+): the trapezoidal rule for x' = A x + B w."""
    n = ctrl.nstates
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 2))
    lhs = np.eye(n) - 0.5 * h * ctrl.A
    M1 = np.linalg.solve(lhs, np.eye(n) + 0.5 * h * ctrl.A)
    M2 = np.linalg.solve(lhs, 0.5 * h * ctrl.B)
    return M1, M2


def as_reference(reference):
    """A reference signal from a Reference, a callable r(t), a number (a step) or None
    (the paper's demo reference)."""
    if reference is None:
        return paper_demo_reference()
    if isinstance(reference, numbers.Real) and not isinstance(reference, bool):
        return Step(float(reference))
    if isinstance(reference, Reference):
        return reference
    if callable(reference):
        return _PointwiseFallback(reference)
    raise ValueError(f"reference must be a Reference, a callable r(t) or a number, got {reference!r}")


class _PointwiseFallback:
    """A user's r(t): called on the whole time grid if it takes arrays, else point by point
    (a scalar function such as ``lambda t: math.sin(t)``)."""

    def __init__(self, fn):
        self.fn = fn

    def __call__(self, t):
        t = np.asarray(t, float)
        try:
            r = np.asarray(self.fn(t), float)
            if r.shape == t.shape:
                return r
        except (TypeError, ValueError):
            pass
        try:
            return np.array([float(self.fn(float(x))) for x in t.ravel()]).reshape(t.shape)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"reference r(t) must give one number per time point (vectorised or scalar), "
                             f"got an error: {exc}") from None


@dataclass(frozen=True)
class PreparedRun:
    """Everything the kernel needs for one plant, and what the result needs to be named."""

    model: PlantModel
    controller: ControllerSS
    kernel_plant: tuple
    phi: np.ndarray
    kernel_controller: LinearController
    inputs: np.ndarray  # (n_steps + 1, len(INPUTS))
    settings: np.ndarray  # indexed by STEP
    n_steps: int
    every: int
    step_s: float
    #: voltage at the plant input that is neither the controller's feedback nor the
    #: disturbance (the pretension's holding voltage, a feedforward): per step or one
    #: value for all, or None
    known_voltage: np.ndarray | None = None
    #: adaptive stepping: the steps are step_s 2^l, l <= max_level (0: the fixed step)
    max_level: int = 0

    @property
    def adaptive(self) -> bool:
        """Whether the run chooses its step (:func:`~tsmdob.kernels.trapezoid.run_adaptive`)."""
        return self.max_level > 0

    @property
    def kernel(self):
        """The engine entry point this run calls."""
        return self.model.adaptive_kernel if self.adaptive else self.model.kernel

    @property
    def batch_kernel(self):
        """The batch entry point for runs like this one (None: one run after another)."""
        return self.model.adaptive_batch_kernel if self.adaptive else self.model.batch_kernel

    @property
    def n_rec(self) -> int:
        """Number of recorded samples (the start included)."""
        return self.n_steps // self.every + 1

    @property
    def f(self) -> int:
        """f, the number of tendon segments."""
        return self.model.f

    @property
    def nc(self) -> int:
        """Number of controller states."""
        return self.controller.nstates

    @property
    def state_size(self) -> int:
        """Length of the engine's state vector."""
        return self.model.layout(self.nc).size

    def initial_state(self) -> np.ndarray:
        """The rest state: x_i = (i-1) l/f with the tendon at its pretension T_0, the
        motor at the current that holds it, controller states zero."""
        return self.model.rest_state(self.nc)

    def diag_buffer(self) -> np.ndarray:
        """A zeroed diagnostics vector for the kernel."""
        return np.zeros(diag_size(self.f))

    def record_buffer(self, record_level: int, rows: int | None = None) -> np.ndarray:
        """A NaN-filled record array for the kernel (``rows`` rows, default one more than :attr:`n_rec`)."""
        return np.full(((self.n_rec + 1) if rows is None else rows, record_width(self.f, record_level)), np.nan)


@dataclass(frozen=True)
class RawRun:
    """What the kernel returned for one run."""

    status: int
    rec: np.ndarray
    diag: np.ndarray
    state: np.ndarray
    wall_time_s: float


def engine_settings(step_s: float, force_tol_N: float, tension_limit_N: float,
                    max_iter: int = DEFAULT_MAX_NEWTON_ITERATIONS, error_tol_N: float = np.inf,
                    max_level: int = 0) -> np.ndarray:
    """The kernel's step settings: step h (s), Newton force tolerance (N), iteration limit, tension limit (N),
    the adaptive step's error tolerance (N) and largest step level (0: fixed step)."""
    vals = {"h": step_s, "force_tol": force_tol_N, "max_iter": float(max_iter), "tension_limit": tension_limit_N,
            "error_tol": error_tol_N, "max_level": float(max_level)}
    return np.array([vals[n] for n in STEP_SETTINGS], float)


def available_memory_bytes() -> float:
    """The memory a run may use: Linux's MemAvailable, else the physical memory, else infinity."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return math.inf


def run_memory_bytes(segments: int, rows: float) -> float:
    """A lower estimate of one run's memory, bytes: the recorded rows (record level 1) and
    some 64 float arrays over the segments (state, matrices, wrap angles)."""
    return 8.0 * (float(rows) * record_width(int(segments), 1) + 64.0 * segments)


def check_memory(model, rows: float) -> None:
    """Refuse, before allocating anything large, a run whose estimated memory exceeds what is available."""
    p = model.params
    segments = sum(t.segments for t in (p.tendon, getattr(p, "tendon_b", None)) if t is not None)
    need, have = run_memory_bytes(segments, rows), available_memory_bytes()
    if need > have:
        raise ValueError(f"the run would need about {need / 1e9:.3g} GB ({segments} segments "
                         f"(tendon.segments), {rows:.3g} recorded rows), more than the {have / 1e9:.3g} GB "
                         "available: lower tendon.segments, shorten duration_s or raise output_dt_s")


def prepare(params, controller, reference, duration_s, *, coupling="stall", step_s=DEFAULT_STEP_S,
            output_dt_s=None, nominal=None, force_tol_N=1e-9, tension_limit_N=None,
            voltage=None, disturbance=None, inputs=None, adaptive=False, error_tol_N=DEFAULT_ERROR_TOL_N,
            max_step_s=None, engine=None, recording=None) -> PreparedRun:
    """Validate the inputs and build the kernel arrays.

    ``params``: a TSMParams (with ``coupling`` naming the plant model) or a PlantModel;
    ``controller``: a registered name or any object of the controller contract;
    ``voltage``: optional array of one voltage per step (n_steps + 1) added at the plant
    input; ``adaptive``: choose the step between ``step_s`` and ``max_step_s`` (default
    :data:`DEFAULT_MAX_STEP_S`) by the local error estimate, bounded by ``error_tol_N``.
    ``engine``: instead of those four keywords, a :class:`~tsmdob.sim.options.FixedStep`
    or :class:`~tsmdob.sim.options.Adaptive`; ``recording``: instead of ``output_dt_s``, a
    :class:`~tsmdob.sim.options.Recording` (its ``every_s``; its level is
    :func:`run`'s ``record_level``). An option object with a keyword it replaces raises."""
    eng = engine_keywords(engine, step_s=step_s, adaptive=adaptive, error_tol_N=error_tol_N, max_step_s=max_step_s)
    step_s, adaptive, error_tol_N, max_step_s = eng["step_s"], eng["adaptive"], eng["error_tol_N"], eng["max_step_s"]
    output_dt_s, _ = recording_keywords(recording, output_dt_s)
    model = plant_model(params, coupling) if isinstance(params, TSMParams | PlantModel) else None
    if model is None:
        raise ValueError(f"params must be a TSMParams, got {type(params).__name__}")
    duration_s = v.positive("duration_s", duration_s)
    step_s = v.positive("step_s", step_s)
    if step_s > duration_s:
        raise ValueError(f"step_s must be <= duration_s ({duration_s}), got {step_s}")
    n_whole = round(duration_s / step_s)
    if abs(n_whole * step_s - duration_s) > 1e-9 * duration_s:
        raise ValueError(f"duration_s must be a whole number of steps of step_s = {step_s}, got {duration_s} "
                         f"({duration_s / step_s:.6g} steps)")
    out_dt = DEFAULT_OUTPUT_DT_S if output_dt_s is None else v.positive("output_dt_s", output_dt_s)
    if output_dt_s is not None and out_dt > duration_s:
        raise ValueError(f"output_dt_s must be <= duration_s ({duration_s}), got {out_dt}")
    check_memory(model, duration_s / max(out_dt, step_s))
    force_tol_N = v.positive("force_tol_N", force_tol_N)
    max_level = 0
    if adaptive:
        if model.adaptive_kernel is None:
            raise ValueError(f"adaptive: the plant model {model.name!r} has no adaptive engine "
                             "(adaptive_kernel is None); use adaptive=False")
        error_tol_N = v.positive("error_tol_N", error_tol_N)
        max_step_s = DEFAULT_MAX_STEP_S if max_step_s is None else v.positive("max_step_s", max_step_s)
        if max_step_s < step_s:
            raise ValueError(f"max_step_s must be >= step_s ({step_s}), got {max_step_s}")
        max_level = step_levels(step_s, max_step_s)
    elif max_step_s is not None:
        raise ValueError(f"max_step_s is for adaptive runs (adaptive=True), got {max_step_s} with adaptive=False")
    if tension_limit_N is None:
        tension_limit_N = 0.05 * model.params.tendon.axial_stiffness_N
    tension_limit_N = v.positive("tension_limit_N", tension_limit_N)
    controller = resolve_controller(controller, model.params, nominal)
    ctrl = as_state_space(controller)
    ref = as_reference(reference)
    n_steps = int(round(duration_s / step_s))
    every = max(1, int(round(out_dt / step_s)))
    if output_dt_s is not None and out_dt > step_s and abs(every * step_s - out_dt) > 1e-9 * out_dt:
        # (the default, DEFAULT_OUTPUT_DT_S, is taken to the nearest whole number of steps)
        raise ValueError(f"output_dt_s must be a whole multiple of step_s = {step_s:g} s (the run records every "
                         f"k-th step), got {out_dt:g} s ({out_dt / step_s:.6g} steps); use e.g. "
                         f"{every * step_s:g} s")
    if n_steps > MAX_STEPS:
        raise ValueError(f"the run would take {n_steps:.3g} steps (duration_s / step_s; at most {MAX_STEPS:.0e}): "
                         "raise step_s or shorten duration_s")
    if n_steps // every > MAX_RECORDED_ROWS:
        raise ValueError(f"the run would record {n_steps // every:.3g} rows (at most {MAX_RECORDED_ROWS:.0e}): "
                         "raise output_dt_s")
    if disturbance is not None and not isinstance(disturbance, Disturbance):
        raise ValueError(f"disturbance must be a Disturbance, got {disturbance!r}")
    if inputs is None:
        inputs = sampled_inputs(ref, n_steps, step_s, voltage, disturbance)
        known = None
        if capabilities_of(controller).feedforward:  # a voltage the controller computes from the reference alone
            known = controller.feedforward_voltage(np.arange(n_steps + 1) * step_s, inputs[:, INP.reference])
        if model.holding_voltage() != 0.0:
            known = model.holding_voltage() + (0.0 if known is None else known)
        if known is not None:
            inputs[:, INP.voltage] += known
    elif inputs.shape != (n_steps + 1, len(INPUTS)):
        raise ValueError(f"inputs must have shape {(n_steps + 1, len(INPUTS))}, got {inputs.shape}")
    else:
        known = None
    r_peak = float(np.max(np.abs(inputs[:, INP.reference]))) if inputs.size else 0.0
    if r_peak > tension_limit_N:  # no step size can follow it: refuse rather than diverge and blame the step
        raise ValueError(f"the reference peaks at {r_peak:.4g}, above tension_limit_N = {tension_limit_N:.4g} N (the "
                         "divergence limit, by default 5 % of the tendon's axial stiffness E A): lower the reference "
                         "or raise tension_limit_N")
    if adaptive:  # one pair of matrices per step size, stacked
        mats = [trapezoid_matrices(ctrl, step_s * 2**lv) for lv in range(max_level + 1)]
        M1, M2 = np.stack([a for a, _ in mats]), np.stack([b for _, b in mats])
    else:
        M1, M2 = trapezoid_matrices(ctrl, step_s)
    kctrl = LinearController(np.ascontiguousarray(M1), np.ascontiguousarray(M2), np.ascontiguousarray(ctrl.C),
                             np.ascontiguousarray(ctrl.D))
    settings = engine_settings(step_s, force_tol_N, tension_limit_N,
                               error_tol_N=error_tol_N if adaptive else np.inf, max_level=max_level)
    return PreparedRun(model, ctrl, model.kernel_plant(), model.phi, kctrl, inputs, settings, n_steps, every,
                       step_s, known, max_level)


def sampled_inputs(reference, n_steps: int, step_s: float, voltage=None, disturbance=None) -> np.ndarray:
    """Input rows [r, voltage, measurement] on the step grid t_n = n h: the reference,
    ``voltage`` plus the disturbance's d, and the disturbance's v."""
    inputs = np.zeros((n_steps + 1, len(INPUTS)))
    t_grid = np.arange(n_steps + 1) * step_s
    r = np.asarray(reference(t_grid), float)
    if r.shape != t_grid.shape or not np.all(np.isfinite(r)):
        raise ValueError("reference must give one finite value per time point")
    inputs[:, INP.reference] = r
    if voltage is not None:
        inputs[:, INP.voltage] = voltage
    if disturbance is not None:
        inputs[:, INP.voltage] += disturbance.input_voltage(t_grid)
        inputs[:, INP.measurement] = disturbance.measurement(t_grid)
    return inputs


def with_steps(prep: PreparedRun, n_steps: int, every: int) -> PreparedRun:
    """The same plant and controller described over another number of steps (for the
    metadata of a run assembled from several kernel calls); inputs are not resampled."""
    return dataclasses.replace(prep, n_steps=n_steps, every=every)


def warm_up(prep: PreparedRun):
    """Compile (or load from cache) the kernel outside the timed region, so that
    ``meta["wall_time_s"]`` is the simulation alone."""
    prep.kernel(prep.kernel_plant, prep.phi, *prep.kernel_controller, prep.inputs[:2], prep.initial_state(),
                prep.settings, 1, 1, prep.record_buffer(0, 3), 0, prep.diag_buffer())


def run(prep: PreparedRun, record_level: int = 1, *, state=None, inputs=None, n_steps=None, rec=None) -> RawRun:
    """Advance a prepared run. ``state`` (default: rest) is copied, not changed;
    ``inputs``, ``n_steps`` and ``rec`` override the prepared ones (the sampled-data
    loop runs one sample at a time)."""
    state = prep.initial_state() if state is None else np.array(state, float)
    rec = prep.record_buffer(record_level) if rec is None else rec
    diag = prep.diag_buffer()
    t0 = _time.perf_counter()
    status, _ = prep.kernel(prep.kernel_plant, prep.phi, *prep.kernel_controller,
                                  prep.inputs if inputs is None else inputs, state, prep.settings,
                                  prep.n_steps if n_steps is None else n_steps, prep.every, rec, record_level, diag)
    return RawRun(int(status), rec, diag, state, _time.perf_counter() - t0)


def check_status(prep: PreparedRun, status: int, rec, diag, state=None):
    """Raise :class:`SimulationError` (with the time, the last recorded values, the
    state if given, and a hint) unless ``status`` is 0."""
    if status == 0:
        return
    rows = rec[~np.isnan(rec[:, 0])]
    last = rows[-1]
    info = {"current_A": last[COL["current"]], "tension_in_N": last[COL["tension_in"]],
            "force_N": last[COL["force"]], "voltage_V": last[COL["voltage"]]}
    if state is not None:
        lay = prep.model.layout(prep.nc)
        for name, sl in (("q_m", lay.q), ("v_m_per_s", lay.v), ("z", lay.z), ("controller_state", lay.xc)):
            info[name] = np.array(state[sl])
    hint = ""
    if diag[DIAG.min_tension_N] < 0.0:
        hint += (f"; tensions had gone negative (min {diag[DIAG.min_tension_N]:.4g} N, first at "
                 f"t = {diag[DIAG.first_negative_tension_s]:.6g} s): the segment springs push and a negative "
                 "normal force makes the friction feed energy in, so the loop is most likely unstable (a real "
                 "tendon cannot push: tendon.slack = true makes the springs tension-only)")
    elif status == 2:
        hint += "; try a smaller step_s"
    raise SimulationError(f"simulation stopped: {STATUS_MESSAGES[int(status)]}", float(diag[DIAG.failure_time_s]),
                          info, hint)


def to_result(prep: PreparedRun, rec, diag, wall_time_s, record_level, *, channels=None, units=None,
              meta=None, final_state=None, disturbance=None) -> SimulationResult:
    """The user's result: the model's channels from the record rows, and the metadata.
    ``channels`` add or replace channels (their units from the model or ``units``),
    ``meta`` adds or replaces metadata; with a ``disturbance`` the channels
    ``input_disturbance`` (d, V) and ``measurement`` (F_ext + v, N, what the controller
    saw) are recorded from the input rows."""
    rows = int(np.sum(~np.isnan(rec[:, 0])))
    rec = rec[:rows]
    f = prep.f
    ch = {name: rec[:, j].copy() for name, j in COL.items()}
    col = NCOL_FIXED
    for level, names in enumerate(SEGMENT_BLOCKS, start=1):
        for name in names:
            if record_level >= level:
                ch[name] = rec[:, col:col + f].copy()
            col += f
    all_units = {**prep.model.channels, **DISTURBANCE_CHANNELS, **(units or {})}
    steps = int(diag[DIAG.steps]) or prep.n_steps  # engines without adaptive stepping count no steps
    ch = {k: val for k, val in ch.items() if k in prep.model.channels}
    if disturbance is not None:
        idx = np.minimum(np.rint(ch["time"] / prep.step_s).astype(int), prep.inputs.shape[0] - 1)
        known = 0.0 if prep.known_voltage is None else np.broadcast_to(prep.known_voltage, prep.inputs.shape[:1])[idx]
        ch["input_disturbance"] = prep.inputs[idx, INP.voltage] - known
        ch["measurement"] = ch["force"] + prep.inputs[idx, INP.measurement]
    ch.update(channels or {})
    info = {
        "params": prep.model.params.name, "controller": prep.controller.kind, "coupling": prep.model.name,
        "step_s": prep.step_s, "output_dt_s": prep.every * prep.step_s,
        "duration_s": prep.n_steps * prep.step_s, "wall_time_s": wall_time_s,
        "first_negative_tension_s": (None if diag[DIAG.first_negative_tension_s] < 0
                                     else float(diag[DIAG.first_negative_tension_s])),
        "min_tension_N": float(diag[DIAG.min_tension_N]),
        "newton_iterations_max": int(diag[DIAG.newton_max]),
        "newton_iterations_mean": float(diag[DIAG.newton_total] / max(steps, 1)),
        "steps": steps, "steps_rejected": int(diag[DIAG.steps_rejected]), "adaptive": prep.adaptive,
        # per segment spring T_1..T_f: time spent slack (tension-only) or pushing (linear), s
        "slack_time_s": [float(x) for x in diag[N_DIAG:N_DIAG + f]],
        **(meta or {}),
    }
    if disturbance is not None:
        info["disturbance"] = disturbance.to_dict() if _writable(disturbance) else repr(disturbance)
    return SimulationResult(ch, {k: all_units[k] for k in ch}, info, final_state)


def _writable(disturbance) -> bool:
    try:
        disturbance.to_dict()
        return True
    except ValueError:
        return False


def initial_state_for(prep: PreparedRun, initial_state) -> np.ndarray | None:
    """A validated copy of ``initial_state`` (an array in the layout of
    :meth:`PreparedRun.initial_state`, or a result whose ``final_state`` to start from)."""
    if initial_state is None:
        return None
    if isinstance(initial_state, SimulationResult):
        if initial_state.final_state is None:
            raise ValueError("initial_state: that result has no final_state (it was not made by simulate)")
        initial_state = initial_state.final_state
    x = np.array(initial_state, float)
    n = prep.state_size
    if x.shape != (n,):
        joint = " and theta_r, omega_r of the moving joint" if prep.model.layout(prep.nc).joint else ""
        raise ValueError(f"initial_state must have {n} entries ([q, v, z] per segment, i_a, theta_l, omega_l, then "
                         f"the controller's {prep.nc} states{joint}), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("initial_state must be finite")
    return x


def simulate_prepared(prep: PreparedRun, record_level: int, *, state=None, disturbance=None) -> SimulationResult:
    """Run a prepared plant from rest (or from ``state``) and return its result (raises
    on divergence)."""
    warm_up(prep)
    raw = run(prep, record_level, state=state)
    check_status(prep, raw.status, raw.rec, raw.diag, raw.state)
    return to_result(prep, raw.rec, raw.diag, raw.wall_time_s, record_level, final_state=raw.state,
                     disturbance=disturbance)
