"""cascade_pi exported to C (its encoder form: the speed estimator with the cascade, on the
raw force and encoder angle), compiled with the host's C compiler and run on the
measurements of the Python sampled-data loop on docs/examples/rig_cascade.toml, sample by
sample; the CLI's export-c of it; and its one-line refusals."""

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from c_driver import run_driver

from tsmdob.cli import main
from tsmdob.codegen.c import export_form, render_c
from tsmdob.control.cascade import EncoderCascade
from tsmdob.control.contract import Capabilities
from tsmdob.scenario.config import load_scenario
from tsmdob.sim.sampled import simulate_sampled

RIG = Path(__file__).resolve().parents[2] / "docs" / "examples" / "rig_cascade.toml"
DURATION_S = 0.25  # the ramp to 5 N, the hold and the start of the sine

DRIVER = r"""#include <stdio.h>
#include "tsmdob_controller.h"
int main(void)
{
    tsmdob_state st;
    double r, f, a, u;
    tsmdob_init(&st);
    while (scanf("%la %la %la", &r, &f, &a) == 3) {
        u = (double)tsmdob_step(&st, (tsmdob_real)r, (tsmdob_real)f, (tsmdob_real)a);
        printf("%a %a\n", u, (double)tsmdob_speed_estimate(&st));
    }
    return 0;
}
"""


class Recorder:
    """cascade_pi as the sampled loop runs it (on the loop's speed estimate), recording
    what the loop passed: (r, force, encoder angle, speed estimate, voltage)."""

    kind = "cascade_pi"
    capabilities = Capabilities(continuous=False, sampled=True,
                                measurements=("force_N", "motor_angle_rad", "motor_speed_rad_per_s"))

    def __init__(self, inner):
        self.inner, self.rows = inner, []

    def sampled_controller(self, settings):
        return self

    def reset(self):
        self.inner.reset()

    def step(self, r, y):
        u, d = self.inner.step(r, (y[0], y[2]))
        self.rows.append((r, y[0], y[1], y[2], u))
        return u, d


@pytest.fixture(scope="module")
def rig_run():
    s = load_scenario(RIG)
    ctrl = s.controllers()["cascade_pi"]
    rec = Recorder(ctrl.sampled_controller(s.sampling))
    simulate_sampled(s.params, rec, s.reference, DURATION_S, settings=s.sampling, coupling=s.coupling,
                     step_s=s.step_s, output_dt_s=s.output_dt_s)
    return s, ctrl, np.asarray(rec.rows)


def run_c(files: dict, rows, folder: Path) -> np.ndarray:
    return run_driver(files, DRIVER, rows[:, :3], folder, source="tsmdob_controller.c",
                      flags=["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"])


def test_the_python_encoder_form_is_the_sampled_loop(rig_run):
    s, ctrl, rows = rig_run
    ec = export_form(ctrl, s.sampling, s.params)
    assert isinstance(ec, EncoderCascade) and ec.measurements == ("force_N", "motor_angle_rad")
    # the angle the loop passed is whole encoder counts of theta_l
    counts = rows[:, 2] / ec.encoder_resolution_rad
    assert np.allclose(counts, np.round(counts), atol=1e-6) and np.ptp(counts) > 100
    u = np.array([ec.step(r, (f, a))[0] for r, f, a in rows[:, :3]])
    assert np.array_equal(u, rows[:, 4])


def test_the_compiled_c_matches_the_sampled_loop_sample_by_sample(rig_run, tmp_path):
    s, ctrl, rows = rig_run
    ec = export_form(ctrl, s.sampling, s.params)
    u_ref, w_ref = rows[:, 4], rows[:, 3]
    scale = np.abs(u_ref).max()
    assert scale > 1.0 and len(rows) == round(DURATION_S / s.sampling.sample_time_s)
    dbl = run_c(render_c(ec, real="double"), rows, tmp_path / "double")
    assert np.max(np.abs(dbl[:, 0] - u_ref)) <= 1e-12 * scale
    assert np.max(np.abs(dbl[:, 1] - w_ref)) <= 1e-12 * np.abs(w_ref).max()
    flt = run_c(render_c(ec, real="float"), rows, tmp_path / "float")
    # float32 on the same measurements: within 5e-5 of the largest |u| (measured: 1.2e-4 V of 6.6 V, 1.8e-5;
    # the reference's rounding to float at the input, see the next test)
    diff = np.max(np.abs(flt[:, 0] - u_ref))
    print(f"cascade_pi C against the sampled loop over {len(rows)} samples: double "
          f"{np.max(np.abs(dbl[:, 0] - u_ref)):.3g} V, float {diff:.3g} V (largest |u| {scale:.3g} V)")
    assert 0 < diff <= 5e-5 * scale


