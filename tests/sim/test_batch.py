"""Batches equal one-by-one runs exactly; the step-doubling error estimate bounds
what halving the step changes."""

import dataclasses
import math

import numpy as np
import pytest

import tsmdob
from tsmdob.robust import PhysicalUncertainty
from tsmdob.sim import PI, PIDOB, Step, paper_demo_reference, simulate, simulate_batch

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def test_batch_equals_one_by_one_exactly():
    plants = PhysicalUncertainty.around(REAL, NOM).sample_params(np.random.default_rng(5), 5)
    ctrl = PIDOB.from_params(NOM)
    b = simulate_batch(plants, ctrl, paper_demo_reference(), 0.01, full_results=True, chunk_size=2)
    assert np.all(b.status == 0)
    for p, r in zip(plants, b.results, strict=True):
        one = simulate(p, ctrl, paper_demo_reference(), 0.01, output_dt_s=1e-4)
        for name in ("force", "voltage", "d_hat", "current", "tension", "friction"):
            np.testing.assert_array_equal(r[name], one[name])
    # the batch's metrics describe its own runs: the last plant's rms error from the
    # single run's CSV columns, by the definition sqrt(mean(e^2)) written out in a loop
    e = [r_ - f_ for r_, f_ in zip(one.columns()["reference_N"], one.columns()["force_N"], strict=True)]
    assert b.metrics["rms_error_N"][-1] == pytest.approx(math.sqrt(sum(x * x for x in e) / len(e)), rel=1e-12)
    assert b.metrics["rms_error_N"][0] != b.metrics["rms_error_N"][-1]  # one value per plant


def test_batch_records_a_diverging_plant_and_goes_on():
    plants = [REAL, REAL, REAL]
    ctrls = [PI.from_params(NOM), PI(50.0, 1000.0), PI.from_params(NOM)]  # k_P = 50 V/N is unstable
    b = simulate_batch(plants, ctrls, Step(5.0), 0.02)
    assert list(b.status == 0) == [True, False, True]
    assert "simulation stopped" in b.messages[1] and b.messages[0] == ""
    assert np.isnan(b.metrics["rms_error_N"][1]) and np.isfinite(b.metrics["rms_error_N"][0])


def test_batch_rejects_mixed_structures():
    p10 = REAL.replace(tendon=dataclasses.replace(REAL.tendon, segments=10))
    with pytest.raises(ValueError, match="same segment count"):
        simulate_batch([REAL, p10], "pi", 1.0, 0.001)
    with pytest.raises(ValueError, match="at least one"):
        simulate_batch([], "pi", 1.0, 0.001)


@pytest.mark.parametrize("ctrl", [PI.from_params(NOM), PIDOB.from_params(NOM)], ids=["pi", "pi_dob"])
@pytest.mark.parametrize("h", [1e-6, 5e-7])
def test_halving_the_step_changes_less_than_the_estimate(ctrl, h):
    # Without friction the run is not sensitive to perturbations and the step-doubling
    # estimate bounds the change from halving the step. (With Dahl friction, runs at
    # different steps differ by ~0.1 % of the peak after a few ms whatever the step:
    # stick-slip is sensitive; there the estimate is an indicator only - see README.)
    plant = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))
    run = simulate(plant, ctrl, Step(5.0), 0.005, step_s=h, error_estimate=True)
    half = simulate(plant, ctrl, Step(5.0), 0.005, step_s=h / 2)
    change = np.max(np.abs(run.force - np.interp(run.time, half.time, half.force)))
    assert 0.0 < change < run.meta["error_estimate_N"]
    assert run.meta["error_estimate_rms_N"] <= run.meta["error_estimate_N"]
