"""lqg and cascade_pi_dob exported to C (both on the raw force and encoder angle), compiled
with the host's C compiler and run on the measurements of the Python sampled-data loop on
docs/examples/rig_structures.toml, sample by sample; their FMUs under fmpy; the CLI's
export-c of the scenario; and the processor-in-the-loop run on the emulated Cortex-M4F."""

import dataclasses
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from c_driver import run_driver

from tsmdob.cli import main
from tsmdob.codegen.c import deviation_form, export_form, lqg_deviation_form, reads_encoder, render_c
from tsmdob.control.contract import Capabilities, capabilities_of
from tsmdob.scenario.config import load_scenario
from tsmdob.sim.sampled import simulate_sampled

STRUCTURES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "rig_structures.toml"
DURATION_S = 0.25  # the ramp to 5 N, the hold and the start of the sine
NAMES = ("lqg", "cascade_pi_dob")

DRIVER = r"""#include <stdio.h>
#include "tsmdob_controller.h"
int main(void)
{
    tsmdob_state st;
    double r, f, a, u;
    tsmdob_init(&st);
    while (scanf("%la %la %la", &r, &f, &a) == 3) {
        u = (double)tsmdob_step(&st, (tsmdob_real)r, (tsmdob_real)f, (tsmdob_real)a);
        printf("%a %a\n", u, (double)tsmdob_d_hat(&st));
    }
    return 0;
}
"""


class Recorder:
    """A controller as the sampled loop runs it, on what it declares it reads (the cascade:
    the loop's speed estimate; lqg: the angle), recording (r, force, angle, speed, u, d_hat)."""

    capabilities = Capabilities(continuous=False, sampled=True,
                                measurements=("force_N", "motor_angle_rad", "motor_speed_rad_per_s"))

    def __init__(self, ctrl, settings):
        self.kind = ctrl.kind
        self.inner = ctrl.sampled_controller(settings)
        self.speed = "motor_speed_rad_per_s" in capabilities_of(ctrl).measurements
        self.rows = []

    def sampled_controller(self, settings):
        return self

    def reset(self):
        self.inner.reset()

    def step(self, r, y):
        u, d = self.inner.step(r, (y[0], y[2] if self.speed else y[1]))
        self.rows.append((r, y[0], y[1], y[2], u, d))
        return u, d


@pytest.fixture(scope="module")
def runs():
    s = load_scenario(STRUCTURES)
    out = {}
    for name in NAMES:
        ctrl = s.controllers()[name]
        rec = Recorder(ctrl, s.sampling)
        simulate_sampled(s.params, rec, s.reference, DURATION_S, settings=s.sampling, coupling=s.coupling,
                         step_s=s.step_s, output_dt_s=s.output_dt_s)
        out[name] = (ctrl, np.asarray(rec.rows))
    return s, out


def compile_and_run(files: dict, inputs, folder: Path) -> np.ndarray:
    # the export's own flags for a Cortex-M4F: no double arithmetic hidden in the float build
    return run_driver(files, DRIVER, inputs, folder, source="tsmdob_controller.c",
                      flags=["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion"])


@pytest.mark.parametrize("name", NAMES)
def test_the_python_export_form_is_the_sampled_loop(runs, name):
    s, by_name = runs
    ctrl, rows = by_name[name]
    form = export_form(ctrl, s.sampling, s.params)
    assert reads_encoder(form)
    u = np.array([form.step(r, (f, a)) for r, f, a in rows[:, :3]])
    scale = np.abs(rows[:, 4]).max()
    assert scale > 1.0 and len(rows) == round(DURATION_S / s.sampling.sample_time_s)
    if name == "lqg":  # the same object
        assert np.array_equal(u[:, 0], rows[:, 4])
    else:  # the DOB's blocks in their modal form: the same map, up to rounding
        assert 0 < np.abs(u[:, 0] - rows[:, 4]).max() <= 1e-9 * scale
        assert np.abs(u[:, 1] - rows[:, 5]).max() <= 1e-9 * np.abs(rows[:, 5]).max()


#: the float C's own arithmetic (inputs a float holds exactly on both sides) against Python in double,
#: as a fraction of the largest |u| over the 0.25 s: measured lqg 4.7e-7, cascade_pi_dob 3.5e-6
OWN = {"lqg": 1e-6, "cascade_pi_dob": 7e-6}
#: the float C on the loop's own (double) measurements: measured lqg 9.0e-6, cascade_pi_dob 2.5e-5, whose
#: floor is the inputs' rounding to float (Python in double on the rounded inputs moves by 9e-6 and 2.2e-5)
UNSPLIT = {"lqg": 1e-5, "cascade_pi_dob": 3e-5}


