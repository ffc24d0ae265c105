"""The objectives of ``tsmdob design``: a weighted sum of the tests' metrics, and the
Pareto front of the designs a search scored.

Each objective is one metric of :mod:`tsmdob.sweep.compare` over the plants (the median
with ``objective = "rms"``, the worst with ``"worst"``; the limit cycle always the worst):

* ``tracking``: the rms tracking error [N] of the scenario's reference;
* ``disturbance``: the peak deviation [N] after the input-disturbance step at the hold;
* ``noise``: the standard deviation of the voltage [V] under the sensor noise;
* ``limit_cycle``: the hold limit-cycle amplitude [N].

The scalar score is sum(weight_k x objective_k) (weights in 1/N or 1/V, from the
``[design]`` keys ``weight_tracking`` (default 1), ``weight_disturbance``,
``weight_noise`` and ``weight_limit_cycle`` (default 0), or ``--weights``); the design's
penalties for limits come on top.
"""

from __future__ import annotations

import numpy as np

from ..params import validate as v

__all__ = ["OBJECTIVES", "WEIGHT_DEFAULTS", "objective_values", "weighted", "parse_weights", "pareto_front"]

#: objective -> (test, metric) of :mod:`tsmdob.sweep.compare`.
OBJECTIVES = {"tracking": ("tracking", "rms_error_N"), "disturbance": ("disturbance", "peak_deviation_N"),
              "noise": ("noise", "voltage_noise_V"), "limit_cycle": ("disturbance", "limit_cycle_amplitude_N")}
#: The ``[design]`` weight keys and their defaults (tracking only: the earlier objective).
WEIGHT_DEFAULTS = {f"weight_{k}": (1.0 if k == "tracking" else 0.0) for k in OBJECTIVES}


def objective_values(summary: dict, statistic: str) -> dict:
    """objective -> value from a design summary (``<test>.<metric>.<median|worst>``);
    ``statistic`` is ``"median"`` or ``"worst"`` (the limit cycle is always the worst)."""
    return {k: summary[f"{test}.{metric}.{'worst' if k == 'limit_cycle' else statistic}"]
            for k, (test, metric) in OBJECTIVES.items()}


def weighted(values: dict, weights: dict) -> float:
    """sum(weight x value) over the objectives with a non-zero weight (a zero weight adds
    nothing, so the tracking-only score is the tracking value itself)."""
    total = 0.0
    for k, w in weights.items():
        if w != 0.0:
            total += w * values[k]
    return total


def parse_weights(text: str | None, table: dict) -> dict:
    """objective -> weight from the ``[design]`` ``table`` (its ``weight_*`` keys), with
    ``text`` (``"tracking=1,disturbance=0.5"``, the CLI's ``--weights``) on top; each
    weight finite and >= 0, at least one > 0."""
    w = {k: table.get(f"weight_{k}", WEIGHT_DEFAULTS[f"weight_{k}"]) for k in OBJECTIVES}
    if text:
        for part in text.split(","):
            name, sep, val = part.partition("=")
            name = name.strip()
            if not sep or name not in OBJECTIVES:
                raise ValueError(f"--weights: each entry is OBJECTIVE=WEIGHT with OBJECTIVE one of "
                                 f"{', '.join(OBJECTIVES)}, got {part.strip()!r}")
            try:
                w[name] = float(val)
            except ValueError:
                raise ValueError(f"--weights: the weight of {name} must be a number, got {val.strip()!r}") from None
    for k in OBJECTIVES:
        w[k] = v.nonnegative(f"design.weight_{k}", w[k])
    if not any(w.values()):
        raise ValueError(f"design weights: at least one of {', '.join(OBJECTIVES)} must be > 0, got all 0")
    return w


def pareto_front(points) -> np.ndarray:
    """Indices of the non-dominated rows of ``points`` (n x m, every column minimised): a
    row is dominated when another is no worse in every column and better in one. Rows
    with a NaN are never on the front; duplicates are all kept."""
    p = np.asarray(points, float)
    ok = np.all(np.isfinite(p), axis=1)
    keep = []
    for i in np.flatnonzero(ok):
        others = p[ok]
        dominated = np.any(np.all(others <= p[i], axis=1) & np.any(others < p[i], axis=1))
        if not dominated:
            keep.append(int(i))
    return np.array(keep, dtype=int)
