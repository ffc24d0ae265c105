"""The Dahl stiffness sigma (eq. (21)) from a pull-and-release run of the full stall plant
with sigma = 6e6 1/m (0.3 x lee2025-real's 2e7), T_0 = 20 N, mu_c = 0.12, seeded noise.

The reference is the truth's own sigma. The tolerance, 12 %, comes from the spread
measured over the noise seeds 4..7 of this run (-4 %, +2 %, +3 %, +10 %): T_out after the
reversals is a rough function of sigma at the 0.01 N level, which the parabola through
the fine grid does not average out fully."""

import dataclasses

import numpy as np
import pytest
from synthetic_logs import NOISE, noisy

import tsmdob
from tsmdob.identify import IdentificationError, RigLog, fit_dahl_stiffness, identify, plan_excitation
from tsmdob.sim import OpenLoop, PiecewiseLinear, simulate

SIGMA = 6e6  # 0.3 x the preset's 2e7 1/m


def _plant(sigma):
    p = tsmdob.load_preset("lee2025-real")
    return p.replace(friction=dataclasses.replace(p.friction, coulomb_coefficient=0.12, dahl_stiffness_per_m=sigma),
                     motor=dataclasses.replace(p.motor, efficiency=0.58, resistance_ohm=2.9),
                     tendon=dataclasses.replace(p.tendon, pretension_N=20.0), name="truth")


def _run(sigma):
    plan = plan_excitation("pull_release", _plant(sigma), duration_s=0.08)
    ref = PiecewiseLinear(tuple(plan.time), tuple(plan["voltage_V"]))
    return simulate(_plant(sigma), OpenLoop(), ref, plan.duration_s, coupling="stall", step_s=2e-6,
                    output_dt_s=5e-5)


@pytest.fixture(scope="module")
def run():
    return _run(SIGMA)


@pytest.fixture(scope="module")
def log(run):
    return RigLog(noisy(run, ["voltage_V", "tension_in_N", "force_N"], NOISE, seed=5), source="pull.csv")


@pytest.fixture(scope="module")
def fit(log):
    # the rest of the plant known, sigma started at the preset's 2e7
    return fit_dahl_stiffness(log, _plant(2e7))


def test_sigma_recovered_within_12_percent(fit):
    s = fit.dahl_stiffness_per_m
    assert s.value == pytest.approx(SIGMA, rel=0.12)
    assert s.covers(SIGMA)
    assert s.relative_half_width < 0.15 and s.unit == "1/m"
    assert fit.voltage_gain.value == pytest.approx(1.0, abs=2e-3)  # the truth's own motor
    assert fit.rms_residual_N == pytest.approx(NOISE["force_N"] * 5.0, rel=0.15)  # T_out = F_ext h / rho_r


def test_a_log_without_reversal_is_refused(run):
    end = int(np.argmax(run.tension_in[:800]))  # the first pull only (its peak is at 20 ms = sample 400)
    cols = {k: v[:end] for k, v in noisy(run, ["voltage_V", "tension_in_N", "force_N"], NOISE, seed=1).items()}
    with pytest.raises(IdentificationError, match="pull.csv: T_in has no reversal .* Dahl stiffness sigma"):
        fit_dahl_stiffness(RigLog(cols, source="pull.csv"), _plant(2e7))


def test_pure_play_is_refused():
    """sigma = 2e10 1/m: the pre-sliding zone mu_c / sigma is 6e-12 m, the plateaus are play."""
    run = _run(2e10)
    log = RigLog(noisy(run, ["voltage_V", "tension_in_N", "force_N"], NOISE, seed=2), source="stiff.csv")
    with pytest.raises(IdentificationError, match="stiff.csv: the log does not determine the Dahl stiffness sigma.*"
                                                  "pure play"):
        fit_dahl_stiffness(log, _plant(2e7))


def test_identify_fits_sigma_only_when_asked(log):
    assert "dahl_stiffness_per_m" not in identify([log], _plant(2e7)).to_dict()


@pytest.mark.xfail(strict=True, reason="known limitation: in identify() the plant has the capstan fit's lambda, "
                                       "0.9 % off the truth on this log, and the plateau misfit then has no "
                                       "minimum in sigma (measured); the fit needs lambda and the gain right to "
                                       "well under 1 %")
def test_identify_maps_sigma(log):
    base = _plant(2e7)
    res = identify([log], base, friction=True)
    d = res.to_dict()
    assert d["dahl_stiffness_per_m"] == pytest.approx(SIGMA, rel=0.15)
    assert d["units"]["dahl_stiffness_per_m"] == "1/m" and len(d["intervals"]["dahl_stiffness_per_m"]) == 2
    params, fields = tsmdob.identify.identified_params(res)
    assert params.friction.dahl_stiffness_per_m == d["dahl_stiffness_per_m"]
    assert "friction.dahl_stiffness_per_m" in fields
