"""The reduced plant (massless segments, pure-play friction) against closed forms of
the discrete capstan and against the full segment plant."""

import numpy as np
import pytest

import tsmdob
from tsmdob.sim import PI, PIDOB, PiecewiseLinear, paper_demo_reference, simulate, simulate_batch
from tsmdob.sim.metrics import limit_cycle

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def test_pulling_and_loosening_give_the_discrete_capstan_ratios():
    # open-loop voltage up to 1 V and back to 0.3 V, slowly: once every segment slides,
    # T_out / T_in is prod (1 - a_i)/(1 + a_i) pulling and its inverse loosening,
    # a_i = mu_c phi_i / 2 (each massless segment at the edge of its friction band)
    a = 0.5 * REAL.friction.coulomb_coefficient * REAL.segment_wrap_rad
    up, down = np.prod((1 - a) / (1 + a)), np.prod((1 + a) / (1 - a))
    volts = PiecewiseLinear(times_s=(0.0, 0.05, 0.1), values=(0.0, 1.0, 0.3))
    res = simulate(REAL, "open_loop", volts, 0.1, coupling="stall_reduced", step_s=1e-5, output_dt_s=1e-4)
    j_up = np.searchsorted(res.time, 0.049)
    assert res.tension[j_up, -1] / res.tension_in[j_up] == pytest.approx(up, rel=1e-9)
    assert res.tension[-1, -1] / res.tension_in[-1] == pytest.approx(down, rel=1e-9)
    # and the friction coefficient in use is mu_c at every sliding segment
    np.testing.assert_allclose(np.abs(res.dahl[j_up]), REAL.friction.coulomb_coefficient, rtol=1e-9)


def test_the_reduced_plant_follows_the_full_plant():
    ref = paper_demo_reference()
    full = simulate(REAL, PI.from_params(NOM), ref, 1.0)
    red = simulate(REAL, PI.from_params(NOM), ref, 1.0, coupling="stall_reduced", step_s=2e-5)
    e = red.force - np.interp(red.time, full.time, full.force)
    # measured when written: 0.09 % rms, 1.3 % worst case (at the break-loose events)
    assert np.sqrt(np.mean(e**2)) < 0.005 * np.max(full.force)
    full = simulate(REAL, PIDOB.from_params(NOM), ref, 1.0)
    red = simulate(REAL, PIDOB.from_params(NOM), ref, 1.0, coupling="stall_reduced", step_s=2e-5)
    (a_f, f_f), (a_r, f_r) = (limit_cycle(x.time, x.force - x.reference) for x in (full, red))
    # the PI+DOB limit cycle: measured 6 % low in amplitude, 2 % in frequency
    assert a_r == pytest.approx(a_f, rel=0.1) and f_r == pytest.approx(f_f, rel=0.05)


def test_reduced_batches_equal_single_runs():
    plants = [REAL, NOM]
    b = simulate_batch(plants, PIDOB.from_params(NOM), paper_demo_reference(), 0.05, coupling="stall_reduced",
                       step_s=1e-5, full_results=True)
    for p, r in zip(plants, b.results, strict=True):
        one = simulate(p, PIDOB.from_params(NOM), paper_demo_reference(), 0.05, coupling="stall_reduced",
                       step_s=1e-5, output_dt_s=1e-4)
        np.testing.assert_array_equal(r.force, one.force)


def test_the_reduced_plant_has_no_smooth_reference():
    from tsmdob.sim.ivp import simulate_ivp

    with pytest.raises(ValueError, match="no smooth right-hand side"):
        simulate_ivp(REAL, "pi", 1.0, 1e-4, coupling="stall_reduced")


def test_one_flag_checks_a_reduced_run_against_the_full_plant():
    res = simulate(REAL, PI.from_params(NOM), paper_demo_reference(), 0.2, coupling="stall_reduced", step_s=2e-5,
                   check_full=True)
    full = simulate(REAL, PI.from_params(NOM), paper_demo_reference(), 0.2)
    e = res.force - np.interp(res.time, full.time, full.force)
    assert res.meta["full_check_rms_N"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
    assert res.meta["full_check_rms_N"] < 0.01 * np.max(full.force)
    with pytest.raises(ValueError, match="check_full needs a reduced plant model"):
        simulate(REAL, "pi", 1.0, 0.001, check_full=True)
