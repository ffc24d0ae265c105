"""The joint loops exported to C (tsmdob.codegen.joint_c): compiled with the host's C compiler
(the Cortex-M4F build's flags: -Wdouble-promotion -Werror) and run on the inputs the Python
controller saw in a recorded sampled-loop run of the planar wrist, sample by sample; the float
build cross-compiled with arm-none-eabi-gcc; ``tsmdob export-c`` on a [joints] file."""

import dataclasses
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from c_driver import run_driver

from tsmdob.cli import main
from tsmdob.codegen.joint_c import JOINT_SOURCE, export_joint_c, render_joint_c
from tsmdob.control.joint_control import JOINT_CONTROLLERS, joint_controller
from tsmdob.params.groups import Environment
from tsmdob.params.joints import planar_wrist
from tsmdob.sim.joint_control import JointHold, JointSines, simulate_joint_control

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "wrist_control.toml"
TORQUE_EXAMPLE = EXAMPLE.with_name("wrist_torque.toml")
SINE = JointSines((math.radians(30.0),) * 2, (1.0, 1.0), (0.0, -math.pi / 2))
FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion"]

DRIVER = r"""#include <stdio.h>
#include "tsmdob_joint.h"
#define NJ TSMDOB_JOINT_N_JOINTS
#define NM TSMDOB_JOINT_N_MOTORS
#define NY TSMDOB_JOINT_N_MEASURED
int main(void)
{
    tsmdob_joint_state st;
    double x;
    tsmdob_real q[NJ], qd[NJ], qa[NJ], y[NY], u[NM];
    int i;
    tsmdob_joint_init(&st);
    for (;;) {
        for (i = 0; i < 3 * NJ + NY; ++i) {
            if (scanf("%la", &x) != 1) return 0;
            if (i < NJ) q[i] = (tsmdob_real)x;
            else if (i < 2 * NJ) qd[i - NJ] = (tsmdob_real)x;
            else if (i < 3 * NJ) qa[i - 2 * NJ] = (tsmdob_real)x;
            else y[i - 3 * NJ] = (tsmdob_real)x;
        }
        tsmdob_joint_step(&st, q, qd, qa, y, u);
        for (i = 0; i < NM; ++i) printf("%s%a", i ? " " : "", (double)u[i]);
        printf("\n");
    }
}
"""


@pytest.fixture(scope="module")
def runs():
    """Per controller: (inputs rows [q_ref, q_rate, q_acc, measured], the Python voltages) of a
    0.3 s sampled-loop run of the sine on the planar wrist."""
    params = planar_wrist()
    out = {}
    for name in JOINT_CONTROLLERS:
        ctrl = joint_controller(name, params, 1e-3)
        rows, us = [], []
        step = ctrl.step

        def recording(t, r, rd, rdd, q_enc, th_enc, step=step, ctrl=ctrl, rows=rows, us=us):
            u = step(t, r, rd, rdd, q_enc, th_enc)
            rows.append(np.concatenate([r, rd, rdd, q_enc if ctrl.measures == "joint" else th_enc]))
            us.append(np.copy(u))
            return u

        ctrl.step = recording
        simulate_joint_control(params, ctrl, SINE, 0.3)
        out[name] = (np.array(rows), np.array(us))
    return out


def compile_and_run(files: dict, rows, folder: Path) -> np.ndarray:
    return run_driver(files, DRIVER, rows, folder, source=JOINT_SOURCE, flags=FLAGS)


def python_on(name, rows) -> np.ndarray:
    """A fresh Python controller stepped on ``rows`` (the recorded inputs, or them rounded)."""
    ctrl = joint_controller(name, planar_wrist(), 1e-3)
    n = 2
    return np.array([ctrl.step(k * 1e-3, r[:n], r[n:2 * n], r[2 * n:3 * n], r[3 * n:], r[3 * n:])
                     for k, r in enumerate(rows)])


#: the double C against the Python controller, of the largest |u| (24 V: the first samples saturate on the
#: grip's initial step to -30 degrees); measured joint_pid 5.2e-16, motor_pid 6.9e-15, motor_pid_hysteresis 6.9e-15
DOUBLE = 1e-12
#: the float C's own arithmetic (inputs a float holds exactly on both sides) against Python in double, of the
#: largest |u|: measured joint_pid 2.7e-7, motor_pid 4.4e-6, motor_pid_hysteresis 5.2e-6
OWN = {"joint_pid": 1e-6, "motor_pid": 2e-5, "motor_pid_hysteresis": 2e-5}
#: the float C on the loop's own (double) inputs, the inputs' rounding to float included: measured joint_pid
#: 2.0e-6, motor_pid 7.8e-6, motor_pid_hysteresis 8.6e-6
UNSPLIT = {"joint_pid": 1e-5, "motor_pid": 3e-5, "motor_pid_hysteresis": 3e-5}


