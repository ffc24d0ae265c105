"""Joint-control scenarios (issue 27): docs/examples/wrist_control.toml reads back to
planar_wrist() with its [joint_control] table, strict keys name what is wrong, and
``tsmdob simulate`` runs a [joints] file into an output folder with metrics.json."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tsmdob.cli import main
from tsmdob.params.joints import joint_chain_params_to_dict, planar_wrist
from tsmdob.params.toml_io import ConfigError, read_toml
from tsmdob.scenario.joints import (
    JointControlScenario,
    is_joint_file,
    joint_control_scenario_from_dict,
    load_joint_control_scenario,
)
from tsmdob.sim.joint_control import JointHold, JointSines

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "wrist_control.toml"


def test_the_example_is_the_planar_wrist_under_the_three_loops():
    s = load_joint_control_scenario(EXAMPLE)
    assert s.params.chain == planar_wrist().chain and s.params.friction == planar_wrist().friction
    assert s.controllers == ("joint_pid", "motor_pid", "motor_pid_hysteresis")
    assert isinstance(s.reference, JointSines)
    np.testing.assert_allclose(s.reference.amplitude_rad, [math.radians(30.0)] * 2, rtol=1e-15)
    assert s.reference.frequency_Hz == (1.0, 1.0)
    np.testing.assert_allclose(s.reference.phase_rad, [0.0, -math.pi / 2], rtol=1e-15)
    assert s.options == {"motor_pid_hysteresis": {"smoothing_rad_s": 0.05, "load_compensation": True}}
    assert is_joint_file(read_toml(EXAMPLE)) and not is_joint_file({"simulation": {}})


def base(**joint_control):
    data = joint_chain_params_to_dict(planar_wrist())
    data["joint_control"] = joint_control
    return data


@pytest.mark.parametrize("table, message", [
    ({"controler": "motor_pid"}, r"unknown key joint_control\.controler \(allowed: controller, duration_s"),
    ({"controller": "pid"}, r"joint_control\.controller must name joint_pid, motor_pid, motor_pid_hysteresis, "
                            r"joint_torque, got 'pid'"),
    ({"controller": "motor_pid", "options": {"motor_pid": {"smoothing_rad_s": 1.0}}},
     r"controller 'motor_pid' has no option 'smoothing_rad_s'.*its options: bandwidth_rad_s"),
    ({"controller": "motor_pid", "options": {"joint_pid": {}}}, r"joint_control\.options\.joint_pid is for a "
                                                                 r"controller the scenario does not run"),
    ({"reference": {"kind": "sines", "amplitude_deg": [1.0], "frequency_Hz": [1.0, 1.0]}},
     r"joint_control\.reference\.amplitude_deg must be a list of 2 values"),
    ({"reference": {"kind": "hold", "angle_deg": [1.0, 2.0], "ramp": 0.1}},
     r"unknown key joint_control\.reference\.ramp \(allowed: kind, angle_deg, ramp_s\)"),
    ({"reference": {"kind": "square"}}, r"joint_control\.reference\.kind must be one of sines, hold"),
    ({"duration_s": 1.0, "settle_s": 2.0}, r"joint_control\.settle_s must be in \[0, duration_s"),
    ({"sample_time_s": -1.0}, r"joint_control\.sample_time_s"),
])
def test_bad_joint_control_tables_name_the_key(table, message):
    with pytest.raises(ConfigError, match=r"^my\.toml: " + message):
        joint_control_scenario_from_dict(base(**table), source="my.toml")


def test_an_unknown_section_is_refused():
    data = base()
    data["simulation"] = {}
    with pytest.raises(ConfigError, match=r"unknown section \[simulation\].*joint_control"):
        joint_control_scenario_from_dict(data, source="my.toml")


def test_a_hold_reference_reads_in_degrees():
    s = joint_control_scenario_from_dict(base(reference={"kind": "hold", "angle_deg": [20.0, -15.0],
                                                         "ramp_s": 0.1}))
    assert isinstance(s.reference, JointHold) and s.reference.ramp_s == 0.1
    np.testing.assert_allclose(s.reference.value(1.0), np.radians([20.0, -15.0]), rtol=1e-15)
    assert isinstance(s, JointControlScenario)


def test_tsmdob_simulate_runs_a_joints_file(tmp_path, capsys):
    data = EXAMPLE.read_text().replace("duration_s = 2.0", "duration_s = 0.1").replace("settle_s = 1.0",
                                                                                      "settle_s = 0.05")
    data = data.replace('controller = ["joint_pid", "motor_pid", "motor_pid_hysteresis"]',
                        'controller = ["motor_pid_hysteresis"]')
    path = tmp_path / "wrist.toml"
    path.write_text(data)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    m = metrics["motor_pid_hysteresis"]
    assert m["status"] == "ok" and m["joints"] == ["pitch", "grip"] and len(m["rms_error_deg"]) == 2
    header = (out / "motor_pid_hysteresis.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["time_s", "joint_angle_pitch_rad", "joint_angle_grip_rad"]
    assert "voltage_m_grip_V" in header and "tension_in_grip_b_N" in header
    assert "motor_pid_hysteresis: rms joint error (deg) pitch" in capsys.readouterr().out


def test_tsmdob_analyze_checks_the_joint_loops_of_a_joints_file(tmp_path, capsys):
    data = EXAMPLE.read_text().replace("[joint_control.options.motor_pid_hysteresis]",
                                       "[joint_control.options.joint_pid]\nbandwidth_rad_s = 150.0\n\n"
                                       "[joint_control.options.motor_pid_hysteresis]")
    path = tmp_path / "wrist.toml"
    path.write_text(data)
    assert main(["analyze", str(path), "--json"]) == 0
    certs = json.loads(capsys.readouterr().out)["joint_certificates"]
    assert list(certs) == ["joint_pid", "motor_pid", "motor_pid_hysteresis"]
    for c in certs.values():
        assert not c["ok"] and c["method"] == "sampled_check" and c["status"].startswith("not certified: checked on")
    # the default bandwidths pass on every checked plant; joint_pid at 150 rad/s (an option) does not
    assert not certs["joint_pid"]["conditions"]["stable_on_checked_plants"]
    assert certs["motor_pid"]["conditions"]["stable_on_checked_plants"]
    assert certs["motor_pid_hysteresis"]["conditions"]["stable_on_checked_plants"]
    assert main(["analyze", str(EXAMPLE)]) == 0
    text = capsys.readouterr().out
    assert "joint_pid: not certified: checked on 8692 plants" in text and "all stable" in text
    assert "unstable on" not in text
    assert main(["analyze", str(EXAMPLE), "--plots", str(tmp_path / "p")]) == 2
    assert "--plots is for a single-tendon scenario" in capsys.readouterr().err


TORQUE_EXAMPLE = EXAMPLE.with_name("wrist_torque.toml")


def test_a_torque_file_runs_the_torque_loop_checks_it_and_reports_in_newton_metres(tmp_path, capsys):
    s = load_joint_control_scenario(TORQUE_EXAMPLE)
    assert s.controllers == ("joint_torque",) and s.torque
    assert isinstance(s.reference, JointHold) and s.reference.angle_rad == (0.01, -0.008)  # N m for a torque loop
    assert all(j.environment.stiffness_N_per_m == 1000.0 for j in s.params.chain.joints)
    assert main(["simulate", str(TORQUE_EXAMPLE), "--out", str(tmp_path / "o")]) == 0
    assert "rms joint torque error (mN m)" in capsys.readouterr().out
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())["joint_torque"]
    # the distal sensor holds the joints' torque to within 1 % of the reference over the settled window
    assert m["status"] == "ok" and max(m["max_error_Nm"]) < 1e-4 and "rms_error_deg" not in m
    header = (tmp_path / "o" / "joint_torque.csv").read_text().splitlines()[0]
    assert "joint_reference_pitch_Nm" in header and "joint_torque_grip_Nm" in header
    assert main(["analyze", str(TORQUE_EXAMPLE), "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["joint_certificates"]["joint_torque"]
    # the environments' stiffness is one more factor of the box: 2^14 vertices and the 500 draws
    assert c["status"] == "not certified: checked on 16884 plants" and c["conditions"]["stable_on_checked_plants"]


@pytest.mark.parametrize(("edit", "message"), [
    ({"controller": ["joint_torque", "motor_pid"]}, "mixes angle loops and torque loops"),
    ({"reference": None}, "a torque loop needs \\[joint_control.reference\\]"),
    ({"reference": {"kind": "hold", "angle_deg": [1.0, 2.0]}},
     "unknown key joint_control.reference.angle_deg \\(allowed: kind, torque_Nm, ramp_s\\)"),
    ({"reference": {"kind": "hold", "torque_Nm": [0.01]}}, "torque_Nm must be a list of 2 values"),
    ({"reference": {"kind": "sines", "amplitude_Nm": [0.01, 0.01]}},
     "missing key joint_control.reference.frequency_Hz"),
])
def test_bad_torque_tables_name_the_key(edit, message):
    data = read_toml(TORQUE_EXAMPLE)
    for k, val in edit.items():
        if val is None:
            data["joint_control"].pop(k)
        else:
            data["joint_control"][k] = val
    if "motor_pid" in edit.get("controller", []):
        data["joint_control"].pop("options")
    with pytest.raises(ConfigError, match=message):
        joint_control_scenario_from_dict(data, "t.toml")
