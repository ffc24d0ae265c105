"""``tsmdob design``: tune a controller structure over plants drawn from the uncertainty
set, subject to a certificate over the whole box, no limit cycle and the drive's limits.

The search (common random numbers: the same plants for every candidate):

1. each candidate (gains, and tau where the structure has a DOB, on a log scale) is
   first certified on the chosen design model over the whole coefficient box
   (:func:`tsmdob.robust.certify.certify`: the Edge Theorem without a DOB, Theorem 1 and
   the exact test of delta(s; tau) with one); otherwise it scores :data:`UNCERTIFIED`;
   so does a certified candidate whose linear chain (:mod:`tsmdob.sim.chain_stability`,
   ``chain_screen``: frictionless by default) has a mode growing faster than
   ``chain_growth_limit_per_s`` on the search plants or on the gate's chain-screen plants
   (the box's vertices): the first-order model has no chain;
2. a certified candidate runs the tracking test (the scenario's reference) and the hold
   test of :mod:`tsmdob.sweep.compare` (a hold and an input-disturbance step) on every
   drawn plant, on the fast path (the reduced plant at 10 us when the scenario's
   coupling is ``stall``, else the scenario's own plant); a candidate that beats the
   best score so far is scored again on the full plant and keeps that score (the reduced
   plant has no chain dynamics and misses the hunting of high-gain designs, so only
   full-plant scores can win). After that re-score, its hold test runs again on
   ``hunting_check_plants`` search plants at half the full-plant step, and the
   limit-cycle penalty takes the larger amplitude (a coarse step under-reads hunting).
   It must then run the tracking test on ``screen_samples``
   more plants of the set (full plant) without diverging (the first-order certificate
   does not see the chain's modes, which high gains destabilise); its score is the median
   (``objective = "rms"``) or the worst (``"worst"``) rms tracking error, plus
   :data:`PENALTY_PER_N` per newton of limit-cycle amplitude above the threshold and the
   same per unit of relative excess over the voltage limit (in any of the three tests,
   sensor noise included: a fast DOB on a high-order P_n amplifies it) and the current
   limit; tau is searched no lower than 4 engine steps;
3. scipy's ``differential_evolution`` (seeded; global; the scenario's own gains are one
   of its first members) then Nelder-Mead (local) minimise the score;
4. the best design and the scenario's own Table 4 PI are confirmed on the scenario's full
   plant in all three tests of ``tsmdob compare``, at ``confirm_step_s`` (1 us);
5. the best candidates go through the verification gate (:mod:`tsmdob.design.gate`: the
   chain screen on the box's vertices, then all three tests on plants drawn apart from
   the search at a converged step); only a design that passes is written. The candidates
   are the search's result, then those that passed the divergence screen, then the
   rest, each at least ``gate_separation_dex`` decades from those before it in some
   tuned value (:func:`gate_candidates`).

The search on the reduced plant runs at ``design_step_s`` (10 us); the full-plant
re-scores and the divergence screen of step 2 run at ``full_step_s`` and the confirmation
at ``confirm_step_s`` (both 1 us). A 10 us step on the full plant under-reads the hunting
of high-gain designs: on 8 plants of the default set the tuned P+DOB of
``docs/designs/p_dob`` (found when the re-scores ran at 10 us) hunts at 7-76 mN at 0.5 us
but 5-8 mN at 10 us, and its rms tracking error is about twice the 10 us value (README,
"Controllers that work").
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..control.contract import capabilities_of
from ..outputs import staged
from ..params import validate as v
from ..plant import plant_model
from ..robust.certify import DESIGN_MODELS, Certificate
from ..sim.chain_stability import chain_screen
from ..sim.paths import reduced_coupling
from ..sweep.compare import COMPARE_DEFAULTS, compare_settings, evaluate_controller, noise_seed, uses_sampled_loop
from ..sweep.runner import scenario_and_options, sweep_spec
from ..sweep.sampling import draw_samples, sample_plant
from ..sweep.summary import finite_stats
from .gate import GATE_DEFAULTS, Verification, screen_plants, validate_gate, verification_plants, verify
from .objectives import OBJECTIVES, WEIGHT_DEFAULTS, objective_values, pareto_front, parse_weights, weighted

__all__ = ["Structure", "STRUCTURES", "DESIGN_DEFAULTS", "design", "DesignResult", "design_settings",
           "SearchProblem", "Search", "GatePlants", "run_gate", "confirm", "verified_front", "candidate_scenario",
           "certify_scenario", "UNCERTIFIED", "PENALTY_PER_N",
           "format_design", "write_design", "design_figures", "constraint_checks"]

#: Score of a candidate without a certificate, or whose run diverged.
UNCERTIFIED = 1.0e3
#: Penalty per newton of limit cycle above the threshold (and per unit of relative limit excess).
PENALTY_PER_N = 10.0


@dataclass(frozen=True)
class Structure:
    """A tunable controller structure: the registered controller ``controller``, its
    tunable ``[controller]`` fields with (lower, upper) bounds, whether it has a DOB (a Q
    with tau) and an integrator in the outer controller."""

    controller: str
    bounds: dict
    dob: bool
    integral: bool


_KP, _KI, _TAU = "proportional_gain_V_per_N", "integral_gain_V_per_Ns", "q_time_constant_s"
_KPF, _KPW, _KIW = ("force_to_speed_proportional_gain_rad_per_Ns", "speed_proportional_gain_Vs_per_rad",
                    "speed_integral_gain_V_per_rad")
_LQG_BOUNDS = {"lqg_integral_weight_per_N2s2": (1e3, 1e10), "lqg_voltage_weight_per_V2": (1e-6, 1.0),
               "lqg_process_noise_V": (1e-3, 10.0)}
#: Structures ``tsmdob design`` tunes (a key of this table is ``--structure``; its
#: :attr:`Structure.controller` is the registered controller it tunes).
STRUCTURES = {
    "pi": Structure("pi", {_KP: (1e-3, 3.0), _KI: (1e-1, 3e4)}, dob=False, integral=True),
    "pi_dob": Structure("pi_dob", {_KP: (1e-3, 3.0), _KI: (1e-1, 3e4), _TAU: (1e-5, 5e-2)}, dob=True,
                        integral=True),
    "p_dob": Structure("p_dob", {_KP: (1e-3, 3.0), _TAU: (1e-5, 5e-2)}, dob=True, integral=False),
    "pi_capstan_ff": Structure("pi_capstan_ff", {_KP: (1e-3, 3.0), _KI: (1e-1, 3e4)}, dob=False, integral=True),
    # the rig structures (they read the motor's encoder: the scenario needs [sampling] and
    # the dynamic coupling); the outer force loop is a P, the speed loop's PI integrates
    "cascade_pi": Structure("cascade_pi", {_KPF: (1e-2, 10.0), _KPW: (1.0, 1e3), _KIW: (1e2, 1e6)}, dob=False,
                            integral=True),
    "cascade_pi_dob": Structure("cascade_pi_dob", {_KPF: (1e-2, 10.0), _KPW: (1.0, 1e3), _KIW: (1e2, 1e6),
                                                   _TAU: (1e-4, 5e-2)}, dob=True, integral=True),
    "lqg": Structure("lqg", _LQG_BOUNDS, dob=False, integral=True),
    # lqg with the capstan's branch in its reference input (lqg_capstan_ff_fraction c,
    # tsmdob.control.lqg) tuned too; c on the log scale from 0.01 (a hundredth of the
    # branch's exponent) to 1 (the whole capstan model)
    "lqg_capstan": Structure("lqg", {**_LQG_BOUNDS, "lqg_capstan_ff_fraction": (1e-2, 1.0)}, dob=False,
                             integral=True),
}

#: The ``[design]`` table's keys and defaults.
DESIGN_DEFAULTS = {"objective": "worst", "model": "auto", "limit_cycle_N": 0.01, "voltage_limit_V": 24.0,
                   "current_limit_A": math.inf, "maxiter": 10, "popsize": 5, "local_maxfev": 30,
                   "design_step_s": 1e-5, "full_step_s": 1e-6, "confirm_step_s": 1e-6,
                   "screen_samples": 32, "hunting_check_plants": 2, "gate_separation_dex": 0.05, **GATE_DEFAULTS,
                   **WEIGHT_DEFAULTS, "pareto": False, "pareto_max": 6}


def controller_name(structure: str) -> str:
    """The registered controller a structure tunes (``lqg_capstan`` tunes ``lqg``); a name
    that is not a structure (``"pi"`` for Table 4's baseline) is a controller itself."""
    return STRUCTURES[structure].controller if structure in STRUCTURES else structure


def controller_of(scn):
    """The controller object of a candidate scenario (:func:`candidate_scenario`: one controller)."""
    return scn.controllers()[scn.controller_names[0]]


def candidate_scenario(scn, structure: str, values: dict):
    """The scenario with the controller of ``structure`` (:func:`controller_name`) as its
    only controller and the ``[controller]`` fields of ``values`` (names of
    :class:`tsmdob.params.Controller`)."""
    ctl = dataclasses.replace(scn.params.controller, **values)
    return dataclasses.replace(scn, params=scn.params.replace(controller=ctl),
                               controller=(controller_name(structure),))


def certify_scenario(scn, structure: str, model: str, margin: float) -> Certificate:
    """The certificate of the scenario's ``structure`` over its uncertainty set (widened by
    ``margin``) on the design ``model`` (:func:`tsmdob.scenario.analysis.controller_certificate`).
    A structure without a loop to certify is "not applicable" on every model:
    :func:`admitted` lets it through to the runs and the gate, and the report says so."""
    from ..scenario.analysis import controller_certificate

    cert = controller_certificate(scn, controller_of(scn), model, margin)
    if cert is None:
        return Certificate(False, model, {}, f"not applicable: {structure} has no loop to certify; the search's "
                           f"runs and the verification gate are its only checks", "not_applicable")
    return cert


def certificate_verdict(cert: Certificate) -> str:
    """The certificate in a few words: its status, then what it says (once)."""
    return cert.message if cert.message.startswith(cert.status) else f"{cert.status}: {cert.message}"


def admitted(cert: Certificate) -> bool:
    """Whether the search may score a candidate with this certificate: it holds; or the
    structure has none on this model (:func:`certify_scenario`, or "not applicable"); or,
    for a structure that reads the motor, the strictest test that does not refuse designs
    that work: its sampled check found every checked plant stable, or its loop is stable at
    every vertex of the physical box where the coefficient box's Edge Theorem (which holds
    more plants than the physical box) did not certify it. A force-only loop must be
    certified."""
    c = cert.conditions
    if cert.ok or cert.method == "not_applicable":
        return True
    if cert.method == "sampled_check":
        return bool(c.get("stable_on_checked_plants"))
    return bool(c.get("stable_at_physical_vertices", False))


@dataclass
class DesignResult:
    """The tuned design: its ``[controller]`` values, the scenario, the certificate, the
    fast-path score and metrics, the confirmation on the full plant (baseline and
    tuned) and the search's history."""

    structure: str
    values: dict
    scenario: object
    certificate: Certificate
    score: float
    confirmation: dict
    history: list
    settings: dict
    wall_time_s: float
    verification: Verification | None = None
    rejected: list = dataclasses.field(default_factory=list)
    pareto: list = dataclasses.field(default_factory=list)
    #: wall time of each step of :func:`design`, s: ``setup`` (settings and plants), ``search``,
    #: ``gate`` (the verification gate), ``confirmation`` and ``pareto`` (the front's gate runs)
    phases_s: dict = dataclasses.field(default_factory=dict)

    @property
    def verified(self) -> bool:
        """True when the design passed the verification gate (:mod:`tsmdob.design.gate`)."""
        return self.verification is not None and self.verification.passed

    def to_dict(self) -> dict:
        """The JSON form written to ``report.json`` (the history as a count)."""
        return {"structure": self.structure, "values": self.values, "certificate": self.certificate.to_dict(),
                "score": self.score, "confirmation": self.confirmation, "settings": self.settings,
                "evaluations": len(self.history), "wall_time_s": self.wall_time_s, "phases_s": self.phases_s,
                "verified": self.verified,
                "verification": None if self.verification is None else self.verification.to_dict(),
                "rejected": [{"values": vals, "verification": ver.to_dict()} for vals, ver in self.rejected],
                "pareto": self.pareto}


def _summary(ev: dict) -> dict:
    """Median and worst of the tests' metrics over the plants (NaN-free), and diverged runs."""
    out = {"diverged": int(sum(int(np.sum(ev[t][0] != 0)) for t in ev))}
    for test, (_, _, m) in ev.items():
        for k, a in m.items():
            median, _, worst = finite_stats(a)
            out[f"{test}.{k}.median"], out[f"{test}.{k}.worst"] = median, worst
    return out


def peak_voltage(summ: dict) -> float:
    """The largest |u| over the plants in any of the three tests (V)."""
    return max(summ[f"{test}.peak_voltage_V.worst"] for test in ("tracking", "disturbance", "noise"))


def _fast_coupling(scn) -> str:
    """The plant the search scores on first: the reduced model that stands for the
    scenario's (:func:`tsmdob.sim.paths.reduced_coupling`) where there is one and it takes
    the scenario's parameters, else the scenario's own plant."""
    try:
        reduced = reduced_coupling(scn.coupling)
        plant_model(scn.params, reduced)
    except ValueError:
        return scn.coupling
    return reduced


#: the keyword arguments of :func:`design` that override ``[design]`` keys of the same name
_OVERRIDES = ("objective", "model", "maxiter", "popsize", "local_maxfev", "screen_samples", "verify_samples",
              "verify_step_s", "pareto")


def design_settings(table: dict, overrides: dict, weights: str | None = None) -> tuple[dict, dict]:
    """The validated ``[design]`` settings: :data:`DESIGN_DEFAULTS`, then ``table`` (the
    scenario's ``[design]``), then the ``overrides`` that are not None; and the score's
    weights by test (``weights`` as ``"tracking=1,disturbance=0.5"``). Errors name the
    ``design.<key>``, its value and the rule."""
    d = {**DESIGN_DEFAULTS, **table, **{k: val for k, val in overrides.items() if val is not None}}
    d = validate_gate(d)
    w = parse_weights(weights, d)
    d.update({f"weight_{k}": x for k, x in w.items()})
    d["pareto"] = v.flag("design.pareto", d["pareto"])
    d["pareto_max"] = v.whole("design.pareto_max", d["pareto_max"], 1)
    v.choice("design.objective", d["objective"], ("rms", "worst"))
    v.choice("design.model", d["model"], (*DESIGN_MODELS, "auto"))
    for key in ("maxiter", "popsize", "local_maxfev", "screen_samples"):
        d[key] = v.whole(f"design.{key}", d[key], 1)
    d["hunting_check_plants"] = v.whole("design.hunting_check_plants", d["hunting_check_plants"], 0)
    d["gate_separation_dex"] = v.nonnegative("design.gate_separation_dex", d["gate_separation_dex"])
    for key in ("limit_cycle_N", "voltage_limit_V", "current_limit_A", "design_step_s", "full_step_s",
                "confirm_step_s"):
        d[key] = v.positive(f"design.{key}", d[key], allow_inf=key.endswith("limit_V") or key.endswith("limit_A"))
    return d, w


@dataclass(frozen=True)
class SearchProblem:
    """What the search scores a candidate against, fixed before it starts: the scenario
    and structure, the settings ``d`` and weights ``w``, the sweep spec of the search
    plants, the three tests' settings, the search plants, the divergence screen's plants
    (the scenario's plant and ``screen_samples`` more draws), the chain screen's plants,
    the fast-path coupling, the tuned fields with their log10 bounds and the noise seed.
    The chain screen's plants are the scenario's, the search plants and the gate's
    (:func:`~tsmdob.design.gate.screen_plants`: the box's vertices, 0.4 s a candidate for
    1024), so a candidate the gate's chain screen would refuse is never simulated."""

    scn: object
    structure: str
    d: dict
    w: dict
    spec: dict
    settings: dict
    plants: list
    screen: list
    chain_plants: list
    fast: str
    names: list
    lo: np.ndarray
    hi: np.ndarray
    nseed: int

    @classmethod
    def build(cls, scn, opts: dict, compare_table: dict, structure: str, d: dict, w: dict, samples: int, seed: int,
              margin) -> SearchProblem:
        """Draw the plants and fix the bounds; refuses a structure that would tune a field
        its controller does not declare tunable."""
        base = candidate_scenario(scn, structure, {})
        # a structure the continuous engine cannot run needs [sampling]: said here, before any work
        # (inside the search the error reached the user through scipy's differential_evolution)
        uses_sampled_loop(base, controller_of(base))
        names = list(STRUCTURES[structure].bounds)
        tunable = capabilities_of(controller_of(base)).tunable  # the controller says what may be tuned
        if set(names) - set(tunable):
            raise ValueError(f"design.structure {structure!r} would tune {sorted(set(names) - set(tunable))}, "
                             f"which its controller does not declare tunable (its tunable parameters: "
                             f"{', '.join(tunable)})")
        sampled = scn.sampling is not None  # the sampled-data loop runs at fixed steps
        spec = sweep_spec(base, opts, samples, seed, margin=margin, sampled=sampled,
                          default_engine="fixed" if sampled else "adaptive")
        plants = [sample_plant(scn.params, vals) for _, vals, _ in draw_samples(spec, range(spec["samples"]))]
        # the divergence screen: more draws from the same set, on which every new best must
        # run the tracking test on the full plant without diverging (the first-order
        # certificate does not see the chain's modes, which high gains can destabilise)
        screen_spec = {**spec, "seed": spec["seed"] + 1, "samples": d["screen_samples"]}
        screen = [scn.params, *(sample_plant(scn.params, vals) for _, vals, _ in
                                draw_samples(screen_spec, range(d["screen_samples"])))]
        bounds = dict(STRUCTURES[structure].bounds)
        if _TAU in bounds:  # the engine must resolve the Q-filter: tau >= 4 steps of the search and the confirmation
            t_min = 4.0 * max(d["design_step_s"], d["confirm_step_s"])
            bounds[_TAU] = (max(bounds[_TAU][0], t_min), bounds[_TAU][1])
        vertices, _ = screen_plants(scn, scn.uncertainty_set(spec["margin"]), [])  # [] where the box has too many
        return cls(scn, structure, d, w, spec, compare_settings(compare_table, scn), plants, screen,
                   [scn.params, *plants, *vertices], _fast_coupling(scn), names,
                   np.log10([bounds[n][0] for n in names]), np.log10([bounds[n][1] for n in names]), noise_seed(spec))

    @property
    def statistic(self) -> str:
        """The statistic over the plants the objective reads: ``"median"`` or ``"worst"``."""
        return "median" if self.d["objective"] == "rms" else "worst"

    def describe(self) -> str:
        """The line ``design`` prints before the search."""
        d, scn = self.d, self.scn
        return (f"design: {self.structure} on {len(self.plants)} plants of the uncertainty set (margin "
                f"{self.spec['margin']}), objective {d['objective']} rms error, certificate on the {d['model']} "
                f"model; search on the {self.fast} plant at {d['design_step_s']:g} s, re-scores of new bests and "
                f"the divergence screen on the {scn.coupling} plant at {d['full_step_s']:g} s, confirmation on it "
                f"at {d['confirm_step_s']:g} s")

    def values_at(self, x) -> dict:
        """The ``[controller]`` values at the search point x (log10 of each)."""
        return {n: float(10.0 ** xi) for n, xi in zip(self.names, x, strict=True)}

    def candidate(self, values: dict):
        """The scenario with the structure's controller at ``values``."""
        return candidate_scenario(self.scn, self.structure, values)

    def start(self) -> np.ndarray:
        """The search's first member: the scenario's own gains (clipped to the bounds), so
        the design is never worse than them."""
        ctl = self.scn.params.controller
        return np.clip(np.log10([max(getattr(ctl, n), 10.0 ** self.lo[k]) for k, n in enumerate(self.names)]),
                       self.lo, self.hi)

    def evaluate(self, cand, coupling: str, step: float) -> tuple[float, dict]:
        """(score, summary) of a candidate in the three tests on the search plants, on the
        ``coupling`` plant at ``step``: the weighted objective plus the penalties
        (:data:`UNCERTIFIED` if any run diverged)."""
        d = self.d
        ev = evaluate_controller(cand, controller_of(cand), self.plants, self.settings,
                                 engine={"coupling": coupling, "step_s": step}, noise_seed=self.nseed)
        summ = _summary(ev)
        if summ["diverged"]:
            return UNCERTIFIED, summ
        J = weighted(objective_values(summ, self.statistic), self.w)
        J += PENALTY_PER_N * max(0.0, summ["disturbance.limit_cycle_amplitude_N.worst"] - d["limit_cycle_N"])
        J += PENALTY_PER_N * max(0.0, peak_voltage(summ) / d["voltage_limit_V"] - 1.0)
        J += PENALTY_PER_N * max(0.0, summ["tracking.peak_current_A.worst"] / d["current_limit_A"] - 1.0)
        return J, summ

    def hunting_at_half_step(self, cand) -> float:
        """The worst hold limit cycle (N) of the first ``hunting_check_plants`` search plants
        at half of ``full_step_s`` on the full plant (inf if a run diverged; NaN with no
        plants to check): a step too coarse under-reads a high-gain design's hunting by up
        to 10x, and the gate judges it at a converged step."""
        k = min(self.d["hunting_check_plants"], len(self.plants))
        if k == 0:
            return math.nan
        ev = evaluate_controller(cand, controller_of(cand), self.plants[:k], self.settings,
                                 engine={"coupling": self.scn.coupling, "step_s": self.d["full_step_s"] / 2.0},
                                 noise_seed=self.nseed, tests=("disturbance",))
        status, _, m = ev["disturbance"]
        return math.inf if np.any(status != 0) else float(np.max(m["limit_cycle_amplitude_N"]))

    def rescore_hunting(self, J: float, summ: dict, lc_fine: float) -> float:
        """The score ``J`` with the limit-cycle penalty taken at the larger of the summary's
        worst hold limit cycle and ``lc_fine`` (:meth:`hunting_at_half_step`);
        :data:`UNCERTIFIED` if the finer runs diverged."""
        if not math.isfinite(lc_fine):
            return UNCERTIFIED if lc_fine == math.inf else J
        lc, limit = summ["disturbance.limit_cycle_amplitude_N.worst"], self.d["limit_cycle_N"]
        return J + PENALTY_PER_N * (max(0.0, lc_fine - limit) - max(0.0, lc - limit)) if lc_fine > lc else J

    def screen_diverged(self, cand) -> int:
        """How many of the divergence screen's plants diverge in the tracking test (full plant)."""
        ev = evaluate_controller(cand, controller_of(cand), self.screen, self.settings,
                                 engine={"coupling": self.scn.coupling, "step_s": self.d["full_step_s"]},
                                 noise_seed=self.nseed, tests=("tracking",))
        return int(np.sum(ev["tracking"][0] != 0))

    def chain(self, cand) -> dict | None:
        """The chain screen of a candidate on :attr:`chain_plants` (None when
        ``chain_screen = "none"``): a gain that destabilises the tendon's modes is
        rejected before any simulation (:mod:`tsmdob.sim.chain_stability`)."""
        if self.d["chain_screen"] == "none" or not capabilities_of(controller_of(cand)).continuous:
            return None  # the screen closes the chain with the controller's continuous y -> u block
        return chain_screen(self.chain_plants, controller_of(cand), chain=self.d["chain_screen"],
                            coupling=self.scn.coupling, operating_point_N=self.settings["hold_N"],
                            nominal=cand.nominal, growth_limit_per_s=self.d["chain_growth_limit_per_s"])


class Search:
    """The search's record, kept on the object rather than in closures: every scored
    candidate (:attr:`history`, in order), the scores by search point (:attr:`scores`)
    and the best score confirmed on the full plant so far (:attr:`best_full`), which a
    new best on the fast path must beat to be re-scored."""

    def __init__(self, problem: SearchProblem, progress="stderr"):
        self.problem = problem
        self.progress = progress
        self.history: list = []
        self.scores: dict = {}
        self.best_full = math.inf

    def score(self, x) -> float:
        """The score at search point x (see the module docstring, step 2); scored once per point."""
        key = tuple(np.round(np.asarray(x, float), 12))
        if key not in self.scores:
            self.scores[key] = self._score(self.problem.values_at(x))
        return self.scores[key]

    def _score(self, vals: dict) -> float:
        pb = self.problem
        full = pb.scn.coupling
        cand = pb.candidate(vals)
        cert = certify_scenario(cand, pb.structure, pb.d["model"], pb.spec["margin"])
        chain = pb.chain(cand) if admitted(cert) else None
        J, summ, path, screened, lc_fine = UNCERTIFIED, {}, None, None, None
        if admitted(cert) and (chain is None or chain["ok"]):
            J, summ = pb.evaluate(cand, pb.fast, pb.d["design_step_s"])
            path = pb.fast
            if path != full and J < self.best_full:
                # a new best on the fast path is scored again on the full plant: the reduced
                # plant misses the chain's dynamics, which matter at high gains
                J, summ = pb.evaluate(cand, full, pb.d["full_step_s"])
                path = full
            if path == full and J < self.best_full:
                # and its hunting again at half the step, where a coarse step under-reads it
                lc_fine = pb.hunting_at_half_step(cand)
                J = pb.rescore_hunting(J, summ, lc_fine)
            if path == full and J < self.best_full:
                screened = pb.screen_diverged(cand)
                if screened:
                    J = UNCERTIFIED
                else:
                    self.best_full = J
        self.history.append({"values": vals, "certified": cert.ok, "screen_diverged": screened, "score": J,
                             "scored_on": path,
                             "chain_growth_per_s": None if chain is None else chain["worst_growth_per_s"],
                             "limit_cycle_half_step_N": lc_fine, **summ})
        return J

    def report_progress(self, xk, convergence=None):
        """differential_evolution's callback: one progress line."""
        best = min(h["score"] for h in self.history)
        stream = sys.stderr if self.progress == "stderr" else self.progress  # looked up now, not at import
        if stream is not None:
            stream.write(f"  {len(self.history)} evaluations, best score {best:.5g}\n")
            stream.flush()

    def run(self, seed: int) -> tuple[dict, float]:
        """Differential evolution (seeded, from :meth:`SearchProblem.start`), then
        Nelder-Mead from its result: the best values (within the bounds) and their score."""
        from scipy.optimize import differential_evolution, minimize

        pb, d = self.problem, self.problem.d
        de = differential_evolution(self.score, list(zip(pb.lo, pb.hi, strict=True)), seed=seed,
                                    maxiter=d["maxiter"], popsize=d["popsize"], polish=False,
                                    init="latinhypercube", tol=1e-3, callback=self.report_progress, x0=pb.start())
        loc = minimize(self.score, de.x, method="Nelder-Mead",
                       options={"maxfev": d["local_maxfev"], "xatol": 1e-3, "fatol": 1e-6})
        x_best = loc.x if loc.fun <= de.fun else de.x
        x_best = np.clip(x_best, pb.lo, pb.hi)  # the search's bounds hold for the local step too
        return pb.values_at(x_best), self.score(x_best)

    def score_of(self, vals: dict) -> float:
        """The score the search gave ``vals`` (scored now if it never did)."""
        J = next((h["score"] for h in self.history if h["values"] == vals), None)
        return self.score(np.log10([vals[n] for n in self.problem.names])) if J is None else J


@dataclass(frozen=True)
class GatePlants:
    """The verification gate's plants (drawn apart from the search), their sampled values,
    its chain screen on the box's vertices, and the limits it checks."""

    plants: list
    values: list
    chain: object
    limits: dict

    @classmethod
    def build(cls, problem: SearchProblem) -> GatePlants:
        """The gate's plants for ``problem`` (``verify_samples`` draws apart from the search)."""
        scn, d = problem.scn, problem.d
        vplants, vvalues = verification_plants(scn, problem.spec, d["verify_samples"])
        vchain = screen_plants(scn, scn.uncertainty_set(problem.spec["margin"]), vplants)
        return cls(vplants, vvalues, vchain, {k: d[k] for k in ("limit_cycle_N", "voltage_limit_V",
                                                               "current_limit_A")})

    def verify(self, problem: SearchProblem, vals: dict) -> Verification:
        """The gate's verdict on the structure at ``vals``."""
        return verify(problem.candidate(vals), controller_name(problem.structure), self.plants, self.values,
                      problem.settings, self.limits, problem.d, problem.nseed, _summary, self.chain)


def decades_apart(x, values: dict) -> float:
    """The largest difference, in decades, between the log10 search point ``x`` and the
    tuned ``values`` (the gate's separation of candidates)."""
    return float(np.max(np.abs(np.asarray(x, float) - np.log10(list(values.values())))))


def start_fallback(problem: SearchProblem, candidates: list, history: list) -> dict | None:
    """The scenario's own gains (the search's start, clipped to the bounds) as the gate's
    last candidate, with ``gate_start``: when every searched candidate fails, the design is
    still never worse than what it was given, if that passes. None when ``gate_start`` is
    off, when the start is one of ``candidates`` already (within ``gate_separation_dex``),
    or when the search found it uncertified or diverging."""
    if not problem.d["gate_start"]:
        return None
    x0 = problem.start()
    sep = max(problem.d["gate_separation_dex"], 1e-9)
    if any(decades_apart(x0, c) <= sep for c in candidates):
        return None
    scored = [h for h in history if decades_apart(x0, h["values"]) <= 1e-9]
    if not scored or scored[0]["score"] >= UNCERTIFIED:
        return None
    return problem.values_at(x0)


def run_gate(problem: SearchProblem, gate: GatePlants, best: dict, history: list, echo) -> tuple:
    """The gate on the best candidates (:func:`gate_candidates`, best first, then
    :func:`start_fallback`): (values, verification, rejected, fallback) of the first that
    passes, or of the best with its failing verification when none does (then ``rejected``
    holds the others); ``fallback`` is True when the design that passed is the start tried
    after every searched candidate failed."""
    rejected = []
    cands = gate_candidates(best, history, problem.d["gate_candidates"], problem.d["gate_separation_dex"])
    start = start_fallback(problem, cands, history)
    for vals in cands + ([start] if start is not None else []):
        what = "the scenario's own gains (the search's start)" if vals is start else "candidate"
        echo(f"gate: verifying {what} {', '.join(f'{k} = {val:.5g}' for k, val in vals.items())} on "
             f"{len(gate.plants)} plants (full {problem.scn.coupling} plant, step from "
             f"{problem.d['verify_step_s']:g} s, converged by halving)")
        ver = gate.verify(problem, vals)
        echo(ver.message())
        if ver.passed:
            return vals, ver, rejected, vals is start
        rejected.append((vals, ver))
    (vals, ver), rejected = rejected[0], rejected[1:]  # none passed: the best candidate, reported as failing
    return vals, ver, rejected, False


def confirm(problem: SearchProblem, tuned) -> dict:
    """Table 4's PI (the scenario's gains) and the ``tuned`` scenario in the three tests on
    the search plants, full plant at ``confirm_step_s``: their summaries by label."""
    confirmation = {}
    pi_base = candidate_scenario(problem.scn, "pi", {})
    for label, sc in (("table4_pi", pi_base), ("tuned", tuned)):
        ev = evaluate_controller(sc, controller_of(sc), problem.plants, problem.settings,
                                 engine={"coupling": sc.coupling, "step_s": problem.d["confirm_step_s"]},
                                 noise_seed=problem.nseed)
        confirmation[label] = _summary(ev)
    return confirmation


def verified_front(problem: SearchProblem, gate: GatePlants, history: list, echo) -> list:
    """With ``pareto``, the search's Pareto front (:func:`pareto_designs`), each member
    through the gate; else []."""
    d = problem.d
    front = pareto_designs(history, problem.scn.coupling, problem.statistic, d["pareto_max"]) if d["pareto"] else []
    for member in front:
        ver = gate.verify(problem, member["values"])
        member.update(verified=ver.passed, verification=ver.short() if not ver.passed else "passed",
                      **{f"verified_{k}": (x if ver.passed else math.nan) for k, x in
                         (objective_values(ver.summary, problem.statistic).items() if ver.summary else {})})
        echo(f"pareto: {', '.join(f'{k} = {x:.5g}' for k, x in member['values'].items())}: {ver.message(3)}")
    return front


class Stopwatch:
    """Wall time by phase, s: :meth:`lap` books the time since the previous lap (or the start)."""

    def __init__(self, start: float):
        self.phases: dict = {}
        self._last = start

    def lap(self, name: str) -> None:
        """Book the wall time since the previous lap as the phase ``name``."""
        now = time.perf_counter()
        self.phases[name] = now - self._last
        self._last = now


def design(config=None, structure: str = "p_dob", *, objective: str | None = None, samples: int = 16,
           seed: int = 0, model: str | None = None, out_dir=None, maxiter: int | None = None,
           popsize: int | None = None, local_maxfev: int | None = None, margin: float | None = None,
           screen_samples: int | None = None, verify_samples: int | None = None,
           verify_step_s: float | None = None, keep_failing: bool = False, weights: str | None = None,
           pareto: bool | None = None, echo=print, progress="stderr", overwrite: bool = False) -> DesignResult:
    """Tune ``structure`` (a key of :data:`STRUCTURES`) for the scenario ``config`` (a file
    with optional ``[sweep]``, ``[compare]`` and ``[design]`` tables, a Scenario, or None
    for the paper's) over ``samples`` plants of its uncertainty set. With ``out_dir``,
    writes ``tuned.toml`` (a scenario that ``tsmdob simulate`` runs), ``report.json`` and
    ``report.md`` there once the design is done (a folder holding another run's outputs is
    refused before any work unless ``overwrite``; :mod:`tsmdob.outputs`). ``out_dir`` may
    also be an open :class:`tsmdob.outputs.OutputFolder`. Same seed, same design.

    The best search candidates (up to ``gate_candidates``, best score first) go through the
    verification gate (:mod:`tsmdob.design.gate`: ``verify_samples`` plants drawn apart from
    the search, all three tests on the full plant at a converged step); the first that
    passes is the result. When none passes, the result's ``verified`` is False and no
    ``tuned.toml`` is written (with ``keep_failing``, the best is written as
    ``unverified.toml``, labelled as failing). ``progress`` is a stream for the search's
    progress lines, ``"stderr"`` (the process's stderr when it writes) or None.

    The score weighs the tests' metrics (:mod:`tsmdob.design.objectives`: ``weights`` as
    ``"tracking=1,disturbance=0.5"`` over the table's ``weight_*`` keys; tracking alone by
    default). With ``pareto`` the designs the search scored on the full plant that no other
    beats in tracking, disturbance and noise at once (at most ``pareto_max``, best tracking
    first) also go through the gate, and ``pareto.csv`` and ``pareto.png`` are written.

    The steps, in order: :func:`design_settings`, :meth:`SearchProblem.build` (the
    plants), :meth:`Search.run` (the search), :func:`run_gate` (the verification gate),
    :func:`confirm` (Table 4's PI and the design on the full plant) and
    :func:`verified_front` (the Pareto front)."""
    t_start = time.perf_counter()
    v.choice("design.structure", structure, tuple(STRUCTURES))
    scn, opts, tables = scenario_and_options(config, {"compare": COMPARE_DEFAULTS, "design": DESIGN_DEFAULTS})
    overrides = dict(zip(_OVERRIDES, (objective, model, maxiter, popsize, local_maxfev, screen_samples,
                                      verify_samples, verify_step_s, pareto), strict=True))
    d, w = design_settings(tables["design"], overrides, weights)
    if d["model"] == "auto":  # a structure that reads the motor is certified on the model that has one
        force_only = capabilities_of(controller_of(candidate_scenario(scn, structure, {}))).force_only
        d["model"] = "first_order" if force_only else "dynamic"
    if out_dir is not None:  # checked before the work, written at its end (tsmdob.outputs)
        with staged(out_dir, option="out_dir", overwrite=overwrite, command="design") as out:
            res = design(config, structure, objective=objective, samples=samples, seed=seed, model=model,
                         maxiter=maxiter, popsize=popsize, local_maxfev=local_maxfev, margin=margin,
                         screen_samples=screen_samples, verify_samples=verify_samples, verify_step_s=verify_step_s,
                         keep_failing=keep_failing, weights=weights, pareto=pareto, echo=echo, progress=progress)
            write_design(res, out.path)
        return res

    watch = Stopwatch(t_start)
    problem = SearchProblem.build(scn, opts, tables["compare"], structure, d, w, samples, seed, margin)
    echo(problem.describe())
    watch.lap("setup")
    search = Search(problem, progress)
    best, J_best = search.run(seed)
    watch.lap("search")
    if J_best >= UNCERTIFIED:
        raise ValueError(f"design: no certified, non-diverging {structure} design was found within the bounds "
                         f"{STRUCTURES[structure].bounds} on the {d['model']} model; widen the search or choose "
                         f"another structure")
    echo(f"search: best score {J_best:.5g} after {len(search.history)} evaluations")

    gate = GatePlants.build(problem)
    vals, verification, rejected, fallback = run_gate(problem, gate, best, search.history, echo)
    watch.lap("gate")
    tuned = problem.candidate(vals)
    cert = certify_scenario(tuned, structure, d["model"], problem.spec["margin"])
    echo(f"{'best' if verification.passed else 'best (FAILED verification)'}: "
         f"{', '.join(f'{k} = {val:.5g}' for k, val in vals.items())}; certificate: {certificate_verdict(cert)}")
    confirmation = confirm(problem, tuned)
    watch.lap("confirmation")
    front = verified_front(problem, gate, search.history, echo)
    watch.lap("pareto")
    J_chosen = search.score_of(vals)
    settings = {**d, "samples": problem.spec["samples"], "seed": seed, "margin": problem.spec["margin"],
                "fast_coupling": problem.fast, "confirm_coupling": scn.coupling, "compare": problem.settings,
                "baseline_controller": scn.params.controller, "screen_plants": len(problem.screen),
                "screen_diverged": problem.screen_diverged(tuned), "keep_failing": bool(keep_failing),
                "gate_result": "start" if fallback else "search"}
    return DesignResult(structure, vals, tuned, cert, J_chosen, confirmation, search.history, settings,
                        time.perf_counter() - t_start, verification, rejected, front, watch.phases)


def pareto_designs(history: list, coupling: str, statistic: str, n: int) -> list[dict]:
    """The non-dominated designs of ``history`` in (tracking, disturbance, noise)
    (:func:`~tsmdob.design.objectives.pareto_front`), among those scored on the full
    ``coupling`` plant (all scored ones if fewer than two were), at most ``n``, best
    tracking first: dicts of values, the objectives and the path they were scored on."""
    scored = [h for h in history if h["score"] < UNCERTIFIED and "tracking.rms_error_N.worst" in h]
    full = [h for h in scored if h["scored_on"] == coupling]
    pool = full if len(full) >= 2 else scored
    keys = ("tracking", "disturbance", "noise")
    objs = [objective_values(h, statistic) for h in pool]
    idx = pareto_front([[o[k] for k in keys] for o in objs]) if pool else []
    members, seen = [], set()
    for i in sorted(idx, key=lambda i: objs[i]["tracking"]):
        key = tuple(np.round(list(pool[i]["values"].values()), 9))
        if key not in seen:
            seen.add(key)
            members.append({"values": pool[i]["values"], "scored_on": pool[i]["scored_on"],
                            **{k: objs[i][k] for k in OBJECTIVES}})
    return members[:n]


def gate_candidates(best: dict, history: list, n: int, separation_dex: float = 0.0) -> list[dict]:
    """The ``n`` designs the gate tries: the search's result, then the other certified,
    non-diverging candidates of ``history``: first those that passed the divergence screen
    on the full plant (``screen_diverged == 0``), by score, then the rest by score. Each
    differs from every one before it by at least ``separation_dex`` decades in some tuned
    value (a near-copy of a design the gate refused fails the same way)."""
    out = [best]

    def far(vals):
        x = np.log10(list(vals.values()))
        return all(decades_apart(x, o) > max(separation_dex, 1e-9) for o in out)

    scored = [h for h in history if h["score"] < UNCERTIFIED]
    for h in sorted(scored, key=lambda h: (h.get("screen_diverged") != 0, h["score"])):
        if len(out) < n and far(h["values"]):
            out.append(h["values"])
    return out


REPORT_ROWS = (("tracking.rms_error_N", "rms tracking error [N]"), ("tracking.max_error_N", "max error [N]"),
               ("disturbance.limit_cycle_amplitude_N", "limit cycle at the hold [N]"),
               ("disturbance.peak_deviation_N", "peak deviation after d [N]"),
               ("noise.voltage_noise_V", "voltage noise [V]"), ("tracking.peak_current_A", "peak current [A]"))


def format_design(res: DesignResult) -> str:
    """The report as Markdown: the tuned values, the certificate and the confirmation table."""
    c = res.confirmation
    verdict = [] if res.verification is None else ["", res.verification.message(), ""]
    if res.verification is not None and not res.verified:
        verdict.insert(1, "**This design FAILED the verification gate: do not put it on a rig.**")
    verdict += [f"rejected by the gate before it: {', '.join(f'{k} = {x:.5g}' for k, x in vals.items())} "
                f"({ver.short()})" for vals, ver in res.rejected]
    if res.settings.get("gate_result") == "start" and res.verified:
        verdict += ["", "No searched candidate passed the gate: these are the scenario's own gains (the search's "
                        "start, `gate_start`), which passed it."]
    lines = [f"# tsmdob design: {res.structure}", "",
             "tuned: " + ", ".join(f"{k} = {val:.5g}" for k, val in res.values.items()),
             *verdict,
             f"certificate ({res.certificate.model} model, whole box): {certificate_verdict(res.certificate)}",
             f"{res.settings['samples']} plants, seed {res.settings['seed']}; search on the "
             f"{res.settings['fast_coupling']} plant, confirmation on the {res.settings['confirm_coupling']} plant "
             f"at {res.settings['confirm_step_s']:g} s; {len(res.history)} evaluations, {res.wall_time_s:.0f} s"
             + (" (" + ", ".join(f"{k} {t:.0f} s" for k, t in res.phases_s.items()) + ")" if res.phases_s else ""),
             "",
             "| metric (median / worst over the plants) | Table 4 PI | tuned |", "|---|---|---|"]
    for key, head in REPORT_ROWS:
        cells = [f"{c[k][key + '.median']:.4g} / {c[k][key + '.worst']:.4g}" for k in ("table4_pi", "tuned")]
        lines.append(f"| {head} | " + " | ".join(cells) + " |")
    lines.append(f"| diverged runs | {c['table4_pi']['diverged']} | {c['tuned']['diverged']} |")
    ratio = c["tuned"]["tracking.rms_error_N.worst"] / c["table4_pi"]["tracking.rms_error_N.worst"]
    lines += ["", f"worst-case rms tracking error, tuned / Table 4 PI: {ratio:.3f}"]
    lines += [f"confirmed on the full plant: {msg}" for msg in constraint_checks(res)]
    lines.append(screen_line(res.settings))
    if res.pareto:
        names = list(res.values)
        lines += ["", "Pareto front of the search (scored on the search plants; each verified by the gate):", "",
                  "| " + " | ".join(names) + " | tracking [N] | disturbance [N] | noise [V] | gate |",
                  "|---" * (len(names) + 4) + "|"]
        for m in res.pareto:
            lines.append("| " + " | ".join(f"{m['values'][n]:.4g}" for n in names)
                         + f" | {m['tracking']:.4g} | {m['disturbance']:.4g} | {m['noise']:.4g} | "
                         + f"{m.get('verification', 'not verified')} |")
    return "\n".join(lines)


def screen_line(st: dict) -> str:
    """The report's line on the divergence screen: the scenario's own plant and
    ``screen_samples`` more draws (``screen_plants`` counts both)."""
    more = st.get("screen_samples", st["screen_plants"] - 1)
    return (f"divergence screen (tracking on the scenario's plant and {more} more plant{'s' if more != 1 else ''}, "
            f"full plant): {st['screen_diverged']} diverged")


def constraint_checks(res: DesignResult) -> list[str]:
    """The design's constraints as the confirmation on the full plant found them (the
    search screened them on the fast path): one line each, saying held or missed and by
    how much."""
    c, st = res.confirmation["tuned"], res.settings
    out = []
    for key, field, what in (("disturbance.limit_cycle_amplitude_N.worst", "limit_cycle_N", "limit cycle [N]"),
                             (None, "voltage_limit_V", "peak voltage in the three tests [V]"),
                             ("tracking.peak_current_A.worst", "current_limit_A", "peak current [A]")):
        val, limit = peak_voltage(c) if key is None else c[key], st[field]
        if math.isinf(limit):
            out.append(f"{what} {val:.4g}: no limit (design.{field} = inf)")
            continue
        out.append(f"{what} {val:.4g} {'<=' if val <= limit else '>'} {limit:.4g}: "
                   + ("held" if val <= limit else f"MISSED by {100 * (val / limit - 1):.2g} %"))
    if c["diverged"]:
        out.append(f"{c['diverged']} runs diverged")
    return out


def _jsonable(x):
    return dataclasses.asdict(x) if dataclasses.is_dataclass(x) else float(x)


def design_figures(res: DesignResult, out_dir=None) -> dict:
    """test -> figure of Table 4's PI against the tuned design on the scenario's own plant
    (full plant, the confirmation step), for the tracking and disturbance tests; saved as
    ``design_<test>.png`` in ``out_dir`` when given; with a Pareto front, also
    ``"pareto"`` (``pareto.png``)."""
    from ..control.registry import controller_label
    from ..plots.compare import compare_trace_figure
    from ..sweep.compare import trace_runs

    s = res.scenario
    pi_base = candidate_scenario(s, "pi", dataclasses.asdict(res.settings["baseline_controller"]))
    runs = {"Table 4 PI": (pi_base, pi_base.controllers()["pi"]),
            f"tuned {controller_label(controller_name(res.structure))}": (s, controller_of(s))}
    figs = {}
    engine = {"engine": "fixed", "step_s": res.settings["confirm_step_s"], "error_tol_N": None, "max_step_s": None}
    for test, results in trace_runs(runs, res.settings["compare"], engine=engine,
                                    tests=("tracking", "disturbance")).items():
        figs[test] = compare_trace_figure(results, test)
        if out_dir is not None:
            figs[test].savefig(Path(out_dir) / f"design_{test}.png", dpi=110)
    if res.pareto:
        from ..plots.pareto import pareto_figure

        figs["pareto"] = pareto_figure(res.pareto)
        if out_dir is not None:
            figs["pareto"].savefig(Path(out_dir) / "pareto.png", dpi=110)
    return figs


def write_design(res: DesignResult, out_dir) -> list[Path]:
    """report.json, report.md and, for a design that passed the verification gate,
    tuned.toml in ``out_dir`` (a folder that :func:`design` stages: :mod:`tsmdob.outputs`);
    a failing design is written only when its settings say ``keep_failing``, as
    ``unverified.toml`` with a header that says it failed."""
    from ..params.toml_io import dumps_toml
    from ..scenario import scenario_to_dict

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    texts = {"report.json": json.dumps(res.to_dict(), indent=1, default=_jsonable),
             "report.md": format_design(res) + "\n"}
    if res.pareto:
        names = list(res.values)
        cols = [*names, "scored_on", *OBJECTIVES, "verified", "verification"]
        rows = [",".join(cols)] + [",".join(str(m["values"][c]) if c in names else str(m.get(c, "")) for c in cols)
                                   for m in res.pareto]
        texts["pareto.csv"] = "\n".join(rows) + "\n"
    if res.verified or res.verification is None:
        texts["tuned.toml"] = dumps_toml(scenario_to_dict(res.scenario), header=(
            f"tsmdob design: tuned {res.structure} ({certificate_verdict(res.certificate)})"))
    elif res.settings.get("keep_failing"):
        texts["unverified.toml"] = dumps_toml(
            scenario_to_dict(res.scenario),
            header=f"tsmdob design: {res.structure} that FAILED the verification gate ({res.verification.short()}; "
                   "see report.md); kept for study with --keep-failing, not for a rig")
    paths = []
    for name, text in texts.items():
        (out_dir / name).write_text(text)
        paths.append(out_dir / name)
    return paths