@pytest.mark.parametrize("name", NAMES)
def test_the_compiled_c_matches_the_sampled_loop_sample_by_sample(runs, name, tmp_path):
    s, by_name = runs
    ctrl, rows = by_name[name]
    u_loop = rows[:, 4]
    scale = np.abs(u_loop).max()
    dbl = compile_and_run(render_c(export_form(ctrl, s.sampling, s.params), real="double"), rows[:, :3],
                          tmp_path / "double")
    double = np.abs(dbl[:, 0] - u_loop).max()
    # measured: lqg 5.6e-14, cascade_pi_dob 7.3e-11 (the loop's DOB blocks are companion forms, the export's modal)
    assert double <= (1e-12 if name == "lqg" else 1e-9) * scale
    assert np.abs(dbl[:, 1] - rows[:, 5]).max() <= 1e-9 * max(np.abs(rows[:, 5]).max(), 1.0)
    flt = compile_and_run(render_c(export_form(ctrl, s.sampling, s.params), real="float"), rows[:, :3],
                          tmp_path / "float")
    unsplit = np.abs(flt[:, 0] - u_loop).max()
    # split: inputs a float holds exactly on both sides, so what is left is the float C's own arithmetic
    as_float = rows[:, :3].astype(np.float32).astype(float)
    py = export_form(ctrl, s.sampling, s.params)
    u_py = np.array([py.step(r, (f, a))[0] for r, f, a in as_float])
    # the C's deviation forms are the Python step's map: its double C on the same inputs (measured lqg 5.6e-14,
    # cascade_pi_dob 3.5e-13, the double's own rounding through the DOB's two integrators)
    same = np.abs(compile_and_run(render_c(export_form(ctrl, s.sampling, s.params), real="double"), as_float,
                                  tmp_path / "same")[:, 0] - u_py).max()
    assert same <= 1e-12 * scale
    own = np.abs(compile_and_run(render_c(export_form(ctrl, s.sampling, s.params), real="float"), as_float,
                                 tmp_path / "split")[:, 0] - u_py).max()
    rounding = np.abs(u_py - u_loop).max()
    print(f"{name} C against the sampled loop over {len(rows)} samples (largest |u| {scale:.3g} V): double "
          f"{double / scale:.2g}, float {unsplit / scale:.2g}, float on float inputs (its own arithmetic) "
          f"{own / scale:.2g}, the inputs' rounding alone {rounding / scale:.2g}")
    # issue 23's 1e-5 in float, on the C's own arithmetic: lqg in its deviation form (the estimate relative to
    # the measured angle, z in place of x_I, the prediction in delta form), cascade_pi_dob with Q P_n^-1 on the
    # force's difference and the DOB's blocks as compensated sums (tsmdob.codegen.c)
    assert 0 < own <= OWN[name] * scale
    assert 0 < unsplit <= UNSPLIT[name] * scale
    # what the float C adds to its own is the inputs' rounding, which moves Python in double as much
    assert unsplit <= own + rounding * 1.01


@pytest.mark.parametrize("anti_windup", [True, False])
@pytest.mark.parametrize("name", NAMES)
def test_the_deviation_forms_saturate_and_hold_as_python_does(runs, name, anti_windup, tmp_path):
    """The loop's measurements replayed with a 3 V limit (saturated on tens to hundreds of
    samples): the anti-windup's holds in the C's deviation forms are those of the Python step,
    and without anti-windup the C compiles warning-free too (the flag it does not read)."""
    s, by_name = runs
    ctrl, rows = by_name[name]
    settings = dataclasses.replace(s.sampling, v_max_V=3.0, anti_windup=anti_windup)
    py = export_form(ctrl, settings, s.params)
    want = np.array([py.step(r, (f, a))[0] for r, f, a in rows[:, :3]])
    assert np.sum(np.abs(want) == 3.0) > 20
    dbl = compile_and_run(render_c(export_form(ctrl, settings, s.params), real="double"), rows[:, :3], tmp_path)
    assert np.abs(dbl[:, 0] - want).max() <= 1e-12 * 3.0  # measured: lqg 1.5e-13, cascade_pi_dob 3.7e-14


