"""Sampled-data control, saturation and anti-windup, and the exported C controller."""

import ctypes
import dataclasses
import math
import shutil
import subprocess

import control
import numpy as np
import pytest

import tsmdob
from tsmdob.cli import main
from tsmdob.codegen import export_c
from tsmdob.sim import PDOB, PI, PIDOB, Step, as_state_space, simulate
from tsmdob.sim.sampled import DiscreteController, SampledSettings, simulate_sampled

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
FRICTIONLESS = REAL.replace(friction=dataclasses.replace(REAL.friction, coulomb_coefficient=0.0))


def _impulse_response(ctrl, n, which):
    ctrl.reset()
    out = []
    for k in range(n):
        r = 1.0 if (k == 0 and which == "r") else 0.0
        y = 1.0 if (k == 0 and which == "y") else 0.0
        out.append(ctrl.step(r, y)[0])
    return np.array(out)


@pytest.mark.parametrize("method", ["tustin", "backward_euler"])
def test_discrete_controller_equals_python_control_discretisation(method):
    # Tustin and backward Euler are substitutions for s, so discretising block by block
    # must equal python-control's discretisation of the whole continuous controller:
    # equal pulse responses from r and from y (equal transfer functions, hence equal
    # frequency responses; the controller has two integrators, so the responses grow).
    Ts = 1e-4
    dc = DiscreteController.build(PIDOB.from_params(NOM), SampledSettings(sample_time_s=Ts, method=method))
    whole = as_state_space(PIDOB.from_params(NOM), REAL).ss()
    sysd = control.sample_system(whole, Ts, method={"tustin": "tustin", "backward_euler": "backward_diff"}[method])
    n = 400
    T = np.arange(n) * Ts
    for j, which in enumerate(("r", "y")):
        U = np.zeros((2, n))
        U[j, 0] = 1.0
        ref = control.forced_response(sysd, T=T, U=U).outputs[0]
        ours = _impulse_response(dc, n, which)
        np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))


def test_zoh_blocks_equal_sample_system_per_block():
    Ts = 1e-4
    dc = DiscreteController.build(PI.from_params(NOM), SampledSettings(sample_time_s=Ts))
    ref = control.sample_system(control.tf([0.1, 1000.0], [1.0, 0.0]), Ts, method="zoh")
    h = _impulse_response(dc, 50, "r")
    U = np.zeros(50)
    U[0] = 1.0
    yref = control.forced_response(ref, T=np.arange(50) * Ts, U=U).outputs
    np.testing.assert_allclose(h, yref, rtol=1e-12, atol=1e-15)


