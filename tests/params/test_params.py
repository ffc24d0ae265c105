"""Presets equal the paper's Tables 2-4; validation names field, value and rule;
TOML round-trips exactly and refuses unknown, mistyped and missing keys."""

import dataclasses
import math

import control
import pytest

import tsmdob
from tsmdob import capstan
from tsmdob.params import (
    ConfigError,
    Friction,
    Motor,
    SheathRoute,
    Tendon,
    dumps_toml,
    params_to_dict,
)

# (real, nominal) from Tables 2-4 of Lee (2025), typed in from the paper
TABLES = {
    ("tendon", "youngs_modulus_Pa"): (200e9, 200e9),
    ("tendon", "area_m2"): (1e-6, 1e-6),
    ("tendon", "length_m"): (0.2, 0.2),
    ("tendon", "segments"): (20, 20),
    ("tendon", "segment_mass_kg"): (8e-5, 8e-5),
    ("tendon", "segment_damping_Ns_per_m"): (8e-4, 8e-4),
    ("friction", "dahl_stiffness_per_m"): (2e7, 2e7),
    ("friction", "coulomb_coefficient"): (0.15, 0.18),
    ("link", "motor_pulley_radius_m"): (0.01, 0.01),
    ("link", "joint_pulley_radius_m"): (0.01, 0.01),
    ("link", "contact_length_m"): (0.05, 0.045),
    ("motor", "torque_constant_Nm_per_A"): (7.68e-3, 7e-3),
    ("motor", "back_emf_constant_Vs_per_rad"): (7.68e-3, 7e-3),
    ("motor", "resistance_ohm"): (2.6, 3.0),
    ("motor", "inductance_H"): (0.18e-3, 0.2e-3),
    ("motor", "gear_ratio"): (70, 70),
    ("motor", "efficiency"): (0.621, 0.5),
    ("motor", "inertia_kg_m2"): (2.18e-3, 2e-3),
    ("motor", "damping_Nms_per_rad"): (1.5e-3, 1e-3),
    ("controller", "proportional_gain_V_per_N"): (0.1, 0.1),
    ("controller", "integral_gain_V_per_Ns"): (1000.0, 1000.0),
    ("controller", "q_time_constant_s"): (0.001, 0.001),
}


@pytest.mark.parametrize("col,name", [(0, "lee2025-real"), (1, "lee2025-nominal")])
def test_presets_equal_tables(col, name):
    p = tsmdob.load_preset(name)
    for (group, field), vals in TABLES.items():
        # rel 1e-15: b = damping_Ns f / l is Table 2's 8e-4 to the last bit but one
        assert getattr(getattr(p, group), field) == pytest.approx(vals[col], rel=1e-15), (group, field)
    radius = (0.4 / math.pi, 0.1)[col]  # Table 2, r
    assert p.route.arcs[0].radius_m == radius
    # derived rows of Table 2: k = 2e7, T_pre = 2e5, lambda = 0.2356 / 0.36
    assert p.tendon.segment_stiffness_N_per_m == pytest.approx(2e7, rel=1e-12)
    assert p.tendon.segment_pretension_N == pytest.approx(2e5, rel=1e-12)
    assert p.friction_exponent == pytest.approx((0.2356, 0.36)[col], abs=5e-5)


def test_first_order_plant_matches_eq17():
    for name in tsmdob.preset_names():
        p = tsmdob.load_preset(name)
        m, k = p.motor, p.link
        lam = p.friction.coulomb_coefficient * p.tendon.length_m / p.route.arcs[0].radius_m
        beta0 = (m.efficiency * m.gear_ratio * k.joint_pulley_radius_m * m.torque_constant_Nm_per_A
                 * math.exp(-lam) / (k.motor_pulley_radius_m * k.contact_length_m))
        P = tsmdob.first_order_plant(p)
        c = tsmdob.first_order_coefficients(p)
        assert c.beta0 == pytest.approx(beta0, rel=1e-14)
        assert (c.alpha1, c.alpha0) == (m.inductance_H, m.resistance_ohm)
        assert control.dcgain(P) == pytest.approx(beta0 / m.resistance_ohm, rel=1e-12)
        assert control.poles(P)[0] == pytest.approx(-m.resistance_ohm / m.inductance_H)
    # EQUATIONS.md notes: real beta_0 about 5.28, nominal about 3.80
    assert tsmdob.load_preset("lee2025-real").beta0 == pytest.approx(5.28, abs=0.01)
    assert tsmdob.load_preset("lee2025-nominal").beta0 == pytest.approx(3.80, abs=0.01)


def test_stall_check():
    p = tsmdob.load_preset("lee2025-real")
    chk = capstan.stall_check(p, force_N=5.0)
    T_out = 5.0 * 0.05 / 0.01  # F_ext = rho_r T_out / h
    tau = 0.01 * math.exp(p.friction_exponent) * T_out / (0.621 * 70)
    assert chk.T_out_N == pytest.approx(T_out)
    assert chk.required_torque_Nm == pytest.approx(tau, rel=1e-12)
    assert chk.required_current_A == pytest.approx(tau / 7.68e-3)
    assert chk.ok is (tau <= p.motor.continuous_torque_Nm)
    assert capstan.stall_check(p, T_out_N=1000.0).ok is False
    with pytest.raises(ValueError, match="exactly one"):
        capstan.stall_check(p)