def test_the_float_cs_difference_is_the_reference_rounded_to_float_not_its_arithmetic(rig_run, tmp_path):
    """Where the float C's 1.8e-5 comes from. Fed inputs a float holds exactly (the loop's
    measurements rounded to float32), the float C matches the Python cascade in double on
    those inputs within 1e-5 of the largest |u|: its own arithmetic, the integrators'
    accumulated rounding included. What is left is the rounding of the reference itself
    (up to half a float step, 2.4e-7 N, just below 8 N), which the controller amplifies by
    its gain on a change of r within one sample, K_Pw (K_ff / T_s + K_Pf) = 279 V/N (the
    feedforward differences two such roundings): the Python controller in double, fed the
    float-rounded reference alone, moves as much as the float C does."""
    s, ctrl, rows = rig_run
    u_loop = rows[:, 4]
    scale = np.abs(u_loop).max()
    as_float = rows[:, :3].astype(np.float32).astype(float)
    py = export_form(ctrl, s.sampling, s.params)
    u_py = np.array([py.step(r, (f, a))[0] for r, f, a in as_float])
    flt = run_c(render_c(export_form(ctrl, s.sampling, s.params), real="float"), as_float, tmp_path / "float")
    own = np.max(np.abs(flt[:, 0] - u_py))
    inputs = np.max(np.abs(u_py - u_loop))
    py = export_form(ctrl, s.sampling, s.params)
    r_only = np.array([py.step(r, (f, a))[0] for r, (f, a) in zip(as_float[:, 0], rows[:, 1:3], strict=True)])
    by_r = np.max(np.abs(r_only - u_loop))
    print(f"cascade_pi float C over {len(rows)} samples: its own arithmetic {own:.3g} V ({own / scale:.2g}); "
          f"the inputs' rounding to float {inputs:.3g} V, of which the reference's {by_r:.3g} V")
    assert 0 < own <= 1e-5 * scale  # measured 4.5e-6 V, 6.9e-7
    assert by_r >= 0.8 * inputs and inputs > 5 * own  # measured 1.19e-4 V, 1.19e-4 V


def test_export_c_cli_writes_the_cascade_with_its_encoder_input(tmp_path, capsys):
    assert main(["export-c", str(RIG), "--out", str(tmp_path / "c"), "--float"]) == 0
    out = capsys.readouterr().out
    assert "cascade_pi controller" in out and "motor_angle_rad" in out
    header = (tmp_path / "c" / "tsmdob_controller.h").read_text()
    assert "tsmdob_real force_N, tsmdob_real motor_angle_rad" in header and "TSMDOB_ENCODER_RAD_PER_COUNT" in header
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no host C compiler (cc or gcc) on PATH: apt-get install gcc")
    c = tmp_path / "c"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-c",
                    "tsmdob_controller.c"], cwd=c, check=True)
    subprocess.run([cc, "-std=c99", "-O2", "main.c", "tsmdob_controller.c", "-o", "example", "-lm"], cwd=c, check=True)
    lines = subprocess.run(["./example"], cwd=c, capture_output=True, text=True, check=True).stdout.splitlines()
    assert len(lines) == 51 and lines[0].startswith("# k u_V w_hat")
    # against the design model the force rises toward the reference (the loop works in the example)
    assert 0 < float(lines[-1].split()[3]) < 10