def test_sampled_loop_approaches_the_continuous_loop():
    c = simulate(FRICTIONLESS, PIDOB.from_params(NOM), Step(5.0), 0.01, output_dt_s=1e-6)
    errs = []
    for Ts in (3e-5, 1e-5, 3e-6):
        r = simulate_sampled(FRICTIONLESS, PIDOB.from_params(NOM), Step(5.0), 0.01,
                             settings=SampledSettings(sample_time_s=Ts), output_dt_s=1e-6)
        errs.append(np.sqrt(np.mean((r.force - np.interp(r.time, c.time, c.force)) ** 2)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.01 * 5.0


def test_voltage_limit_holds_and_anti_windup_recovers_faster():
    vmax = 2.0
    runs = {}
    for aw in (True, False):
        s = SampledSettings(sample_time_s=2e-5, v_max_V=vmax, anti_windup=aw)
        runs[aw] = simulate_sampled(FRICTIONLESS, PI.from_params(NOM), Step(6.0), 0.08, settings=s)
        assert np.max(np.abs(runs[aw].voltage)) <= vmax
        assert runs[aw].meta["saturated_fraction"] > 0
    # 6 N needs about 6/2.03 = 3 V > 2 V: saturated throughout; then the reference drops

    def recovery(reference_drop_at=0.03):
        out = {}
        ref = tsmdob.sim.PiecewiseLinear((0.0, reference_drop_at, reference_drop_at + 1e-9), (6.0, 6.0, 2.0))
        for aw in (True, False):
            s = SampledSettings(sample_time_s=2e-5, v_max_V=vmax, anti_windup=aw)
            r = simulate_sampled(FRICTIONLESS, PIDOB.from_params(NOM), ref, 0.08, settings=s)
            m = r.time > reference_drop_at
            settled = np.abs(r.force[m] - 2.0) < 0.1
            # first time after which the force stays within 0.1 N of the new reference
            idx = np.flatnonzero(~settled)
            tm = r.time[m]
            out[aw] = (np.inf if idx.size and idx[-1] == tm.size - 1
                       else (tm[idx[-1] + 1] if idx.size else tm[0]) - reference_drop_at)
        return out

    t = recovery()
    assert t[True] < t[False]


def test_noise_is_seeded_and_delay_shifts_the_measurement():
    s = SampledSettings(sample_time_s=1e-5, noise_std_N=0.1, noise_seed=7)
    a = simulate_sampled(REAL, PI.from_params(NOM), Step(5.0), 0.002, settings=s)
    b = simulate_sampled(REAL, PI.from_params(NOM), Step(5.0), 0.002, settings=s)
    np.testing.assert_array_equal(a.force, b.force)
    d = simulate_sampled(FRICTIONLESS, "pi", Step(5.0), 0.002, nominal=NOM,
                         settings=SampledSettings(sample_time_s=1e-5, delay_samples=3), output_dt_s=1e-5)
    # the controller sees F_ext three samples late
    np.testing.assert_allclose(d.measurement[3:50], d.force[:47], atol=1e-12)
    q = simulate_sampled(REAL, "pi", Step(5.0), 0.002, nominal=NOM,
                         settings=SampledSettings(sample_time_s=1e-5, adc_resolution_N=0.05), output_dt_s=1e-5)
    np.testing.assert_allclose(q.measurement / 0.05, np.round(q.measurement / 0.05), atol=1e-9)


@pytest.mark.parametrize("kw,match", [
    ({"sample_time_s": 0.0}, r"sampling\.sample_time_s must be > 0"),
    ({"method": "foh"}, r"sampling\.method must be one of"),
    ({"delay_samples": -1}, r"sampling\.delay_samples must be >= 0"),
    ({"v_max_V": -3.0}, r"sampling\.v_max_V must be > 0"),
])
def test_bad_sampling_settings(kw, match):
    with pytest.raises(ValueError, match=match):
        SampledSettings(**kw)


def _compile(tmp_path, real):
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) on this machine")
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-shared", "-fPIC",
                    str(tmp_path / "tsmdob_controller.c"), "-o", str(tmp_path / "libctl.so")], check=True)
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", str(tmp_path / "main.c"),
                    str(tmp_path / "tsmdob_controller.c"), "-o", str(tmp_path / "example")], check=True)
    lib = ctypes.CDLL(str(tmp_path / "libctl.so"))
    t = ctypes.c_double if real == "double" else ctypes.c_float
    lib.tsmdob_step.restype = t
    lib.tsmdob_step.argtypes = [ctypes.c_void_p, t, t]
    lib.tsmdob_d_hat.restype = t
    lib.tsmdob_state_size.restype = ctypes.c_size_t
    return lib


@pytest.mark.parametrize("real,rtol", [("double", 1e-12), ("float", 1e-5)])
@pytest.mark.parametrize("ctrl", [PIDOB.from_params(NOM), PI.from_params(NOM), PDOB.from_params(NOM)],
                         ids=["pi_dob", "pi", "p_dob"])
@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_exported_c_matches_python(tmp_path, real, rtol, ctrl, method):
    settings = SampledSettings(sample_time_s=1e-4, method=method, v_max_V=4.0)
    dc = DiscreteController.build(ctrl, settings)
    export_c(dc, tmp_path, real=real, nominal=NOM)
    lib = _compile(tmp_path, real)
    state = ctypes.create_string_buffer(lib.tsmdob_state_size())
    lib.tsmdob_init(state)
    rng = np.random.default_rng(0)
    seqs = [(np.full(300, 5.0), np.zeros(300)),  # a step that saturates
            (rng.normal(3.0, 2.0, 500), rng.normal(2.0, 1.0, 500))]
    for r_seq, y_seq in seqs:
        dc.reset()
        lib.tsmdob_reset(state)
        py = np.array([dc.step(r, y) for r, y in zip(r_seq, y_seq, strict=True)])
        cu = np.array([(lib.tsmdob_step(state, r, y), lib.tsmdob_d_hat(state))
                       for r, y in zip(r_seq, y_seq, strict=True)])
        scale = np.max(np.abs(py), axis=0) + 1e-300
        assert np.all(np.abs(cu - py) <= rtol * scale)
        assert np.max(np.abs(cu[:, 0])) <= 4.0 * (1 + 1e-7)
    out = subprocess.run([str(tmp_path / "example")], capture_output=True, text=True, check=True).stdout
    # the example closes the loop on P_n discretised exactly at T_s (ZOH): the same loop in
    # Python, y+ = a y + b u with a = exp(-alpha_0 T_s / alpha_1), b = beta_0 (1 - a)/alpha_0
    legend, *lines = out.splitlines()
    assert legend.startswith("# k u_V d_hat_V y_N")
    rows = np.array([[float(x) for x in line.split()] for line in lines])
    assert rows.shape == (50, 4)
    a = math.exp(-NOM.alpha0 / NOM.alpha1 * 1e-4)
    b = NOM.beta0 / NOM.alpha0 * (1.0 - a)
    dc.reset()
    y, expected = 0.0, []
    for _ in range(50):
        u, d_hat = dc.step(5.0, y)
        expected.append((u, d_hat, y))
        y = a * y + b * u
    np.testing.assert_allclose(rows[:, 1:], expected, rtol=max(rtol, 1e-8) * 10, atol=1e-6)


