"""Engine options as small objects, for :func:`~tsmdob.sim.simulate` and
:func:`~tsmdob.sim.engine.prepare`:

* :class:`FixedStep` ``(step_s)``: the implicit trapezoidal engine at one step;
* :class:`Adaptive` ``(step_s, error_tol_N, max_step_s)``: steps of ``step_s`` 2^l up to
  ``max_step_s``, chosen by the local error estimate against ``error_tol_N``;
* :class:`Recording` ``(every_s, level)``: what a run records, how often (``every_s``,
  the old ``output_dt_s``) and how much (``level`` 0: the fixed channels; 1: also each
  segment's tension, friction and friction state; 2: also its position and velocity,
  the old ``record_states=True``).

``simulate(params, "pi", 5.0, 0.01, engine=Adaptive(error_tol_N=1e-4),
recording=Recording(every_s=1e-5))`` is ``simulate(params, "pi", 5.0, 0.01,
adaptive=True, error_tol_N=1e-4, output_dt_s=1e-5)``; the keywords keep working, and an
option object together with a keyword it replaces (set to anything but its default) is
refused, naming both.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import validate as v

__all__ = ["FixedStep", "Adaptive", "Recording", "DEFAULT_STEP_S", "DEFAULT_ERROR_TOL_N", "RECORD_LEVELS",
           "engine_keywords", "recording_keywords"]

#: Default step (s); 1 us keeps Dahl's sigma |v| h / mu_c well inside its exact-update regime.
DEFAULT_STEP_S = 1e-6
#: The adaptive step's default local error tolerance per step, N.
DEFAULT_ERROR_TOL_N = 1e-3
#: What each record level records (see the module docstring).
RECORD_LEVELS = {0: "the fixed channels", 1: "and each segment's tension, friction and friction state",
                 2: "and each segment's position and velocity"}

#: the keywords an engine option replaces, with their defaults
_ENGINE_DEFAULTS = {"step_s": DEFAULT_STEP_S, "adaptive": False, "error_tol_N": DEFAULT_ERROR_TOL_N,
                    "max_step_s": None}


@dataclass(frozen=True)
class FixedStep:
    """The implicit trapezoidal engine at the fixed step ``step_s`` (s)."""

    step_s: float = DEFAULT_STEP_S

    def __post_init__(self):
        object.__setattr__(self, "step_s", v.positive("FixedStep.step_s", self.step_s))

    def keywords(self) -> dict:
        """The keyword form: ``step_s``, ``adaptive=False`` (the others at their defaults)."""
        return {**_ENGINE_DEFAULTS, "step_s": self.step_s}


@dataclass(frozen=True)
class Adaptive:
    """Adaptive steps: ``step_s`` (s) the smallest, ``max_step_s`` (s; None: the engine's
    default, 512 us) the largest, each step's local error estimate within
    ``error_tol_N`` (N)."""

    step_s: float = DEFAULT_STEP_S
    error_tol_N: float = DEFAULT_ERROR_TOL_N
    max_step_s: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "step_s", v.positive("Adaptive.step_s", self.step_s))
        object.__setattr__(self, "error_tol_N", v.positive("Adaptive.error_tol_N", self.error_tol_N))
        if self.max_step_s is not None:
            object.__setattr__(self, "max_step_s", v.positive("Adaptive.max_step_s", self.max_step_s))
            if self.max_step_s < self.step_s:
                raise ValueError(f"Adaptive.max_step_s must be >= Adaptive.step_s ({self.step_s}), "
                                 f"got {self.max_step_s}")

    def keywords(self) -> dict:
        """The keyword form: ``step_s``, ``adaptive=True``, ``error_tol_N``, ``max_step_s``."""
        return {"step_s": self.step_s, "adaptive": True, "error_tol_N": self.error_tol_N,
                "max_step_s": self.max_step_s}


@dataclass(frozen=True)
class Recording:
    """What a run records: a sample every ``every_s`` seconds (a whole multiple of the
    step, or below it for every step; None: 50 us rounded to whole steps) at record
    ``level`` 0, 1 (default) or 2 (:data:`RECORD_LEVELS`)."""

    every_s: float | None = None
    level: int = 1

    def __post_init__(self):
        if self.every_s is not None:
            object.__setattr__(self, "every_s", v.positive("Recording.every_s", self.every_s))
        if isinstance(self.level, bool) or self.level not in RECORD_LEVELS:
            raise ValueError(f"Recording.level must be one of {', '.join(map(str, RECORD_LEVELS))}, "
                             f"got {self.level!r}")


def engine_keywords(engine, **given) -> dict:
    """The engine keywords (``step_s``, ``adaptive``, ``error_tol_N``, ``max_step_s``) of a
    run: ``given`` as they are when ``engine`` is None, else ``engine``'s (a
    :class:`FixedStep` or :class:`Adaptive`), refusing a given keyword that is not at its
    default."""
    if engine is None:
        return {name: given.get(name, default) for name, default in _ENGINE_DEFAULTS.items()}
    if not isinstance(engine, FixedStep | Adaptive):
        raise ValueError(f"engine must be a FixedStep or an Adaptive (tsmdob.sim.options), got {engine!r}")
    for name, value in given.items():
        if name not in _ENGINE_DEFAULTS:
            raise ValueError(f"engine_keywords: unknown keyword {name!r} (known: {', '.join(_ENGINE_DEFAULTS)})")
        if value != _ENGINE_DEFAULTS[name]:
            raise ValueError(f"{name} = {value!r} and engine = {engine!r} both set the engine: give one "
                             f"(the option object replaces {', '.join(_ENGINE_DEFAULTS)})")
    return engine.keywords()


def recording_keywords(recording, output_dt_s=None, record_states: bool = False) -> tuple:
    """(output_dt_s, record level) of a run: from the keywords when ``recording`` is None
    (level 2 with ``record_states``, else 1), else ``recording``'s (a :class:`Recording`),
    refusing a keyword that is not at its default (``output_dt_s=None``,
    ``record_states=False``)."""
    if recording is None:
        return output_dt_s, 2 if record_states else 1
    if not isinstance(recording, Recording):
        raise ValueError(f"recording must be a Recording (tsmdob.sim.options), got {recording!r}")
    for name, value, default in (("output_dt_s", output_dt_s, None), ("record_states", record_states, False)):
        if value != default:
            raise ValueError(f"{name} = {value!r} and recording = {recording!r} both set the recording: give one")
    return recording.every_s, recording.level
