"""Adaptive stepping (``simulate(..., adaptive=True)``, :func:`tsmdob.kernels.run_adaptive`):
its error estimate against a closed form, its answers against a converged fixed-step
run, its response to input jumps, its batches and its failures."""

import numpy as np
import pytest

import tsmdob
from tsmdob.kernels.trapezoid import local_error
from tsmdob.plant import plant_model
from tsmdob.robust import PhysicalUncertainty
from tsmdob.sim import PI, PIDOB, SimulationError, Step, paper_demo_reference, simulate, simulate_batch

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


def converged(ctrl, reference, T):
    """The reference run: the fixed-step engine at 0.25 us (its convergence to tight
    solve_ivp runs is tested in test_physics)."""
    return simulate(REAL, ctrl, reference, T, step_s=2.5e-7, output_dt_s=1e-5)


def rel(run, ref):
    e = run.force - ref.force
    peak = np.max(np.abs(ref.force))
    return np.max(np.abs(e)) / peak, np.sqrt(np.mean(e**2)) / peak


def test_local_error_is_the_trapezoid_error_of_a_quadratic_velocity():
    # v_j(t) = a_j t^2 has v'' = 2 a_j exactly, and the three-point divided difference is
    # exact for it: the estimate is k h^3/12 times the largest spring difference of 2 a_j
    kp = plant_model(REAL).kernel_plant()
    a = np.array([3.0, -1.0, 4.0, 1.0, -5.0])
    t, h, hp = 0.2, 4e-5, 1e-5
    err = local_error(kp, a * (t - hp) ** 2, a * t**2, a * (t + h) ** 2, hp, h)
    vpp = 2.0 * a
    springs = np.abs(np.concatenate([[vpp[0]], np.diff(vpp), [vpp[-1]]]))
    assert err == pytest.approx(kp.k * h**3 / 12.0 * springs.max(), rel=1e-9)


def test_adaptive_converges_to_the_fine_run_as_the_tolerance_shrinks():
    ctrl, r, T = PI.from_params(NOM), Step(5.0), 0.02
    ref = converged(ctrl, r, T)
    runs = [simulate(REAL, ctrl, r, T, output_dt_s=1e-5, adaptive=True, error_tol_N=tol) for tol in (1e-2, 1e-3, 1e-4)]
    rms = [rel(x, ref)[1] for x in runs]
    assert rms[0] > rms[1] > rms[2]
    assert rms[2] < 0.005  # 0.5 % of the peak, as the fixed engine's 1 us step
    steps = [x.meta["steps"] for x in runs]
    assert steps[0] < steps[1] < steps[2] < 20_000  # fewer than the fixed 1 us run's
    assert all(x.time.shape == ref.time.shape for x in runs)
    np.testing.assert_allclose(runs[0].time, ref.time, rtol=0, atol=1e-12)


def test_adaptive_takes_large_steps_where_the_loop_is_smooth():
    # the first 30 ms of the reproduce scenario are a smooth ramp under PI+DOB
    ctrl, r, T = PIDOB.from_params(NOM), paper_demo_reference(), 0.03
    ref = converged(ctrl, r, T)
    run = simulate(REAL, ctrl, r, T, output_dt_s=1e-5, adaptive=True, error_tol_N=1e-3)
    assert rel(run, ref)[0] < 1e-3
    assert run.meta["steps"] < 1000  # 30 000 at the fixed 1 us step
    assert run.meta["adaptive"] is True


def test_a_jump_in_the_reference_is_taken_at_its_time():
    ctrl = PIDOB.from_params(NOM)

    def r(t):
        return np.where(t >= 0.0103, 5.0, 2.0) * np.minimum(t / 0.005, 1.0)

    ref = converged(ctrl, r, 0.02)
    run = simulate(REAL, ctrl, r, 0.02, output_dt_s=1e-5, adaptive=True, error_tol_N=1e-3)
    assert run.meta["steps_rejected"] > 0  # the steps that would have stepped over the jump
    np.testing.assert_array_equal(run.reference, r(run.time))  # the input's own values, not interpolated
    after = (run.time > 0.0103) & (run.time < 0.0113)
    e = np.abs(run.force - ref.force) / np.max(np.abs(ref.force))
    assert e[after].max() < 0.005 and e.max() < 0.01


def test_adaptive_batches_equal_one_by_one_runs():
    plants = PhysicalUncertainty.around(REAL, NOM).sample_params(np.random.default_rng(3), 3)
    ctrl = PIDOB.from_params(NOM)
    kw = dict(adaptive=True, error_tol_N=1e-3, output_dt_s=1e-4)
    b = simulate_batch(plants, ctrl, paper_demo_reference(), 0.02, full_results=True, **kw)
    for p, res in zip(plants, b.results, strict=True):
        one = simulate(p, ctrl, paper_demo_reference(), 0.02, **kw)
        np.testing.assert_array_equal(res.force, one.force)


def test_a_diverging_adaptive_run_stops_with_its_time():
    # PI+DOB on the dynamic coupling is unstable (README, "The tendons users build")
    with pytest.raises(SimulationError) as exc:
        simulate(REAL, "pi_dob", None, 0.05, nominal=NOM, coupling="dynamic", adaptive=True)
    assert 0.0 < exc.value.time_s < 0.05


@pytest.mark.parametrize("kw, field", [
    (dict(adaptive=True, error_tol_N=0.0), "error_tol_N"),
    (dict(adaptive=True, max_step_s=-1e-4), "max_step_s"),
    (dict(adaptive=True, max_step_s=5e-7), "max_step_s"),
    (dict(max_step_s=1e-4), "max_step_s"),
])
def test_bad_adaptive_settings_are_refused(kw, field):
    with pytest.raises(ValueError, match=field):
        simulate(REAL, "pi", 5.0, 0.01, nominal=NOM, **kw)
