"""The H-infinity mixed-sensitivity controller (hinf): its loop against python-control
(control.feedback's poles, mixsyn's gamma as a bound on the weighted closed loop), the
finding that it cancels the motor-on-tendon mode instead of damping it, the sampled loop
against python-control's discrete closed loop, a run on the real preset, and the message
without slycot. Every test but the last needs slycot (the [hinf] extra)."""

import dataclasses

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.control import CONTROLLERS
from tsmdob.control import hinf as hinf_module
from tsmdob.control.hinf import HINF_DEFAULTS, HinfMixsyn, slycot_available
from tsmdob.plant import plant_model
from tsmdob.sim import Ramp, Step
from tsmdob.sim.sampled import SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
FRICTIONLESS = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))
needs_slycot = pytest.mark.skipif(not slycot_available(),
                                  reason="slycot is not installed (the [hinf] extra: pip install 'tsmdob[hinf]'); "
                                         "control.mixsyn needs it")
pytestmark = [pytest.mark.filterwarnings("ignore::FutureWarning"), pytest.mark.filterwarnings("ignore:Unused output")]


@needs_slycot
def test_the_loop_on_the_design_model_is_python_controls_feedback():
    c = HinfMixsyn.from_params(NOM)
    K, gamma = c.design()
    G = c.plant()
    # the contract's state-space form (inputs r, y) closed on G by interconnect ...
    Kss = c.state_space().ss()
    Gs = control.ss(G.A, G.B, G.C, G.D, inputs=["u"], outputs=["y"])
    loop = control.interconnect([Gs, Kss], inputs=["r"], outputs=["y"])
    # ... has control.feedback's poles, all stable, and unity DC gain (near-integral W_1)
    want = np.sort_complex(control.poles(control.feedback(G * K, 1)))
    np.testing.assert_allclose(np.sort_complex(control.poles(loop)), want, rtol=1e-7)
    assert np.all(want.real < 0)
    assert abs(control.dcgain(loop) - 1.0) < 2e-3
    # the weighted closed loop [W_1 S; W_2 K S] of the residualised K stays within
    # mixsyn's gamma (checked pointwise on a grid)
    W1, W2 = c.weights()
    w = np.logspace(-2, 6, 400)
    norms = []
    for s in 1j * w:
        g, k = complex(G(s)), complex(K(s))
        S = 1 / (1 + g * k)
        norms.append(np.hypot(abs(complex(W1(s)) * S), abs(complex(W2(s)) * k * S)))
    assert max(norms) <= gamma * 1.01 and max(norms) > 0.9 * gamma


@needs_slycot
def test_it_cancels_the_motor_on_tendon_mode_instead_of_damping_it():
    # a finding: mixsyn's K puts zeros on the design model's lightly damped pair, so in the
    # loop on the full frictionless real plant a pair stays near 34.6 Hz with damping about
    # 0.04, half the open loop's 0.078
    c = HinfMixsyn.from_params(NOM)
    K, _ = c.design()
    mode = np.linalg.eigvals(c.plant().A)
    mode = mode[mode.imag > 0][0]
    zeros = control.zeros(K)
    assert np.min(np.abs(zeros - mode)) < 1e-2 * abs(mode)
    P = plant_model(FRICTIONLESS, "dynamic").linear_frictionless()
    open_pair = np.linalg.eigvals(P.A)
    open_pair = open_pair[(np.abs(open_pair) < 300) & (open_pair.imag > 0)][0]
    ev = control.poles(control.feedback(P * K, 1))
    pair = ev[(np.abs(ev) < 300) & (ev.imag > 0)]
    assert len(pair) == 1
    zeta = -pair[0].real / abs(pair[0])
    assert zeta < 0.6 * (-open_pair.real / abs(open_pair)) and zeta > 0


def _discrete_full_loop(c, Ts, plant):
    P = plant_model(plant, "dynamic").linear_frictionless()
    Pd = control.c2d(P, Ts, "zoh")
    K, _ = c.design()
    return control.feedback(Pd * control.c2d(K, Ts, "zoh"), 1)


