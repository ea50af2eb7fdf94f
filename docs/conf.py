# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Sphinx configuration of the escvs_ros docs (``make docs``; ``rosdoc2 build`` reads it through
the package's ``rosdoc2.yaml``, ``sphinx_sourcedir: docs``).

The pages are Markdown (myst-parser). The reference pages of the parameters, the ``~/state``
fields and the console tools are generated from the code at every build
(:func:`escvs_ros.cli.param_reference.write_reference`, into ``reference/generated/``); the API
reference of the ROS-free core comes from the docstrings (autodoc + napoleon: Google style).

rosdoc2 executes this file from a wrapping conf.py in another directory (``__file__`` is then
that file), so every path here comes from the Sphinx application's source directory.
"""

from __future__ import annotations

import sys
from pathlib import Path

project = "escvs_ros"
author = "escvs_ros developers"
copyright = "2026, escvs_ros developers"  # noqa: A001

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
suppress_warnings = ["myst.header"]
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True      # "Attributes:" as fields: dataclass fields are not described twice
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "none"
autodoc_mock_imports: list[str] = []
# data, not pages: tuner and verification outputs, study tables (linked by path), build output
exclude_patterns = ["_build", "tuning/**", "verify/**", "robust_study/**", "Thumbs.db", ".DS_Store"]
html_theme = "alabaster"
html_static_path: list[str] = []
html_title = "escvs_ros"


#: Module docstrings written as plain text (indented notes that are not reStructuredText): shown
#: as a literal block.
LITERAL_DOCSTRINGS = {"escvs_ros.core.safety", "escvs_ros.core.health"}


def _docstring(app: object, what: str, name: str, obj: object, options: object, lines: list[str]) -> None:
    """Docstrings write |x| for an absolute value: not a reStructuredText substitution here."""
    if what == "module" and name in LITERAL_DOCSTRINGS:
        lines[:] = ["::", ""] + ["    " + ln for ln in lines]
        return
    for i, ln in enumerate(lines):
        if "|" in ln and not ln.lstrip().startswith(("|", "+")):
            lines[i] = ln.replace("|", "\\|")


def _generate(app) -> None:  # noqa: ANN001 -- a sphinx.application.Sphinx
    from escvs_ros.cli.param_reference import write_reference

    write_reference(Path(app.srcdir) / "reference" / "generated")


def setup(app):  # noqa: ANN001, ANN201 -- Sphinx's extension hook
    """Put the source tree's package first on sys.path, generate the reference pages before
    Sphinx reads the sources, and read the docstrings as described above."""
    repo = str(Path(app.srcdir).resolve().parent)
    if repo not in sys.path:
        # the source tree's package, not an older installed copy
        sys.path.insert(0, repo)
    app.connect("builder-inited", _generate)
    app.connect("autodoc-process-docstring", _docstring)
    return {"parallel_read_safe": True}
