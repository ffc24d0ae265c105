"""robust.certify against closed forms: the design models are (17), (17) with L_s, and the
dynamic coupling's polynomials; the vertex box is the brute-force extremes over the physical
box's corners; a certificate's verdict is the Routh condition of a second-order
characteristic polynomial, or tau* = 1/2 of the hand-derived P loop of test_theorem1.py."""

import itertools
import math

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import QFilter, stretch_inductance_H
from tsmdob.robust import CoefficientUncertainty, PhysicalUncertainty
from tsmdob.robust.certify import (
    DESIGN_MODELS,
    Certificate,
    certify,
    coefficient_box,
    design_plant,
    model_polys,
    motor_extras,
    theorem1_conditions,
    vertex_box,
)
from tsmdob.robust.uncertainty import dynamic_model_polys, with_physical_values

REAL, NOM = tsmdob.load_preset("lee2025-real"), tsmdob.load_preset("lee2025-nominal")
S = np.array([0.5 + 3.0j, -2.0 + 40.0j, 900.0j])


def _beta0(p):
    """beta_0 = eta n_g rho_r K_t exp(-lambda) / (rho_l h), eq. (8)/(17)."""
    m, ln = p.motor, p.link
    return (m.efficiency * m.gear_ratio * ln.joint_pulley_radius_m * m.torque_constant_Nm_per_A
            * math.exp(-p.friction_exponent) / (ln.motor_pulley_radius_m * ln.contact_length_m))


def test_design_models_are_17_compliance_aware_and_dynamic():
    assert DESIGN_MODELS == ("first_order", "compliance_aware", "dynamic")
    N, D = model_polys(REAL, "first_order")
    np.testing.assert_allclose(N, [_beta0(REAL)], rtol=1e-12)
    np.testing.assert_allclose(D, [0.18e-3, 2.6], rtol=1e-12)  # L_a, R_a of Table 3 (real)
    N, D = model_polys(REAL, "compliance_aware")
    np.testing.assert_allclose(N, [_beta0(REAL)], rtol=1e-12)
    np.testing.assert_allclose(D, [0.18e-3 + stretch_inductance_H(REAL), 2.6], rtol=1e-12)
    for got, want in zip(model_polys(NOM, "dynamic"), dynamic_model_polys(NOM), strict=True):
        np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError) as err:
        model_polys(REAL, "second_order")
    assert str(err.value) == "design model must be one of first_order, compliance_aware, dynamic, got 'second_order'"
    for model in DESIGN_MODELS:
        N, D = model_polys(NOM, model)
        G = design_plant(NOM, model)
        for s in S:
            assert G(s) == pytest.approx(np.polyval(N, s) / np.polyval(D, s), rel=1e-12)


def test_motor_extras_span_the_presets_widened_by_the_margin():
    # Table 3: J = 2.18e-3 (real), 2e-3 (nominal) kg m^2; B = 1.5e-3, 1e-3 N m s/rad
    ex = motor_extras(REAL, NOM, margin=0.1)
    assert list(ex) == ["inertia_kg_m2", "damping_Nms_per_rad"]
    assert ex["inertia_kg_m2"] == pytest.approx((2e-3 * 0.9, 2.18e-3 * 1.1), rel=1e-12)
    assert ex["damping_Nms_per_rad"] == pytest.approx((1e-3 * 0.9, 1.5e-3 * 1.1), rel=1e-12)
    assert motor_extras(NOM, margin=0.0)["inertia_kg_m2"] == pytest.approx((2e-3, 2e-3), rel=1e-12)


def _brute_box(unc, extra, polys):
    names = list(unc.intervals) + list(extra)
    ranges = [unc.bounds(n) for n in unc.intervals] + [extra[n] for n in extra]
    got = [polys(with_physical_values(unc.base, dict(zip(names, c, strict=True))))
           for c in itertools.product(*ranges)]
    nums, dens = np.array([g[0] for g in got]), np.array([g[1] for g in got])
    return nums.min(0), nums.max(0), dens.min(0), dens.max(0)


def test_vertex_box_is_the_extremes_over_the_corners():
    unc = PhysicalUncertainty(NOM, {"resistance_ohm": (2.0, 3.0), "efficiency": (0.4, 0.6)})

    def polys(p):  # one coefficient rising in R, one falling in R, one in J, one in eta
        m = p.motor
        return np.array([m.efficiency]), np.array([m.inertia_kg_m2, -m.resistance_ohm, 2.0 * m.resistance_ohm])

    box = vertex_box(unc, {"inertia_kg_m2": (1e-3, 3e-3)}, polys, "toy")
    assert box.name == "toy"
    np.testing.assert_allclose(box.num_lower, [0.4]) and np.testing.assert_allclose(box.num_upper, [0.6])
    np.testing.assert_allclose(box.den_lower, [1e-3, -3.0, 4.0], rtol=1e-12)
    np.testing.assert_allclose(box.den_upper, [3e-3, -2.0, 6.0], rtol=1e-12)


