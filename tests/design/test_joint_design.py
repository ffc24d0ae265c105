"""tsmdob design on a [joints] file (tsmdob.design.joints): the scan's choice is one grid step
below the fastest speed the sampled check passes and itself passes; the gate refuses what fails
and writes nothing then; the tuned file reloads to the chosen loop; the command line."""

import dataclasses
from pathlib import Path

import pytest

from tsmdob.cli import main
from tsmdob.control.joint_control import joint_controller
from tsmdob.design.joints import design_joint_loop, write_joint_design
from tsmdob.robust.joints import certify_joint_loop
from tsmdob.scenario.joints import load_joint_control_scenario
from tsmdob.sim.joint_control import JointHold

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "wrist_control.toml"


@pytest.fixture(scope="module")
def short():
    s = load_joint_control_scenario(EXAMPLE)
    return dataclasses.replace(s, duration_s=0.3, settle_s=0.1)


@pytest.fixture(scope="module")
def designed(short):
    return design_joint_loop(short, "motor_pid", low=170.0, high=230.0, check_samples=20, verify_samples=1,
                             echo=lambda *_: None)


def test_the_choice_is_a_step_below_the_fastest_that_passes_and_passes_itself(short, designed):
    d = designed
    assert d.verified and d.option == "bandwidth_rad_s"
    values = [w for w, _, _ in d.scan]
    ok = [w for w, good, _ in d.scan if good]
    i = values.index(d.value)
    assert d.scan[i][1] and d.scan[i + 1][1]  # it and its next faster grid point pass
    assert all(not good for w, good, _ in d.scan if w > values[i + 1])  # nothing faster than that passes
    assert max(ok) == values[i + 1]
    # independently: the check on the chosen loop passes, one grid step above the fastest passing it fails
    ctrl = joint_controller("motor_pid", short.params, 1e-3, bandwidth_rad_s=d.value)
    chosen = certify_joint_loop(ctrl, short.params, samples=20)
    assert chosen.conditions["stable_on_checked_plants"]
    over = joint_controller("motor_pid", short.params, 1e-3, bandwidth_rad_s=values[i + 2])
    too_fast = certify_joint_loop(over, short.params, samples=20)
    assert not too_fast.conditions["stable_on_checked_plants"]
    # the scan records each check's largest |z| (the certificate's field): inside the unit circle where it passed
    assert d.scan[i][2] == chosen.largest_abs_z < 1.0 <= too_fast.largest_abs_z == d.scan[i + 2][2]
    assert d.gate["plants"] == 2 and d.gate["convergence_rel"] < 0.01


def test_the_tuned_file_reloads_to_the_chosen_loop_and_a_refused_design_writes_nothing(short, designed, tmp_path):
    files = write_joint_design(designed, EXAMPLE, tmp_path)
    assert {p.name for p in files} == {"report.md", "report.json", "tuned.toml"}
    t = load_joint_control_scenario(tmp_path / "tuned.toml")
    assert t.controllers == ("motor_pid",) and t.options["motor_pid"]["bandwidth_rad_s"] == designed.value
    assert t.params.chain == short.params.chain
    # a hold with a 1e-6 degree limit-cycle threshold: every candidate is refused, nothing is written
    hold = dataclasses.replace(short, reference=JointHold((0.2, -0.1), 0.1))
    bad = design_joint_loop(hold, "motor_pid", low=160.0, high=190.0, check_samples=0, verify_samples=0,
                            candidates=2, limit_cycle_deg=1e-6, echo=lambda *_: None)
    assert not bad.verified and len(bad.refused) == 2 and all("hold limit cycle" in why for _, why in bad.refused)
    (tmp_path / "bad").mkdir()
    files = write_joint_design(bad, EXAMPLE, tmp_path / "bad")
    assert {p.name for p in files} == {"report.md", "report.json"}
    assert "no candidate passed the gate" in (tmp_path / "bad" / "report.md").read_text()


def test_tsmdob_design_on_a_joints_file(tmp_path, capsys):
    text = EXAMPLE.read_text().replace("duration_s = 2.0", "duration_s = 0.3").replace("settle_s = 1.0",
                                                                                      "settle_s = 0.1")
    text += "\n[joint_control.design]\nlow = 180.0\nhigh = 200.0\nverify_samples = 1\n"
    path = tmp_path / "w.toml"
    path.write_text(text)
    assert main(["design", str(path), "--structure", "motor_pid_hysteresis", "--samples", "10", "--out",
                 str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "tuned: bandwidth_rad_s = " in out and (tmp_path / "d" / "tuned.toml").exists()
    assert main(["design", str(path), "--structure", "p_dob", "--out", str(tmp_path / "x")]) == 2
    assert "--structure must be one of joint_pid" in capsys.readouterr().err
    assert main(["design", "--structure", "motor_pid", "--out", str(tmp_path / "y")]) == 2
    assert "it needs a [joints] file" in capsys.readouterr().err
    assert main(["design", str(path), "--structure", "motor_pid", "--pareto", "--out", str(tmp_path / "z")]) == 2
    assert "--pareto is for a single-tendon scenario" in capsys.readouterr().err