@pytest.mark.parametrize("build,match", [
    (lambda: dataclasses.replace(tsmdob.load_preset("lee2025-real").tendon, mass_kg=-0.003),
     r"tendon\.mass_kg must be > 0, got -0\.003"),
    (lambda: dataclasses.replace(tsmdob.load_preset("lee2025-real").tendon, segments=20.0),
     r"tendon\.segments must be a whole number, got 20\.0"),
    (lambda: dataclasses.replace(tsmdob.load_preset("lee2025-real").tendon, segments=1),
     r"tendon\.segments must be >= 2, got 1"),
    (lambda: dataclasses.replace(tsmdob.load_preset("lee2025-real").motor, efficiency=1.2),
     r"motor\.efficiency must be in \(0\.0, 1\.0\], got 1\.2"),
    (lambda: dataclasses.replace(tsmdob.load_preset("lee2025-real").motor, resistance_ohm=math.nan),
     r"motor\.resistance_ohm must be finite, got nan"),
    (lambda: dataclasses.replace(tsmdob.load_preset("lee2025-real").motor, inductance_H="1e-3"),
     r"motor\.inductance_H must be a real number, got '1e-3'"),
    (lambda: Friction(coulomb_coefficient=-0.1, dahl_stiffness_per_m=2e7),
     r"friction\.coulomb_coefficient must be >= 0, got -0\.1"),
    (lambda: SheathRoute(()), r"route\.arcs must hold at least one arc"),
    (lambda: SheathRoute.single_arc(0.2, 0.0), r"route\.arcs\[\]\.radius_m must be > 0, got 0\.0"),
    (lambda: tsmdob.load_preset("lee2025-real").replace(route=SheathRoute.single_arc(0.3, 0.1)),
     r"route length .* must equal tendon\.length_m .* got 0\.3 against 0\.2"),
    (lambda: tsmdob.load_preset("nope"), r"preset must be one of lee2025-real, lee2025-nominal"),
])
def test_validation_errors_name_field_value_rule(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_parameters_are_frozen():
    p = tsmdob.load_preset("lee2025-real")
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.motor.resistance_ohm = 1.0


def test_multi_arc_route_gives_segment_wraps():
    p = tsmdob.load_preset("lee2025-real")
    q = p.replace(route=SheathRoute(((0.05, 0.1), (0.15, 0.05))))
    assert q.route == SheathRoute((tsmdob.Arc(0.05, 0.1), tsmdob.Arc(0.15, 0.05)))
    phi = q.segment_wrap_rad
    assert phi.shape == (20,)
    assert phi[:5] == pytest.approx([0.01 / 0.1] * 5)
    assert phi[5:] == pytest.approx([0.01 / 0.05] * 15)
    assert phi.sum() == pytest.approx(q.route.wrap_rad)
    assert q.friction_exponent == pytest.approx(0.15 * (0.5 + 3.0))


@pytest.mark.parametrize("name", ["lee2025-real", "lee2025-nominal"])
def test_toml_round_trip_is_exact(tmp_path, name):
    p = tsmdob.load_preset(name)
    path = tsmdob.save_config(p, tmp_path / "p.toml")
    q = tsmdob.load_config(path)
    assert q == p
    assert params_to_dict(q) == params_to_dict(p)
    assert not list(tmp_path.glob("*.tmp"))


def _write(tmp_path, mutate):
    d = params_to_dict(tsmdob.load_preset("lee2025-real"))
    mutate(d)
    path = tmp_path / "bad.toml"
    path.write_text(dumps_toml(d))
    return path


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d["motor"].update(resistanc_ohm=2.0), r"bad\.toml: unknown key motor\.resistanc_ohm"),
    (lambda d: d["motor"].pop("resistance_ohm"), r"bad\.toml: missing key motor\.resistance_ohm"),
    (lambda d: d["tendon"].update(segments="20"), r"bad\.toml: tendon\.segments must be a whole"),
    (lambda d: d.pop("friction"), r"bad\.toml: missing section \[friction\]"),
    (lambda d: d.update(extra={"a": 1}), r"bad\.toml: unknown section \[extra\]"),
    (lambda d: d["route"]["arcs"][0].update(radius=1.0), r"unknown key route\.arcs\[0\]\.radius"),
    (lambda d: d["link"].update(contact_length_m=-1.0),
     r"bad\.toml: link\.contact_length_m must be > 0, got -1\.0"),
])
def test_bad_config_files_name_key_and_file(tmp_path, mutate, match):
    with pytest.raises(ConfigError, match=match):
        tsmdob.load_config(_write(tmp_path, mutate))


def test_config_errors_for_missing_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        tsmdob.load_config(tmp_path / "none.toml")
    bad = tmp_path / "x.toml"
    bad.write_text("[motor\n")
    with pytest.raises(ConfigError, match="x.toml: not valid TOML"):
        tsmdob.load_config(bad)


def test_groups_have_units_in_field_names():
    units = ("_Pa", "_m2", "_m", "_kg", "_per_m", "_N", "_Ns", "_ohm", "_H", "_Nm", "_A", "_rad",
             "_s", "_kg_m2")
    for cls in (Motor, Tendon, Friction):
        for f in dataclasses.fields(cls):
            assert f.name.endswith(units) or f.name in {
                "segments", "gear_ratio", "efficiency", "coulomb_coefficient", "static_coefficient", "model", "slack",
                "pretension_hold"}, f.name
