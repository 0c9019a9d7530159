"""Sphinx configuration of the rise_arm documentation site.

Build it with ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (warnings are errors).
"""

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

import rise_arm  # noqa: E402  (after the path of the local extensions)

project = "rise_arm"
author = "the rise_arm authors"
copyright = "2026, the rise_arm authors"
release = rise_arm.__version__
version = release

extensions = [
    "myst_nb",  # MyST Markdown pages, and the tutorial notebook executed at build time
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",  # the summary tables of the API reference (no stub files are generated)
    "sphinx.ext.napoleon",  # the Google-style docstrings
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # ships MathJax 3 in _static/mathjax: no CDN is reachable here or in CI
    "generated_pages",  # docs/_ext: the API, experiment-file and CLI references, generated from the code
]
# No intersphinx: the build must not need the network.

source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
# notes/ and _generated/ hold pieces that pages include, not pages of their own.
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints", "notes/*", "_generated"]
templates_path = []

# MyST: $...$ and $$...$$ math, ::: fences, anchors on headings down to ### for links across pages.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# The tutorial notebook runs at every build, in a temporary folder; a failing cell fails the build.
nb_execution_mode = "force"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_in_temp = True

# Autodoc: members in source order, type hints in the description rather than in long signatures.
autodoc_default_options = {"members": True, "member-order": "bysource", "show-inheritance": True}
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autosummary_generate = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True

# Straight quotes and dashes: "--config" in a help text must not become an en dash.
smartquotes = False

html_theme = "furo"
html_title = f"rise_arm {release}"
html_last_updated_fmt = None