def test_cli_simulate_and_export_with_sampling(tmp_path, capsys):
    cfg = tmp_path / "hw.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\ncontroller = "pi_dob"\n'
                   'duration_s = 0.01\n[reference]\nkind = "step"\namplitude = 5.0\n'
                   '[sampling]\nsample_time_s = 2e-5\nnoise_std_N = 0.05\ndelay_samples = 1\nv_max_V = 6.0\n'
                   'adc_resolution_N = 0.001\n')
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "sim")]) == 0
    import json

    m = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert m["pi_dob"]["rms_voltage_noise_V"] > 0
    assert main(["export-c", str(cfg), "--out", str(tmp_path / "c"), "--float"]) == 0
    text = (tmp_path / "c" / "tsmdob_controller.h").read_text()
    assert "typedef float tsmdob_real;" in text and "2e-05" in text
    bad = tmp_path / "bad.toml"
    bad.write_text('[simulation]\nplant = "lee2025-real"\n[sampling]\nrate = 5\n')
    assert main(["export-c", str(bad), "--out", str(tmp_path / "c2")]) == 2
    assert "unknown key sampling.rate" in capsys.readouterr().err


def test_export_from_a_printed_preset_uses_documented_defaults(tmp_path, capsys):
    assert main(["config", "show", "lee2025-nominal"]) == 0
    cfg = tmp_path / "n.toml"
    cfg.write_text(capsys.readouterr().out)
    assert main(["export-c", str(cfg), "--out", str(tmp_path / "c")]) == 0
    assert "T_s = 0.0001 s, zoh" in capsys.readouterr().out
    # no [simulation]: the default controllers, PI and PI+DOB, each into its own folder
    assert (tmp_path / "c" / "pi" / "tsmdob_controller.h").exists()
    header = (tmp_path / "c" / "pi_dob" / "tsmdob_controller.h").read_text()
    assert "#define TSMDOB_SAMPLE_TIME_S 0.0001" in header and "typedef double tsmdob_real;" in header


@pytest.mark.parametrize("v_max,anti_windup", [(4.0, True), (4.0, False), (math.inf, True)])
def test_float_export_is_single_precision_throughout(tmp_path, v_max, anti_windup):
    # for an FPU without doubles (Cortex-M4F): no double constant, no promotion to double
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) on this machine")
    dc = DiscreteController.build(PIDOB.from_params(NOM), SampledSettings(v_max_V=v_max, anti_windup=anti_windup))
    export_c(dc, tmp_path, real="float", nominal=NOM)
    src = (tmp_path / "tsmdob_controller.c").read_text()
    assert "HUGE_VAL" not in src and "1 ||" not in src and "0 ||" not in src and "1 &&" not in src
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion",
                    "-Wfloat-conversion", "-c", str(tmp_path / "tsmdob_controller.c"), "-o",
                    str(tmp_path / "ctl.o")], check=True)
    lib = _compile(tmp_path, "float")
    state = ctypes.create_string_buffer(lib.tsmdob_state_size())
    lib.tsmdob_init(state)
    dc.reset()
    for r, y in zip(np.full(200, 5.0), np.linspace(0.0, 4.0, 200), strict=True):
        assert lib.tsmdob_step(state, r, y) == pytest.approx(dc.step(r, y)[0], rel=1e-5, abs=1e-6)


def test_float_export_cross_compiles_for_a_cortex_m4f(tmp_path):
    arm = shutil.which("arm-none-eabi-gcc")
    if arm is None:
        pytest.skip("arm-none-eabi-gcc is absent (Debian: apt-get install gcc-arm-none-eabi)")
    dc = DiscreteController.build(PIDOB.from_params(NOM), SampledSettings(v_max_V=12.0))
    export_c(dc, tmp_path, real="float", nominal=NOM)
    subprocess.run([arm, "-std=c99", "-O2", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16",
                    "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-c", str(tmp_path / "tsmdob_controller.c"),
                    "-o", str(tmp_path / "ctl.o")], check=True)
    nm = subprocess.run([shutil.which("arm-none-eabi-nm") or "nm", "-u", str(tmp_path / "ctl.o")],
                        capture_output=True, text=True, check=True).stdout
    assert "__aeabi_d" not in nm  # no software double arithmetic pulled in
