"""Sphinx configuration: Markdown pages (MyST) and the API reference from numpydoc docstrings."""

project = "casmu"
author = "the casmu developers"
release = "0.1.0"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
master_doc = "index"
exclude_patterns = ["_build", "solvers/*/*.md"]   # the bench-solvers run folders (shown in solvers.md)
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False}
myst_heading_anchors = 3
suppress_warnings = ["myst.header", "myst.xref_missing", "ref.citation", "ref.python"]
html_theme = "alabaster"
