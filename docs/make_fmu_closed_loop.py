"""The controller FMU and the plant FMU in closed loop under fmpy, against tsmdob simulate
on the same scenario (docs/tutorials/fmu.md): writes docs/fmu_closed_loop.png and prints
the largest differences.

    python docs/make_fmu_closed_loop.py [SCENARIO] [DURATION_S]

default scenario docs/examples/fmu_closed_loop.toml, its own duration."""

import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from tsmdob.cli import main as tsmdob
from tsmdob.scenario import load_scenario

HERE = Path(__file__).parent


def open_fmu(path, name):
    """An initialised co-simulation instance of the FMU at ``path`` and its value references by name."""
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def closed_loop(controller_fmu, plant_fmu, reference, n, ts):
    """Gauss-Seidel, once per sample: read F_ext(t_k) from the plant, give it and r(t_k) to
    the controller, read its voltage u[k], give that to the plant, step both by T_s."""
    ctrl, cv = open_fmu(controller_fmu, "controller")
    plant, pv = open_fmu(plant_fmu, "plant")
    force, volts = np.empty(n + 1), np.empty(n)
    for k in range(n):
        force[k] = plant.getReal([pv["force_N"]])[0]
        ctrl.setReal([cv["reference_N"], cv["measurement_N"]], [reference[k], force[k]])
        volts[k] = ctrl.getReal([cv["voltage_V"]])[0]
        plant.setReal([pv["voltage_V"]], [volts[k]])
        ctrl.doStep(currentCommunicationPoint=k * ts, communicationStepSize=ts)
        plant.doStep(currentCommunicationPoint=k * ts, communicationStepSize=ts)
    force[n] = plant.getReal([pv["force_N"]])[0]
    for fmu in (ctrl, plant):
        fmu.terminate()
        fmu.freeInstance()
    return force, volts


def run(scenario, duration_s=None, work=None):
    """(time, reference, the FMUs' force and voltage, tsmdob simulate's force and voltage)."""
    s = load_scenario(scenario)
    work = Path(work or tempfile.mkdtemp(prefix="tsmdob-fmu-loop-"))
    if duration_s is not None:  # a shorter copy of the scenario
        text = Path(scenario).read_text().replace(f"duration_s = {s.duration_s!r}", f"duration_s = {duration_s!r}")
        scenario = work / "scenario.toml"
        scenario.write_text(text)
        s = load_scenario(scenario)
    (key,) = s.controller_names
    for what in ("controller", "plant"):
        assert tsmdob(["export-fmu", str(scenario), "--what", what, "--out", str(work / what)]) == 0
    assert tsmdob(["simulate", str(scenario), "--out", str(work / "simulate")]) == 0
    data = np.genfromtxt(work / "simulate" / f"{key}.csv", delimiter=",", names=True)
    ts = s.sampling.sample_time_s
    n = round(s.duration_s / ts)
    t = np.arange(n + 1) * ts
    r = np.asarray(s.reference(t), float)
    force, volts = closed_loop(work / "controller" / f"tsmdob_{key}.fmu", work / "plant" / "tsmdob_plant.fmu", r, n, ts)
    sim_t = data["time_s"]
    sim_f = np.interp(t, sim_t, data["force_N"])
    sim_u = np.interp(t[:n], sim_t, data["voltage_V"]) - _holding(s)
    return t, r, force, volts, sim_f, sim_u


def _holding(s):
    from tsmdob.plant.model import plant_model

    return plant_model(s.params, s.coupling).holding_voltage()


def main(argv):
    scenario = argv[0] if argv else HERE / "examples" / "fmu_closed_loop.toml"
    duration = float(argv[1]) if len(argv) > 1 else None
    t, r, force, volts, sim_f, sim_u = run(scenario, duration)
    peak = np.abs(sim_f).max()
    df, du = np.abs(force - sim_f).max(), np.abs(volts - sim_u).max()
    print(f"{len(volts)} samples: max |F_ext(FMUs) - F_ext(tsmdob simulate)| = {df:.3g} N ({df / peak:.2g} of the "
          f"peak {peak:.3g} N); max |u(FMUs) - u(tsmdob simulate)| = {du:.3g} V")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    a.plot(t, r, "k:", lw=1.0, label="reference r")
    a.plot(t, sim_f, lw=2.4, alpha=0.5, label="tsmdob simulate (sampled loop)")
    a.plot(t, force, "C3", lw=0.9, label="controller FMU + plant FMU under fmpy")
    a.set_ylabel("F_ext [N]")
    a.legend(loc="lower right", fontsize=8)
    a.set_title("P+DOB at 10 kHz on the real plant: two FMUs in closed loop against tsmdob", fontsize=10)
    b.semilogy(t, np.maximum(np.abs(force - sim_f), 1e-18), "C3", lw=0.8)
    b.set_ylabel("|difference| [N]")
    b.set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(HERE / "fmu_closed_loop.png", dpi=110)
    print(f"wrote {HERE / 'fmu_closed_loop.png'}")


if __name__ == "__main__":
    main(sys.argv[1:])
