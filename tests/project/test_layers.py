"""The layers of docs/architecture.md, as pyproject.toml declares them to import-linter:
the contracts hold on the source, break on an import that climbs a layer, leaves the
kernels or closes a circle, and no module of src/ is part of an import circle."""

import pathlib
import shutil
import subprocess
import sys

import grimp
import pytest

ROOT = pathlib.Path(__file__).parents[2]
LINT = ("import sys; from importlinter.cli import lint_imports_command; sys.argv[0] = 'lint-imports'; "
        "lint_imports_command()")


def lint_imports(cwd, pythonpath=None):
    env = None
    if pythonpath is not None:
        import os

        env = dict(os.environ, PYTHONPATH=str(pythonpath))
    return subprocess.run([sys.executable, "-c", LINT, "--no-cache"], cwd=cwd, capture_output=True, text=True,
                          env=env)


def test_the_import_contracts_hold():
    proc = lint_imports(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout


@pytest.fixture(scope="module")
def copy_of_the_source(tmp_path_factory):
    """A copy of src/tsmdob and pyproject.toml, to break on purpose."""
    tmp = tmp_path_factory.mktemp("layers")
    shutil.copytree(ROOT / "src" / "tsmdob", tmp / "src" / "tsmdob",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    shutil.copy(ROOT / "pyproject.toml", tmp / "pyproject.toml")
    return tmp


@pytest.mark.parametrize("module, line, contract", [
    ("control/qfilter.py", "from ..sim import engine", "tsmdob's layers"),  # control reaches up into sim
    ("kernels/layout.py", "from ..params import groups", "the numba kernels"),  # kernels leave their layer
    ("sim/result.py", "from . import engine", "no import circle"),  # engine imports result
])
def test_the_contracts_break_on_a_bad_import(copy_of_the_source, module, line, contract):
    path = copy_of_the_source / "src" / "tsmdob" / module
    original = path.read_text()
    try:
        path.write_text(original + f"\n{line}  # noqa\n")
        proc = lint_imports(copy_of_the_source, copy_of_the_source / "src")
    finally:
        path.write_text(original)
    assert proc.returncode != 0
    broken = [ln for ln in proc.stdout.splitlines() if ln.endswith("BROKEN")]
    assert any(ln.startswith(contract) for ln in broken), proc.stdout


def import_cycles(graph) -> list[list[str]]:
    """The strongly connected components (of more than one module) of an import graph."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for m in sorted(graph.modules):
        if m not in index:
            visit(m)
    return out


def test_no_module_of_src_is_in_an_import_circle():
    # deferred imports inside functions count: a circle that works only because one
    # import is deferred is still a circle
    graph = grimp.build_graph("tsmdob")
    assert import_cycles(graph) == []
    graph.add_import(importer="tsmdob.control.registry", imported="tsmdob.sim.engine")  # the check can fail
    assert any({"tsmdob.control.registry", "tsmdob.sim.engine"} <= set(c) for c in import_cycles(graph))
