"""``tsmdob analyze`` for a scenario: Theorem 1's linear verdicts (:mod:`tsmdob.robust`)
and, beside them, what the nonlinear loop does (:mod:`tsmdob.sim.limit_cycle`)."""

from __future__ import annotations

from ..control.contract import capabilities_of, loop_of
from ..robust.analyze import AnalysisResult, analyze
from ..robust.certify import DESIGN_MODELS, Certificate, certify, coefficient_box, design_plant, motor_extras
from ..robust.structures import box_plants, certify_measurement_loop, not_applicable, sampled_check
from ..sim.limit_cycle import linear_stability, predict_limit_cycle
from .model import Scenario, paper_scenario

__all__ = ["analyze_scenario", "controller_certificate", "scenario_certificates", "SAMPLED_CHECK_DRAWS"]

#: random plants a sampled check draws beyond the box's vertices
SAMPLED_CHECK_DRAWS = 1000


def controller_certificate(s: Scenario, ctrl, model: str = "first_order",
                           margin: float | None = None) -> Certificate | None:
    """The certificate of a controller object over the scenario's uncertainty set (its
    ``[uncertainty]`` box, else plant and nominal widened by ``margin``, default the
    scenario's) on the design ``model``; None for a controller without a loop to certify
    (open loop, a feedforward alone, a controller of unknown structure).

    A force-only loop: :func:`tsmdob.robust.certify.certify` (Edge Theorem, or Theorem 1
    with a DOB). A controller that reads the motor (its ``loop(settings)``, with the
    scenario's ``[sampling]``): on the dynamic model, :func:`~tsmdob.robust.structures.certify_measurement_loop`
    for a continuous (equivalent) controller, with the scenario's drive (a current-mode
    drive's amplifier tuned on the scenario's plant, as the sampled loop tunes it), or
    :func:`~tsmdob.robust.structures.sampled_check` for a discrete one (the box's vertices and
    :data:`SAMPLED_CHECK_DRAWS` draws: "not certified: checked on N plants"); on the
    first-order models "not applicable"."""
    from ..control.discrete import SampledSettings

    settings = s.sampling or SampledSettings()
    caps = capabilities_of(ctrl)
    parts = loop_of(ctrl, settings)  # the controller says which loop it closes (None: nothing to certify)
    if parts is None:
        return None  # on every model (proximal_pi, proximal_cascade: the distal force is outside their loops)
    if not caps.force_only and model != "dynamic":
        return not_applicable(model, caps.measurements)

    margin = s.uncertainty_margin if margin is None else margin
    nominal = s.nominal or s.params
    extra = motor_extras(s.params, nominal, margin=margin)
    if not caps.force_only:
        phys = s.uncertainty_set(margin)
        if parts.discrete is not None:
            return sampled_check(parts, box_plants(phys, extra, SAMPLED_CHECK_DRAWS), drive=settings.drive)
        amp = None
        if settings.drive == "current":
            from ..control.amplifier import CurrentAmplifier

            amp = CurrentAmplifier(s.params.motor.inductance_H, s.params.motor.resistance_ohm,
                                   settings.current_loop_bandwidth_Hz, settings.current_loop_sample_time_s).gains
        return certify_measurement_loop(parts, phys, extra, s.design, drive=settings.drive, amplifier=amp)
    unc = coefficient_box(s.uncertainty_set(margin), model, extra)
    C, Q, Pn = parts
    return certify(C, unc, Pn if Pn is not None else design_plant(s.design, model), Q, model=model)


def scenario_certificates(s: Scenario, margin: float | None = None) -> dict:
    """controller name -> design model -> certificate dict, for the scenario's controllers
    on each of :data:`~tsmdob.robust.certify.DESIGN_MODELS`."""
    out = {}
    for name, ctrl in s.controllers().items():
        certs = {m: controller_certificate(s, ctrl, m, margin) for m in DESIGN_MODELS}
        if all(c is not None for c in certs.values()):
            out[name] = {m: c.to_dict() for m, c in certs.items()}
        elif any(c is not None for c in certs.values()):
            raise ValueError(f"controller {name!r} gives a loop on some design models only")
    return out


def analyze_scenario(s: Scenario | None = None, *, limit_cycle: bool = True) -> AnalysisResult:
    """The linear verdicts of :func:`~tsmdob.robust.analyze` for a scenario, with its nonlinear side.

    Parameters
    ----------
    s : Scenario, optional
        The scenario: its plant, design nominal and ``uncertainty_margin``, or its
        ``[uncertainty]`` box when it has one. Default: the paper's presets
        (:func:`paper_scenario`).
    limit_cycle : bool, default True
        Also predict the limit cycle of the scenario's DOB controller (or its first
        closed-loop controller) at the operating point (``[analysis] operating_point_N``,
        else the reference's value at the end of the run, N), and check the dynamic
        coupling's linear stability. This simulates and is the slow part.

    Returns
    -------
    AnalysisResult
        As :func:`~tsmdob.robust.analyze`, with ``nonlinear``: ``certificates`` (for each of
        the scenario's controllers with a loop to certify, its certificate over the whole box
        on each design model, :func:`scenario_certificates`) and, with ``limit_cycle``,
        ``limit_cycle``, ``limit_cycle_methods`` and ``dynamic_coupling_linear``.

    Raises
    ------
    SimulationError
        If a run of the limit-cycle prediction diverges.

    Examples
    --------
    >>> res = analyze_scenario(limit_cycle=False)
    >>> res["theorem1_applies"]
    True
    """
    res = analyze() if s is None else analyze(s.params, s.design, s.uncertainty_margin,
                                              physical=s.physical_uncertainty())
    s_eff = s or paper_scenario()
    res = res.with_nonlinear({"certificates": scenario_certificates(s_eff)})
    if not limit_cycle:
        return res
    s = s_eff
    # the prediction runs the continuous engine: controllers of the sampled loop only
    # (cascade_pi) are left out
    ctrls = {k: c for k, c in s.controllers().items() if k != "open_loop" and capabilities_of(c).continuous}
    if not ctrls:
        return res
    ctrl = ctrls.get("pi_dob", next(iter(ctrls.values())))
    op = s.operating_point_N if s.operating_point_N is not None else float(s.reference(s.duration_s))
    nonlinear = predict_limit_cycle(s.params, ctrl, op)
    nonlinear["limit_cycle"]["controller"] = ctrl.kind
    nonlinear["dynamic_coupling_linear"] = linear_stability(s.params, ctrl, "dynamic")
    return res.with_nonlinear({**res.nonlinear, **nonlinear})

