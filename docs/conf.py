"""Sphinx configuration of bcast's docs site (build: see docs/building.md)."""
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import bcast  # noqa: E402

project = "bcast"
author = "the bcast developers"
copyright = "the bcast developers"
release = version = bcast.__version__

extensions = [
    "myst_parser",  # the pages are Markdown, like the README and readings.md
    "sphinx.ext.autodoc",  # the API reference, from the docstrings
    "numpydoc",  # ... which are numpydoc
    "sphinx_gallery.gen_gallery",  # examples/plot_*.py, run at each build, their figures drawn
    "bcast_docs",  # the CLI reference, the API listing, C1-C5 and the kernel's rules, from their sources
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
smartquotes = False  # "--box" stays two hyphens, 'a' straight quotes: the text is bcast's, as the command prints it
exclude_patterns = ["_build", "examples", "gallery/*.ipynb", "gallery/*.py", "gallery/*.zip", "gallery/*.json",
                    "gallery/*.codeobj.json", "**/sg_execution_times.rst"]

# Every cross-reference must resolve: a broken one is a warning, and the build runs with -W.
nitpicky = True
nitpick_ignore_regex = [
    # numpydoc's type words in "Parameters" sections ("int, optional", "array of shape ...") are prose
    (r"py:class", r"(optional|default.*|array.*|callable|path|.*-like)"),
    # bcast's internal layers and third-party classes have no pages here (no network for intersphinx):
    # a reference to them is shown as code, and the public API's own references are all checked
    (r"py:.*", r"bcast\.(sim|theory|kernel|proofs_checks|paper_repro)(\..*)?"),
    (r"py:.*", r"(matplotlib|numpy|sympy)\..*"),
]

myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3  # [text](page.md#a-heading) links are checked at build time

autodoc_typehints = "none"  # the numpydoc sections say the types, in words
autodoc_member_order = "bysource"
autodoc_default_options = {"exclude-members": "__init__, __new__"}
numpydoc_show_class_members = False  # autodoc's :members: lists them, once
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",  # every example runs at every build (unchanged ones are cached)
    "image_scrapers": ("matplotlib", "bcast_docs"),  # bcast_docs.figure_scraper: Figures off pyplot
    "abort_on_example_error": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "write_computation_times": False,
    "show_memory": False,
    "min_reported_time": 1,
}

html_theme = "furo"
html_title = f"bcast {release}"
html_static_path = []
html_show_sourcelink = False