@needs_slycot
def test_the_sampled_loop_equals_python_controls_discrete_closed_loop():
    c = HinfMixsyn.from_params(NOM)
    Ts, n = 1e-4, 200
    res = simulate_sampled(FRICTIONLESS, c, Step(1.0), n * Ts, settings=SampledSettings(sample_time_s=Ts),
                           coupling="dynamic", output_dt_s=Ts)
    F_sim = np.interp(np.arange(n) * Ts, res.time, res.force)
    F_ref = np.asarray(control.forced_response(_discrete_full_loop(c, Ts, FRICTIONLESS), np.arange(n) * Ts,
                                               np.ones(n)).outputs).ravel()
    assert np.max(np.abs(F_ref)) > 0.5
    np.testing.assert_allclose(F_sim, F_ref, atol=2e-3 * np.max(np.abs(F_ref)))
    for p in (REAL, NOM):  # stable on both frictionless presets
        plant = p.replace(friction=dataclasses.replace(p.friction, coulomb_coefficient=0.0))
        assert np.max(np.abs(control.poles(_discrete_full_loop(c, Ts, plant)))) < 1.0


@needs_slycot
def test_it_holds_on_the_real_preset_with_noise():
    st = SampledSettings(encoder_counts_per_rev=4096, noise_std_N=0.02)
    res = simulate_sampled(REAL, CONTROLLERS["hinf"].factory(NOM), Ramp(5.0, 0.05), 0.3, settings=st,
                           coupling="dynamic")
    e = res.force - res.channels["reference"]
    assert np.all(np.isfinite(res.force)) and np.max(np.abs(res.force)) < 6.0
    assert np.sqrt(np.mean(e[res.time > 0.2] ** 2)) < 0.05


def test_bad_weights_are_named_and_without_slycot_the_extra_is(monkeypatch):
    with pytest.raises(ValueError, match="controller.hinf_sensitivity_peak must be > 1.*0.5"):
        HinfMixsyn(NOM, sensitivity_peak=0.5)
    with pytest.raises(ValueError, match="controller.hinf_bandwidth_rad_s"):
        HinfMixsyn(NOM, bandwidth_rad_s=-1.0)
    with pytest.raises(ValueError, match="controller 'hinf' has no option 'tau'"):
        CONTROLLERS["hinf"].factory(NOM, None, tau=1.0)
    assert HinfMixsyn.from_params(NOM).bandwidth_rad_s == HINF_DEFAULTS["bandwidth_rad_s"]
    monkeypatch.setattr(hinf_module, "slycot_available", lambda: False)
    with pytest.raises(ImportError, match=r"needs slycot.*tsmdob\[hinf\]"):
        HinfMixsyn.from_params(NOM).design()


C_DRIVER = r"""#include <stdio.h>
#include "tsmdob_controller.h"
int main(void)
{
    tsmdob_state st;
    double r, y;
    tsmdob_init(&st);
    while (scanf("%la %la", &r, &y) == 2) printf("%a\n", (double)tsmdob_step(&st, (tsmdob_real)r, (tsmdob_real)y));
    return 0;
}
"""


@needs_slycot
def test_the_exported_c_is_the_sampled_controller(tmp_path):
    import shutil
    import subprocess

    from tsmdob.codegen.c import render_c
    from tsmdob.control.discrete import DiscreteController

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no host C compiler (cc or gcc) on PATH: apt-get install gcc")
    ctrl = DiscreteController.build(HinfMixsyn.from_params(NOM), SampledSettings())
    for name, text in {**render_c(ctrl), "driver.c": C_DRIVER}.items():
        (tmp_path / name).write_text(text)
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "driver.c", "tsmdob_controller.c",
                    "-o", "driver", "-lm"], cwd=tmp_path, check=True)
    rng = np.random.default_rng(5)
    rows = np.column_stack([np.linspace(0.0, 5.0, 300), rng.normal(2.0, 0.5, 300)])
    text = "".join(f"{r.hex()} {y.hex()}\n" for r, y in rows)
    out = subprocess.run(["./driver"], cwd=tmp_path, input=text, capture_output=True, text=True, check=True).stdout
    got = np.array([float.fromhex(x) for x in out.split()])
    ctrl.reset()
    want = np.array([ctrl.step(r, y)[0] for r, y in rows])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))
