"""Engine paths: which engine the many-plant tools (sweeps, ``compare``, the limit-cycle
map) run, and how accurate it is.

Four paths, each with the accuracy measured for it on the reproduce scenario by
``benchmarks/engine.py`` against a converged full-plant run (tsmdob at 0.125 us, or 1 us):

* ``"adaptive"`` (the default): the full segment plant with adaptive steps
  (:func:`~tsmdob.kernels.run_adaptive`) from ``step_s`` up to ``max_step_s``, each step's
  local error on every spring's tension held below ``error_tol_N`` (default
  :data:`DEFAULT_RTOL` times the largest abs(r(t)) of the run);
* ``"fixed"``: the full plant at the fixed step ``step_s``;
* ``"reduced"``: the reduced plant (massless segments, pure-play friction; the model
  registered with ``full_model`` = the scenario's coupling and ``reduced_path`` =
  ``"reduced"``) at the fixed step ``step_s``;
* ``"reduced_dahl"``: the Dahl reduced plant (massless segments that keep their Dahl
  friction states, ``reduced_path`` = ``"reduced_dahl"``) at the fixed step ``step_s``.

A path is a plain dict (``engine``, ``step_s``, ``error_tol_N``, ``max_step_s``), so it
travels in a sweep's JSON spec; :func:`resolve_engine` validates and completes it,
:func:`engine_kwargs` turns it into the keyword arguments of
:func:`~tsmdob.sim.simulate` and :func:`~tsmdob.sim.simulate_batch`, and
:func:`describe_engine` says in one line which path and accuracy a tool used.
"""

from __future__ import annotations

from ..params import validate as v
from .engine import DEFAULT_MAX_STEP_S

__all__ = ["ENGINES", "DEFAULT_ENGINE_STEPS", "DEFAULT_RTOL", "DEFAULT_MAX_STEP_S", "ENGINE_ACCURACY",
           "resolve_engine", "engine_kwargs", "describe_engine", "reduced_coupling", "REDUCED_ENGINES"]

#: the paths (the full plant with adaptive or fixed steps, the reduced plants)
ENGINES = ("adaptive", "fixed", "reduced", "reduced_dahl")
#: the paths that run a reduced model in place of the scenario's (its ``reduced_path``)
REDUCED_ENGINES = ("reduced", "reduced_dahl")
#: each path's default step_s, s (adaptive: the smallest step)
DEFAULT_ENGINE_STEPS = {"adaptive": 1e-6, "fixed": 1e-6, "reduced": 2e-4, "reduced_dahl": 5e-5}
#: the adaptive path's default local error tolerance, relative to the largest abs(r(t))
DEFAULT_RTOL = 1e-3
#: what each path's default was measured to give (benchmarks/engine.py, reproduce
#: scenario, f = 20, against tsmdob at 0.125 us; README "Speed")
ENGINE_ACCURACY = {
    "adaptive": "PI rms error 0.33 % of the peak force (pointwise 5.5 %: stick-slip timing, as at any step above "
                "2 us), PI+DOB limit-cycle amplitude within 0.9 % and frequency within 1.6 %, 5-26x faster than "
                "the fixed 1 us step",
    "fixed": "at 1 us: PI rms error 0.01 % and pointwise 0.13 % of the peak force, PI+DOB limit-cycle amplitude "
             "within 0.2 %",
    "reduced": "at 200 us: PI rms error 0.08 % of the peak force; PI+DOB limit-cycle amplitude 5.4 % and "
               "frequency 1.1 % off",
    "reduced_dahl": "at 50 us, against the full plant at 1 us (0.5 us moves that by 0.17 %): PI rms error 0.11 % of "
                    "the peak force; PI+DOB limit-cycle amplitude 6.4 % low and frequency 0.5 % off (2.3 % at 10-20 "
                    "us; on 4 plants of the +-10 % box amplitude 4.3-7.7 % low, frequency 0.4-3.0 %): the massless "
                    "chain's error, as the pure-play path's; 15-18x faster than the fixed 1 us step",
}