@pytest.mark.parametrize("kind", ["pi", "pi_dob", "p_dob", "cascade_pi"])
def test_a_limit_without_anti_windup_compiles_warning_free(runs, kind, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no host C compiler (cc or gcc) on PATH: apt-get install gcc")
    from tsmdob.control.discrete import DiscreteController

    s, _ = runs
    settings = dataclasses.replace(s.sampling, v_max_V=3.0, anti_windup=False)
    if kind == "cascade_pi":
        form = export_form(s.controllers()[kind], settings, s.params)
    else:
        form = DiscreteController.build(kind, settings, s.params, s.nominal)
    for real in ("double", "float"):
        folder = tmp_path / real
        folder.mkdir()
        for fname, text in render_c(form, real=real).items():
            (folder / fname).write_text(text)
        subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion",
                        "-c", "tsmdob_controller.c"], cwd=folder, check=True)


TUNED = STRUCTURES.parent / "rig_lqg_tuned.toml"
TUNED_S = 0.32  # past the sine's first peak (0.25 s) into its fall: the loosening branch


def tuned_lqg_rows(ctrl):
    """The sampled loop of rig_lqg_tuned.toml with ``ctrl`` for TUNED_S: (scenario, recorded
    rows (r, force, angle, speed, u, d_hat), the largest |u|)."""
    s = load_scenario(TUNED)
    rec = Recorder(ctrl, s.sampling)
    simulate_sampled(s.params, rec, s.reference, TUNED_S, settings=s.sampling, coupling=s.coupling,
                     step_s=s.step_s, output_dt_s=s.output_dt_s)
    rows = np.asarray(rec.rows)
    return s, rows, np.abs(rows[:, 4]).max()


def c_against_python(ctrl, s, rows, files, folder):
    """(the double C's largest |u - u_loop|, the float C's own arithmetic: its largest |u| difference
    from the Python step on the same float-rounded inputs) of ``ctrl``'s export."""
    dbl = compile_and_run(files, rows[:, :3], folder / "double")
    as_float = rows[:, :3].astype(np.float32).astype(float)
    form = export_form(ctrl, s.sampling, s.params)
    u_py = np.array([form.step(r, (f, a))[0] for r, f, a in as_float])
    flt = compile_and_run(render_c(form, real="float"), as_float, folder / "float")
    return np.abs(dbl[:, 0] - rows[:, 4]).max(), np.abs(flt[:, 0] - u_py).max()


def test_the_lqg_capstan_branch_in_c_is_the_python_step(tmp_path):
    """lqg with the capstan's branch in its reference input (rig_lqg_tuned.toml, c = 0.2) on the
    loop's own measurements, through the sine's first fall: the double C is the Python step's
    map and the float C's own arithmetic stays within issue 23's 1e-5 of the largest |u|; the
    branch acts (u differs from c = 0's on the same inputs after the peak, not before it)."""
    ctrl = load_scenario(TUNED).controllers()["lqg"]
    assert ctrl.capstan_ff_fraction == 0.2
    s, rows, scale = tuned_lqg_rows(ctrl)
    u_loop = rows[:, 4]
    form = export_form(ctrl, s.sampling, s.params)
    assert form.capstan_exponent == pytest.approx(0.2 * s.nominal.friction_exponent, rel=1e-12)
    assert np.array_equal(np.array([form.step(r, (f, a))[0] for r, f, a in rows[:, :3]]), u_loop)
    plain = export_form(dataclasses.replace(ctrl, capstan_ff_fraction=0.0), s.sampling, s.params)
    du = np.abs(np.array([plain.step(r, (f, a))[0] for r, f, a in rows[:, :3]]) - u_loop)
    k_peak = round(0.25 / s.sampling.sample_time_s)
    assert du[:k_peak].max() == 0.0 and du[k_peak:].max() > 0.1  # the rise is the pulling branch
    dbl, own = c_against_python(ctrl, s, rows, render_c(form, real="double"), tmp_path)
    assert dbl <= 1e-12 * scale
    print(f"lqg with the capstan's branch: double {dbl / scale:.2g}, float's own "
          f"arithmetic {own / scale:.2g} of the largest |u| {scale:.3g} V")
    # measured 8.4e-6 (c = 0 on the same inputs: 5.9e-7): the branch state q = 1 - s is a float
    # accumulator over the fall (ulp(q) ~ 2.4e-7 per sample) and r_eq's rounding meets C_R = 110 V/N
    assert 0 < own <= 1e-5 * scale