@pytest.mark.parametrize("name", list(JOINT_CONTROLLERS))
def test_the_compiled_c_matches_the_python_controller_sample_by_sample(runs, name, tmp_path):
    rows, us = runs[name]
    ctrl = joint_controller(name, planar_wrist(), 1e-3)
    scale = np.abs(us).max()
    assert len(rows) == 301 and scale > 0.5
    assert np.array_equal(python_on(name, rows), us)  # the fresh controller is the recorded one
    got = compile_and_run(render_joint_c(ctrl, real="double"), rows, tmp_path / "double")
    assert got.shape == us.shape
    err = np.abs(got - us).max() / scale
    print(f"{name} double: {err:.2g} of max |u| = {scale:.3g} V")
    assert err <= DOUBLE
    f32 = rows.astype(np.float32).astype(float)
    got = compile_and_run(render_joint_c(ctrl, real="float"), rows, tmp_path / "float")
    own = np.abs(got - python_on(name, f32)).max() / scale
    unsplit = np.abs(got - us).max() / scale
    print(f"{name} float: own {own:.2g}, on the loop's inputs {unsplit:.2g}")
    assert own <= OWN[name] and unsplit <= UNSPLIT[name]


def wrist_env():
    """planar_wrist() with a 1000 N/m spring (and 1 N s/m) at 2 cm on each joint."""
    w = planar_wrist()
    joints = tuple(dataclasses.replace(j, environment=Environment(1000.0, 1.0), contact_length_m=0.02)
                   for j in w.chain.joints)
    return w.replace(chain=dataclasses.replace(w.chain, joints=joints))


@pytest.mark.parametrize("sensor", ["proximal", "distal"])
def test_the_torque_loop_in_c_matches_python_sample_by_sample(sensor, tmp_path):
    """joint_torque on a hold of (10, -8) mN m reached in 0.1 s, 0.3 s: measured = the motor
    encoders then the sensor's tensions. Measured (proximal / distal): double 4.9e-15 / 5.7e-14 of
    max |u| (8.2 / 0.71 V); float, its own arithmetic 1.2e-4 / 1.1e-4 V, on the loop's own inputs
    1.4e-4 / 1.5e-4 V: about 6e-6 of the 24 V limit in both, the same in volts whatever the loop's
    swing (the motor PID's K_p e on float angles, as for the motor loops)."""
    params = wrist_env()
    opts = {"torque_sensor": sensor}
    ctrl = joint_controller("joint_torque", params, 1e-3, **opts)
    rows, us = [], []
    step = ctrl.step
    key = "tension_in" if sensor == "proximal" else "tension_out"

    def recording(t, r, rd, rdd, q_enc, th_enc, **tensions):
        u = step(t, r, rd, rdd, q_enc, th_enc, **tensions)
        rows.append(np.concatenate([r, rd, rdd, th_enc, tensions[key]]))
        us.append(np.copy(u))
        return u

    ctrl.step = recording
    simulate_joint_control(params, ctrl, JointHold((0.01, -0.008), 0.1), 0.3)
    rows, us = np.array(rows), np.array(us)

    def python(rows_):
        c = joint_controller("joint_torque", params, 1e-3, **opts)
        return np.array([c.step(k * 1e-3, r[:2], r[2:4], r[4:6], np.zeros(2), r[6:8],
                                **{key: r[8:]}) for k, r in enumerate(rows_)])

    assert np.array_equal(python(rows), us)
    scale = np.abs(us).max()
    got = compile_and_run(render_joint_c(joint_controller("joint_torque", params, 1e-3, **opts)), rows,
                          tmp_path / "double")
    err = np.abs(got - us).max() / scale
    f32 = rows.astype(np.float32).astype(float)
    gotf = compile_and_run(render_joint_c(joint_controller("joint_torque", params, 1e-3, **opts), real="float"),
                           rows, tmp_path / "float")
    own, unsplit = np.abs(gotf - python(f32)).max(), np.abs(gotf - us).max()
    print(f"joint_torque {sensor}: double {err:.2g} of max |u| = {scale:.3g} V; float own {own:.2g} V, on the "
          f"loop's inputs {unsplit:.2g} V")
    assert err <= DOUBLE and own <= 2.5e-4 and unsplit <= 3e-4


