"""``tsmdob export-fmu --what plant``: the segment plant in generated C as an FMI 2.0
co-simulation FMU, validated with fmpy and checked against tsmdob's engine at the same
fixed step (the engine runs here through :func:`tsmdob.sim.engine.run`, once per sample
with the voltage held, as the sampled-data loop runs it)."""

import dataclasses
import shutil
import zipfile

import numpy as np
import pytest

from tsmdob.cli import main
from tsmdob.codegen.fmu import build_plant_fmu
from tsmdob.control.discrete import SampledSettings
from tsmdob.control.dob import zero_controller
from tsmdob.kernels.layout import COL, INP, INPUTS
from tsmdob.params import load_preset
from tsmdob.plant.model import plant_model
from tsmdob.sim.engine import prepare, run, with_steps
from tsmdob.sim.references import paper_demo_reference
from tsmdob.sim.sampled import simulate_sampled

REAL = load_preset("lee2025-real")
NOM = load_preset("lee2025-nominal")
H = 1e-6
TS = 1e-4


def need():
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc) for the FMU's binary: apt-get install gcc")
    return pytest.importorskip("fmpy", reason="fmpy not installed: pip install fmpy (in the test extra)")


def engine_per_sample(model, volts, *, h=H, ts=TS):
    """F_ext, current and T_in at t_k = k T_s from the engine, one run of T_s per sample
    with volts[k] (plus the holding voltage) held: what simulate_sampled does."""
    n_piece = round(ts / h)
    prep = with_steps(prepare(model.params, zero_controller(), 0.0, ts, coupling=model, step_s=h, output_dt_s=h),
                      n_piece, n_piece)
    state = prep.initial_state()
    held = np.zeros((n_piece + 1, len(INPUTS)))
    rows = []
    for u in volts:
        held[:, INP.voltage] = u + model.holding_voltage()
        raw = run(prep, 0, state=state, inputs=held)
        rows.append(raw.rec[0, [COL["force"], COL["current"], COL["tension_in"]]])
        state = raw.state
    rows.append(raw.rec[1, [COL["force"], COL["current"], COL["tension_in"]]])
    return np.array(rows)


def fmu_run(fmpy, path, volts, *, ts=TS, outputs=("force_N", "current_A", "tension_in_N")):
    n = len(volts)
    t = np.arange(n + 1) * ts
    sig = np.array(list(zip(t, np.append(volts, volts[-1]), strict=True)),
                   dtype=[("time", float), ("voltage_V", float)])
    res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=n * ts, step_size=ts, output_interval=ts,
                            input=sig, output=list(outputs))
    return np.column_stack([res[name] for name in outputs])


def open_loop_voltage(n):
    """A sine (its falls reverse the tendon, the friction sticks and slips) and a step up on it."""
    k = np.arange(n)
    return 0.6 + 0.4 * np.sin(2 * np.pi * k / 150.0) + np.where(k > n // 2, 0.8, 0.0)


PLANTS = {
    "stall": (REAL, "stall"),
    "dynamic": (REAL, "dynamic"),
    "slack_pretensioned": (REAL.replace(tendon=dataclasses.replace(REAL.tendon, slack=True, pretension_N=1.0)),
                           "stall"),
}


@pytest.mark.parametrize("which", list(PLANTS))
def test_the_plant_fmu_validates_and_matches_the_engine_on_an_open_loop_voltage(which, tmp_path):
    fmpy = need()
    from fmpy.validation import validate_fmu

    params, coupling = PLANTS[which]
    model = plant_model(params, coupling)
    path = build_plant_fmu(model, tmp_path / "plant.fmu", H, TS)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "tsmdob_plant"
    causality = {v.name: v.causality for v in md.modelVariables}
    assert causality == {"voltage_V": "input", "force_N": "output", "motor_angle_rad": "output",
                         "motor_speed_rad_per_s": "output", "current_A": "output", "tension_in_N": "output",
                         "holding_voltage_V": "parameter"}
    volts = open_loop_voltage(400)
    want = engine_per_sample(model, volts)
    got = fmu_run(fmpy, path, volts)
    peak = np.abs(want[:, 0]).max()
    assert peak > 1.0  # the run pulls on the tendon
    assert np.abs(got[:, 0] - want[:, 0]).max() <= 1e-6 * peak
    np.testing.assert_allclose(got[:, 1:], want[:, 1:], rtol=0, atol=1e-6 * np.abs(want[:, 1:]).max())


def test_the_plant_fmu_matches_the_reproduce_scenarios_sampled_loop(tmp_path):
    """The voltages the reproduce scenario's PI+DOB applied in tsmdob's sampled loop, fed
    to the plant FMU, give that loop's force."""
    fmpy = need()
    res = simulate_sampled(REAL, "pi_dob", paper_demo_reference(), 0.03, settings=SampledSettings(sample_time_s=TS),
                           nominal=NOM, step_s=H, output_dt_s=TS)
    n = round(0.03 / TS)
    volts = res.channels["voltage"][:n] - plant_model(REAL, "stall").holding_voltage()
    path = build_plant_fmu(plant_model(REAL, "stall"), tmp_path / "plant.fmu", H, TS)
    got = fmu_run(fmpy, path, volts, outputs=("force_N",))[:, 0]
    want = res.channels["force"][:n + 1]
    peak = np.abs(want).max()
    assert peak > 1.0  # the paper's reference ramps up over the first 0.1 s
    assert np.abs(got - want).max() <= 1e-6 * peak


def test_a_communication_step_off_the_plants_grid_is_an_error(tmp_path):
    fmpy = need()
    from fmpy import extract
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    path = build_plant_fmu(plant_model(REAL, "stall"), tmp_path / "plant.fmu", H, TS)
    md = fmpy.read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="tsmdob_plant",
                    instanceName="p", fmiCallLogger=None)
    fmu.instantiate(loggingOn=True, callbacks=None)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=5 * H)
    with pytest.raises(FMICallException):
        fmu.doStep(currentCommunicationPoint=5 * H, communicationStepSize=2.5 * H)
    fmu.terminate()
    fmu.freeInstance()


