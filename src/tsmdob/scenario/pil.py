"""``tsmdob pil``: processor-in-the-loop. The scenario's controller, exported as float C,
cross-compiled for a Cortex-M4F and run on QEMU's ``mps2-an386`` board
(:mod:`tsmdob.codegen.pil`), closes the loop with tsmdob's plant once per sample
through :func:`~tsmdob.sim.sampled.simulate_sampled`, which holds its voltage between
samples and advances the engine. The same scenario is then run with the Python
controller, and the two are compared.

A controller that reads the motor's encoder (``cascade_pi``, ``cascade_pi_dob``, ``lqg``)
runs on the target in its exported form (:func:`tsmdob.codegen.c.export_form`: for the
cascades the speed estimator with the cascade): each sample sends the force and the
encoder's angle; its Python run is the sampled loop's own controller on what it reads (the
cascades: the loop's speed estimate; the LQG servo: the angle).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import tempfile
from pathlib import Path

import numpy as np

from ..codegen.c import export_form
from ..codegen.pil import GCC, QEMU, PilProcess, budget, build_pil, find_tool
from ..control.contract import Capabilities, capabilities_of
from ..control.discrete import SampledSettings, sampled_controller
from ..control.registry import CONTROLLERS
from ..outputs import staged
from ..params import validate as v
from ..sim.sampled import simulate_sampled
from .config import load_scenario
from .export import check_measurable, exportable_controllers
from .model import Scenario, paper_scenario
from .report import format_metrics
from .runner import controller_metrics

__all__ = ["run_pil", "format_pil", "DEFAULT_CLOCK_HZ", "DEFAULT_CYCLES_PER_INSTRUCTION"]

#: the clock the budget is stated at unless the scenario's [pil] table sets one (an
#: STM32F4-class Cortex-M4F), Hz
DEFAULT_CLOCK_HZ = Scenario.pil_clock_mhz * 1e6
#: cycles per executed instruction assumed for the budget: Cortex-M4 ALU and single-precision
#: FPU instructions take 1 cycle, loads 2, taken branches 2-4, VDIV 14; 2 is on the safe side
#: for this code (QEMU counts instructions, not cycles)
DEFAULT_CYCLES_PER_INSTRUCTION = Scenario.pil_cycles_per_instruction


#: what the loop passes a recorder of a controller that reads the encoder: the target and the
#: Python export form read (force, angle), the loop's own controller (force, speed estimate)
_ENCODER_MEASUREMENTS = ("force_N", "motor_angle_rad", "motor_speed_rad_per_s")


def _force_angle(y):
    return y if isinstance(y, float) else (float(y[0]), float(y[1]))


def _force_speed(y):
    return y if isinstance(y, float) else (float(y[0]), float(y[2]))


class _Recorder:
    """The sampled loop's controller: forwards each sample to ``inner`` (the emulated target
    or the Python controller), records it, and with ``shadow`` also runs the Python
    controller on the same inputs. With ``encoder`` the loop passes (force, encoder angle,
    speed estimate); ``inner`` and ``shadow`` each get what ``inner_reads`` and
    :func:`_force_angle` pick (the exported form reads the angle and estimates the speed)."""

    def __init__(self, kind: str, inner, shadow=None, check=None, *, encoder: bool = False, inner_reads=_force_angle):
        self.kind, self.inner, self.shadow, self.check = kind, inner, shadow, check
        self.capabilities = Capabilities(continuous=False, sampled=True,
                                         measurements=_ENCODER_MEASUREMENTS if encoder else ("force_N",))
        self.inner_reads = inner_reads
        self.rows: list[tuple] = []
        self.angles: list[float] = []

    def sampled_controller(self, settings):
        return self

    def reset(self):
        self.inner.reset()
        if self.shadow is not None:
            self.shadow.reset()

    def step(self, r: float, y):
        u, d = self.inner.step(r, self.inner_reads(y))
        u_s, d_s = self.shadow.step(r, _force_angle(y)) if self.shadow is not None else (u, d)
        force = y if isinstance(y, float) else float(y[0])
        if not isinstance(y, float):
            self.angles.append(float(y[1]))
        self.rows.append((r, force, u, d, u_s, d_s))
        if self.check is not None:
            self.check()
        return u, d


def _select(s: Scenario, controller) -> dict:
    if controller is not None:
        if controller not in CONTROLLERS:
            raise ValueError(f"--controller must be a registered controller ({', '.join(CONTROLLERS)}), got "
                             f"{controller!r}")
        s = s.replace_controller(controller)
    ctrls = exportable_controllers(s, "tsmdob pil", "tsmdob pil runs controllers that export-c can write (pi, "
                                   "pi_dob, p_dob, cascade_pi, cascade_pi_dob, lqg, ...); {names} has no exported "
                                   "form: name an exportable controller (--controller or simulation.controller)")
    check_measurable(s, ctrls, "tsmdob pil")
    return ctrls


def run_pil(scenario=None, *, controller: str | None = None, duration_s: float | None = None, out_dir=None,
            clock_hz: float | None = None, cycles_per_instruction: float | None = None,
            overwrite: bool = False, gcc: str | None = None, qemu: str | None = None, echo=print) -> dict:
    """Run the scenario's controller(s) on an emulated Cortex-M4F in closed loop with the
    plant, and the same run with the Python controller; compare them.

    Parameters
    ----------
    scenario : Scenario or str or path-like, optional
        A scenario or its TOML file; default: the reproduce scenario (:func:`paper_scenario`).
        Its ``[sampling]`` table sets T_s, the method, delay, noise and limits
        (default ``SampledSettings()``: 10 kHz, ZOH).
    controller : str, optional
        A registered controller to run instead of the scenario's.
    duration_s : float, optional
        Simulated time, s (default: the scenario's).
    out_dir : str or path-like, optional
        Write ``pil.json`` and, per controller, ``<name>/pil.csv`` (per sample: reference,
        measurement, the target's and the Python controller's voltage and d_hat on the same
        measurement, instructions; and the Python run's voltage and measurement; for a
        controller that reads the encoder, ``cascade_pi``, also the angle it was given), the run
        (``<name>/pil_run.csv``, ``<name>/python_run.csv``) and the firmware sources and ELF
        (``<name>/firmware/``). None: write nothing.
    clock_hz : float, optional
        The processor clock the instruction budget is stated at, Hz (default: the scenario's
        ``pil.clock_mhz``, 168 MHz unless set).
    cycles_per_instruction : float, optional
        Cycles assumed per executed instruction for the budget (default: the scenario's
        ``pil.cycles_per_instruction``, 2 unless set).
    overwrite : bool, default False
        Replace another run's outputs in ``out_dir``.
    gcc, qemu : str, optional
        The cross compiler and emulator (default ``arm-none-eabi-gcc``, ``qemu-system-arm`` on PATH).

    Returns
    -------
    dict
        Per controller: ``max_command_difference_V`` (target against Python on the same
        measurements), ``max_run_command_difference_V`` and ``max_run_force_difference_N``
        (the two closed-loop runs), ``metrics_pil``, ``metrics_python``, ``budget``
        (:func:`tsmdob.codegen.pil.budget`), wall times.

    Raises
    ------
    ValueError
        Bad input (an unknown or non-exportable controller, a clock that is not positive, a
        refused ``out_dir``), a missing toolchain (``ToolchainError``, naming the Debian
        package), or a sample time the step does not fit in at ``clock_hz``.
    """
    s = paper_scenario() if scenario is None else scenario if isinstance(scenario, Scenario) \
        else load_scenario(scenario)
    clock_hz = s.pil_clock_mhz * 1e6 if clock_hz is None else v.positive("clock_hz (--clock-mhz)", clock_hz)
    cpi = s.pil_cycles_per_instruction if cycles_per_instruction is None else v.positive(
        "cycles_per_instruction (--cycles-per-instruction)", cycles_per_instruction)
    if duration_s is not None:
        s = dataclasses.replace(s, duration_s=v.positive("duration_s (--duration)", duration_s))
    ctrls = _select(s, controller)
    find_tool(GCC, gcc)
    find_tool(QEMU, qemu)
    sampling = s.sampling or SampledSettings()
    Ts = sampling.sample_time_s
    out_cm = staged(out_dir, option="--out", overwrite=overwrite, command="pil") if out_dir is not None \
        else contextlib.nullcontext(None)
    report = {}
    with out_cm as out, tempfile.TemporaryDirectory(prefix="tsmdob-pil-") as tmp:
        for key, ctrl in ctrls.items():
            fw = (out.path / key / "firmware") if out is not None else Path(tmp) / key
            fw.mkdir(parents=True, exist_ok=True)
            encoder = not capabilities_of(ctrl).force_only
            elf = build_pil(export_form(ctrl, sampling, s.params), fw, gcc=gcc)
            runs = {}
            with PilProcess(elf, qemu=qemu) as target:
                def check(target=target, key=key):
                    n = target.instructions[-1]
                    if n * cpi > clock_hz * Ts:
                        raise ValueError(
                            f"sampling.sample_time_s = {Ts:g} s is shorter than {key}'s step on the Cortex-M4F at "
                            f"{clock_hz / 1e6:g} MHz: {n} instructions x {cpi:g} cycles = "
                            f"{n * cpi / clock_hz * 1e6:.3g} us; lengthen the sample time or raise the clock "
                            "(--clock-mhz, pil.clock_mhz)")
                rec = _Recorder(key, target, export_form(ctrl, sampling, s.params), check, encoder=encoder)
                runs["pil"] = (_simulate(s, rec, sampling), rec)
            # the Python run: the loop's own sampled controller on what it declares it reads (the
            # cascades: the loop's speed estimate; lqg: the encoder's angle)
            reads = _force_speed if "motor_speed_rad_per_s" in capabilities_of(ctrl).measurements else _force_angle
            rec = _Recorder(key, sampled_controller(ctrl, sampling), encoder=encoder, inner_reads=reads)
            runs["python"] = (_simulate(s, rec, sampling), rec)
            report[key] = _compare(s, key, runs, target.instructions, Ts, clock_hz, cpi)
            if out is not None:
                _write(out.path / key, runs, target.instructions)
        if out is not None:
            (out.path / "pil.json").write_text(json.dumps(report, indent=2) + "\n")
    echo(format_pil(report))
    if out is not None:
        echo(f"wrote pil.json and {', '.join(report)}/ (pil.csv, pil_run.csv, python_run.csv, firmware/) to "
             f"{out.target}")
    return report


def _simulate(s: Scenario, rec, sampling):
    return simulate_sampled(s.params, rec, s.reference, s.duration_s, settings=sampling, coupling=s.coupling,
                            step_s=min(s.step_s, sampling.sample_time_s), output_dt_s=s.output_dt_s,
                            disturbance=s.disturbance)


def _compare(s, key, runs, instructions, Ts, clock_hz, cpi) -> dict:
    (res_p, rec_p), (res_y, rec_y) = runs["pil"], runs["python"]
    a, b = np.asarray(rec_p.rows), np.asarray(rec_y.rows)
    u_scale = float(np.max(np.abs(a[:, 4]))) or 1.0
    return {"controller": key, "sample_time_s": Ts, "samples": len(a),
            "max_command_difference_V": float(np.max(np.abs(a[:, 2] - a[:, 4]))),
            "max_command_difference_relative": float(np.max(np.abs(a[:, 2] - a[:, 4]))) / u_scale,
            "max_d_hat_difference_V": float(np.max(np.abs(a[:, 3] - a[:, 5]))),
            "max_run_command_difference_V": float(np.max(np.abs(a[:, 2] - b[:, 2]))),
            "max_run_force_difference_N": float(np.max(np.abs(res_p.force - res_y.force))),
            "metrics_pil": controller_metrics(s, key, res_p), "metrics_python": controller_metrics(s, key, res_y),
            "budget": budget(instructions, Ts, clock_hz, cpi),
            "wall_time_pil_s": float(res_p.meta["wall_time_s"]), "wall_time_python_s": float(res_y.meta["wall_time_s"])}


def _write(folder: Path, runs, instructions):
    folder.mkdir(parents=True, exist_ok=True)
    (res_p, rec_p), (res_y, rec_y) = runs["pil"], runs["python"]
    a, b = np.asarray(rec_p.rows), np.asarray(rec_y.rows)
    Ts = res_p.meta["sample_time_s"]
    k = np.arange(len(a))
    table = np.column_stack([k, k * Ts, a, np.asarray(instructions, float), b[:, 2], b[:, 1]])
    head = ("k,time_s,reference_N,measurement_N,voltage_target_V,d_hat_target_V,voltage_python_V,d_hat_python_V,"
            "instructions,voltage_python_run_V,measurement_python_run_N")
    if rec_p.angles:  # a controller that reads the encoder: the angle it got
        table = np.column_stack([table, np.asarray(rec_p.angles)])
        head += ",motor_angle_rad"
    np.savetxt(folder / "pil.csv", table, delimiter=",", header=head, comments="", fmt="%.17g")
    res_p.save(folder / "pil_run.csv")
    res_y.save(folder / "python_run.csv")


def format_pil(report: dict) -> str:
    """The report of :func:`run_pil` as text: the metrics side by side, the agreement and the budget."""
    metrics = {}
    for key, r in report.items():
        metrics[f"{key} M4F"] = r["metrics_pil"]
        metrics[f"{key} Python"] = r["metrics_python"]
    lines = [format_metrics(metrics)]
    for key, r in report.items():
        bud = r["budget"]
        lines.append(f"{key}: {r['samples']} samples at T_s = {r['sample_time_s']:g} s; on the same measurements the "
                     f"Cortex-M4F (float) and Python (double) commands differ by at most "
                     f"{r['max_command_difference_V']:.3g} V ({r['max_command_difference_relative']:.2g} of the "
                     f"largest |u|); between the two closed-loop runs by {r['max_run_command_difference_V']:.3g} V "
                     f"and {r['max_run_force_difference_N']:.3g} N in force")
        lines.append(f"{key}: tsmdob_step executes {bud['instructions_min']}-{bud['instructions_max']} instructions "
                     f"(mean {bud['instructions_mean']:.1f}, counted by QEMU -icount); at "
                     f"{bud['clock_hz'] / 1e6:g} MHz and {bud['cycles_per_instruction']:g} cycles per instruction "
                     f"at most {bud['step_time_max_s'] * 1e6:.3g} us = {100 * bud['budget_fraction']:.2g} % of T_s: "
                     f"{'fits' if bud['fits'] else 'does NOT fit'}")
        lines.append(f"{key}: the loop took {r['wall_time_pil_s']:.2f} s of wall time with the emulator in it, "
                     f"{r['wall_time_python_s']:.2f} s with the Python controller")
    return "\n".join(lines)
