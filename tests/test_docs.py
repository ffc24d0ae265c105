"""The documentation site builds with warnings as errors (MkDocs strict mode): every
API page's docstrings parse, every link resolves and the gallery's scripts run."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


@pytest.mark.slow
def test_the_site_builds_without_warnings(tmp_path):
    pytest.importorskip("mkdocs", reason="the docs extra: pip install -e '.[docs]' (part of '.[test]')")
    if not (ROOT / "mkdocs.yml").exists():
        pytest.skip("no mkdocs.yml: not a source checkout")
    out = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)], cwd=ROOT,
                          capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
                          timeout=1200)
    warnings = [ln for ln in (proc.stdout + proc.stderr).splitlines() if "WARNING" in ln]
    assert proc.returncode == 0, "\n".join(warnings) or proc.stderr[-3000:]
    assert (out / "index.html").exists() and (out / "api" / "sim" / "index.html").exists()
    # the gallery ran: its figures are in the site
    assert list((out / "generated" / "gallery").rglob("*.png"))
    shutil.rmtree(out)


def test_every_public_function_class_and_method_has_a_docstring():
    import ast

    missing = []
    for f in sorted((ROOT / "src" / "tsmdob").rglob("*.py")):
        def visit(node, prefix, f=f):
            for n in ast.iter_child_nodes(node):
                if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) and not n.name.startswith("_"):
                    if ast.get_docstring(n) is None:
                        missing.append(f"{f.relative_to(ROOT)}:{n.lineno} {prefix}{n.name}")
                    if isinstance(n, ast.ClassDef):
                        visit(n, f"{prefix}{n.name}.")

        visit(ast.parse(f.read_text()), "")
    assert not missing, "public names without a docstring:\n" + "\n".join(missing)
