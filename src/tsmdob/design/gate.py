"""The verification gate of ``tsmdob design``: a design is written as ``tuned.toml`` only
after it has passed all three tests of :mod:`tsmdob.sweep.compare` on a verification set
of plants drawn apart from the search set, on the full plant, at a step whose metrics are
converged for that design.

The gate, for each candidate (best search score first):

0. **the chain screen** (:mod:`tsmdob.sim.chain_stability`): the linear chain (frictionless,
   or sticking at the hold) in closed loop with the design, on every vertex of the
   physical box (the verification plants where the box has more than
   :data:`MAX_VERTICES`), must have no mode growing faster than ``chain_growth_limit_per_s``;
   a design that fails it is not simulated;
1. **the step**: the tracking and disturbance tests run on the first
   ``convergence_plants`` plants of the verification set at ``verify_step_s`` and at half
   of it. The step is converged for the design when no run's status differs, every rms
   tracking error agrees within ``convergence_rtol`` (relative) and every hold limit-cycle
   amplitude within ``convergence_rtol`` of itself or a quarter of the limit-cycle
   threshold, whichever is larger (cycles far below the threshold depend on the chain's
   exact stick state and only their verdict matters). Otherwise the step is halved again,
   down to ``min_step_s``; a design whose metrics do not converge by then fails;
2. **the verification**: all three tests on every plant of the verification set (the
   scenario's own plant first, then ``verify_samples`` draws from its uncertainty set with
   the seed ``seed + 2``; the search used ``seed`` and the divergence screen ``seed + 1``)
   at the converged step;
3. **the verdict**: the design fails on any diverged run, a peak voltage in any test above
   ``voltage_limit_V``, a peak current above ``current_limit_A`` or a hold limit cycle above
   ``limit_cycle_N``; each failure names the plant and what failed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control.contract import capabilities_of
from ..params import validate as v
from ..sim.chain_stability import CHAIN_MODELS, GROWTH_LIMIT_PER_S, box_vertices, chain_screen
from ..sweep.compare import TESTS, evaluate_controller
from ..sweep.sampling import draw_samples, sample_plant

__all__ = ["GATE_DEFAULTS", "MAX_VERTICES", "Verification", "verification_plants", "screen_plants", "converged_step",
           "verify", "validate_gate"]

#: The gate's ``[design]`` keys and defaults.
GATE_DEFAULTS = {"verify_samples": 200, "verify_step_s": 1e-6, "min_step_s": 1.25e-7, "convergence_plants": 4,
                 "convergence_rtol": 0.05, "gate_candidates": 3, "gate_start": True, "chain_screen": "frictionless",
                 "chain_growth_limit_per_s": GROWTH_LIMIT_PER_S}
#: Boxes with more vertices than this are chain-screened on the verification plants instead.
MAX_VERTICES = 4096


def validate_gate(d: dict) -> dict:
    """The gate's settings of the ``[design]`` table ``d``, validated by name."""
    out = dict(d)
    for key in ("verify_samples", "convergence_plants", "gate_candidates"):
        out[key] = v.whole(f"design.{key}", d[key], 1)
    for key in ("verify_step_s", "min_step_s", "convergence_rtol"):
        out[key] = v.positive(f"design.{key}", d[key])
    out["gate_start"] = v.flag("design.gate_start", d["gate_start"])
    v.choice("design.chain_screen", d["chain_screen"], (*CHAIN_MODELS, "none"))
    out["chain_growth_limit_per_s"] = v.positive("design.chain_growth_limit_per_s", d["chain_growth_limit_per_s"],
                                                 allow_inf=True)
    if out["min_step_s"] > out["verify_step_s"]:
        raise ValueError(f"design.min_step_s must be at most design.verify_step_s ({out['verify_step_s']:g} s), "
                         f"got {out['min_step_s']:g}")
    return out


