"""Processor-in-the-loop (``tsmdob pil``): the float C controller on an emulated Cortex-M4F
(QEMU mps2-an386) in closed loop with the plant, against the Python sampled loop."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tsmdob.cli import main
from tsmdob.codegen.pil import PilProcess, ToolchainError, build_pil
from tsmdob.control.contract import capabilities_of
from tsmdob.control.discrete import DiscreteController, SampledSettings
from tsmdob.control.registry import CONTROLLERS
from tsmdob.params import load_preset
from tsmdob.scenario import paper_scenario
from tsmdob.scenario.pil import run_pil

NOM = load_preset("lee2025-nominal")


def need_toolchain():
    """Skip, naming the Debian package, where the cross compiler, newlib or QEMU is missing."""
    gcc = shutil.which("arm-none-eabi-gcc")
    if gcc is None:
        pytest.skip("arm-none-eabi-gcc not found: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi")
    specs = subprocess.run([gcc, "-print-file-name=rdimon.specs"], capture_output=True, text=True).stdout.strip()
    if specs == "rdimon.specs":
        pytest.skip("newlib's rdimon.specs not found: apt-get install libnewlib-arm-none-eabi")
    if shutil.which("qemu-system-arm") is None:
        pytest.skip("qemu-system-arm not found: apt-get install qemu-system-arm")


SCENARIO = ('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\ncontroller = "{ctrl}"\n'
            'duration_s = 0.02\n[reference]\nkind = "step"\namplitude = 5.0\n'
            '[sampling]\nsample_time_s = 1e-4\nv_max_V = 3.0\ndelay_samples = 1\nnoise_std_N = 0.02\n')


@pytest.fixture
def scenario(tmp_path):
    def make(ctrl="pi_dob"):
        path = tmp_path / f"{ctrl}.toml"
        path.write_text(SCENARIO.format(ctrl=ctrl))
        return path
    return make


def test_the_emulated_controller_closes_the_loop_like_the_python_one(scenario, tmp_path):
    need_toolchain()
    rep = run_pil(scenario("pi_dob"), out_dir=tmp_path / "out", echo=lambda *a: None)["pi_dob"]
    assert rep["samples"] == 200
    # float32 on the target against double in Python, on the same measurements
    assert 0 < rep["max_command_difference_V"] < 1e-4 * 3.0
    # the two closed loops drift apart a little where the friction sticks and slips (tens of mN here)
    assert 0 < rep["max_run_force_difference_N"] < 0.02 * 5.0
    m_pil, m_py = rep["metrics_pil"], rep["metrics_python"]
    assert m_pil["rms_error_N"] == pytest.approx(m_py["rms_error_N"], rel=0.02)
    assert m_pil["saturated_fraction"] == m_py["saturated_fraction"] > 0  # the limit and anti-windup act
    rows = np.genfromtxt(tmp_path / "out" / "pi_dob" / "pil.csv", delimiter=",", names=True)
    u = rows["voltage_target_V"]
    # the commands came from single-precision code, and the run was driven by them
    assert np.array_equal(u.astype(np.float32).astype(float), u) and np.abs(u).max() == 3.0
    assert not np.array_equal(u, rows["voltage_python_V"])
    assert json.loads((tmp_path / "out" / "pil.json").read_text())["pi_dob"]["samples"] == 200
    assert (tmp_path / "out" / "pi_dob" / "firmware" / "tsmdob_pil.elf").is_file()


def exportable_controllers():
    s = paper_scenario()
    return [n for n in CONTROLLERS if n != "open_loop"
            and capabilities_of(s.replace_controller(n).controllers()[n]).exportable]


RIG = Path(__file__).resolve().parents[2] / "docs" / "examples" / "rig_cascade.toml"
STRUCTURES = RIG.with_name("rig_structures.toml")


def test_every_exportable_controller_runs_on_the_target(scenario):
    need_toolchain()
    names = exportable_controllers()
    assert {"pi", "pi_dob", "p_dob", "cascade_pi", "cascade_pi_dob", "lqg"} <= set(names)
    for name in names:
        # a controller that reads the encoder runs on the rig (the dynamic coupling: a shaft that moves)
        path = {"cascade_pi": RIG, "cascade_pi_dob": STRUCTURES, "lqg": STRUCTURES}.get(name) or scenario(name)
        rep = run_pil(path, controller=name, duration_s=0.005, echo=lambda *a: None)[name]
        assert rep["samples"] == 50 and rep["max_command_difference_relative"] < 1e-4, name
        # the LQG servo, a 3-state observer and feedback, takes the most: 188 measured
        assert rep["budget"]["fits"] and 5 < rep["budget"]["instructions_max"] < 250, name


def test_the_instruction_count_is_calibrated_and_bounded(tmp_path):
    need_toolchain()
    counts = {}
    for kind in ("pi", "pi_dob"):
        dc = DiscreteController.build(kind, SampledSettings(v_max_V=3.0), NOM, NOM)
        (tmp_path / kind).mkdir()
        with PilProcess(build_pil(dc, tmp_path / kind)) as target:
            # -icount shift=10: 1024 ns per instruction against SysTick's 25 MHz clock
            assert target.ticks_per_instruction == pytest.approx(1024 / 40, rel=1e-3)
            assert target.empty_ticks < 3 * target.ticks_per_instruction
            for y in np.linspace(0.0, 6.0, 20):
                u, _ = target.step(5.0, float(y))
                assert u == pytest.approx(dc.step(5.0, float(y))[0], rel=1e-5, abs=1e-5)
            target.reset()
            dc.reset()
            assert target.step(5.0, 0.0)[0] == pytest.approx(dc.step(5.0, 0.0)[0], rel=1e-6)
            counts[kind] = target.instructions
    # saturating and holding the PI state take more instructions than the linear path
    assert 5 < max(counts["pi"]) < min(counts["pi_dob"]) < max(counts["pi_dob"]) < 150


def test_cli_pil_prints_the_agreement_and_the_budget(scenario, tmp_path, capsys):
    need_toolchain()
    assert main(["pil", str(scenario("pi")), "--duration", "0.005", "--clock-mhz", "168"]) == 0
    out = capsys.readouterr().out
    assert "pi: 50 samples at T_s = 0.0001 s" in out and "differ by at most" in out
    assert "instructions" in out and "at 168 MHz" in out and ": fits" in out


def test_a_sample_time_the_step_does_not_fit_in_is_one_line(scenario, capsys):
    need_toolchain()
    assert main(["pil", str(scenario("pi_dob")), "--clock-mhz", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "sampling.sample_time_s = 0.0001 s is shorter than pi_dob's step" in err
    assert "0.1 MHz" in err and "--clock-mhz" in err


@pytest.mark.parametrize("argv,message", [
    (["--controller", "nope"], "--controller must be a registered controller"),
    (["--controller", "pi_capstan_ff"], "pi_capstan_ff has no exported form"),
    (["--clock-mhz", "0"], "clock_hz (--clock-mhz) must be"),
    (["--duration", "-1"], "duration_s (--duration) must be"),
])
def test_bad_input_is_one_line_naming_the_option(argv, message, capsys):
    assert main(["pil", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err


def test_a_missing_toolchain_names_the_package(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ToolchainError, match="apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi"):
        run_pil(controller="pi")
    with pytest.raises(ToolchainError, match="qemu-system-arm not found on PATH; Debian: apt-get install "
                                             "qemu-system-arm"):
        run_pil(controller="pi", gcc=shutil.which("true", path="/bin:/usr/bin"))
    assert main(["pil", "--controller", "pi"]) == 2
    assert "arm-none-eabi-gcc not found on PATH" in capsys.readouterr().err


def test_the_pil_table_sets_the_budget_and_round_trips(scenario, capsys):
    from tsmdob.scenario import load_scenario, scenario_from_dict, scenario_to_dict

    path = scenario("pi_dob")
    path.write_text(path.read_text() + "[pil]\nclock_mhz = 80.0\ncycles_per_instruction = 1.5\n")
    s = load_scenario(path)
    assert (s.pil_clock_mhz, s.pil_cycles_per_instruction) == (80.0, 1.5)
    assert scenario_from_dict(scenario_to_dict(s)) == s
    assert "pil" not in scenario_to_dict(load_scenario(scenario("pi")))
    bad = path.with_name("bad.toml")
    bad.write_text(path.read_text().replace("clock_mhz = 80.0", "clock_hz = 8e7"))
    assert main(["pil", str(bad)]) == 2
    assert "unknown key pil.clock_hz (allowed: clock_mhz, cycles_per_instruction)" in capsys.readouterr().err
    bad.write_text(path.read_text().replace("clock_mhz = 80.0", "clock_mhz = -1.0"))
    assert main(["pil", str(bad)]) == 2
    assert "pil.clock_mhz must be" in capsys.readouterr().err
    need_toolchain()
    path.write_text(path.read_text().replace("clock_mhz = 80.0", "clock_mhz = 0.1"))
    assert main(["pil", str(path), "--duration", "0.001"]) == 2
    assert "0.1 MHz: 52 instructions x 1.5 cycles" in capsys.readouterr().err
    rep = run_pil(path, duration_s=0.001, clock_hz=80e6, echo=lambda *a: None)["pi_dob"]["budget"]
    assert (rep["clock_hz"], rep["cycles_per_instruction"]) == (80e6, 1.5)


def test_the_cascade_with_its_speed_estimator_runs_on_the_target_like_python(tmp_path):
    """cascade_pi on rig_cascade.toml: the float C (speed estimator and cascade) reads the force and the
    encoder's angle on the emulated Cortex-M4F; the Python run is the sampled loop's own cascade."""
    need_toolchain()
    rep = run_pil(RIG, duration_s=0.02, out_dir=tmp_path / "out", echo=lambda *a: None)["cascade_pi"]
    assert rep["samples"] == 200
    # float32 against double on the same measurements (measured: about 1e-5 of the largest |u|)
    assert 0 < rep["max_command_difference_relative"] < 5e-5
    assert rep["max_run_force_difference_N"] < 0.01
    m_pil, m_py = rep["metrics_pil"], rep["metrics_python"]
    assert m_pil["rms_error_N"] == pytest.approx(m_py["rms_error_N"], rel=0.02)
    bud = rep["budget"]
    assert bud["fits"] and 20 < bud["instructions_max"] < 150 and bud["budget_fraction"] < 0.05
    rows = np.genfromtxt(tmp_path / "out" / "cascade_pi" / "pil.csv", delimiter=",", names=True)
    assert "motor_angle_rad" in rows.dtype.names and np.ptp(rows["motor_angle_rad"]) > 0
    main_c = (tmp_path / "out" / "cascade_pi" / "firmware" / "pil_main.c").read_text()
    assert "from_bits(ab)" in main_c
    print(f"cascade_pi on the Cortex-M4F: {rep['max_command_difference_V']:.3g} V "
          f"({rep['max_command_difference_relative']:.2g}), {bud['instructions_min']}-{bud['instructions_max']} "
          f"instructions per step")


def test_lqg_with_the_capstan_branch_runs_on_the_target_through_the_sines_fall():
    """rig_lqg_tuned.toml (c = 0.2) past the sine's first peak (0.25 s), where the branch's state
    machine switches to the loosening branch: the float C on the emulated MCU against Python."""
    need_toolchain()
    tuned = RIG.with_name("rig_lqg_tuned.toml")
    rep = run_pil(tuned, controller="lqg", duration_s=0.32, echo=lambda *a: None)["lqg"]
    print(f"lqg + capstan branch on the target: {rep['samples']} samples, max difference "
          f"{rep['max_command_difference_relative']:.2g} (relative), {rep['budget']['instructions_max']} instructions")
    # measured 1.5e-4 of the largest |u| (c = 0 on the same file: 7.4e-6), at t = 0.2518 s where the branch
    # switches to loosening: the float inputs move the switch by a sample; the host's float C on the loop's
    # unrounded inputs gives the same 1.5e-4 there (its own arithmetic 8.4e-6: test_rig_structures_export.py)
    assert rep["samples"] == 3200 and rep["max_command_difference_relative"] < 3e-4
    # expf on the M4F: 441 instructions measured, against 219 without the branch
    assert rep["budget"]["fits"] and 5 < rep["budget"]["instructions_max"] < 600