def test_cli_export_fmu_what_plant(tmp_path, capsys):
    need()
    cfg = tmp_path / "s.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\ncoupling = "dynamic"\nstep_s = 2e-6\n'
                   "[sampling]\nsample_time_s = 2e-4\n")
    assert main(["export-fmu", str(cfg), "--what", "plant", "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    assert "wrote tsmdob_plant.fmu" in out and "dynamic coupling" in out
    with zipfile.ZipFile(tmp_path / "f" / "tsmdob_plant.fmu") as z:
        names = set(z.namelist())
        md = z.read("modelDescription.xml").decode()
        src = z.read("sources/tsmdob_plant.c").decode()
        hdr = z.read("sources/tsmdob_plant.h").decode()
    assert 'stepSize="0.0002"' in md and "#define DYNAMIC 1" in src
    assert {"modelDescription.xml", "sources/fmu.c", "sources/tsmdob_plant.c", "sources/tsmdob_plant.h",
            "binaries/linux64/tsmdob_plant.so"} <= names
    assert "#define TSMDOB_PLANT_STEP_S 2e-06" in hdr


@pytest.mark.parametrize("toml, words", [
    ('[simulation]\nplant = "lee2025-real"\nstep_s = 3e-6\n[sampling]\nsample_time_s = 1e-4\n',
     "simulation.step_s must divide sampling.sample_time_s"),
    ('[simulation]\nplant = "lee2025-real"\nstep_s = 4e-6\n[sampling]\ndrive = "current"\n'
     "sample_time_s = 1e-4\ncurrent_loop_sample_time_s = 1e-5\n",
     "simulation.step_s must divide sampling.current_loop_sample_time_s (1e-05 s) for the plant FMU, got 4e-06 s"),
    ('[simulation]\nplant = "lee2025-real"\n[sampling]\ndrive = "current"\nsample_time_s = 1e-4\n'
     "current_loop_sample_time_s = 3e-5\n",
     "sampling.current_loop_sample_time_s must divide sampling.sample_time_s (0.0001 s) for the plant FMU, "
     "got 3e-05 s"),
])
def test_cli_export_fmu_what_plant_refuses_what_it_does_not_cover(toml, words, tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml)
    assert main(["export-fmu", str(cfg), "--what", "plant", "--out", str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and words in err, err
    assert not (tmp_path / "g").exists()


def test_the_plant_c_refuses_a_plant_it_does_not_cover():
    from tsmdob.codegen.plant_c import render_plant_c

    lugre = REAL.replace(friction=dataclasses.replace(REAL.friction, model="lugre"))
    with pytest.raises(ValueError, match="friction.model = 'dahl'.*got 'lugre'") as err:
        render_plant_c(plant_model(lugre, "stall"), H)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="step_s must be a positive number"):
        render_plant_c(plant_model(REAL, "stall"), -1.0)


def test_cli_export_fmu_what_must_be_controller_or_plant(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\n')
    with pytest.raises(SystemExit):
        main(["export-fmu", str(cfg), "--what", "motor", "--out", str(tmp_path / "g")])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--what" in err and "'motor'" in err and "controller" in err and "plant" in err


# ---- the two FMUs in closed loop ------------------------------------------------------------
def test_the_controller_and_plant_fmus_in_closed_loop_match_tsmdobs_sampled_loop(tmp_path):
    """The scenario's two FMUs (written by tsmdob export-fmu) closed by a Gauss-Seidel master
    under fmpy, once per sample, against simulate_sampled on the same scenario. (Over the
    paper's ramp, before the friction's stick-slip sets in: once the plant sticks and slips
    it amplifies differences of rounding, the controller FMU's discretisation in C against
    python-control's, as it does between any two runs, see the tutorial.)"""
    need()
    import sys
    from pathlib import Path

    docs = Path(__file__).resolve().parents[1] / "docs"
    sys.path.insert(0, str(docs))
    try:
        from make_fmu_closed_loop import closed_loop
    finally:
        sys.path.remove(str(docs))
    from tsmdob.scenario import load_scenario

    cfg = tmp_path / "s.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\ncontroller = "pi_dob"\n'
                   "duration_s = 0.05\n[sampling]\nsample_time_s = 1e-4\n")
    for what in ("controller", "plant"):
        assert main(["export-fmu", str(cfg), "--what", what, "--out", str(tmp_path / what)]) == 0
    s = load_scenario(cfg)
    n = round(s.duration_s / TS)
    t = np.arange(n + 1) * TS
    force, volts = closed_loop(tmp_path / "controller" / "tsmdob_pi_dob.fmu", tmp_path / "plant" / "tsmdob_plant.fmu",
                               np.asarray(s.reference(t), float), n, TS)
    res = simulate_sampled(s.params, "pi_dob", s.reference, s.duration_s, settings=s.sampling, nominal=s.nominal,
                           step_s=s.step_s, output_dt_s=TS)
    want_f, want_u = res.channels["force"][:n + 1], res.channels["voltage"][:n]
    peak = np.abs(want_f).max()
    assert np.abs(force - want_f).max() <= 1e-6 * peak
    np.testing.assert_allclose(volts, want_u, rtol=0, atol=1e-8)


# ---- a current-mode drive: the servo amplifier in the plant FMU -------------------------------
TA = 1e-5  # the current loop's period


def current_mode_reference(model, commands, amp, limit, *, h=H, ts=TS):
    """F_ext, i_a at t_k and the amplifier's voltage over each sample's last period, from the
    engine with tsmdob's Python amplifier (tsmdob.control.amplifier) closing the current
    loop every T_a: the command clipped at the limit, then per period v = amp.step(i* + i_0, i_a)
    held over T_a / h engine steps, as simulate_sampled does with sampling.drive = "current";
    and the largest abs(v) of any period."""
    n_piece = round(TA / h)
    prep = with_steps(prepare(model.params, zero_controller(), 0.0, TA, coupling=model, step_s=h, output_dt_s=h),
                      n_piece, n_piece)
    state = prep.initial_state()
    held = np.zeros((n_piece + 1, len(INPUTS)))
    lay = model.layout(prep.nc)
    rows, volts, v_max = [], [], 0.0
    for i_cmd in commands:
        i_cmd = min(max(i_cmd, -limit), limit)
        for j in range(round(ts / TA)):
            v = amp.step(i_cmd + model.holding_current(), float(state[lay.i]))
            held[:, INP.voltage] = v
            v_max = max(v_max, abs(v))
            raw = run(prep, 0, state=state, inputs=held)
            assert raw.status == 0
            if j == 0:
                rows.append(raw.rec[0, [COL["force"], COL["current"]]])
            state = raw.state
        volts.append(v)
    rows.append(raw.rec[1, [COL["force"], COL["current"]]])
    return np.array(rows), np.array(volts), v_max


def current_fmu_run(fmpy, path, commands, *, ts=TS, outputs=("force_N", "current_A", "voltage_V"), start_values=None):
    n = len(commands)
    t = np.arange(n + 1) * ts
    sig = np.array(list(zip(t, np.append(commands, commands[-1]), strict=True)),
                   dtype=[("time", float), ("current_command_A", float)])
    res = fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=n * ts, step_size=ts, output_interval=ts,
                            input=sig, output=list(outputs), start_values=start_values or {})
    return np.column_stack([res[name] for name in outputs])


@pytest.mark.parametrize("coupling, supply", [("stall", 3.0), ("dynamic", 1.4)])
def test_the_current_mode_plant_fmu_has_the_amplifier_and_matches_the_engine(coupling, supply, tmp_path):
    """A current command beyond the drive's current limit, on a supply the amplifier
    saturates against (its anti-windup acts), on a pretensioned tendon (the holding current)."""
    fmpy = need()
    from fmpy.validation import validate_fmu

    from tsmdob.control.amplifier import CurrentAmplifier

    params = REAL.replace(tendon=dataclasses.replace(REAL.tendon, pretension_N=0.5))
    model = plant_model(params, coupling)
    limit = 0.5
    amp = CurrentAmplifier(params.motor.inductance_H, params.motor.resistance_ohm, 2000.0, TA, supply)
    path = build_plant_fmu(model, tmp_path / "plant.fmu", H, TS, amplifier=amp, current_limit_A=limit)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    causality = {v.name: v.causality for v in md.modelVariables}
    assert causality == {"current_command_A": "input", "force_N": "output", "motor_angle_rad": "output",
                         "motor_speed_rad_per_s": "output", "current_A": "output", "tension_in_N": "output",
                         "voltage_V": "output", "holding_current_A": "parameter"}
    k = np.arange(300)
    commands = 0.3 + 0.5 * np.sin(2 * np.pi * k / 120.0)  # up to 0.8 A: clipped at 0.5 A
    want, want_v, v_peak = current_mode_reference(model, commands, amp, limit)
    got = current_fmu_run(fmpy, path, commands)
    peak = np.abs(want[:, 0]).max()
    assert peak > 1.0
    assert np.abs(got[:, 0] - want[:, 0]).max() <= 1e-6 * peak
    np.testing.assert_allclose(got[:, 1], want[:, 1], rtol=0, atol=1e-6 * np.abs(want[:, 1]).max())
    np.testing.assert_allclose(got[1:, 2], want_v, rtol=0, atol=1e-9 * supply)
    assert v_peak == supply  # the supply limits the amplifier
    # the current limit acts: the same run with the limit lifted differs
    amp.reset()
    unlimited, _, _ = current_mode_reference(model, commands, amp, np.inf)
    assert np.abs(unlimited[:, 1] - want[:, 1]).max() > 0.02


def test_the_current_mode_plant_fmu_matches_a_cascades_sampled_loop(tmp_path):
    """cascade_pi designed for a current-mode drive (as docs/make_rig_cascade_current.py) in
    tsmdob's sampled loop on the dynamic coupling: its current commands, fed to the plant FMU
    exported from the scenario by the CLI, give the loop's force and the amplifier's voltage."""
    fmpy = need()
    import math

    from tsmdob.control.cascade import CascadePI
    from tsmdob.scenario.config import load_scenario

    cfg = tmp_path / "s.toml"
    cfg.write_text('[simulation]\nplant = "lee2025-real"\ncoupling = "dynamic"\nduration_s = 0.03\n'
                   '[sampling]\nsample_time_s = 1e-4\ndrive = "current"\nv_max_V = 24.0\n'
                   "current_loop_sample_time_s = 1e-5\nspeed_filter_time_constant_s = 5e-4\n")
    assert main(["export-fmu", str(cfg), "--what", "plant", "--out", str(tmp_path / "f")]) == 0
    s = load_scenario(cfg)
    zeta = 0.7
    poles = [1000.0 * complex(-zeta, sgn * math.sqrt(1 - zeta ** 2)) for sgn in (1, -1)] + [-250.0]
    ctrl = CascadePI.by_pole_placement(NOM, poles, "p_pi", drive="current")
    res = simulate_sampled(s.params, ctrl, paper_demo_reference(), s.duration_s, settings=s.sampling,
                           coupling="dynamic", step_s=s.step_s, output_dt_s=TS)
    n = round(s.duration_s / TS)
    rows = np.searchsorted(res.time, np.arange(n + 1) * TS - 1e-12)
    assert np.allclose(res.time[rows], np.arange(n + 1) * TS)
    commands = res.channels["current_command"][rows[:n]]
    got = current_fmu_run(fmpy, tmp_path / "f" / "tsmdob_plant.fmu", commands)
    want = res.channels["force"][rows]
    peak = np.abs(want).max()
    assert peak > 1.0
    assert np.abs(got[:, 0] - want).max() <= 1e-6 * peak
    # the voltage over each sample's last current-loop period
    last = np.searchsorted(res.time, np.arange(1, n + 1) * TS - TA - 1e-12)
    np.testing.assert_allclose(got[1:, 2], res.channels["voltage"][last], rtol=0, atol=1e-9)


def test_a_current_mode_cascade_and_its_plant_as_fmus_in_closed_loop_match_the_sampled_loop(tmp_path):
    """What a Simulink user of a current-mode rig builds: the cascade's FMU (its gains as
    parameters, here retuned away from the exported ones) commanding the current of the
    plant FMU with the amplifier inside, the encoder's angle floored to whole counts by the
    master. Closed by a Gauss-Seidel master under fmpy, once per sample, against
    simulate_sampled with the retuned cascade, over the paper's ramp."""
    need()
    import math

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from tsmdob.codegen.c import export_form
    from tsmdob.codegen.fmu import build_fmu
    from tsmdob.codegen.tunable_c import tunable_controller
    from tsmdob.control.amplifier import CurrentAmplifier
    from tsmdob.control.cascade import CascadePI
    from tsmdob.control.sensors import encoder_resolution_rad, quantise_angle

    zeta = 0.7
    poles = [1000.0 * complex(-zeta, sgn * math.sqrt(1 - zeta ** 2)) for sgn in (1, -1)] + [-250.0]
    exported = CascadePI.by_pole_placement(NOM, poles, "p_pi", drive="current")
    retuned = CascadePI.by_pole_placement(NOM, [1.2 * p for p in poles], "p_pi", drive="current")
    st = SampledSettings(sample_time_s=TS, drive="current", v_max_V=24.0, current_limit_A=1.0,
                         speed_filter_time_constant_s=5e-4, current_loop_sample_time_s=TA)
    model = plant_model(REAL, "dynamic")
    dc = export_form(exported, st, REAL)
    c_path = build_fmu(dc, tmp_path / "c.fmu", tunable=tunable_controller(exported, st, dc.kind,
                                                                            gear_ratio=REAL.motor.gear_ratio))
    amp = CurrentAmplifier(REAL.motor.inductance_H, REAL.motor.resistance_ohm, st.current_loop_bandwidth_Hz, TA,
                           st.v_max_V)
    p_path = build_plant_fmu(model, tmp_path / "p.fmu", H, TS, amplifier=amp, current_limit_A=st.current_limit_A)
    new_gains = {"k_Pf_rad_per_Ns": retuned.force_kp_rad_per_Ns, "k_Pw_Vs_per_rad": retuned.speed_kp_Vs_per_rad,
                 "k_Iw_V_per_rad": retuned.speed_ki_V_per_rad, "k_ff_rad_per_N": retuned.speed_feedforward_rad_per_N}

    def open_fmu(path, name, values=None):
        md = read_model_description(str(path))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if values:
            fmu.setReal([vr[k] for k in values], list(values.values()))
        fmu.exitInitializationMode()
        return fmu, vr

    duration = 0.03
    n = round(duration / TS)
    ref = paper_demo_reference()
    r = np.asarray(ref(np.arange(n) * TS), float)
    ctrl, cv = open_fmu(c_path, "controller", new_gains)
    plant, pv = open_fmu(p_path, "plant")
    res_step = encoder_resolution_rad(st.encoder_counts_per_rev, REAL.motor.gear_ratio)
    force, commands = np.empty(n + 1), np.empty(n)
    for k in range(n):
        force[k], theta = plant.getReal([pv["force_N"], pv["motor_angle_rad"]])
        ctrl.setReal([cv["reference_N"], cv["force_N"], cv["motor_angle_rad"]],
                     [r[k], force[k], quantise_angle(theta, res_step)])
        commands[k] = ctrl.getReal([cv["voltage_V"]])[0]
        plant.setReal([pv["current_command_A"]], [commands[k]])
        ctrl.doStep(currentCommunicationPoint=k * TS, communicationStepSize=TS)
        plant.doStep(currentCommunicationPoint=k * TS, communicationStepSize=TS)
    force[n] = plant.getReal([pv["force_N"]])[0]
    for fmu in (ctrl, plant):
        fmu.terminate()
        fmu.freeInstance()
    res = simulate_sampled(REAL, retuned, ref, duration, settings=st, coupling="dynamic", step_s=H, output_dt_s=TS)
    rows = np.searchsorted(res.time, np.arange(n + 1) * TS - 1e-12)
    want_f, want_i = res.channels["force"][rows], res.channels["current_command"][rows[:n]]
    peak = np.abs(want_f).max()
    print(f"current-mode cascade and plant FMUs in closed loop over {n} samples: force within "
          f"{np.abs(force - want_f).max():.3g} N of simulate_sampled (peak {peak:.3g} N), current command within "
          f"{np.abs(commands - want_i).max():.3g} A")
    assert peak > 1.0
    assert np.abs(force - want_f).max() <= 1e-6 * peak
    np.testing.assert_allclose(commands, want_i, rtol=0, atol=1e-8)
