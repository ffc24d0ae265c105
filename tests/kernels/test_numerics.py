"""The engine's numerics piece by piece: the Newton Jacobian against finite differences
of the residual, the bordered tridiagonal solve against numpy.linalg.solve, and a bound
on Newton's work at the default step (scipy's ODE tests bound nfev the same way)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tsmdob
from tsmdob.kernels.chain import ChainWork, segment_forces
from tsmdob.kernels.linalg import solve_bordered
from tsmdob.kernels.newton import NewtonWork
from tsmdob.kernels.pull_pull import PW, PairTemps, PullPullWork, pull_pull_jacobian, pull_pull_residual
from tsmdob.kernels.trapezoid import SW, step_jacobian, step_residual
from tsmdob.plant import plant_model
from tsmdob.sim import PI, PIDOB, paper_demo_reference, simulate

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
H = 1e-6


def _mid_run_state(coupling):
    """q, v, z and the shaft state on the ramp of the reproduce scenario (some segments
    slide, the distal ones are still held), from a recorded run: 60 ms in for the stall
    coupling, 10 ms for the dynamic one (whose loop under Table 4's PI is unstable and
    diverges after about 20 ms)."""
    ctrl = PI.from_params(NOM)
    res = simulate(REAL, ctrl, paper_demo_reference(), 0.06 if coupling == "stall" else 0.01, coupling=coupling,
                   record_states=True)
    j = -1
    th = res["theta"][j] if "theta" in res.channels else 0.0
    om = res["omega"][j] if "omega" in res.channels else 0.0
    return (np.array(res.position[j]), np.array(res.velocity[j]), np.array(res.dahl[j]), res.current[j],
            th, om)


def _dense(lo, di, up, kappa):
    n = di.size
    J = np.diag(di) + np.diag(lo[1:], -1) + np.diag(up[:-1], 1)
    J[0, n - 1] += kappa
    return J


def _central_differences(residual, x0, rel=1e-6):
    """d residual / d x at x0 by central differences, column by column."""
    n = x0.size
    fd = np.empty((n, n))
    for j in range(n):
        e = rel * max(abs(x0[j]), 1e-12)
        xp, xm = x0.copy(), x0.copy()
        xp[j] += e
        xm[j] -= e
        fd[:, j] = (residual(xp) - residual(xm)) / (2 * e)
    return fd


def _variant(law, slack):
    """The preset with another friction law (LuGre with a Stribeck bump and both damping
    terms; regularised Coulomb with viscous friction) and/or tension-only springs."""
    fr = {"dahl": REAL.friction,
          "lugre": dataclasses.replace(REAL.friction, model="lugre", static_coefficient=0.25,
                                       stribeck_velocity_m_per_s=2e-3, microdamping_s_per_m=1e-2,
                                       viscous_coefficient_s_per_m=0.5),
          "coulomb": dataclasses.replace(REAL.friction, model="coulomb", viscous_coefficient_s_per_m=0.5,
                                         regularization_velocity_m_per_s=1e-3)}[law]
    return REAL.replace(friction=fr, tendon=dataclasses.replace(REAL.tendon, slack=slack))


@pytest.mark.parametrize("coupling,law,slack,joint", [
    ("stall", "dahl", False, False), ("dynamic", "dahl", False, False), ("stall", "lugre", False, False),
    ("dynamic", "coulomb", False, False), ("stall", "dahl", True, False), ("dynamic", "lugre", True, False),
    ("stall", "dahl", False, True), ("dynamic", "dahl", True, True)])
@pytest.mark.slow
def test_newton_jacobian_matches_finite_differences(coupling, law, slack, joint):
    p = _variant(law, slack)
    if joint:  # a moving joint against an environment: one more unknown, last
        from tsmdob.params import Environment

        p = p.replace(environment=Environment(1e6, 20.0),
                      link=dataclasses.replace(p.link, joint_inertia_kg_m2=1e-6, joint_damping_Nms_per_rad=1e-4))
    model = plant_model(p, coupling)
    plant, phi = model.kernel_plant(), model.phi
    q, v, z, i_a, th, om = _mid_run_state(coupling)
    f = q.size
    if slack:
        # compress spring 9 by about 15 N (slack), stretch spring 8: far from the kink at
        # the step sizes below, so the finite differences stay on one side of it
        q[8] += 1e-6
    off = 1 if coupling == "dynamic" else 0
    n = f + off
    T_in = model.tension_in(q[0], i_a, th)
    G0, T0, F0, kt0 = np.empty(f), np.empty(f), np.empty(f), np.empty(f)
    segment_forces(plant, q, v, z, float(T_in), phi, G0, T0, F0, kt0, 0.0, 0.0)
    # the step's constants: i(n+1) = ic + di_x dq[0] + gi F_ext(n+1) (values of the size
    # the engine sees for this plant under PI+DOB: gi couples F_ext back into the current)
    ic, di_x, gi, H0 = i_a, 2.0e3 * (-1 if off else 1), 0.3, 0.01
    rng = np.random.default_rng(1)
    # around the predictor h v, with some segments reversing inside the step
    dq = H * v + 0.5 * H * np.abs(v).max() * rng.standard_normal(f)
    dq = np.concatenate([[H * om + 1e-9] if off else [], dq, [2e-7] if joint else []])
    n = dq.size
    thr, omr, H0r = (1e-6, 0.05, 0.002) if joint else (0.0, 0.0, 0.0)  # a joint in motion
    cw = ChainWork(q, v, z, G0, np.empty(f), T0, np.empty(f), F0, np.empty(f), kt0, np.empty(f), np.empty(f),
                   np.empty(f), np.empty(f), np.empty(f), np.zeros(f), np.zeros(f))
    nw = NewtonWork(*(np.zeros(n) for _ in NewtonWork._fields))
    sc = np.zeros(len(SW))
    for name, val in dict(i_a=i_a, th=th, om=om, thr=thr, omr=omr, h=H, ic=ic, di_x=di_x, gi=gi, H0=H0,
                          H0r=H0r).items():
        sc[SW[name]] = val

    def residual(x):
        nw.x[:] = x
        step_residual(plant, phi, nw.x, nw.res, cw.q, cw.v, cw.z, cw.G0, cw.q1, cw.v1, cw.z1, cw.dz1, cw.G1, cw.T1,
                      cw.F1, cw.kt1, sc)
        return nw.res.copy()

    residual(dq)
    kappa = step_jacobian(plant, phi, nw.lo, nw.di, nw.up, cw.T1, cw.z1, cw.v1, cw.dz1, cw.kt1, sc)
    if slack:
        assert (cw.kt1 == 0).sum() >= 1 and (cw.kt1 > 0).sum() >= f - 2  # the slack branch is exercised
    J = _dense(nw.lo, nw.di, nw.up, kappa)
    fd = _central_differences(residual, dq)
    scale = np.abs(J).max(axis=1, keepdims=True)
    # central differences at a relative step of 1e-6: accurate to about 1e-6 of a row's scale
    np.testing.assert_allclose(J / scale, fd / scale, atol=1e-6 if law == "dahl" and not (slack or joint) else 3e-6)
    assert kappa != 0.0  # the feedback corner is exercised


@pytest.mark.parametrize("coupling,slack", [("stall", False), ("dynamic", False), ("dynamic", True)])
def test_pull_pull_jacobian_matches_finite_differences(coupling, slack):
    """The pull-pull pair's Newton matrix (both chains' tridiagonals, the pulley's row and its
    border from the feedback path) against central differences of its residual, on a
    state from a run in which both tendons move."""
    from tsmdob.params import Drive

    p = REAL.replace(drive=Drive("pull_pull"), tendon=dataclasses.replace(REAL.tendon, pretension_N=3.0, slack=slack))
    model = plant_model(p, coupling)
    pair, phi = model.kernel_plant(), model.phi
    res = simulate(p, PI.from_params(NOM), paper_demo_reference(), 0.004, coupling=coupling, record_states=True)
    fa, f = model.f_a, model.f
    fb = f - fa
    q, v, z = (np.array(a[-1]) for a in (res.position, res.velocity, res.dahl))
    i_a, th, om = res.current[-1], res["theta"][-1], res["omega"][-1]
    if slack:
        q[fa + 8] += 1e-6  # one spring of tendon b slack, away from the kink
    rng = np.random.default_rng(2)
    Ta0, Tb0 = model.tensions_in_np(q[0], q[fa], th)

    def chain(sl, plant, T_in):
        qq, vv, zz = q[sl].copy(), v[sl].copy(), z[sl].copy()
        m = qq.size
        G0, T0, F0, kt0 = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
        segment_forces(plant, qq, vv, zz, float(T_in), phi[sl], G0, T0, F0, kt0, 0.0, 0.0)
        return ChainWork(qq, vv, zz, G0, np.empty(m), T0, np.empty(m), F0, np.empty(m), kt0, *(np.empty(m) for _ in
                         range(5)), np.zeros(m), np.zeros(m))

    a, b = chain(slice(0, fa), pair.a, Ta0), chain(slice(fa, f), pair.b, Tb0)
    n = f + 1
    nw = NewtonWork(*(np.zeros(n) for _ in NewtonWork._fields))
    m = max(fa, fb)
    tmp = PairTemps(np.empty(fa), np.empty(fb), np.empty(m), np.empty(m), np.empty(m), np.empty(n),
                    *(np.empty(f) for _ in range(6)))
    sc = np.zeros(len(PW))
    for name, val in dict(i_a=i_a, th=th, om=om, h=H, ic=i_a, di_x=-2.0e3, gi=0.3, H0=0.01).items():
        sc[PW[name]] = val
    ws = PullPullWork(a, b, nw, tmp, sc)
    # the unknowns [dq_a reversed, dtheta, dq_b] around the predictor, some segments reversing
    x0 = np.concatenate([H * v[:fa][::-1], [H * om + 1e-9], H * v[fa:]])
    x0 = x0 + 0.5 * H * np.abs(v).max() * rng.standard_normal(n)

    def residual(x):
        nw.x[:] = x
        pull_pull_residual(pair, phi, ws)
        return nw.res.copy()

    residual(x0)
    w0, wn = pull_pull_jacobian(pair, phi, ws)
    J = _dense(nw.lo, nw.di, nw.up, 0.0)
    J[fa, 0] += w0
    J[fa, n - 1] += wn
    fd = _central_differences(residual, x0)
    scale = np.abs(J).max(axis=1, keepdims=True)
    np.testing.assert_allclose(J / scale, fd / scale, atol=3e-6)
    assert w0 != 0.0 and wn != 0.0  # the feedback border is exercised
    if slack:
        assert (b.kt1 == 0).sum() >= 1


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 30), seed=st.integers(0, 10_000), kappa=st.floats(-50.0, 50.0))
def test_bordered_tridiagonal_solve_matches_numpy(n, seed, kappa):
    rng = np.random.default_rng(seed)
    lo, up = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    di = 3.0 + rng.uniform(0, 1, n)  # diagonally dominant, as the step's 2m/h^2 term makes it
    lo[0] = up[-1] = 0.0
    rhs = rng.standard_normal(n)
    A = _dense(lo, di, up, kappa)
    if abs(np.linalg.det(A)) < 1e-8:
        return
    out = np.empty(n)
    solve_bordered(lo, di, up, kappa, rhs.copy(), out, np.zeros(n), np.empty(n), np.empty(n))
    np.testing.assert_allclose(out, np.linalg.solve(A, rhs), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("controller", [PI.from_params(NOM), PIDOB.from_params(NOM)])
def test_newton_work_is_bounded_at_the_default_step(controller):
    # measured when this test was written: at most 4 (PI) and 5 (PI+DOB) iterations on a
    # step, 2.2 and 2.7 on average over the reproduce scenario; the bounds leave margin
    # and fail if a change makes the predictor or the line search much worse
    res = simulate(REAL, controller, paper_demo_reference(), 1.0)
    assert res.meta["newton_iterations_max"] <= 8
    assert res.meta["newton_iterations_mean"] <= 3.0


def test_cache_guard_clears_the_cache_when_a_kernel_source_changes(tmp_path, monkeypatch):
    from tsmdob.kernels.cache_guard import invalidate_stale_cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    (tmp_path / "a.py").write_text("x = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    (cache / "a.f-1.py311.nbi").write_text("index")
    assert invalidate_stale_cache(tmp_path) and not (cache / "a.f-1.py311.nbi").exists()
    (cache / "a.f-1.py311.nbi").write_text("index")
    assert not invalidate_stale_cache(tmp_path) and (cache / "a.f-1.py311.nbi").exists()
    (tmp_path / "a.py").write_text("x = 2\n")
    assert invalidate_stale_cache(tmp_path) and not (cache / "a.f-1.py311.nbi").exists()


def test_engine_cache_is_warm_looks_for_the_engine_index_files(tmp_path, monkeypatch):
    # issue 28: the first run prints that it compiles the engine; it knows from numba's index files
    from tsmdob.kernels.cache_guard import engine_cache_is_warm

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    (tmp_path / "__pycache__").mkdir()
    assert engine_cache_is_warm(tmp_path) is False
    (tmp_path / "__pycache__" / "trapezoid.run_adaptive-120.py311.nbi").write_text("index")
    assert engine_cache_is_warm(tmp_path) is True
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert engine_cache_is_warm(tmp_path) is None
