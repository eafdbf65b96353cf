"""Sphinx configuration of eomgen's manual: its own pages (MyST Markdown), the CLI
reference generated from argparse, and the Python API from the docstrings.

    sphinx-build -W -b html docs docs/_build/html      (tests/test_docs.py does this)
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import eomgen  # noqa: E402

project = "eomgen"
author = "the eomgen developers"
copyright = "2026, the eomgen developers"
release = eomgen.__version__
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinxarg.ext"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "dh_frames.py"]
myst_heading_anchors = 3
html_theme = "alabaster"
html_theme_options = {"page_width": "1180px", "sidebar_width": "230px"}
html_static_path = ["_static"]
html_css_files = ["eomgen.css"]
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_type_aliases = {"ArrayLike": "numpy.typing.ArrayLike"}


def _verbatim(app, what, name, obj, options, lines):
    """Docstrings here are plain text with aligned formulas (the style guide's), not
    reStructuredText: show them as written."""
    if lines:
        lines[:] = ["::", ""] + ["   " + line for line in lines] + [""]


def setup(app):
    app.connect("autodoc-process-docstring", _verbatim)