def test_the_lqg_integral_dead_zone_in_c_is_the_python_step(tmp_path):
    """rig_lqg_tuned.toml's lqg with an integral dead zone of 0.02 N on the loop's own
    measurements through the ramp, the hold and the sine's first fall: the double C is the
    Python step's map, the float C's own arithmetic within issue 23's 1e-5 of the largest |u|,
    and the band acts (samples inside it; u differs from the servo without it)."""
    ctrl = dataclasses.replace(load_scenario(TUNED).controllers()["lqg"], integral_deadband_N=0.02)
    s, rows, scale = tuned_lqg_rows(ctrl)
    u_loop = rows[:, 4]
    assert np.sum(np.abs(rows[:, 0] - rows[:, 1]) <= 0.02) > 100
    form = export_form(ctrl, s.sampling, s.params)
    assert form.integral_deadband_N == 0.02
    assert np.array_equal(np.array([form.step(r, (f, a))[0] for r, f, a in rows[:, :3]]), u_loop)
    plain = export_form(dataclasses.replace(ctrl, integral_deadband_N=0.0), s.sampling, s.params)
    assert np.abs(np.array([plain.step(r, (f, a))[0] for r, f, a in rows[:, :3]]) - u_loop).max() > 1e-3
    files = render_c(form, real="double")
    assert "DEADBAND" in files["tsmdob_controller.c"] and "DEADBAND" not in render_c(plain)["tsmdob_controller.c"]
    dbl, own = c_against_python(ctrl, s, rows, files, tmp_path)
    assert dbl <= 1e-12 * scale
    print(f"lqg with the dead zone: double {dbl / scale:.2g}, float's own "
          f"arithmetic {own / scale:.2g} of the largest |u| {scale:.3g} V")
    assert 0 < own <= 1e-5 * scale


def test_deviation_form_is_the_same_map():
    rng = np.random.default_rng(1)
    A = np.diag([0.998, 0.95])
    B, C, D = np.array([[1.0], [1.0]]), np.array([[-3e-5, 3e-5]]), np.array([[0.0137]])
    A1, Bs, C1, D1, g = deviation_form((A, B, C, D))
    assert g == pytest.approx(float((C @ np.linalg.solve(np.eye(2) - A, B) + D)[0, 0]), abs=1e-18)
    w = rng.normal(size=500) + 3.0
    x, dev, w_prev, out = np.zeros(2), np.zeros(2), 0.0, []
    for wk in w:
        out.append(((C @ x)[0] + D[0, 0] * wk, (C1 @ dev)[0] + D1[0, 0] * (wk - w_prev) + g * w_prev))
        x = A @ x + B[:, 0] * wk
        dev = A1 @ dev + Bs[:, 0] * (wk - w_prev)
        w_prev = wk
    out = np.array(out)
    assert np.abs(out[:, 0] - out[:, 1]).max() <= 1e-14
    assert deviation_form((np.eye(1), B[:1], C[:, :1], D)) is None  # a pole at z = 1 has no steady state


def test_the_lqg_deviation_forms_angle_direction(runs):
    s, by_name = runs
    d = export_form(by_name["lqg"][0], s.sampling, s.params).design
    f = lqg_deviation_form(d)
    assert float(d.C[1] @ f["G"]) == pytest.approx(1.0, abs=1e-15)
    assert f["C_R"] == pytest.approx(d.N_u + float(d.K_x @ d.N_x), rel=1e-15)


def test_export_c_cli_writes_the_rig_structures(tmp_path, capsys):
    s = load_scenario(STRUCTURES)
    assert main(["export-c", str(STRUCTURES), "--out", str(tmp_path / "c"), "--float"]) == 0
    out = capsys.readouterr().out
    for name in s.controllers():
        assert f"{name} controller" in out
        header = (tmp_path / "c" / name / "tsmdob_controller.h").read_text()
        assert "tsmdob_real force_N, tsmdob_real motor_angle_rad" in header and "TSMDOB_ENCODER_RAD_PER_COUNT" in header
    assert "the observer is in the C" in out and "the speed estimator is in the C" in out
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no host C compiler (cc or gcc) on PATH: apt-get install gcc")
    for name in NAMES:
        c = tmp_path / "c" / name
        subprocess.run([cc, "-std=c99", "-O2", "main.c", "tsmdob_controller.c", "-o", "example", "-lm"], cwd=c,
                       check=True)
        lines = subprocess.run(["./example"], cwd=c, capture_output=True, text=True, check=True).stdout.splitlines()
        assert len(lines) == 51 and lines[0].startswith("# k u_V"), name
        # against the design model the force rises toward the 5 N reference (the loop works in the example)
        column = 2 if name == "lqg" else 3
        assert 0 < float(lines[-1].split()[column]) < 10, (name, lines[-1])


