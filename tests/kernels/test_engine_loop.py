"""The one engine loop (kernels.loop.run_engine) that every plant family runs: the
pull-pull pair and the reduced plant get adaptive steps and batches from it, each checked
against its own fixed-step run at a fine step (the converged reference) and batches
against single runs; the reduced plant's error estimate against a closed form."""

import dataclasses

import numpy as np
import pytest

import tsmdob
from tsmdob.kernels.loop import run_engine
from tsmdob.kernels.play import current_local_error
from tsmdob.kernels.trapezoid import run_segment_plant
from tsmdob.params import Drive
from tsmdob.robust import PhysicalUncertainty
from tsmdob.sim import PI, PIDOB, paper_demo_reference, simulate, simulate_batch
from tsmdob.sim.engine import prepare

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
REF = paper_demo_reference()


def _pair(p=REAL):
    return p.replace(drive=Drive("pull_pull"), tendon=dataclasses.replace(p.tendon, pretension_N=3.0))


def test_current_error_estimate_is_exact_for_a_cubic():
    """i(t) = c t^3 + lower terms has i''' = 6 c everywhere: the estimate is
    k_tq h^3/12 * 6 |c| at any step sizes (closed form)."""
    c, k_tq = 2.5e4, 0.7

    def i(t):
        return c * t**3 - 3.0 * t**2 + 0.2 * t + 0.1

    for h2, h1, h in ((1e-4, 1e-4, 1e-4), (5e-5, 1e-4, 2e-4), (4e-4, 2e-4, 1e-4)):
        t0 = 0.01
        est = current_local_error(k_tq, i(t0 - h1 - h2), i(t0 - h1), i(t0), i(t0 + h), h2, h1, h)
        assert est == pytest.approx(k_tq * h**3 / 12 * 6 * c, rel=1e-6)
    # a quadratic has no third derivative: the estimate vanishes (to rounding)
    q = [0.1 + 0.3 * t + 40.0 * t * t for t in (0.0, 1e-4, 2e-4, 3e-4)]
    assert current_local_error(k_tq, *q, 1e-4, 1e-4, 1e-4) < 1e-12


@pytest.mark.parametrize("coupling,duration", [("stall", 0.03), ("dynamic", 0.008)])
def test_pull_pull_adaptive_converges_to_the_fixed_step_run(coupling, duration):
    """The pull-pull pair with adaptive steps: against a fixed 0.5 us run (converged: the
    engine is second order and one halving moves F_ext by less than the tolerance here),
    its error falls with the tolerance, and it takes far fewer steps."""
    p = _pair()
    ctrl = PI.from_params(NOM)
    ref = simulate(p, ctrl, REF, duration, coupling=coupling, step_s=5e-7, output_dt_s=1e-4)
    half = simulate(p, ctrl, REF, duration, coupling=coupling, step_s=2.5e-7, output_dt_s=1e-4)
    peak = np.abs(ref.force).max()
    assert np.abs(half.force - ref.force).max() < 1e-4 * peak
    errs = []
    for tol in (1e-2, 1e-4):
        ad = simulate(p, ctrl, REF, duration, coupling=coupling, adaptive=True, step_s=5e-7, error_tol_N=tol,
                      output_dt_s=1e-4)
        errs.append(np.sqrt(np.mean((ad.force - ref.force) ** 2)) / peak)
        assert ad.meta["adaptive"] and ad.meta["steps"] < duration / 5e-7 / 4
    assert errs[1] < errs[0]
    assert errs[1] < 2e-3


def test_reduced_plant_adaptive_converges_to_the_fixed_step_run():
    """The reduced plant with adaptive steps against its fixed-step run at the smallest step
    (10 us; one halving moves F_ext by 1e-8 of the peak over the ramp): over the ramp, before
    PI+DOB's limit cycle sets in (where pointwise differences only measure the cycle's
    phase), the error falls with the tolerance, with far fewer steps than the fixed run."""
    ctrl = PIDOB.from_params(NOM)
    T = 0.1
    ref = simulate(REAL, ctrl, REF, T, coupling="stall_reduced", step_s=1e-5, output_dt_s=1e-3)
    half = simulate(REAL, ctrl, REF, T, coupling="stall_reduced", step_s=5e-6, output_dt_s=1e-3)
    peak = np.abs(ref.force).max()
    assert np.abs(half.force - ref.force).max() < 1e-6 * peak
    errs, steps = [], []
    for tol in (1e-2, 1e-4):
        ad = simulate(REAL, ctrl, REF, T, coupling="stall_reduced", adaptive=True, step_s=1e-5, error_tol_N=tol,
                      max_step_s=1.28e-3, output_dt_s=1e-3)
        errs.append(np.sqrt(np.mean((ad.force - ref.force) ** 2)) / peak)
        steps.append(ad.meta["steps"])
    assert errs[1] < errs[0] / 4 and errs[0] < 1e-4
    assert steps[0] < T / 1e-5 / 4