@dataclass
class Verification:
    """The gate's verdict on one design: ``passed``, the converged ``step_s``, the
    convergence record (one entry per step halving tried), the per-plant ``failures``
    (plant index, its parameters, the test and what failed) and the metrics' median and
    worst over the verification set (``summary``)."""

    passed: bool
    step_s: float
    plants: int
    convergence: list = field(default_factory=list)
    failures: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    reason: str = ""
    chain: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The JSON form (in ``report.json``)."""
        return {"passed": self.passed, "step_s": self.step_s, "plants": self.plants, "reason": self.reason,
                "chain": self.chain, "convergence": self.convergence, "failures": self.failures,
                "summary": self.summary}

    def short(self) -> str:
        """The failure count and the reason, in a few words."""
        return f"{len(self.failures)} failures" + (f"; {self.reason}" if self.reason else "")

    def message(self, limit: int = 8) -> str:
        """One paragraph: passed, or what failed on which plants (the first ``limit``)."""
        step = f"converged step {self.step_s:g} s" if math.isfinite(self.step_s) else "not simulated"
        head = f"verification on {self.plants} plants (full plant, {step}): " + ("PASSED" if self.passed else "FAILED")
        if self.passed:
            return head
        lines = [head + (f" ({self.reason})" if self.reason else "")]
        lines += [f"  plant {f['plant']}: {f['test']}: {f['what']}" for f in self.failures[:limit]]
        if len(self.failures) > limit:
            lines.append(f"  ... and {len(self.failures) - limit} more failures")
        return "\n".join(lines)


def verification_plants(scn, spec: dict, samples: int) -> tuple[list, list]:
    """(plants, their parameter values) of the verification set: the scenario's own plant,
    then ``samples`` draws of the uncertainty set seeded apart from the search
    (``spec["seed"] + 2``)."""
    vspec = {**spec, "seed": spec["seed"] + 2, "samples": samples}
    drawn = draw_samples(vspec, range(samples))
    return ([scn.params, *(sample_plant(scn.params, vals) for _, vals, _ in drawn)],
            [{}, *(vals for _, vals, _ in drawn)])


def screen_plants(scn, unc, plants: list) -> tuple[list, str]:
    """(plants, what they are) of the chain screen: the vertices of the physical box
    ``unc`` around the scenario's plant, or ``plants`` when it has more than
    :data:`MAX_VERTICES`."""
    if 2 ** len(unc.intervals) <= MAX_VERTICES:
        return box_vertices(scn.params, unc), f"the {2 ** len(unc.intervals)} vertices of the box"
    return plants, f"the {len(plants)} verification plants (the box has 2^{len(unc.intervals)} vertices)"


def _chain_verdict(scn, structure, gate, settings, chain_plants) -> dict:
    plants, what = chain_plants
    out = chain_screen(plants, scn.controllers()[structure], chain=gate["chain_screen"], coupling=scn.coupling,
                       operating_point_N=settings["hold_N"], nominal=scn.nominal,
                       growth_limit_per_s=gate["chain_growth_limit_per_s"])
    return {**out, "screened": what}


def _evaluate(scn, structure, plants, settings, step_s, nseed, tests):
    return evaluate_controller(scn, scn.controllers()[structure], plants, settings,
                               engine={"coupling": scn.coupling, "step_s": step_s}, noise_seed=nseed, tests=tests)


def _agree(a, b, rtol, atol) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    both = np.isfinite(a) & np.isfinite(b)
    return bool(np.all(np.isfinite(a) == np.isfinite(b)) and np.all(np.abs(a - b)[both] <= np.maximum(
        rtol * np.maximum(np.abs(a[both]), np.abs(b[both])), atol)))


def converged_step(scn, structure, plants, settings, limits: dict, gate: dict, nseed: int) -> tuple[float, list]:
    """(the largest step from ``verify_step_s`` down by halvings at which the design's
    tracking rms error and hold limit cycle agree with one more halving on ``plants``, or
    NaN if none down to ``min_step_s``; the record of each comparison)."""
    step = gate["verify_step_s"]
    rtol, lc_tol = gate["convergence_rtol"], 0.25 * limits["limit_cycle_N"]
    record = []
    coarse = _evaluate(scn, structure, plants, settings, step, nseed, ("tracking", "disturbance"))
    while step / 2.0 >= gate["min_step_s"] * (1.0 - 1e-9):
        fine = _evaluate(scn, structure, plants, settings, step / 2.0, nseed, ("tracking", "disturbance"))
        same_status = all(np.array_equal(coarse[t][0] != 0, fine[t][0] != 0) for t in coarse)
        rms = (coarse["tracking"][2]["rms_error_N"], fine["tracking"][2]["rms_error_N"])
        lc = (coarse["disturbance"][2]["limit_cycle_amplitude_N"], fine["disturbance"][2]["limit_cycle_amplitude_N"])
        ok = same_status and _agree(*rms, rtol, 0.0) and _agree(*lc, rtol, lc_tol)
        record.append({"step_s": step, "half_step_s": step / 2.0, "converged": ok, "status_agrees": same_status,
                       "rms_error_N": [list(map(float, r)) for r in rms],
                       "limit_cycle_amplitude_N": [list(map(float, x)) for x in lc]})
        if ok:
            return step, record
        step, coarse = step / 2.0, fine
    return math.nan, record


def _failures(ev: dict, values: list, limits: dict) -> list[dict]:
    out = []

    def fail(j, test, what):
        out.append({"plant": int(j), "parameters": values[j], "test": test, "what": what})

    for test in TESTS:
        status, messages, m = ev[test]
        for j in np.flatnonzero(status != 0):
            fail(j, test, f"diverged ({messages[j]})")
        for j in np.flatnonzero(m["peak_voltage_V"] > limits["voltage_limit_V"]):
            fail(j, test, f"peak voltage {m['peak_voltage_V'][j]:.4g} V > {limits['voltage_limit_V']:g} V")
    m = ev["tracking"][2]
    for j in np.flatnonzero(m["peak_current_A"] > limits["current_limit_A"]):
        fail(j, "tracking", f"peak current {m['peak_current_A'][j]:.4g} A > {limits['current_limit_A']:g} A")
    m = ev["disturbance"][2]
    for j in np.flatnonzero(m["limit_cycle_amplitude_N"] > limits["limit_cycle_N"]):
        fail(j, "disturbance", f"hold limit cycle {1e3 * m['limit_cycle_amplitude_N'][j]:.3g} mN > "
                               f"{1e3 * limits['limit_cycle_N']:.3g} mN")
    return sorted(out, key=lambda f: f["plant"])


def verify(scn, structure: str, plants: list, values: list, settings: dict, limits: dict, gate: dict,
           nseed: int, summarize, chain_plants: tuple | None = None) -> Verification:
    """The gate's verdict on the scenario ``scn`` with its controller ``structure`` (see
    the module's docstring); ``limits`` holds ``limit_cycle_N``, ``voltage_limit_V`` and
    ``current_limit_A``; ``summarize`` turns an evaluation into the report's summary;
    ``chain_plants`` is (plants, description) of the chain screen (:func:`screen_plants`),
    skipped when None or when ``gate["chain_screen"]`` is ``"none"``."""
    chain = {}
    if not capabilities_of(scn.controllers()[structure]).continuous:
        chain_plants = None  # the chain screen needs the controller's continuous y -> u block
        chain = {"ok": True, "skipped": f"{structure} has no continuous form (it runs in the sampled loop only)"}
    if chain_plants is not None and gate["chain_screen"] != "none":
        chain = _chain_verdict(scn, structure, gate, settings, chain_plants)
        if not chain["ok"]:
            return Verification(False, math.nan, len(plants), reason=(
                f"chain screen ({chain['chain']} chain on {chain['screened']}): a {chain['worst_frequency_Hz']:.4g} Hz "
                f"mode grows at {chain['worst_growth_per_s']:.4g} /s > {chain['growth_limit_per_s']:g} /s on "
                f"{len(chain['over_limit'])} of {chain['plants']}"), chain=chain)
    n_conv = min(gate["convergence_plants"], len(plants))
    step, record = converged_step(scn, structure, plants[:n_conv], settings, limits, gate, nseed)
    if not math.isfinite(step):
        return Verification(False, gate["min_step_s"], len(plants), record,
                            reason=f"its metrics do not converge down to a {gate['min_step_s']:g} s step", chain=chain)
    ev = _evaluate(scn, structure, plants, settings, step, nseed, TESTS)
    failures = _failures(ev, values, limits)
    return Verification(not failures, step, len(plants), record, failures, summarize(ev), chain=chain)
