"""The code blocks of the README and the tutorials keep working (issue 28).

What each kind of block gets:

* ``python``: a page's blocks run in order in one namespace, in a fresh folder; the
  files a block reads (``my_scenario.toml``, a sweep in ``sw/``, an FMU) are made first
  by the short commands in :data:`SETUP`, the page's own commands with fewer samples, or
  (:data:`RUN_COMMANDS`) by the page's own commands as written;
* ``bash``: every ``tsmdob ...`` line (continuations joined, comments dropped) is parsed
  by the command line's own parser: its options, choices and arguments exist. Running
  them all would take hours (``compare --samples 200`` is about 45 min), so the commands
  are run by the tests of each command, not here;
* ``toml``: a fragment is merged into the paper's scenario and loaded the way the
  commands load it (strict keys, validated values).
"""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import pytest

from tsmdob.cli import build_parser

ROOT = Path(__file__).parents[2]
PAGES = [ROOT / "README.md", ROOT / "docs" / "index.md", *sorted((ROOT / "docs" / "tutorials").glob("*.md"))]
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", flags=re.S | re.M)
#: page -> commands (argv of tsmdob.cli.main) that make the files its python blocks read
SETUP = {
    "hardware.md": [["scenario", "new", "--out", "my_scenario.toml"]],
    "sweeps.md": [["sweep", "--samples", "2", "--workers", "1", "--engine", "reduced", "--out", "sw"]],
}
#: pages whose python blocks read what the page's own tsmdob commands write: those run first, as given
RUN_COMMANDS = {"fmu.md"}


def _blocks(page: Path, lang: str) -> list[str]:
    return [body for kind, body in FENCE.findall(page.read_text(encoding="utf-8")) if kind == lang]


def _commands(body: str):
    for line in body.replace("\\\n", " ").splitlines():
        line = line.split(" #")[0].strip()
        for part in re.split(r"\s*(?:&&|;)\s*", line):
            if part.startswith("tsmdob "):
                yield shlex.split(part)[1:]


def _pages_with(lang: str):
    return [pytest.param(p, id=p.name) for p in PAGES if p.exists() and _blocks(p, lang)]


@pytest.mark.parametrize("page", _pages_with("bash"))
def test_every_documented_command_parses(page):
    commands = [argv for body in _blocks(page, "bash") for argv in _commands(body)]
    assert commands, f"{page.name}: bash blocks without a tsmdob command"
    for argv in commands:
        try:
            build_parser(argv[0]).parse_args(argv)
        except SystemExit as exc:
            pytest.fail(f"{page.name}: `tsmdob {shlex.join(argv)}` does not parse (exit {exc.code})")


@pytest.mark.parametrize("page", _pages_with("toml"))
def test_every_documented_toml_fragment_loads(page, tmp_path):
    from tsmdob.params import dumps_toml
    from tsmdob.scenario import paper_scenario, scenario_to_dict
    from tsmdob.sweep.compare import COMPARE_DEFAULTS
    from tsmdob.sweep.runner import scenario_and_options

    for i, body in enumerate(_blocks(page, "toml")):
        fragment = tomllib.loads(body)
        data = scenario_to_dict(paper_scenario())
        for table, keys in fragment.items():
            data.setdefault(table, {}).update(keys)
        path = tmp_path / f"fragment{i}.toml"
        path.write_text(dumps_toml(data))
        scenario, opts, _ = scenario_and_options(path, {"compare": COMPARE_DEFAULTS})
        for key, value in fragment.get("sweep", {}).items():
            assert opts[key] == value
        for key, value in fragment.get("simulation", {}).items():
            assert getattr(scenario, key) == value, f"{page.name}: simulation.{key}"


def _setup(page: Path, folder: Path):
    from tsmdob.cli import main

    if page.name in RUN_COMMANDS:
        import shutil

        shutil.copytree(ROOT / "docs" / "examples", folder / "docs" / "examples")
        for body in _blocks(page, "bash"):
            for argv in _commands(body):
                assert main(argv) == 0, argv
    for argv in SETUP.get(page.name, []):
        assert main(argv) == 0, argv
    for body in _blocks(page, "python"):
        for fmu in re.findall(r'"(fmus/[^"]+\.fmu)"', body):
            assert main(["export-fmu", "my_scenario.toml", "--out", str(Path(fmu).parent), "--overwrite"]) == 0


@pytest.mark.slow
@pytest.mark.parametrize("page", _pages_with("python"))
def test_every_documented_python_block_runs(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    blocks = _blocks(page, "python")
    if any("fmpy" in b for b in blocks):
        pytest.importorskip("fmpy", reason="the FMU block needs fmpy (part of '.[test]')")
    if any("run_pil" in b for b in blocks):
        from tsmdob.codegen.pil import ToolchainError, find_tool

        try:
            find_tool("arm-none-eabi-gcc"), find_tool("qemu-system-arm")
        except ToolchainError as exc:
            pytest.skip(f"the PIL block needs the Cortex-M4F toolchain: {exc}")
    _setup(page, tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    for i, body in enumerate(blocks):
        try:
            exec(compile(body, f"{page.name} python block {i + 1}", "exec"), namespace)
        except Exception as exc:  # noqa: BLE001 - the report names the page and block
            raise AssertionError(f"{page.name}, python block {i + 1} fails: {exc!r}") from exc
    import matplotlib.pyplot as plt

    plt.close("all")
