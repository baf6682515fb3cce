"""Sphinx configuration: MyST Markdown pages, autodoc from the package docstrings."""

import os
import sys

sys.path.insert(0, os.path.abspath(".."))

from sb3_robust.version import __version__

project = "sb3-robust"
author = "sb3-robust developers"
release = __version__
version = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
autodoc_typehints = "description"
autodoc_member_order = "bysource"
autodoc_mock_imports: list[str] = []
html_theme = "furo"
html_title = f"sb3-robust {__version__}"
html_static_path = ["_static"]
nitpicky = False
autodoc_inherit_docstrings = False
