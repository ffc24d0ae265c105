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
    cfg.write_text('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\ncontroller = ["pi", "pi_dob"]\n'
                   "[sampling]\nsample_time_s = 2e-4\n")
    assert main(["export-fmu", str(cfg), "--out", str(tmp_path / "f")]) == 0
    assert "wrote tsmdob_pi_dob.fmu" in capsys.readouterr().out
    with zipfile.ZipFile(tmp_path / "f" / "tsmdob_pi_dob.fmu") as z:
        names = set(z.namelist())
        assert 'stepSize="0.0002"' in z.read("modelDescription.xml").decode()
    assert {"modelDescription.xml", "sources/fmu.c", "sources/tsmdob_controller.c", "sources/tsmdob_controller.h",
            "binaries/linux64/tsmdob_pi_dob.so"} <= names
    assert (tmp_path / "f" / "tsmdob_pi.fmu").is_file()
    bad = tmp_path / "bad.toml"
    bad.write_text('[simulation]\nplant = "lee2025-real"\ncontroller = "pi_capstan_ff"\n')
    assert main(["export-fmu", str(bad), "--out", str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "export-fmu writes controllers with discrete blocks" in err
    assert not (tmp_path / "g").exists()