def test_the_cascade_on_a_coupling_without_a_shaft_is_one_line(tmp_path, capsys):
    text = RIG.read_text().replace('coupling = "dynamic"', 'coupling = "stall"')
    path = tmp_path / "stall.toml"
    path.write_text(text)
    assert main(["export-c", str(path), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "reads the motor encoder" in err and "'stall' coupling" in err


def test_the_cascade_fmu_validates_has_an_input_per_measurement_and_matches_the_loop(rig_run, tmp_path, capsys):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc) for the FMU's binary: apt-get install gcc")
    fmpy = pytest.importorskip("fmpy", reason="fmpy not installed: pip install fmpy (in the test extra)")
    from fmpy.validation import validate_fmu

    s, ctrl, rows = rig_run
    assert main(["export-fmu", str(RIG), "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    assert "inputs reference_N, force_N, motor_angle_rad" in out and "speed_estimate_rad_per_s" in out
    path = tmp_path / "f" / "tsmdob_cascade_pi.fmu"
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert inputs == {"reference_N", "force_N", "motor_angle_rad"}
    Ts = s.sampling.sample_time_s
    n = len(rows)
    t = np.arange(n + 1) * Ts
    ext = np.vstack([rows[:, :3], rows[-1:, :3]])
    sig = np.array([tuple(x) for x in np.column_stack([t, ext])],
                   dtype=[("time", float), ("reference_N", float), ("force_N", float), ("motor_angle_rad", float)])
    res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=n * Ts, step_size=Ts, output_interval=Ts,
                            input=sig, output=["voltage_V", "speed_estimate_rad_per_s"])
    # read after each fmi2DoStep(t_k, T_s): the row at t_(k+1) holds u[k]
    np.testing.assert_allclose(res["voltage_V"][1:], rows[:, 4], rtol=0, atol=1e-12 * np.abs(rows[:, 4]).max())
    np.testing.assert_allclose(res["speed_estimate_rad_per_s"][1:], rows[:, 3], rtol=0, atol=1e-12)


# ---- the cascade's gains as FMU parameters ---------------------------------------------------
CHANGED = {"k_Pf_rad_per_Ns": 0.4, "k_If_rad_per_Ns2": 30.0, "k_Pw_Vs_per_rad": 25.0, "k_Iw_V_per_rad": 8000.0,
           "k_ff_rad_per_N": 1e-3, "tau_w_s": 2e-4}


def _python_cascade(s, ctrl, sampling, values):
    """The sampled loop's cascade (its encoder form) built with the FMU parameters ``values``."""
    import dataclasses

    c = dataclasses.replace(ctrl, force_kp_rad_per_Ns=values["k_Pf_rad_per_Ns"],
                            force_ki_rad_per_Ns2=values["k_If_rad_per_Ns2"],
                            speed_kp_Vs_per_rad=values["k_Pw_Vs_per_rad"], speed_ki_V_per_rad=values["k_Iw_V_per_rad"],
                            speed_feedforward_rad_per_N=values["k_ff_rad_per_N"])
    st = dataclasses.replace(sampling, speed_filter_time_constant_s=values["tau_w_s"])
    return export_form(c, st, s.params)


@pytest.mark.parametrize("method, v_max", [("zoh", float("inf")), ("tustin", 3.0), ("backward_euler", 3.0)])
def test_the_cascade_fmus_gains_are_parameters_and_changed_ones_act_as_in_python(rig_run, tmp_path, method, v_max):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc) for the FMU's binary: apt-get install gcc")
    fmpy = pytest.importorskip("fmpy", reason="fmpy not installed: pip install fmpy (in the test extra)")
    import dataclasses

    from fmpy.validation import validate_fmu

    from tsmdob.codegen.fmu import build_fmu
    from tsmdob.codegen.tunable_c import tunable_controller

    s, ctrl, rows = rig_run
    sampling = dataclasses.replace(s.sampling, method=method, v_max_V=v_max)
    dc = export_form(ctrl, sampling, s.params)
    tc = tunable_controller(ctrl, sampling, dc.kind, gear_ratio=s.params.motor.gear_ratio)
    path = build_fmu(dc, tmp_path / "c.fmu", tunable=tc)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    defaults = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert set(defaults) == set(CHANGED) | {"v_max_V"}
    # the defaults are the scenario's [controller] gains and sampling.speed_filter_time_constant_s
    assert defaults["k_Pw_Vs_per_rad"] == s.params.controller.speed_proportional_gain_Vs_per_rad
    assert defaults["tau_w_s"] == s.sampling.speed_filter_time_constant_s
    Ts = s.sampling.sample_time_s
    n = len(rows)
    t = np.arange(n + 1) * Ts
    ext = np.vstack([rows[:, :3], rows[-1:, :3]])
    sig = np.array([tuple(x) for x in np.column_stack([t, ext])],
                   dtype=[("time", float), ("reference_N", float), ("force_N", float), ("motor_angle_rad", float)])
    runs = {}
    for label, values in (("exported", defaults), ("changed", {**defaults, **CHANGED})):
        res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=n * Ts, step_size=Ts, output_interval=Ts,
                                input=sig, output=["voltage_V", "speed_estimate_rad_per_s"],
                                start_values={} if label == "exported" else CHANGED)
        py = _python_cascade(s, ctrl, sampling, values)
        want = np.array([(py.step(r, (f, a))[0], py.speed_estimate) for r, f, a in rows[:, :3]])
        got = np.column_stack([res["voltage_V"][1:], res["speed_estimate_rad_per_s"][1:]])
        scale = np.abs(want).max(axis=0)
        print(f"cascade FMU, {method}, {label} gains: largest difference / largest value "
              f"{np.abs(got - want).max(axis=0) / scale} (voltage, speed estimate)")
        assert np.all(np.abs(got - want).max(axis=0) <= 1e-9 * scale), (label, np.abs(got - want).max(axis=0))
        runs[label] = want
    assert np.abs(runs["changed"][:, 0] - runs["exported"][:, 0]).max() > 0.1  # the gains matter
    if math.isfinite(v_max):
        assert np.abs(runs["changed"][:, 0]).max() == v_max  # the limit and the anti-windup act


def test_a_bad_cascade_gain_is_refused_at_initialisation(rig_run, tmp_path):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc) for the FMU's binary: apt-get install gcc")
    fmpy = pytest.importorskip("fmpy", reason="fmpy not installed: pip install fmpy (in the test extra)")
    from fmpy import extract
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    from tsmdob.codegen.fmu import build_fmu
    from tsmdob.codegen.tunable_c import tunable_controller

    s, ctrl, _ = rig_run
    dc = export_form(ctrl, s.sampling, s.params)
    path = build_fmu(dc, tmp_path / "c.fmu",
                     tunable=tunable_controller(ctrl, s.sampling, dc.kind, gear_ratio=s.params.motor.gear_ratio))
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="tsmdob_cascade_pi",
                    instanceName="c")
    fmu.instantiate(loggingOn=True, callbacks=None)
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([vr["tau_w_s"]], [-1e-4])
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setReal([vr["k_Pw_Vs_per_rad"]], [1.0])
    assert fmu.getReal([vr["k_Pw_Vs_per_rad"]]) == [s.params.controller.speed_proportional_gain_Vs_per_rad]
    fmu.terminate()
    fmu.freeInstance()
