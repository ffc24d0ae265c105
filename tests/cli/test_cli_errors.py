"""Command-line errors a new user met: one diverging controller leaves the others'
results, paths that are not config files give one-line errors, the designed-on plant
is printed (defects found when tsmdob was tried as a new user would)."""

from tsmdob.cli import main


def test_one_diverging_controller_leaves_the_others_results(tmp_path, capsys):
    # the dynamic coupling under Table 4's PI diverges (README); open loop does not
    path = tmp_path / "d.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\ncoupling = "dynamic"\ncontroller = ["open_loop", "pi"]\n'
                    'duration_s = 0.05\n[reference]\nkind = "step"\namplitude = 1.0\n')
    out = tmp_path / "o"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pi diverged at t = " in err and "open_loop are written" in err
    assert (out / "open_loop.csv").exists() and not (out / "pi.csv").exists()


def test_paths_that_are_not_config_files_give_one_line_errors(tmp_path, capsys):
    assert main(["model", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    binary = tmp_path / "b.toml"
    binary.write_bytes(bytes(range(256)))
    assert main(["model", str(binary)]) == 2
    assert str(binary) in capsys.readouterr().err
    afile = tmp_path / "taken"
    afile.write_text("x")
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\nduration_s = 0.002\n')
    assert main(["simulate", str(path), "--out", str(afile)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_the_designed_on_plant_is_printed(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nplant = "lee2025-real"\nduration_s = 0.002\ncontroller = "pi"\n')
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 0
    assert 'designed on: the plant itself (lee2025-real; simulation.nominal = "self")' in capsys.readouterr().out
