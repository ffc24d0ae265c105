"""The joint loops compared over a chain's uncertainty set (tsmdob.sweep.joints): each row is
the sampled joint loop run on the plant its factors describe, the design chain first; the
routing's geometry stays put unless asked; processes give the same frame; ``tsmdob compare``
and ``tsmdob sweep`` on a [joints] file."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsmdob.cli import main
from tsmdob.control.joint_control import joint_controller
from tsmdob.robust.joints import chain_at_factors
from tsmdob.scenario.joints import load_joint_control_scenario
from tsmdob.sim.joint_control import joint_tracking_metrics, simulate_joint_control
from tsmdob.sweep.joints import GEOMETRY_FACTORS, joint_compare, joint_compare_summary

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "wrist_control.toml"


@pytest.fixture(scope="module")
def short():
    s = load_joint_control_scenario(EXAMPLE)
    return dataclasses.replace(s, controllers=("motor_pid", "joint_pid"), duration_s=0.3, settle_s=0.1, options={})


@pytest.fixture(scope="module")
def frame(short):
    return joint_compare(short, 2, seed=3)


def test_each_row_is_the_loop_run_on_the_plant_of_its_factors(short, frame):
    assert list(frame["sample_id"].unique()) == [0, 1, 2] and frame.attrs["unit"] == "deg"
    assert (frame["status"] == "ok").all() and len(frame) == 3 * 2 * 2
    factor_cols = [c for c in frame if c.startswith("factor_")]
    assert frame.loc[frame["sample_id"] == 0, factor_cols].isna().all().all()  # the design chain itself
    assert not any(c.removeprefix("factor_") in GEOMETRY_FACTORS for c in factor_cols)
    row = frame[(frame["sample_id"] == 2) & (frame["controller"] == "joint_pid")]
    factors = {c.removeprefix("factor_"): float(row[c].iloc[0]) for c in factor_cols}
    designed = joint_controller("joint_pid", short.params, 1e-3)  # on the file's chain, run on the draw
    res = simulate_joint_control(chain_at_factors(short.params, factors), designed, short.reference, 0.3,
                                 motor_encoder_counts=short.motor_encoder_counts, rtol=short.rtol, atol=short.atol)
    m = joint_tracking_metrics(res, settle_s=0.1)
    np.testing.assert_allclose(row["rms_error"], np.degrees(m["rms_error_rad"]), rtol=1e-12)
    np.testing.assert_allclose(row["limit_cycle"], np.degrees(m["limit_cycle_rad"]), rtol=1e-12)


def test_the_geometry_varies_only_when_asked_and_processes_give_the_same_frame(short, frame):
    geo = joint_compare(short, 1, seed=3, controllers=["motor_pid"], geometry=True)
    assert {f"factor_{k}" for k in GEOMETRY_FACTORS} <= set(geo.columns)
    two = joint_compare(short, 2, seed=3, workers=2)
    pd.testing.assert_frame_equal(two, frame)


def test_the_summary_counts_diverged_runs_and_takes_medians_and_worsts_of_the_rest():
    df = pd.DataFrame({"sample_id": [0, 1, 2, 0, 1, 2], "controller": ["a"] * 3 + ["b"] * 3, "joint": ["j"] * 6,
                       "status": ["ok", "ok", "diverged", "diverged", "diverged", "diverged"],
                       "rms_error": [1.0, 3.0, math.nan, math.nan, math.nan, math.nan],
                       "max_error": [2.0, 5.0, math.nan] + [math.nan] * 3,
                       "limit_cycle": [0.5, 0.1, math.nan] + [math.nan] * 3})
    t = joint_compare_summary(df)
    assert t.loc[("a", "j"), "rms_median"] == 2.0 and t.loc[("a", "j"), "rms_worst"] == 3.0
    assert t.loc[("a", "j"), "diverged"] == 1 and t.loc[("a", "j"), "plants"] == 2
    assert t.loc[("b", "j"), "diverged"] == 3 and t.loc[("b", "j"), "plants"] == 0


def test_tsmdob_compare_and_sweep_take_a_joints_file(tmp_path, capsys):
    text = EXAMPLE.read_text().replace("duration_s = 2.0", "duration_s = 0.3").replace("settle_s = 1.0",
                                                                                      "settle_s = 0.1")
    text = text.replace('controller = ["joint_pid", "motor_pid", "motor_pid_hysteresis"]',
                        'controller = ["motor_pid", "motor_pid_hysteresis"]')
    path = tmp_path / "w.toml"
    path.write_text(text)
    assert main(["compare", str(path), "--samples", "1", "--out", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    assert "Joint loops on 2 plants" in out and "| motor_pid_hysteresis | grip |" in out
    assert {p.name for p in (tmp_path / "c").iterdir()} >= {"runs.csv", "summary.md", "summary.csv", "compare_cdf.png"}
    assert main(["sweep", str(path), "--samples", "1", "--out", str(tmp_path / "s")]) == 0
    assert (tmp_path / "s" / "runs.csv").exists()
    assert main(["compare", str(path), "--engine", "fixed", "--out", str(tmp_path / "e")]) == 2
    assert "--engine is for a single-tendon scenario" in capsys.readouterr().err
    assert not (tmp_path / "e").exists()
