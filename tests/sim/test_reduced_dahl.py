"""The Dahl reduced plant (massless segments with their Dahl states, coupling
'stall_dahl_reduced') against closed forms of the discrete capstan, the full segment
plant, its own fixed-step runs, and through the engine paths."""

import dataclasses

import numpy as np
import pytest

import tsmdob
from tsmdob.sim import PI, PIDOB, PiecewiseLinear, paper_demo_reference, simulate, simulate_batch
from tsmdob.sim.metrics import limit_cycle
from tsmdob.sim.paths import describe_engine, engine_kwargs, reduced_coupling, resolve_engine

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
CPL = "stall_dahl_reduced"


def test_sliding_segments_give_the_discrete_capstan_ratios():
    # open-loop voltage up to 1 V and back to 0.3 V: once every segment has slid far past
    # Dahl's pre-sliding length mu_c/sigma (7.5 nm), z_i = -mu_c pulling and +mu_c loosening,
    # so T_out / T_in is prod (1 - a_i)/(1 + a_i) and its inverse, a_i = mu_c phi_i / 2
    a = 0.5 * REAL.friction.coulomb_coefficient * REAL.segment_wrap_rad
    up, down = np.prod((1 - a) / (1 + a)), np.prod((1 + a) / (1 - a))
    volts = PiecewiseLinear(times_s=(0.0, 0.05, 0.1), values=(0.0, 1.0, 0.3))
    res = simulate(REAL, "open_loop", volts, 0.1, coupling=CPL, step_s=1e-5, output_dt_s=1e-4)
    j_up = np.searchsorted(res.time, 0.049)
    assert res.tension[j_up, -1] / res.tension_in[j_up] == pytest.approx(up, rel=1e-9)
    assert res.tension[-1, -1] / res.tension_in[-1] == pytest.approx(down, rel=1e-9)
    np.testing.assert_allclose(res.dahl[j_up], -REAL.friction.coulomb_coefficient, rtol=1e-9)


def test_a_stiff_dahl_law_tends_to_the_play_plant():
    """sigma -> infinity is the pure-play limit (tsmdob.kernels.play): at 100 x Table 2's
    sigma the PI run is within 0.1 % of the peak of the play plant's (measured 0.02 %),
    and nearer than at Table 2's sigma."""
    ref = paper_demo_reference()
    play = simulate(REAL, PI.from_params(NOM), ref, 0.3, coupling="stall_reduced", step_s=2e-5)
    d = []
    for scale in (1.0, 100.0):
        p = REAL.replace(friction=dataclasses.replace(
            REAL.friction, dahl_stiffness_per_m=REAL.friction.dahl_stiffness_per_m * scale))
        r = simulate(p, PI.from_params(NOM), ref, 0.3, coupling=CPL, step_s=2e-5)
        d.append(np.sqrt(np.mean((r.force - play.force) ** 2)) / np.max(play.force))
    assert d[1] < d[0] and d[1] < 1e-3


def test_the_dahl_reduced_plant_follows_the_full_plant():
    ref = paper_demo_reference()
    full = simulate(REAL, PI.from_params(NOM), ref, 1.0)
    red = simulate(REAL, PI.from_params(NOM), ref, 1.0, coupling=CPL, step_s=5e-5)
    e = red.force - np.interp(red.time, full.time, full.force)
    # measured when written: 0.11 % of the peak rms
    assert np.sqrt(np.mean(e**2)) < 0.005 * np.max(full.force)
    full = simulate(REAL, PIDOB.from_params(NOM), ref, 1.0)
    red = simulate(REAL, PIDOB.from_params(NOM), ref, 1.0, coupling=CPL, step_s=5e-5)
    tail = float(np.mean(full.time >= 0.3))
    (a_f, f_f), (a_r, f_r) = (limit_cycle(x.time, x.force - x.reference, tail_fraction=tail) for x in (full, red))
    # the PI+DOB limit cycle: measured 6.4 % low in amplitude and 0.5 % in frequency, the
    # chain's inertia (the full plant with m/100 gives the massless cycle)
    assert a_r == pytest.approx(a_f, rel=0.1) and f_r == pytest.approx(f_f, rel=0.03)


def test_dahl_reduced_batches_equal_single_runs_and_adaptive_converges():
    plants = [REAL, NOM]
    ctrl = PIDOB.from_params(NOM)
    ref = paper_demo_reference()
    b = simulate_batch(plants, ctrl, ref, 0.05, coupling=CPL, step_s=1e-5, full_results=True)
    for p, r in zip(plants, b.results, strict=True):
        one = simulate(p, ctrl, ref, 0.05, coupling=CPL, step_s=1e-5, output_dt_s=1e-4)
        np.testing.assert_array_equal(r.force, one.force)
    fine = simulate(REAL, ctrl, ref, 0.1, coupling=CPL, step_s=1e-5, output_dt_s=1e-3)
    ad = simulate(REAL, ctrl, ref, 0.1, coupling=CPL, adaptive=True, step_s=1e-5, error_tol_N=1e-4,
                  output_dt_s=1e-3)
    assert ad.meta["steps"] < 0.5 * 0.1 / 1e-5
    assert np.max(np.abs(ad.force - fine.force)) < 1e-3 * np.max(np.abs(fine.force))


def test_engine_paths_pick_between_the_reduced_plants():
    assert reduced_coupling("stall") == "stall_reduced"
    assert reduced_coupling("stall", "reduced_dahl") == CPL
    eng = resolve_engine({"engine": "reduced_dahl"}, "stall", 5.0)
    assert engine_kwargs(eng, "stall") == {"coupling": CPL, "step_s": eng["step_s"]}
    assert "Dahl reduced plant 'stall_dahl_reduced'" in describe_engine(eng, "stall")
    assert engine_kwargs(resolve_engine({"engine": "reduced"}, "stall", 5.0), "stall")["coupling"] == "stall_reduced"
    with pytest.raises(ValueError, match="engine 'reduced_dahl': the plant model 'dynamic' has no reduced model"):
        resolve_engine({"engine": "reduced_dahl"}, "dynamic", 5.0)


def test_check_full_and_the_paper_tendon_only():
    res = simulate(REAL, PI.from_params(NOM), paper_demo_reference(), 0.2, coupling=CPL, step_s=5e-5,
                   check_full=True)
    assert res.meta["full_check_model"] == "stall"
    assert res.meta["full_check_rms_N"] < 0.005 * np.max(res.force)
    slack = REAL.replace(tendon=dataclasses.replace(REAL.tendon, slack=True))
    with pytest.raises(ValueError, match="coupling 'stall_dahl_reduced'.*tendon.slack must be False"):
        simulate(slack, "pi", 1.0, 0.01, coupling=CPL)
