"""``tsmdob analyze`` for a scenario: Theorem 1's linear verdicts (:mod:`tsmdob.robust`)
and, beside them, what the nonlinear loop does (:mod:`tsmdob.sim.limit_cycle`)."""

from __future__ import annotations

from ..robust.analyze import AnalysisResult, analyze
from ..sim.limit_cycle import linear_stability, predict_limit_cycle
from .model import Scenario, paper_scenario

__all__ = ["analyze_scenario"]


def analyze_scenario(s: Scenario | None = None, *, limit_cycle: bool = True) -> AnalysisResult:
    """The linear verdicts for the scenario's plant, nominal and margin, or its
    ``[uncertainty]`` box when it has one (without a scenario: the paper's presets), and,
    with ``limit_cycle``, the predicted limit cycle of its DOB controller (or its first
    closed-loop controller) at the operating point
    (``[analysis] operating_point_N``, else the reference's value at the end of the run)
    and the dynamic coupling's linear stability."""
    res = analyze() if s is None else analyze(s.params, s.design, s.uncertainty_margin,
                                              physical=s.physical_uncertainty())
    if not limit_cycle:
        return res
    s = s or paper_scenario()
    ctrls = {k: c for k, c in s.controllers().items() if k != "open_loop"}
    if not ctrls:
        return res
    ctrl = ctrls.get("pi_dob", next(iter(ctrls.values())))
    op = s.operating_point_N if s.operating_point_N is not None else float(s.reference(s.duration_s))
    nonlinear = predict_limit_cycle(s.params, ctrl, op)
    nonlinear["limit_cycle"]["controller"] = ctrl.kind
    nonlinear["dynamic_coupling_linear"] = linear_stability(s.params, ctrl, "dynamic")
    return res.with_nonlinear(nonlinear)

