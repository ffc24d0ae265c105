"""The command line as a user types it."""

import json
import math
import subprocess
import sys

import pytest

import tsmdob
from tsmdob.cli import main

KEYS = ["lambda", "segment_stiffness_N_per_m", "effective_stiffness_N_per_m", "backlash_m",
        "beta0", "alpha1", "alpha0", "dc_gain_N_per_V"]


@pytest.mark.parametrize("name", ["lee2025-real", "lee2025-nominal"])
def test_model_json_keys_and_values(capsys, name):
    assert main(["model", "--preset", name, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == KEYS
    p = tsmdob.load_preset(name)
    m, arc = p.motor, p.route.arcs[0]
    # (A13) lambda = mu l / r for the presets' single arc; (17) beta_0 from the raw fields
    assert out["lambda"] == pytest.approx(p.friction.coulomb_coefficient * arc.length_m / arc.radius_m, rel=1e-12)
    lam = p.friction.coulomb_coefficient * arc.length_m / arc.radius_m
    ln = p.link
    expected = (m.efficiency * m.gear_ratio * ln.joint_pulley_radius_m * m.torque_constant_Nm_per_A * math.exp(-lam)
                / (ln.motor_pulley_radius_m * ln.contact_length_m))
    assert out["beta0"] == pytest.approx(expected, rel=1e-12)
    assert out["segment_stiffness_N_per_m"] == 2e7
    assert out["dc_gain_N_per_V"] == pytest.approx(p.beta0 / p.motor.resistance_ohm)


def test_presets_and_config_show_round_trip(capsys, tmp_path):
    assert main(["presets"]) == 0
    listing = capsys.readouterr().out
    assert "lee2025-real" in listing and "lee2025-nominal" in listing
    assert main(["config", "show", "lee2025-nominal"]) == 0
    path = tmp_path / "n.toml"
    path.write_text(capsys.readouterr().out)
    assert tsmdob.load_config(path) == tsmdob.load_preset("lee2025-nominal")
    assert main(["model", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["lambda"] == pytest.approx(0.36)


def test_bad_preset_is_a_clear_error(capsys):
    assert main(["model", "--preset", "nope"]) == 2
    assert "preset must be one of" in capsys.readouterr().err


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "tsmdob.cli", "model", "--json"],
                         capture_output=True, text=True, check=True).stdout
    assert list(json.loads(out)) == KEYS


def _all_parsers(parser):
    import argparse

    yield parser
    for action in parser._actions:  # argparse keeps subparsers here
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _all_parsers(sub)


def test_every_option_of_every_command_says_what_it_does():
    from tsmdob.cli import build_parser

    for p in _all_parsers(build_parser()):
        for action in p._actions:
            if action.dest not in ("help", "version", "command", "config_command", "func"):
                assert action.help, f"{p.prog}: {action.option_strings or action.dest} has no help text"


def test_version_and_help_tell_a_newcomer_what_this_is(capsys):
    import pytest

    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"tsmdob {tsmdob.__version__}"
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "tendon-sheath" in out and "tsmdob reproduce" in out and "thin layer" not in out
    with pytest.raises(SystemExit):
        main(["config", "show", "--help"])
    assert "lee2025-real" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    assert "[reference]" in capsys.readouterr().out


def test_packaging_files_exist():
    import pathlib

    root = pathlib.Path(__file__).parents[2]
    for name in ("LICENSE", "CITATION.cff", "CHANGELOG.md", "src/tsmdob/py.typed"):
        assert (root / name).is_file(), name
    assert "tsmdob-reproduce/" in (root / "README.md").read_text()


def test_simulating_does_not_import_python_control():
    # python-control and scipy.signal cost about 1 s of start-up; simulate does not need them
    code = ("import sys, tsmdob; from tsmdob.sim import simulate, PIDOB, Disturbance; "
            "print('control' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


NUMERICS = ("numpy", "scipy", "control", "numba", "matplotlib")
IMPORTED = ("import sys\n{body}\n"
            "print('imported:' + ','.join(sorted({{m.split('.')[0] for m in sys.modules}} & set({mods!r}))))")


def _imported_after(body: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", IMPORTED.format(body=body, mods=NUMERICS)], capture_output=True,
                         text=True, check=True).stdout.splitlines()[-1]
    assert out.startswith("imported:"), out
    return set(filter(None, out.removeprefix("imported:").split(",")))


def test_help_and_import_load_none_of_the_numerics():
    # issue 28: `tsmdob --help` took 3.6 s because the command line imported the whole
    # library; the start-up time itself is in benchmarks/startup.py, not timed here
    help_ = "from tsmdob.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass"
    assert _imported_after(help_) == set()
    assert _imported_after("import tsmdob") == set()
    # a command's own options still import what their defaults need, and only that
    assert "numba" not in _imported_after("from tsmdob.cli import main\nmain(['presets'])")


def test_lazy_package_names_resolve_and_unknown_names_fail():
    assert tsmdob.load_preset("lee2025-real").name == "lee2025-real"
    assert tsmdob.capstan.__name__ == "tsmdob.capstan"
    assert set(tsmdob.__all__) <= set(dir(tsmdob))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        tsmdob.nope  # noqa: B018


def test_each_command_parses_its_own_options_when_built_alone():
    # main builds only the named command's options; each must still parse as in the full parser
    from tsmdob.cli import build_parser

    full = build_parser()
    sub = next(a for a in full._actions if a.dest == "command")
    for name, parser in sub.choices.items():
        alone = next(a for a in build_parser(name)._actions if a.dest == "command").choices[name]
        assert [a.dest for a in alone._actions] == [a.dest for a in parser._actions], name
