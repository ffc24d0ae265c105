"""The capstan fit of Appendix A on a pull-and-release run of the full stall plant
(T_0 = 20 N, not a preset). References are the closed forms evaluated on the truth's
parameters: lambda = mu l / r (A13), k_e (A20), xi_B (A15), and the truth's T_0 and E A."""

import math

import numpy as np
import pytest
from synthetic_logs import NOISE, noisy

from tsmdob.capstan import backlash_threshold, effective_stiffness
from tsmdob.identify import IdentificationError, LogError, RigLog, fit_capstan


@pytest.fixture(scope="module")
def fit(truth_pretensioned, pull_release_run):
    p = truth_pretensioned
    log = RigLog(noisy(pull_release_run, ["tension_in_N", "force_N", "proximal_displacement_m"], NOISE, seed=4))
    return fit_capstan(log, force_per_tension=p.link.force_per_tension, length_m=p.tendon.length_m,
                       wrap_rad=p.route.wrap_rad)


def test_lambda_and_mu_within_2_percent(fit, truth_pretensioned):
    p = truth_pretensioned
    assert fit.friction_exponent.value == pytest.approx(0.12 * 0.2 / (0.4 / math.pi), rel=0.02)
    assert fit.coulomb_coefficient.value == pytest.approx(0.12, rel=0.02)
    assert p.friction_exponent == pytest.approx(0.12 * 0.2 / (0.4 / math.pi), rel=1e-12)


def test_stiffness_pretension_and_backlash(fit, truth_pretensioned):
    t = truth_pretensioned.tendon
    lam = truth_pretensioned.friction_exponent
    assert fit.pretension_N.value == pytest.approx(20.0, rel=0.01)
    assert fit.effective_stiffness_N_per_m.value == pytest.approx(
        float(effective_stiffness(t.length_m, t.youngs_modulus_Pa, t.area_m2, lam)), rel=0.02)
    assert fit.axial_stiffness_N.value == pytest.approx(t.axial_stiffness_N, rel=0.02)
    # the 20-segment chain's backlash is about 5 % below the continuous tendon's (A15)
    assert fit.backlash_m.value == pytest.approx(float(backlash_threshold(20.0, t.length_m, t.youngs_modulus_Pa,
                                                                          t.area_m2, lam)), rel=0.10)


def test_motor_angle_and_tension_out_columns_give_the_same_fit(fit, truth_pretensioned, pull_release_run):
    """T_out logged directly, the displacement as the motor angle delta / rho_l."""
    p = truth_pretensioned
    cols = noisy(pull_release_run, ["tension_in_N", "tension_out_N", "proximal_displacement_m"], NOISE, seed=4)
    cols["motor_angle_rad"] = cols.pop("proximal_displacement_m") / p.link.motor_pulley_radius_m
    other = fit_capstan(RigLog(cols), motor_pulley_radius_m=p.link.motor_pulley_radius_m)
    assert other.friction_exponent.value == pytest.approx(fit.friction_exponent.value, rel=0.01)
    assert other.effective_stiffness_N_per_m.value == pytest.approx(fit.effective_stiffness_N_per_m.value, rel=0.01)
    assert other.coulomb_coefficient is None and other.axial_stiffness_N is None  # no route, no length given


def test_missing_and_unusable_columns(pull_release_run):
    cols = noisy(pull_release_run, ["tension_in_N", "proximal_displacement_m"], NOISE, seed=0)
    with pytest.raises(LogError, match="needs the column 'tension_out_N' or 'force_N', which is missing"):
        fit_capstan(RigLog(cols, source="pull.csv"))
    cols = noisy(pull_release_run, ["tension_in_N", "force_N"], NOISE, seed=0)
    with pytest.raises(IdentificationError, match="needs rho_r/h"):
        fit_capstan(RigLog(cols))
    # a release only: T_in never rises first
    t = np.arange(100) * 1e-3
    down = {"time_s": t, "tension_in_N": 30.0 - 0.2 * np.arange(100), "tension_out_N": 25.0 - 0.1 * np.arange(100)}
    with pytest.raises(IdentificationError, match="'tension_in_N' must rise first"):
        fit_capstan(RigLog(down))


def test_a_pull_that_never_moves_the_distal_end_is_refused(truth_pretensioned, pull_release_run):
    """Inside the backlash (T_in e^-lambda < T_0) the distal tension stays at T_0: lambda
    and k_e cannot be told; the fit must say so rather than return a number."""
    t = np.arange(200) * 1e-4
    T_in = 20.0 + 2.0 * np.sin(np.pi * t / t[-1])  # up to 22 N: 22 e^-0.1885 = 18.2 N < T_0 = 20 N
    rng = np.random.default_rng(0)
    log = RigLog({"time_s": t, "tension_in_N": T_in, "tension_out_N": 20.0 + rng.normal(0, 0.05, t.size),
                  "proximal_displacement_m": 1e-6 * (T_in - 20.0)}, source="weak.csv")
    with pytest.raises(IdentificationError, match="weak.csv"):
        fit_capstan(log)