def test_coefficient_boxes_of_each_model():
    names = ["resistance_ohm", "inductance_H", "coulomb_coefficient"]
    phys = PhysicalUncertainty.around(REAL, NOM, margin=0.1, names=names)
    first = coefficient_box(phys, "first_order")
    assert first == phys.coefficients()
    ca = coefficient_box(phys, "compliance_aware")
    assert ca.name == "compliance-aware first order"
    want = _brute_box(phys, {}, lambda p: model_polys(p, "compliance_aware"))
    for got, w in zip((ca.num_lower, ca.num_upper, ca.den_lower, ca.den_upper), want, strict=True):
        np.testing.assert_allclose(got, w, rtol=1e-12)
    assert ca.den_lower[0] > first.den_lower[0]  # L_s > 0 adds to alpha_1
    extra = motor_extras(REAL, NOM, margin=0.1)
    dyn = coefficient_box(phys, "dynamic", extra)
    assert dyn.name == "dynamic coupling, relative degree 3"
    want = _brute_box(phys, extra, dynamic_model_polys)
    for got, w in zip((dyn.num_lower, dyn.num_upper, dyn.den_lower, dyn.den_upper), want, strict=True):
        np.testing.assert_allclose(got, w, rtol=1e-12)
    # without motor intervals the motor keeps the base's values
    dyn0 = coefficient_box(phys, "dynamic")
    want = _brute_box(phys, {}, dynamic_model_polys)
    np.testing.assert_allclose(dyn0.den_upper, want[3], rtol=1e-12)
    with pytest.raises(ValueError) as err:
        coefficient_box(phys, "rigid")
    assert str(err.value) == "design model must be one of first_order, compliance_aware, dynamic, got 'rigid'"


def test_certificate_to_dict():
    cert = Certificate(False, "dynamic", {"a": True, "b": False}, "fails: b")
    d = cert.to_dict()
    assert d == {"ok": False, "status": "not certified", "model": "dynamic", "method": "",
                 "conditions": {"a": True, "b": False}, "message": "fails: b", "plants_checked": 0, "equivalent": "",
                 "largest_abs_z": None}  # no sampled check: no pole modulus (null in JSON, not NaN)
    d["conditions"]["a"] = False
    assert cert.conditions["a"] is True  # a copy


def test_a_certificate_says_what_kind_of_verdict_it_is():
    # the status a user reads: certified only for a test that certifies
    assert Certificate(True, "dynamic", {}, "all conditions hold", "edge_theorem").status == "certified"
    assert Certificate(False, "dynamic", {}, "x", "edge_theorem").status == "not certified"
    assert Certificate(False, "first_order", {}, "x", "not_applicable").status == "not applicable"
    checked = Certificate(False, "dynamic", {}, "x", "sampled_check", plants_checked=12)
    assert checked.status == "not certified: checked on 12 plants" and checked.to_dict()["plants_checked"] == 12
    radius = Certificate(False, "dynamic", {}, "x", "sampled_check", plants_checked=12, largest_abs_z=0.97)
    assert radius.to_dict()["largest_abs_z"] == 0.97  # a checked radius is kept; NaN (no check) is null
    # a sampled check or a model without the structure certifies nothing
    for method in ("sampled_check", "not_applicable"):
        with pytest.raises(ValueError, match=f"a {method} certifies nothing"):
            Certificate(True, "dynamic", {}, "x", method)
    with pytest.raises(ValueError, match="certificate.method must be one of .*got 'guess'"):
        Certificate(False, "dynamic", {}, "x", "guess")
    for method in ("edge_theorem", "theorem1", "edge_theorem+theorem1"):  # these may certify
        assert Certificate(True, "dynamic", {}, "x", method, equivalent="e").to_dict()["equivalent"] == "e"


