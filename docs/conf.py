"""Sphinx configuration of the robustjump documentation.

The guide pages are Markdown (MyST); the API reference is autodoc + numpydoc, one page per
module.  The module pages are written by :mod:`_modules_list` from the package tree at build
time, so a new module appears without editing anything here.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "src"))

from _modules_list import write_api_pages  # noqa: E402

import robustjump  # noqa: E402

project = "robustjump"
author = "robustjump developers"
copyright = "robustjump developers"
release = robustjump.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
templates_path: list[str] = []

myst_enable_extensions = ["dollarmath", "deflist"]
myst_heading_anchors = 3

autodoc_default_options = {
    "members": True,
    "member-order": "bysource",
    "show-inheritance": True,
    # members a class inherits from the project's own bases (e.g. Scenario.from_toml from
    # robustjump.config.SectionedConfig) are shown; those of builtins and of matplotlib's
    # canvases are not
    "inherited-members": (
        "object,BaseException,tuple,dict,list,Protocol,Generic,FigureCanvasBase,FigureCanvasAgg"
    ),
    "ignore-module-all": True,
}
autodoc_typehints = "none"
autodoc_mock_imports: list[str] = []
autosummary_generate = False

# Cross-references are checked (nitpicky): a reference to a robustjump name that no longer
# exists fails the build.  Names outside the project are not linked (no intersphinx: the
# build runs offline), so they are not checked either.
nitpicky = True
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(numpy|scipy|matplotlib|PIL|tqdm|control|ompl|numba|highspy|daqp"
        r"|collections|typing|os|pathlib|json|math|dataclasses|functools|itertools"
        r"|tomllib|importlib|inspect|io|enum|abc|concurrent|threading)(\..*)?",
    ),
    (r"py:.*", r"(.*\.)?_\w+"),  # private names (type aliases) that annotations mention
]

numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "furo"
html_title = f"robustjump {release}"
html_static_path: list[str] = []


def setup(app):  # noqa: D103 - Sphinx entry point
    app.connect("builder-inited", lambda app: write_api_pages(HERE / "api"))
