"""``tsmdob export-fmu``: the sampled-data controller as an FMI 2.0 co-simulation FMU,
checked with fmpy (its model-description validation and ``simulate_fmu``)."""

import shutil
import zipfile

import numpy as np
import pytest

from tsmdob.cli import main
from tsmdob.codegen.fmu import build_fmu
from tsmdob.control.discrete import DiscreteController, SampledSettings
from tsmdob.params import load_preset

NOM = load_preset("lee2025-nominal")
TS = 1e-4


def need():
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc) for the FMU's binary: apt-get install gcc")
    return pytest.importorskip("fmpy", reason="fmpy not installed: pip install fmpy (in the test extra)")


@pytest.mark.parametrize("kind", ["pi", "pi_dob", "p_dob"])
def test_the_fmu_validates_and_simulates_like_the_python_controller(kind, tmp_path):
    fmpy = need()
    from fmpy.validation import validate_fmu

    dc = DiscreteController.build(kind, SampledSettings(sample_time_s=TS, v_max_V=3.0), NOM, NOM)
    path = build_fmu(dc, tmp_path / f"{kind}.fmu")
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == f"tsmdob_{kind}"
    assert {v.name for v in md.modelVariables} == {"reference_N", "measurement_N", "voltage_V", "d_hat_V"}
    n = 300
    t = np.arange(n + 1) * TS
    y = 3.0 + 3.0 * np.sin(0.05 * np.arange(n + 1))
    sig = np.array(list(zip(t, np.full(n + 1, 5.0), y, strict=True)),
                   dtype=[("time", float), ("reference_N", float), ("measurement_N", float)])
    res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=n * TS, step_size=TS, output_interval=TS, input=sig,
                            output=["voltage_V", "d_hat_V"])
    expected = np.array([dc.step(5.0, float(v)) for v in y[:n]])
    assert np.abs(expected[:, 0]).max() == 3.0  # the limit acts
    # read after each fmi2DoStep(t_k, T_s): the row at t_(k+1) holds u[k]
    np.testing.assert_allclose(res["voltage_V"][1:], expected[:, 0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res["d_hat_V"][1:], expected[:, 1], rtol=1e-12, atol=1e-12)


def test_a_master_that_sets_the_measurement_first_reads_that_samples_command(tmp_path):
    """Gauss-Seidel: set y(t_k), read u[k], step; a closed loop with a first-order plant, as the C example."""
    need()
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    dc = DiscreteController.build("pi_dob", SampledSettings(sample_time_s=TS), NOM, NOM)
    path = build_fmu(dc, tmp_path / "c.fmu")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="tsmdob_pi_dob",
                    instanceName="c")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    a = np.exp(-NOM.alpha0 / NOM.alpha1 * TS)
    b = NOM.beta0 / NOM.alpha0 * (1.0 - a)
    y_f = y_p = 0.0
    for k in range(200):
        fmu.setReal([vr["reference_N"], vr["measurement_N"]], [5.0, y_f])
        u_f = fmu.getReal([vr["voltage_V"]])[0]
        fmu.doStep(currentCommunicationPoint=k * TS, communicationStepSize=TS)
        u_p = dc.step(5.0, y_p)[0]
        assert u_f == pytest.approx(u_p, rel=1e-12, abs=1e-12)
        y_f, y_p = a * y_f + b * u_f, a * y_p + b * u_p
    assert y_f == pytest.approx(5.0, rel=0.05)
    fmu.terminate()
    fmu.freeInstance()