def _fmpy():
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc) for the FMU's binary: apt-get install gcc")
    return pytest.importorskip("fmpy", reason="fmpy not installed: pip install fmpy (in the test extra)")


def _signals(rows, Ts):
    n = len(rows)
    t = np.arange(n + 1) * Ts
    ext = np.vstack([rows[:, :3], rows[-1:, :3]])
    return np.array([tuple(x) for x in np.column_stack([t, ext])],
                    dtype=[("time", float), ("reference_N", float), ("force_N", float), ("motor_angle_rad", float)])


def test_the_fmus_validate_and_match_the_sampled_loop(runs, tmp_path, capsys):
    fmpy = _fmpy()
    from fmpy.validation import validate_fmu

    s, by_name = runs
    assert main(["export-fmu", str(STRUCTURES), "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    Ts = s.sampling.sample_time_s
    for name in NAMES:
        ctrl, rows = by_name[name]
        path = tmp_path / "f" / f"tsmdob_{name}.fmu"
        assert validate_fmu(str(path)) == []
        md = fmpy.read_model_description(str(path))
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        outputs = {v.name for v in md.modelVariables if v.causality == "output"}
        params = {v.name for v in md.modelVariables if v.causality == "parameter"}
        assert inputs == {"reference_N", "force_N", "motor_angle_rad"}
        if name == "lqg":  # its design is fixed at export; it estimates no speed of its own
            assert params == set() and outputs == {"voltage_V", "d_hat_V"}
        else:
            assert "tau_Q_s" in params and "speed_estimate_rad_per_s" in outputs
        res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=len(rows) * Ts, step_size=Ts, output_interval=Ts,
                                input=_signals(rows, Ts), output=["voltage_V", "d_hat_V"])
        scale = np.abs(rows[:, 4]).max()
        # read after each fmi2DoStep(t_k, T_s): the row at t_(k+1) holds u[k]
        diff = np.abs(res["voltage_V"][1:] - rows[:, 4]).max()
        print(f"{name} FMU against the sampled loop: {diff / scale:.2g} of the largest |u|")
        # lqg: its fixed coefficients, measured 8e-14; cascade_pi_dob: the tunable C realises Q P_n^-1 from the
        # gains in its companion form, whose poles 0.998 and 0.953 and zero at z = 1 cost digits even in
        # double (measured 8.4e-9)
        assert diff <= (1e-9 if name == "lqg" else 1e-7) * scale, name
    assert "lqg controller" in out and "parameters none" in out


CHANGED = {"k_Pf_rad_per_Ns": 0.3, "k_Pw_Vs_per_rad": 30.0, "k_Iw_V_per_rad": 15000.0, "tau_Q_s": 0.03}


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_the_dob_cascades_gains_and_tau_are_parameters_that_act_as_in_python(runs, tmp_path, method):
    fmpy = _fmpy()
    from fmpy.validation import validate_fmu

    from tsmdob.codegen.fmu import build_fmu
    from tsmdob.codegen.tunable_c import tunable_controller
    from tsmdob.control.qfilter import QFilter

    s, by_name = runs
    ctrl, rows = by_name["cascade_pi_dob"]
    sampling = dataclasses.replace(s.sampling, method=method)
    dc = export_form(ctrl, sampling, s.params)
    tc = tunable_controller(ctrl, sampling, dc.kind, gear_ratio=s.params.motor.gear_ratio)
    path = build_fmu(dc, tmp_path / "c.fmu", tunable=tc)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    defaults = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert defaults["tau_Q_s"] == ctrl.q.tau_s and set(CHANGED) <= set(defaults)
    Ts = s.sampling.sample_time_s
    sig = _signals(rows, Ts)
    got = {}
    for label, values in (("exported", {}), ("changed", CHANGED)):
        res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=len(rows) * Ts, step_size=Ts,
                                output_interval=Ts, input=sig, output=["voltage_V", "d_hat_V"], start_values=values)
        v = {**defaults, **values}
        cascade = dataclasses.replace(ctrl.cascade, force_kp_rad_per_Ns=v["k_Pf_rad_per_Ns"],
                                      speed_kp_Vs_per_rad=v["k_Pw_Vs_per_rad"], speed_ki_V_per_rad=v["k_Iw_V_per_rad"])
        q = QFilter(ctrl.q.numerator, ctrl.q.denominator, v["tau_Q_s"])
        py = export_form(dataclasses.replace(ctrl, cascade=cascade, q=q), sampling, s.params)
        want = np.array([py.step(r, (f, a)) for r, f, a in rows[:, :3]])
        have = np.column_stack([res["voltage_V"][1:], res["d_hat_V"][1:]])
        scale = np.abs(want).max(axis=0)
        err = np.abs(have - want).max(axis=0) / scale
        print(f"cascade_pi_dob FMU, {method}, {label}: largest difference / largest value {err} (voltage, d_hat)")
        assert np.all(err <= 1e-7), (label, err)  # the companion form's digits, as above
        got[label] = want
    assert np.abs(got["changed"][:, 0] - got["exported"][:, 0]).max() > 0.1  # the parameters matter