def test_the_joint_loop_with_an_integrator_deadband_in_c_is_the_python_step(tmp_path):
    """joint_pid with a deadband of half a joint count on a hold, where the error sits inside it:
    the C holds its integrators as the Python step does (double, to the same 1e-12)."""
    params = planar_wrist()
    band = math.pi / 4096  # half of one count of the 4096-count joint encoder
    ctrl = joint_controller("joint_pid", params, 1e-3, integrator_deadband_rad=band)
    rows, us = [], []
    step = ctrl.step

    def recording(t, r, rd, rdd, q_enc, th_enc):
        u = step(t, r, rd, rdd, q_enc, th_enc)
        rows.append(np.concatenate([r, rd, rdd, q_enc]))
        us.append(np.copy(u))
        return u

    ctrl.step = recording
    simulate_joint_control(params, ctrl, JointHold((0.2, -0.1), 0.1), 0.4)
    rows, us = np.array(rows), np.array(us)
    e = rows[:, :2] - rows[:, 6:8]
    assert np.any(np.abs(e[200:]) <= band) and np.any(np.abs(e) > band)  # both sides of the band are exercised
    got = compile_and_run(render_joint_c(joint_controller("joint_pid", params, 1e-3, integrator_deadband_rad=band)),
                          rows, tmp_path / "double")
    assert np.abs(got - us).max() <= DOUBLE * np.abs(us).max()


def test_the_float_export_cross_compiles_for_a_cortex_m4f(tmp_path):
    arm = shutil.which("arm-none-eabi-gcc")
    if arm is None:
        pytest.skip("arm-none-eabi-gcc is absent (Debian: apt-get install gcc-arm-none-eabi)")
    loops = [joint_controller(name, planar_wrist(), 1e-3) for name in JOINT_CONTROLLERS]
    for ctrl in [*loops, joint_controller("joint_torque", wrist_env(), 1e-3)]:
        name = ctrl.name
        files = render_joint_c(ctrl, real="float")
        folder = tmp_path / name
        folder.mkdir()
        for fname, text in files.items():
            (folder / fname).write_text(text)
        subprocess.run([arm, *FLAGS, "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-c",
                        JOINT_SOURCE], cwd=folder, check=True)
        nm = subprocess.run(["arm-none-eabi-nm", "tsmdob_joint.o"], cwd=folder, capture_output=True, text=True)
        # no double-precision library call in the float build (no software double arithmetic)
        assert not any(s in nm.stdout for s in ("__aeabi_d", " tanh\n", " exp\n")), nm.stdout


def test_tsmdob_export_c_writes_each_joint_loop(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export-c", str(EXAMPLE), "--out", str(out), "--float"]) == 0
    for name in JOINT_CONTROLLERS:
        header = (out / name / "tsmdob_joint.h").read_text()
        assert "typedef float tsmdob_real;" in header and f'#define TSMDOB_JOINT_CONTROLLER "{name}"' in header
        assert (out / name / JOINT_SOURCE).exists() and (out / name / "main.c").exists()
    assert "joint loop" in capsys.readouterr().out
    assert main(["export-c", str(EXAMPLE), "--out", str(out)]) == 2  # another run's outputs
    assert "overwrite" in capsys.readouterr().err
    assert main(["export-c", str(TORQUE_EXAMPLE), "--out", str(tmp_path / "t")]) == 0
    header = (tmp_path / "t" / "joint_torque" / "tsmdob_joint.h").read_text()
    assert '#define TSMDOB_JOINT_MEASURES "motor+tension_out"' in header
    assert "#define TSMDOB_JOINT_N_MEASURED 6" in header
    assert "tau_int[2]" in header and "tensions at the joint" in capsys.readouterr().out


def test_bad_input_names_the_field(tmp_path):
    with pytest.raises(ValueError, match="real must be 'double' or 'float', got 'half'"):
        render_joint_c(joint_controller("motor_pid", planar_wrist(), 1e-3), real="half")
    with pytest.raises(ValueError, match="ctrl must be a joint loop"):
        export_joint_c("motor_pid", tmp_path / "x")