def test_cli_export_fmu(tmp_path, capsys):
    need()
    cfg = tmp_path / "s.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\n'
                   'controller = ["pi", "pi_dob", "p_dob"]\n[sampling]\nsample_time_s = 2e-4\n')
    assert main(["export-fmu", str(cfg), "--out", str(tmp_path / "f")]) == 0
    assert "wrote tsmdob_pi_dob.fmu" in capsys.readouterr().out
    with zipfile.ZipFile(tmp_path / "f" / "tsmdob_pi_dob.fmu") as z:
        names = set(z.namelist())
        assert 'stepSize="0.0002"' in z.read("modelDescription.xml").decode()
    # a scenario's PI+DOB has its gains as parameters: the tunable C discretises them
    assert {"modelDescription.xml", "sources/fmu.c", "sources/tsmdob_tunable.c", "sources/tsmdob_tunable.h",
            "binaries/linux64/tsmdob_pi_dob.so"} <= names
    assert (tmp_path / "f" / "tsmdob_pi.fmu").is_file() and (tmp_path / "f" / "tsmdob_p_dob.fmu").is_file()
    bad = tmp_path / "bad.toml"
    bad.write_text('[simulation]\nplant = "lee2025-real"\ncontroller = "pi_capstan_ff"\n')
    assert main(["export-fmu", str(bad), "--out", str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "export-fmu writes controllers with an exported form" in err
    assert not (tmp_path / "g").exists()


# ---- the gains as FMU parameters ---------------------------------------------------------
def _sine_run(fmpy, path, n=300, params=None):
    t = np.arange(n + 1) * TS
    y = 3.0 + 3.0 * np.sin(0.05 * np.arange(n + 1))
    sig = np.array(list(zip(t, np.full(n + 1, 5.0), y, strict=True)),
                   dtype=[("time", float), ("reference_N", float), ("measurement_N", float)])
    res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=n * TS, step_size=TS, output_interval=TS,
                            input=sig, output=["voltage_V", "d_hat_V"], start_values=params or {})
    return y[:n], np.column_stack([res["voltage_V"][1:], res["d_hat_V"][1:]])


def _controllers(kp, ki, tau):
    from tsmdob.control.controllers import PDOB, PI, PIDOB
    from tsmdob.control.qfilter import QFilter

    q = QFilter.binomial(2, 1, tau)  # a second-order Q: the DOB's blocks are of order 2 and 3
    return {"pi": PI(kp, ki), "pi_dob": PIDOB(PI(kp, ki), NOM, q), "p_dob": PDOB(kp, NOM, q)}


@pytest.mark.parametrize("method", ["zoh", "tustin", "backward_euler"])
@pytest.mark.parametrize("kind", ["pi", "pi_dob", "p_dob"])
def test_the_gains_are_fmu_parameters_and_setting_one_acts_as_in_python(kind, method, tmp_path):
    fmpy = need()
    from fmpy.validation import validate_fmu

    from tsmdob.codegen.tunable_c import tunable_controller

    st = SampledSettings(sample_time_s=TS, method=method, v_max_V=6.0)
    kp, ki, tau = NOM.controller.proportional_gain_V_per_N, NOM.controller.integral_gain_V_per_Ns, 1e-3
    obj = _controllers(kp, ki, tau)[kind]
    dc = DiscreteController.build(obj, st)
    path = build_fmu(dc, tmp_path / f"{kind}.fmu", tunable=tunable_controller(obj, st, dc.kind))
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    params = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert params["k_P_V_per_N"] == kp and params["v_max_V"] == 6.0
    assert ("k_I_V_per_Ns" in params) == (kind != "p_dob") and ("tau_Q_s" in params) == (kind != "pi")
    # the exported gains: the Python controller's commands
    y, got = _sine_run(fmpy, path)
    want = np.array([dc.step(5.0, float(v)) for v in y])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # other gains, set before initialisation: the Python controller designed with them
    new = {"k_P_V_per_N": 2.5 * kp}
    if kind != "p_dob":
        new["k_I_V_per_Ns"] = 0.4 * ki
    if kind != "pi":
        new["tau_Q_s"] = 2.5e-3
    y, got2 = _sine_run(fmpy, path, params=new)
    other = _controllers(new["k_P_V_per_N"], new.get("k_I_V_per_Ns", ki), new.get("tau_Q_s", tau))[kind]
    dc2 = DiscreteController.build(other, st)
    want2 = np.array([dc2.step(5.0, float(v)) for v in y])
    assert np.abs(want2[:, 0] - want[:, 0]).max() > 0.1  # the gains matter
    np.testing.assert_allclose(got2, want2, rtol=1e-9, atol=1e-9)


def test_a_bad_gain_is_refused_at_initialisation_and_gains_are_fixed_after_it(tmp_path):
    fmpy = need()
    from fmpy import extract
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    from tsmdob.codegen.tunable_c import tunable_controller

    st = SampledSettings(sample_time_s=TS)
    obj = _controllers(0.1, 1000.0, 1e-3)["pi_dob"]
    dc = DiscreteController.build(obj, st)
    path = build_fmu(dc, tmp_path / "c.fmu", tunable=tunable_controller(obj, st, dc.kind))
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="tsmdob_pi_dob",
                    instanceName="c")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([vr["tau_Q_s"]], [-1e-3])
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setReal([vr["k_P_V_per_N"]], [1.0])
    fmu.terminate()
    fmu.freeInstance()