def reduced_coupling(coupling: str, path: str = "reduced") -> str:
    """The name of the reduced plant model that stands for the plant model ``coupling`` on
    the engine path ``path`` (``"reduced"``: pure play; ``"reduced_dahl"``: Dahl kept), the
    registered model with that ``full_model`` and ``reduced_path``."""
    from ..plant import PLANT_MODELS

    for name, cls in PLANT_MODELS.items():
        if cls.full_model == coupling and cls.reduced_path == path:
            return name
    have = sorted(f"{c.full_model!r} (as {n!r})" for n, c in PLANT_MODELS.items() if c.reduced_path == path)
    raise ValueError(f"engine {path!r}: the plant model {coupling!r} has no reduced model for this path (it exists "
                     f"for {', '.join(have) or 'none'}); use engine = 'adaptive' or 'fixed'")


def resolve_engine(opts: dict, coupling: str, reference_peak_N: float, *, table: str = "sweep",
                   default: str = "adaptive") -> dict:
    """The validated, complete path from ``opts`` (keys ``engine``, ``step_s``,
    ``error_tol_N``, ``max_step_s``, each may be None for its default; the engine's is
    ``default``); errors name ``table.key``. ``reference_peak_N`` sets the adaptive
    tolerance's default."""
    engine = opts.get("engine") or default
    v.choice(f"{table}.engine", engine, ENGINES)
    step = opts.get("step_s")
    step = DEFAULT_ENGINE_STEPS[engine] if step is None else v.positive(f"{table}.step_s", step)
    out = {"engine": engine, "step_s": step, "error_tol_N": None, "max_step_s": None}
    if engine == "adaptive":
        tol = opts.get("error_tol_N")
        if tol is None:
            tol = DEFAULT_RTOL * (reference_peak_N if reference_peak_N > 0 else 1.0)
        out["error_tol_N"] = v.positive(f"{table}.error_tol_N", tol)
        hmax = opts.get("max_step_s")
        hmax = DEFAULT_MAX_STEP_S if hmax is None else v.positive(f"{table}.max_step_s", hmax)
        if hmax < step:
            raise ValueError(f"{table}.max_step_s must be >= {table}.step_s ({step}), got {hmax}")
        out["max_step_s"] = hmax
    else:
        for key in ("error_tol_N", "max_step_s"):
            if opts.get(key) is not None:
                raise ValueError(f"{table}.{key} is for engine = 'adaptive', got {opts[key]!r} with engine = "
                                 f"{engine!r}")
        if engine in REDUCED_ENGINES:
            reduced_coupling(coupling, engine)  # names the problem now, before any work
    return out


def engine_kwargs(engine: dict, coupling: str) -> dict:
    """Keyword arguments of :func:`~tsmdob.sim.simulate` / :func:`~tsmdob.sim.simulate_batch`
    for a resolved path on the plant model ``coupling``."""
    path = engine["engine"]
    kw = {"coupling": reduced_coupling(coupling, path) if path in REDUCED_ENGINES else coupling,
          "step_s": engine["step_s"]}
    if engine["engine"] == "adaptive":
        kw.update(adaptive=True, error_tol_N=engine["error_tol_N"], max_step_s=engine["max_step_s"])
    return kw


def describe_engine(engine: dict, coupling: str) -> str:
    """One line: the path, its settings and its measured accuracy."""
    kw = engine_kwargs(engine, coupling)
    if engine["engine"] == "adaptive":
        what = (f"full plant {coupling!r}, adaptive steps {_us(engine['step_s'])} to {_us(engine['max_step_s'])}, "
                f"local error <= {engine['error_tol_N']:.3g} N per step")
    elif engine["engine"] == "fixed":
        what = f"full plant {coupling!r}, fixed step {_us(engine['step_s'])}"
    elif engine["engine"] == "reduced":
        what = f"reduced plant {kw['coupling']!r} (pure play), fixed step {_us(engine['step_s'])}"
    else:
        what = f"Dahl reduced plant {kw['coupling']!r}, fixed step {_us(engine['step_s'])}"
    measured = f"measured on the reproduce scenario: {ENGINE_ACCURACY[engine['engine']]}"
    if engine["step_s"] != DEFAULT_ENGINE_STEPS[engine["engine"]]:
        measured = (f"not measured at this step; at the path's default {_us(DEFAULT_ENGINE_STEPS[engine['engine']])}, "
                    + measured)
    return f"engine: {what} ({measured})"


def _us(seconds: float) -> str:
    return f"{seconds * 1e6:.3g} us"
