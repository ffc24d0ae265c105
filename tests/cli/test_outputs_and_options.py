"""Regression tests for the defects of issue 28 ("what a newcomer trusts")."""

import re
from pathlib import Path

import pytest

from tsmdob.cli import main

ROOT = Path(__file__).resolve().parents[2]
SWEEP_CFG = ('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\nduration_s = 0.002\n'
             '[reference]\nkind = "step"\namplitude = 5.0\n[sweep]\nchunk_size = 1\n')


def _cfg(tmp_path, text=SWEEP_CFG, name="s.toml"):
    cfg = tmp_path / name
    cfg.write_text(text)
    return cfg


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A finished two-sample sweep made by the command line, in <tmp>/sw."""
    where = tmp_path_factory.mktemp("sweep")
    assert main(["sweep", str(_cfg(where)), "--samples", "2", "--workers", "1", "--out", str(where / "sw")]) == 0
    return where


def test_the_documented_read_parquet_line_reads_a_sweep(swept, monkeypatch):
    """Defect 1: the tutorial's line pd.read_parquet("sw/data") reads the sweep (figures beside it)."""
    text = (ROOT / "docs" / "tutorials" / "sweeps.md").read_text()
    block = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "read_parquet" in b)
    assert (swept / "sw" / "cdf_rms_error.png").exists()
    monkeypatch.chdir(swept)
    ns = {}
    exec(block, ns)
    assert sorted(ns["df"]["sample_id"]) == [0, 1]
    dask_line = re.search(r"dask\.dataframe\.read_parquet\(\"([^\"]+)\"\)", block).group(1)
    import dask.dataframe as dd

    assert sorted(dd.read_parquet(dask_line).compute()["sample_id"]) == [0, 1]
    readme = (ROOT / "README.md").read_text()
    assert 'pandas.read_parquet("tsmdob-sweep/data")' in readme


def test_replay_reads_the_data_subfolder(swept, capsys):
    assert main(["sweep", "replay", str(swept / "sw"), "1"]) == 0
    assert "recorded" in capsys.readouterr().out


SIM_CFG = ('[simulation]\nplant = "lee2025-real"\nnominal = "lee2025-nominal"\ncontroller = {c}\n'
           'duration_s = 0.002\n[reference]\nkind = "step"\namplitude = 5.0\n')


def _entries(folder):
    return sorted(p.name for p in folder.iterdir())