def test_certify_without_dob_is_the_routh_condition():
    # P = b / (s + a0), b in [1, 2], a0 in [-3, 1]; C = kp + 1/s:
    # D D_C + N N_C = s^2 + (a0 + b kp) s + b, Hurwitz iff a0 + b kp > 0 (b > 0): worst a0 = -3, b = 1
    unc = CoefficientUncertainty((1.0,), (2.0,), (1.0, -3.0), (1.0, 1.0))
    Pn = control.tf([1.0], [1.0, 1.0])
    ok = certify(control.tf([3.5, 1.0], [1.0, 0.0]), unc, Pn)
    assert ok.ok and ok.model == "first_order" and ok.message == "all conditions hold"
    assert ok.conditions == {"nominal_stable": True, "robustly_stable": True}
    bad = certify(control.tf([2.5, 1.0], [1.0, 0.0]), unc, Pn, model="dynamic")
    assert not bad.ok and bad.model == "dynamic"
    assert bad.conditions == {"nominal_stable": True, "robustly_stable": False}
    assert bad.message == "fails: robustly_stable"
    # an unstable nominal loop: s^2 + (-10 + 3.5) s + 1
    both = certify(control.tf([3.5, 1.0], [1.0, 0.0]), unc, control.tf([1.0], [1.0, -10.0]))
    assert both.conditions == {"nominal_stable": False, "robustly_stable": True}
    assert both.message == "fails: nominal_stable" and not both.ok


def test_certify_without_dob_on_a_numerator_box():
    # P = (b1 s + b0) / (s^2 + 0.5 s + 2), C = 1: s^2 + (0.5 + b1) s + (2 + b0), Hurwitz iff
    # b1 > -0.5 and b0 > -2 at every plant of the box
    Pn, C = control.tf([1.0], [1.0, 0.5, 2.0]), control.tf([1.0], [1.0])
    def box(b1, b0):
        return CoefficientUncertainty((b1[0], b0[0]), (b1[1], b0[1]), (1.0, 0.5, 2.0), (1.0, 0.5, 2.0))
    assert certify(C, box((-0.4, 1.0), (-1.9, 0.0)), Pn).ok
    assert not certify(C, box((-0.6, 1.0), (0.0, 0.0)), Pn).ok
    assert not certify(C, box((0.0, 0.0), (-2.1, 0.0)), Pn).ok
    # a denominator box: s^2 + a1 s + 2 + 1 with a1 in [-0.1, 1]
    unc = CoefficientUncertainty((1.0,), (1.0,), (1.0, -0.1, 2.0), (1.0, 1.0, 2.0))
    assert not certify(C, unc, Pn).ok
    unc = CoefficientUncertainty((1.0,), (1.0,), (1.0, 0.1, -0.9), (1.0, 1.0, 2.0))
    assert certify(C, unc, Pn).ok


def test_certify_with_dob_at_either_side_of_tau_star():
    # the P loop of test_theorem1.py: P = 1/(s + a0), a0 in [-3, -2.5], P_n = 1/(s + 1), C = 1,
    # Q = 1/(tau s + 1); delta = tau s^2 + (1 + tau (1 + a0)) s + 2, Hurwitz iff tau < 1/2
    unc = CoefficientUncertainty((1.0,), (1.0,), (1.0, -3.0), (1.0, -2.5))
    Pn, C = control.tf([1.0], [1.0, 1.0]), control.tf([1.0], [1.0])
    keys = ["assumption1", "nominal_stable", "minimum_phase", "q_admissible", "fast_polynomial_stable",
            "robustly_stable"]
    good = certify(C, unc, Pn, QFilter.first_order(0.45))
    assert list(good.conditions) == keys and all(good.conditions.values())
    assert good.ok and good.message == "all conditions hold"
    bad = certify(C, unc, Pn, QFilter.first_order(0.55), model="compliance_aware")
    assert bad.conditions == dict.fromkeys(keys[:-1], True) | {"robustly_stable": False}
    assert not bad.ok and bad.message == "fails: robustly_stable" and bad.model == "compliance_aware"
    assert all(type(x) is bool for x in bad.conditions.values())
    # the same conditions under a prefix, as the rig structures' DOB part names them
    named = theorem1_conditions(unc, Pn, C, QFilter.first_order(0.55), prefix="dob_")
    assert named == {"dob_" + k: x for k, x in bad.conditions.items()}


def test_certify_with_an_inadmissible_q():
    # a relative-degree-2 plant box and a first-order Q: P_n^-1 Q is improper
    unc = CoefficientUncertainty((1.0,), (2.0,), (1.0, 3.0, 2.0), (1.0, 3.0, 2.0))
    Pn, C = control.tf([1.5], [1.0, 3.0, 2.0]), control.tf([1.0], [1.0])
    cert = certify(C, unc, Pn, QFilter.first_order(1e-3))
    assert cert.conditions["q_admissible"] is False and cert.conditions["robustly_stable"] is False
    # the other conditions hold: P_n C loop s^2 + 3 s + 3.5, constant numerator, p_f = s + g, g > 0
    assert cert.message == "fails: q_admissible, robustly_stable" and not cert.ok
    # with Q of the plant's relative degree every condition holds
    assert certify(C, unc, Pn, QFilter.binomial(2, 2, 1e-3)).ok