def test_the_rig_structures_run_on_the_emulated_cortex_m4f(tmp_path):
    from test_pil import need_toolchain

    from tsmdob.scenario.pil import run_pil

    need_toolchain()
    for name in NAMES:
        rep = run_pil(STRUCTURES, controller=name, duration_s=0.02, out_dir=tmp_path / name,
                      echo=lambda *a: None)[name]
        bud = rep["budget"]
        print(f"{name} on the Cortex-M4F: {rep['samples']} samples, {rep['max_command_difference_V']:.3g} V "
              f"({rep['max_command_difference_relative']:.2g} of the largest |u|) from Python on the same "
              f"measurements, {rep['max_run_force_difference_N']:.3g} N between the runs, "
              f"{bud['instructions_min']}-{bud['instructions_max']} instructions per step "
              f"({100 * bud['budget_fraction']:.2g} % of T_s at {bud['clock_hz'] / 1e6:g} MHz)")
        assert rep["samples"] == 200
        assert 0 < rep["max_command_difference_relative"] < 1e-4  # float32 against double
        assert rep["max_run_force_difference_N"] < 0.01
        assert rep["metrics_pil"]["rms_error_N"] == pytest.approx(rep["metrics_python"]["rms_error_N"], rel=0.02)
        assert bud["fits"] and 20 < bud["instructions_max"] < 400 and bud["budget_fraction"] < 0.1
        main_c = (tmp_path / name / name / "firmware" / "pil_main.c").read_text()
        assert "from_bits(ab)" in main_c


def test_the_fmu_of_lqg_with_the_capstan_branch_matches_the_sampled_loop(tmp_path, capsys):
    """rig_lqg_tuned.toml's lqg (c = 0.2) as an FMU on the loop's own inputs through the sine's
    first fall: the branch's state machine runs in the FMU's C as in Python."""
    fmpy = _fmpy()
    from fmpy.validation import validate_fmu

    s = load_scenario(TUNED)
    ctrl = s.controllers()["lqg"]
    rec = Recorder(ctrl, s.sampling)
    simulate_sampled(s.params, rec, s.reference, TUNED_S, settings=s.sampling, coupling=s.coupling,
                     step_s=s.step_s, output_dt_s=s.output_dt_s)
    rows = np.asarray(rec.rows)
    assert main(["export-fmu", str(TUNED), "--out", str(tmp_path / "f")]) == 0
    assert "lqg controller" in capsys.readouterr().out
    path = tmp_path / "f" / "tsmdob_lqg.fmu"
    assert validate_fmu(str(path)) == []
    Ts = s.sampling.sample_time_s
    res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=len(rows) * Ts, step_size=Ts, output_interval=Ts,
                            input=_signals(rows, Ts), output=["voltage_V"])
    scale = np.abs(rows[:, 4]).max()
    diff = np.abs(res["voltage_V"][1:] - rows[:, 4]).max()
    print(f"lqg with the capstan branch, FMU against the sampled loop: {diff / scale:.2g} of the largest |u|")
    assert diff <= 1e-9 * scale