def test_a_reused_out_folder_is_refused_then_replaced_with_overwrite(tmp_path, capsys):
    """Defect 2: stale files of an older run stayed and were listed as written."""
    out = tmp_path / "o"
    two = _cfg(tmp_path, SIM_CFG.format(c='["pi", "p_dob"]'), "two.toml")
    one = _cfg(tmp_path, SIM_CFG.format(c='"pi"'), "one.toml")
    assert main(["simulate", str(two), "--out", str(out)]) == 0
    assert "p_dob.csv" in _entries(out)
    capsys.readouterr()
    assert main(["simulate", str(one), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(out) in err and "--overwrite" in err and "p_dob.csv" in err
    assert "p_dob.csv" in _entries(out)  # refused: left as it was
    assert main(["simulate", str(one), "--out", str(out), "--overwrite"]) == 0
    printed = capsys.readouterr().out
    assert "p_dob.csv" not in _entries(out)
    wrote = next(line for line in printed.splitlines() if line.startswith("wrote "))
    assert "p_dob" not in wrote and "pi.csv" in wrote and "metrics.json" in wrote
    assert _entries(tmp_path) == ["o", "one.toml", "two.toml"]  # no temporary folder left


def test_overwrite_never_clears_a_folder_tsmdob_did_not_write(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"'))
    assert main(["simulate", str(cfg), "--out", str(mine), "--overwrite"]) == 2
    assert "did not write" in capsys.readouterr().err
    assert _entries(mine) == ["notes.txt"]


def test_ctrl_c_during_reproduce_leaves_no_partial_folder(tmp_path, monkeypatch, capsys):
    """Defect 2: Ctrl-C left pi.csv and pi_dob.csv.tmp and no metrics."""
    import tsmdob.scenario.runner as runner

    def interrupted(out_dir, results, metrics):
        (out_dir / "pi.csv").write_text("half")
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "run_controllers", lambda s: ({"pi": None}, {"pi": {"status": "ok"}}))
    monkeypatch.setattr(runner, "write_outputs", interrupted)
    assert main(["reproduce", "--out", str(tmp_path / "r")]) == 130
    assert _entries(tmp_path) == []


def test_a_failed_sweep_or_compare_leaves_no_folder(tmp_path, capsys):
    """Defect 2: a failing sweep left a folder holding only sweep.json."""
    # the sampled-data loop runs at fixed steps: adaptive steps with [sampling] are refused before any work
    cfg = _cfg(tmp_path, SWEEP_CFG + 'engine = "adaptive"\n[sampling]\nsample_time_s = 1e-4\n')
    assert main(["sweep", str(cfg), "--samples", "2", "--workers", "1", "--out", str(tmp_path / "sw")]) == 2
    assert "cannot run the sampled-data loop" in capsys.readouterr().err
    assert main(["compare", str(cfg), "--samples", "2", "--workers", "1", "--out", str(tmp_path / "c")]) == 2
    assert _entries(tmp_path) == ["s.toml"]


def test_a_finished_sweep_folder_is_refused_and_replaced_with_overwrite(swept, capsys):
    cfg = swept / "s.toml"
    out = swept / "sw"
    assert main(["sweep", str(cfg), "--samples", "2", "--workers", "1", "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    (out / "stale.png").write_bytes(b"old")
    assert main(["sweep", str(cfg), "--samples", "2", "--workers", "1", "--out", str(out), "--overwrite"]) == 0
    wrote = [line for line in capsys.readouterr().out.splitlines() if line.startswith("wrote ")]
    assert len(wrote) == 1 and "summary.txt" in wrote[0] and "2 Parquet chunks in data/" in wrote[0]
    assert "stale.png" not in _entries(out)


def test_plan_does_not_overwrite_a_rig_log(tmp_path, capsys):
    """Defect 3: identify --plan --out victim.csv overwrote an existing log."""
    victim = tmp_path / "victim.csv"
    victim.write_text("time_s,voltage_V\n0,1\n")
    assert main(["identify", "--plan", "staircase", "--out", str(victim)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "already exists" in err and "--overwrite" in err
    assert victim.read_text() == "time_s,voltage_V\n0,1\n"
    assert main(["identify", "--plan", "staircase", "--out", str(victim), "--overwrite"]) == 0
    assert victim.read_text() != "time_s,voltage_V\n0,1\n"
    import tsmdob
    from tsmdob.identify import plan_excitation, write_log

    with pytest.raises(ValueError, match="already exists"):
        write_log(plan_excitation("staircase", tsmdob.load_preset("lee2025-real")), victim)


@pytest.mark.parametrize("argv", [["reproduce"], ["export-c", "CFG"], ["analyze", "--plots", "/proc/x/plots"]])
def test_an_unwritable_out_names_the_option_before_any_work(tmp_path, capsys, argv):
    """Defect 8: raw [Errno 2] for --out /proc/x, --plots and export-c --out."""
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"'))
    argv = [str(cfg) if a == "CFG" else a for a in argv]
    if "--plots" not in argv:
        argv += ["--out", "/proc/x/out"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert ("--plots '/proc/x/plots'" in err or "--out '/proc/x/out'" in err) and "cannot make a folder" in err


@pytest.mark.parametrize("argv", [["analyze", "--plots", "FILE"], ["export-c", "CFG", "--out", "FILE"]])
def test_an_out_that_is_a_file_is_refused(tmp_path, capsys, argv):
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"'))
    f = tmp_path / "f.txt"
    f.write_text("x")
    argv = [str(cfg) if a == "CFG" else str(f) if a == "FILE" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "is not a folder" in err and "Errno" not in err and f.read_text() == "x"


def test_pandas_and_pyarrow_come_with_a_plain_install():
    """Defect 4: `pip install .` left out pandas/pyarrow and the sweep failed after 20 s."""
    import tomllib

    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    names = {re.match(r"[A-Za-z0-9_.-]+", d).group(0).lower() for d in deps}
    assert {"pandas", "pyarrow"} <= names
    assert "'.[sweep]'" not in (ROOT / "README.md").read_text()


def test_an_output_spacing_that_is_not_a_multiple_of_the_step_is_refused(tmp_path):
    """Defect 6: output_dt_s = 3.3e-6 recorded at 3e-6."""
    from tsmdob.scenario import load_scenario
    from tsmdob.sim import PI, Step, simulate

    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"').replace("duration_s", "output_dt_s = 3.3e-6\nduration_s"))
    with pytest.raises(ValueError, match=r"simulation.output_dt_s must be a whole multiple of simulation.step_s "
                                         r"= 1e-06 s.*got 3.3e-06 s"):
        load_scenario(cfg)
    real = __import__("tsmdob").load_preset("lee2025-real")
    with pytest.raises(ValueError, match=r"output_dt_s must be a whole multiple of step_s = 1e-06 s"):
        simulate(real, PI.from_params(real), Step(1.0), 0.001, output_dt_s=3.3e-6)
    res = simulate(real, PI.from_params(real), Step(1.0), 0.001, output_dt_s=3e-6)
    assert res.time[1] == pytest.approx(3e-6)


def test_a_negative_uncertainty_margin_is_refused(tmp_path):
    """Defect 6: a negative simulation.uncertainty_margin was ignored by sweep."""
    from tsmdob.scenario import load_scenario

    plain = _cfg(tmp_path, SIM_CFG.format(c='"pi"').replace("duration_s", "uncertainty_margin = -0.2\nduration_s"))
    with pytest.raises(ValueError, match=r"simulation.uncertainty_margin.*-0.2"):
        load_scenario(plain)
    cfg = _cfg(tmp_path, SWEEP_CFG.replace("duration_s", "uncertainty_margin = -0.2\nduration_s"), "sw.toml")
    assert main(["sweep", str(cfg), "--samples", "1", "--workers", "1", "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("value", ["", "pi,", ",pi"])
def test_empty_controller_names_are_refused(tmp_path, capsys, value):
    """Defect 6: --controllers "" ran all seven."""
    assert main(["compare", "--controllers", value, "--samples", "1", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "--controllers" in err and repr(value) in err
    from tsmdob.sweep.compare import compared_scenario

    with pytest.raises(ValueError, match="compare.controllers"):
        compared_scenario(None, [])
    assert _entries(tmp_path) == []


MAP = ["analyze", "--map", "q_time_constant_s", "integral_gain_V_per_Ns"]


@pytest.mark.parametrize("extra,words", [
    (["--map", "q_time_constant_s", "q_time_constant_s"], ["--map", "q_time_constant_s", "twice"]),
    (["--span", "3", "0.3"], ["--span", "3 0.3", "LOW < HIGH"]),
    (["--span", "0", "2"], ["--span", "0 2"]),
    (["--grid", "0"], ["--grid", "got 0", ">= 2"]),  # defect 7: an IndexError
    (["--grid", "1"], ["--grid", "got 1"])])
def test_bad_map_options_are_refused_by_name(tmp_path, capsys, extra, words):
    """Defects 6 and 7: --map P P and a reversed --span were accepted; --grid 0 gave an IndexError."""
    argv = (MAP[:1] + extra if extra[0] == "--map" else MAP + extra) + ["--out", str(tmp_path / "m")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words) and "Traceback" not in err
    assert _entries(tmp_path) == []


def test_the_map_api_refuses_the_same_bad_input():
    from tsmdob.sweep.limit_cycle_map import limit_cycle_map

    with pytest.raises(ValueError, match="must differ"):
        limit_cycle_map(None, "q_time_constant_s", "q_time_constant_s", [1e-3, 2e-3], [1e-3, 2e-3])
    with pytest.raises(ValueError, match="at least 2 points"):
        limit_cycle_map(None, "q_time_constant_s", "integral_gain_V_per_Ns", [], [1.0, 2.0])
    with pytest.raises(ValueError, match="increasing"):
        limit_cycle_map(None, "q_time_constant_s", "integral_gain_V_per_Ns", [2e-3, 1e-3], [1.0, 2.0])


@pytest.mark.parametrize("opt", [["--duration", "1"], ["--seed", "3"], ["--sample-time", "1e-4"],
                                 ["--voltage-limit", "6"], ["--current-limit", "1"]])
def test_plan_only_options_are_refused_when_identifying_from_logs(tmp_path, capsys, opt):
    """Defect 6: identify LOG --duration --seed ignored the plan-only options."""
    log = tmp_path / "log.csv"
    assert main(["identify", "--plan", "staircase", "--out", str(log)]) == 0
    capsys.readouterr()
    assert main(["identify", str(log), *opt]) == 2
    err = capsys.readouterr().err
    assert opt[0] in err and "--plan" in err


def test_log_only_options_are_refused_with_plan(tmp_path, capsys):
    assert main(["identify", "--plan", "chirp", "--scenario", str(tmp_path / "s.toml"),
                 "--out", str(tmp_path / "p.csv")]) == 2
    assert "--scenario" in capsys.readouterr().err and _entries(tmp_path) == []


def test_export_c_exports_every_controller_of_the_scenario(tmp_path, capsys):
    """Defect 6: a two-controller scenario exported only the first."""
    cfg = _cfg(tmp_path, SIM_CFG.format(c='["pi", "p_dob"]'))
    assert main(["export-c", str(cfg), "--out", str(tmp_path / "c")]) == 0
    printed = capsys.readouterr().out
    for key in ("pi", "p_dob"):
        assert (tmp_path / "c" / key / "tsmdob_controller.c").exists() and f"({key} controller" in printed
    one = _cfg(tmp_path, SIM_CFG.format(c='"p_dob"'), "one.toml")
    assert main(["export-c", str(one), "--out", str(tmp_path / "c1")]) == 0
    assert (tmp_path / "c1" / "tsmdob_controller.c").exists()
    bad = _cfg(tmp_path, SIM_CFG.format(c='["pi", "capstan_ff"]'), "bad.toml")
    assert main(["export-c", str(bad), "--out", str(tmp_path / "c2")]) == 2
    assert "capstan_ff" in capsys.readouterr().err and not (tmp_path / "c2").exists()


def test_a_run_too_big_for_memory_is_refused_with_the_estimate(tmp_path, capsys, monkeypatch):
    """Defect 7: segments = 100000000 ended in a MemoryError after 91 s."""
    import time

    import tsmdob
    from tsmdob.params import dumps_toml, params_to_dict

    data = params_to_dict(tsmdob.load_preset("lee2025-real"))
    data["tendon"]["segments"] = 100_000_000
    cfg = _cfg(tmp_path, dumps_toml(data) + '[simulation]\ncontroller = "pi"\nduration_s = 0.002\n'
               '[reference]\nkind = "step"\namplitude = 5.0\n')
    t0 = time.perf_counter()
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert time.perf_counter() - t0 < 10
    assert "GB" in err and "100000000 segments (tendon.segments)" in err and "available" in err
    assert not (tmp_path / "o").exists()
    import tsmdob.sim.engine as engine
    from tsmdob.sim import PI, Step, simulate

    monkeypatch.setattr(engine, "available_memory_bytes", lambda: 1e4)  # 10 kB: a plain run is refused too
    real = tsmdob.load_preset("lee2025-real")
    with pytest.raises(ValueError, match=r"would need about .* GB \(20 segments"):
        simulate(real, PI.from_params(real), Step(1.0), 0.01)


def test_numpy_numbers_show_as_plain_numbers_in_messages(tmp_path):
    """Defect 8: np.float64(2.0) appeared in messages."""
    import numpy as np

    from tsmdob.identify import identify, read_log, write_log
    from tsmdob.params import validate as v

    with pytest.raises(ValueError, match=r"got 2\.0$"):
        v.whole("sweep.chunk_size", np.float64(2.0), 1)
    with pytest.raises(ValueError, match=r"got \[1\.5, 2\.0\]$"):
        v.whole("x", [np.float64(1.5), 2.0], 1)
    t = np.arange(200) * 1e-4
    log = write_log({"time_s": t, "voltage_V": np.full_like(t, 2.0), "current_A": np.full_like(t, 0.1),
                     "force_N": np.full_like(t, 1.0)}, tmp_path / "flat.csv")
    import tsmdob

    with pytest.raises(ValueError) as exc:
        identify([read_log(log)], tsmdob.load_preset("lee2025-real"))
    assert "np.float64" not in str(exc.value) and "(2.0)" in str(exc.value)


@pytest.mark.parametrize("kind,words", [("pi", "Sampled-data PI force"),
                                        ("pi_dob", "Sampled-data PI + disturbance observer force"),
                                        ("p_dob", "Sampled-data P + disturbance observer force")])
def test_the_c_header_names_the_exported_controller(kind, words):
    """Defect 8: a p_dob export's header said "PI + disturbance observer"; main.c had no legend."""
    import tsmdob
    from tsmdob.codegen.c import render_c
    from tsmdob.sim.sampled import DiscreteController, SampledSettings

    nom = tsmdob.load_preset("lee2025-nominal")
    files = render_c(DiscreteController.build(kind, SampledSettings(), nom, nom))
    assert words in files["tsmdob_controller.h"]
    assert 'printf("# k u_V d_hat_V y_N' in files["main.c"]


def test_sweep_summary_columns_never_run_together():
    """Defect 8: the summary printed 0.00060980.00070160.0007118."""
    import pandas as pd

    from tsmdob.sweep.runner import METRICS
    from tsmdob.sweep.summary import summarize

    vals = [0.0006098, 0.0007016, 0.0007118]
    df = pd.DataFrame({"sample_id": range(3), **{f"{k}_status": ["ok"] * 3 for k in ("pi", "pi_dob")},
                       **{f"{k}_{m}": [123456.7, 0.0007016, 0.0007118] if m == "rms_voltage_V" else vals
                          for k in ("pi", "pi_dob") for m in METRICS}})
    text = summarize(df)
    for line in text.splitlines():
        assert not re.search(r"\d\.\d+\d\.\d", line.replace("e-", "e_")), line
    row = next(line for line in text.splitlines() if line.startswith("rms_error_N")).split()
    assert row[1:] == ["0.0007016", "0.0007108", "0.0007118"] * 2  # median, p95, worst of both


def test_design_report_counts_the_screen_and_skips_infinite_limits():
    """Defect 8: --screen-samples 1 was 'tracking on 2 more plants'; 'peak current 1.08 <= inf: held'."""
    from types import SimpleNamespace

    from tsmdob.design.tune import constraint_checks, screen_line

    line = screen_line({"screen_samples": 1, "screen_plants": 2, "screen_diverged": 0})
    assert "the scenario's plant and 1 more plant," in line
    c = {"disturbance.limit_cycle_amplitude_N.worst": 0.01, "tracking.peak_current_A.worst": 1.08, "diverged": 0}
    for test in ("tracking", "disturbance", "noise"):
        c[f"{test}.peak_voltage_V.worst"] = 5.0
    res = SimpleNamespace(confirmation={"tuned": c}, settings={"limit_cycle_N": 0.02, "voltage_limit_V": 12.0,
                                                               "current_limit_A": float("inf")})
    lines = constraint_checks(res)
    assert "peak current [A] 1.08: no limit (design.current_limit_A = inf)" in lines
    assert not any("inf: held" in x for x in lines)


def test_out_dot_in_an_empty_folder_writes_there(tmp_path, monkeypatch):
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"'))
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    assert main(["simulate", str(cfg), "--out", "."]) == 0
    assert {"pi.csv", "metrics.json"} <= set(_entries(here))
    assert _entries(tmp_path) == ["here", "s.toml"]


def test_a_reference_no_tendon_can_carry_is_refused_not_blamed_on_the_step(tmp_path, capsys):
    """Defect 8: a 1e30 N reference got the advice 'try a smaller step_s'."""
    cfg = _cfg(tmp_path, SIM_CFG.format(c='"pi"').replace("amplitude = 5.0", "amplitude = 1e30"))
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "reference peaks at 1e+30" in err and "tension_limit_N" in err and "step_s" not in err


@pytest.mark.parametrize("value", ["0", "1", "1.5", "-1"])
def test_the_confidence_bounds_are_one_rule(tmp_path, capsys, value):
    """Defect 8: --confidence 1 said 'must be < 1', --confidence 1.5 'must be in (0.0, 1.0]'."""
    log = tmp_path / "l.csv"
    assert main(["identify", "--plan", "staircase", "--out", str(log)]) == 0
    capsys.readouterr()
    assert main(["identify", str(log), "--confidence", value]) == 2
    err = capsys.readouterr().err
    assert "--confidence" in err and "must be in (0, 1), the open interval" in err


# --- item 5: one scenario file for every command -------------------------------------

ONE_FILE = """[simulation]
plant = "lee2025-real"
nominal = "lee2025-nominal"
controller = "pi"
duration_s = 0.02
[sampling]
sample_time_s = 1e-4
[sweep]
margin = 0.1
[compare]
ramp_s = 0.02
[design]
voltage_limit_V = 24.0
"""


def test_one_scenario_file_serves_every_command(tmp_path, capsys):
    path = tmp_path / "one.toml"
    path.write_text(ONE_FILE)
    assert main(["model", str(path)]) == 0
    assert main(["analyze", str(path), "--linear-only"]) == 0
    assert main(["export-c", str(path), "--out", str(tmp_path / "c")]) == 0
    assert main(["simulate", str(path), "--out", str(tmp_path / "sim")]) == 0
    capsys.readouterr()
    # the command that reads a table still checks its keys
    path.write_text(ONE_FILE.replace("margin = 0.1", "margni = 0.1"))
    assert main(["sweep", str(path), "--samples", "2", "--out", str(tmp_path / "sw")]) == 2
    assert "unknown key sweep.margni" in capsys.readouterr().err


def test_scenario_new_writes_a_complete_file_that_loads_to_the_paper_scenario(tmp_path, capsys):
    import tomllib

    from tsmdob.design.tune import DESIGN_DEFAULTS
    from tsmdob.scenario import load_scenario, paper_scenario
    from tsmdob.sweep.compare import COMPARE_DEFAULTS
    from tsmdob.sweep.runner import scenario_and_options

    out = tmp_path / "start.toml"
    assert main(["scenario", "new", "--out", str(out)]) == 0
    text = out.read_text()
    assert {"simulation", "reference", "motor", "tendon", "route", "friction", "link", "controller"} <= set(
        tomllib.loads(text))
    s, paper = load_scenario(out), paper_scenario()
    assert (s.params, s.nominal, s.reference, s.controller, s.coupling, s.duration_s) == (
        paper.params, paper.nominal, paper.reference, paper.controller, paper.coupling, paper.duration_s)
    # the optional tables it shows as comments are valid as written, once uncommented
    lines = [ln[2:].split("  #")[0] if ln.startswith("# [") or (ln.startswith("# ") and " = " in ln) else ln
             for ln in text.splitlines()]
    full = tmp_path / "full.toml"
    full.write_text("\n".join(lines))
    scen, opts, tables = scenario_and_options(full, {"compare": COMPARE_DEFAULTS, "design": DESIGN_DEFAULTS})
    assert scen.sampling is not None and scen.disturbance is not None and scen.uncertainty is not None
    assert tables["compare"]["ramp_s"] == 0.02 and opts["margin"] == 0.1
    # never over an existing file without --overwrite
    assert main(["scenario", "new", "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["scenario", "new", "--out", str(out), "--plant", "lee2025-nominal", "--overwrite"]) == 0
    assert load_scenario(out).params == paper.nominal
