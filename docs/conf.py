"""Sphinx configuration of the tsmdob documentation site.

The stack of the scientific Python projects tsmdob's users know (numpy, scipy,
matplotlib, python-control): Sphinx with pydata-sphinx-theme, numpydoc for the
numpy-style docstrings, MyST for the Markdown pages, sphinx-gallery for the example
scripts (run during the build) and intersphinx, so that ``numpy.ndarray`` or
``control.TransferFunction`` in a signature links to those projects' pages.

Build (also run by ``tests/docs/test_docs.py``)::

    python -m sphinx -W -b html docs site

``TSMDOB_DOCS_OFFLINE=1`` leaves out intersphinx (its inventories are fetched from the
projects' sites); the build is otherwise the same.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # a source checkout documents its own tree
os.environ.setdefault("MPLBACKEND", "Agg")

import tsmdob  # noqa: E402
from tsmdob.reference import scenario_reference  # noqa: E402

# the scenario format page, generated from the code that reads the files (cannot drift)
(ROOT / "docs" / "generated").mkdir(exist_ok=True)
(ROOT / "docs" / "generated" / "scenario_format.md").write_text(scenario_reference() + "\n", encoding="utf-8")

project = "tsmdob"
author = "the tsmdob developers"
copyright = "2025-2026, the tsmdob developers"  # noqa: A001
release = version = tsmdob.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "make_*.py", "examples", "designs", "gallery_src", "controllers_table.md",
                    "rig_cascade_table.md", "rig_structures_table.md", "rig_compare_200.md", "rig_lqg_tuned_200.md",
                    "rig_lqg_deadzone_200.md", "rig_lqg_capstan_200.md", "proximal_cascade_table.md",
                    "rig_proximal_compare_50.md",
                    "generated/gallery/*.ipynb", "generated/gallery/*.py", "generated/gallery/*.zip"]

# MyST: heading anchors for [text](page.md#section) links, $...$ maths, ::: fences
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath", "colon_fence"]

# autodoc + numpydoc: the public members of each module, in source order
autodoc_default_options = {"members": True, "member-order": "bysource", "undoc-members": False}
autodoc_typehints = "none"  # the numpy-style Parameters sections carry the types
autoclass_content = "both"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

intersphinx_mapping = {} if os.environ.get("TSMDOB_DOCS_OFFLINE") else {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable", None),
    "scipy": ("https://docs.scipy.org/doc/scipy", None),
    "matplotlib": ("https://matplotlib.org/stable", None),
    "control": ("https://python-control.readthedocs.io/en/stable", None),
    "pandas": ("https://pandas.pydata.org/docs", None),
}

sphinx_gallery_conf = {
    "examples_dirs": "gallery_src",
    "gallery_dirs": "generated/gallery",
    "filename_pattern": "/plot_",
    "within_subsection_order": "FileNameSortKey",
    "capture_repr": (),  # no "Out: <matplotlib.legend.Legend ...>" under the figures
    "download_all_examples": False,
    "remove_config_comments": True,
    "write_computation_times": False,
}

html_theme = "pydata_sphinx_theme"
html_title = "tsmdob"
html_theme_options = {
    "github_url": "https://github.com/tsmdob/tsmdob",
    "navigation_depth": 2,
    "show_toc_level": 2,
}
html_static_path: list[str] = []
html_show_sourcelink = False
