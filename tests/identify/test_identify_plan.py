"""Excitation plans: within the voltage and current limits, seeded, replayable."""

import numpy as np
import pytest

from tsmdob.identify import PLAN_KINDS, peak_voltage, plan_excitation, read_log, write_log


@pytest.mark.parametrize("kind", list(PLAN_KINDS))
def test_plans_respect_both_limits(truth, kind, tmp_path):
    plan = plan_excitation(kind, truth, voltage_limit_V=3.0, current_limit_A=0.5, duration_s=0.05)
    v = plan["voltage_V"]
    # |v| <= 3 V and the steady current v / R_a <= 0.5 A: v <= min(3, 0.5 x 2.9) = 1.45 V
    assert v.min() >= 0.0 and v.max() <= 1.45 + 1e-12
    assert v.max() > 0.9 * 1.45  # the plan uses the range it has
    assert v[0] == 0.0 and v[-1] == 0.0
    back = read_log(write_log(plan, tmp_path / "plan.csv"))
    assert list(back.columns) == ["time_s", "voltage_V"]
    np.testing.assert_allclose(back["voltage_V"], v, atol=1e-11)


def test_default_current_limit_is_the_continuous_current(truth):
    # tau_cont / K_t = 0.012 / 7.68e-3 = 1.5625 A; R_a = 2.9 ohm: 4.53 V
    assert peak_voltage(truth, 12.0) == pytest.approx(0.012 / 7.68e-3 * 2.9, rel=1e-12)
    assert peak_voltage(truth, 2.0) == 2.0


def test_prbs_is_seeded_and_staircase_rises(truth):
    a, b, c = (plan_excitation("prbs", truth, duration_s=0.05, seed=s)["voltage_V"] for s in (1, 1, 2))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    stairs = plan_excitation("staircase", truth, duration_s=0.05, steps=6)["voltage_V"][:-1]
    assert np.all(np.diff(stairs) >= 0.0) and len(np.unique(stairs)) == 7


def test_bad_plan_options(truth):
    with pytest.raises(ValueError, match="plan must be one of"):
        plan_excitation("sine", truth)
    with pytest.raises(ValueError, match="f1_Hz must be below the Nyquist frequency"):
        plan_excitation("chirp", truth, sample_time_s=1e-3, f1_Hz=600.0)
