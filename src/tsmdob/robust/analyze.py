"""``tsmdob analyze``: Theorem 1 for the paper's design, decided over an uncertainty
set that holds both presets, for the stall (first-order) and the dynamic-coupling
(relative degree 3) models of the plant. It computes and returns data;
:func:`tsmdob.plots.analysis_plots` draws the figures."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..control import QFilter, compliance_aware_plant, first_order_plant, pi_controller
from ..control.loop import DOBLoop
from ..params.groups import TSMParams
from ..params.presets import load_preset
from .certify import coefficient_box, motor_extras
from .theorem1 import check_theorem1, design_q_filter, robustly_stable, tau_star
from .uncertainty import CoefficientUncertainty, PhysicalUncertainty, dynamic_model_polys

#: Relative margin added on each side of the box spanned by the real and nominal values.
DEFAULT_MARGIN = 0.1
TAU_SEARCH_MAX_S = 10.0


def _verdicts(unc, Pn, C, Q, tau):
    rep = check_theorem1(unc, Pn, C, Q)
    out = {
        "assumption1": rep.assumption1.ok,
        "assumption1_details": {"n": rep.assumption1.n, "nu": rep.assumption1.nu,
                                "leading_denominator": list(rep.assumption1.leading_denominator),
                                "leading_numerator": list(rep.assumption1.leading_numerator),
                                "failures": rep.assumption1.failures(),
                                "numerator_box": [list(unc.num_lower), list(unc.num_upper)],
                                "denominator_box": [list(unc.den_lower), list(unc.den_upper)]},
        "nominal_stable": rep.nominal_stable,
        "nominal_stable_details": {"poles": [[float(z.real), float(z.imag)] for z in rep.nominal_poles]},
        "minimum_phase": rep.minimum_phase,
        "minimum_phase_details": {"numerator_degree": rep.numerator_degree},
        "fast_polynomial_stable": rep.fast_polynomial_stable,
        "fast_polynomial_stable_details": {
            "gain_ratio_range": list(rep.gain_ratio_range),
            "q_relative_degree": Q.relative_degree, "q_admissible": rep.q_admissible,
            "q_message": rep.q_message,
            "p_f_roots_at_lower": [[float(z.real), float(z.imag)] for z in np.roots(rep.p_f_lower)],
            "p_f_roots_at_upper": [[float(z.real), float(z.imag)] for z in np.roots(rep.p_f_upper)]},
    }
    rs = robustly_stable(unc, Pn, C, Q, tau) if rep.q_admissible else None
    out["robustly_stable_at_tau"] = bool(rs.ok) if rs is not None else False
    det = {"tau_s": tau}
    if rs is not None:
        det["edges_tested"] = rs.edges_tested
        if not rs.ok:
            N, D = rs.counterexample.num[0][0], rs.counterexample.den[0][0]
            det["counterexample_plant"] = {"num": list(map(float, N)), "den": list(map(float, D))}
            det["counterexample_max_real_root"] = float(np.max(np.roots(rs.counterexample_delta).real))
    else:
        det["reason"] = rep.q_message
    out["robustly_stable_at_tau_details"] = det
    if rep.q_admissible:
        ts = tau_star(unc, Pn, C, Q, tau_max=TAU_SEARCH_MAX_S)
        out["tau_star_s"] = ts.tau_star_s
        out["tau_star_details"] = {"bracket_s": [ts.lower_s, ts.upper_s if ts.bounded else None],
                                   "rtol": ts.rtol, "bounded": ts.bounded,
                                   "search_max_s": TAU_SEARCH_MAX_S,
                                   "tau_inside": bool(tau <= ts.tau_star_s)}
    else:
        out["tau_star_s"] = None
        out["tau_star_details"] = {"reason": rep.q_message}
    out["theorem1_applies"] = rep.conditions_hold
    return out, rep


@dataclass(frozen=True)
class AnalysisResult:
    """What ``tsmdob analyze`` decided, and the objects it decided it on.

    ``verdicts`` is the JSON form (:meth:`to_dict`): for the paper's first-order model,
    each condition of Theorem 1 as a boolean with its numbers beside it, the
    uncertainty set, and the same under ``"dynamic_coupling"``. The other fields are
    what :func:`analysis_curves` computes the figures' curves from
    (:func:`tsmdob.plots.analysis_plots` draws them): the plants, the design (C, Q, P_n) and the
    coefficient box."""

    verdicts: dict
    real: TSMParams
    nominal: TSMParams
    margin: float
    C: control.TransferFunction
    Q: QFilter
    Pn: control.TransferFunction
    coefficients: CoefficientUncertainty
    #: the nonlinear side, added by the layer above (``tsmdob.scenario.analysis``):
    #: ``limit_cycle``, ``limit_cycle_methods``, ``dynamic_coupling_linear``
    nonlinear: dict | None = None

    def to_dict(self) -> dict:
        """The verdicts and the nonlinear results in one flat dict (JSON-ready)."""
        return {**self.verdicts, **(self.nonlinear or {})}

    def with_nonlinear(self, nonlinear: dict) -> AnalysisResult:
        """A copy with :attr:`nonlinear` set to ``nonlinear``."""
        import dataclasses

        return dataclasses.replace(self, nonlinear=dict(nonlinear))

    def __getitem__(self, key):
        return self.to_dict()[key]


def analyze(real: TSMParams | None = None, nominal: TSMParams | None = None,
            margin: float = DEFAULT_MARGIN, physical: PhysicalUncertainty | None = None) -> AnalysisResult:
    """Decide Theorem 1 for the nominal preset's PI (18) and Q of (20) over an uncertainty box.

    The box is spanned by ``real`` and ``nominal`` and widened by ``margin`` on each side, or
    is ``physical`` when given. The verdicts are reached for the first-order model (17), for
    the dynamic coupling (relative degree 3, also with an admissible relative-degree-3 Q)
    and for the compliance-aware first-order model.

    Parameters
    ----------
    real : TSMParams, optional
        The real plant. Default: the ``"lee2025-real"`` preset.
    nominal : TSMParams, optional
        The nominal plant of P_n (eq. (9)); its controller section gives k_P, k_I and tau.
        Default: the ``"lee2025-nominal"`` preset.
    margin : float, default 0.1
        Relative widening of the box on each side. With ``physical`` it only widens the
        motor's inertia and damping of the dynamic model.
    physical : PhysicalUncertainty, optional
        An explicit box of physical parameters (a scenario's ``[uncertainty]`` table, e.g. an
        identified box).

    Returns
    -------
    AnalysisResult
        ``verdicts`` (JSON-ready; also by key, e.g. ``res["theorem1_applies"]``): each
        condition of Theorem 1 as a boolean with its numbers in a ``*_details`` entry,
        ``robustly_stable_at_tau``, ``tau_star_s`` (s), ``uncertainty``, and the same under
        ``"dynamic_coupling"`` and ``"compliance_aware"``; plus the design (C, Q, P_n) and the
        coefficient box.

    Raises
    ------
    ValueError
        If an interval of the box is invalid (e.g. a non-positive physical parameter).

    Examples
    --------
    >>> res = analyze()  # Tables 2-4, margin 10 %
    >>> res["theorem1_applies"], res["robustly_stable_at_tau"]
    (True, True)
    >>> res["dynamic_coupling"]["theorem1_applies"]
    False
    """
    real = real or load_preset("lee2025-real")
    nominal = nominal or load_preset("lee2025-nominal")
    c = nominal.controller
    C = pi_controller(c.proportional_gain_V_per_N, c.integral_gain_V_per_Ns)
    tau = c.q_time_constant_s
    Q = QFilter.first_order(tau)
    phys = PhysicalUncertainty.around(real, nominal, margin=margin) if physical is None else physical
    Pn = first_order_plant(nominal)

    # the paper's model: first order (17)
    unc = phys.coefficients()
    res, _ = _verdicts(unc, Pn, C, Q, tau)
    res["uncertainty"] = {"margin": margin, "given": physical is not None, "physical": {n: [iv.lower, iv.upper]
                                                          for n, iv in phys.intervals.items()},
                          "contains_real": unc.contains(first_order_plant(real)),
                          "contains_nominal": unc.contains(Pn)}

    # dynamic coupling: relative degree 3
    dunc = coefficient_box(phys, "dynamic", motor_extras(real, nominal, margin=margin))
    Nn, Dn = dynamic_model_polys(nominal)
    Pn_dyn = control.tf(Nn, Dn)
    dyn, rep = _verdicts(dunc, Pn_dyn, C, Q, tau)
    # with the paper's Q (nu_q = 1) Theorem 1 cannot apply; try an admissible Q too
    gr = dunc.gain_ratio_bounds(Pn_dyn)
    Q3 = design_q_filter(3, gr, tau_s=tau)
    dyn3, _ = _verdicts(dunc, Pn_dyn, C, Q3, tau)
    dyn["with_relative_degree_3_q"] = {"q_numerator": list(Q3.numerator),
                                       "q_denominator": list(Q3.denominator), **dyn3}
    dyn["explanation"] = _explain_dynamic(dyn, dyn3, Pn_dyn, C)
    res["dynamic_coupling"] = dyn

    # the compliance-aware first-order model: alpha_1 + L_s (the stretch's back-EMF), with
    # P_n of the same form (a DOB with nominal_model = "compliance_aware")
    cunc = coefficient_box(phys, "compliance_aware")
    comp, _ = _verdicts(cunc, compliance_aware_plant(nominal), C, Q, tau)
    comp["alpha1_box_H"] = [cunc.den_lower[0], cunc.den_upper[0]]
    res["compliance_aware"] = comp
    return AnalysisResult(res, real, nominal, margin, C, Q, Pn, unc)


def _explain_dynamic(dyn, dyn3, Pn, C):
    poles = control.poles(control.feedback(Pn * C, 1))
    worst = poles[np.argmax(poles.real)]
    parts = ["The dynamic-coupling model has relative degree 3 (n = 3): motor inertia and "
             "tendon stiffness add two poles that the first-order model does not have."]
    if not dyn["fast_polynomial_stable_details"]["q_admissible"]:
        parts.append("Q of (20) has relative degree 1 < 3, so P_n^-1 Q is improper and Theorem 1 "
                     "does not apply to the paper's DOB.")
    if not dyn["nominal_stable"]:
        parts.append(f"Condition (1a) fails: Table 4's PI does not stabilise this nominal model; "
                     f"its closed loop has poles at {worst.real:.4g} +/- {abs(worst.imag):.4g}j rad/s. "
                     "No Q-filter can repair that, since Theorem 1 needs (1a).")
    if dyn3["fast_polynomial_stable"]:
        parts.append("A relative-degree-3 Q designed by the root-locus rule does make p_f Hurwitz over "
                     "the whole gain-ratio range (condition (2)).")
    return " ".join(parts)


def _mark(ok):
    return "PASS" if ok else "FAIL"


def _certificate_line(model: str, c: dict) -> str:
    """One design model's certificate: [PASS] certified, [FAIL] refused, [n/a] not applicable,
    [CHECKED] a sampled check (which certifies nothing, whatever it found)."""
    status = c.get("status", "certified" if c["ok"] else "not certified")
    if status == "not applicable":
        return f"[n/a] {model} (not applicable)"
    if status.startswith("not certified: checked on"):
        mark = "CHECKED" if c["conditions"].get("stable_on_checked_plants") else "FAIL"
        return f"[{mark}] {model} ({c['message']})"
    return f"[{_mark(c['ok'])}] {model} ({c['message']})"


def format_analysis(res) -> str:
    """The verdicts of :func:`analyze` (an AnalysisResult or its dict) as text."""
    res = res.to_dict() if isinstance(res, AnalysisResult) else res

    def block(title, r):
        lines = [title]
        a = r["assumption1_details"]
        lines.append(f"  [{_mark(r['assumption1'])}] Assumption 1: n = {a['n']}, nu = {a['nu']}, "
                     f"alpha_n in [{a['leading_denominator'][0]:.4g}, {a['leading_denominator'][1]:.4g}], "
                     f"beta_(n-nu) in [{a['leading_numerator'][0]:.4g}, {a['leading_numerator'][1]:.4g}]")
        poles = ", ".join(f"{p[0]:.4g}{p[1]:+.4g}j" for p in r["nominal_stable_details"]["poles"])
        lines.append(f"  [{_mark(r['nominal_stable'])}] (1a) nominal closed loop stable: poles {poles}")
        lines.append(f"  [{_mark(r['minimum_phase'])}] (1b) minimum phase over the set "
                     f"(numerator degree {r['minimum_phase_details']['numerator_degree']})")
        f = r["fast_polynomial_stable_details"]
        roots = ", ".join(f"{p[0]:.4g}{p[1]:+.4g}j" for p in f["p_f_roots_at_lower"] + f["p_f_roots_at_upper"])
        extra = f"; {f['q_message']}" if f["q_message"] else ""
        lines.append(f"  [{_mark(r['fast_polynomial_stable'])}] (2) p_f Hurwitz for lim P/P_n in "
                     f"[{f['gain_ratio_range'][0]:.4g}, {f['gain_ratio_range'][1]:.4g}]: p_f roots at the ends "
                     f"{roots}{extra}")
        d = r["robustly_stable_at_tau_details"]
        lines.append(f"  [{_mark(r['robustly_stable_at_tau'])}] delta(s; tau) Hurwitz over the whole box at "
                     f"tau = {d['tau_s']:.4g} s" + (f" ({d['edges_tested']} edges)" if "edges_tested" in d else "")
                     + (f"; counterexample {d['counterexample_plant']}" if "counterexample_plant" in d else ""))
        t = r["tau_star_details"]
        if r["tau_star_s"] is None:
            lines.append(f"  tau*: not defined ({t['reason']})")
        elif t["bounded"]:
            lines.append(f"  tau* = {r['tau_star_s']:.6g} s (bracket {t['bracket_s']}, rtol {t['rtol']}); "
                         f"tau = {d['tau_s']:.4g} s {'inside' if t['tau_inside'] else 'OUTSIDE'}")
        else:
            lines.append(f"  tau*: robustly stable for every tau tested up to {t['search_max_s']} s; "
                         f"tau = {d['tau_s']:.4g} s inside")
        return lines

    out = block("Paper's model (stall coupling, first order (17)), PI of Table 4, Q of (20):", res)
    u = res["uncertainty"]
    spanned = ("the scenario's [uncertainty] box" if u.get("given") else
               f"real and nominal values widened by {100 * u['margin']:.0f} %")
    out.append(f"  uncertainty: {spanned} "
               f"(contains real plant: {u['contains_real']}, nominal: {u['contains_nominal']})")
    d = res["dynamic_coupling"]
    out += block("Dynamic coupling (relative degree 3), same PI and Q:", d)
    out += block("Dynamic coupling with a relative-degree-3 Q (root-locus design):",
                 d["with_relative_degree_3_q"])
    out.append("  " + d["explanation"])
    if "compliance_aware" in res:
        c = res["compliance_aware"]
        out += block("Compliance-aware first-order model (alpha_1 + L_s, P_n of the same form):", c)
        out.append(f"  alpha_1 + L_s in [{c['alpha1_box_H'][0]:.4g}, {c['alpha1_box_H'][1]:.4g}] H")
    if res.get("certificates"):
        out.append("Each controller of the scenario over the whole box, per design model:")
        for name, per in res["certificates"].items():
            out.append(f"  {name}: " + "; ".join(_certificate_line(m, c) for m, c in per.items()))
            notes = {c["equivalent"] for c in per.values() if c.get("equivalent")}
            out += [f"    ({note})" for note in sorted(notes)]
    if "limit_cycle" in res:
        out += _limit_cycle_lines(res)
    return "\n".join(out)


def _limit_cycle_lines(res) -> list[str]:
    lc, methods = res["limit_cycle"], res["limit_cycle_methods"]
    out = [f"Nonlinear loop (segment plant with Dahl friction), operating point {lc['operating_point_N']:.4g} N:"]
    for name, p in methods.items():
        what = (f"limit cycle {p['amplitude_N']:.3g} N at {p['frequency_Hz']:.4g} Hz" if p["predicted"]
                else "no limit cycle")
        out.append(f"  {name:<20s} {what} ({p['detail']}; {p['wall_time_s']:.2f} s)")
    lin = res.get("dynamic_coupling_linear")
    if lin is not None:
        if lin["stable"]:
            out.append("  dynamic coupling, frictionless and linear: stable in closed loop")
        else:
            modes = ", ".join(f"{m['frequency_Hz']:.3g} Hz (growth {m['growth_rate_per_s']:.3g}/s)"
                              for m in lin["unstable_modes"])
            out.append(f"  dynamic coupling, frictionless and linear: UNSTABLE in closed loop at {modes}; "
                       "no limit-cycle question arises there")
    if lc["predicted"] and res.get("robustly_stable_at_tau"):
        out.append("  NOTE: the linear certificate above holds, but the loop hunts: Theorem 1 speaks about the "
                   "first-order family only, and the sheath's capstan hysteresis closes a limit cycle around it "
                   "(README, 'Why the DOB hunts').")
    return out


@dataclass(frozen=True)
class AnalysisCurves:
    """The curves the analysis figures show (:func:`analysis_curves`; drawn by
    :func:`tsmdob.plots.analysis_plots`).

    ``w`` (rad/s) and, per plant sampled from the coefficient box, ``S_dB`` and ``T_dB``
    (samples x len(w), 20 log10 abs(S_DOB) and abs(T_DOB)); ``taus`` (s) and, for the real and the
    nominal plant, ``roots[name]`` (the roots of delta(s; tau), len(taus) x degree, complex)."""

    w: np.ndarray
    S_dB: np.ndarray
    T_dB: np.ndarray
    taus: np.ndarray
    roots: dict
    tau_s: float
    samples: int


def analysis_curves(result: AnalysisResult, samples=30, seed=0) -> AnalysisCurves:
    """S_DOB and T_DOB over ``samples`` plants drawn (with ``seed``) from the result's
    coefficient box, and the roots of delta(s; tau) for tau from 1e-5 to 0.1 s for the real
    and the nominal plant."""
    C, Q, Pn, unc = result.C, result.Q, result.Pn, result.coefficients
    rng = np.random.default_rng(seed)
    w = np.logspace(0, 6, 400)
    S, T = [], []
    for coeffs in unc.sample(rng, samples):
        loop = DOBLoop(unc.plant(coeffs), Pn, C, Q)
        S.append(20 * np.log10(np.abs(loop.S_DOB(1j * w))))
        T.append(20 * np.log10(np.abs(loop.T_DOB(1j * w))))
    taus = np.geomspace(1e-5, 1e-1, 120)
    roots = {}
    for P, label in ((first_order_plant(result.real), "real"), (Pn, "nominal")):
        loop = DOBLoop(P, Pn, C, Q)
        roots[label] = np.array([np.roots(loop.delta(t)) for t in taus])
    return AnalysisCurves(w, np.array(S), np.array(T), taus, roots, Q.tau_s, samples)