@pytest.mark.parametrize("kind,kw", [
    ("pull_pull", dict(step_s=2e-6)),
    ("pull_pull", dict(adaptive=True, step_s=1e-6, error_tol_N=1e-3)),
    ("reduced", dict(coupling="stall_reduced", step_s=1e-4)),
    ("reduced", dict(coupling="stall_reduced", adaptive=True, step_s=1e-5, error_tol_N=1e-3)),
])
def test_batches_of_every_family_equal_single_runs(kind, kw):
    """simulate_batch (one prange kernel for every family) gives each plant's single run
    exactly."""
    box = PhysicalUncertainty.around(REAL, NOM, margin=0.1)
    plants = box.sample_params(np.random.default_rng(3), 3)
    if kind == "pull_pull":
        plants = [_pair(q) for q in plants]
    ctrl = PI.from_params(NOM) if kind == "pull_pull" else PIDOB.from_params(NOM)
    T = 0.01 if kind == "pull_pull" else 0.1
    b = simulate_batch(plants, ctrl, REF, T, output_dt_s=1e-4, **kw)
    assert np.all(b.status == 0), b.messages
    for j, q in enumerate(plants):
        one = simulate(q, ctrl, REF, T, output_dt_s=1e-4, **kw)
        np.testing.assert_array_equal(b.channels["force"][j], one.force)


@pytest.mark.parametrize("coupling,adaptive", [("stall", False), ("stall", True), ("dynamic", False)])
def test_the_segment_plants_own_loop_is_the_engine_loop(coupling, adaptive):
    """The segment plants run a written-out copy of the engine loop (numba's reference
    counting made the shared loop 2.3x slower on them, benchmarks/engine_loop.py); the shared
    loop with the segment family's hooks gives the same run, bit for bit."""
    ctrl = PIDOB.from_params(NOM) if coupling == "stall" else PI.from_params(NOM)
    prep = prepare(REAL, ctrl, REF, 0.01, coupling=coupling, adaptive=adaptive)
    kc = prep.kernel_controller
    nc = kc.M1.shape[-1]
    M1, M2 = kc.M1.reshape((-1, nc, nc)), kc.M2.reshape((-1, nc, 2))
    out = []
    for engine in (run_segment_plant, run_engine):
        state, rec, diag = prep.initial_state(), prep.record_buffer(1), prep.diag_buffer()
        status, done = engine(prep.kernel_plant, prep.phi, M1, M2, kc.C, kc.D, prep.inputs, state, prep.settings,
                              prep.n_steps, prep.every, rec, 1, diag)
        out.append((status, done, rec, diag, state))
    assert out[0][0] == out[1][0] == 0 and out[0][1] == out[1][1] == prep.n_steps
    for a, b in zip(out[0][2:], out[1][2:], strict=True):
        np.testing.assert_array_equal(a, b)


def test_reduced_plant_profile_slopes_match_finite_differences():
    """The reduced plant's scalar Newton uses d(sum T)/dT_in and dT_f/dT_in from
    play_profile: against central differences of the profile itself, pulling harder (the
    sliding front runs through the whole chain) and loosening (it stops inside, so T_f does
    not move); away from kinks the profile is linear in T_in and the differences are exact
    to rounding (about 1e-16 x 50 N / 1e-7 here)."""
    from tsmdob.kernels.play import play_profile

    f = 20
    a = 0.5 * REAL.friction.coulomb_coefficient * REAL.segment_wrap_rad
    lo, hi = (1 - a) / (1 + a), (1 + a) / (1 - a)
    T_old = 3.0 * np.cumprod(lo)  # every segment at its pulling edge from T_in = 3 N
    T_old[12:] *= 1.02  # the distal part held above its pulling edge
    T_new = np.empty(f)
    for T_in, tf_moves in ((3.2, True), (2.7, False)):
        S, Tf, dS, dTf = play_profile(T_old, T_in, lo, hi, T_new)
        e = 1e-7
        Sp, Tfp, _, _ = play_profile(T_old, T_in + e, lo, hi, np.empty(f))
        Sm, Tfm, _, _ = play_profile(T_old, T_in - e, lo, hi, np.empty(f))
        assert dS == pytest.approx((Sp - Sm) / (2 * e), rel=1e-6)
        assert dTf == pytest.approx((Tfp - Tfm) / (2 * e), abs=1e-7)
        assert dS > 0.5 and (dTf > 0.5) == tf_moves  # the front moved some segments, and T_f only when pulled
