"""The documentation site (Sphinx, docs/conf.py) builds with warnings as errors: every
API page's docstrings parse, every cross-reference renders as a link, every link works
from disk (file://) and the gallery's scripts run."""

import os
import re
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urldefrag

import pytest

ROOT = Path(__file__).parents[2]
#: a Sphinx role left as text: what mkdocstrings showed on about 250 places (issue 28)
RAW_ROLE = re.compile(r":(?:mod|func|class|meth|data|attr|obj|exc):`")


def _relative_links(page: Path):
    for href in re.findall(r'(?:href|src)="([^"]+)"', page.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+:", href) or href.startswith(("#", "//")):
            continue  # external (https:, mailto:) or within the page
        yield href


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    pytest.importorskip("sphinx", reason="the docs extra: pip install -e '.[docs]' (part of '.[test]')")
    if not (ROOT / "docs" / "conf.py").exists():
        pytest.skip("no docs/conf.py: not a source checkout")
    out = tmp_path_factory.mktemp("site")
    # offline: intersphinx fetches its inventories from numpy's, scipy's ... sites
    env = {**os.environ, "TSMDOB_DOCS_OFFLINE": "1", "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           "-d", str(out / ".doctrees"), "docs", str(out)], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=1200)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    return out


@pytest.mark.slow
def test_the_site_builds_renders_its_cross_references_and_runs_the_gallery(site):
    pages = sorted(site.rglob("*.html"))
    assert (site / "index.html").exists() and (site / "api" / "sim.html").exists()
    raw = [f"{p.relative_to(site)}: {m}" for p in pages for m in RAW_ROLE.findall(p.read_text(encoding="utf-8"))]
    assert not raw, "roles shown as raw text:\n" + "\n".join(raw[:20])
    # roles in docstrings became links: :data:`DEFAULT_RTOL` in tsmdob.sim.paths (same page)
    # and a control object named from a sim docstring (another page)
    sim = (site / "api" / "sim.html").read_text(encoding="utf-8")
    assert re.search(r'<a class="reference internal" href="#tsmdob\.sim\.paths\.DEFAULT_RTOL"', sim)
    assert re.search(r'<a class="reference internal" href="control\.html#tsmdob\.control\.', sim)
    # the gallery ran: its figures are in the site, without "Out: <matplotlib...>" noise
    gallery = list((site / "generated" / "gallery").glob("plot_*.html"))
    assert len(gallery) >= 3 and list((site / "_images").glob("sphx_glr_plot_*.png"))
    assert not [g for g in gallery if "object at 0x" in g.read_text(encoding="utf-8")]


@pytest.mark.slow
def test_every_link_of_the_site_works_from_disk(site):
    # file:// has no folder index pages: every relative link must name an existing file
    broken = []
    for page in site.rglob("*.html"):
        if "_static" in page.parts:  # the theme's template fragments, not pages
            continue
        for href in _relative_links(page):
            path = unquote(urldefrag(href).url.split("?")[0])
            if path and not (page.parent / path).is_file():
                broken.append(f"{page.relative_to(site)} -> {href}")
    assert not broken, "links that open nothing from file://:\n" + "\n".join(broken[:20])
    # and the tutorials show the figure their commands make
    reproduce = (site / "tutorials" / "reproduce.html").read_text(encoding="utf-8")
    assert re.search(r'<img[^>]+src="[^"]*figure4\.png"', reproduce)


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
